//! `StubSim`: devices that slide along fixed routes with no mechanics, for tests.
//!
//! Why: rewards, termination, metrics, demonstrations and vectorised stepping must be tested
//! against values computable by hand, which a real rod simulation does not give. Here each
//! device tip sits exactly `inserted_mm` along a polyline route that starts at the
//! insertion point, so path lengths, speeds and forces are known in advance.

use anatomy::Lumen;
use glam::DVec3;

use crate::sim::{DeviceCommand, DeviceStart, DeviceState, SimFailure, SimSnapshot, Simulator};

/// Settings of [`StubSim`].
#[derive(Clone, Debug, PartialEq)]
pub struct StubParams {
    /// Candidate routes, mm (world frame); at reset the route whose first point is nearest the
    /// insertion point is used, with its first point moved onto the insertion point. Empty:
    /// a straight line from the insertion point along the insertion direction.
    /// Beyond its last point a route continues straight. Default: empty.
    pub routes_mm: Vec<Vec<DVec3>>,
    /// Tip force per mm of the guidewire tip's penetration beyond the lumen wall, N/mm.
    /// Default: 0.5.
    pub wall_stiffness_n_per_mm: f64,
    /// Substeps per control step over which `tip_force_max_n` is taken (≥ 1). Default: 4.
    pub substeps: usize,
    /// Fail on this step (1 = the first step after reset), to test failure handling.
    /// Default: never.
    pub fail_at_step: Option<usize>,
}

impl Default for StubParams {
    fn default() -> Self {
        StubParams {
            routes_mm: Vec::new(),
            wall_stiffness_n_per_mm: 0.5,
            substeps: 4,
            fail_at_step: None,
        }
    }
}

/// A kinematic simulator: both tips follow the route at their inserted lengths.
#[derive(Clone, Debug)]
pub struct StubSim {
    params: StubParams,
    route: Vec<DVec3>,
    spacing_mm: f64,
    inserted_mm: [f64; 2],
    rotation_rad: [f64; 2],
    steps: usize,
}

impl StubSim {
    /// A stub simulator with the given settings.
    pub fn new(params: StubParams) -> Self {
        StubSim {
            params,
            route: Vec::new(),
            spacing_mm: 2.0,
            inserted_mm: [0.0; 2],
            rotation_rad: [0.0; 2],
            steps: 0,
        }
    }

    /// Point at arc length `s_mm` along the route (extrapolated straight before its start
    /// and beyond its end).
    fn point(&self, s_mm: f64) -> DVec3 {
        let r = &self.route;
        if s_mm <= 0.0 {
            let d = (r[1] - r[0]).normalize();
            return r[0] + s_mm * d;
        }
        let mut acc = 0.0;
        for w in r.windows(2) {
            let len = w[0].distance(w[1]);
            if acc + len >= s_mm {
                return w[0].lerp(w[1], (s_mm - acc) / len);
            }
            acc += len;
        }
        let n = r.len();
        let d = (r[n - 1] - r[n - 2]).normalize();
        r[n - 1] + (s_mm - acc) * d
    }

    fn device(&self, k: usize) -> DeviceState {
        let s = self.inserted_mm[k];
        DeviceState {
            tracking_mm: [0.0, 1.0, 2.0].map(|j| self.point(s - j * self.spacing_mm)),
            inserted_mm: s,
            rotation_rad: self.rotation_rad[k],
        }
    }

    fn tip_force_n(&self, lumen: &dyn Lumen, guidewire_inserted_mm: f64) -> f64 {
        let tip = self.point(guidewire_inserted_mm);
        self.params.wall_stiffness_n_per_mm * lumen.wall(tip).signed_distance_mm.max(0.0)
    }

    fn snapshot(&self, tip_force_n: f64, tip_force_max_n: f64) -> SimSnapshot {
        let guidewire = self.device(1);
        let catheter = self.device(0);
        let wire_leads = guidewire.inserted_mm >= catheter.inserted_mm;
        SimSnapshot {
            catheter,
            guidewire,
            tip_force_n,
            tip_force_max_n,
            // the stub resolves only the guidewire's tip against the wall
            catheter_tip_force_n: 0.0,
            catheter_tip_force_max_n: 0.0,
            lead_tip_force_n: if wire_leads { tip_force_n } else { 0.0 },
            lead_tip_force_max_n: if wire_leads { tip_force_max_n } else { 0.0 },
            // the stub's forces are exact
            residual_n: 0.0,
            guidewire_shape_mm: guidewire.tracking_mm.to_vec(),
            catheter_shape_mm: catheter.tracking_mm.to_vec(),
        }
    }
}

impl Simulator for StubSim {
    fn reset(&mut self, lumen: &dyn Lumen, start: &DeviceStart) -> Result<SimSnapshot, SimFailure> {
        let p0 = start.insertion_point_mm;
        let nearest = self.params.routes_mm.iter().min_by(|a, b| {
            let da = a.first().map_or(f64::INFINITY, |q| q.distance(p0));
            let db = b.first().map_or(f64::INFINITY, |q| q.distance(p0));
            da.total_cmp(&db)
        });
        self.route = match nearest {
            Some(r) if r.len() >= 2 => {
                let mut r = r.clone();
                r[0] = p0;
                r
            }
            Some(_) => return Err(SimFailure::new("stub route needs at least 2 points")),
            None => vec![p0, p0 + 1000.0 * start.insertion_direction],
        };
        if self.route.windows(2).any(|w| w[0].distance(w[1]) < 1e-9) {
            return Err(SimFailure::new("stub route has coincident points"));
        }
        self.spacing_mm = start.tracking_spacing_mm;
        self.inserted_mm = [0.0; 2];
        self.rotation_rad = [start.catheter_rotation_rad, start.guidewire_rotation_rad];
        self.steps = 0;
        let f = self.tip_force_n(lumen, 0.0);
        Ok(self.snapshot(f, f))
    }

    fn step(
        &mut self,
        lumen: &dyn Lumen,
        command: &DeviceCommand,
    ) -> Result<SimSnapshot, SimFailure> {
        self.steps += 1;
        if self.params.fail_at_step == Some(self.steps) {
            return Err(SimFailure::new(format!(
                "stub failure injected at step {}",
                self.steps
            )));
        }
        let dt = command.duration_s;
        let v = [command.catheter, command.guidewire];
        let before = self.inserted_mm;
        for k in 0..2 {
            self.inserted_mm[k] = (before[k] + v[k].translation_mm_s * dt).max(0.0);
            self.rotation_rad[k] += v[k].rotation_rad_s * dt;
        }
        let n = self.params.substeps.max(1);
        let mut max_f: f64 = 0.0;
        let mut end_f = 0.0;
        for i in 1..=n {
            let s = before[1] + (self.inserted_mm[1] - before[1]) * i as f64 / n as f64;
            end_f = self.tip_force_n(lumen, s);
            max_f = max_f.max(end_f);
        }
        Ok(self.snapshot(end_f, max_f))
    }
}
