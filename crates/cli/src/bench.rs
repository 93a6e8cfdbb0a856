//! `endonav bench sim`: control steps per second of the device simulator on one core.
//!
//! Why a command and not only a criterion bench: the figure the issue asks for is a whole
//! scenario — both devices deployed from the cervical ICA toward the MCA of a built-in
//! case, then random actions — and BENCHMARKS.md records it with the command that made it.
//!
//! Protocol: each episode resets the devices, deploys them with the centreline pilot
//! toward an MCA target (untimed) until the guidewire tip is within 10 mm of it or
//! `--deploy-steps` have passed, then times `--episode-steps` control steps of uniform
//! random actions (both devices, ±40 mm/s, ±180°/s). Episodes cycle over the side's ten
//! targets until `--steps` control steps have been timed. One thread.

use std::process::ExitCode;

use anatomy::{CaseLumen, Side};
use physics::{Action, DeviceAction};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::simulate::{sim_for, Pilot, SideArg};

/// Benchmarks.
#[derive(clap::Subcommand, Debug)]
pub enum BenchCmd {
    /// Device simulator speed: control steps per second on one core.
    Sim(SimArgs),
    /// Environment steps per second (physics + task), 1 and 2 threads.
    Env(crate::bench_env::EnvArgs),
    /// Drawing time of the pictures (case, episode, frame, learning curve, PNG, GIF).
    Draw(crate::bench_draw::DrawArgs),
    /// Robustness soak: random and expert episodes over every built-in case with augmentation,
    /// random device presets and friction; counts panics, NaN, escapes, solver failures.
    Soak(crate::bench_soak::SoakArgs),
}

/// Arguments of `bench sim`.
#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Built-in case name or case JSON file.
    #[arg(long, default_value = "vasc01")]
    pub case: String,
    /// Which insertion.
    #[arg(long, value_enum, default_value_t = SideArg::Right)]
    pub side: SideArg,
    /// Timed control steps in all.
    #[arg(long, default_value_t = 2000)]
    pub steps: usize,
    /// Timed random-action steps per episode (after the deployment).
    #[arg(long, default_value_t = 50)]
    pub episode_steps: usize,
    /// Most pilot steps of the (untimed) deployment per episode.
    #[arg(long, default_value_t = 150)]
    pub deploy_steps: usize,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Task file: its `[physics]` table (a `preset` and/or any `SimParams` field, devices
    /// by name or in full, docs/devices.md) and drive; the defaults (`paper`) otherwise.
    #[arg(long)]
    pub task: Option<std::path::PathBuf>,
    /// Replaced by `--task` (physics settings go in its `[physics]` table).
    #[arg(long, hide = true)]
    pub params: Option<std::path::PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run a benchmark.
pub fn run(cmd: BenchCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        BenchCmd::Sim(args) => bench_sim(args),
        BenchCmd::Env(args) => crate::bench_env::run(args),
        BenchCmd::Draw(args) => crate::bench_draw::run(args),
        BenchCmd::Soak(args) => crate::bench_soak::run(args),
    }
}

