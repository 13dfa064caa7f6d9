//! Timings of the network operations TRPO and GAIL spend their time in,
//! on the paper's 2×100 tanh MLP (`mgail bench nn`).

use std::time::Instant;

use rand::RngExt;

use super::{Adam, AdamConfig, MlpShape, Scalar, Scratch, Tape, backward, forward, jvp};
use crate::rng;

/// One timed operation.
#[derive(Debug, Clone)]
pub struct NnTiming {
    /// What was timed.
    pub op: String,
    /// Median microseconds per operation.
    pub micros: f64,
}

/// Median time of `f` over `reps` runs of `inner` calls each, in µs per call.
fn time(reps: usize, inner: usize, mut f: impl FnMut()) -> f64 {
    let mut samples: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..inner {
                f();
            }
            t.elapsed().as_secs_f64() * 1e6 / inner as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[reps / 2]
}

/// Times the hot operations for an MLP `[n_in, 100, 100, n_out]` in
/// precision `T` (the label names it).
pub fn bench_mlp<T: Scalar>(label: &str, n_in: usize, n_out: usize) -> Vec<NnTiming> {
    let shape = MlpShape::new(&[n_in, 100, 100, n_out]);
    let mut g = rng::from_seed(0);
    let params: Vec<T> = shape.init(0.1, &mut g);
    let input = |b: usize, g: &mut rng::SeededRng| -> Vec<T> { (0..b * n_in).map(|_| T::from_f64(g.random::<f64>() - 0.5)).collect() };
    let mut out = Vec::new();
    let mut tape = Tape::default();
    let mut scratch = Scratch::default();
    let mut grad = vec![T::ZERO; shape.n_params()];
    let name = |s: &str| format!("{label} [{n_in}→100→100→{n_out}] {s}");

    let x1 = input(1, &mut g);
    out.push(NnTiming { op: name("batch-1 forward"), micros: time(21, 2000, || forward(&shape, &params, &x1, 1, &mut tape)) });
    for b in [64, 128] {
        let x = input(b, &mut g);
        let dy = vec![T::from_f64(0.01); b * n_out];
        let mut p = params.clone();
        let mut adam = Adam::new(AdamConfig::default(), p.len());
        let micros = time(21, 50, || {
            forward(&shape, &p, &x, b, &mut tape);
            grad.fill(T::ZERO);
            backward(&shape, &p, &tape, &dy, &mut grad, None, &mut scratch);
            adam.step(&mut p, &grad);
        });
        out.push(NnTiming { op: name(&format!("batch-{b} forward+backward+Adam")), micros });
    }
    for b in [1000, 2000] {
        let x = input(b, &mut g);
        let dy = vec![T::from_f64(0.01); b * n_out];
        let micros = time(11, 5, || {
            forward(&shape, &params, &x, b, &mut tape);
            backward(&shape, &params, &tape, &dy, &mut grad, None, &mut scratch);
        });
        out.push(NnTiming { op: name(&format!("batch-{b} forward+backward")), micros });
        forward(&shape, &params, &x, b, &mut tape);
        let v: Vec<T> = (0..shape.n_params()).map(|_| T::from_f64(g.random::<f64>() - 0.5)).collect();
        let mut jv = Vec::new();
        let micros = time(11, 5, || {
            jvp(&shape, &params, &tape, &v, &mut jv, &mut scratch);
            backward(&shape, &params, &tape, &jv, &mut grad, None, &mut scratch);
        });
        out.push(NnTiming { op: name(&format!("batch-{b} Fisher-vector product (R-op + backward)")), micros });
    }
    out
}

/// The benchmark table: Hopper-sized and Ant-sized networks, f32 and f64.
pub fn bench_all() -> Vec<NnTiming> {
    let mut rows = bench_mlp::<f32>("f32", 11, 3);
    rows.extend(bench_mlp::<f64>("f64", 11, 3));
    rows.extend(bench_mlp::<f32>("f32", 105, 8));
    rows
}
