//! Cantilevers with a transverse tip load: Euler–Bernoulli theory for small deflections,
//! the elastica (integrated here by shooting) for large ones, and the composite stiffness
//! where the catheter covers the wire.

use glam::DVec3;
use physics::{tube::FreeSpace, Device, Loads};

use crate::common::{rel, sim_z, straight_params};

/// Tip deflection (x) of a straight cantilever of `wire_mm` wire and `cath_mm` catheter
/// along +z, clamped at the origin, with a tip load `f_n` along +x, at equilibrium.
fn tip_under_load(wire_mm: f64, cath_mm: f64, f_n: f64) -> DVec3 {
    let mut sim = sim_z(straight_params());
    sim.deploy_straight(wire_mm, cath_mm).unwrap();
    sim.set_loads(Loads {
        tip_n: DVec3::X * f_n,
        ..Loads::default()
    });
    let st = sim.relax(&FreeSpace, 2000).expect("cantilever converges");
    assert!(st.residual_n < 1e-12);
    let d = if wire_mm >= cath_mm {
        Device::Guidewire
    } else {
        Device::Catheter
    };
    sim.tip_mm(d)
}

#[test]
fn small_deflection_matches_euler_bernoulli() {
    let p = straight_params();
    let ei = p.guidewire.bending_stiffness_n_mm2();
    let l = 30.0;
    // load for δ/L = 0.2 %: geometric nonlinearity is then ~1e-5 relative
    let f = 3.0 * ei * (0.002 * l) / l.powi(3);
    let tip = tip_under_load(l, 0.0, f);
    let theory = f * l.powi(3) / (3.0 * ei);
    let err = rel(tip.x, theory);
    eprintln!(
        "cantilever small deflection: {:.6} mm vs F·L³/3EI = {:.6} mm, error {:.3} %",
        tip.x,
        theory,
        100.0 * err
    );
    assert!(err < 0.02, "error {err}");
}

