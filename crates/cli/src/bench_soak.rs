//! `endonav bench soak`: a long robustness run of the whole task, counting what must never
//! happen.
//!
//! Protocol: episodes cycle over the built-in cases; each has the paper's height/width
//! augmentation (0.7–1.3), a guidewire and a catheter drawn from the device presets, and a
//! wall friction drawn uniformly from the documented range 0.001–0.1 (stEVE's BeamAdapter
//! scenes span it; `physics::SimParams::friction`); even episodes are driven by uniform
//! random actions, odd ones by the scripted expert. Counted: panics (caught per episode),
//! non-finite observations or rewards, escapes (a device node more than
//! [`ESCAPE_TOLERANCE_MM`] outside the wall, by the same signed-distance lumen the simulator
//! uses), and solver failures (returned by the simulator and truncated on by the env: counted,
//! not fatal). Episode `k` depends only on `--seed` and `k`, whatever the thread count.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anatomy::{CaseLumen, Lumen, BUILTIN_NAMES};
use anyhow::{bail, Context, Result};
use env::evaluation::{make_controller, make_env};
use env::{CaseSet, TruncationReason};
use physics::DevicePreset;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How far a node may be outside the wall before it counts as an escape, mm: the contact
/// model is a penalty with sub-0.1 mm penetrations in the validation runs (physics tests,
/// robustness.rs), so 0.5 mm is 5× the worst seen there and still well below a wire radius
/// plus any vessel wall thickness.
pub const ESCAPE_TOLERANCE_MM: f64 = 0.5;

const GUIDEWIRES: [DevicePreset; 4] = [
    DevicePreset::Synchro14J,
    DevicePreset::Synchro14Angled,
    DevicePreset::Synchro14Straight,
    DevicePreset::SteveMicroGuidewire,
];
const CATHETERS: [DevicePreset; 5] = [
    DevicePreset::Echelon10,
    DevicePreset::Echelon10Angle45,
    DevicePreset::Echelon10Angle90,
    DevicePreset::Echelon10J,
    DevicePreset::SteveMicroCatheter,
];

