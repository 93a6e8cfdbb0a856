//! What a control step returns: device shapes, tips, contact forces, the tip forces of
//! both devices and of the leading one, and solver statistics.
//!
//! **Why plain data.** The env computes observations, rewards (R4–R6 use the tip force)
//! and safety metrics from this struct alone; it never reaches into the simulator's state.
//! All forces are in newtons, all positions in millimetres (world frame).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::rod::Device;

/// Wall-clock time spent per stage of a step, s. These are the only non-deterministic
/// numbers in a [`StepOutput`]: compare everything else for determinism.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Actuation, re-meshing, properties and the initial guess.
    pub insertion_s: f64,
    /// Lumen queries (signed distance + normal for every node, every iteration).
    pub wall_queries_s: f64,
    /// Frames, gradient, Newton matrix, contact activation and friction.
    pub assembly_s: f64,
    /// Projection, banded Cholesky, back-substitution and the position update.
    pub linear_solve_s: f64,
    /// Building the output.
    pub output_s: f64,
}

impl StageTimings {
    /// Sum of all stages, s.
    pub fn total_s(&self) -> f64 {
        self.insertion_s
            + self.wall_queries_s
            + self.assembly_s
            + self.linear_solve_s
            + self.output_s
    }

    /// Add another step's timings.
    pub fn accumulate(&mut self, o: &StageTimings) {
        self.insertion_s += o.insertion_s;
        self.wall_queries_s += o.wall_queries_s;
        self.assembly_s += o.assembly_s;
        self.linear_solve_s += o.linear_solve_s;
        self.output_s += o.output_s;
    }
}

/// Solver statistics of one control step (or one relaxation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepStats {
    /// Substeps run.
    pub substeps: u32,
    /// Newton iterations run, all substeps together.
    pub iterations: u32,
    /// Banded factorisations (one per Newton iteration, plus one per predictive contact
    /// pass and per rejected damping).
    pub factorizations: u32,
    /// Substeps that ended converged (residual below tolerance).
    pub converged_substeps: u32,
    /// Substeps rolled back because the solver could not keep the rod valid (a node in
    /// the wall, an edge strained by more than 30 %): the devices did not move in them.
    /// The env may treat a step with rollbacks as a soft failure.
    pub rejected_substeps: u32,
    /// Largest unbalanced nodal force at the end of the step, N.
    pub residual_n: f64,
    /// Deepest penetration of the rod surface into the wall at the end of any substep,
    /// mm (≤ 0: none).
    pub penetration_mm: f64,
    /// Nodes held on the wall at the end of the step.
    pub contacts: usize,
    /// Nodes of the composite rod (including the fixed base node).
    pub nodes: usize,
    /// Wall-clock time per stage (not deterministic).
    pub timings: StageTimings,
}

/// The state after one control step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepOutput {
    /// Guidewire centreline, base to tip, mm: the composite nodes it covers, then its
    /// exact tip point.
    pub guidewire_nodes_mm: Vec<DVec3>,
    /// Catheter centreline, base to tip, mm (as for the guidewire).
    pub catheter_nodes_mm: Vec<DVec3>,
    /// Guidewire distal end, mm.
    pub guidewire_tip_mm: DVec3,
    /// Catheter distal end, mm.
    pub catheter_tip_mm: DVec3,
    /// Inserted length of the guidewire beyond the insertion point, mm.
    pub guidewire_inserted_mm: f64,
    /// Inserted length of the catheter beyond the insertion point, mm.
    pub catheter_inserted_mm: f64,
    /// Guidewire rotation at the base, rad (unwrapped, cumulative).
    pub guidewire_rotation_rad: f64,
    /// Catheter rotation at the base, rad (unwrapped, cumulative).
    pub catheter_rotation_rad: f64,
    /// All composite nodes, base (the insertion point) to distal end, mm.
    pub nodes_mm: Vec<DVec3>,
    /// Arc length of each composite node from the insertion point, mm.
    pub node_arc_mm: Vec<f64>,
    /// Force of the wall on each composite node (normal multiplier + friction), N.
    pub contact_force_n: Vec<DVec3>,
    /// Guidewire tip force at the end of the step: resultant wall force on the composite
    /// nodes within `tip_force_length_mm` of the wire's distal end, whether or not the
    /// catheter covers them, N (see [`crate::Sim::device_tip_force_n`]). Like every wall
    /// force here it is an equilibrium force only as far as the step converged: judge it
    /// with [`StepStats::residual_n`].
    pub tip_force_n: DVec3,
    /// Largest magnitude of the guidewire tip force at the end of any substep of this
    /// step, N.
    pub tip_force_max_n: f64,
    /// Catheter tip force at the end of the step (as for the guidewire, at the catheter's
    /// distal end), N.
    pub catheter_tip_force_n: DVec3,
    /// Largest magnitude of the catheter tip force at the end of any substep, N.
    pub catheter_tip_force_max_n: f64,
    /// The device whose tip is distal at the end of the step (the guidewire when level).
    pub leading_device: Device,
    /// Tip force of the leading device at the end of the step, N.
    pub lead_tip_force_n: DVec3,
    /// Largest magnitude of the leading device's tip force at the end of any substep
    /// (whichever device led then), N.
    pub lead_tip_force_max_n: f64,
    /// Force the insertion base (guide catheter tip / robot) applies to the rod, N:
    /// its component along the insertion direction is the push (> 0) or pull.
    pub base_force_n: DVec3,
    /// Solver statistics.
    pub stats: StepStats,
}
