//! Tip-force attribution (issue 12): a device's tip force is the wall force on the
//! composite nodes of its distal segment whether or not the other device covers them, so
//! the pair's tip force is never hidden under the catheter.

use glam::DVec3;
use physics::{tube::ClosedTube, Action, Device, DeviceAction, Sim};

use crate::common::{sim_z, straight_params};

/// A closed tube along +z, radius 1 mm, end wall at z = 30 mm.
fn dead_end() -> ClosedTube {
    ClosedTube {
        origin_mm: DVec3::ZERO,
        axis: DVec3::Z,
        radius_mm: 1.0,
        length_mm: 30.0,
    }
}

/// Relative error of a tip force against the base push it should balance.
fn balance(tip: DVec3, base: DVec3) -> f64 {
    (tip + base).length() / base.length()
}

fn report(sim: &Sim, what: &str) -> (DVec3, DVec3, DVec3, DVec3) {
    let base = sim.base_force_n();
    let wire = sim.device_tip_force_n(Device::Guidewire);
    let cath = sim.device_tip_force_n(Device::Catheter);
    let lead = sim.device_tip_force_n(sim.leading_device());
    eprintln!(
        "{what}: base push {:.4e} N; tip forces wire {:.4e}, catheter {:.4e}, lead ({:?}) {:.4e} N",
        base.z,
        wire.length(),
        cath.length(),
        sim.leading_device(),
        lead.length()
    );
    (base, wire, cath, lead)
}

#[test]
fn a_covered_pair_pushed_against_an_end_wall_reports_the_push_as_tip_force() {
    // both devices pushed together (the wire level with the catheter tip, inside it) into
    // a dead end until the drive pushes the pair's tip into the end wall
    let mut p = straight_params();
    p.friction = 0.0;
    let tube = dead_end();
    let mut sim = sim_z(p);
    sim.reset(0.0, 0.0);
    let push = DeviceAction {
        translation_mm_s: 15.0,
        rotation_rad_s: 0.0,
    };
    for _ in 0..16 {
        sim.step(
            &tube,
            &Action {
                guidewire: push,
                catheter: push,
            },
        )
        .expect("pushing into a dead end");
    }
    sim.relax(&tube, 3000).expect("equilibrium");
    assert_eq!(
        sim.inserted_length_mm(Device::Guidewire),
        sim.inserted_length_mm(Device::Catheter),
        "the wire is level with the catheter tip"
    );
    let (base, wire, cath, lead) = report(&sim, "covered pair");
    assert!(base.z > 1e-3, "the drive pushes ({} N)", base.z);
    assert!(balance(wire, base) <= 0.02, "guidewire tip force vs push");
    assert!(balance(cath, base) <= 0.02, "catheter tip force vs push");
    assert!(balance(lead, base) <= 0.02, "lead tip force vs push");
    // the force is on the wall, not an artefact of the window: it is the end wall's
    let end_wall: f64 = sim
        .contact_force_n()
        .iter()
        .zip(sim.nodes_mm())
        .filter(|(_, x)| x.z > 29.0)
        .map(|(f, _)| -f.z)
        .sum();
    assert!((end_wall - base.z).abs() <= 0.02 * base.z);
}

#[test]
fn a_wire_inside_the_catheter_or_ahead_of_it_gets_only_its_own_tip_force() {
    let mut p = straight_params();
    p.friction = 0.0;
    let tube = dead_end();
    let r_cath = p.catheter.outer_radius_mm();
    let r_wire = p.guidewire.outer_radius_mm();
    // the catheter leads by 4 mm (more than the 3 mm tip segment) and presses on the end
    let mut sim = sim_z(p);
    let l = 30.0 - r_cath + 1e-3;
    sim.deploy_straight(l - 4.0, l).unwrap();
    sim.relax(&tube, 500).expect("equilibrium");
    let (base, wire, cath, lead) = report(&sim, "wire 4 mm inside");
    assert!(base.z > 1e-4);
    assert_eq!(sim.leading_device(), Device::Catheter);
    assert_eq!(
        wire,
        DVec3::ZERO,
        "the wire touches only the catheter's lumen"
    );
    assert!(balance(cath, base) <= 0.02);
    assert!(balance(lead, base) <= 0.02);
    // the wire leads by 5 mm and presses on the end: the catheter tip is free
    let mut sim = sim_z(p);
    let l = 30.0 - r_wire + 1e-3;
    sim.deploy_straight(l, l - 5.0).unwrap();
    sim.relax(&tube, 500).expect("equilibrium");
    let (base, wire, cath, lead) = report(&sim, "wire 5 mm ahead");
    assert!(base.z > 1e-4);
    assert_eq!(sim.leading_device(), Device::Guidewire);
    assert!(balance(wire, base) <= 0.02);
    assert!(balance(lead, base) <= 0.02);
    assert_eq!(cath, DVec3::ZERO);
}
