//! `endonav experiment run SPEC --out DIR [--resume]`: every (reward, seed) training run of
//! an experiment spec, each an ordinary run folder (`DIR/runs/r1-seed0/`, as `endonav train`
//! writes it, so `train --resume` and `eval --checkpoint` work on it), driven exactly as
//! `endonav train` drives a run (same trainer, progress bar, checkpoints, Ctrl-C).
//!
//! `endonav experiment report DIR`: evaluates each finished run's best model and each
//! baseline on the experiment's evaluation episodes (cached under `DIR/evals/`), and writes
//! `DIR/REPORT.md` (the paper's Table 2/3 layout, the tests) and `DIR/fig_success.png`
//! (Fig. 4 style: success against exploration steps per reward, baselines as lines).
//!
//! The grid, its folder and the analysis are `agent::experiment`; this file only drives
//! runs and writes text and pictures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use agent::experiment::{
    analyse, spread, Analysis, ExperimentDir, ExperimentSpec, Finished, PairedTest, Row, RunStatus,
    ALPHA, SPEC_FILE,
};
use agent::{nav_factory, EnvSpec, Outcome};
use anyhow::{bail, Context, Result};
use clap::Subcommand;

use crate::train::{resume_with, start_with, stop_on_ctrl_c};

/// `endonav experiment ...`.
#[derive(Subcommand, Debug)]
pub enum ExperimentCmd {
    /// Run every (reward, seed) training run of a spec into DIR/runs/ (resumable).
    #[command(after_help = "Examples:\n  \
endonav experiment run experiments/exp1-cpu.toml --out runs/exp1\n  \
endonav experiment run experiments/exp1-cpu.toml --out runs/exp1 --resume\n  \
endonav experiment report runs/exp1")]
    Run(RunArgs),
    /// Create (or check) the experiment folder of a spec and list its runs with their status,
    /// without training: what a cluster driver (`python -m endonav.ray run`) schedules from.
    Plan(PlanArgs),
    /// Evaluate the finished runs' best models and the baselines on the same episodes and
    /// write DIR/REPORT.md and DIR/fig_success.png.
    Report(ReportArgs),
}

/// Arguments of `endonav experiment run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The experiment spec (TOML; see experiments/ and docs/experiments.md).
    pub spec: PathBuf,
    /// Experiment folder: spec.toml, runs/<reward>-seed<k>/ (run folders), runs/*.done.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the experiment in --out: finished runs are skipped, an interrupted run
    /// resumes from its checkpoint (same numbers as an uninterrupted run), the rest start.
    #[arg(long)]
    pub resume: bool,
    /// Run only these runs of the grid (comma-separated names such as `r1-seed0,r4-seed1`;
    /// `experiment plan` lists them): one cluster trial per run. Each run folder has one
    /// writer at a time (`runs/<name>.lock`; a run held by a live process is refused with
    /// exit status 75).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
}

/// Arguments of `endonav experiment plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// The experiment spec (TOML; see experiments/ and docs/experiments.md).
    pub spec: PathBuf,
    /// Experiment folder: created if absent, else its spec.toml must match the spec.
    #[arg(long)]
    pub out: PathBuf,
    /// Print the runs as JSON (`{"dir": ..., "runs": [{"name", "reward", "seed", "status",
    /// "dir"}]}`; status is `new`, `restart`, `resume` or `finished`).
    #[arg(long)]
    pub json: bool,
    /// Check the spec and the folder and list the runs, but create nothing (a cluster
    /// driver checks its input this way before it starts anything).
    #[arg(long)]
    pub dry_run: bool,
}

/// Arguments of `endonav experiment report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Experiment folder written by `endonav experiment run`.
    pub dir: PathBuf,
}

/// Run `endonav experiment ...`.
pub fn run(cmd: ExperimentCmd) -> Result<ExitCode> {
    match cmd {
        ExperimentCmd::Run(args) => run_grid(&args),
        ExperimentCmd::Plan(args) => plan(&args),
        ExperimentCmd::Report(args) => report(&args.dir),
    }
}

