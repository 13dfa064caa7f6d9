//! Reset noise from a numpy generator: the environment's `np_random`, so
//! that `reset(seed=s)` draws Gymnasium's initial state bit for bit
//! (numpy's `SeedSequence` → PCG64 → `random` / `standard_normal`, the
//! same calls that Gymnasium's `reset_model` makes, in the same order).

use mgail::env::ResetNoise;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;

/// A [`ResetNoise`] that calls a `numpy.random.Generator`. It takes the
/// GIL for each call, so that a reset may run on a Rust thread; the first
/// Python error is kept (the draws after it are NaN) and raised by
/// [`NumpyNoise::finish`].
pub(crate) struct NumpyNoise<'a> {
    generator: &'a Py<PyAny>,
    error: Option<PyErr>,
}

impl<'a> NumpyNoise<'a> {
    pub(crate) fn new(generator: &'a Py<PyAny>) -> Self {
        Self { generator, error: None }
    }

    /// The generator's error, if a call failed.
    pub(crate) fn finish(self) -> PyResult<()> {
        self.error.map_or(Ok(()), Err)
    }

    fn fill(&mut self, method: &str, out: &mut [f64]) {
        if self.error.is_some() {
            out.fill(f64::NAN);
            return;
        }
        let result = Python::attach(|py| -> PyResult<()> {
            let values = self.generator.bind(py).call_method1(method, (out.len(),))?;
            let values: PyReadonlyArray1<'_, f64> = values.extract()?;
            out.copy_from_slice(values.as_slice()?);
            Ok(())
        });
        if let Err(e) = result {
            out.fill(f64::NAN);
            self.error = Some(e);
        }
    }
}

impl ResetNoise for NumpyNoise<'_> {
    fn uniform01(&mut self) -> f64 {
        let mut x = [0.0];
        self.fill("random", &mut x);
        x[0]
    }

    fn standard_normal(&mut self) -> f64 {
        let mut x = [0.0];
        self.fill("standard_normal", &mut x);
        x[0]
    }

    fn fill_uniform01(&mut self, out: &mut [f64]) {
        self.fill("random", out);
    }

    fn fill_standard_normal(&mut self, out: &mut [f64]) {
        self.fill("standard_normal", out);
    }
}
