//! The composite rod: both devices as one chain of nodes along one arc length from the
//! insertion point (BeamAdapter's coaxial scheme).
//!
//! **Why one chain.** The wire runs inside the catheter, so where both are inserted they
//! share one centerline: one set of nodes carries the summed stiffness of whichever
//! devices cover it, with their rest curvatures blended by stiffness (the blend minimises
//! the sum of the two devices' bending energies). Beyond the shorter device only the
//! longer one remains.
//!
//! **Nodes and material.** Node k sits at arc length `s[k]` from the insertion point
//! (node 0, fixed). A device's material is at s = L − σ, where L is its inserted length and
//! σ the distance from its distal end. Nodes are *not* material points: shaft nodes stay on
//! a fixed grid from the base while the fine distal zone follows the leading tip (see
//! [`MeshParams`]). When a device advances by Δ, the centreline keeps its shape (the
//! material slides along its own previous path, new material appears at the base along
//! the insertion direction) and the device's rest shape moves Δ distally; the solver then
//! finds the new equilibrium. Friction needs the material's motion, so each node keeps an
//! *anchor*: where the material now at that node was at the start of the substep.
//!
//! **Frames.** Bending is measured in a parallel-transport (Bishop) frame carried from the
//! clamped base along the current centreline. A device turned by θ at the base has its rest
//! curvature turned by θ about the tangent in that frame: rotation reaches the tip 1:1,
//! with no torsional wind-up (torsionally rigid devices, as BeamAdapter's rest-shape
//! rotation).

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::params::{DeviceParams, MeshParams, SimParams};

/// Which device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Device {
    /// The micro-guidewire (inner device).
    #[default]
    Guidewire,
    /// The micro-catheter (outer device).
    Catheter,
}

/// Shortest inserted length that gets its own node, mm: below this the composite is
/// still inside the guide catheter.
pub(crate) const MIN_FREE_LENGTH_MM: f64 = 1e-3;

/// Dead loads on the rod (fixed in the world frame), for validation and studies; the
/// navigation task applies none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Loads {
    /// Force on the distal end node of the composite, N.
    pub tip_n: DVec3,
    /// Force per unit length on every free node (lumped over its share of the rod), N/mm.
    pub distributed_n_per_mm: DVec3,
}

/// Per-device state the rod's properties depend on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct DeviceState {
    /// Inserted length beyond the insertion point, mm.
    pub length_mm: f64,
    /// Rotation about the device axis at the base, rad.
    pub rotation_rad: f64,
}

/// The composite rod's geometry and per-element properties.
#[derive(Clone, Debug, Default)]
pub(crate) struct Rod {
    /// Arc length of each node from the insertion point, mm (s[0] = 0).
    pub s: Vec<f64>,
    /// Node positions, mm.
    pub x: Vec<DVec3>,
    /// Rest length of edge k (nodes k, k+1), mm.
    pub rest_len: Vec<f64>,
    /// Axial stiffness of edge k, E·A/ℓ, N/mm.
    pub axial_k: Vec<f64>,
    /// Bending stiffness of the joint at node k (between edge k−1, or the clamp, and edge
    /// k), E·I/ℓ̄ with ℓ̄ its Voronoi length, N·mm.
    pub bend_k: Vec<f64>,
    /// Rest integrated curvature at node k in the Bishop frame of edge k−1 (2·tan(φ/2)
    /// with φ the rest turning angle, components along m1 and m2).
    pub rest_kappa: Vec<[f64; 2]>,
    /// Contact radius of node k (outer radius of the outermost device there), mm.
    pub radius: Vec<f64>,
    /// True where the catheter covers node k (the catheter then meets the wall).
    pub cath_outer: Vec<bool>,
    /// Where the material at node k was at the start of the substep, mm.
    pub anchor: Vec<DVec3>,
    /// External force on node k, N.
    pub ext: Vec<DVec3>,
    /// Bishop frame (m1, m2) of edge k.
    pub m1: Vec<DVec3>,
    /// Second frame vector of edge k (t × m1).
    pub m2: Vec<DVec3>,
    /// Node tangents for interpolation (see [`Rod::refresh_tangents`]).
    pub tan: Vec<DVec3>,
    /// Insertion point, mm.
    pub base: DVec3,
    /// Insertion direction (unit).
    pub dir: DVec3,
    /// Base frame: m1 at rotation 0 (unit, ⊥ dir).
    pub u0: DVec3,
    /// Base frame: m2 at rotation 0 (dir × u0).
    pub v0: DVec3,
    // scratch for re-meshing
    s_old: Vec<f64>,
    x_old: Vec<DVec3>,
    tan_old: Vec<DVec3>,
    turn_a: Vec<[f64; 2]>,
    turn_b: Vec<[f64; 2]>,
}