/// Large-deflection cantilever (tip load F ⊥ the clamp direction) by shooting on the
/// elastica EI·θ'' = −F·cos θ, θ(0) = 0, θ'(L) = 0, with RK4. Returns the tip (x, z).
fn elastica_tip(ei: f64, l: f64, f: f64) -> (f64, f64) {
    let steps = 20_000;
    let h = l / steps as f64;
    // state (θ, θ', x, z); returns the state at s = L for a trial θ'(0)
    let shoot = |k0: f64| -> [f64; 4] {
        let rhs = |y: [f64; 4]| [y[1], -f / ei * y[0].cos(), y[0].sin(), y[0].cos()];
        let mut y = [0.0, k0, 0.0, 0.0];
        for _ in 0..steps {
            let k1 = rhs(y);
            let y2: [f64; 4] = std::array::from_fn(|i| y[i] + 0.5 * h * k1[i]);
            let k2 = rhs(y2);
            let y3: [f64; 4] = std::array::from_fn(|i| y[i] + 0.5 * h * k2[i]);
            let k3 = rhs(y3);
            let y4: [f64; 4] = std::array::from_fn(|i| y[i] + h * k3[i]);
            let k4 = rhs(y4);
            y = std::array::from_fn(|i| {
                y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        y
    };
    // θ'(L) increases with θ'(0); θ'(0) ∈ (0, F·L/EI]
    let (mut lo, mut hi) = (0.0, f * l / ei);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid)[1] > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let y = shoot(0.5 * (lo + hi));
    (y[2], y[3])
}

#[test]
fn large_deflection_matches_the_elastica() {
    let p = straight_params();
    let ei = p.guidewire.bending_stiffness_n_mm2();
    let l = 30.0;
    for load in [1.0, 3.0] {
        // load parameter F·L²/EI
        let f = load * ei / (l * l);
        let (xe, ze) = elastica_tip(ei, l, f);
        let tip = tip_under_load(l, 0.0, f);
        // error of the tip position relative to the tip's displacement from the straight rod
        let disp = (xe * xe + (l - ze) * (l - ze)).sqrt();
        let err = ((tip.x - xe).powi(2) + (tip.z - ze).powi(2)).sqrt() / disp;
        eprintln!(
            "elastica F·L²/EI = {load}: sim ({:.4}, {:.4}) vs elastica ({xe:.4}, {ze:.4}) mm, error {:.3} % of {disp:.3} mm",
            tip.x, tip.z, 100.0 * err
        );
        assert!(err < 0.02, "error {err}");
        // and it is far from the linear prediction (the test can tell the two apart)
        let linear = f * l.powi(3) / (3.0 * ei);
        assert!(rel(tip.x, linear) > 0.05);
    }
}

#[test]
fn composite_bending_stiffness_is_the_sum_where_the_catheter_covers_the_wire() {
    let p = straight_params();
    let (ei_w, ei_c) = (
        p.guidewire.bending_stiffness_n_mm2(),
        p.catheter.bending_stiffness_n_mm2(),
    );
    let l = 30.0;
    // fully covered: EI = EI_w + EI_c
    let f = 1e-6;
    let tip = tip_under_load(l, l, f);
    let theory = f * l.powi(3) / (3.0 * (ei_w + ei_c));
    let err = rel(tip.x, theory);
    eprintln!(
        "composite (full cover): {:.6} mm vs {:.6} mm, error {:.3} %",
        tip.x,
        theory,
        100.0 * err
    );
    assert!(err < 0.02, "error {err}");
    assert!(
        rel(tip.x, f * l.powi(3) / (3.0 * ei_c)) > 0.1,
        "not the catheter alone"
    );
    // catheter over the proximal a mm only: stepped cantilever,
    // δ = F·[(L³ − (L−a)³)/(3·EI₁) + (L−a)³/(3·EI₂)]
    for a in [12.0, 21.3] {
        let tip = tip_under_load(l, a, f);
        let b3 = (l - a).powi(3);
        let theory = f * ((l.powi(3) - b3) / (3.0 * (ei_w + ei_c)) + b3 / (3.0 * ei_w));
        let err = rel(tip.x, theory);
        eprintln!(
            "composite (catheter over {a} mm): {:.6} mm vs {:.6} mm, error {:.3} %",
            tip.x,
            theory,
            100.0 * err
        );
        assert!(err < 0.02, "error {err}");
    }
}

#[test]
fn a_softer_distal_section_matches_two_section_beam_theory() {
    // a 30 mm wire whose last d = 8 mm has a fifth of the shaft's modulus, tip load F:
    // δ = F·[(L³ − d³)/(3·EI₁) + d³/(3·EI₂)] (∫ M·(L − s)/EI ds with M = F·(L − s))
    let mut p = straight_params();
    let (l, d) = (30.0f64, 8.0f64);
    p.guidewire.distal = Some(physics::DistalSection {
        length_mm: d,
        outer_diameter_mm: p.guidewire.outer_diameter_mm,
        inner_diameter_mm: 0.0,
        young_modulus_mpa: 0.2 * p.guidewire.young_modulus_mpa,
    });
    let (ei1, ei2) = (
        p.guidewire.bending_stiffness_n_mm2(),
        p.guidewire.bending_stiffness_at_n_mm2(0.0),
    );
    let compliance = (l.powi(3) - d.powi(3)) / (3.0 * ei1) + d.powi(3) / (3.0 * ei2);
    let f = 0.002 * l / compliance;
    let mut sim = sim_z(p);
    sim.deploy_straight(l, 0.0).unwrap();
    sim.set_loads(Loads {
        tip_n: DVec3::X * f,
        ..Loads::default()
    });
    sim.relax(&FreeSpace, 2000).expect("converges");
    let tip = sim.tip_mm(Device::Guidewire);
    let theory = f * compliance;
    let uniform = f * l.powi(3) / (3.0 * ei1);
    let err = rel(tip.x, theory);
    eprintln!(
        "two-section cantilever: {:.6} mm vs theory {theory:.6} mm (uniform shaft {uniform:.6} mm), error {:.3} %",
        tip.x,
        100.0 * err
    );
    assert!(err < 0.02, "error {err}");
    // (the soft section moves the tip 7.6 % beyond a uniform shaft's: more than the
    // tolerance, so the test tells them apart)
    assert!(rel(tip.x, uniform) > 0.05, "the soft section is soft");
}
