//! Issue 14's known-answer check: `irl::train` (the function that fits the navigation
//! models) on a grid world whose MaxEnt answer soft value iteration gives exactly.
//!
//! - Demonstrations from the soft-optimal policy of a known reward: the learned reward
//!   correlates ≥ 0.9 with the true one (up to a constant, which MaxEnt cannot identify with a
//!   fixed horizon), and the soft-optimal policy of the learned reward visits the cells like
//!   the true one (total variation ≤ 0.08, against 0.31 for the random policy; the sampling
//!   noise of this data size is ≈ 0.04, what the same learner shows on random demonstrations).
//! - Demonstrations from the random policy (the background sampler itself): nothing to learn;
//!   the correlation is near 0 (|ρ| < 0.35 over the 36 cells) and the learned reward's policy
//!   stays near the random one (total variation < 0.08).
//!
//! Data: for each of the 36 start cells, 24 demonstrations and 48 uniform-random background
//! trajectories of 8 steps. A few seconds of training each.

use agent::irl::gridworld::{correlation, total_variation, GridWorld};
use agent::irl::{nll, train, IrlConfig};

fn config() -> IrlConfig {
    IrlConfig {
        iterations: 300,
        lr: 3e-3,
        alpha: GridWorld::standard().alpha,
        hidden: vec![16, 16, 16],
        output_bound: 3.0,
        groups_per_batch: 12,
        log_every: 50,
        ..IrlConfig::default()
    }
}

fn learned(world: &GridWorld, net: &env::IrlRewardNet) -> Vec<f64> {
    (0..world.cells())
        .map(|s| f64::from(net.forward(&world.one_hot(s))))
        .collect()
}

#[test]
fn recovers_a_known_reward_and_nothing_from_random_demonstrations() {
    let world = GridWorld::standard();
    let true_policy = world.soft_policy(&world.reward);
    let cfg = config();

    let data = world.dataset(&true_policy, 24, 48, 1);
    let out = train(&data, &cfg, &mut |_| true).unwrap();
    let r = learned(&world, &out.net);
    let corr = correlation(&r, &world.reward);
    let v_true = world.visitation(&true_policy);
    let v_learned = world.visitation(&world.soft_policy(&r));
    let v_random = world.visitation(&world.uniform_policy());
    let tv = total_variation(&v_learned, &v_true);
    let tv_random = total_variation(&v_random, &v_true);
    let first = out.history.first().unwrap().loss;
    let last = out.history.last().unwrap().loss;
    eprintln!(
        "expert demos: correlation {corr:.3}, visitation TV {tv:.3} (random policy {tv_random:.3}), \
         loss {first:.3} -> {last:.3}, {:.1} s",
        out.seconds
    );
    assert!(corr >= 0.9, "correlation {corr}");
    assert!(tv <= 0.08, "visitation TV {tv}");
    assert!(
        tv_random > 0.2,
        "the check is too easy: TV of random {tv_random}"
    );
    assert!(last < first, "the loss did not fall: {first} -> {last}");
    // The exported network is the trained one: its full-data MaxEnt log-likelihood beats
    // the untrained network's (one iteration at a negligible learning rate).
    let untrained = train(
        &data,
        &IrlConfig {
            iterations: 1,
            lr: 1e-12,
            ..cfg.clone()
        },
        &mut |_| true,
    )
    .unwrap();
    let (nll_fit, nll_0) = (
        nll(&out.net, &data, &cfg).unwrap(),
        nll(&untrained.net, &data, &cfg).unwrap(),
    );
    eprintln!("full-data MaxEnt NLL per demonstration: untrained {nll_0:.3}, trained {nll_fit:.3}");
    assert!(nll_fit < nll_0 - 1.0, "{nll_fit} vs {nll_0}");

    // Random demonstrations: the same learner finds no reward.
    let random = world.dataset(&world.uniform_policy(), 24, 48, 2);
    let out = train(&random, &cfg, &mut |_| true).unwrap();
    let r0 = learned(&world, &out.net);
    let corr0 = correlation(&r0, &world.reward);
    let tv0 = total_variation(&world.visitation(&world.soft_policy(&r0)), &v_random);
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (sd0, sd_true, sd_fit) = (sd(&r0), sd(&world.reward), sd(&r));
    eprintln!(
        "random demos: correlation {corr0:.3}, visitation TV to random {tv0:.3}, reward SD {sd0:.3} \
         (true {sd_true:.3}, fitted to the expert {sd_fit:.3})"
    );
    assert!(
        sd0 < 0.3 * sd_true,
        "a reward of SD {sd0} from random demonstrations"
    );
    assert!(
        corr0.abs() < 0.35,
        "correlation {corr0} from random demonstrations"
    );
    assert!(
        tv0 < 0.08,
        "the reward from random demonstrations moves the policy: TV {tv0}"
    );
}

/// The navigation task's situation: episodes end on success. With an absorbing goal the
/// soft-optimal demonstrations end at the goal after a few steps while most random
/// background trajectories run the whole horizon, so a learner that scored each trajectory
/// on its own states would separate them by length alone. Scored on the common horizon
/// (the goal held), the learned reward must still rank the cells like the true one and
/// reproduce the true policy's visits.
#[test]
fn recovers_a_known_reward_when_demonstrations_end_at_a_goal() {
    let world = GridWorld::with_goal();
    let true_policy = world.soft_policy(&world.reward);
    let cfg = IrlConfig {
        length_penalty: world.length_penalty,
        ..config()
    };
    let data = world.dataset(&true_policy, 24, 48, 3);
    let mean_len = |demo: bool| {
        let (n, s) = data.groups.iter().fold((0, 0), |(n, s), g| {
            let ts = if demo { &g.demos } else { &g.background };
            (n + ts.len(), s + ts.iter().map(|t| t.len).sum::<usize>())
        });
        s as f64 / n as f64
    };
    let (len_demo, len_bg) = (mean_len(true), mean_len(false));
    assert!(
        len_demo < 0.8 * len_bg,
        "the check needs shorter demonstrations: {len_demo} vs {len_bg} steps"
    );
    let out = train(&data, &cfg, &mut |_| true).unwrap();
    let r = learned(&world, &out.net);
    let corr = correlation(&r, &world.reward);
    let v_true = world.visitation(&true_policy);
    let tv = total_variation(&world.visitation(&world.soft_policy(&r)), &v_true);
    let tv_random = total_variation(&world.visitation(&world.uniform_policy()), &v_true);
    let first = out.history.first().unwrap();
    let last = out.history.last().unwrap();
    eprintln!(
        "goal world: demonstrations {len_demo:.1} steps, background {len_bg:.1}; correlation \
         {corr:.3}, visitation TV {tv:.3} (random policy {tv_random:.3}), ESS {:.1} -> {:.1}, \
         {:.1} s",
        first.ess, last.ess, out.seconds
    );
    assert!(corr >= 0.9, "correlation {corr}");
    assert!(tv <= 0.08, "visitation TV {tv}");
    assert!(tv_random > 0.2, "too easy: TV of random {tv_random}");
}
