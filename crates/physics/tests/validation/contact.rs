//! Wall contact and friction: the contact multipliers are forces in newtons that balance
//! the base push, and friction slides at μ·N.

use glam::DVec3;
use physics::{
    tube::{ClosedTube, Tubes},
    Action, DeviceAction, Loads, Sim, SimParams,
};

use crate::common::{rel, sim_z, straight_params};

fn total_wall_force(sim: &Sim) -> DVec3 {
    sim.contact_force_n().iter().copied().sum()
}

#[test]
fn straight_rod_pressed_on_an_end_wall_carries_ea_delta_over_l() {
    // wire along the axis of a closed tube whose end wall is at z = 12 mm; laid out so that
    // its tip sphere reaches δ into the wall, then relaxed: the wall pushes it back by δ
    let p = straight_params();
    let r = p.guidewire.outer_radius_mm();
    let ea = p.guidewire.axial_stiffness_n();
    let tube = ClosedTube {
        origin_mm: DVec3::ZERO,
        axis: DVec3::Z,
        radius_mm: 1.0,
        length_mm: 12.0,
    };
    let delta = 1e-3;
    let l = 12.0 - r + delta;
    let mut sim = sim_z(p);
    sim.deploy_straight(l, 0.0).unwrap();
    sim.relax(&tube, 200).expect("converges");
    let wall = total_wall_force(&sim);
    let base = sim.base_force_n();
    // the wall is a compliant constraint (1/k_w) in series with the rod (L/E·A)
    let kw = sim.params().solver.wall_stiffness_n_per_mm;
    let theory = delta / (l / ea + 1.0 / kw);
    eprintln!(
        "end wall: wall force {:.6e} N, base push {:.6e} N, δ/(L/E·A + 1/k_w) = {theory:.6e} N (E·A·δ/L = {:.6e} N)",
        -wall.z,
        base.z,
        ea * delta / l
    );
    assert!(rel(-wall.z, theory) < 0.02, "wall force vs theory");
    assert!(
        (wall + base).length() < 0.02 * base.length(),
        "wall force balances the base push"
    );
    assert!(
        sim.contact_force_n()
            .iter()
            .filter(|f| f.length() > 0.0)
            .count()
            == 1,
        "only the tip touches"
    );
}

#[test]
fn rod_pushed_into_a_closed_tube_balances_the_base_push() {
    // a wire entering a dead-end tube (rounded end at z = 31 mm, as vessel ends are) at 3°
    // to its axis: it bends onto the side wall, then is pushed on until its tip presses
    // into the end; at equilibrium the wall forces (end and side) balance the force of the
    // insertion base
    let mut p = straight_params();
    p.friction = 0.0;
    // forces here are ~10⁻² N with 17 nodes in contact: 10⁻⁶ N of residual is plenty for a
    // 2 % balance (convergence is linear among the many contacts)
    p.solver.tolerance_n = 1e-6;
    p.solver.step_tolerance_mm = 1e-4;
    let tube =
        Tubes::new().with_segment(DVec3::new(0.0, 0.0, -20.0), DVec3::new(0.0, 0.0, 30.0), 1.0);
    let tilt: f64 = 0.05;
    let dir = DVec3::new(tilt.sin(), 0.0, tilt.cos());
    let mut sim = Sim::new(
        p,
        physics::DriveLimits::default(),
        physics::Insertion {
            point_mm: DVec3::ZERO,
            direction: dir,
        },
    )
    .unwrap();
    sim.deploy_straight(20.0, 0.0).unwrap();
    sim.relax(&tube, 500).expect("rests on the side wall");
    let push = Action {
        guidewire: DeviceAction {
            translation_mm_s: 15.0,
            rotation_rad_s: 0.0,
        },
        ..Action::default()
    };
    for _ in 0..6 {
        sim.step(&tube, &push).expect("pushing into a closed tube");
    }
    let st = sim.relax(&tube, 3000).expect("equilibrium");
    let wall = total_wall_force(&sim);
    let base = sim.base_force_n();
    let end_wall: f64 = sim
        .contact_force_n()
        .iter()
        .zip(sim.nodes_mm())
        .filter(|(_, x)| x.z > 30.0)
        .map(|(f, _)| -f.z)
        .sum();
    let contacts = sim
        .contact_force_n()
        .iter()
        .filter(|f| f.length() > 0.0)
        .count();
    eprintln!(
        "closed tube: base force ({:.4e}, {:.4e}) N, wall ({:.4e}, {:.4e}) N (end {end_wall:.4e} N), imbalance {:.2e} of |base|, {contacts} contacts, {} iterations",
        base.x,
        base.z,
        wall.x,
        wall.z,
        (wall + base).length() / base.length(),
        st.iterations
    );
    assert!(
        sim.tip_mm(physics::Device::Guidewire).z > 30.0,
        "the tip reached the rounded end"
    );
    assert!(end_wall > 1e-4, "the end pushes back");
    assert!(base.z > 1e-4, "the base pushes");
    assert!((wall + base).length() < 0.02 * base.length());
    assert!(st.penetration_mm <= 0.05);
}

