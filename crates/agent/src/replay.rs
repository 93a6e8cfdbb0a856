//! Replay of whole episodes, sampled as fixed-length sequences with burn-in (or as whole
//! episodes), so the LSTM embedders are trained on real observation histories.
//!
//! Why whole episodes: an LSTM's hidden state at step t depends on every observation since the
//! episode began. Storing transitions one by one (as MLP SAC does) loses that history. We store
//! each finished episode intact and cut training windows out of it at sampling time. A sampled
//! transition `s` gives a window of `burn_in + train + 1` observation positions:
//!
//! ```text
//! position:  0 .. p-1 | p ........ B-1 | B ............ B+T-1 | B+T
//! content:   padding  | o(s-b)..o(s-1) | o(s) ...... o(s+T-1) | o(s+T)
//!            keep = 0 |    burn-in     |  trained transitions | next obs
//! ```
//!
//! with `b = min(burn_in, s)` real burn-in steps (the window never reaches before the episode
//! start, where the LSTM state is zero as it is when acting) and `p = burn_in − b` padding
//! positions in front, where the LSTM state is held at zero (`keep = 0`). The trained part
//! always starts at position `B = burn_in`, so the heads run on positions `B..=B+T` only.
//! Near the episode end fewer than `T` transitions remain; the rest is padding with
//! `mask = 0`. Transitions are drawn uniformly over all stored transitions (episodes weighted
//! by length). In whole-episode mode (the paper's: a batch of 32 episodes) each sample is one
//! episode from its first step, chosen uniformly over episodes, every step trained.

use std::collections::VecDeque;
use std::io::{Read, Write};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::error::AgentError;

/// One finished episode: `len` transitions, `len + 1` observations.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Observations o0..on, flattened: `(len + 1) * obs_dim` values.
    pub obs: Vec<f32>,
    /// Actions a0..a(n-1) in `[-1, 1]`, flattened: `len * action_dim` values.
    pub actions: Vec<f32>,
    /// Rewards r0..r(n-1): `len` values.
    pub rewards: Vec<f32>,
    /// The last transition ended in a terminal state (no bootstrapping from `on`). A truncated
    /// episode has `terminated == false` and is bootstrapped from its final observation.
    pub terminated: bool,
}

impl Episode {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    /// True for an episode with no transitions.
    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

/// How training windows are cut from episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Windows {
    /// `burn_in` warm-up steps (fewer near the episode start) then `train` trained steps.
    Sequences {
        /// Warm-up steps before the trained ones (not in the loss).
        burn_in: usize,
        /// Trained steps per window.
        train: usize,
    },
    /// Each sample is a whole episode, every step trained.
    WholeEpisodes,
}

/// A batch of training windows, flattened row-major (see the module doc for the layout).
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceBatch {
    /// Number of windows.
    pub batch: usize,
    /// Burn-in positions `B` in front of the trained part (0 for whole episodes).
    pub burn_in: usize,
    /// Trained transitions per window `T` (for whole episodes: the longest in the batch).
    pub steps: usize,
    /// Observations `[batch, B + T + 1, obs_dim]` (zeros on padding).
    pub obs: Vec<f32>,
    /// `[batch, B + T + 1]`: 0 on front padding (the LSTM state stays zero there), else 1.
    pub keep: Vec<f32>,
    /// Actions of the trained transitions `[batch, T, action_dim]`.
    pub actions: Vec<f32>,
    /// `[batch, T]`.
    pub rewards: Vec<f32>,
    /// `[batch, T]`: 0 where the transition ended in a terminal state, else 1.
    pub not_done: Vec<f32>,
    /// `[batch, T]`: 1 on real transitions, 0 on padding past the episode end.
    pub mask: Vec<f32>,
}

impl SequenceBatch {
    /// Observation positions per window, `B + T + 1`.
    pub fn positions(&self) -> usize {
        self.burn_in + self.steps + 1
    }
}

/// A FIFO store of whole episodes, bounded by a number of episodes.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    obs_dim: usize,
    action_dim: usize,
    capacity: usize,
    episodes: VecDeque<Episode>,
    /// `prefix[i]` = transitions in episodes `0..i` (len = episodes + 1).
    prefix: Vec<usize>,
}