/// Arguments of `endonav bench soak`.
#[derive(clap::Args, Debug)]
pub struct SoakArgs {
    /// Control steps in all (whole episodes: the run stops after the episode that crosses it).
    #[arg(long, default_value_t = 1_000_000)]
    pub steps: usize,
    /// Worker threads (episodes are independent).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Seed of the episodes' draws.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Default, serde::Serialize)]
struct Tally {
    steps: usize,
    episodes: usize,
    panics: usize,
    non_finite: usize,
    escapes: usize,
    worst_penetration_mm: f64,
    sim_errors: usize,
    /// The first few problems, for the report.
    problems: Vec<String>,
}

impl Tally {
    fn note(&mut self, what: String) {
        if self.problems.len() < 20 {
            self.problems.push(what);
        }
    }
}

fn one_episode(
    k: usize,
    seed: u64,
    cases: &[(String, Arc<CaseSet>)],
    base: &env::EnvParams,
) -> Result<Tally> {
    let mut t = Tally::default();
    let mut rng = ChaCha8Rng::seed_from_u64(env::derive_seed(seed, k as u64));
    let (name, set) = &cases[k % cases.len()];
    let mut p = base.clone();
    p.cases = vec![name.clone()];
    p.augmentation.enabled = true;
    p.physics.guidewire = GUIDEWIRES[rng.random_range(0..GUIDEWIRES.len())].params();
    p.physics.catheter = CATHETERS[rng.random_range(0..CATHETERS.len())].params();
    p.physics.friction = rng.random_range(0.001..=0.1);
    let what = format!(
        "episode {k} ({name}, friction {:.3}, seed {seed})",
        p.physics.friction
    );
    let mut e = make_env(&p, set).with_context(|| what.clone())?;
    let mut ctrl = make_controller(if k.is_multiple_of(2) {
        "random"
    } else {
        "expert"
    })?;
    ctrl.reset(rng.random());
    e.reset(Some(rng.random())).with_context(|| what.clone())?;
    let case = &e.case_data().context("no case after reset")?.case;
    let lumen = CaseLumen::new(case).with_context(|| what.clone())?;
    let (r_wire, r_cath) = (
        p.physics.guidewire.outer_radius_mm(),
        p.physics.catheter.outer_radius_mm(),
    );
    loop {
        let input = e.controller_input().context("env not reset")?;
        let action = ctrl.act(&input);
        let out = e.step(&action).with_context(|| what.clone())?;
        t.steps += 1;
        if !(out.reward.is_finite() && out.obs.iter().all(|v| v.is_finite())) {
            t.non_finite += 1;
            t.note(format!(
                "{what}: non-finite observation or reward at step {}",
                t.steps
            ));
        }
        if let Some(s) = e.snapshot() {
            let nodes = s
                .guidewire_shape_mm
                .iter()
                .map(|x| (x, r_wire))
                .chain(s.catheter_shape_mm.iter().map(|x| (x, r_cath)));
            for (x, r) in nodes {
                if !x.is_finite() {
                    t.non_finite += 1;
                    t.note(format!("{what}: non-finite node at step {}", t.steps));
                    continue;
                }
                let pen = lumen.wall(*x).signed_distance_mm + r;
                t.worst_penetration_mm = t.worst_penetration_mm.max(pen);
                if pen > ESCAPE_TOLERANCE_MM {
                    t.escapes += 1;
                    t.note(format!(
                        "{what}: a node {pen:.2} mm outside the wall at step {}",
                        t.steps
                    ));
                }
            }
        }
        if out.done() {
            break;
        }
    }
    if e.episode_metrics().and_then(|m| m.truncation.as_ref()) == Some(&TruncationReason::SimError)
    {
        t.sim_errors += 1;
    }
    t.episodes = 1;
    Ok(t)
}

/// Run `endonav bench soak`; exits with 1 when anything that must never happen happened.
pub fn run(a: SoakArgs) -> Result<ExitCode> {
    if a.steps == 0 || a.threads == 0 {
        bail!("--steps and --threads must be ≥ 1");
    }
    let base = crate::common::read_task(None)?;
    let cases: Vec<(String, Arc<CaseSet>)> = BUILTIN_NAMES
        .iter()
        .map(|n| Ok((n.to_string(), Arc::new(CaseSet::load(&[n.to_string()])?))))
        .collect::<env::Result<_>>()?;
    let next = AtomicUsize::new(0);
    let done_steps = AtomicUsize::new(0);
    let total = Mutex::new(Tally::default());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..a.threads {
            s.spawn(|| {
                while done_steps.load(Ordering::Relaxed) < a.steps {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let r =
                        catch_unwind(AssertUnwindSafe(|| one_episode(k, a.seed, &cases, &base)));
                    let mut tot = total.lock().unwrap_or_else(|p| p.into_inner());
                    match r {
                        Ok(Ok(t)) => {
                            done_steps.fetch_add(t.steps, Ordering::Relaxed);
                            tot.steps += t.steps;
                            tot.episodes += t.episodes;
                            tot.non_finite += t.non_finite;
                            tot.escapes += t.escapes;
                            tot.sim_errors += t.sim_errors;
                            tot.worst_penetration_mm =
                                tot.worst_penetration_mm.max(t.worst_penetration_mm);
                            for p in t.problems {
                                tot.note(p);
                            }
                        }
                        Ok(Err(e)) => {
                            // An error the env returned (not truncated on): a failure too.
                            tot.panics += 1;
                            tot.note(format!("episode {k}: error: {e:#}"));
                        }
                        Err(p) => {
                            tot.panics += 1;
                            let msg = p
                                .downcast_ref::<&str>()
                                .map(|s| s.to_string())
                                .or_else(|| p.downcast_ref::<String>().cloned())
                                .unwrap_or_default();
                            tot.note(format!("episode {k}: panic: {msg}"));
                        }
                    }
                }
            });
        }
    });
    let secs = start.elapsed().as_secs_f64();
    let t = total.into_inner().unwrap_or_else(|p| p.into_inner());
    let bad = t.panics + t.non_finite + t.escapes;
    if a.json {
        let mut v = serde_json::to_value(&t)?;
        v["seconds"] = serde_json::json!(secs);
        v["steps_per_s"] = serde_json::json!(t.steps as f64 / secs);
        v["threads"] = serde_json::json!(a.threads);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "soak: {} control steps, {} episodes in {:.0} s ({:.0} steps/s, {} threads)",
            t.steps,
            t.episodes,
            secs,
            t.steps as f64 / secs,
            a.threads
        );
        println!(
            "  panics/errors {}, non-finite {}, escapes {} (worst penetration {:.3} mm), solver failures truncated on {}",
            t.panics, t.non_finite, t.escapes, t.worst_penetration_mm, t.sim_errors
        );
        for p in &t.problems {
            println!("  {p}");
        }
    }
    Ok(if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
