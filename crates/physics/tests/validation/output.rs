//! Step output: the guidewire tip force against beam theory, and determinism.

use glam::DVec3;
use physics::{tube::Tubes, Action, Device, DeviceAction, Loads, SimParams, StepOutput};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{rel, sim_z, straight_params};

#[test]
fn tip_force_is_the_wall_reaction_on_the_distal_wire() {
    // a straight wire of L = 30 mm along the axis of a tube of radius R; a transverse tip
    // load F bends it onto the wall. The wall carries what the cantilever cannot:
    // tip force = F − 3·E·I·δ/L³ with δ = R − r the tip's travel to the wall.
    let mut p = straight_params();
    p.friction = 0.0;
    let (ei, r) = (
        p.guidewire.bending_stiffness_n_mm2(),
        p.guidewire.outer_radius_mm(),
    );
    let (l, radius) = (30.0f64, 1.5);
    let delta = radius - r;
    let carried = 3.0 * ei * delta / l.powi(3);
    let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, radius, 10.0, 100.0);
    let mut sim = sim_z(p);
    let f = 2.0 * carried;
    sim.deploy_straight(l, 0.0).unwrap();
    sim.set_loads(Loads {
        tip_n: DVec3::X * f,
        ..Loads::default()
    });
    sim.relax(&tube, 500).unwrap();
    let tip = sim.tip_force_n();
    let theory = f - carried;
    eprintln!(
        "tip force {:.5e} N vs F − 3EIδ/L³ = {theory:.5e} N, error {:.2} %",
        -tip.x,
        100.0 * rel(-tip.x, theory)
    );
    assert!(rel(-tip.x, theory) < 0.02);
    assert!(tip.y.abs() < 1e-12 && tip.z.abs() < 1e-9);
    // a push that is held by the cantilever alone leaves the tip free
    sim.set_loads(Loads {
        tip_n: DVec3::X * 0.5 * carried,
        ..Loads::default()
    });
    sim.relax(&tube, 500).unwrap();
    assert_eq!(sim.tip_force_n(), DVec3::ZERO);
    assert!(sim.tip_mm(Device::Guidewire).x < delta);
}

fn random_action(rng: &mut ChaCha8Rng) -> Action {
    let mut d = || DeviceAction {
        translation_mm_s: rng.random_range(-20.0..40.0),
        rotation_rad_s: rng.random_range(-3.2..3.2),
    };
    Action {
        guidewire: d(),
        catheter: d(),
    }
}

fn run(seed: u64, steps: usize) -> Vec<StepOutput> {
    let lumen = Tubes::y_bifurcation(DVec3::ZERO, DVec3::Z, DVec3::X, 40.0, 2.0, 0.6, 40.0, 1.5);
    let mut p = SimParams::default();
    p.solver.timings = false;
    let mut sim = sim_z(p);
    sim.reset(0.3, 1.1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..steps)
        .map(|_| sim.step(&lumen, &random_action(&mut rng)).expect("step"))
        .collect()
}

#[test]
fn same_inputs_give_the_same_outputs_bit_for_bit() {
    let (a, b) = (run(7, 150), run(7, 150));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y);
        for (p, q) in x.nodes_mm.iter().zip(&y.nodes_mm) {
            assert_eq!(
                p.to_array().map(f64::to_bits),
                q.to_array().map(f64::to_bits)
            );
        }
        assert_eq!(
            x.tip_force_n.to_array().map(f64::to_bits),
            y.tip_force_n.to_array().map(f64::to_bits)
        );
    }
    // and the run did something: the devices moved and touched the wall
    let last = a.last().unwrap();
    assert!(last.guidewire_inserted_mm > 5.0);
    assert!(a
        .iter()
        .any(|o| o.contact_force_n.iter().any(|f| f.length() > 0.0)));
    // a different seed gives a different run
    assert_ne!(run(8, 150).last().unwrap().nodes_mm, last.nodes_mm);
}

#[test]
fn step_output_is_consistent() {
    let outs = run(3, 60);
    for o in &outs {
        assert_eq!(o.nodes_mm.len(), o.node_arc_mm.len());
        assert_eq!(o.nodes_mm.len(), o.contact_force_n.len());
        assert_eq!(o.stats.nodes, o.nodes_mm.len());
        assert!(o.tip_force_max_n >= o.tip_force_n.length());
        assert_eq!(*o.guidewire_nodes_mm.last().unwrap(), o.guidewire_tip_mm);
        assert_eq!(*o.catheter_nodes_mm.last().unwrap(), o.catheter_tip_mm);
        assert!(o.guidewire_inserted_mm >= 0.0 && o.catheter_inserted_mm >= 0.0);
        // the wall forces and the base force balance when converged
        if o.stats.converged_substeps == o.stats.substeps {
            let wall: DVec3 = o.contact_force_n.iter().copied().sum();
            assert!((wall + o.base_force_n).length() <= 1e-5 + 1e-3 * o.base_force_n.length());
        }
    }
}
