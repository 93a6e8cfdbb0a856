//! Device mechanics for endonav: a micro-guidewire inside a micro-catheter, pushed and
//! rotated at their bases through rigid vessels, with wall contact, Coulomb friction and
//! the devices' tip forces in newtons.
//!
//! **Model.** Both devices form one composite elastic rod along one arc length from the
//! insertion point (BeamAdapter's coaxial scheme): shared nodes, summed stiffness where the
//! catheter covers the wire, rest curvature blended by stiffness. The rod is clamped to
//! the insertion direction at the guide catheter tip and only the inserted length is
//! simulated. Bending uses discrete curvature in a parallel-transport frame from the base;
//! a device's rotation turns its rest shape about the tangent (1:1 transmission). Stretch
//! uses the devices' real axial stiffness (effectively inextensible). A device may have a
//! distal section of its own diameter and modulus. Devices and scenes come as named presets
//! from product and literature data ([`DevicePreset`], [`Preset`]; sources and the choice of
//! the default in `docs/devices.md`).
//!
//! **Tip forces.** A device's tip force is the resultant wall force on the composite nodes
//! of its distal segment, whether or not the other device covers them (shared nodes carry
//! both devices); each step reports the guidewire's, the catheter's and the leading
//! device's.
//!
//! **Solver.** Quasi-static: each substep is a few Newton iterations on the rod's energy
//! with a banded (O(n)) factorisation; the wall is a stiff compliant unilateral constraint
//! per node (compliance 1/k_w = 0.01 mm/N, so 10⁻⁵ mm of penetration per millinewton)
//! whose multiplier is read off as the contact force (N), with predictive contact passes
//! and a second-order correction onto curved walls; Coulomb friction by return mapping
//! onto the friction cone. See [`Sim`] for the step, [`SimParams`] for every setting of the
//! mechanics and [`DriveLimits`] for the control period and speed limits.
//!
//! **Units.** Millimetres, seconds, radians and newtons at every boundary (and inside:
//! E in N/mm² = MPa, E·I in N·mm²). The lumen is seen only through [`anatomy::Lumen`]
//! (signed distance, outward normal), so [`tube`] provides analytic tubes for tests.
//!
//! **Determinism.** A step is a pure function of the state, the action and the lumen:
//! same inputs, same outputs, bit for bit (only [`StageTimings`] varies).
#![warn(missing_docs)]
// The numeric kernels index several parallel arrays by node; index loops read better there.
#![allow(clippy::needless_range_loop)]

mod action;
mod band;
mod block;
mod contact;
mod elastic;
mod error;
mod guess;
mod output;
mod params;
mod presets;
mod rod;
mod sbend;
mod sim;
mod solver;
pub mod tube;

pub use action::{Action, DeviceAction, Insertion};
pub use error::SimError;
pub use output::{StageTimings, StepOutput, StepStats};
pub use params::{
    DeviceParams, DistalSection, DriveLimits, MeshParams, SimParams, SolverParams, TipShape,
};
pub use presets::{DevicePreset, Preset, ECHELON_SHAPED_ARC_MM, STEVE_J_TIP};
pub use rod::{Device, Loads};
pub use sbend::SBend;
pub use sim::{RelaxStats, Sim};
