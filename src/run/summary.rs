//! `summary.json`: what a finished run reports, the same for every trainer
//! whose policy is evaluated along the way.

use serde::{Deserialize, Serialize};

use crate::eval::{FinalReturn, final_return, mean_se, total_return};

/// The dedicated evaluation of a run's last policy (episodes of their own,
/// apart from the periodic evaluations').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalEvaluation {
    /// Mean return.
    pub mean: f64,
    /// Standard error of the mean (sample standard deviation / √episodes).
    pub se: f64,
    /// Episodes.
    pub episodes: usize,
}

/// What a finished run reports (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// `(iteration, mean evaluation return)`.
    pub curve: Vec<(u64, f64)>,
    /// Area under the learning curve per iteration.
    pub total_return: f64,
    /// Mean of the last evaluations.
    pub final_return: FinalReturn,
    /// The dedicated final evaluation, if the config asks for one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_evaluation: Option<FinalEvaluation>,
}

impl RunSummary {
    /// The summary of a run of `iterations` whose evaluations are `curve`
    /// (with row 0, the evaluation before training), and the returns of
    /// its dedicated final evaluation, if any.
    pub fn new(curve: Vec<(u64, f64)>, iterations: u64, final_returns: Option<&[f64]>) -> Self {
        let final_evaluation = final_returns.map(|r| {
            let (mean, se) = mean_se(r);
            FinalEvaluation { mean, se, episodes: r.len() }
        });
        Self {
            total_return: total_return(&curve).expect("row 0 is there"),
            final_return: final_return(&curve, iterations).expect("row 0 is there"),
            curve,
            final_evaluation,
        }
    }
}
