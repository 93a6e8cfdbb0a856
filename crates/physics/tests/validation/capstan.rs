//! Capstan: a rod pushed through a bend of total angle θ against a dead end, sliding on the
//! outer wall with Coulomb friction μ, transmits F·e^(−μθ) of the base push F to its tip
//! (dP/ds = −μ·P/R along a bend of radius R: the normal load of a compressed rod on the
//! outer wall is P/R per unit length).

use glam::DVec3;
use physics::{
    tube::{Capped, Tubes},
    Action, Device, DeviceAction, DriveLimits, Insertion, Sim,
};

use crate::common::{rel, straight_params};

/// Push a straight wire along +z from the origin through a bend of radius 10 mm and angle
/// `theta` (a tight lumen of radius 0.3 mm) into an end wall 3 mm past the bend; return
/// (base push, tip force) at the end of each step once the tip presses on the end wall.
fn push_through_bend(mu: f64, theta: f64) -> Vec<(f64, f64)> {
    let (bend_r, lumen_r, entry, exit) = (10.0, 0.3, 2.0, 3.0);
    let start = DVec3::Z * entry;
    let (tubes, end, end_dir) = Tubes::new()
        .with_segment(DVec3::Z * -5.0, start, lumen_r)
        .with_arc(start, DVec3::Z, DVec3::X, bend_r, theta, lumen_r);
    let lumen = Capped {
        inner: tubes.with_segment(end, end + end_dir * (exit + 5.0), lumen_r),
        point_mm: end + end_dir * exit,
        normal: end_dir,
    };
    let mut p = straight_params();
    p.friction = mu;
    // only the end wall within 1 mm of the tip: the bend ends 3 mm before it
    p.tip_force_length_mm = 1.0;
    let mut sim = Sim::new(
        p,
        DriveLimits::default(),
        Insertion {
            point_mm: DVec3::ZERO,
            direction: DVec3::Z,
        },
    )
    .unwrap();
    let r = p.guidewire.outer_radius_mm();
    let length = entry + bend_r * theta + exit - r;
    let wire = |v: f64| Action {
        guidewire: DeviceAction {
            translation_mm_s: v,
            rotation_rad_s: 0.0,
        },
        ..Action::default()
    };
    // through the bend at 15 mm/s to 1 mm before the end, then slowly into it
    while sim.inserted_length_mm(Device::Guidewire) < length - 1.0 {
        sim.step(&lumen, &wire(15.0)).expect("through the bend");
    }
    let mut out = Vec::new();
    for _ in 0..60 {
        let o = sim.step(&lumen, &wire(1.5)).expect("pushing into the end");
        let push = o.base_force_n.z;
        let tip = o.tip_force_n.length();
        if tip > 2e-3 {
            out.push((push, tip));
        }
        if push > 0.08 {
            break;
        }
    }
    out
}

#[test]
fn a_rod_pushed_through_a_bend_transmits_f_exp_minus_mu_theta() {
    let mut worst: f64 = 0.0;
    for (mu, theta) in [
        (0.1, std::f64::consts::FRAC_PI_2),
        (0.1, std::f64::consts::PI),
        (0.2, std::f64::consts::PI),
    ] {
        let loads = push_through_bend(mu, theta);
        assert!(
            loads.len() >= 3,
            "μ {mu}, θ {theta}: the tip pressed on the end ({loads:?})"
        );
        let theory = (-mu * theta).exp();
        for &(push, tip) in &loads {
            let err = rel(tip / push, theory);
            eprintln!(
                "capstan μ = {mu}, θ = {:.0}°: push {push:.4e} N, tip {tip:.4e} N, ratio {:.4} vs e^(−μθ) = {theory:.4} ({:.1} %)",
                theta.to_degrees(),
                tip / push,
                100.0 * err
            );
            worst = worst.max(err);
            assert!(
                err <= 0.10,
                "μ {mu}, θ {theta}: ratio {} vs {theory}",
                tip / push
            );
        }
    }
    eprintln!("capstan: worst error {:.1} %", 100.0 * worst);
}