/// The spec at `spec_path`, checked runnable, and its experiment folder `out`: resumed
/// (the folder's spec must match) when `resume` and the folder has a spec, else created.
/// With `create` false nothing is written: a folder that would be created is only checked
/// (absent or empty) and returned as it would be.
fn open_grid(
    spec_path: &Path,
    out: &Path,
    resume: bool,
    create: bool,
) -> Result<(ExperimentSpec, ExperimentDir)> {
    let spec = ExperimentSpec::load(spec_path)?;
    spec.check_runnable()
        .context("checking that every reward of the spec can run")?;
    let x = if resume && out.join(SPEC_FILE).exists() {
        ExperimentDir::resume(out, &spec)?
    } else if create {
        ExperimentDir::create(out, &spec)?
    } else {
        // `ExperimentDir::create`'s own check, without its writes.
        if out.exists() && std::fs::read_dir(out).map_or(true, |mut d| d.next().is_some()) {
            bail!(
                "{}: exists and is not empty, and holds no {SPEC_FILE}: not an experiment folder",
                out.display()
            );
        }
        ExperimentDir {
            dir: out.to_path_buf(),
            spec: spec.clone(),
        }
    };
    Ok((spec, x))
}

fn run_grid(args: &RunArgs) -> Result<ExitCode> {
    let (spec, x) = open_grid(&args.spec, &args.out, args.resume, true)?;
    let stop = stop_on_ctrl_c()?;
    let runs = selected_runs(&spec, &args.only)?;
    for (i, &id) in runs.iter().enumerate() {
        let dir = x.run_dir(id);
        // One writer per run folder; the status is read under the lock.
        let _lock = crate::run_lock::RunLock::acquire(&dir)?;
        let status = x.status(id);
        let head = format!("[{}/{}] {}", i + 1, runs.len(), id.name());
        let outcome = match status {
            RunStatus::Finished => {
                eprintln!("{head}: finished, skipped");
                continue;
            }
            RunStatus::New | RunStatus::Restart => {
                if status == RunStatus::Restart {
                    eprintln!("{head}: no checkpoint yet, starting again");
                    std::fs::remove_dir_all(&dir)
                        .with_context(|| format!("removing {}", dir.display()))?;
                } else {
                    eprintln!("{head}: starting");
                }
                let config = spec.run_config(id);
                let task = spec.run_task(id);
                let make = nav_factory(&task, config.eval_seed)?;
                start_with(&config, &task, &dir, make, &stop)?
            }
            RunStatus::Resume => {
                eprintln!("{head}: resuming");
                let task = EnvSpec::load_near(&dir)?;
                if task != spec.run_task(id) {
                    bail!(
                        "{}: its env.toml differs from the task the spec gives this run; \
                         move the folder away to start the run again",
                        dir.display()
                    );
                }
                let make = nav_factory(&task, spec.run_config(id).eval_seed)?;
                resume_with(&dir, make, &stop)?
            }
        };
        if outcome == Outcome::Interrupted {
            eprintln!(
                "experiment interrupted; continue with: endonav experiment run {} --out {} --resume",
                args.spec.display(),
                args.out.display()
            );
            return Ok(ExitCode::from(130));
        }
        x.mark_finished(id, &finished_of(&dir.join("metrics.csv"))?)?;
    }
    eprintln!(
        "{} {} runs finished; report with: endonav experiment report {}",
        if args.only.is_empty() { "all" } else { "the" },
        runs.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The runs `--only` names (all of the grid without it); an unknown name lists the known.
fn selected_runs(spec: &ExperimentSpec, only: &[String]) -> Result<Vec<agent::experiment::RunId>> {
    let all = spec.runs();
    if only.is_empty() {
        return Ok(all);
    }
    only.iter()
        .map(|name| {
            all.iter()
                .copied()
                .find(|id| id.name() == *name)
                .ok_or_else(|| {
                    let known: Vec<String> = all.iter().map(|id| id.name()).collect();
                    anyhow::anyhow!(
                        "--only {name}: no such run in the spec (its runs: {})",
                        known.join(", ")
                    )
                })
        })
        .collect()
}

/// `endonav experiment plan`: the folder made ready and its runs listed.
fn plan(args: &PlanArgs) -> Result<ExitCode> {
    let (spec, x) = open_grid(&args.spec, &args.out, true, !args.dry_run)?;
    let runs: Vec<serde_json::Value> = spec
        .runs()
        .into_iter()
        .map(|id| {
            let status = match x.status(id) {
                RunStatus::New => "new",
                RunStatus::Restart => "restart",
                RunStatus::Resume => "resume",
                RunStatus::Finished => "finished",
            };
            serde_json::json!({
                "name": id.name(),
                "reward": id.reward.name().to_lowercase(),
                "seed": id.seed,
                "status": status,
                "dir": x.run_dir(id),
            })
        })
        .collect();
    if args.json {
        let doc = serde_json::json!({ "dir": x.dir, "runs": runs });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        for r in &runs {
            println!(
                "{:<16} {}",
                r["name"].as_str().unwrap_or(""),
                r["status"].as_str().unwrap_or("")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The finished marker of a run from the last row of its `metrics.csv` (the trainer always
/// evaluates at the final step; `wall_s` there is summed over all sessions of the run).
fn finished_of(metrics_csv: &Path) -> Result<Finished> {
    let text = std::fs::read_to_string(metrics_csv)
        .with_context(|| format!("reading {}", metrics_csv.display()))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let last: Vec<&str> = lines.next_back().unwrap_or_default().split(',').collect();
    let cell = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .and_then(|i| last.get(i))
            .map(|v| v.to_string())
    };
    let parsed = cell("exploration_steps")
        .and_then(|s| s.parse::<u64>().ok())
        .zip(cell("wall_s").and_then(|s| s.parse::<f64>().ok()));
    let Some((exploration_steps, wall_s)) = parsed else {
        bail!(
            "{}: no final row with exploration_steps and wall_s",
            metrics_csv.display()
        );
    };
    Ok(Finished {
        exploration_steps,
        wall_s,
    })
}

fn report(dir: &Path) -> Result<ExitCode> {
    let x = ExperimentDir::open(dir)?;
    eprintln!(
        "evaluating the finished runs' best models and the baselines ({}) on {} episodes each \
         (cached in {})",
        x.spec.baselines.join(", "),
        x.spec.learner.eval_episodes,
        dir.join("evals").display()
    );
    let a = analyse(&x)?;
    let fig = dir.join("fig_success.png");
    crate::experiment_fig::draw_success(&x.spec, &a, &fig)?;
    let md = markdown(&x, &a);
    let p = dir.join("REPORT.md");
    std::fs::write(&p, md).with_context(|| format!("writing {}", p.display()))?;
    eprintln!("wrote {} and {}", p.display(), fig.display());
    Ok(ExitCode::SUCCESS)
}

/// `mean ± sd` with `digits` decimals, `–` when undefined.
fn pm(v: Option<(f64, f64)>, digits: usize) -> String {
    match v {
        Some((m, s)) if m.is_finite() => format!("{m:.digits$} ± {s:.digits$}"),
        _ => "–".into(),
    }
}

/// The p-value as the paper prints it.
fn p_text(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// Table 2/3 row cells of a controller: success, across seeds, time, path ratio, force,
/// exploration steps.
fn table_row(r: &Row, baseline: bool) -> String {
    let s = &r.pooled;
    let success = pm(Some((100.0 * s.success_rate, 100.0 * s.success_rate_sd)), 0);
    let seeds = if baseline {
        "–".into()
    } else {
        pm(spread(&r.seed_success), 1)
    };
    let time = pm(s.procedure_time_s.zip(s.procedure_time_s_sd), 1);
    let path = pm(Some((100.0 * s.path_ratio, 100.0 * s.path_ratio_sd)), 1);
    let force = pm(Some((s.mean_tip_force_n, s.mean_tip_force_n_sd)), 3);
    let steps = if baseline {
        "–".into()
    } else {
        let v: Vec<f64> = r.best_steps.iter().map(|&n| n as f64).collect();
        pm(spread(&v), 0)
    };
    let n = if baseline {
        "–".into()
    } else {
        r.seeds.len().to_string()
    };
    format!(
        "| {} | {n} | {} | {success} | {seeds} | {time} | {path} | {force} | {steps} |",
        r.label, s.episodes
    )
}

fn test_row(t: &PairedTest) -> String {
    match t.test {
        Some(r) => format!(
            "| {} − {} | {} | {} | {:+.3} | {:.3} | {:.1} | {} | {} |",
            t.a,
            t.b,
            t.metric.title(),
            r.n,
            r.mean_diff,
            r.t,
            r.df,
            p_text(r.p),
            if r.p < ALPHA { "yes" } else { "no" }
        ),
        None => format!(
            "| {} − {} | {} | – | – | – | – | – | too few values |",
            t.a,
            t.b,
            t.metric.title()
        ),
    }
}

const TEST_HEADER: &str = "| pair | metric | n | mean difference | t | df | p | p < 0.05 |\n\
                           |---|---|---|---|---|---|---|---|\n";

/// The target subset as its indices per side.
fn targets_text(t: &env::TargetSubset) -> String {
    let set = match t.set() {
        anatomy::TargetSet::Mca => String::new(),
        other => format!(" {other}"),
    };
    match t.indices() {
        Ok(ix) => format!("{ix:?}{set} of each side"),
        Err(_) => format!("{t:?}"),
    }
}

/// The report's markdown.
pub fn markdown(x: &ExperimentDir, a: &Analysis) -> String {
    let spec = &x.spec;
    let mut s = String::new();
    let _ = writeln!(s, "# Experiment `{}`\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(s, "{}\n", spec.description);
    }
    let _ = writeln!(
        s,
        "- rewards: {}; seeds: {:?}; {} exploration steps per run (learner `{}` compute, \
         LSTM {}, hidden {:?}, {} updates per step)",
        spec.rewards
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>()
            .join(", "),
        spec.seeds,
        spec.learner.total_steps,
        format!("{:?}", spec.learner.compute).to_lowercase(),
        spec.learner.lstm_units,
        spec.learner.hidden,
        spec.learner.updates_per_step,
    );
    let _ = writeln!(
        s,
        "- training: cases {}, targets {}, augmentation {}",
        spec.train.cases.join(", "),
        targets_text(&spec.train.targets),
        if spec.train.augmentation.enabled {
            let g = &spec.train.augmentation;
            format!("height × {:?}, width × {:?}", g.height_range, g.width_range)
        } else {
            "off".into()
        }
    );
    let _ = writeln!(
        s,
        "- evaluation: cases {}, targets {}, {} episodes (deterministic policy, seed {}), \
         every {} exploration steps; the best model of a run is its evaluation with the \
         highest success rate",
        spec.eval.cases.join(", "),
        targets_text(&spec.eval.targets),
        spec.learner.eval_episodes,
        spec.learner.eval_seed,
        spec.learner.eval_every_steps
    );
    if !spec.wall_clock.is_empty() {
        let _ = writeln!(s, "- wall-clock: {}", spec.wall_clock);
    }
    let walls: Vec<f64> = spec
        .runs()
        .into_iter()
        .filter_map(|id| x.finished(id).map(|f| f.wall_s))
        .collect();
    if let Some((m, sd)) = spread(&walls) {
        let _ = writeln!(
            s,
            "- measured training wall-clock per run: {m:.0} ± {sd:.0} s over {} finished runs",
            walls.len()
        );
    }
    if !a.unfinished.is_empty() {
        let _ = writeln!(
            s,
            "- **unfinished runs (left out of the tables):** {}",
            a.unfinished.join(", ")
        );
    }

    let _ = writeln!(s, "\n## Results (the paper's Table 2/3 layout)\n");
    let _ = writeln!(
        s,
        "Every row runs the same evaluation episodes. Reward rows pool the episodes of the best \
         model of every seed: mean ± SD over episodes (success: of the 0/100 indicator; \
         procedure time: successful episodes; path ratio: unsuccessful episodes, 100 when all \
         succeed; tip force: over all steps), `across seeds` is the mean ± SD of the seeds' \
         success rates, exploration steps are those of the best models (mean ± SD over seeds). \
         Baselines are scripted controllers on the same episodes.\n"
    );
    let _ = writeln!(
        s,
        "| controller | seeds | episodes | success (%) | success across seeds (%) | procedure time (s) | path ratio (%) | mean tip force (N) | exploration steps |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in &a.rewards {
        let _ = writeln!(s, "{}", table_row(r, false));
    }
    for r in &a.baselines {
        let _ = writeln!(s, "{}", table_row(r, true));
    }

    let _ = writeln!(
        s,
        "\n### Spread across seeds\n\nEach seed's best model summarised on its own, then \
         mean ± SD over the seeds (the training's seed-to-seed spread).\n"
    );
    let _ = writeln!(
        s,
        "| reward | seeds | success (%) | procedure time (s) | path ratio (%) | mean tip force (N) | exploration steps |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for r in &a.rewards {
        let per_seed: Vec<env::MetricsSummary> =
            r.episodes.iter().map(|e| env::summarise(e)).collect();
        let col = |f: &dyn Fn(&env::MetricsSummary) -> Option<f64>| -> Vec<f64> {
            per_seed.iter().filter_map(f).collect()
        };
        let steps: Vec<f64> = r.best_steps.iter().map(|&n| n as f64).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.label,
            r.seeds.len(),
            pm(spread(&col(&|m| Some(100.0 * m.success_rate))), 1),
            pm(spread(&col(&|m| m.procedure_time_s)), 1),
            pm(spread(&col(&|m| Some(100.0 * m.path_ratio))), 1),
            pm(spread(&col(&|m| Some(m.mean_tip_force_n))), 3),
            pm(spread(&steps), 0),
        );
    }

    let _ = writeln!(s, "\n## Against push-only\n");
    let _ = writeln!(
        s,
        "Two-tailed paired t-test of success (percentage points, reward − push-only) over \
         every (seed, episode) pair; a reward beats push-only when the difference is positive \
         and p < {ALPHA}.\n"
    );
    let baselines_text = a
        .baselines
        .iter()
        .map(|b| format!("{} {:.1} %", b.label, 100.0 * b.pooled.success_rate))
        .collect::<Vec<_>>()
        .join(", ");
    for v in &a.verdicts {
        let own = a
            .rewards
            .iter()
            .find(|r| r.label == v.reward)
            .map_or(f64::NAN, |r| 100.0 * r.pooled.success_rate);
        let line = match v.test {
            Some(t) => format!(
                "- **{}** {own:.1} % ({baselines_text}): {:+.1} points against push-only, \
                 p = {} (n = {}) → {}",
                v.reward,
                t.mean_diff,
                p_text(t.p),
                t.n,
                if v.beats_push {
                    "beats push-only significantly"
                } else {
                    "does **not** beat push-only significantly"
                }
            ),
            None => format!("- **{}**: too few episodes for a test", v.reward),
        };
        let _ = writeln!(s, "{line}");
    }

    let _ = writeln!(s, "\n## Paired t-tests between rewards\n");
    let _ = writeln!(
        s,
        "Seed k of one reward paired with seed k of the other on the same episodes; procedure \
         time on episodes both succeeded in, path ratio on episodes both failed.\n"
    );
    if a.reward_pairs.is_empty() {
        let _ = writeln!(s, "(one reward only)");
    } else {
        s.push_str(TEST_HEADER);
        for t in &a.reward_pairs {
            let _ = writeln!(s, "{}", test_row(t));
        }
    }

    let _ = writeln!(s, "\n## Paired t-tests against the baselines\n");
    s.push_str(TEST_HEADER);
    for t in &a.against_baselines {
        let _ = writeln!(s, "{}", test_row(t));
    }

    let _ = writeln!(
        s,
        "\n## Welch's t-test on the seeds' success rates\n\nUnpaired, unequal variances: \
         whether the seed-to-seed spread of training hides the difference (needs ≥ 2 seeds \
         per reward).\n"
    );
    if a.seed_welch.is_empty() {
        let _ = writeln!(s, "(one reward only)");
    } else {
        s.push_str(TEST_HEADER);
        for t in &a.seed_welch {
            let _ = writeln!(s, "{}", test_row(t));
        }
    }

    let _ = writeln!(
        s,
        "\n## One-way ANOVA over the rewards\n\nPer-episode values of every seed's best model, \
         one group per reward.\n"
    );
    let _ = writeln!(
        s,
        "| metric | F | df | p | p < 0.05 |\n|---|---|---|---|---|"
    );
    for (m, r) in &a.anova {
        let line = match r {
            Some(r) => format!(
                "| {} | {:.3} | {:.0}, {:.0} | {} | {} |",
                m.title(),
                r.f,
                r.df_between,
                r.df_within,
                p_text(r.p),
                if r.p < ALPHA { "yes" } else { "no" }
            ),
            None => format!(
                "| {} | – | – | – | needs ≥ 2 rewards with values |",
                m.title()
            ),
        };
        let _ = writeln!(s, "{line}");
    }

    let _ = writeln!(
        s,
        "\n## Learning curves\n\n![success against exploration steps](fig_success.png)\n\n\
         Evaluation success of every run (thin) and the mean over seeds (thick) against \
         exploration steps; the baselines' success on the same episodes as horizontal lines.\n"
    );

    if !a.consistency.is_empty() {
        let _ = writeln!(
            s,
            "## Re-evaluation check\n\nEach best model re-evaluated on the evaluation episodes \
             against the success its run logged in `metrics.csv` (they must agree: same \
             episodes, deterministic policy).\n\n| run | logged (%) | re-evaluated (%) |\n|---|---|---|"
        );
        for c in &a.consistency {
            let _ = writeln!(s, "| {} | {:.1} | {:.1} |", c.run, c.logged, c.reevaluated);
        }
    }
    s
}
