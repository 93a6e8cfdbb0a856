//! Observations: what a fluoroscope would show, as 30 numbers in [−1, 1].
//!
//! Why this normalisation: positions are taken relative to the projected insertion point
//! (the guide catheter tip, which every case has and which is fixed during an episode) and
//! divided by one fixed length for all cases. A per-case bounding box would rescale the
//! image differently in every vasculature and under augmentation, so the same 5 mm push
//! would look different from case to case; a fixed millimetre scale keeps device speeds,
//! tip curvature and distances comparable across cases, which is what generalises.
//! The layout is documented in the crate docs and in [`observation_layout`].

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::action::{Action, ACTION_LEN};
use crate::projection::ProjectionParams;
use crate::sim::SimSnapshot;

/// Number of observation elements.
pub const OBS_LEN: usize = 30;

/// One observation (see the crate docs for the layout).
pub type Observation = [f32; OBS_LEN];

/// Offset of the catheter's current tracking points (6 values: p1 x', p1 y', p2 …, p3 …).
pub const OBS_CATHETER: usize = 0;
/// Offset of the guidewire's current tracking points (6 values).
pub const OBS_GUIDEWIRE: usize = 6;
/// Offset of the catheter's previous-step tracking points (6 values).
pub const OBS_CATHETER_PREV: usize = 12;
/// Offset of the guidewire's previous-step tracking points (6 values).
pub const OBS_GUIDEWIRE_PREV: usize = 18;
/// Offset of the target (x', y').
pub const OBS_TARGET: usize = 24;
/// Offset of the previous action (4 values, already in [−1, 1]).
pub const OBS_PREV_ACTION: usize = 26;

/// Both devices' tracking points projected to the image plane, mm (tip first).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tracking2d {
    /// Catheter points (x', y'), mm.
    pub catheter_mm: [[f64; 2]; 3],
    /// Guidewire points (x', y'), mm.
    pub guidewire_mm: [[f64; 2]; 3],
}

/// Project a snapshot's tracking points.
pub fn tracking_2d(s: &SimSnapshot, projection: &ProjectionParams) -> Tracking2d {
    Tracking2d {
        catheter_mm: s.catheter.tracking_mm.map(|p| projection.project(p)),
        guidewire_mm: s.guidewire.tracking_mm.map(|p| projection.project(p)),
    }
}

/// The fixed map from image-plane millimetres to observation units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsFrame {
    /// Image point that maps to (0, 0): the projected insertion point, mm.
    pub origin_mm: [f64; 2],
    /// Image distance that maps to 1.0, mm.
    pub scale_mm: f64,
}

impl ObsFrame {
    /// The frame for an episode: origin at the projected insertion point.
    pub fn new(insertion_mm: DVec3, projection: &ProjectionParams, scale_mm: f64) -> Self {
        ObsFrame {
            origin_mm: projection.project(insertion_mm),
            scale_mm,
        }
    }

    /// Image point (mm) → observation units, clipped to [−1, 1].
    pub fn normalise(&self, p_mm: [f64; 2]) -> [f32; 2] {
        [0, 1].map(|k| ((p_mm[k] - self.origin_mm[k]) / self.scale_mm).clamp(-1.0, 1.0) as f32)
    }

    /// Observation units → image point, mm (exact inverse of [`ObsFrame::normalise`] where
    /// nothing was clipped).
    pub fn denormalise(&self, q: [f32; 2]) -> [f64; 2] {
        [0, 1].map(|k| self.origin_mm[k] + q[k] as f64 * self.scale_mm)
    }
}

/// Build an observation from the current and previous tracking, the target's image point
/// and the previous action (zeros at reset, when `previous` equals `current`).
pub fn observation(
    current: &Tracking2d,
    previous: &Tracking2d,
    target_mm: [f64; 2],
    previous_action: &Action,
    frame: &ObsFrame,
) -> Observation {
    let mut o = [0.0f32; OBS_LEN];
    let mut put = |offset: usize, pts: &[[f64; 2]; 3]| {
        for (i, p) in pts.iter().enumerate() {
            let q = frame.normalise(*p);
            o[offset + 2 * i] = q[0];
            o[offset + 2 * i + 1] = q[1];
        }
    };
    put(OBS_CATHETER, &current.catheter_mm);
    put(OBS_GUIDEWIRE, &current.guidewire_mm);
    put(OBS_CATHETER_PREV, &previous.catheter_mm);
    put(OBS_GUIDEWIRE_PREV, &previous.guidewire_mm);
    let t = frame.normalise(target_mm);
    o[OBS_TARGET] = t[0];
    o[OBS_TARGET + 1] = t[1];
    for k in 0..ACTION_LEN {
        o[OBS_PREV_ACTION + k] = previous_action[k].clamp(-1.0, 1.0) as f32;
    }
    o
}

/// A box-shaped space (Gymnasium `Box`): shape and element-wise bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Shape (one dimension here).
    pub shape: Vec<usize>,
    /// Lower bound of each element.
    pub low: Vec<f32>,
    /// Upper bound of each element.
    pub high: Vec<f32>,
}

/// The observation space: `Box(−1, 1, (30,), float32)`.
pub fn observation_space() -> BoxSpace {
    BoxSpace {
        shape: vec![OBS_LEN],
        low: vec![-1.0; OBS_LEN],
        high: vec![1.0; OBS_LEN],
    }
}

/// The action space: `Box(−1, 1, (4,), float32)`.
pub fn action_space() -> BoxSpace {
    BoxSpace {
        shape: vec![ACTION_LEN],
        low: vec![-1.0; ACTION_LEN],
        high: vec![1.0; ACTION_LEN],
    }
}