impl Replay {
    /// An empty buffer holding at most `capacity_episodes` episodes (oldest dropped first).
    pub fn new(obs_dim: usize, action_dim: usize, capacity_episodes: usize) -> Self {
        Self {
            obs_dim,
            action_dim,
            capacity: capacity_episodes.max(1),
            episodes: VecDeque::new(),
            prefix: vec![0],
        }
    }

    /// Stored episodes.
    pub fn episodes(&self) -> usize {
        self.episodes.len()
    }

    /// Stored transitions.
    pub fn transitions(&self) -> usize {
        *self.prefix.last().unwrap_or(&0)
    }

    /// Adds a finished episode (episodes with no transitions are ignored).
    pub fn push(&mut self, ep: Episode) -> Result<(), AgentError> {
        let n = ep.len();
        if ep.obs.len() != (n + 1) * self.obs_dim || ep.actions.len() != n * self.action_dim {
            return Err(AgentError::Shape(format!(
                "episode of {n} steps has {} observation and {} action values (obs_dim {}, action_dim {})",
                ep.obs.len(),
                ep.actions.len(),
                self.obs_dim,
                self.action_dim
            )));
        }
        if n == 0 {
            return Ok(());
        }
        if self.episodes.len() == self.capacity {
            self.episodes.pop_front();
        }
        self.episodes.push_back(ep);
        self.prefix.clear();
        self.prefix.push(0);
        let mut acc = 0;
        for e in &self.episodes {
            acc += e.len();
            self.prefix.push(acc);
        }
        Ok(())
    }

    /// Draws `batch` windows. Panics never; returns an error when the buffer is empty.
    pub fn sample(
        &self,
        batch: usize,
        windows: Windows,
        rng: &mut ChaCha8Rng,
    ) -> Result<SequenceBatch, AgentError> {
        if self.transitions() == 0 {
            return Err(AgentError::Shape(
                "cannot sample from an empty replay buffer".into(),
            ));
        }
        // (episode index, sampled transition s, real burn-in b, trained count t)
        let mut picks = Vec::with_capacity(batch);
        for _ in 0..batch {
            match windows {
                Windows::Sequences { burn_in, train } => {
                    let u = rng.random_range(0..self.transitions());
                    // largest i with prefix[i] <= u
                    let e = self.prefix.partition_point(|&p| p <= u) - 1;
                    let s = u - self.prefix[e];
                    let n = self.episodes[e].len();
                    picks.push((e, s, burn_in.min(s), train.max(1).min(n - s)));
                }
                Windows::WholeEpisodes => {
                    let e = rng.random_range(0..self.episodes.len());
                    picks.push((e, 0, 0, self.episodes[e].len()));
                }
            }
        }
        let (burn_in, steps) = match windows {
            Windows::Sequences { burn_in, train } => (burn_in, train.max(1)),
            Windows::WholeEpisodes => (0, picks.iter().map(|p| p.3).max().unwrap_or(1)),
        };
        let positions = burn_in + steps + 1;
        let (od, ad) = (self.obs_dim, self.action_dim);
        let mut out = SequenceBatch {
            batch,
            burn_in,
            steps,
            obs: vec![0.0; batch * positions * od],
            keep: vec![1.0; batch * positions],
            actions: vec![0.0; batch * steps * ad],
            rewards: vec![0.0; batch * steps],
            not_done: vec![1.0; batch * steps],
            mask: vec![0.0; batch * steps],
        };
        for (i, &(e, s, b, t)) in picks.iter().enumerate() {
            let ep = &self.episodes[e];
            let pad = burn_in - b;
            out.keep[i * positions..i * positions + pad].fill(0.0);
            let o = &ep.obs[(s - b) * od..(s + t + 1) * od];
            out.obs[(i * positions + pad) * od..][..o.len()].copy_from_slice(o);
            let a = &ep.actions[s * ad..(s + t) * ad];
            out.actions[i * steps * ad..][..a.len()].copy_from_slice(a);
            out.rewards[i * steps..][..t].copy_from_slice(&ep.rewards[s..s + t]);
            out.mask[i * steps..i * steps + t].fill(1.0);
            if ep.terminated && s + t == ep.len() {
                out.not_done[i * steps + t - 1] = 0.0;
            }
        }
        Ok(out)
    }

