//! MLP micro-benchmarks for TRPO+GAIL: candle-core vs explicit (matrixmultiply / faer).
//! Run: RAYON_NUM_THREADS=1 target/release/bench [filter]
mod candle_mlp;
mod explicit;

use candle_core::{Device, Tensor};
use explicit::{Adam, Backend, Float, Mlp, TanhKind};
use std::hint::black_box;
use std::time::{Duration, Instant};

pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn vec<T: Float>(&mut self, n: usize) -> Vec<T> {
        (0..n).map(|_| T::from_f64(self.normal())).collect()
    }
}

/// Median µs per call. Calibrates reps so one sample is ~4 ms; 7..=25 samples, ~1.5 s budget.
fn bench<F: FnMut()>(mut f: F) -> f64 {
    let t0 = Instant::now();
    let mut n = 0u32;
    while n < 3 || t0.elapsed() < Duration::from_millis(60) {
        f();
        n += 1;
    }
    let per = t0.elapsed().as_secs_f64() / n as f64;
    let reps = ((4e-3 / per).ceil() as usize).max(1);
    let samples = ((1.5 / (reps as f64 * per)) as usize).clamp(7, 25);
    let mut v: Vec<f64> = (0..samples)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_secs_f64() * 1e6 / reps as f64
        })
        .collect();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

const COLS: [&str; 7] = ["fwd b1", "fwd+bwd+Adam b64", "fwd+bwd+Adam b128", "fwd+bwd b1000", "fwd+bwd b2000", "FVP b1000", "FVP b2000"];

fn bench_gemv1<T: Float>(sizes: &[usize]) -> Vec<f64> {
    let mut net = Mlp::<T>::new(sizes, Backend::MatrixMultiply, TanhKind::Fast, 1);
    net.gemv1 = true;
    let x: Vec<T> = Rng(7).vec(sizes[0]);
    let mut w1 = net.work(1);
    vec![bench(|| {
        net.forward(black_box(&x), 1, &mut w1);
        black_box(&w1.acts[sizes.len() - 1][0]);
    })]
}

fn bench_explicit<T: Float>(sizes: &[usize], backend: Backend, tanh: TanhKind) -> Vec<f64> {
    let mut net = Mlp::<T>::new(sizes, backend, tanh, 1);
    let (ni, no) = (sizes[0], *sizes.last().unwrap());
    let mut rng = Rng(7);
    let maxb = 2000;
    let x: Vec<T> = rng.vec(maxb * ni);
    let tgt: Vec<T> = rng.vec(maxb * no);
    let mut w = net.work(maxb);
    let np = net.nparams();
    let mut grad = vec![T::ZERO; np];
    let mut dy = vec![T::ZERO; maxb * no];
    let mut dx = vec![T::ZERO; maxb * ni];
    let mut res = Vec::new();
    // batch-1 forward
    let mut w1 = net.work(1);
    res.push(bench(|| {
        net.forward(black_box(&x[..ni]), 1, &mut w1);
        black_box(&w1.acts[sizes.len() - 1][0]);
    }));
    // batch 64/128 fwd + bwd + Adam
    for b in [64, 128] {
        let mut adam = Adam::<T>::new(np, 1e-4);
        let mut p = net.params.clone();
        res.push(bench(|| {
            net.forward(&x, b, &mut w);
            let nl = net.nlayers();
            explicit::mse_grad(&w.acts[nl][..b * no], &tgt[..b * no], &mut dy[..b * no]);
            net.backward(&dy, b, &mut w, &mut grad, &mut dx);
            adam.step(&mut p, &grad);
            std::mem::swap(&mut p, &mut net.params);
        }));
    }
    // batch 1000/2000 fwd + bwd
    for b in [1000, 2000] {
        res.push(bench(|| {
            net.forward(&x, b, &mut w);
            let nl = net.nlayers();
            explicit::mse_grad(&w.acts[nl][..b * no], &tgt[..b * no], &mut dy[..b * no]);
            net.backward(&dy, b, &mut w, &mut grad, &mut dx);
            black_box(&grad);
        }));
    }
    // FVP = R-op + backward (forward activations cached, as across CG iterations)
    let v: Vec<T> = rng.vec(np);
    for b in [1000, 2000] {
        net.forward(&x, b, &mut w);
        res.push(bench(|| {
            net.fvp(&v, b, &mut w, &mut grad, &mut dy, &mut dx);
            black_box(&grad);
        }));
    }
    res
}