/// What one observation element means.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsField {
    /// Index in the observation.
    pub index: usize,
    /// Name, e.g. `guidewire.p1.x` or `prev_guidewire.p3.y` or `prev_action.catheter_rotation`.
    pub name: String,
    /// Quantity before normalisation and its unit.
    pub unit: &'static str,
    /// How it is normalised.
    pub normalisation: &'static str,
}

/// The full observation layout, one entry per element (for docs, Python and sanity checks).
pub fn observation_layout() -> Vec<ObsField> {
    const POS: &str = "image position, mm";
    const NORM: &str = "(x' − insertion x') / position_scale_mm, clipped to [−1, 1]";
    let mut v = Vec::with_capacity(OBS_LEN);
    for (offset, dev) in [
        (OBS_CATHETER, "catheter"),
        (OBS_GUIDEWIRE, "guidewire"),
        (OBS_CATHETER_PREV, "prev_catheter"),
        (OBS_GUIDEWIRE_PREV, "prev_guidewire"),
    ] {
        for i in 0..3 {
            for (k, axis) in ["x", "y"].iter().enumerate() {
                v.push(ObsField {
                    index: offset + 2 * i + k,
                    name: format!("{dev}.p{}.{axis}", i + 1),
                    unit: POS,
                    normalisation: NORM,
                });
            }
        }
    }
    for (k, axis) in ["x", "y"].iter().enumerate() {
        v.push(ObsField {
            index: OBS_TARGET + k,
            name: format!("target.{axis}"),
            unit: POS,
            normalisation: NORM,
        });
    }
    for (k, n) in [
        "catheter_translation",
        "catheter_rotation",
        "guidewire_translation",
        "guidewire_rotation",
    ]
    .iter()
    .enumerate()
    {
        v.push(ObsField {
            index: OBS_PREV_ACTION + k,
            name: format!("prev_action.{n}"),
            unit: "normalised action",
            normalisation: "as sent (already in [−1, 1])",
        });
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::DeviceState;

    fn snap(c: [DVec3; 3], g: [DVec3; 3]) -> SimSnapshot {
        let dev = |t| DeviceState {
            tracking_mm: t,
            inserted_mm: 0.0,
            rotation_rad: 0.0,
        };
        SimSnapshot {
            catheter: dev(c),
            guidewire: dev(g),
            tip_force_n: 0.0,
            tip_force_max_n: 0.0,
            catheter_tip_force_n: 0.0,
            catheter_tip_force_max_n: 0.0,
            lead_tip_force_n: 0.0,
            lead_tip_force_max_n: 0.0,
            residual_n: 0.0,
            guidewire_shape_mm: Vec::new(),
            catheter_shape_mm: Vec::new(),
        }
    }

    #[test]
    fn layout_is_complete_and_in_order() {
        let l = observation_layout();
        assert_eq!(l.len(), OBS_LEN);
        for (i, f) in l.iter().enumerate() {
            assert_eq!(f.index, i);
        }
        assert_eq!(l[OBS_GUIDEWIRE].name, "guidewire.p1.x");
        assert_eq!(l[OBS_GUIDEWIRE_PREV + 5].name, "prev_guidewire.p3.y");
        assert_eq!(l[OBS_TARGET + 1].name, "target.y");
        assert_eq!(
            l[OBS_PREV_ACTION + 3].name,
            "prev_action.guidewire_rotation"
        );
        assert_eq!(observation_space().shape, vec![30]);
        assert_eq!(action_space().low, vec![-1.0; 4]);
    }

    #[test]
    fn observation_matches_hand_computed_values() {
        // AP projection keeps (x, z); insertion at (10, 5, 20) → origin (10, 20); scale 100 mm.
        let proj = ProjectionParams::anterior_posterior();
        let frame = ObsFrame::new(DVec3::new(10.0, 5.0, 20.0), &proj, 100.0);
        let cur = snap(
            [
                DVec3::new(10.0, 0.0, 50.0),
                DVec3::new(10.0, 0.0, 48.0),
                DVec3::new(10.0, 0.0, 46.0),
            ],
            [
                DVec3::new(15.0, 9.0, 70.0),
                DVec3::new(14.0, 9.0, 68.0),
                DVec3::new(13.0, 9.0, 66.0),
            ],
        );
        let prev = snap(
            [DVec3::new(10.0, 0.0, 20.0); 3],
            [DVec3::new(400.0, 0.0, -300.0); 3], // far outside: clipped
        );
        let o = observation(
            &tracking_2d(&cur, &proj),
            &tracking_2d(&prev, &proj),
            [60.0, 120.0],
            &[0.5, -1.0, 1.0, 0.25],
            &frame,
        );
        let expect: [f32; OBS_LEN] = [
            0.0, 0.30, 0.0, 0.28, 0.0, 0.26, // catheter
            0.05, 0.50, 0.04, 0.48, 0.03, 0.46, // guidewire
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, // previous catheter (at the origin)
            1.0, -1.0, 1.0, -1.0, 1.0, -1.0, // previous guidewire, clipped
            0.5, 1.0, // target (50, 100) mm from the origin
            0.5, -1.0, 1.0, 0.25,
        ];
        for i in 0..OBS_LEN {
            assert!(
                (o[i] - expect[i]).abs() < 1e-6,
                "element {i}: {} vs {}",
                o[i],
                expect[i]
            );
        }
        // Denormalise recovers the image point.
        let back = frame.denormalise([o[OBS_GUIDEWIRE], o[OBS_GUIDEWIRE + 1]]);
        assert!((back[0] - 15.0).abs() < 1e-4 && (back[1] - 70.0).abs() < 1e-4);
    }
}
