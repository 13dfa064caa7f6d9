//! The methods of the paper as data: which class each data source is
//! labelled with, with which weight, and which classes the reward's
//! denominator keeps. One discriminator and one training loop serve them
//! all.

use serde::{Deserialize, Serialize};

use super::classes::Class;
use crate::config::ConfigError;

/// An imitation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// GAIL: expert vs agent; non-expert data, if given, is only logged.
    Gail,
    /// U-GAIL (eq. 10): non-expert samples count as expert, weight λ.
    UGail,
    /// V-GAIL (eq. 11): non-expert samples count as agent, weight λ.
    VGail,
    /// M-GAIL (eq. 5, 8): a class per non-expert set with weight λ in the
    /// softmax and the loss; reward from F vs H only.
    MGail,
    /// MM-GAIL (eq. 9): as M-GAIL, with ω·e^g kept in the reward.
    MmGail,
    /// PU-GAIL (Xu & Denil, *Positive-Unlabeled Reward Learning*): D_E
    /// positive, the agent's samples and the non-expert sets (weight λ)
    /// unlabelled, with an expert share η in the unlabelled data
    /// ([`super::pu`]); GAIL's reward.
    PuGail,
}

impl Method {
    /// Every method: the paper's, in its order, then PU-GAIL.
    pub const ALL: [Method; 6] = [Method::Gail, Method::UGail, Method::VGail, Method::MGail, Method::MmGail, Method::PuGail];

    /// The spelling of configs and the command line (`m-gail`), as serde
    /// and clap write it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Gail => "gail",
            Method::UGail => "u-gail",
            Method::VGail => "v-gail",
            Method::MGail => "m-gail",
            Method::MmGail => "mm-gail",
            Method::PuGail => "pu-gail",
        }
    }

    /// The paper's name (`M-GAIL`), for tables, figures and messages.
    pub fn label(self) -> &'static str {
        match self {
            Method::Gail => "GAIL",
            Method::UGail => "U-GAIL",
            Method::VGail => "V-GAIL",
            Method::MGail => "M-GAIL",
            Method::MmGail => "MM-GAIL",
            Method::PuGail => "PU-GAIL",
        }
    }

    /// The part of a grid cell's id that names the method (`mgail`):
    /// fixed, since committed cell ids contain it.
    pub fn slug(self) -> &'static str {
        match self {
            Method::Gail => "gail",
            Method::UGail => "ugail",
            Method::VGail => "vgail",
            Method::MGail => "mgail",
            Method::MmGail => "mmgail",
            Method::PuGail => "pugail",
        }
    }

    /// Whether the method reads `setting` of its [`MethodConfig`]: λ all
    /// but GAIL, ω MM-GAIL, η PU-GAIL. A command line's flag or a Python
    /// keyword for a setting the method does not read is refused: it would
    /// change no number, yet be recorded in the run's config (and a resume
    /// without it refused).
    pub fn reads(self, setting: MethodSetting) -> bool {
        match setting {
            MethodSetting::Lambda => self != Method::Gail,
            MethodSetting::Omega => self == Method::MmGail,
            MethodSetting::Eta => self == Method::PuGail,
        }
    }

    /// The refusal of `setting`, given as `given` (`--omega`, `omega`),
    /// when the method does not read it ([`Method::reads`]).
    pub fn refuse_unread(self, setting: MethodSetting, given: &str) -> Option<String> {
        let why = match setting {
            MethodSetting::Lambda => "GAIL has no λ",
            MethodSetting::Omega => "ω is MM-GAIL's",
            MethodSetting::Eta => "η is PU-GAIL's",
        };
        (!self.reads(setting)).then(|| format!("{given} does not apply to {self}: {why}"))
    }
}

/// The [`MethodConfig`] settings that only some methods read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodSetting {
    /// λ.
    Lambda,
    /// ω.
    Omega,
    /// η.
    Eta,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// A method with its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MethodConfig {
    /// The method.
    pub method: Method,
    /// λ of every non-expert set (unless `lambdas` is given). Range
    /// [0, 1000].
    pub lambda: f64,
    /// λ per non-expert set, in the order the sets are given, each in
    /// [0, 1000].
    pub lambdas: Option<Vec<f64>>,
    /// ω of MM-GAIL's reward (ignored by the other methods). Range [0, 1),
    /// and (0, 1) for MM-GAIL.
    pub omega: f64,
    /// PU-GAIL's η: the expert share assumed in the unlabelled data
    /// (ignored by the other methods). Range (0, 1) with the prior
    /// weighting, [0, 1) with the balanced one, where η = 0 and λ = 0 is
    /// GAIL.
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub eta: f64,
    /// PU-GAIL's β ≥ 0: how far below zero the estimated non-expert risk
    /// may go before it is clamped (0: the non-negative estimator).
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub beta: f64,
    /// PU-GAIL's class weights: `prior` (the paper's, η on the positive
    /// term; the default) or `balanced` (GAIL's equal weights, for which
    /// η = 0 and λ = 0 is GAIL). Ignored by the other methods.
    #[serde(default, skip_serializing_if = "crate::config::is_default")]
    pub pu_weighting: super::pu::PuWeighting,
}