#[test]
fn friction_slides_at_mu_times_the_normal_preload() {
    // a straight wire lying on the wall of a straight tube (its axis 1 − r off the tube
    // axis), pressed onto it by a distributed load, pushed and then pulled along the tube:
    // while it slides, the base force along the tube is ±μ·N
    for (mu, q) in [(0.1, 2e-5), (0.05, 5e-5)] {
        let mut p = straight_params();
        p.friction = mu;
        let r = p.guidewire.outer_radius_mm();
        let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, 1.0, 20.0, 200.0);
        let start = DVec3::X * (1.0 - r);
        let mut sim = Sim::new(
            p,
            physics::DriveLimits::default(),
            physics::Insertion {
                point_mm: start,
                direction: DVec3::Z,
            },
        )
        .unwrap();
        sim.deploy_straight(40.0, 0.0).unwrap();
        sim.set_loads(Loads {
            distributed_n_per_mm: DVec3::X * q,
            ..Loads::default()
        });
        sim.relax(&tube, 200).unwrap();
        for dir in [1.0, -1.0] {
            let act = Action {
                guidewire: DeviceAction {
                    translation_mm_s: 10.0 * dir,
                    rotation_rad_s: 0.0,
                },
                ..Action::default()
            };
            let mut out = None;
            for _ in 0..6 {
                out = Some(sim.step(&tube, &act).expect("sliding"));
            }
            let out = out.unwrap();
            // normal preload: the sum of the normal multipliers (the load minus what the
            // clamp carries near the base)
            let normal: f64 = -out.contact_force_n.iter().map(|f| f.x).sum::<f64>();
            let applied = q * out.guidewire_inserted_mm;
            let push = out.base_force_n.z;
            eprintln!(
                "friction μ = {mu}, {}: base force {push:.4e} N, μ·N = {:.4e} N (N = {normal:.4e} N of {applied:.4e} N applied), error {:.2} %",
                if dir > 0.0 { "push" } else { "pull" },
                mu * normal,
                100.0 * rel(push * dir, mu * normal)
            );
            assert!(rel(normal, applied) < 0.05, "the preload reaches the wall");
            assert!(rel(push * dir, mu * normal) < 0.05, "sliding force μ·N");
        }
    }
}

#[test]
fn without_friction_sliding_costs_nothing() {
    let mut p: SimParams = straight_params();
    p.friction = 0.0;
    let r = p.guidewire.outer_radius_mm();
    let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, 1.0, 20.0, 200.0);
    let mut sim = Sim::new(
        p,
        physics::DriveLimits::default(),
        physics::Insertion {
            point_mm: DVec3::X * (1.0 - r),
            direction: DVec3::Z,
        },
    )
    .unwrap();
    sim.deploy_straight(40.0, 0.0).unwrap();
    sim.set_loads(Loads {
        distributed_n_per_mm: DVec3::X * 2e-5,
        ..Loads::default()
    });
    let act = Action {
        guidewire: DeviceAction {
            translation_mm_s: 10.0,
            rotation_rad_s: 0.0,
        },
        ..Action::default()
    };
    let mut push = 1.0;
    for _ in 0..4 {
        push = sim.step(&tube, &act).unwrap().base_force_n.z;
    }
    assert!(push.abs() < 1e-7, "push {push}");
}