fn bench_candle(sizes: &[usize], fvp: bool) -> candle_core::Result<Vec<f64>> {
    let e = Mlp::<f32>::new(sizes, Backend::MatrixMultiply, TanhKind::Std, 1);
    let mut net = candle_mlp::CMlp::from_explicit(&e)?;
    let (ni, no) = (sizes[0], *sizes.last().unwrap());
    let mut rng = Rng(7);
    let dev = Device::Cpu;
    let xv: Vec<f32> = rng.vec(2000 * ni);
    let tv: Vec<f32> = rng.vec(2000 * no);
    let xs = |b: usize| Tensor::from_slice(&xv[..b * ni], (b, ni), &dev).unwrap();
    let ts = |b: usize| Tensor::from_slice(&tv[..b * no], (b, no), &dev).unwrap();
    let mut res = Vec::new();
    if !fvp {
        // batch-1 forward incl. slice->Tensor and Tensor->Vec (what a policy step needs)
        res.push(bench(|| {
            let x = Tensor::from_slice(black_box(&xv[..ni]), (1, ni), &dev).unwrap();
            let y = net.forward(&x).unwrap().to_vec2::<f32>().unwrap();
            black_box(y);
        }));
        for b in [64, 128] {
            let (x, t) = (xs(b), ts(b));
            res.push(bench(|| {
                let g = net.fwd_bwd(&x, &t).unwrap();
                net.adam_step(&g, 1e-4).unwrap();
            }));
        }
        for b in [1000, 2000] {
            let (x, t) = (xs(b), ts(b));
            res.push(bench(|| {
                black_box(net.fwd_bwd(&x, &t).unwrap());
            }));
        }
    } else {
        // double backward (needs CANDLE_GRAD_DO_NOT_DETACH=1 when this thread first backprops)
        let vs: Vec<Tensor> = net.vars().iter().map(|v| v.randn_like(0.0, 1.0).unwrap()).collect();
        for b in [1000, 2000] {
            let x = xs(b);
            let g = net.kl_grad_graph(&x)?;
            res.push(bench(|| {
                black_box(net.fvp(&g, &vs).unwrap());
            }));
        }
    }
    Ok(res)
}