impl Default for MethodConfig {
    fn default() -> Self {
        Self::paper(Method::MGail)
    }
}

impl crate::config::Validate for MethodConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        use crate::config::Bound::{Closed, Open};
        c.real("lambda", self.lambda, Closed(0.0), Closed(MAX_LAMBDA));
        for (j, &l) in self.lambdas.iter().flatten().enumerate() {
            c.real(&format!("lambdas[{j}]"), l, Closed(0.0), Closed(MAX_LAMBDA));
        }
        c.real("omega", self.omega, Closed(0.0), Open(1.0));
        c.real("eta", self.eta, Closed(0.0), Open(1.0));
        c.real("beta", self.beta, Closed(0.0), Closed(MAX_LAMBDA));
        if self.method == Method::PuGail && self.pu_weighting == super::pu::PuWeighting::Prior {
            let must = "above 0 with PU-GAIL's prior weighting (it weights the expert term by η; pu_weighting = \"balanced\" allows η = 0)";
            c.require("eta", self.eta, self.eta > 0.0, must);
        }
    }
}

/// Largest class weight λ (the paper's are 0.01 to 1).
pub const MAX_LAMBDA: f64 = 1000.0;

impl MethodConfig {
    /// The paper's chosen settings (section 6): U- and V-GAIL λ = 0.01,
    /// M-GAIL λ = 0.5, MM-GAIL λ = 0.5 and ω = 0.01; PU-GAIL (ours, see
    /// docs/baselines.md) λ = 0.5, η = 0.25, β = 0 with the paper's class
    /// weights.
    pub fn paper(method: Method) -> Self {
        let lambda = match method {
            Method::Gail => 0.0,
            Method::UGail | Method::VGail => 0.01,
            Method::MGail | Method::MmGail | Method::PuGail => 0.5,
        };
        let eta = if method == Method::PuGail { 0.25 } else { 0.0 };
        Self { method, lambda, lambdas: None, omega: 0.01, eta, beta: 0.0, pu_weighting: super::pu::PuWeighting::Prior }
    }

    /// PU-GAIL's prior, `None` for the methods of the softmax loss.
    pub fn pu_prior(&self) -> Option<super::pu::PuPrior> {
        (self.method == Method::PuGail).then_some(super::pu::PuPrior { eta: self.eta, beta: self.beta, weighting: self.pu_weighting })
    }

    /// λ of non-expert set j.
    pub fn lambda_of(&self, j: usize) -> f64 {
        self.lambdas.as_ref().and_then(|l| l.get(j)).copied().unwrap_or(self.lambda)
    }

    /// Checks the weights for `sets` non-expert sets (the first problem
    /// found, naming its field).
    pub fn validate(&self, sets: usize) -> Result<(), ConfigError> {
        self.first_problem(sets).map_or(Ok(()), |p| Err(ConfigError { problems: vec![p] }))
    }

    fn first_problem(&self, sets: usize) -> Option<String> {
        if let Some(l) = &self.lambdas
            && l.len() != sets
        {
            return Some(format!("`method.lambdas` has {} values for {sets} non-expert sets", l.len()));
        }
        for j in 0..sets {
            let l = self.lambda_of(j);
            if !(l >= 0.0 && l.is_finite()) {
                return Some(format!("`method.lambda` of non-expert set {j} = {l}: must be finite and ≥ 0"));
            }
        }
        if self.method == Method::MmGail {
            if !(self.omega > 0.0 && self.omega < 1.0) {
                return Some(format!("`method.omega` = {}: MM-GAIL needs 0 < ω < 1", self.omega));
            }
            // With λ = 0 the class is absent from training, and its
            // untrained g would still enter the reward through ω.
            if let Some(j) = (0..sets).find(|&j| self.lambda_of(j) <= 0.0) {
                let field = if self.lambdas.is_some() { format!("method.lambdas[{j}]") } else { "method.lambda".into() };
                return Some(format!("`{field}` = {}: MM-GAIL needs λ > 0 for every non-expert set", self.lambda_of(j)));
            }
        }
        None
    }

