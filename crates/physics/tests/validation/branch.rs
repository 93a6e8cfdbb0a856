//! Branch selection: in a Y bifurcation, turning the shaped wire tip toward a branch and
//! advancing enters that branch — for both branches and several start angles — and the
//! catheter then follows the wire into it.

use glam::DVec3;
use physics::{tube::Tubes, Action, Device, DeviceAction, Sim, SimParams};

use crate::common::sim_z;

const JUNCTION_MM: f64 = 30.0;
const HALF_ANGLE: f64 = 0.7; // 40° each side

fn y_lumen() -> Tubes {
    // parent radius 1.5 mm along +z to the junction at z = 30 mm; daughters of radius
    // 1.2 mm at ±40° in the x–z plane (A toward +x, B toward −x)
    Tubes::y_bifurcation(
        DVec3::ZERO,
        DVec3::Z,
        DVec3::X,
        JUNCTION_MM,
        1.5,
        HALF_ANGLE,
        40.0,
        1.2,
    )
}

/// Run the wire for `steps` control steps at the given speeds.
fn drive(sim: &mut Sim, lumen: &Tubes, steps: usize, wire: DeviceAction, cath: DeviceAction) {
    for _ in 0..steps {
        sim.step(
            lumen,
            &Action {
                guidewire: wire,
                catheter: cath,
            },
        )
        .expect("step");
    }
}

/// Which daughter a point is in: Some(1) for A, Some(2) for B, None if still in the parent
/// or outside.
fn branch_of(lumen: &Tubes, p: DVec3) -> Option<usize> {
    if p.z < JUNCTION_MM + 3.0 {
        return None;
    }
    let (da, db) = (
        lumen.piece_signed_distance_mm(1, p),
        lumen.piece_signed_distance_mm(2, p),
    );
    if da < 0.0 && da < db {
        Some(1)
    } else if db < 0.0 {
        Some(2)
    } else {
        None
    }
}

fn steer_into(theta0: f64, toward: f64, p: SimParams) -> (Option<usize>, Option<usize>) {
    let lumen = y_lumen();
    let mut sim = sim_z(p);
    sim.reset(theta0, 0.0);
    let still = DeviceAction::default();
    // advance the wire to 8 mm before the junction
    drive(
        &mut sim,
        &lumen,
        5,
        DeviceAction {
            translation_mm_s: 33.0,
            rotation_rad_s: 0.0,
        },
        still,
    );
    // turn the tip toward the branch: bending direction cos θ·u + sin θ·v = ±x
    let [_, u, v] = sim.base_frame();
    let target_dir = DVec3::X * toward;
    let target = target_dir.dot(v).atan2(target_dir.dot(u));
    let now = sim.rotation_rad(Device::Guidewire);
    let tau = std::f64::consts::TAU;
    let turn = (target - now + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
    let dt = sim.drive().control_dt_s;
    let steps = (turn.abs() / (0.9 * std::f64::consts::PI * dt))
        .ceil()
        .max(1.0) as usize;
    drive(
        &mut sim,
        &lumen,
        steps,
        DeviceAction {
            translation_mm_s: 0.0,
            rotation_rad_s: turn / (steps as f64 * dt),
        },
        still,
    );
    // advance the wire 25 mm into the bifurcation
    drive(
        &mut sim,
        &lumen,
        6,
        DeviceAction {
            translation_mm_s: 31.25,
            rotation_rad_s: 0.0,
        },
        still,
    );
    let wire_branch = branch_of(&lumen, sim.tip_mm(Device::Guidewire));
    // then the catheter over the wire, to 38 mm (8 mm past the junction): 8 control steps
    // at full command, and up to 8 more where the drive held it back while the rod caught
    // up (a substep far from equilibrium pauses insertion)
    for _ in 0..16 {
        if sim.inserted_length_mm(Device::Catheter) >= 38.0 - 1e-9 {
            break;
        }
        drive(
            &mut sim,
            &lumen,
            1,
            still,
            DeviceAction {
                translation_mm_s: 35.625,
                rotation_rad_s: 0.0,
            },
        );
    }
    let cath_branch = branch_of(&lumen, sim.tip_mm(Device::Catheter));
    // every node stays inside the lumen
    for x in sim.nodes_mm() {
        assert!(
            lumen
                .piece_signed_distance_mm(0, *x)
                .min(lumen.piece_signed_distance_mm(1, *x))
                .min(lumen.piece_signed_distance_mm(2, *x))
                < 0.0
        );
    }
    (wire_branch, cath_branch)
}

#[test]
fn turning_the_tip_toward_a_branch_and_advancing_enters_it() {
    let mut p = SimParams::default();
    p.solver.timings = false;
    let mut failures = Vec::new();
    for theta0 in [0.0, 1.3, 2.6, 3.9, 5.2] {
        for (toward, want) in [(1.0, 1), (-1.0, 2)] {
            let (wire, cath) = steer_into(theta0, toward, p);
            eprintln!(
                "start {theta0:.1} rad, toward {}: wire in {wire:?}, catheter in {cath:?}",
                if want == 1 { "A" } else { "B" }
            );
            if wire != Some(want) || cath != Some(want) {
                failures.push((theta0, want, wire, cath));
            }
        }
    }
    assert!(failures.is_empty(), "missed branches: {failures:?}");
}
