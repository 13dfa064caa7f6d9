//! The value function V(s): an MLP regressed on λ-returns with Adam.

use rand::seq::SliceRandom;

use crate::nn::{self, AdamConfig, Net, Scratch, Tape};
use crate::rng::SeededRng;

/// A value network with its optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueFunction {
    /// `[obs_dim, hidden..., 1]`, its parameters and Adam state.
    pub net: Net,
}

impl ValueFunction {
    /// A fresh network (output layer scaled by 0.1, zero bias).
    pub fn new(obs_dim: usize, hidden: &[usize], adam: AdamConfig, rng: &mut SeededRng) -> Self {
        Self { net: Net::scalar(obs_dim, hidden, adam, rng) }
    }

    /// V of each observation (`n × obs_dim`).
    pub fn predict(&self, obs: &[f32], n: usize) -> Vec<f64> {
        let mut tape = Tape::default();
        let mut out = Vec::with_capacity(n);
        // Chunks keep the activations small and cache-resident.
        let d = self.net.shape.n_in();
        for (i, chunk) in obs.chunks(512 * d).enumerate() {
            let rows = chunk.len() / d;
            debug_assert!(i * 512 + rows <= n);
            nn::forward(&self.net.shape, &self.net.params, chunk, rows, &mut tape);
            out.extend(tape.output().iter().map(|&v| f64::from(v)));
        }
        out
    }

    /// Mean squared error of the predictions on (`obs`, `targets`).
    pub fn loss(&self, obs: &[f32], targets: &[f64]) -> f64 {
        let v = self.predict(obs, targets.len());
        v.iter().zip(targets).map(|(v, t)| (v - t) * (v - t)).sum::<f64>() / targets.len().max(1) as f64
    }

    /// `epochs` passes of minibatch Adam on the mean squared error
    /// (PyTorch's `MSELoss`, gradient 2(V − target)/B), each pass over a
    /// fresh shuffle drawn from `rng`.
    pub fn fit(&mut self, obs: &[f32], targets: &[f64], epochs: usize, minibatch: usize, rng: &mut SeededRng) {
        let mut fit = Fit::new(targets.len(), epochs, minibatch);
        while fit.step(self, obs, targets, rng) {}
    }
}

/// A [`ValueFunction::fit`] taken one minibatch step at a time, so that
/// whichever thread is free can advance it (the steps are the same, in the
/// same order, whoever runs them).
#[derive(Debug, Clone, Default)]
pub struct Fit {
    order: Vec<usize>,
    epochs_left: usize,
    minibatch: usize,
    /// Start of the next minibatch in `order`; `order.len()` at an epoch's end.
    next: usize,
    tape: Tape<f32>,
    scratch: Scratch<f32>,
    grad: Vec<f32>,
    x: Vec<f32>,
    dy: Vec<f32>,
}

/// Fits are equal when they are at the same step of the same shuffles
/// (the buffers they reuse are not part of it).
impl PartialEq for Fit {
    fn eq(&self, other: &Self) -> bool {
        (&self.order, self.epochs_left, self.minibatch, self.next) == (&other.order, other.epochs_left, other.minibatch, other.next)
    }
}

impl Fit {
    /// A fit of `epochs` passes over `n` samples in minibatches of `minibatch`.
    pub fn new(n: usize, epochs: usize, minibatch: usize) -> Self {
        Self { order: (0..n).collect(), epochs_left: epochs, minibatch: minibatch.max(1), next: n, ..Self::default() }
    }

    /// Whether every step has run.
    pub fn is_done(&self) -> bool {
        self.next >= self.order.len() && self.epochs_left == 0
    }