fn checks() {
    // 1. tanh error
    let mut max32_std = 0f64;
    let mut max32_ref = 0f64;
    let mut std32_ref = 0f64;
    let mut max64 = 0f64;
    let mut argmax = 0f64;
    let n = 4_000_000;
    for i in 0..=n {
        let x = -12.0 + 24.0 * i as f64 / n as f64;
        let xf = x as f32;
        let r = (xf as f64).tanh();
        let a = explicit::tanh_fast_f32(xf) as f64;
        let s = xf.tanh() as f64;
        if (a - s).abs() > max32_std {
            max32_std = (a - s).abs();
            argmax = x;
        }
        max32_ref = max32_ref.max((a - r).abs());
        std32_ref = std32_ref.max((s - r).abs());
        max64 = max64.max((explicit::tanh_fast_f64(x) - x.tanh()).abs());
    }
    println!("tanh check on 4M points in [-12,12]:");
    println!("  fast f32 vs std f32::tanh : max abs err {max32_std:.3e} (at x={argmax:.4})");
    println!("  fast f32 vs exact (f64)   : max abs err {max32_ref:.3e}   (std f32::tanh vs exact: {std32_ref:.3e})");
    println!("  fast f64 vs std f64::tanh : max abs err {max64:.3e}");
    println!("  f32 ulp at 1.0 = {:.3e}", f32::EPSILON / 2.0);
    let mut b32: Vec<f32> = Rng(5).vec(200_000);
    let mut b64: Vec<f64> = Rng(5).vec(200_000);
    let t = |f: &mut dyn FnMut()| bench(|| f()) * 1e3 / 200_000.0;
    let a = t(&mut || b32.iter_mut().for_each(|v| *v = black_box(explicit::tanh_fast_f32(*v) * 1.5)));
    let b = t(&mut || b32.iter_mut().for_each(|v| *v = black_box(v.tanh() * 1.5)));
    let c = t(&mut || b64.iter_mut().for_each(|v| *v = explicit::tanh_fast_f64(*v) * 1.5));
    let d = t(&mut || b64.iter_mut().for_each(|v| *v = v.tanh() * 1.5));
    let a2 = t(&mut || b32.iter_mut().for_each(|v| *v = explicit::tanh_fast_f32(*v) * 1.5));
    println!("  tanh throughput ns/elem (200k slice): fast f32 {a2:.2} (with black_box per elem {a:.2}), std f32 {b:.2}, fast f64 {c:.2}, std f64 {d:.2}");

    // 2. gradient / R-op vs finite differences (f64), FVP symmetry-ish check
    let sizes = [11, 100, 100, 3];
    let net = Mlp::<f64>::new(&sizes, Backend::MatrixMultiply, TanhKind::Fast, 3);
    let b = 16;
    let mut rng = Rng(11);
    let x: Vec<f64> = rng.vec(b * 11);
    let t: Vec<f64> = rng.vec(b * 3);
    let loss = |p: &Mlp<f64>| {
        let mut w = p.work(b);
        p.forward(&x, b, &mut w);
        w.acts[3].iter().zip(&t).map(|(y, t)| (y - t) * (y - t)).sum::<f64>() / (b * 3) as f64
    };
    let mut w = net.work(b);
    net.forward(&x, b, &mut w);
    let mut dy = vec![0.0; b * 3];
    explicit::mse_grad(&w.acts[3], &t, &mut dy);
    let mut g = vec![0.0; net.nparams()];
    let mut dx = vec![0.0; b * 11];
    net.backward(&dy, b, &mut w, &mut g, &mut dx);
    let mut maxrel = 0f64;
    for &i in &[0usize, 5, 1100, 1150, 5000, 11000, net.nparams() - 1] {
        let h = 1e-6;
        let mut p = net.clone();
        p.params[i] += h;
        let lp = loss(&p);
        p.params[i] -= 2.0 * h;
        let lm = loss(&p);
        let fd = (lp - lm) / (2.0 * h);
        maxrel = maxrel.max((fd - g[i]).abs() / (fd.abs() + 1e-8));
    }
    println!("backward vs finite diff (f64, 7 params): max rel err {maxrel:.2e}");
    let v: Vec<f64> = rng.vec(net.nparams());
    net.rop(&v, b, &mut w);
    let jv = w.racts[3].clone();
    let h = 1e-6;
    let mut pp = net.clone();
    let mut pm = net.clone();
    for i in 0..v.len() {
        pp.params[i] += h * v[i];
        pm.params[i] -= h * v[i];
    }
    let (mut wp, mut wm) = (net.work(b), net.work(b));
    pp.forward(&x, b, &mut wp);
    pm.forward(&x, b, &mut wm);
    let mut maxerr = 0f64;
    for i in 0..b * 3 {
        let fd = (wp.acts[3][i] - wm.acts[3][i]) / (2.0 * h);
        maxerr = maxerr.max((fd - jv[i]).abs() / (jv[i].abs() + 1e-6));
    }
    println!("R-op vs finite diff (f64): max rel err {maxerr:.2e}");

    // 3. explicit f32 FVP vs candle double-backward FVP, same weights
    let e = Mlp::<f32>::new(&sizes, Backend::MatrixMultiply, TanhKind::Std, 1);
    let v32: Vec<f32> = rng.vec(e.nparams());
    let b = 64;
    let x32: Vec<f32> = rng.vec(b * 11);
    let mut w = e.work(b);
    e.forward(&x32, b, &mut w);
    let mut out = vec![0f32; e.nparams()];
    let mut dy = vec![0f32; b * 3];
    let mut dx = vec![0f32; b * 11];
    e.fvp(&v32, b, &mut w, &mut out, &mut dy, &mut dx);
    let e2 = e.clone();
    let cand: Vec<f32> = std::thread::spawn(move || {
        let c = candle_mlp::CMlp::from_explicit(&e2).unwrap();
        let dev = Device::Cpu;
        let xt = Tensor::from_slice(&x32, (b, 11), &dev).unwrap();
        // v in candle vars() order: ws then bs
        let mut vt = Vec::new();
        for (l, s) in e2.sizes.windows(2).enumerate() {
            vt.push(Tensor::from_slice(&v32[e2.offs[l].0..e2.offs[l].0 + s[0] * s[1]], (s[0], s[1]), &dev).unwrap());
        }
        for (l, s) in e2.sizes.windows(2).enumerate() {
            vt.push(Tensor::from_slice(&v32[e2.offs[l].1..e2.offs[l].1 + s[1]], s[1], &dev).unwrap());
        }
        let g = c.kl_grad_graph(&xt).unwrap();
        let h = c.fvp(&g, &vt).unwrap();
        // back to explicit layout
        let mut flat = vec![0f32; e2.nparams()];
        let nl = e2.nlayers();
        for l in 0..nl {
            let hw = h[l].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let hb = h[nl + l].to_vec1::<f32>().unwrap();
            flat[e2.offs[l].0..e2.offs[l].0 + hw.len()].copy_from_slice(&hw);
            flat[e2.offs[l].1..e2.offs[l].1 + hb.len()].copy_from_slice(&hb);
        }
        flat
    })
    .join()
    .unwrap();
    let num: f64 = out.iter().zip(&cand).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>().sqrt();
    let den: f64 = out.iter().map(|a| (*a as f64).powi(2)).sum::<f64>().sqrt();
    println!("explicit FVP vs candle double-backward FVP (f32, b=64): rel L2 diff {:.2e}", num / den);
}

