//! `PhysicsSim`: the [`Simulator`] that runs the `physics` crate's elastic-rod mechanics.
//!
//! Why an adapter: the env speaks in its own plain data (tracking points, tip forces in N,
//! inserted lengths); the physics crate speaks in rod nodes and step outputs. This file is
//! the one place that converts between them, so neither side knows the other's internals.

use anatomy::Lumen;
use physics::{
    Action, DeviceAction, DriveLimits, Insertion, Sim, SimParams, StepOutput, StepStats,
};

use crate::error::{EnvError, Result};
use crate::params::EnvParams;
use crate::sim::{DeviceCommand, DeviceStart, DeviceState, SimFailure, SimSnapshot, Simulator};

/// The physics simulator behind the env's [`Simulator`] interface.
#[derive(Clone, Debug)]
pub struct PhysicsSim {
    params: SimParams,
    drive: DriveLimits,
    sim: Option<Sim>,
    spacing_mm: f64,
    last_stats: Option<StepStats>,
}

impl PhysicsSim {
    /// A physics simulator for the task `env`: the mechanics from `params`, the control
    /// period and speed limits from `env` (see [`PhysicsSim::drive_limits`]).
    pub fn new(params: SimParams, env: &EnvParams) -> Result<Self> {
        params
            .validate()
            .map_err(|e| EnvError::param("physics", e.to_string()))?;
        let drive = Self::drive_limits(env);
        drive
            .validate()
            .map_err(|e| EnvError::param("physics", e.to_string()))?;
        Ok(PhysicsSim {
            params,
            drive,
            sim: None,
            spacing_mm: env.tracking_spacing_mm,
            last_stats: None,
        })
    }

    /// The simulator of the task `env`: its mechanics (`env.physics`) and its drive.
    pub fn for_task(env: &EnvParams) -> Result<Self> {
        Self::new(env.physics, env)
    }

    /// The rod simulator of the current episode (diagnostics: nodes, wall forces, base
    /// force); `None` before the first reset.
    pub fn sim(&self) -> Option<&Sim> {
        self.sim.as_ref()
    }

    /// Solver statistics of the last step (substeps, convergence, residual, contacts);
    /// `None` before the first step of an episode.
    pub fn last_stats(&self) -> Option<&StepStats> {
        self.last_stats.as_ref()
    }

    /// The physics parameters in use.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The drive of the task `env`: its control period and its speed limits at action ±1
    /// (the env holds the one copy; the physics clamps commands to them).
    pub fn drive_limits(env: &EnvParams) -> DriveLimits {
        DriveLimits {
            control_dt_s: env.dt_s(),
            max_translation_mm_s: env.max_translation_mm_s,
            max_rotation_rad_s: env.max_rotation_rad_s(),
        }
    }

    fn snapshot(sim: &Sim, spacing: f64, out: Option<&StepOutput>) -> SimSnapshot {
        use physics::Device as D;
        let dev = |d: D| DeviceState {
            tracking_mm: [0.0, 1.0, 2.0].map(|k| sim.point_along_from_tip(d, k * spacing)),
            inserted_mm: sim.inserted_length_mm(d),
            rotation_rad: sim.rotation_rad(d),
        };
        let f = sim.tip_force_n().length();
        let fc = sim.device_tip_force_n(D::Catheter).length();
        let fl = sim.device_tip_force_n(sim.leading_device()).length();
        let (shape, cath_shape) = match out {
            Some(o) => (
                o.guidewire_nodes_mm.iter().rev().copied().collect(),
                o.catheter_nodes_mm.iter().rev().copied().collect(),
            ),
            None => (
                vec![sim.tip_mm(D::Guidewire)],
                vec![sim.tip_mm(D::Catheter)],
            ),
        };
        SimSnapshot {
            catheter: dev(D::Catheter),
            guidewire: dev(D::Guidewire),
            tip_force_n: f,
            tip_force_max_n: out.map_or(f, |o| o.tip_force_max_n).max(f),
            catheter_tip_force_n: fc,
            catheter_tip_force_max_n: out.map_or(fc, |o| o.catheter_tip_force_max_n).max(fc),
            lead_tip_force_n: fl,
            lead_tip_force_max_n: out.map_or(fl, |o| o.lead_tip_force_max_n).max(fl),
            residual_n: out.map_or(0.0, |o| o.stats.residual_n),
            guidewire_shape_mm: shape,
            catheter_shape_mm: cath_shape,
        }
    }
}

impl Simulator for PhysicsSim {
    fn reset(
        &mut self,
        _lumen: &dyn Lumen,
        start: &DeviceStart,
    ) -> Result<SimSnapshot, SimFailure> {
        let mut sim = Sim::new(
            self.params,
            self.drive,
            Insertion {
                point_mm: start.insertion_point_mm,
                direction: start.insertion_direction,
            },
        )
        .map_err(|e| SimFailure::new(e.to_string()))?;
        sim.reset(start.guidewire_rotation_rad, start.catheter_rotation_rad);
        self.spacing_mm = start.tracking_spacing_mm;
        self.last_stats = None;
        let snap = Self::snapshot(&sim, self.spacing_mm, None);
        self.sim = Some(sim);
        Ok(snap)
    }

    fn step(
        &mut self,
        lumen: &dyn Lumen,
        command: &DeviceCommand,
    ) -> Result<SimSnapshot, SimFailure> {
        let sim = self
            .sim
            .as_mut()
            .ok_or_else(|| SimFailure::new("step before reset"))?;
        if (command.duration_s - self.drive.control_dt_s).abs() > 1e-12 {
            return Err(SimFailure::new(format!(
                "command lasts {} s but the physics steps {} s",
                command.duration_s, self.drive.control_dt_s
            )));
        }
        let act = |v: crate::sim::DeviceVelocity| DeviceAction {
            translation_mm_s: v.translation_mm_s,
            rotation_rad_s: v.rotation_rad_s,
        };
        let out = sim
            .step(
                lumen,
                &Action {
                    catheter: act(command.catheter),
                    guidewire: act(command.guidewire),
                },
            )
            .map_err(|e| SimFailure::new(e.to_string()))?;
        self.last_stats = Some(out.stats);
        Ok(Self::snapshot(sim, self.spacing_mm, Some(&out)))
    }
}
