//! A network being trained: an MLP's shape, its flat parameters and their
//! Adam state, as every learnt function of mgail but the policy holds them.

use super::{Adam, AdamConfig, MlpShape, Scratch, Tape, backward, forward};
use crate::rng::SeededRng;

/// An MLP with its optimiser.
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    /// Layer sizes.
    pub shape: MlpShape,
    /// Flat parameters.
    pub params: Vec<f32>,
    /// Adam state.
    pub adam: Adam<f32>,
}

impl Net {
    /// A fresh network from `input` features through tanh layers of widths
    /// `hidden` to one linear output (PyTorch-style initialisation, the
    /// output layer scaled by 0.1): value functions and critics.
    pub fn scalar(input: usize, hidden: &[usize], adam: AdamConfig, rng: &mut SeededRng) -> Self {
        let mut sizes = vec![input];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let shape = MlpShape::new(&sizes);
        let params: Vec<f32> = shape.init(0.1, rng);
        let adam = Adam::new(adam, params.len());
        Self { shape, params, adam }
    }

    /// The outputs on `rows` (`n × input`), in one pass.
    pub fn outputs(&self, rows: &[f32]) -> Vec<f64> {
        self.forward(rows).1
    }

    /// The outputs on `rows` with the pass recorded, for [`Net::backprop`].
    pub fn forward(&self, rows: &[f32]) -> (Tape<f32>, Vec<f64>) {
        let n = rows.len() / self.shape.n_in();
        let mut tape = Tape::default();
        forward(&self.shape, &self.params, rows, n, &mut tape);
        let out = tape.output().iter().map(|&x| f64::from(x)).collect();
        (tape, out)
    }

    /// `∂(Σ_i dout_i · f(x_i))/∂θ` of the pass on `tape`, added into `grad`.
    pub fn backprop(&self, tape: &Tape<f32>, dout: &[f64], grad: &mut [f32]) {
        let dy: Vec<f32> = dout.iter().map(|&g| g as f32).collect();
        backward(&self.shape, &self.params, tape, &dy, grad, None, &mut Scratch::default());
    }

    /// One Adam step along `grad`.
    pub fn step(&mut self, grad: &[f32]) {
        self.adam.step(&mut self.params, grad);
    }
}
