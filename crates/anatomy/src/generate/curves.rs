//! Curve primitives for the generator: splines through landmarks, Hermite segments,
//! constant-curvature arcs, and uniform resampling in arc length.
//!
//! Why a module: every branch is first drawn as a dense C¹ polyline and then resampled to
//! the case's point spacing, so all the smoothness guarantees live here in one place.

use glam::DVec3;

/// Cumulative arc length at each point of a polyline, mm (first is 0).
pub fn cumulative(points: &[DVec3]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    s.push(0.0);
    for w in points.windows(2) {
        acc += w[0].distance(w[1]);
        s.push(acc);
    }
    s
}

/// Point at arc length `s` of a polyline with cumulative lengths `cum`; `hint` is the
/// segment to start searching from (monotone queries make resampling linear-time).
fn at_arc(points: &[DVec3], cum: &[f64], s: f64, hint: &mut usize) -> DVec3 {
    let n = points.len();
    while *hint + 2 < n && cum[*hint + 1] < s {
        *hint += 1;
    }
    let (a, b) = (cum[*hint], cum[*hint + 1]);
    let t = if b > a {
        ((s - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    points[*hint].lerp(points[*hint + 1], t)
}

/// Resample a polyline (≥ 2 points) to uniform arc-length spacing close to `spacing_mm`
/// (never more than `spacing_mm`), keeping both end points exactly. At least `min_segments`
/// segments. Returns the points and the spacing actually used, mm.
pub fn resample(points: &[DVec3], spacing_mm: f64, min_segments: usize) -> (Vec<DVec3>, f64) {
    let cum = cumulative(points);
    let len = *cum.last().unwrap_or(&0.0);
    let n = ((len / spacing_mm).ceil() as usize)
        .max(min_segments)
        .max(1);
    let h = len / n as f64;
    let mut out = Vec::with_capacity(n + 1);
    let mut hint = 0;
    out.push(points[0]);
    for i in 1..n {
        out.push(at_arc(points, &cum, i as f64 * h, &mut hint));
    }
    out.push(points[points.len() - 1]);
    (out, h)
}

/// Like [`resample`] (at least 2 segments), also interpolating a per-point attribute
/// linearly in arc length. Returns points, attribute values and the spacing used, mm.
pub fn resample_with(
    points: &[DVec3],
    attr: &[f64],
    spacing_mm: f64,
) -> (Vec<DVec3>, Vec<f64>, f64) {
    let cum = cumulative(points);
    let len = *cum.last().unwrap_or(&0.0);
    let n = ((len / spacing_mm).ceil() as usize).max(2);
    let h = len / n as f64;
    let mut out = Vec::with_capacity(n + 1);
    let mut vals = Vec::with_capacity(n + 1);
    let mut seg = 0;
    for i in 0..=n {
        let s = if i == n { len } else { i as f64 * h };
        while seg + 2 < points.len() && cum[seg + 1] < s {
            seg += 1;
        }
        let (a, b) = (cum[seg], cum[seg + 1]);
        let t = if b > a {
            ((s - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(points[seg].lerp(points[seg + 1], t));
        vals.push(attr[seg] + t * (attr[seg + 1] - attr[seg]));
    }
    out[0] = points[0];
    out[n] = points[points.len() - 1];
    (out, vals, h)
}

/// Centripetal Catmull–Rom spline through `ctrl[1..n-1]`; `ctrl[0]` and `ctrl[n-1]` are
/// phantom points that only set the end tangents. Each span is sampled every ≈`step_mm`.
/// Returns the dense points and, for each interior control point, its index in them.
///
/// Centripetal knots (α = ½) never form cusps or self-intersections within a span, which
/// matters for the tight siphon bends.
pub fn catmull_rom(ctrl: &[DVec3], step_mm: f64) -> (Vec<DVec3>, Vec<usize>) {
    assert!(
        ctrl.len() >= 4,
        "catmull_rom needs two phantoms and two points"
    );
    let mut out = vec![ctrl[1]];
    let mut marks = vec![0];
    for i in 1..ctrl.len() - 2 {
        let (p0, p1, p2, p3) = (ctrl[i - 1], ctrl[i], ctrl[i + 1], ctrl[i + 2]);
        let knot = |a: DVec3, b: DVec3| a.distance(b).sqrt().max(1e-6);
        let t0 = 0.0;
        let t1 = t0 + knot(p0, p1);
        let t2 = t1 + knot(p1, p2);
        let t3 = t2 + knot(p2, p3);
        let n = ((p1.distance(p2) / step_mm).ceil() as usize).max(2);
        for k in 1..=n {
            let t = t1 + (t2 - t1) * k as f64 / n as f64;
            let a1 = p0 * ((t1 - t) / (t1 - t0)) + p1 * ((t - t0) / (t1 - t0));
            let a2 = p1 * ((t2 - t) / (t2 - t1)) + p2 * ((t - t1) / (t2 - t1));
            let a3 = p2 * ((t3 - t) / (t3 - t2)) + p3 * ((t - t2) / (t3 - t2));
            let b1 = a1 * ((t2 - t) / (t2 - t0)) + a2 * ((t - t0) / (t2 - t0));
            let b2 = a2 * ((t3 - t) / (t3 - t1)) + a3 * ((t - t1) / (t3 - t1));
            out.push(b1 * ((t2 - t) / (t2 - t1)) + b2 * ((t - t1) / (t2 - t1)));
        }
        marks.push(out.len() - 1);
    }
    (out, marks)
}

/// Cubic Hermite segment from `p0` (tangent `m0`) to `p1` (tangent `m1`), tangents in mm
/// per unit parameter, sampled with `n` ≥ 1 intervals.
pub fn hermite(p0: DVec3, m0: DVec3, p1: DVec3, m1: DVec3, n: usize) -> Vec<DVec3> {
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let (t2, t3) = (t * t, t * t * t);
            p0 * (2.0 * t3 - 3.0 * t2 + 1.0)
                + m0 * (t3 - 2.0 * t2 + t)
                + p1 * (-2.0 * t3 + 3.0 * t2)
                + m1 * (t3 - t2)
        })
        .collect()
}

/// A Hermite segment whose end tangents are the unit directions `d0`, `d1` scaled by
/// `tension` × the end-to-end distance (≈ 1 gives a well-rounded curve), sampled densely.
pub fn hermite_dirs(p0: DVec3, d0: DVec3, p1: DVec3, d1: DVec3, tension: f64) -> Vec<DVec3> {
    let dist = p0.distance(p1);
    let n = ((dist / 0.2).ceil() as usize).max(8);
    hermite(p0, d0 * (tension * dist), p1, d1 * (tension * dist), n)
}

/// Unit part of `v` perpendicular to unit `t` (falls back to any perpendicular).
pub fn perpendicular(v: DVec3, t: DVec3) -> DVec3 {
    let p = v - t * v.dot(t);
    let p = p.normalize_or_zero();
    if p != DVec3::ZERO {
        p
    } else {
        t.any_orthonormal_vector()
    }
}

/// Turn unit `t` by `angle_rad` toward `toward` (made perpendicular to `t` first).
pub fn turn(t: DVec3, toward: DVec3, angle_rad: f64) -> DVec3 {
    let n = perpendicular(toward, t);
    (t * angle_rad.cos() + n * angle_rad.sin()).normalize()
}

/// A pen that draws C¹ polylines from constant-curvature pieces.
#[derive(Clone, Debug)]
pub struct Pen {
    /// Points drawn so far, mm.
    pub points: Vec<DVec3>,
    /// Current unit tangent.
    pub tangent: DVec3,
}

impl Pen {
    /// Start at `p` heading along unit `t`.
    pub fn new(p: DVec3, t: DVec3) -> Self {
        Pen {
            points: vec![p],
            tangent: t.normalize(),
        }
    }

    /// Current position.
    pub fn pos(&self) -> DVec3 {
        *self.points.last().expect("a pen has a point")
    }

    /// Draw an arc of `length_mm` that turns the tangent by `angle_rad` toward `toward`
    /// (straight when the angle is zero), sampled every ≈0.2 mm.
    pub fn arc(&mut self, length_mm: f64, angle_rad: f64, toward: DVec3) {
        let n = ((length_mm / 0.2).ceil() as usize).max(2);
        let p0 = self.pos();
        let t0 = self.tangent;
        let nrm = perpendicular(toward, t0);
        for k in 1..=n {
            let s = length_mm * k as f64 / n as f64;
            let p = if angle_rad.abs() < 1e-9 {
                p0 + t0 * s
            } else {
                let r = length_mm / angle_rad;
                let th = s / r;
                p0 + t0 * (r * th.sin()) + nrm * (r * (1.0 - th.cos()))
            };
            self.points.push(p);
        }
        self.tangent = turn(t0, nrm, angle_rad);
    }
}

/// Smooth 0→1 step (cubic) for `x` in [0, 1], clamped outside.
pub fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_keeps_ends_and_spacing() {
        let pts: Vec<DVec3> = (0..=100)
            .map(|i| DVec3::new(i as f64 * 0.1, 0.0, 0.0))
            .collect();
        let (r, h) = resample(&pts, 0.75, 2);
        assert_eq!(r[0], pts[0]);
        assert_eq!(*r.last().unwrap(), pts[100]);
        assert!(h <= 0.75 && h > 0.7, "{h}");
        for w in r.windows(2) {
            assert!((w[0].distance(w[1]) - h).abs() < 1e-9);
        }
    }

    #[test]
    fn pen_arc_is_a_circle() {
        let mut pen = Pen::new(DVec3::ZERO, DVec3::X);
        let r = 5.0;
        pen.arc(std::f64::consts::PI * r, std::f64::consts::PI, DVec3::Y);
        // A half turn of radius 5 ends at (0, 10, 0) heading −x.
        assert!(pen.pos().distance(DVec3::new(0.0, 10.0, 0.0)) < 1e-9);
        assert!(pen.tangent.distance(-DVec3::X) < 1e-9);
        for p in &pen.points {
            assert!((p.distance(DVec3::new(0.0, r, 0.0)) - r).abs() < 1e-9);
        }
    }

    #[test]
    fn catmull_rom_passes_through_its_points() {
        let c = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::new(5.0, 3.0, 0.0),
            DVec3::new(10.0, 0.0, 1.0),
            DVec3::new(11.0, -1.0, 1.0),
        ];
        let (pts, marks) = catmull_rom(&c, 0.25);
        assert_eq!(marks.len(), 3);
        for (k, m) in marks.iter().enumerate() {
            assert!(pts[*m].distance(c[k + 1]) < 1e-9);
        }
    }
}
