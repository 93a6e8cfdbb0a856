//! One control step of the simulator (both devices), on one thread: in an analytic bent
//! tube (no anatomy), and in the built-in case `vasc01` after a scripted deployment up the
//! right ICA. The scenario figure the issue asks for (deployment toward the MCA, random
//! actions) is `endonav bench sim`; these are the micro-benchmarks to profile against.
//!
//! Run: `cargo bench -p endonav-physics --bench step`. Each iteration restarts from the
//! same deployed state (cloned) and runs a fixed batch of control steps, so every
//! iteration does the same work.

use std::hint::black_box;

use anatomy::{builtin_case, CaseLumen, Lumen, Side};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::DVec3;
use physics::{tube::Tubes, Action, DeviceAction, DriveLimits, Insertion, Sim, SimParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Control steps per iteration.
const BATCH: usize = 20;

fn push(v_wire: f64, v_cath: f64) -> Action {
    Action {
        guidewire: DeviceAction {
            translation_mm_s: v_wire,
            rotation_rad_s: 0.0,
        },
        catheter: DeviceAction {
            translation_mm_s: v_cath,
            rotation_rad_s: 0.0,
        },
    }
}

/// Random actions at the full speed limits (as the env's exploration).
fn random_actions(d: &DriveLimits, seed: u64) -> Vec<Action> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (vt, vr) = (d.max_translation_mm_s, d.max_rotation_rad_s);
    (0..BATCH)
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
        .collect()
}

fn bench_steps<L: Lumen>(c: &mut Criterion, name: &str, lumen: &L, sim: &Sim, actions: &[Action]) {
    let mut g = c.benchmark_group("sim");
    g.throughput(Throughput::Elements(actions.len() as u64));
    g.bench_function(name, |b| {
        b.iter_batched(
            || sim.clone(),
            |mut s| {
                for a in actions {
                    black_box(s.step(lumen, black_box(a)).ok());
                }
                s
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let mut p = SimParams::default();
    p.solver.timings = false;
    let drive = DriveLimits::default();

    // bent tube of radius 1.5 mm: 40 mm straight, a 90° bend of radius 20 mm, 60 mm out
    let quarter = 0.5 * std::f64::consts::PI;
    let tube = Tubes::bent(
        DVec3::ZERO,
        DVec3::Z,
        DVec3::X,
        40.0,
        20.0,
        quarter,
        60.0,
        1.5,
    );
    let mut sim = Sim::new(
        p,
        drive,
        Insertion {
            point_mm: DVec3::ZERO,
            direction: DVec3::Z,
        },
    )
    .unwrap();
    sim.reset(0.0, 0.0);
    for _ in 0..16 {
        sim.step(&tube, &push(30.0, 24.0)).unwrap();
    }
    bench_steps(
        c,
        "bent_tube_random_actions",
        &tube,
        &sim,
        &random_actions(&drive, 1),
    );

    // vasc01, right ICA: wire 10 mm ahead of the catheter, 60 mm in
    let case = builtin_case("vasc01").unwrap();
    let lumen = CaseLumen::new(&case).unwrap();
    let ins = Insertion::from(case.insertion(Side::Right).unwrap());
    let mut sim = Sim::new(p, drive, ins).unwrap();
    sim.reset(0.0, 0.0);
    for _ in 0..15 {
        sim.step(&lumen, &push(30.0, 25.0)).unwrap();
    }
    bench_steps(
        c,
        "vasc01_ica_random_actions",
        &lumen,
        &sim,
        &random_actions(&drive, 2),
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