    /// Weights of the non-expert classes in the discriminator's softmax
    /// (λ_j for M- and MM-GAIL, 0 = absent otherwise), one per output g_j.
    pub fn class_weights(&self, outputs_g: usize) -> Vec<f64> {
        (0..outputs_g)
            .map(|j| match self.method {
                Method::MGail | Method::MmGail => self.lambda_of(j),
                _ => 0.0,
            })
            .collect()
    }

    /// Weights of the non-expert classes in the reward's denominator.
    pub fn reward_weights(&self, outputs_g: usize) -> Vec<f64> {
        (0..outputs_g).map(|_| if self.method == Method::MmGail { self.omega } else { 0.0 }).collect()
    }

    /// The class non-expert set j is labelled with and the weight of its
    /// term in the loss (0: not trained on, only logged).
    pub fn non_expert_target(&self, j: usize) -> (Class, f64) {
        let l = self.lambda_of(j);
        match self.method {
            Method::Gail => (Class::Expert, 0.0),
            Method::UGail => (Class::Expert, l),
            // PU-GAIL's unlabelled rows take the binary loss's agent class.
            Method::VGail | Method::PuGail => (Class::Agent, l),
            Method::MGail | Method::MmGail => (Class::NonExpert(j), l),
        }
    }
}

#[cfg(test)]
mod names {
    use super::*;

    #[test]
    fn each_setting_is_read_by_its_methods_only() {
        let readers = |setting| Method::ALL.into_iter().filter(|m| m.reads(setting)).collect::<Vec<_>>();
        assert_eq!(readers(MethodSetting::Lambda), [Method::UGail, Method::VGail, Method::MGail, Method::MmGail, Method::PuGail]);
        assert_eq!(readers(MethodSetting::Omega), [Method::MmGail]);
        assert_eq!(readers(MethodSetting::Eta), [Method::PuGail]);
        assert_eq!(
            Method::MGail.refuse_unread(MethodSetting::Omega, "--omega").unwrap(),
            "--omega does not apply to M-GAIL: ω is MM-GAIL's"
        );
        assert_eq!(Method::MmGail.refuse_unread(MethodSetting::Omega, "--omega"), None);
    }

    /// The names agree with serde's and clap's spellings, which read them.
    #[test]
    fn one_spelling_per_method() {
        for m in Method::ALL {
            assert_eq!(serde_json::to_string(&m).unwrap(), format!("\"{}\"", m.name()));
            assert_eq!(<Method as clap::ValueEnum>::from_str(m.name(), false).unwrap(), m);
            assert_eq!(m.slug(), m.name().replace('-', ""));
            assert_eq!(m.label(), m.name().to_uppercase());
        }
    }
}

#[cfg(test)]
mod pu_settings {
    use super::*;
    use crate::il::pu::PuWeighting;

    /// A PU-GAIL config without `pu_weighting` means the prior weighting,
    /// however it is read; the other methods' configs serialize as before
    /// the field (so their grid cells keep their ids).
    #[test]
    fn a_missing_weighting_is_the_prior_and_other_methods_do_not_write_it() {
        let read: MethodConfig = toml::from_str("method = \"pu-gail\"\nlambda = 0.5\nomega = 0.01\neta = 0.25\n").unwrap();
        assert_eq!(read.pu_weighting, PuWeighting::Prior);
        assert_eq!(read, MethodConfig::paper(Method::PuGail));
        for m in Method::ALL {
            let text = toml::to_string(&MethodConfig::paper(m)).unwrap();
            assert!(!text.contains("pu_weighting"), "{m:?}: {text}");
        }
        let balanced = MethodConfig { pu_weighting: PuWeighting::Balanced, ..MethodConfig::paper(Method::PuGail) };
        assert!(toml::to_string(&balanced).unwrap().contains("pu_weighting = \"balanced\""));
    }

    /// The prior weighting needs η > 0 (its expert term has weight η).
    #[test]
    fn the_prior_weighting_refuses_eta_zero() {
        use crate::config::Validate;
        let zero = MethodConfig { eta: 0.0, ..MethodConfig::paper(Method::PuGail) };
        let e = Validate::validate(&zero).unwrap_err().to_string();
        assert!(e.contains("`eta` = 0") && e.contains("balanced"), "{e}");
        assert!(Validate::validate(&MethodConfig { pu_weighting: PuWeighting::Balanced, ..zero.clone() }).is_ok());
        // η is ignored by the other methods.
        assert!(Validate::validate(&MethodConfig::paper(Method::MGail)).is_ok());
    }
}
