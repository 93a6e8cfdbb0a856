//! A grid world whose maximum-entropy answer is known exactly: the known-answer check of
//! `irl::train` (same code path as the navigation models).
//!
//! Deterministic moves (stay, up, down, left, right; a move into a wall stays), a reward
//! `r(s')` on the cell entered, a fixed horizon `T` and a uniform start cell; optionally an
//! absorbing goal cell that ends the episode when entered (as success ends a navigation
//! episode). Finite-horizon soft value iteration against the uniform random policy gives the
//! MaxEnt policy `π_t(a|s) = (1/5)·exp((Q_t(s,a) − V_t(s))/α)`, and with deterministic
//! dynamics the trajectories it samples have exactly
//! `p(τ | s_0) ∝ q(τ)·exp((Σ_{t≤T} r(s_t))/α − λ·|τ|)`, `q` the uniform random policy's
//! trajectory distribution and an ended trajectory holding the goal for the rest of the
//! horizon: the distribution `irl::train` fits, with the uniform random policy (ending at the
//! goal too) as the fixed background sampler. States are one-hot features, so the network
//! can represent any reward on cells; a fit recovers the true reward up to a constant.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::train::{Group, IrlData, Trajectory};

/// Actions: stay, up, down, left, right.
pub const ACTIONS: usize = 5;

/// The grid world.
#[derive(Clone, Debug, PartialEq)]
pub struct GridWorld {
    /// Cells per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Steps per episode.
    pub horizon: usize,
    /// Temperature α of the MaxEnt policy.
    pub alpha: f64,
    /// Reward of entering each cell (row-major).
    pub reward: Vec<f64>,
    /// The absorbing goal cell: entering it ends the episode, and the trajectory holds it for
    /// the rest of the horizon. `None`: every episode runs `horizon` steps.
    pub goal: Option<usize>,
    /// Length penalty λ per step taken (the held goal takes no step), as
    /// `IrlConfig::length_penalty`.
    pub length_penalty: f64,
}

/// A time-dependent policy: `policy[t][s][a]`.
pub type Policy = Vec<Vec<[f64; ACTIONS]>>;

impl GridWorld {
    /// The check's world: 6 × 6 cells, horizon 8, α = 1, a reward with a high plateau in
    /// one corner, a pit, and a gentle slope (values in about [−1.3, 1]).
    pub fn standard() -> Self {
        let (w, h) = (6, 6);
        let reward = (0..w * h)
            .map(|s| {
                let (x, y) = ((s % w) as f64, (s / w) as f64);
                let d2 = |cx: f64, cy: f64| (x - cx).powi(2) + (y - cy).powi(2);
                (-d2(4.5, 4.5) / 3.0).exp() - 1.2 * (-d2(1.0, 3.5) / 1.5).exp() + 0.08 * (x - y)
            })
            .collect();
        GridWorld {
            width: w,
            height: h,
            horizon: 8,
            alpha: 1.0,
            reward,
            goal: None,
            length_penalty: 0.01,
        }
    }

