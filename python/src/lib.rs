//! `mgail._mgail`: the Python bindings of the mgail library.
//!
//! Thin by design: every function converts its arguments at the edge,
//! calls the library (with the GIL released around Rust work) and converts
//! the result back. The Python package around it (`python/mgail/`) adds
//! only what must be Python: the `gymnasium.Env` and `VectorEnv`
//! subclasses, which forward to the classes here, and their registration.
//!
//! - [`env`]: one environment ([`env::RawEnv`]), ids and keyword arguments;
//! - [`vector`]: many environments stepped in Rust threads ([`vector::RawVecEnv`]);
//! - [`noise`]: reset noise drawn from the environment's numpy generator;
//! - [`data`]: datasets as numpy arrays;
//! - [`policy`]: policy and discriminator files;
//! - [`pyenv`]: a Gymnasium environment of the user's, stepped by the trainers;
//! - [`train`]: the trainers (the one module that calls the run functions);
//! - [`grid`]: grids (plan, run, status, export, report) and their results as data.

mod data;
mod env;
mod grid;
mod noise;
mod policy;
mod pyenv;
mod train;
mod vector;

use pyo3::prelude::*;

/// The error type raised for invalid values (ids, arguments, arrays, files).
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(e.to_string())
}

#[pymodule]
fn _mgail(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // MuJoCo is loaded from the mujoco wheel (rpath); check it is the
    // pinned build before anything steps it.
    mgail::env::check_mujoco_version().map_err(value_error)?;
    m.add("__version__", mgail::VERSION)?;
    m.add("MUJOCO_VERSION", mgail::env::MUJOCO_VERSION)?;
    env::register(m)?;
    vector::register(m)?;
    data::register(m)?;
    policy::register(m)?;
    train::register(m)?;
    grid::register(m)?;
    Ok(())
}
