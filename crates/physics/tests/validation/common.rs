//! Shared set-up for the validation tests.

use glam::DVec3;
use physics::{DriveLimits, Insertion, Sim, SimParams, TipShape};

/// Default parameters with a tight convergence tolerance and enough iterations per substep
/// to reach it: the tests compare equilibria with theory. (The defaults trade accuracy per
/// control step for speed: two substeps of two regular iterations each, a few more while
/// far from equilibrium; the rest of the way is made up over the following steps, like the
/// lag of a damped dynamics.)
pub fn tight_params() -> SimParams {
    let mut p = SimParams::default();
    p.solver.substeps = 4;
    p.solver.iterations = 12;
    p.solver.tolerance_n = 1e-11;
    p.solver.step_tolerance_mm = 1e-9;
    p.solver.timings = false;
    p
}

/// Tight parameters with both devices straight-tipped (for beam theory).
pub fn straight_params() -> SimParams {
    let mut p = tight_params();
    p.guidewire.tip = TipShape::STRAIGHT;
    p.catheter.tip = TipShape::STRAIGHT;
    p
}

/// A simulator inserting along +z from the origin.
pub fn sim_z(p: SimParams) -> Sim {
    Sim::new(
        p,
        DriveLimits::default(),
        Insertion {
            point_mm: DVec3::ZERO,
            direction: DVec3::Z,
        },
    )
    .expect("valid set-up")
}

/// Relative error |a − b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