fn main() {
    let filter = std::env::args().nth(1).unwrap_or_default();
    // Only threads that first backprop after this see it (thread_local init) -> main thread
    // keeps candle's default detach; FVP threads get double-backward graphs.
    unsafe { std::env::set_var("CANDLE_GRAD_DO_NOT_DETACH", "1") };
    if filter.is_empty() || filter == "check" {
        checks();
        if filter == "check" {
            return;
        }
    }
    println!();
    println!("| impl | net | {} |", COLS.join(" | "));
    println!("|---|---|{}", "---:|".repeat(COLS.len()));
    for (name, sizes) in [("Hopper 11-100-100-3", vec![11, 100, 100, 3]), ("Ant 105-100-100-8", vec![105, 100, 100, 8])] {
        let rows: Vec<(&str, Box<dyn Fn() -> Vec<f64>>)> = vec![
            ("mm f32 fast-tanh", Box::new({ let s = sizes.clone(); move || bench_explicit::<f32>(&s, Backend::MatrixMultiply, TanhKind::Fast) })),
            ("mm f32 std-tanh", Box::new({ let s = sizes.clone(); move || bench_explicit::<f32>(&s, Backend::MatrixMultiply, TanhKind::Std) })),
            ("mm f64 fast-tanh", Box::new({ let s = sizes.clone(); move || bench_explicit::<f64>(&s, Backend::MatrixMultiply, TanhKind::Fast) })),
            ("mm f64 std-tanh", Box::new({ let s = sizes.clone(); move || bench_explicit::<f64>(&s, Backend::MatrixMultiply, TanhKind::Std) })),
            ("faer f32 fast-tanh", Box::new({ let s = sizes.clone(); move || bench_explicit::<f32>(&s, Backend::Faer, TanhKind::Fast) })),
            ("axpy-loop f32 (b1 only)", Box::new({ let s = sizes.clone(); move || bench_gemv1::<f32>(&s) })),
            ("axpy-loop f64 (b1 only)", Box::new({ let s = sizes.clone(); move || bench_gemv1::<f64>(&s) })),
            ("candle f32", Box::new({
                let s = sizes.clone();
                move || {
                    // non-FVP ops on a fresh thread *before* env is visible? No: set_var already done,
                    // so run the non-FVP part with the flag off explicitly.
                    let s2 = s.clone();
                    let mut r = std::thread::spawn(move || {
                        unsafe { std::env::set_var("CANDLE_GRAD_DO_NOT_DETACH", "0") };
                        bench_candle(&s2, false).unwrap()
                    })
                    .join()
                    .unwrap();
                    let s3 = s.clone();
                    let f = std::thread::spawn(move || {
                        unsafe { std::env::set_var("CANDLE_GRAD_DO_NOT_DETACH", "1") };
                        bench_candle(&s3, true).unwrap()
                    })
                    .join()
                    .unwrap();
                    r.extend(f);
                    r
                }
            })),
        ];
        for (rname, f) in rows {
            if !filter.is_empty() && !rname.contains(&filter) && filter != "all" {
                continue;
            }
            let r = f();
            let cells: Vec<String> = r.iter().map(|v| if *v >= 100.0 { format!("{v:.0}") } else { format!("{v:.1}") }).collect();
            println!("| {rname} | {name} | {} |", cells.join(" | "));
        }
    }
}
