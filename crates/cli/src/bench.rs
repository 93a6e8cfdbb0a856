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
use physics::{Action, DeviceAction, SimParams};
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
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run a benchmark.
pub fn run(cmd: BenchCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        BenchCmd::Sim(args) => bench_sim(args),
        BenchCmd::Env(args) => crate::bench_env::run(args),
    }
}

fn bench_sim(args: SimArgs) -> anyhow::Result<ExitCode> {
    if args.steps == 0 || args.episode_steps == 0 {
        anyhow::bail!("--steps and --episode-steps must be ≥ 1");
    }
    let case = crate::common::load_case(&args.case)?;
    let side: Side = args.side.into();
    let lumen = CaseLumen::new(&case)?;
    let mut params = SimParams::default();
    params.solver.timings = true;
    let (mut sim, ins) = sim_for(&case, side, params)?;
    let targets = case.targets_on(side);
    if targets.is_empty() {
        anyhow::bail!("case '{}' has no targets on the {side:?} side", case.name);
    }
    let pilots: Vec<Pilot> = targets
        .iter()
        .map(|t| Pilot::new(&case, &lumen, &ins, t))
        .collect::<anyhow::Result<_>>()?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let (vt, vr) = (params.max_translation_mm_s, params.max_rotation_rad_s);
    let (mut timed, mut wall_s, mut episodes) = (0usize, 0.0f64, 0usize);
    let (mut sum_nodes, mut sum_wire, mut sum_cath, mut iters, mut facts, mut rejected) =
        (0usize, 0.0, 0.0, 0u64, 0u64, 0u64);
    let mut deploy_dist = 0.0;
    let mut timings = physics::StageTimings::default();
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
        for a in &actions {
            let o = sim.step(&lumen, a)?;
            sum_nodes += o.stats.nodes;
            sum_wire += o.guidewire_inserted_mm;
            sum_cath += o.catheter_inserted_mm;
            iters += o.stats.iterations as u64;
            facts += o.stats.factorizations as u64;
            rejected += o.stats.rejected_substeps as u64;
            timings.accumulate(&o.stats.timings);
        }
        wall_s += t0.elapsed().as_secs_f64();
        timed += n;
        episodes += 1;
    }
    let sps = timed as f64 / wall_s;
    let rtf = sps * params.control_dt_s;
    let per_step_us = |s: f64| 1e6 * s / timed as f64;
    let report = serde_json::json!({
        "case": case.name,
        "side": format!("{side:?}"),
        "control_steps": timed,
        "episodes": episodes,
        "wall_s": wall_s,
        "control_steps_per_second": sps,
        "real_time_factor": rtf,
        "mean_nodes": sum_nodes as f64 / timed as f64,
        "mean_guidewire_inserted_mm": sum_wire / timed as f64,
        "mean_catheter_inserted_mm": sum_cath / timed as f64,
        "mean_deployed_tip_to_target_mm": deploy_dist / episodes as f64,
        "newton_iterations_per_step": iters as f64 / timed as f64,
        "factorizations_per_step": facts as f64 / timed as f64,
        "rejected_substeps": rejected,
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
        println!(
            "  mean {:.0} nodes, wire {:.0} mm, catheter {:.0} mm inserted; {:.1} Newton iterations and {:.1} factorisations per step; {rejected} substeps rolled back",
            sum_nodes as f64 / timed as f64,
            sum_wire / timed as f64,
            sum_cath / timed as f64,
            iters as f64 / timed as f64,
            facts as f64 / timed as f64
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
