//! # mgail
//!
//! Imitation learning from a few expert demonstrations and many cheap
//! non-expert ones: GAIL and its non-expert-aware variants (U-, V-, M- and
//! MM-GAIL) on the Gymnasium-v5 MuJoCo locomotion tasks.
//!
//! The modules follow the pipeline, and dependencies point one way:
//! - [`mod@env`]: environments (MuJoCo tasks identical to Gymnasium 1.4.0's v5
//!   versions, and Pendulum-v1), with seeded resets and exact state get/set.
//! - [`plot`]: SVG figures.
//! - [`rl`]: Gaussian policy, value function, GAE, TRPO, rollouts.
//! - [`nn`]: small MLPs (forward, backward, R-op) and Adam.
//! - [`data`]: demonstration datasets and their .npz files.
//! - [`eval`]: the paper's metrics (total and final return, mean ± SE).
//! - [`experiment`]: pipelines over the stages, and their reports (the demo).
//! - [`il`]: the GAIL family: discriminator, methods, adversarial loop.
//! - [`io`]: atomic file writes.
//! - [`config`]: partial TOML tables overlaid on task defaults.
//! - [`rng`]: the seeded generators every random draw comes from.
//! - [`run`]: the run machinery: one run directory and one driver loop for
//!   every trainer.
//!
//! ```no_run
//! use mgail::{env, rng};
//! let mut hopper = env::make("Hopper-v5")?;
//! let mut rng = rng::from_seed(0);
//! let obs = hopper.reset(&mut rng);
//! let step = hopper.step(&vec![0.0; hopper.spec().action_dim()])?;
//! assert_eq!(obs.len(), step.obs.len());
//! # Ok::<(), env::EnvError>(())
//! ```

#![deny(missing_docs)]
// Checks are written `!(x > 0.0)` on purpose: unlike `x <= 0.0`, they also
// reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod config;
pub mod data;
pub mod env;
pub mod eval;
pub mod experiment;
pub mod il;
pub mod io;
pub mod nn;
pub mod plot;
pub mod reference;
pub mod rl;
pub mod rng;
pub mod run;

/// mgail's version, recorded in every file it writes.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
