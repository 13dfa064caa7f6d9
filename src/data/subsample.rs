//! Expert demonstrations of size N from full expert trajectories (paper,
//! Appendix D): N < 1000 as N/50 non-overlapping sub-trajectories of 50
//! consecutive transitions; larger N as whole trajectories (the last one
//! cut so that N is exact).

use rand::RngExt;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::{Arrays, DataError, Dataset};
use crate::rng;

/// How expert demonstrations are cut from trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SubsampleConfig {
    /// Length of a sub-trajectory, 1 to 1 000 000.
    pub subtrajectory_length: usize,
    /// N from which whole trajectories are used instead of sub-trajectories.
    pub whole_trajectories_from: usize,
    /// Attempts at placing a sub-trajectory before giving up, 1 to 10⁹.
    pub max_attempts: usize,
}

impl crate::config::Validate for SubsampleConfig {
    fn check(&self, c: &mut crate::config::Checks) {
        c.count("subtrajectory_length", self.subtrajectory_length as u64, 1, 1_000_000);
        c.count("whole_trajectories_from", self.whole_trajectories_from as u64, 0, u64::MAX);
        c.count("max_attempts", self.max_attempts as u64, 1, 1_000_000_000);
    }
}

impl Default for SubsampleConfig {
    /// The paper's: sub-trajectories of 50 below N = 1000.
    fn default() -> Self {
        Self { subtrajectory_length: 50, whole_trajectories_from: 1000, max_attempts: 100_000 }
    }
}

/// One piece taken from the source: `length` transitions of source
/// episode `episode` from its row `start` (relative to the episode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Piece {
    /// Source episode id.
    pub episode: i64,
    /// First transition, counted from the episode's start.
    pub start: usize,
    /// Transitions.
    pub length: usize,
}

/// Chooses the pieces that make `n` demonstrations from `source`.
pub fn choose_pieces(source: &Dataset, n: usize, config: &SubsampleConfig, seed: u64) -> Result<Vec<Piece>, DataError> {
    let bad = |message: String| DataError::Invalid { field: "n".into(), message };
    if n == 0 {
        return Err(bad("must be at least 1".into()));
    }
    if n > source.len() {
        return Err(bad(format!("{n} demonstrations asked from {} transitions", source.len())));
    }
    let episodes = source.episodes();
    let mut rng = rng::derive(seed, 0);
    if n < config.whole_trajectories_from {
        let len = config.subtrajectory_length;
        if len == 0 || !n.is_multiple_of(len) {
            return Err(bad(format!("{n} is not a multiple of the sub-trajectory length {len}")));
        }
        let candidates: Vec<&(i64, std::ops::Range<usize>)> = episodes.iter().filter(|(_, r)| r.len() >= len).collect();
        if candidates.is_empty() {
            return Err(bad(format!("no trajectory has {len} transitions")));
        }
        let mut pieces: Vec<Piece> = Vec::new();
        let mut attempts = 0;
        while pieces.len() < n / len {
            attempts += 1;
            if attempts > config.max_attempts {
                return Err(bad(format!("could not place {} non-overlapping pieces of {len}", n / len)));
            }
            let (episode, rows) = candidates[rng.random_range(0..candidates.len())];
            let start = rng.random_range(0..=rows.len() - len);
            let overlaps = pieces.iter().any(|p| p.episode == *episode && p.start < start + len && start < p.start + p.length);
            if !overlaps {
                pieces.push(Piece { episode: *episode, start, length: len });
            }
        }
        Ok(pieces)
    } else {
        let mut order: Vec<&(i64, std::ops::Range<usize>)> = episodes.iter().collect();
        order.shuffle(&mut rng);
        let mut pieces = Vec::new();
        let mut left = n;
        for (episode, rows) in order {
            if left == 0 {
                break;
            }
            let length = rows.len().min(left);
            pieces.push(Piece { episode: *episode, start: 0, length });
            left -= length;
        }
        Ok(pieces)
    }
}

/// The arrays of `pieces` of `source`, each piece a new episode (ids 0, 1,
/// ...). A piece keeps the source's end flags only where it ends where its
/// episode ended.
pub fn extract(source: &Dataset, pieces: &[Piece]) -> Arrays {
    let episodes = source.episodes();
    let (d, k) = (source.obs_dim(), source.act_dim());
    let mut a = Arrays { obs_dim: d, act_dim: k, ..Arrays::default() };
    for (new_id, p) in pieces.iter().enumerate() {
        let rows = &episodes.iter().find(|(e, _)| *e == p.episode).expect("piece of a known episode").1;
        for t in rows.start + p.start..rows.start + p.start + p.length {
            let ends_episode = t + 1 == rows.end;
            a.observations.extend_from_slice(source.obs(t));
            a.actions.extend_from_slice(source.action(t));
            a.rewards.push(source.rewards[t]);
            a.next_observations.extend_from_slice(&source.next_observations[t * d..(t + 1) * d]);
            a.terminated.push(ends_episode && source.terminated[t]);
            a.truncated.push(ends_episode && source.truncated[t]);
            a.episode_id.push(new_id as i64);
        }
    }
    a
}

/// The held-out part of `source` for demonstrations cut from it: the
/// `(observations, actions)` of every source episode that none of `pieces`
/// comes from (row-major, `n × obs_dim` and `n × act_dim`; empty when every
/// episode was used). Data that never trained the discriminator, for
/// measuring how well it tells experts from agents.
pub fn held_out(source: &Dataset, pieces: &[Piece]) -> (Vec<f64>, Vec<f64>) {
    let used: std::collections::BTreeSet<i64> = pieces.iter().map(|p| p.episode).collect();
    let (mut obs, mut actions) = (Vec::new(), Vec::new());
    for (episode, rows) in source.episodes() {
        if !used.contains(&episode) {
            for t in rows {
                obs.extend_from_slice(source.obs(t));
                actions.extend_from_slice(source.action(t));
            }
        }
    }
    (obs, actions)
}