/// Node abscissae for a composite of length `l_tip` (see [`MeshParams`]).
pub(crate) fn layout(l_tip: f64, mesh: &MeshParams, out: &mut Vec<f64>) {
    out.clear();
    out.push(0.0);
    if l_tip < MIN_FREE_LENGTH_MM {
        return;
    }
    let hf = mesh.tip_spacing_mm;
    let hc = mesh.shaft_spacing_mm;
    let n_fine = (mesh.tip_zone_mm / hf).round() as usize;
    // fine nodes l_tip − k·hf, k = 0..=kmax, all ≥ 0.5·hf from the base
    let mut kmax = n_fine;
    let reach_base = l_tip - n_fine as f64 * hf < 0.5 * hf;
    if reach_base {
        kmax = (((l_tip - 0.5 * hf) / hf).floor()).max(0.0) as usize;
    }
    let s_low = l_tip - kmax as f64 * hf;
    if !reach_base {
        // shaft grid j·hc with at least 0.5·hc before the first fine node
        let mut j = 1usize;
        while j as f64 * hc <= s_low - 0.5 * hc {
            out.push(j as f64 * hc);
            j += 1;
        }
    }
    for k in (0..=kmax).rev() {
        out.push(l_tip - k as f64 * hf);
    }
}

/// Derivative estimates of the polyline (s, x) at its nodes (clamped to `dir` at node 0).
fn tangents(s: &[f64], x: &[DVec3], dir: DVec3, out: &mut Vec<DVec3>) {
    out.clear();
    let n = x.len();
    out.push(dir);
    for k in 1..n {
        if k + 1 < n {
            let (h0, h1) = (s[k] - s[k - 1], s[k + 1] - s[k]);
            let d0 = (x[k] - x[k - 1]) / h0;
            let d1 = (x[k + 1] - x[k]) / h1;
            out.push((d0 * h1 + d1 * h0) / (h0 + h1));
        } else {
            out.push((x[k] - x[k - 1]) / (s[k] - s[k - 1]));
        }
    }
}

/// Cubic Hermite interpolation of the curve (s, x, t) at arc length `q`; straight
/// extension behind the base (along `dir`) and beyond the distal end (along the last
/// edge). `hint` is a starting segment index for monotone queries (updated).
fn interpolate(s: &[f64], x: &[DVec3], t: &[DVec3], dir: DVec3, q: f64, hint: &mut usize) -> DVec3 {
    let n = x.len();
    if q <= 0.0 || n == 1 {
        return x[0] + dir * q;
    }
    let last = n - 1;
    if q >= s[last] {
        let d = (x[last] - x[last - 1]).normalize_or(dir);
        return x[last] + d * (q - s[last]);
    }
    let mut k = (*hint).min(last - 1);
    while k > 0 && s[k] > q {
        k -= 1;
    }
    while k + 1 < last && s[k + 1] < q {
        k += 1;
    }
    *hint = k;
    let h = s[k + 1] - s[k];
    let u = (q - s[k]) / h;
    let (u2, u3) = (u * u, u * u * u);
    let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
    let h10 = u3 - 2.0 * u2 + u;
    let h01 = -2.0 * u3 + 3.0 * u2;
    let h11 = u3 - u2;
    x[k] * h00 + t[k] * (h10 * h) + x[k + 1] * h01 + t[k + 1] * (h11 * h)
}