fn bench_sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    if args.steps == 0 || args.episode_steps == 0 {
        anyhow::bail!("--steps and --episode-steps must be ≥ 1");
    }
    let case = crate::common::load_case(&args.case)?;
    let side: Side = args.side.into();
    let lumen = CaseLumen::new(&case)?;
    let task = crate::simulate::load_task(args.task.as_deref(), args.params.as_deref())?;
    let mut params = task.physics;
    params.solver.timings = true;
    let (mut sim, ins) = sim_for(&case, side, params, &task)?;
    let targets = case.targets_on(side);
    if targets.is_empty() {
        anyhow::bail!("case '{}' has no targets on the {side:?} side", case.name);
    }
    let pilots: Vec<Pilot> = targets
        .iter()
        .map(|t| Pilot::new(&case, &lumen, &ins, t))
        .collect::<anyhow::Result<_>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let drive = *sim.drive();
    let (vt, vr) = (drive.max_translation_mm_s, drive.max_rotation_rad_s);
    let (mut timed, mut wall_s, mut episodes) = (0usize, 0.0f64, 0usize);
    let mut cpu_s = Some(0.0f64);
    let (mut sum_nodes, mut sum_wire, mut sum_cath, mut iters, mut facts, mut rejected) =
        (0usize, 0.0, 0.0, 0u64, 0u64, 0u64);
    let mut deploy_dist = 0.0;
    let mut timings = physics::StageTimings::default();
    let mut per_step_iters: Vec<u32> = Vec::with_capacity(args.steps);
    let mut residuals: Vec<f64> = Vec::with_capacity(args.steps);
    let mut penetrations: Vec<f64> = Vec::with_capacity(args.steps);
    while timed < args.steps {
        let pilot = &pilots[episodes % pilots.len()];
        sim.reset(rng.random_range(0.0..std::f64::consts::TAU), 0.0);
        for _ in 0..args.deploy_steps {
            if pilot.distance_to_target(&sim) < 10.0 {
                break;
            }
            let a = pilot.action(&sim);
            sim.step(&lumen, &a)?;
        }
        deploy_dist += pilot.distance_to_target(&sim);
        let n = args.episode_steps.min(args.steps - timed);
        let actions: Vec<Action> = (0..n)
            .map(|_| {
                let mut d = || DeviceAction {
                    translation_mm_s: rng.random_range(-vt..vt),
                    rotation_rad_s: rng.random_range(-vr..vr),
                };
                Action {
                    guidewire: d(),
                    catheter: d(),
                }
            })
            .collect();
        let t0 = std::time::Instant::now();
        let c0 = thread_cpu_s();
        for a in &actions {
            let o = sim.step(&lumen, a)?;
            sum_nodes += o.stats.nodes;
            sum_wire += o.guidewire_inserted_mm;
            sum_cath += o.catheter_inserted_mm;
            iters += o.stats.iterations as u64;
            per_step_iters.push(o.stats.iterations);
            residuals.push(o.stats.residual_n);
            penetrations.push(o.stats.penetration_mm);
            facts += o.stats.factorizations as u64;
            rejected += o.stats.rejected_substeps as u64;
            timings.accumulate(&o.stats.timings);
        }
        wall_s += t0.elapsed().as_secs_f64();
        cpu_s = match (cpu_s, c0, thread_cpu_s()) {
            (Some(acc), Some(a), Some(b)) => Some(acc + (b - a)),
            _ => None,
        };
        timed += n;
        episodes += 1;
    }
    // iterations per step: the regular budget is substeps × iterations; steps above it
    // spent settle or recovery iterations
    per_step_iters.sort_unstable();
    let pct = |q: f64| per_step_iters[((per_step_iters.len() - 1) as f64 * q).round() as usize];
    let regular = params.solver.substeps * params.solver.iterations;
    let over_budget = per_step_iters.iter().filter(|&&i| i > regular).count();
    let (_, rej_all, _) = sim.solver_counters();
    // distance from equilibrium of the outputs: the largest unbalanced nodal force at the
    // end of each step
    residuals.sort_unstable_by(f64::total_cmp);
    let res_pct = |q: f64| residuals[((residuals.len() - 1) as f64 * q).round() as usize];
    // steps the env reports as unconverged (residual above env's 20 mN mark)
    let unconverged = residuals
        .iter()
        .filter(|&&r| r > env::UNCONVERGED_RESIDUAL_N)
        .count();
    // deepest penetration of the rod surface into the wall in any substep of a step
    penetrations.sort_unstable_by(f64::total_cmp);
    let pen_pct = |q: f64| penetrations[((penetrations.len() - 1) as f64 * q).round() as usize];
    let sps = timed as f64 / wall_s;
    // per core: steps per second of this thread's own CPU time (the same as `sps` on an
    // idle machine; higher where other processes share the core)
    let sps_cpu = cpu_s.map(|c| timed as f64 / c);
    let rtf = sps * drive.control_dt_s;
    let per_step_us = |s: f64| 1e6 * s / timed as f64;
    let report = serde_json::json!({
        "case": case.name,
        "side": format!("{side:?}"),
        "control_steps": timed,
        "episodes": episodes,
        "wall_s": wall_s,
        "thread_cpu_s": cpu_s,
        "control_steps_per_cpu_second": sps_cpu,
        "control_steps_per_second": sps,
        "real_time_factor": rtf,
        "mean_nodes": sum_nodes as f64 / timed as f64,
        "mean_guidewire_inserted_mm": sum_wire / timed as f64,
        "mean_catheter_inserted_mm": sum_cath / timed as f64,
        "mean_deployed_tip_to_target_mm": deploy_dist / episodes as f64,
        "newton_iterations_per_step": iters as f64 / timed as f64,
        "factorizations_per_step": facts as f64 / timed as f64,
        "rejected_substeps": rejected,
        "iterations_per_step_p50": pct(0.5),
        "iterations_per_step_p90": pct(0.9),
        "iterations_per_step_max": pct(1.0),
        "share_of_steps_over_regular_iterations": over_budget as f64 / timed as f64,
        "rejected_damped_newton_steps_all": rej_all,
        "end_of_step_residual_n_p50": res_pct(0.5),
        "end_of_step_residual_n_p90": res_pct(0.9),
        "end_of_step_residual_n_max": res_pct(1.0),
        "share_of_steps_unconverged": unconverged as f64 / timed as f64,
        "penetration_mm_p50": pen_pct(0.5),
        "penetration_mm_p90": pen_pct(0.9),
        "penetration_mm_max": pen_pct(1.0),
        "stage_us_per_step": {
            "insertion": per_step_us(timings.insertion_s),
            "wall_queries": per_step_us(timings.wall_queries_s),
            "assembly": per_step_us(timings.assembly_s),
            "linear_solve": per_step_us(timings.linear_solve_s),
            "output": per_step_us(timings.output_s),
        },
        "threads": 1,
    });
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "endonav bench sim: {} ({side:?}), {timed} control steps in {episodes} episodes",
            case.name
        );
        println!("  {sps:.0} control steps/s on one core, real-time factor {rtf:.1}");
        if let Some(c) = sps_cpu {
            println!("  {c:.0} control steps per second of this thread's CPU time");
        }
        println!(
            "  mean {:.0} nodes, wire {:.0} mm, catheter {:.0} mm inserted; {:.1} Newton iterations and {:.1} factorisations per step; {rejected} substeps rolled back",
            sum_nodes as f64 / timed as f64,
            sum_wire / timed as f64,
            sum_cath / timed as f64,
            iters as f64 / timed as f64,
            facts as f64 / timed as f64
        );
        println!(
            "  iterations per step: median {}, 90th percentile {}, max {}; {:.0} % of steps beyond the regular {regular}",
            pct(0.5),
            pct(0.9),
            pct(1.0),
            100.0 * over_budget as f64 / timed as f64
        );
        println!(
            "  largest unbalanced nodal force at the end of a step: median {:.1e} N, 90th percentile {:.1e} N, max {:.1e} N",
            res_pct(0.5),
            res_pct(0.9),
            res_pct(1.0)
        );
        println!(
            "  per step: insertion {:.0} µs, wall queries {:.0} µs, assembly {:.0} µs, linear solves {:.0} µs, output {:.0} µs",
            per_step_us(timings.insertion_s),
            per_step_us(timings.wall_queries_s),
            per_step_us(timings.assembly_s),
            per_step_us(timings.linear_solve_s),
            per_step_us(timings.output_s)
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// CPU time this thread has run, s (Linux: the first field of
/// `/proc/thread-self/schedstat`, in ns); `None` elsewhere.
pub(crate) fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
