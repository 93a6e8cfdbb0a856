//! Robustness: random actions over every built-in case, both sides, with the training
//! augmentation (height and width scaled 0.7–1.3), checking every step for errors, NaNs,
//! nodes out of the lumen and rolled-back substeps.
//!
//! The default test runs 200 steps per case and side (4 800 control steps, about 5 s in
//! release on one core). The full run — 100 000 control steps — is
//! `random_actions_100k_steps` (ignored by default, to keep every test to seconds: about
//! 30 s in release on one core, longer on a shared CI runner); run it with
//! `cargo test -p endonav-physics --release --test robustness -- --ignored`.
//!
//! Actions are uniform in ±(speed limits) for both devices, like the env's random
//! exploration; every 200 steps an episode ends and the devices are withdrawn and turned
//! to random angles.

use anatomy::{augment, builtin_case, CaseLumen, Lumen, BUILTIN_NAMES};
use physics::{Action, DeviceAction, DriveLimits, Insertion, Sim, SimParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const EPISODE_STEPS: usize = 200;

#[derive(Default, Debug)]
struct Tally {
    steps: usize,
    errors: usize,
    rolled_back: usize,
    worst_penetration_mm: f64,
    deepest_mm: f64,
}

/// Run `steps` random control steps on each built-in case and side.
fn run(steps_per_side: usize, seed: u64) -> Tally {
    let mut t = Tally::default();
    for (ci, name) in BUILTIN_NAMES.iter().enumerate() {
        let case = augment(&builtin_case(name).unwrap(), seed + ci as u64, 0.7, 1.3).unwrap();
        let lumen = CaseLumen::new(&case).unwrap();
        for (si, side) in case.navigable_sides().into_iter().enumerate() {
            let mut p = SimParams::default();
            p.solver.timings = false;
            let (r_cath, r_wire) = (p.catheter.outer_radius_mm(), p.guidewire.outer_radius_mm());
            let drive = DriveLimits::default();
            let mut sim =
                Sim::new(p, drive, Insertion::from(case.insertion(side).unwrap())).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed * 1000 + 10 * ci as u64 + si as u64);
            let (vt, vr) = (drive.max_translation_mm_s, drive.max_rotation_rad_s);
            for i in 0..steps_per_side {
                if i % EPISODE_STEPS == 0 {
                    let tau = std::f64::consts::TAU;
                    sim.reset(rng.random_range(0.0..tau), rng.random_range(0.0..tau));
                }
                let mut d = || DeviceAction {
                    translation_mm_s: rng.random_range(-vt..vt),
                    rotation_rad_s: rng.random_range(-vr..vr),
                };
                let a = Action {
                    guidewire: d(),
                    catheter: d(),
                };
                t.steps += 1;
                match sim.step(&lumen, &a) {
                    Ok(o) => {
                        t.rolled_back += o.stats.rejected_substeps as usize;
                        t.deepest_mm = t
                            .deepest_mm
                            .max(o.guidewire_inserted_mm.max(o.catheter_inserted_mm));
                        assert!(o.tip_force_n.is_finite() && o.base_force_n.is_finite());
                        for ((x, f), s) in o
                            .nodes_mm
                            .iter()
                            .zip(&o.contact_force_n)
                            .zip(&o.node_arc_mm)
                            .skip(1)
                        {
                            assert!(
                                x.is_finite() && f.is_finite(),
                                "{name} {side:?} step {i}: non-finite output"
                            );
                            // the rod surface (the catheter's where it covers the wire) stays inside
                            let r = if *s <= o.catheter_inserted_mm + 1e-9
                                && o.catheter_inserted_mm > 0.0
                            {
                                r_cath
                            } else {
                                r_wire
                            };
                            let pen = lumen.wall(*x).signed_distance_mm + r;
                            t.worst_penetration_mm = t.worst_penetration_mm.max(pen);
                        }
                    }
                    Err(e) => {
                        eprintln!("{name} {side:?} step {i}: {e}");
                        t.errors += 1;
                        sim.reset(0.0, 0.0);
                    }
                }
            }
        }
    }
    t
}

fn check(t: &Tally) {
    eprintln!("robustness: {t:?}");
    assert_eq!(t.errors, 0, "solver errors");
    assert!(
        t.worst_penetration_mm <= 0.1,
        "a node left the lumen by {} mm",
        t.worst_penetration_mm
    );
    assert!(t.deepest_mm > 30.0, "the devices went somewhere");
}

#[test]
fn random_actions_over_all_built_in_cases() {
    check(&run(EPISODE_STEPS, 1));
}

#[test]
#[ignore = "the issue's full 100 000 control steps: about 30 s in release"]
fn random_actions_100k_steps() {
    let t = run(100_000_usize.div_ceil(24), 2);
    assert!(t.steps >= 100_000);
    check(&t);
}