/// Spherical interpolation between unit vectors `a` and `b` (u ∈ [0, 1]).
#[inline]
fn slerp(a: DVec3, b: DVec3, u: f64) -> DVec3 {
    let c = a.dot(b).clamp(-1.0, 1.0);
    let w = c.acos();
    if w < 1e-9 {
        return (a + (b - a) * u).normalize_or(a);
    }
    let sw = w.sin();
    if sw < 1e-9 {
        return a;
    }
    (a * ((1.0 - u) * w).sin() + b * (u * w).sin()) / sw
}

/// Length of [a, b] ∩ [c, d] (0 if disjoint).
#[inline]
fn overlap(a: f64, b: f64, c: f64, d: f64) -> f64 {
    (b.min(d) - a.max(c)).max(0.0)
}

/// Rotate `v` by the minimal rotation taking unit `a` to unit `b` (parallel transport).
#[inline]
pub(crate) fn transport(a: DVec3, b: DVec3, v: DVec3) -> DVec3 {
    let c = a.dot(b);
    let axis = a.cross(b);
    if 1.0 + c < 1e-12 {
        // antiparallel edges (a folded rod): rotate by π about any axis ⊥ a, chosen ⊥ v
        return -v;
    }
    v * c + axis.cross(v) + axis * (axis.dot(v) / (1.0 + c))
}

/// Per-device material data for [`span_properties`].
#[derive(Clone, Copy)]
struct Mat {
    /// Shaft stiffnesses E·I (N·mm²) and E·A (N).
    ei: f64,
    ea: f64,
    /// Stiffnesses of the distal section (the shaft's when there is none).
    ei_distal: f64,
    ea_distal: f64,
    /// Arc length where the distal section starts (∞ when there is none), mm.
    distal_from: f64,
    length: f64,
    arc_from: f64,
    inv_radius: f64,
    dir: [f64; 2],
}

impl Mat {
    fn new(dev: &DeviceParams, st: &DeviceState) -> Mat {
        let arc = dev.tip.arc_length_mm();
        let (sn, cs) = st.rotation_rad.sin_cos();
        let (ei, ea) = (dev.bending_stiffness_n_mm2(), dev.axial_stiffness_n());
        let (ei_distal, ea_distal, distal_from) = match dev.distal {
            Some(d) => (
                d.bending_stiffness_n_mm2(),
                d.axial_stiffness_n(),
                st.length_mm - d.length_mm,
            ),
            None => (ei, ea, f64::INFINITY),
        };
        Mat {
            ei,
            ea,
            ei_distal,
            ea_distal,
            distal_from,
            length: st.length_mm,
            arc_from: if arc > 0.0 {
                st.length_mm - arc
            } else {
                f64::INFINITY
            },
            inv_radius: if arc > 0.0 {
                1.0 / dev.tip.radius_mm
            } else {
                0.0
            },
            // bending toward cosθ·m1 + sinθ·m2 ⇒ curvature binormal along (−sinθ, cosθ)
            dir: [-sn, cs],
        }
    }

    /// (E·I, E·A) of the device at arc length `q` from the insertion point (0 beyond its
    /// distal end).
    #[inline]
    fn stiffness_at(&self, q: f64) -> (f64, f64) {
        if q >= self.length {
            (0.0, 0.0)
        } else if q >= self.distal_from {
            (self.ei_distal, self.ea_distal)
        } else {
            (self.ei, self.ea)
        }
    }
}

