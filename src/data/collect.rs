//! Collecting transitions by rolling out a policy.

use serde::{Deserialize, Serialize};

use super::Arrays;
use crate::env::{self, Env, EnvError};
use crate::nn::Tape;
use crate::rl::GaussianPolicy;
use crate::rng;

/// How much to collect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum Budget {
    /// Exactly this many transitions; the last episode is cut.
    Transitions(usize),
    /// This many complete episodes (each to termination or the time limit).
    Episodes(usize),
    /// Complete episodes until there are at least `episodes` of them and at
    /// least `transitions` transitions in all (so that N demonstrations can
    /// be cut however short some episodes are).
    AtLeast {
        /// Minimum number of episodes.
        episodes: usize,
        /// Minimum number of transitions.
        transitions: usize,
    },
}

/// Tag of the collection's generators: episode i draws from
/// `derive(derive(seed, COLLECT_STREAM), i)`, a family of streams no
/// trainer uses.
const COLLECT_STREAM: u64 = 0x636f_6c6c_6563_7400;

/// Rolls out `policy` on `env_id` (with its exploration noise when
/// `stochastic`) and records every transition. Episode i resets and samples
/// from a generator derived from `(seed, i)`.
pub fn collect(policy: &GaussianPolicy, env_id: &str, budget: Budget, stochastic: bool, seed: u64) -> Result<Arrays, EnvError> {
    collect_in(policy, env::make(env_id)?.as_mut(), budget, stochastic, seed)
}

/// [`collect`] on `env` (any environment, e.g. one made by an
/// [`env::EnvFactory`]).
pub fn collect_in(policy: &GaussianPolicy, env: &mut dyn Env, budget: Budget, stochastic: bool, seed: u64) -> Result<Arrays, EnvError> {
    let spec = env.spec().clone();
    let (d, k) = (spec.obs_dim, spec.action_dim());
    let mut a = Arrays { obs_dim: d, act_dim: k, ..Arrays::default() };
    let mut tape = Tape::default();
    let done = |a: &Arrays, episode: usize| match budget {
        Budget::Transitions(n) => a.rewards.len() >= n,
        Budget::Episodes(n) => episode >= n,
        Budget::AtLeast { episodes, transitions } => episode >= episodes && a.rewards.len() >= transitions,
    };
    let base = rand::Rng::next_u64(&mut rng::derive(seed, COLLECT_STREAM));
    let mut episode = 0usize;
    while !done(&a, episode) {
        let mut r = rng::derive(base, episode as u64);
        let mut obs = env.reset(&mut r);
        let mut steps = 0;
        loop {
            let o32: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
            let action: Vec<f64> = policy.act(&o32, 1, stochastic, &mut r, &mut tape).into_iter().map(f64::from).collect();
            let step = env.step(&action)?;
            steps += 1;
            crate::env::check_step(&spec.id, steps, &step)?;
            a.observations.extend_from_slice(&obs);
            a.actions.extend_from_slice(&action);
            a.rewards.push(step.reward);
            a.next_observations.extend_from_slice(&step.obs);
            a.terminated.push(step.terminated);
            a.truncated.push(step.truncated);
            a.episode_id.push(episode as i64);
            if step.terminated || step.truncated {
                break;
            }
            if matches!(budget, Budget::Transitions(n) if a.rewards.len() >= n) {
                break;
            }
            obs = step.obs;
        }
        episode += 1;
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::{Dataset, dataset::tests::meta};

    #[test]
    fn budgets_are_exact_and_the_data_is_consistent() {
        let p = GaussianPolicy::new(3, &[8], 1, 0.0, &mut rng::from_seed(0));
        let a = collect(&p, "Pendulum-v1", Budget::Transitions(450), true, 1).unwrap();
        assert_eq!(a.rewards.len(), 450);
        let d = Dataset::new(meta("Pendulum-v1"), a.clone()).unwrap();
        assert_eq!(d.episodes().iter().map(|(_, r)| r.len()).collect::<Vec<_>>(), vec![200, 200, 50]);
        assert_eq!(d.complete_episode_returns().len(), 2);
        let e = collect(&p, "Pendulum-v1", Budget::Episodes(2), true, 1).unwrap();
        assert_eq!(e.rewards.len(), 400);
        assert_eq!(e.observations[..], a.observations[..400 * 3], "same seed, same episodes");
        let l = collect(&p, "Pendulum-v1", Budget::AtLeast { episodes: 1, transitions: 401 }, true, 1).unwrap();
        assert_eq!(l.rewards.len(), 600, "whole episodes until 401 transitions");
    }
}
