//! The toy point-reaching task of `endonav train --env toy|toy-memory`: evaluating a toy
//! run's checkpoint (`endonav eval --checkpoint`) and drawing its episodes.

use std::path::Path;

use agent::{EnvRole, Environment, PointReach, PointReachParams, PolicySnapshot};
use anyhow::{anyhow, Context, Result};
use draw::{Canvas, Rgb};

use crate::report::{return_line, summary_line};

/// The toy episode's path (blue), start (grey) and goal disc (green), 400 × 400 px.
fn render_toy_episode(
    policy: &PolicySnapshot,
    params: PointReachParams,
    seed: u64,
    out: &Path,
) -> Result<()> {
    let mut env = PointReach::new(params.clone());
    let mut obs = env.reset(seed).map_err(|e| anyhow!("{e}"))?;
    let goal = [obs[2], obs[3]];
    let mut path = vec![[obs[0], obs[1]]];
    let mut state = policy.zero_state();
    loop {
        let a = policy.act(&obs, &mut state, None);
        let s = env.step(&a).map_err(|e| anyhow!("{e}"))?;
        path.push([s.obs[0], s.obs[1]]);
        obs = s.obs.clone();
        if s.done() {
            break;
        }
    }
    let size = 400.0;
    let px = |p: [f32; 2]| {
        [
            (f64::from(p[0]) + 1.0) * size / 2.0,
            (1.0 - f64::from(p[1])) * size / 2.0,
        ]
    };
    let mut c = Canvas::new(size as u32, size as u32, Rgb::WHITE)?;
    c.disc(
        px(goal),
        f64::from(params.goal_radius) * size / 2.0,
        Rgb::new(0.6, 0.85, 0.6),
    );
    let pts: Vec<[f64; 2]> = path.iter().map(|&p| px(p)).collect();
    c.polyline(&pts, 2.0, Rgb::new(0.1, 0.35, 0.78));
    c.disc(pts[0], 5.0, Rgb::grey(0.4));
    c.save_png(out)?;
    Ok(())
}

/// `endonav eval --checkpoint` of a toy-task run: the deterministic policy on `episodes`
/// episodes from seeds `seed`, `seed + 1`, …; prints a line or JSON (`overall`).
pub fn eval_toy(
    checkpoint: &Path,
    episodes: usize,
    seed: Option<u64>,
    render: Option<&Path>,
    json: bool,
) -> Result<()> {
    let (config, policy) = agent::load_policy(checkpoint)?;
    let seed = seed.unwrap_or(config.eval_seed);
    let spec = agent::EnvSpec::load_near(checkpoint)?;
    let mut envs: Vec<PointReach> = (0..config.eval_envs())
        .map(|i| agent::toy_factory(&spec)(EnvRole::Eval(i)))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow!("{e}"))?;
    let summary = env::summarise(&agent::evaluate(&mut envs, &policy, episodes, seed)?);
    if let Some(dir) = render {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for i in 0..episodes {
            let out = dir.join(format!("episode_{i:03}.png"));
            render_toy_episode(&policy, spec.toy_params(), seed + i as u64, &out)?;
        }
    }
    if json {
        let report = serde_json::json!({
            "controller": "sac",
            "checkpoint": checkpoint,
            "task": spec.kind,
            "overall": summary,
            "seed": seed,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("{}: {}", checkpoint.display(), summary_line(&summary));
        println!("  {}", return_line(&summary));
    }
    Ok(())
}