/// Effective properties of the composite over the arc-length span [a, b]: (bending
/// compliance ∫ds/EI in 1/(N·mm), axial compliance ∫ds/EA in mm/N, rest turning vector in
/// the Bishop frame in rad).
///
/// The span is cut where a device ends or its distal section begins; within each piece the
/// covering devices' stiffnesses add and their rest curvatures blend by stiffness (the
/// minimiser of their summed energies). Pieces combine in series: compliances add and
/// turnings add. This is exact for a moment that is uniform over the span, so a stiffness
/// step inside a joint's span costs no accuracy.
fn span_properties(w: &Mat, c: &Mat, a: f64, b: f64) -> (f64, f64, [f64; 2]) {
    // the cut points inside (a, b), ascending (at most four)
    let mut cuts = [a, b, b, b, b, b];
    let mut m = 1;
    for l in [w.length, c.length, w.distal_from, c.distal_from] {
        if l > a && l < b {
            let mut j = m;
            while j > 1 && cuts[j - 1] > l {
                cuts[j] = cuts[j - 1];
                j -= 1;
            }
            cuts[j] = l;
            m += 1;
        }
    }
    cuts[m] = b;
    let (mut cb, mut ca, mut turn) = (0.0, 0.0, [0.0; 2]);
    for i in 0..m {
        let (p, q) = (cuts[i], cuts[i + 1]);
        let len = q - p;
        if len <= 0.0 {
            continue;
        }
        let mid = 0.5 * (p + q);
        let ((ei_w, ea_w), (ei_c, ea_c)) = (w.stiffness_at(mid), c.stiffness_at(mid));
        let ei = ei_w + ei_c;
        let ea = ea_w + ea_c;
        if ei <= 0.0 {
            continue;
        }
        cb += len / ei;
        ca += len / ea;
        let phi_w = overlap(p, q, w.arc_from, w.length) * w.inv_radius * ei_w;
        let phi_c = overlap(p, q, c.arc_from, c.length) * c.inv_radius * ei_c;
        turn[0] += (phi_w * w.dir[0] + phi_c * c.dir[0]) / ei;
        turn[1] += (phi_w * w.dir[1] + phi_c * c.dir[1]) / ei;
    }
    (cb, ca, turn)
}