    /// One Adam step on the next minibatch (an epoch starts with a fresh
    /// shuffle of the previous order, drawn from `rng`); `false` once the
    /// fit is done.
    pub fn step(&mut self, vf: &mut ValueFunction, obs: &[f32], targets: &[f64], rng: &mut SeededRng) -> bool {
        if self.next >= self.order.len() {
            if self.epochs_left == 0 || self.order.is_empty() {
                self.epochs_left = 0;
                return false;
            }
            self.epochs_left -= 1;
            self.order.shuffle(rng);
            self.next = 0;
        }
        let d = vf.net.shape.n_in();
        let end = (self.next + self.minibatch).min(self.order.len());
        let idx = &self.order[self.next..end];
        self.next = end;
        self.x.clear();
        for &i in idx {
            self.x.extend_from_slice(&obs[i * d..(i + 1) * d]);
        }
        nn::forward(&vf.net.shape, &vf.net.params, &self.x, idx.len(), &mut self.tape);
        let scale = 2.0 / idx.len() as f64;
        self.dy.clear();
        self.dy.extend(self.tape.output().iter().zip(idx).map(|(&v, &i)| (scale * (f64::from(v) - targets[i])) as f32));
        self.grad.clear();
        self.grad.resize(vf.net.params.len(), 0.0);
        nn::backward(&vf.net.shape, &vf.net.params, &self.tape, &self.dy, &mut self.grad, None, &mut self.scratch);
        vf.net.adam.step(&mut vf.net.params, &self.grad);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    /// The stepped fit takes the steps of the one-shot loop it replaced (kept
    /// here verbatim): the same parameters, Adam state and generator.
    #[test]
    fn the_stepped_fit_is_the_one_shot_loop() {
        fn one_shot(vf: &mut ValueFunction, obs: &[f32], targets: &[f64], epochs: usize, minibatch: usize, rng: &mut SeededRng) {
            let n = targets.len();
            let d = vf.net.shape.n_in();
            let mut order: Vec<usize> = (0..n).collect();
            let (mut tape, mut scratch) = (Tape::default(), Scratch::default());
            let mut grad = vec![0.0f32; vf.net.params.len()];
            let (mut x, mut dy) = (Vec::new(), Vec::new());
            for _ in 0..epochs {
                order.shuffle(rng);
                for idx in order.chunks(minibatch.max(1)) {
                    x.clear();
                    for &i in idx {
                        x.extend_from_slice(&obs[i * d..(i + 1) * d]);
                    }
                    nn::forward(&vf.net.shape, &vf.net.params, &x, idx.len(), &mut tape);
                    let scale = 2.0 / idx.len() as f64;
                    dy.clear();
                    dy.extend(tape.output().iter().zip(idx).map(|(&v, &i)| (scale * (f64::from(v) - targets[i])) as f32));
                    grad.fill(0.0);
                    nn::backward(&vf.net.shape, &vf.net.params, &tape, &dy, &mut grad, None, &mut scratch);
                    vf.net.adam.step(&mut vf.net.params, &grad);
                }
            }
        }
        for n in [0usize, 1, 37] {
            for (epochs, minibatch) in [(0, 16), (3, 0), (3, 16), (3, 64)] {
                let obs: Vec<f32> = (0..n * 2).map(|i| (i as f32 * 0.31).sin()).collect();
                let targets: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
                let vf = ValueFunction::new(2, &[8], AdamConfig::default(), &mut rng::from_seed(2));
                let (mut a, mut b) = (vf.clone(), vf);
                let (mut ra, mut rb) = (rng::from_seed(3), rng::from_seed(3));
                a.fit(&obs, &targets, epochs, minibatch, &mut ra);
                one_shot(&mut b, &obs, &targets, epochs, minibatch, &mut rb);
                assert_eq!((a, ra), (b, rb), "n = {n}, epochs = {epochs}, minibatch = {minibatch}");
            }
        }
    }

    #[test]
    fn fits_a_smooth_function() {
        let mut g = rng::from_seed(0);
        let mut vf = ValueFunction::new(2, &[32, 32], AdamConfig { lr: 3e-3, ..AdamConfig::default() }, &mut g);
        let n = 512;
        let obs: Vec<f32> = (0..n * 2).map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0).collect();
        let targets: Vec<f64> = obs.chunks(2).map(|o| f64::from(o[0]).sin() * 3.0 + f64::from(o[1])).collect();
        let before = vf.loss(&obs, &targets);
        vf.fit(&obs, &targets, 300, 64, &mut g);
        let after = vf.loss(&obs, &targets);
        assert!(after < 0.01 * before, "loss {before} → {after}");
    }

    #[test]
    fn loss_gradient_matches_finite_differences() {
        // One Adam step with a tiny lr moves the loss by ≈ −lr·Σ|g| (sign
        // steps); check instead the backward pass of the MSE directly.
        let mut g = rng::from_seed(1);
        let vf = ValueFunction::new(3, &[5], AdamConfig::default(), &mut g);
        let obs: Vec<f32> = (0..4 * 3).map(|i| (i as f32 * 0.37).sin()).collect();
        let targets = [0.5, -1.0, 2.0, 0.0];
        let shape = vf.net.shape.clone();
        let p64: Vec<f64> = vf.net.params.iter().map(|&p| f64::from(p)).collect();
        let o64: Vec<f64> = obs.iter().map(|&p| f64::from(p)).collect();
        let loss = |p: &[f64]| {
            let mut t = Tape::default();
            nn::forward(&shape, p, &o64, 4, &mut t);
            t.output().iter().zip(&targets).map(|(v, t)| (v - t) * (v - t)).sum::<f64>() / 4.0
        };
        let mut t = Tape::default();
        nn::forward(&shape, &p64, &o64, 4, &mut t);
        let dy: Vec<f64> = t.output().iter().zip(&targets).map(|(v, t)| 2.0 * (v - t) / 4.0).collect();
        let mut grad = vec![0.0; p64.len()];
        nn::backward(&shape, &p64, &t, &dy, &mut grad, None, &mut Scratch::default());
        for i in 0..p64.len() {
            let (mut a, mut b) = (p64.clone(), p64.clone());
            a[i] += 1e-6;
            b[i] -= 1e-6;
            let fd = (loss(&a) - loss(&b)) / 2e-6;
            assert!((fd - grad[i]).abs() < 1e-7 * (1.0 + fd.abs()), "{i}: {fd} vs {}", grad[i]);
        }
    }
}
