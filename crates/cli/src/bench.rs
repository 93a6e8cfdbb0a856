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

/// The scene of `bench sim`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneArg {
    /// A built-in case (`--case`, `--side`): pilot deployment, then random actions.
    Case,
    /// The analytic S-bend of the MuJoCo peer benchmark (issue 13): a fixed push/rotate
    /// profile from an empty tube, the same as `benches/peers/mujoco_wire.py`.
    SBend,
}

/// Which devices the S-bend scene drives.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DevicesArg {
    /// The guidewire alone (the catheter stays withdrawn): the peer's counterpart.
    Wire,
    /// The guidewire, then the catheter following it 20 mm behind.
    Both,
}

/// Arguments of `bench sim`.
#[derive(clap::Args, Debug)]
pub struct SimArgs {
    /// Scene: a built-in case (default) or the peer benchmark's S-bend tube.
    #[arg(long, value_enum, default_value_t = SceneArg::Case)]
    pub scene: SceneArg,
    /// Devices driven in the S-bend scene (default: the guidewire alone).
    #[arg(long, value_enum)]
    pub devices: Option<DevicesArg>,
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
    match args.scene {
        SceneArg::SBend => return bench_sbend(&args),
        SceneArg::Case if args.devices.is_some() => {
            anyhow::bail!("--devices applies to --scene s-bend only")
        }
        SceneArg::Case => {}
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

/// Control steps per episode of the S-bend scene (13.3 s at 1/7.5 s).
const SBEND_EPISODE_STEPS: usize = 100;
/// The S-bend profile's push, mm/s (the same in `benches/peers/mujoco_wire.py`).
const SBEND_PUSH_MM_S: f64 = 10.0;
/// The S-bend profile's rotation speed of the guidewire, rad/s (sign alternating).
const SBEND_ROTATE_RAD_S: f64 = std::f64::consts::FRAC_PI_2;
/// Control steps between the rotation's sign changes.
const SBEND_ROTATE_HALF_PERIOD_STEPS: usize = 8;
/// With both devices, the catheter starts this many control steps after the wire (so it
/// follows 20 mm behind the wire's tip at 10 mm/s), not rotated.
const SBEND_CATHETER_DELAY_STEPS: usize = 15;

/// Action of control step `k` of an S-bend episode: the guidewire pushed at 10 mm/s and
/// rotated at ±π/2 rad/s (sign alternating every 8 steps); with both devices the catheter
/// is pushed at 10 mm/s from step 15 on.
fn sbend_action(k: usize, devices: DevicesArg) -> Action {
    let sign = if (k / SBEND_ROTATE_HALF_PERIOD_STEPS).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    };
    let catheter = match devices {
        DevicesArg::Both if k >= SBEND_CATHETER_DELAY_STEPS => DeviceAction {
            translation_mm_s: SBEND_PUSH_MM_S,
            rotation_rad_s: 0.0,
        },
        _ => DeviceAction::default(),
    };
    Action {
        guidewire: DeviceAction {
            translation_mm_s: SBEND_PUSH_MM_S,
            rotation_rad_s: sign * SBEND_ROTATE_RAD_S,
        },
        catheter,
    }
}

/// `bench sim --scene s-bend`: episodes of [`SBEND_EPISODE_STEPS`] control steps of the
/// fixed profile from an empty tube, all timed (the reset is not), until `--steps` steps.
fn bench_sbend(args: &SimArgs) -> anyhow::Result<ExitCode> {
    let devices = args.devices.unwrap_or(DevicesArg::Wire);
    let scene = physics::SBend::default();
    let tube = scene.tubes();
    let task = crate::simulate::load_task(args.task.as_deref(), args.params.as_deref())?;
    let mut params = task.physics;
    params.solver.timings = true;
    let drive = env::PhysicsSim::drive_limits(&task);
    let mut sim = physics::Sim::new(params, drive, scene.insertion())?;
    let actions: Vec<Action> = (0..SBEND_EPISODE_STEPS)
        .map(|k| sbend_action(k, devices))
        .collect();
    let (mut timed, mut wall_s, mut episodes) = (0usize, 0.0f64, 0usize);
    let mut cpu_s = Some(0.0f64);
    let (mut iters, mut facts, mut contacts, mut sum_nodes) = (0u64, 0u64, 0usize, 0usize);
    let mut residuals: Vec<f64> = Vec::with_capacity(args.steps);
    let mut penetration_max: f64 = 0.0;
    // the first episode's tip path along the centerline: (progress, distance from it), mm
    let mut path: Vec<(f64, f64)> = Vec::with_capacity(SBEND_EPISODE_STEPS);
    let mut outs: Vec<physics::StepOutput> = Vec::with_capacity(SBEND_EPISODE_STEPS);
    let mut last = physics::StepOutput::default();
    while timed < args.steps {
        sim.reset(0.0, 0.0);
        let n = SBEND_EPISODE_STEPS.min(args.steps - timed);
        outs.clear();
        let t0 = std::time::Instant::now();
        let c0 = thread_cpu_s();
        for a in &actions[..n] {
            let o = sim.step(&tube, a)?;
            outs.push(o);
        }
        wall_s += t0.elapsed().as_secs_f64();
        cpu_s = match (cpu_s, c0, thread_cpu_s()) {
            (Some(acc), Some(a), Some(b)) => Some(acc + (b - a)),
            _ => None,
        };
        for o in &outs {
            iters += o.stats.iterations as u64;
            facts += o.stats.factorizations as u64;
            contacts += o.stats.contacts;
            sum_nodes += o.stats.nodes;
            residuals.push(o.stats.residual_n);
            penetration_max = penetration_max.max(o.stats.penetration_mm);
            if episodes == 0 {
                path.push(scene.progress_mm(o.guidewire_tip_mm));
            }
        }
        if episodes == 0 {
            if let Some(o) = outs.pop() {
                last = o;
            }
        }
        timed += n;
        episodes += 1;
    }
    residuals.sort_unstable_by(f64::total_cmp);
    let res_pct = |q: f64| residuals[((residuals.len() - 1) as f64 * q).round() as usize];
    let sps = timed as f64 / wall_s;
    let sps_cpu = cpu_s.map(|c| timed as f64 / c);
    let (_, arc2_end) = scene.arc_ends_mm();
    let max_progress = path.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let max_off = path.iter().map(|p| p.1).fold(0.0, f64::max);
    let devices_name = match devices {
        DevicesArg::Wire => "wire",
        DevicesArg::Both => "both",
    };
    let report = serde_json::json!({
        "scene": "s-bend",
        "devices": devices_name,
        "friction": params.friction,
        "control_steps": timed,
        "episodes": episodes,
        "episode_steps": SBEND_EPISODE_STEPS,
        "wall_s": wall_s,
        "thread_cpu_s": cpu_s,
        "control_steps_per_second": sps,
        "control_steps_per_cpu_second": sps_cpu,
        "real_time_factor": sps * drive.control_dt_s,
        "mean_nodes": sum_nodes as f64 / timed as f64,
        "mean_contacts_per_step": contacts as f64 / timed as f64,
        "newton_iterations_per_step": iters as f64 / timed as f64,
        "factorizations_per_step": facts as f64 / timed as f64,
        "end_of_step_residual_n_p50": res_pct(0.5),
        "end_of_step_residual_n_p90": res_pct(0.9),
        "max_penetration_mm": penetration_max,
        "final_guidewire_inserted_mm": last.guidewire_inserted_mm,
        "final_catheter_inserted_mm": last.catheter_inserted_mm,
        "final_tip_progress_mm": path.last().map(|p| p.0),
        "max_tip_off_centerline_mm": max_off,
        "tip_passed_both_arcs": max_progress > arc2_end,
        "tip_progress_mm_every_10_steps": path.iter().step_by(10).map(|p| (p.0 * 10.0).round() / 10.0).collect::<Vec<_>>(),
        "threads": 1,
    });
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "endonav bench sim: S-bend, {devices_name}, μ = {}, {timed} control steps in {episodes} episodes",
            params.friction
        );
        println!(
            "  {sps:.0} control steps/s on one core, real-time factor {:.1}",
            sps * drive.control_dt_s
        );
        if let Some(c) = sps_cpu {
            println!("  {c:.0} control steps per second of this thread's CPU time");
        }
        println!(
            "  wire inserted {:.1} mm, tip {:.1} mm along the centerline (the second arc ends at {arc2_end:.1} mm), at most {max_off:.2} mm off it; {:.1} contacts, {:.1} Newton iterations per step",
            last.guidewire_inserted_mm,
            path.last().map_or(0.0, |p| p.0),
            contacts as f64 / timed as f64,
            iters as f64 / timed as f64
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
