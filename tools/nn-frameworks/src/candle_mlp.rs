//! Same MLP in candle-core (CPU, f32) with candle's autograd.
use candle_core::{Device, Result, Tensor, Var};

pub struct CMlp {
    pub ws: Vec<Var>,
    pub bs: Vec<Var>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    t: i32,
}

impl CMlp {
    /// Build from the explicit model's flat f32 parameters (same layout: W [in x out] row-major).
    pub fn from_explicit(e: &crate::explicit::Mlp<f32>) -> Result<Self> {
        let dev = Device::Cpu;
        let mut ws = Vec::new();
        let mut bs = Vec::new();
        for (l, w) in e.sizes.windows(2).enumerate() {
            let (wo, bo) = e.offs[l];
            ws.push(Var::from_tensor(&Tensor::from_slice(&e.params[wo..wo + w[0] * w[1]], (w[0], w[1]), &dev)?)?);
            bs.push(Var::from_tensor(&Tensor::from_slice(&e.params[bo..bo + w[1]], w[1], &dev)?)?);
        }
        let all: Vec<&Var> = ws.iter().chain(bs.iter()).collect();
        let m = all.iter().map(|v| v.zeros_like()).collect::<Result<Vec<_>>>()?;
        let v = m.clone();
        Ok(CMlp { ws, bs, m, v, t: 0 })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let n = self.ws.len();
        let mut h = x.clone();
        for l in 0..n {
            h = h.matmul(self.ws[l].as_tensor())?.broadcast_add(self.bs[l].as_tensor())?;
            if l + 1 < n {
                h = h.tanh()?;
            }
        }
        Ok(h)
    }

    pub fn vars(&self) -> Vec<&Var> {
        self.ws.iter().chain(self.bs.iter()).collect()
    }

    /// MSE loss forward+backward, returns gradients in vars() order.
    pub fn fwd_bwd(&self, x: &Tensor, t: &Tensor) -> Result<Vec<Tensor>> {
        let y = self.forward(x)?;
        let loss = (y - t)?.sqr()?.mean_all()?;
        let g = loss.backward()?;
        self.vars().iter().map(|v| Ok(g.get(v.as_tensor()).unwrap().clone())).collect()
    }

    pub fn adam_step(&mut self, grads: &[Tensor], lr: f64) -> Result<()> {
        self.t += 1;
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
        let bc1 = 1.0 - b1.powi(self.t);
        let bc2 = 1.0 - b2.powi(self.t);
        let vars: Vec<Var> = self.vars().into_iter().cloned().collect();
        for (i, var) in vars.iter().enumerate() {
            let g = &grads[i];
            let m = ((&self.m[i] * b1)? + (g * (1.0 - b1))?)?;
            let v = ((&self.v[i] * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let upd = ((&m * (lr / bc1))? / ((&v * (1.0 / bc2))?.sqrt()? + eps)?)?;
            let newp = (var.as_tensor().detach() - upd)?;
            var.set(&newp)?;
            self.m[i] = m;
            self.v[i] = v;
        }
        Ok(())
    }

    /// Double-backward FVP setup: builds grad of KL (Gaussian, fixed std=1, mean over batch)
    /// *with graph* (requires CANDLE_GRAD_DO_NOT_DETACH=1 in this thread). Returns the grad
    /// tensors (first-order, graph attached) in vars() order.
    pub fn kl_grad_graph(&self, x: &Tensor) -> Result<Vec<Tensor>> {
        let mu = self.forward(x)?;
        let mu_old = mu.detach();
        let n = x.dims()[0] as f64;
        let kl = ((mu - mu_old)?.sqr()?.sum_all()? * (0.5 / n))?;
        let g = kl.backward()?;
        self.vars().iter().map(|v| Ok(g.get(v.as_tensor()).unwrap().clone())).collect()
    }

    /// One FVP given the graph-attached grads: H v = d/dθ (g(θ) · v).
    pub fn fvp(&self, kl_grads: &[Tensor], v: &[Tensor]) -> Result<Vec<Tensor>> {
        let mut gv = (&kl_grads[0] * &v[0])?.sum_all()?;
        for i in 1..v.len() {
            gv = (gv + (&kl_grads[i] * &v[i])?.sum_all()?)?;
        }
        let h = gv.backward()?;
        self.vars()
            .iter()
            .map(|var| {
                Ok(h.get(var.as_tensor()).cloned().unwrap_or(var.as_tensor().zeros_like()?))
            })
            .collect()
    }
}