    /// Writes the buffer in a small binary format (little-endian, exact f32 bits).
    pub fn write_to(&self, w: &mut impl Write) -> std::io::Result<()> {
        w.write_all(b"ENRB")?;
        for v in [
            1u64,
            self.obs_dim as u64,
            self.action_dim as u64,
            self.capacity as u64,
        ] {
            w.write_all(&v.to_le_bytes())?;
        }
        w.write_all(&(self.episodes.len() as u64).to_le_bytes())?;
        for ep in &self.episodes {
            w.write_all(&(ep.len() as u64).to_le_bytes())?;
            w.write_all(&[u8::from(ep.terminated)])?;
            for x in ep.obs.iter().chain(&ep.actions).chain(&ep.rewards) {
                w.write_all(&x.to_le_bytes())?;
            }
        }
        Ok(())
    }

    /// Reads a buffer written by [`Replay::write_to`].
    pub fn read_from(r: &mut impl Read) -> Result<Self, AgentError> {
        let bad = |what: &str| AgentError::Checkpoint(format!("replay file: {what}"));
        let mut magic = [0u8; 4];
        r.read_exact(&mut magic)
            .map_err(|_| bad("truncated header"))?;
        if &magic != b"ENRB" {
            return Err(bad("not a replay file (bad magic)"));
        }
        let mut u64s = |n: usize| -> Result<Vec<u64>, AgentError> {
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                let mut b = [0u8; 8];
                r.read_exact(&mut b).map_err(|_| bad("truncated"))?;
                out.push(u64::from_le_bytes(b));
            }
            Ok(out)
        };
        let h = u64s(5)?;
        if h[0] != 1 {
            return Err(bad(&format!("unsupported version {}", h[0])));
        }
        let (od, ad) = (h[1] as usize, h[2] as usize);
        let mut replay = Replay::new(od, ad, h[3] as usize);
        for _ in 0..h[4] {
            let mut b8 = [0u8; 8];
            r.read_exact(&mut b8)
                .map_err(|_| bad("truncated episode"))?;
            let n = u64::from_le_bytes(b8) as usize;
            let mut t = [0u8; 1];
            r.read_exact(&mut t).map_err(|_| bad("truncated episode"))?;
            let mut floats = |k: usize| -> Result<Vec<f32>, AgentError> {
                let mut bytes = vec![0u8; k * 4];
                r.read_exact(&mut bytes)
                    .map_err(|_| bad("truncated episode data"))?;
                Ok(bytes
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect())
            };
            let obs = floats((n + 1) * od)?;
            let actions = floats(n * ad)?;
            let rewards = floats(n)?;
            replay.push(Episode {
                obs,
                actions,
                rewards,
                terminated: t[0] != 0,
            })?;
        }
        Ok(replay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// An episode whose values encode (episode id, step): obs = [100 e + t], action = [t],
    /// reward = t.
    fn episode(e: usize, n: usize, terminated: bool) -> Episode {
        Episode {
            obs: (0..=n).map(|t| (100 * e + t) as f32).collect(),
            actions: (0..n).map(|t| t as f32).collect(),
            rewards: (0..n).map(|t| t as f32).collect(),
            terminated,
        }
    }

    /// Decodes (episode, step) of an observation value written by [`episode`].
    fn decode(v: f32) -> (usize, usize) {
        let e = (v / 100.0).floor() as usize;
        (e, v as usize - 100 * e)
    }

    #[test]
    fn windows_are_contiguous_histories_with_burn_in_and_mask() {
        let mut r = Replay::new(1, 1, 10);
        r.push(episode(1, 10, true)).unwrap();
        r.push(episode(2, 3, false)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let w = Windows::Sequences {
            burn_in: 2,
            train: 4,
        };
        let mut starts_seen = std::collections::HashSet::new();
        for _ in 0..300 {
            let b = r.sample(1, w, &mut rng).unwrap();
            assert_eq!((b.burn_in, b.steps, b.positions()), (2, 4, 7));
            // the first kept position holds the window's first observation
            let pad = b.keep.iter().take_while(|&&k| k == 0.0).count();
            assert!(b.keep[pad..].iter().all(|&k| k == 1.0));
            let (e, first) = decode(b.obs[pad]);
            let n = if e == 1 { 10 } else { 3 };
            // the trained part starts at position 2 = burn_in, at transition s
            let s = decode(b.obs[2]).1;
            starts_seen.insert((e, s));
            assert_eq!(2 - pad, s.min(2), "burn-in is min(2, s) real steps");
            assert_eq!(first, s - s.min(2));
            let t = b.mask.iter().filter(|&&m| m == 1.0).count();
            assert_eq!(t, 4.min(n - s));
            assert!(b.mask[..t].iter().all(|&m| m == 1.0));
            for p in pad..2 + t + 1 {
                assert_eq!(decode(b.obs[p]), (e, first + p - pad), "position {p}");
            }
            for k in 0..t {
                assert_eq!(b.actions[k], (s + k) as f32);
                assert_eq!(b.rewards[k], (s + k) as f32);
                let terminal = e == 1 && s + k == n - 1;
                assert_eq!(b.not_done[k] == 0.0, terminal);
            }
            assert!(b.not_done[t..].iter().all(|&d| d == 1.0));
            assert!(b.obs[..pad].iter().all(|&o| o == 0.0));
        }
        assert_eq!(starts_seen.len(), 13, "every transition can start a window");
    }

    #[test]
    fn transitions_are_sampled_uniformly() {
        let mut r = Replay::new(1, 1, 10);
        r.push(episode(1, 30, false)).unwrap();
        r.push(episode(2, 10, false)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let w = Windows::Sequences {
            burn_in: 0,
            train: 1,
        };
        let mut counts = [0usize; 40];
        let draws = 40_000;
        for _ in 0..draws {
            let b = r.sample(1, w, &mut rng).unwrap();
            let (e, t) = decode(b.obs[0]);
            counts[if e == 1 { t } else { 30 + t }] += 1;
        }
        // each transition 1/40: expected 1000, SD ≈ 31
        for (i, c) in counts.iter().enumerate() {
            assert!((850..1150).contains(c), "transition {i} drawn {c} times");
        }
    }

    #[test]
    fn whole_episodes_start_at_zero_and_pad() {
        let mut r = Replay::new(1, 1, 10);
        r.push(episode(1, 5, true)).unwrap();
        r.push(episode(2, 3, false)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut seen = [false; 2];
        for _ in 0..50 {
            let b = r.sample(2, Windows::WholeEpisodes, &mut rng).unwrap();
            for i in 0..2 {
                assert_eq!(b.burn_in, 0);
                let row = &b.obs[i * b.positions()..];
                let e = (row[0] / 100.0) as usize;
                seen[e - 1] = true;
                assert_eq!(row[0] as usize % 100, 0);
                let n = if e == 1 { 5 } else { 3 };
                let m: f32 = b.mask[i * b.steps..(i + 1) * b.steps].iter().sum();
                assert_eq!(m as usize, n);
            }
        }
        assert_eq!(seen, [true, true]);
    }

    #[test]
    fn capacity_drops_oldest_and_rejects_bad_shapes() {
        let mut r = Replay::new(1, 1, 2);
        for e in 1..=3 {
            r.push(episode(e, 4, false)).unwrap();
        }
        assert_eq!(r.episodes(), 2);
        assert_eq!(r.transitions(), 8);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let b = r.sample(1, Windows::WholeEpisodes, &mut rng).unwrap();
            assert!(b.obs[0] >= 200.0);
        }
        let mut bad = episode(1, 4, false);
        bad.actions.pop();
        assert!(r.push(bad).is_err());
        assert!(Replay::new(1, 1, 2)
            .sample(1, Windows::WholeEpisodes, &mut rng)
            .is_err());
    }

    #[test]
    fn binary_round_trip_is_exact() {
        let mut r = Replay::new(1, 1, 5);
        r.push(episode(1, 4, true)).unwrap();
        let mut e = episode(2, 2, false);
        e.rewards[0] = -0.1234567;
        r.push(e).unwrap();
        let mut bytes = Vec::new();
        r.write_to(&mut bytes).unwrap();
        let back = Replay::read_from(&mut bytes.as_slice()).unwrap();
        assert_eq!(back, r);
        assert!(Replay::read_from(&mut &bytes[..bytes.len() - 3]).is_err());
        assert!(Replay::read_from(&mut &b"XXXX"[..]).is_err());
    }
}
