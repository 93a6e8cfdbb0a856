//! `endonav bench env`: environment steps per second with the physics simulator.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use env::{CaseSet, VecEnv};

use env::evaluation::{make_controller, make_env};

/// Arguments of `endonav bench env`.
#[derive(clap::Args, Debug)]
pub struct EnvArgs {
    /// Environments stepped together.
    #[arg(long, default_value_t = 8)]
    pub envs: usize,
    /// Vectorised steps per measurement (each steps every environment once).
    #[arg(long, default_value_t = 100)]
    pub steps: usize,
    /// Thread counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Cases, comma-separated. Default: the task file's, or vasc01…vasc10.
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Task file (TOML with `EnvParams` fields, physics in a `[physics]` table); `--cases`
    /// overrides its cases. Default: the built-in task defaults.
    #[arg(long)]
    pub task: Option<std::path::PathBuf>,
    /// Seed for resets and the controllers.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Who acts, comma-separated: `random` (SAC's heat-up: the devices stay near the
    /// insertion point, few rod nodes) and `expert` (devices deployed towards the MCA, as
    /// under a policy that navigates; the expert's own cost is included), or `push`.
    #[arg(long, value_delimiter = ',', default_value = "random,expert")]
    pub controllers: Vec<String>,
}

/// Run `endonav bench env`: per controller and thread count, steps/s over all environments
/// (episodes reset automatically).
pub fn run(a: EnvArgs) -> Result<ExitCode> {
    if a.envs == 0 || a.steps == 0 {
        bail!("--envs and --steps must be ≥ 1");
    }
    let mut params = crate::common::read_task(a.task.as_deref())?;
    if !a.cases.is_empty() {
        params.cases = crate::common::expand_case_names(&a.cases);
    }
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    println!(
        "env steps/s: {} environments, {} vectorised steps per controller and thread count, cases {}",
        a.envs,
        a.steps,
        params.cases.join(",")
    );
    for name in &a.controllers {
        make_controller(name)?;
    }
    for name in &a.controllers {
        for &t in &a.threads {
            let envs = (0..a.envs)
                .map(|_| make_env(&params, &cases))
                .collect::<env::Result<Vec<_>>>()?;
            let mut v = VecEnv::new(envs, t)?;
            v.reset(a.seed)?;
            let mut ctrls = (0..a.envs)
                .map(|k| {
                    let mut c = make_controller(name)?;
                    c.reset(env::derive_seed(a.seed, k as u64));
                    Ok(c)
                })
                .collect::<env::Result<Vec<_>>>()?;
            let mut sim_errors = 0;
            let mut episodes = 0;
            let start = Instant::now();
            for _ in 0..a.steps {
                let actions = v
                    .envs()
                    .iter()
                    .zip(ctrls.iter_mut())
                    .map(|(e, c)| {
                        e.controller_input()
                            .map(|input| c.act(&input))
                            .context("environment not reset")
                    })
                    .collect::<Result<Vec<_>>>()?;
                for (k, s) in v.step(&actions)?.iter().enumerate() {
                    if let Some((m, _)) = &s.ended {
                        episodes += 1;
                        if m.truncation == Some(env::TruncationReason::SimError) {
                            sim_errors += 1;
                        }
                        // A fresh seed per episode, distinct from the first `envs` ones.
                        ctrls[k].reset(env::derive_seed(a.seed, (a.envs + episodes) as u64));
                    }
                }
            }
            let secs = start.elapsed().as_secs_f64();
            let n = (a.envs * a.steps) as f64;
            println!(
            "  {name:>6}, threads {t}: {:.0} steps/s ({:.3} ms/step; {episodes} episodes ended, {sim_errors} by simulator errors)",
            n / secs,
            1e3 * secs / n
        );
        }
    }
    Ok(ExitCode::SUCCESS)
}
