//! The shaped guidewire tip: at rest it takes its rest shape exactly, and turning the base
//! by θ turns the tip's bending plane by θ (1:1 transmission).

use glam::DVec3;
use physics::{tube::FreeSpace, tube::Tubes, Action, Device, DeviceAction, DevicePreset};

use crate::common::{sim_z, tight_params};

/// The analytic rest shape of a wire of inserted length `l` along +z with a tip arc of
/// radius r and angle φ bending toward `u`: straight to l − rφ, then the arc.
fn rest_shape(l: f64, r: f64, phi: f64, u: DVec3, s: f64) -> DVec3 {
    let s0 = l - r * phi;
    if s <= s0 {
        DVec3::Z * s
    } else {
        let a = (s - s0) / r;
        DVec3::Z * (s0 + r * a.sin()) + u * (r * (1.0 - a.cos()))
    }
}

#[test]
fn free_shaped_tip_rests_in_its_rest_shape() {
    let p = tight_params();
    let (r, phi) = (p.guidewire.tip.radius_mm, p.guidewire.tip.angle_rad);
    let mut sim = sim_z(p);
    let l = 30.0;
    sim.deploy_straight(l, 0.0).unwrap();
    let st = sim.relax(&FreeSpace, 500).expect("relaxes");
    let [_, u, _] = sim.base_frame();
    let mut worst: f64 = 0.0;
    for (x, &s) in sim.nodes_mm().iter().zip(sim.node_arc_mm()) {
        worst = worst.max(x.distance(rest_shape(l, r, phi, u, s)));
    }
    let tip_err = sim
        .tip_mm(Device::Guidewire)
        .distance(rest_shape(l, r, phi, u, l));
    eprintln!(
        "rest shape: worst node error {worst:.2e} mm, tip error {tip_err:.2e} mm ({} iterations)",
        st.iterations
    );
    // the discrete polygon (0.5 mm sides) inscribed in the 3 mm arc: O(h²/R) ≈ 0.01 mm
    assert!(worst < 0.02, "worst node error {worst} mm");
    assert!(tip_err < 0.02, "tip error {tip_err} mm");
    // and it really bent: the tip sits r(1 − cos φ) = 1.5 mm off the axis toward u
    let tip = sim.tip_mm(Device::Guidewire);
    assert!((tip.dot(u) - r * (1.0 - phi.cos())).abs() < 0.02);
    // a relaxed rest shape carries no force: relaxing again does not move it
    let before: Vec<DVec3> = sim.nodes_mm().to_vec();
    let again = sim.relax(&FreeSpace, 10).unwrap();
    assert!(again.iterations <= 1);
    for (a, b) in before.iter().zip(sim.nodes_mm()) {
        assert!(a.distance(*b) < 1e-9);
    }
}

/// Angle of the tip's offset from the insertion axis in the base frame (u, v), rad.
fn bending_plane_angle(tip: DVec3, u: DVec3, v: DVec3) -> f64 {
    tip.dot(v).atan2(tip.dot(u))
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

#[test]
fn base_rotation_turns_the_tip_bending_plane_one_to_one() {
    // the 3 mm / 60° hand-shaped tip in a wide straight tube: its 1.5 mm tip offset never
    // touches the 3 mm radius (stEVE's J tip would reach 8.4 mm: it would lie on the wall)
    let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, 3.0, 20.0, 100.0);
    let mut p = tight_params();
    p.guidewire = DevicePreset::Synchro14Angled.params();
    for (theta0, turn_deg) in [(0.0f64, 30.0f64), (0.4, 90.0), (1.0, 200.0), (2.5, -135.0)] {
        let mut sim = sim_z(p);
        sim.reset(theta0, 0.0);
        let push = Action {
            guidewire: DeviceAction {
                translation_mm_s: 37.5,
                rotation_rad_s: 0.0,
            },
            ..Action::default()
        };
        for _ in 0..6 {
            sim.step(&tube, &push).unwrap();
        }
        sim.relax(&tube, 500).unwrap();
        let [_, u, v] = sim.base_frame();
        let a0 = bending_plane_angle(sim.tip_mm(Device::Guidewire), u, v);
        assert!(
            wrap(a0 - theta0).abs() < 1e-3,
            "initial plane {a0} vs rotation {theta0}"
        );
        // rotate by `turn` in 10 control steps (< 180°/s), no translation
        let turn = turn_deg.to_radians();
        let steps = 10;
        let w = turn / (steps as f64 * sim.drive().control_dt_s);
        let rot = Action {
            guidewire: DeviceAction {
                translation_mm_s: 0.0,
                rotation_rad_s: w,
            },
            ..Action::default()
        };
        for _ in 0..steps {
            sim.step(&tube, &rot).unwrap();
        }
        sim.relax(&tube, 500).unwrap();
        assert!((sim.rotation_rad(Device::Guidewire) - theta0 - turn).abs() < 1e-12);
        let a1 = bending_plane_angle(sim.tip_mm(Device::Guidewire), u, v);
        let err = wrap(a1 - a0 - turn);
        eprintln!(
            "rotation {turn_deg}° from {theta0} rad: bending plane turned {:.4}°, error {:.2e} rad",
            (a1 - a0).to_degrees(),
            err
        );
        assert!(err.abs() < 1e-3, "error {err} rad");
        // the tip still sits at its rest offset (no wind-up, no flattening)
        let off =
            (sim.tip_mm(Device::Guidewire) - DVec3::Z * sim.tip_mm(Device::Guidewire).z).length();
        assert!((off - 1.5).abs() < 0.02, "offset {off}");
    }
}