/// The held-out expert data for `demos` (a set this module cut, its
/// metadata naming its pieces and its parent's SHA-256) from their parent
/// `trajectories`, whose file has SHA-256 `trajectories_sha256`.
///
/// # Errors
/// [`DataError::Invalid`] if `demos` names no pieces or another parent.
pub fn held_out_for(demos: &Dataset, trajectories: &Dataset, trajectories_sha256: &str) -> Result<(Vec<f64>, Vec<f64>), DataError> {
    let bad = |field: &str, message: String| DataError::Invalid { field: field.into(), message };
    let parent = demos.meta.sampling.get("parent_sha256").and_then(|v| v.as_str());
    if parent != Some(trajectories_sha256) {
        return Err(bad(
            "sampling.parent_sha256",
            format!("the demonstrations were cut from {parent:?}, not from the trajectories given (SHA-256 {trajectories_sha256})"),
        ));
    }
    let pieces: Vec<Piece> = demos
        .meta
        .sampling
        .get("pieces")
        .cloned()
        .ok_or_else(|| bad("sampling.pieces", "missing: the demonstrations do not say which trajectories they use".into()))
        .and_then(|v| serde_json::from_value(v).map_err(|e| bad("sampling.pieces", e.to_string())))?;
    Ok(held_out(trajectories, &pieces))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::collect::{Budget, collect};
    use crate::data::dataset::tests::meta;
    use crate::rl::GaussianPolicy;

    fn source() -> Dataset {
        let p = GaussianPolicy::new(3, &[8], 1, 0.0, &mut rng::from_seed(0));
        Dataset::new(meta("Pendulum-v1"), collect(&p, "Pendulum-v1", Budget::Episodes(4), true, 2).unwrap()).unwrap()
    }

    #[test]
    fn subtrajectories_are_contiguous_non_overlapping_and_exact() {
        let src = source();
        for n in [100, 300, 500] {
            let pieces = choose_pieces(&src, n, &SubsampleConfig::default(), 7).unwrap();
            assert_eq!(pieces.len(), n / 50);
            let demo = Dataset::new(meta("Pendulum-v1"), extract(&src, &pieces)).unwrap();
            assert_eq!(demo.len(), n);
            for (i, p) in pieces.iter().enumerate() {
                assert_eq!(p.length, 50);
                for q in &pieces[i + 1..] {
                    assert!(p.episode != q.episode || p.start + 50 <= q.start || q.start + 50 <= p.start, "{p:?} overlaps {q:?}");
                }
            }
            // Each piece is a real stretch of its source episode.
            let eps = src.episodes();
            for (j, (_, rows)) in demo.episodes().iter().enumerate() {
                let p = pieces[j];
                let src_rows = &eps.iter().find(|(e, _)| *e == p.episode).unwrap().1;
                let s0 = src_rows.start + p.start;
                assert_eq!(&demo.observations[rows.start * 3..rows.end * 3], &src.observations[s0 * 3..(s0 + 50) * 3]);
            }
        }
        assert_eq!(
            choose_pieces(&src, 300, &SubsampleConfig::default(), 7).unwrap(),
            choose_pieces(&src, 300, &SubsampleConfig::default(), 7).unwrap()
        );
        assert_ne!(
            choose_pieces(&src, 300, &SubsampleConfig::default(), 7).unwrap(),
            choose_pieces(&src, 300, &SubsampleConfig::default(), 8).unwrap()
        );
    }

    #[test]
    fn whole_trajectories_make_n_exactly() {
        let src = source(); // 4 episodes of 200
        let config = SubsampleConfig { whole_trajectories_from: 100, ..SubsampleConfig::default() };
        let pieces = choose_pieces(&src, 450, &config, 1).unwrap();
        assert_eq!(pieces.iter().map(|p| p.length).collect::<Vec<_>>(), vec![200, 200, 50]);
        let demo = Dataset::new(meta("Pendulum-v1"), extract(&src, &pieces)).unwrap();
        assert_eq!(demo.len(), 450);
        assert!(demo.truncated[199] && !demo.truncated[449], "a cut trajectory loses its end flag");
    }

    #[test]
    fn held_out_rows_are_the_episodes_no_piece_uses() {
        let src = source(); // 4 episodes of 200
        let pieces = [Piece { episode: 2, start: 10, length: 50 }, Piece { episode: 0, start: 0, length: 50 }];
        let (obs, actions) = held_out(&src, &pieces);
        assert_eq!((obs.len(), actions.len()), (400 * 3, 400));
        assert_eq!(&obs[..600], &src.observations[200 * 3..400 * 3], "episode 1 whole");
        assert_eq!(&actions[200..], &src.actions[600..800], "then episode 3");
        let all: Vec<Piece> = (0..4).map(|e| Piece { episode: e, start: 0, length: 1 }).collect();
        assert!(held_out(&src, &all).0.is_empty());
    }

    #[test]
    fn impossible_requests_are_errors() {
        let src = source();
        let c = SubsampleConfig::default();
        assert!(choose_pieces(&src, 120, &c, 0).unwrap_err().to_string().contains("multiple"));
        assert!(choose_pieces(&src, 5000, &c, 0).is_err());
        let tight = SubsampleConfig { subtrajectory_length: 200, max_attempts: 1000, ..c };
        assert!(choose_pieces(&src, 800, &tight, 0).is_ok(), "four pieces of 200 fill four episodes exactly");
        assert!(choose_pieces(&src, 600, &SubsampleConfig { subtrajectory_length: 150, max_attempts: 1000, ..c }, 0).is_ok());
    }
}
