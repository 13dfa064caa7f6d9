//! Offline baselines for imperfect demonstrations (issue #19): methods that
//! learn the policy from the datasets alone, without stepping the
//! environment, from exactly the GAIL family's data (D_E and the sets D_N,
//! no labels beyond which set a row came from).
//!
//! - **BC**: the Gaussian policy fitted to D_E by maximum likelihood;
//!   **BC-all** the same on the union D_U = D_E ∪ D_N.
//! - **DWBC** ([`dwbc`]): BC weighted by a positive-unlabelled discriminator
//!   of D_E against D_U that also sees log π.
//! - **ISW-BC** ([`cost`]): BC on D_U weighted by the density ratio ρ_E/ρ_U
//!   of an expert-vs-union classifier.
//! - **DemoDICE** ([`demodice`]): BC on D_U weighted by the occupancy
//!   ratio of a KL-regularised distribution-matching dual.
//!
//! All share one policy loss ([`nll::weighted_nll`]) and one trainer
//! ([`OfflineTrainer`]), which [`crate::run::drive`] runs; [`run::run`] is
//! the whole run from data files to `summary.json`.

pub mod config;
pub mod cost;
pub mod critic;
pub mod demodice;
pub mod dwbc;
#[cfg(test)]
mod invariants;
pub mod nll;
pub mod normalize;
pub mod run;
pub mod trainer;

pub use config::{IswBcConfig, OfflineConfig};
pub use trainer::{OfflineError, OfflineStats, OfflineTrainer};

use serde::{Deserialize, Serialize};

/// An offline method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum OfflineMethod {
    /// Behavioural cloning on D_E.
    Bc,
    /// Behavioural cloning on D_E ∪ D_N.
    BcAll,
    /// Discriminator-weighted BC (Xu et al., 2022).
    Dwbc,
    /// Importance-sampling-weighted BC (Li et al., 2023).
    IswBc,
    /// DemoDICE (Kim et al., 2022).
    Demodice,
}

impl OfflineMethod {
    /// Every method.
    pub const ALL: [OfflineMethod; 5] =
        [OfflineMethod::Bc, OfflineMethod::BcAll, OfflineMethod::Dwbc, OfflineMethod::IswBc, OfflineMethod::Demodice];

    /// The spelling of configs and the command line (`isw-bc`).
    pub fn name(self) -> &'static str {
        match self {
            OfflineMethod::Bc => "bc",
            OfflineMethod::BcAll => "bc-all",
            OfflineMethod::Dwbc => "dwbc",
            OfflineMethod::IswBc => "isw-bc",
            OfflineMethod::Demodice => "demodice",
        }
    }

    /// The name in tables (`ISW-BC`).
    pub fn label(self) -> &'static str {
        match self {
            OfflineMethod::Bc => "BC",
            OfflineMethod::BcAll => "BC-all",
            OfflineMethod::Dwbc => "DWBC",
            OfflineMethod::IswBc => "ISW-BC",
            OfflineMethod::Demodice => "DemoDICE",
        }
    }

    /// The part of a grid cell's id that names the method (`iswbc`):
    /// fixed, since cell ids contain it.
    pub fn slug(self) -> &'static str {
        match self {
            OfflineMethod::Bc => "bc",
            OfflineMethod::BcAll => "bcall",
            OfflineMethod::Dwbc => "dwbc",
            OfflineMethod::IswBc => "iswbc",
            OfflineMethod::Demodice => "demodice",
        }
    }

    /// Whether the method uses the non-expert sets.
    pub fn uses_non_experts(self) -> bool {
        self != OfflineMethod::Bc
    }
}

impl std::fmt::Display for OfflineMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The logistic function 1/(1 + e^{−x}).
pub fn sigmoid(x: f64) -> f64 {
    if x >= 0.0 { 1.0 / (1.0 + (-x).exp()) } else { x.exp() / (1.0 + x.exp()) }
}