impl Rod {
    /// A rod with nothing inserted, at the insertion pose.
    pub fn new(base: DVec3, dir: DVec3) -> Rod {
        // base frame: the world axis least aligned with dir, made ⊥ dir
        let e = if dir.x.abs() <= dir.y.abs() && dir.x.abs() <= dir.z.abs() {
            DVec3::X
        } else if dir.y.abs() <= dir.z.abs() {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let u0 = (e - dir * e.dot(dir)).normalize();
        let v0 = dir.cross(u0);
        let mut r = Rod {
            base,
            dir,
            u0,
            v0,
            ..Rod::default()
        };
        r.clear();
        r
    }

    /// Remove every free node (nothing inserted).
    pub fn clear(&mut self) {
        self.s.clear();
        self.s.push(0.0);
        self.x.clear();
        self.x.push(self.base);
        for v in [&mut self.rest_len, &mut self.axial_k, &mut self.bend_k] {
            v.clear();
        }
        self.rest_kappa.clear();
        self.radius.clear();
        self.radius.push(0.0);
        self.cath_outer.clear();
        self.cath_outer.push(false);
        self.anchor.clear();
        self.anchor.push(self.base);
        self.ext.clear();
        self.ext.push(DVec3::ZERO);
        self.m1.clear();
        self.m2.clear();
    }

    /// Number of edges (= number of free nodes).
    #[inline]
    pub fn edges(&self) -> usize {
        self.x.len() - 1
    }

    /// Recompute the node tangents used by [`Rod::point_at`] (after the positions changed).
    pub fn refresh_tangents(&mut self) {
        tangents(&self.s, &self.x, self.dir, &mut self.tan);
    }

    /// Position at arc length `q` on the centreline as of the last
    /// [`Rod::refresh_tangents`] (Hermite interpolation, straight behind the base and
    /// beyond the tip), mm.
    pub fn point_at(&self, q: f64) -> DVec3 {
        let mut hint = self.s.partition_point(|&v| v < q).saturating_sub(1);
        interpolate(&self.s, &self.x, &self.tan, self.dir, q, &mut hint)
    }

    /// Lay the composite out straight along the insertion direction for the given
    /// lengths (anchors at the nodes).
    pub fn lay_straight(&mut self, l_tip: f64, mesh: &MeshParams) {
        let mut s = std::mem::take(&mut self.s);
        layout(l_tip, mesh, &mut s);
        self.s = s;
        self.x.clear();
        for &q in &self.s {
            self.x.push(self.base + self.dir * q);
        }
        self.anchor.clear();
        self.anchor.extend_from_slice(&self.x);
    }

    /// Re-mesh for new device lengths: the centreline keeps its shape (positions are
    /// interpolated at the new abscissae, extended straight beyond the old tip) and each
    /// node's anchor is where the material now at that node was before (`delta_*` are the
    /// distances the devices advanced this substep, mm). Returns the index of the first
    /// node beyond the old distal end (nodes from there on are extrapolated).
    pub fn remesh(
        &mut self,
        wire: &DeviceState,
        cath: &DeviceState,
        delta_wire: f64,
        delta_cath: f64,
        mesh: &MeshParams,
    ) -> usize {
        std::mem::swap(&mut self.s, &mut self.s_old);
        std::mem::swap(&mut self.x, &mut self.x_old);
        tangents(&self.s_old, &self.x_old, self.dir, &mut self.tan_old);
        let l_tip = wire.length_mm.max(cath.length_mm);
        let mut s = std::mem::take(&mut self.s);
        layout(l_tip, mesh, &mut s);
        self.s = s;
        let old_end = *self.s_old.last().unwrap_or(&0.0);
        self.x.clear();
        self.anchor.clear();
        let mut first_new = self.s.len();
        for (k, &q) in self.s.iter().enumerate() {
            if q > old_end + 1e-12 {
                first_new = k;
                break;
            }
        }
        let mut hint_a = 0;
        for &q in &self.s {
            let delta = if cath.length_mm > 0.0 && q <= cath.length_mm + 1e-9 {
                delta_cath
            } else {
                delta_wire
            };
            self.anchor.push(interpolate(
                &self.s_old,
                &self.x_old,
                &self.tan_old,
                self.dir,
                q - delta,
                &mut hint_a,
            ));
        }
        // The new centreline, walked from the base: each new edge takes the direction the
        // old centreline had at its midpoint (slerp between the old edges' directions, which
        // sit at their midpoints) and the old strain there. Re-sampling a curved polygon
        // this way keeps its turning per unit length — a shaped tip shifted along the rod
        // stays its exact rest polygon — where interpolating positions would not (it left
        // ~20 mN of spurious bending force at the tip every substep). Shaft nodes that did
        // not move along the rod come out where they were.
        let n_old = self.x_old.len() - 1;
        self.x.push(self.base);
        let mut j = 0usize;
        let mid_old = |s_old: &[f64], i: usize| 0.5 * (s_old[i] + s_old[i + 1]);
        for k in 0..self.s.len() - 1 {
            let mid = 0.5 * (self.s[k] + self.s[k + 1]);
            let (t, strain) = if n_old == 0 {
                (self.dir, 0.0)
            } else {
                while j + 1 < n_old && mid_old(&self.s_old, j + 1) <= mid {
                    j += 1;
                }
                let t_j = (self.x_old[j + 1] - self.x_old[j]).normalize_or(self.dir);
                let t = if j + 1 < n_old && mid > mid_old(&self.s_old, j) {
                    let t_n = (self.x_old[j + 2] - self.x_old[j + 1]).normalize_or(t_j);
                    let (m0, m1) = (mid_old(&self.s_old, j), mid_old(&self.s_old, j + 1));
                    slerp(t_j, t_n, ((mid - m0) / (m1 - m0)).clamp(0.0, 1.0))
                } else {
                    t_j
                };
                // strain of the old edge that holds the midpoint (none beyond the old end)
                let i = self
                    .s_old
                    .partition_point(|&v| v <= mid)
                    .saturating_sub(1)
                    .min(n_old - 1);
                let strain = if mid >= old_end {
                    0.0
                } else {
                    let l0 = self.s_old[i + 1] - self.s_old[i];
                    self.x_old[i + 1].distance(self.x_old[i]) / l0 - 1.0
                };
                (t, strain)
            };
            let len = (self.s[k + 1] - self.s[k]) * (1.0 + strain);
            let next = self.x[k] + t * len;
            self.x.push(next);
        }
        first_new.max(1)
    }

    /// Fallback guess when the new tip material has nowhere to go (its extrapolation ends
    /// in a wall): squeeze the new layout uniformly into the old centreline, so the extra
    /// length is spread over the rod as a small uniform compression instead of collapsing
    /// the last edge. The solver then finds where the rod bows.
    pub fn squeeze_into_old(&mut self) {
        let old_end = *self.s_old.last().unwrap_or(&0.0);
        let new_end = *self.s.last().unwrap_or(&0.0);
        if old_end <= 0.0 || new_end <= old_end {
            return;
        }
        let f = old_end / new_end;
        let mut hint = 0;
        for k in 1..self.x.len() {
            self.x[k] = interpolate(
                &self.s_old,
                &self.x_old,
                &self.tan_old,
                self.dir,
                self.s[k] * f,
                &mut hint,
            );
        }
    }

    /// Rest turning vector (rad, Bishop components) of every joint for the given device
    /// states on the current layout.
    fn rest_turns(
        &self,
        p: &SimParams,
        wire: &DeviceState,
        cath: &DeviceState,
        out: &mut Vec<[f64; 2]>,
    ) {
        let (mw, mc) = (Mat::new(&p.guidewire, wire), Mat::new(&p.catheter, cath));
        out.clear();
        for k in 0..self.edges() {
            let a = if k == 0 {
                0.0
            } else {
                0.5 * (self.s[k - 1] + self.s[k])
            };
            let b = 0.5 * (self.s[k] + self.s[k + 1]);
            out.push(span_properties(&mw, &mc, a, b).2);
        }
    }

    /// Improve the initial guess after actuation: bend the centreline at every joint of the
    /// distal fine zone by the change of its rest turning between the old and the new
    /// device states (shape moved with the material, rotation of the rest shape). In free
    /// space this is the exact new equilibrium of a shaped tip; in a vessel the contact
    /// solve corrects it. Returns the index of the
    /// first node that moved (the number of nodes if none did).
    pub fn prebend(
        &mut self,
        p: &SimParams,
        old: (&DeviceState, &DeviceState),
        new: (&DeviceState, &DeviceState),
    ) -> usize {
        let n = self.edges();
        let mut ta = std::mem::take(&mut self.turn_a);
        let mut tb = std::mem::take(&mut self.turn_b);
        self.rest_turns(p, old.0, old.1, &mut ta);
        self.rest_turns(p, new.0, new.1, &mut tb);
        // joints reaching past the old distal end were not bent to their old rest (the old
        // tip node has no joint, the new material was extended straight): bend those from
        // their actual turning instead
        let old_end = self.s_old.last().copied().unwrap_or(0.0);
        self.update_frames();
        for k in 0..n {
            let b = 0.5 * (self.s[k] + self.s[k + 1]);
            if b > old_end - 1e-9 {
                let e1 = if k == 0 {
                    self.dir
                } else {
                    self.x[k] - self.x[k - 1]
                };
                let e2 = self.x[k + 1] - self.x[k];
                let (m1, m2) = if k == 0 {
                    (self.u0, self.v0)
                } else {
                    (self.m1[k - 1], self.m2[k - 1])
                };
                let d = e1.length() * e2.length() + e1.dot(e2);
                if d > 1e-12 {
                    let kb = e1.cross(e2) * (2.0 / d);
                    let len = kb.length();
                    let scale = if len > 1e-15 {
                        2.0 * (0.5 * len).atan() / len
                    } else {
                        1.0
                    };
                    ta[k] = [kb.dot(m1) * scale, kb.dot(m2) * scale];
                }
            }
        }
        // only within the distal fine zone: further back, turning a joint swings a long
        // distal rod into the wall (the inner device moving inside the outer one changes the
        // blended rest curvature there), and the solver does better from the unbent guess
        let zone_from = self.s.last().copied().unwrap_or(0.0) - p.mesh.tip_zone_mm;
        let first = (0..n).find(|&k| {
            let d = [tb[k][0] - ta[k][0], tb[k][1] - ta[k][1]];
            self.s[k] >= zone_from && d[0] * d[0] + d[1] * d[1] > 1e-24
        });
        let moved = match first {
            None => self.x.len(),
            Some(first) => {
                let mut rot = DQuat::IDENTITY;
                let mut prev_old = self.x[first];
                for k in first..n {
                    let d = [tb[k][0] - ta[k][0], tb[k][1] - ta[k][1]];
                    let (m1, m2) = if k == 0 {
                        (self.u0, self.v0)
                    } else {
                        (self.m1[k - 1], self.m2[k - 1])
                    };
                    let axis = rot * (m1 * d[0] + m2 * d[1]);
                    let angle = axis.length();
                    if angle > 1e-12 {
                        rot = (DQuat::from_axis_angle(axis / angle, angle) * rot).normalize();
                    }
                    let e_old = self.x[k + 1] - prev_old;
                    prev_old = self.x[k + 1];
                    self.x[k + 1] = self.x[k] + rot * e_old;
                }
                first + 1
            }
        };
        self.turn_a = ta;
        self.turn_b = tb;
        moved
    }

    /// Recompute stiffness, rest curvature, contact radius and external loads of every
    /// element for the current node layout and device states.
    pub fn update_properties(
        &mut self,
        p: &SimParams,
        wire: &DeviceState,
        cath: &DeviceState,
        loads: &Loads,
    ) {
        let n = self.edges();
        let (gw, ct) = (&p.guidewire, &p.catheter);
        let (mw, mc) = (Mat::new(gw, wire), Mat::new(ct, cath));
        self.rest_len.clear();
        self.axial_k.clear();
        self.bend_k.clear();
        self.rest_kappa.clear();
        for k in 0..n {
            let (a, b) = (self.s[k], self.s[k + 1]);
            let len = b - a;
            self.rest_len.push(len);
            let (_, ca, _) = span_properties(&mw, &mc, a, b);
            self.axial_k.push(1.0 / ca);
        }
        for k in 0..n {
            let a = if k == 0 {
                0.0
            } else {
                0.5 * (self.s[k - 1] + self.s[k])
            };
            let b = 0.5 * (self.s[k] + self.s[k + 1]);
            let (cb, _, turn) = span_properties(&mw, &mc, a, b);
            // K/ℓ̄ = 1 / compliance; rest κb = 2·tan(φ/2) along the turning axis
            self.bend_k.push(1.0 / cb);
            let phi = (turn[0] * turn[0] + turn[1] * turn[1]).sqrt();
            let rest = if phi > 0.0 {
                let m = 2.0 * (0.5 * phi.min(3.0)).tan() / phi;
                [turn[0] * m, turn[1] * m]
            } else {
                [0.0, 0.0]
            };
            self.rest_kappa.push(rest);
        }
        self.radius.clear();
        self.cath_outer.clear();
        self.ext.clear();
        for k in 0..=n {
            let q = self.s[k];
            let on_cath = cath.length_mm > 0.0 && q <= cath.length_mm + 1e-9;
            self.cath_outer.push(on_cath);
            self.radius.push(if on_cath {
                ct.outer_radius_at_mm(cath.length_mm - q)
            } else {
                gw.outer_radius_at_mm(wire.length_mm - q)
            });
            let share = if k == 0 {
                0.0
            } else if k == n {
                0.5 * self.rest_len[n - 1]
            } else {
                0.5 * (self.rest_len[k - 1] + self.rest_len[k])
            };
            let mut f = loads.distributed_n_per_mm * share;
            if k == n && k > 0 {
                f += loads.tip_n;
            }
            self.ext.push(f);
        }
    }

    /// Carry the Bishop frame from the base along the current edges.
    pub fn update_frames(&mut self) {
        let n = self.edges();
        self.m1.clear();
        self.m2.clear();
        let mut t_prev = self.dir;
        let mut a = self.u0;
        for k in 0..n {
            let t = (self.x[k + 1] - self.x[k]).normalize_or(t_prev);
            a = transport(t_prev, t, a);
            a = (a - t * a.dot(t)).normalize_or(self.u0);
            self.m1.push(a);
            self.m2.push(t.cross(a));
            t_prev = t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_has_fine_tip_zone_and_fixed_shaft_grid() {
        let m = MeshParams::default();
        let mut s = Vec::new();
        layout(100.0, &m, &mut s);
        assert_eq!(s[0], 0.0);
        assert_eq!(*s.last().unwrap(), 100.0);
        // shaft nodes on the 2 mm grid
        assert_eq!(s[1], 2.0);
        assert_eq!(s[2], 4.0);
        // 41 fine nodes spanning the last 20 mm at 0.5 mm
        let fine: Vec<_> = s.iter().filter(|&&q| q >= 80.0 - 1e-9).collect();
        assert_eq!(fine.len(), 41);
        for w in s.windows(2) {
            let h = w[1] - w[0];
            assert!(h > 0.24 && h < 3.01, "segment {h}");
        }
        // a shorter rod: only fine nodes
        layout(3.2, &m, &mut s);
        assert_eq!(s.len(), 7);
        assert!((s[1] - 0.7).abs() < 1e-12);
        layout(0.0, &m, &mut s);
        assert_eq!(s, vec![0.0]);
        layout(0.01, &m, &mut s);
        assert_eq!(s, vec![0.0, 0.01]);
        // shaft nodes never move as the tip advances
        let (mut a, mut b) = (Vec::new(), Vec::new());
        layout(100.0, &m, &mut a);
        layout(100.37, &m, &mut b);
        assert_eq!(&a[..30], &b[..30]);
    }

    #[test]
    fn hermite_interpolation_reproduces_nodes_and_circles() {
        // points on a circle of radius 5 at unit arc spacing
        let r = 5.0;
        let s: Vec<f64> = (0..12).map(|k| k as f64).collect();
        let x: Vec<DVec3> = s
            .iter()
            .map(|&q| DVec3::new(r - r * (q / r).cos(), 0.0, r * (q / r).sin()))
            .collect();
        let mut t = Vec::new();
        tangents(&s, &x, DVec3::Z, &mut t);
        let mut hint = 0;
        for k in 0..12 {
            assert_eq!(interpolate(&s, &x, &t, DVec3::Z, s[k], &mut hint), x[k]);
        }
        let q = 4.5;
        let p = interpolate(&s, &x, &t, DVec3::Z, q, &mut hint);
        let exact = DVec3::new(r - r * (q / r).cos(), 0.0, r * (q / r).sin());
        assert!(p.distance(exact) < 2e-4, "{}", p.distance(exact));
        // behind the base: straight along dir
        assert_eq!(
            interpolate(&s, &x, &t, DVec3::Z, -2.0, &mut hint),
            DVec3::new(0.0, 0.0, -2.0)
        );
    }

    #[test]
    fn parallel_transport_is_a_rotation_taking_a_to_b() {
        let a = DVec3::new(0.0, 0.0, 1.0);
        let b = DVec3::new(0.3, -0.4, 0.8).normalize();
        assert!((transport(a, b, a) - b).length() < 1e-12);
        let v = DVec3::X;
        let w = transport(a, b, v);
        assert!((w.length() - 1.0).abs() < 1e-12);
        assert!(w.dot(b).abs() < 1e-12);
        // the component along a × b is kept
        let ax = a.cross(b).normalize();
        assert!((w.dot(ax) - v.dot(ax)).abs() < 1e-12);
    }
}