    /// The standard world with an absorbing goal in the corner cell (5, 5) of the high
    /// plateau, horizon 12 (every cell is within 10 moves of the goal) and a length penalty
    /// λ = 0.1: demonstrations end at the goal, most random trajectories run the full
    /// horizon, as in the navigation task.
    pub fn with_goal() -> Self {
        GridWorld {
            horizon: 12,
            goal: Some(35),
            length_penalty: 0.1,
            ..Self::standard()
        }
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// The cell reached from `s` by action `a`.
    pub fn next(&self, s: usize, a: usize) -> usize {
        let (x, y) = (s % self.width, s / self.width);
        let (x, y) = match a {
            1 if y + 1 < self.height => (x, y + 1),
            2 if y > 0 => (x, y - 1),
            3 if x > 0 => (x - 1, y),
            4 if x + 1 < self.width => (x + 1, y),
            _ => (x, y),
        };
        y * self.width + x
    }

    /// Finite-horizon soft value iteration for `reward` at temperature `self.alpha`, against
    /// the uniform random policy as base measure, with the goal (if any) absorbing and the
    /// length penalty on every step taken.
    pub fn soft_policy(&self, reward: &[f64]) -> Policy {
        let n = self.cells();
        let a = self.alpha;
        let step_cost = a * self.length_penalty;
        let mut v_next = vec![0.0; n];
        let mut policy = vec![vec![[1.0 / ACTIONS as f64; ACTIONS]; n]; self.horizon];
        for t in (0..self.horizon).rev() {
            let mut v = vec![0.0; n];
            for s in 0..n {
                if Some(s) == self.goal {
                    // absorbed: the goal is held, no choice, no step taken
                    v[s] = reward[s] + v_next[s];
                    continue;
                }
                let q: [f64; ACTIONS] = std::array::from_fn(|act| {
                    let s2 = self.next(s, act);
                    reward[s2] - step_cost + v_next[s2]
                });
                let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let z: f64 = q.iter().map(|x| ((x - m) / a).exp()).sum::<f64>() / ACTIONS as f64;
                v[s] = m + a * z.ln();
                policy[t][s] =
                    std::array::from_fn(|act| ((q[act] - v[s]) / a).exp() / ACTIONS as f64);
            }
            v_next = v;
        }
        policy
    }

    /// The uniform random policy.
    pub fn uniform_policy(&self) -> Policy {
        vec![vec![[1.0 / ACTIONS as f64; ACTIONS]; self.cells()]; self.horizon]
    }

    /// Sample the cells visited after each of the `horizon` steps from `start`, up to and
    /// including the goal if the trajectory enters it (the episode ends there).
    pub fn sample(&self, policy: &Policy, start: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
        let mut s = start;
        let mut out = Vec::with_capacity(self.horizon);
        for pt in policy {
            if Some(s) == self.goal {
                break;
            }
            let u: f64 = rng.random_range(0.0..1.0);
            let mut acc = 0.0;
            let mut act = ACTIONS - 1;
            for (k, p) in pt[s].iter().enumerate() {
                acc += p;
                if u < acc {
                    act = k;
                    break;
                }
            }
            s = self.next(s, act);
            out.push(s);
        }
        out
    }

    /// Expected visits of each cell over steps 1…T from a uniform start (over the start
    /// cells: every cell but the goal), normalised to sum 1; a trajectory that entered the
    /// goal holds it.
    pub fn visitation(&self, policy: &Policy) -> Vec<f64> {
        let n = self.cells();
        let starts = self.start_cells();
        let mut d = vec![0.0; n];
        for &s in &starts {
            d[s] = 1.0 / starts.len() as f64;
        }
        let mut total = vec![0.0; n];
        for pt in policy {
            let mut d2 = vec![0.0; n];
            for s in 0..n {
                if Some(s) == self.goal {
                    d2[s] += d[s];
                    continue;
                }
                for (a, p) in pt[s].iter().enumerate() {
                    d2[self.next(s, a)] += d[s] * p;
                }
            }
            for s in 0..n {
                total[s] += d2[s];
            }
            d = d2;
        }
        let sum: f64 = total.iter().sum();
        total.iter().map(|v| v / sum).collect()
    }

    /// The start cells: every cell but the goal.
    pub fn start_cells(&self) -> Vec<usize> {
        (0..self.cells())
            .filter(|&s| Some(s) != self.goal)
            .collect()
    }

    /// One-hot feature of a cell.
    pub fn one_hot(&self, s: usize) -> Vec<f32> {
        let mut v = vec![0.0; self.cells()];
        v[s] = 1.0;
        v
    }

    /// IRL data: for every start cell one group with `demos` trajectories of `demo_policy`
    /// and `background` trajectories of the uniform random policy, on the world's horizon.
    pub fn dataset(
        &self,
        demo_policy: &Policy,
        demos: usize,
        background: usize,
        seed: u64,
    ) -> IrlData {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let uniform = self.uniform_policy();
        let traj = |p: &Policy, s0: usize, rng: &mut ChaCha8Rng| {
            let cells = self.sample(p, s0, rng);
            Trajectory::from_states(&cells.iter().map(|&c| self.one_hot(c)).collect::<Vec<_>>())
        };
        let groups = self
            .start_cells()
            .into_iter()
            .map(|s0| Group {
                demos: (0..demos)
                    .map(|_| traj(demo_policy, s0, &mut rng))
                    .collect(),
                background: (0..background)
                    .map(|_| traj(&uniform, s0, &mut rng))
                    .collect(),
            })
            .collect();
        IrlData {
            dim: self.cells(),
            horizon: self.horizon,
            input_mask: vec![true; self.cells()],
            groups,
            side: None,
            source: format!("grid world {}x{}", self.width, self.height),
        }
    }
}

/// Pearson correlation (0 when either side is constant).
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        return 0.0;
    }
    sab / (saa * sbb).sqrt()
}

/// Total variation distance `½·Σ|p − q|`.
pub fn total_variation(p: &[f64], q: &[f64]) -> f64 {
    0.5 * p.iter().zip(q).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn soft_policy_matches_trajectory_maxent_by_enumeration() {
        // 2 × 1 world, horizon 2: enumerate all 25 action sequences from cell 0 and compare
        // the policy's trajectory probabilities with exp(Σ r/α) normalised.
        let g = GridWorld {
            width: 2,
            height: 1,
            horizon: 2,
            alpha: 0.7,
            reward: vec![0.3, -0.4],
            goal: None,
            length_penalty: 0.05,
        };
        let pol = g.soft_policy(&g.reward);
        let mut z = 0.0;
        let mut seqs = Vec::new();
        for a0 in 0..ACTIONS {
            for a1 in 0..ACTIONS {
                let s1 = g.next(0, a0);
                let s2 = g.next(s1, a1);
                let w = ((g.reward[s1] + g.reward[s2]) / g.alpha).exp();
                z += w;
                seqs.push((pol[0][0][a0] * pol[1][s1][a1], w));
            }
        }
        for (p, w) in seqs {
            assert!((p - w / z).abs() < 1e-12, "{p} vs {}", w / z);
        }
        for row in &pol[0] {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn soft_policy_with_a_goal_is_the_learners_distribution() {
        // 3 × 1 world, goal at cell 2, horizon 3, from cell 0: enumerate every trajectory up
        // to the goal or the horizon; the policy's probability of each must be
        // q(τ)·exp(f(τ))/Z with q = 5^{−|τ|} (the uniform random policy) and f the learner's
        // own log-weight (`trajectory_log_weight`: the goal held to the horizon, λ per step).
        let g = GridWorld {
            width: 3,
            height: 1,
            horizon: 3,
            alpha: 0.6,
            reward: vec![0.2, -0.5, 0.9],
            goal: Some(2),
            length_penalty: 0.3,
        };
        let pol = g.soft_policy(&g.reward);
        // (policy probability, q·e^f) per distinct trajectory of cells
        let mut seen: Vec<(Vec<usize>, f64, f64)> = Vec::new();
        fn walk(
            g: &GridWorld,
            pol: &Policy,
            s: usize,
            t: usize,
            cells: &mut Vec<usize>,
            p: f64,
            seen: &mut Vec<(Vec<usize>, f64, f64)>,
        ) {
            if t == g.horizon || Some(s) == g.goal {
                let r = cells.iter().map(|&c| g.reward[c]);
                let f = crate::irl::trajectory_log_weight(r, g.horizon, g.alpha, g.length_penalty);
                let qf = (ACTIONS as f64).powi(-(cells.len() as i32)) * f.exp();
                match seen.iter_mut().find(|e| e.0 == *cells) {
                    // moves into a wall and "stay" reach the same cells: one trajectory of
                    // states, with the summed probability of its action sequences
                    Some(e) => {
                        e.1 += p;
                        e.2 += qf;
                    }
                    None => seen.push((cells.clone(), p, qf)),
                }
                return;
            }
            for a in 0..ACTIONS {
                let s2 = g.next(s, a);
                cells.push(s2);
                walk(g, pol, s2, t + 1, cells, p * pol[t][s][a], seen);
                cells.pop();
            }
        }
        walk(&g, &pol, 0, 0, &mut Vec::new(), 1.0, &mut seen);
        let z: f64 = seen.iter().map(|e| e.2).sum();
        assert!((seen.iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(
            seen.iter().any(|e| e.0.len() < g.horizon),
            "some reach the goal"
        );
        for (cells, p, qf) in &seen {
            assert!((p - qf / z).abs() < 1e-12, "{cells:?}: {p} vs {}", qf / z);
        }
    }

    #[test]
    fn moves_stop_at_walls_and_visitation_sums_to_one() {
        let g = GridWorld::standard();
        assert_eq!(g.next(0, 2), 0); // down from the bottom row
        assert_eq!(g.next(0, 3), 0); // left from the left column
        assert_eq!(g.next(0, 4), 1);
        assert_eq!(g.next(0, 1), 6);
        let v = g.visitation(&g.soft_policy(&g.reward));
        assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let g = GridWorld::with_goal();
        let v = g.visitation(&g.soft_policy(&g.reward));
        assert!((v.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let t = g.sample(&g.uniform_policy(), 34, &mut rng);
        assert!(t.len() <= g.horizon && t.iter().take(t.len() - 1).all(|&c| c != 35));
        assert!((correlation(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.5]) - 0.99).abs() < 0.01);
        assert_eq!(total_variation(&[0.5, 0.5], &[1.0, 0.0]), 0.5);
    }
}
