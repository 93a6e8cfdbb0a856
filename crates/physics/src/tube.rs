//! Analytic lumens for validation: free space, straight and bent tubes, a closed-end tube
//! and a Y bifurcation.
//!
//! **Why.** The mechanics must be checked against theory in geometries whose wall is known
//! exactly, independent of the anatomy crate's mesh and centerline indexes. Each type here
//! implements [`anatomy::Lumen`] with an exact (or, for unions of tubes of different radii,
//! conservative) signed distance: negative inside, outward unit normal.

use anatomy::{Lumen, WallSample};
use glam::DVec3;

/// No wall at all: every point is deep inside (signed distance −10⁹ mm).
#[derive(Clone, Copy, Debug, Default)]
pub struct FreeSpace;

impl Lumen for FreeSpace {
    fn wall(&self, _p_mm: DVec3) -> WallSample {
        WallSample {
            signed_distance_mm: -1e9,
            normal: DVec3::Z,
        }
    }
}

/// Any unit vector perpendicular to `a` (deterministic).
fn any_perpendicular(a: DVec3) -> DVec3 {
    let e = if a.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    (e - a * e.dot(a)).normalize()
}

/// One piece of a tube's centerline.
#[derive(Clone, Copy, Debug)]
enum Piece {
    /// Straight segment a → b.
    Segment { a: DVec3, b: DVec3 },
    /// Circular arc: centre, unit plane normal, unit direction from the centre to the
    /// arc's start, radius (mm) and swept angle (rad, turning from `e0` toward n × e0).
    Arc {
        center: DVec3,
        normal: DVec3,
        e0: DVec3,
        radius: f64,
        angle: f64,
    },
}

impl Piece {
    /// Closest point of the centerline piece to `p`.
    fn closest(&self, p: DVec3) -> DVec3 {
        match *self {
            Piece::Segment { a, b } => {
                let ab = b - a;
                let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                a + ab * t
            }
            Piece::Arc {
                center,
                normal,
                e0,
                radius,
                angle,
            } => {
                let e1 = normal.cross(e0);
                let q = p - center;
                let (x, y) = (q.dot(e0), q.dot(e1));
                let mut psi = y.atan2(x);
                if psi < 0.0 {
                    psi += 2.0 * std::f64::consts::PI;
                }
                let at = |a: f64| center + (e0 * a.cos() + e1 * a.sin()) * radius;
                if (0.0..=angle).contains(&psi) {
                    at(psi)
                } else {
                    let (s, e) = (at(0.0), at(angle));
                    if p.distance_squared(s) <= p.distance_squared(e) {
                        s
                    } else {
                        e
                    }
                }
            }
        }
    }
}

/// A union of circular tubes around centerline pieces (segments and arcs), each with its
/// own radius. The signed distance is min over pieces of (distance to the centerline −
/// radius): exact for one radius, conservative (never claims a point deeper inside than
/// it is) where tubes of different radii meet.
#[derive(Clone, Debug, Default)]
pub struct Tubes {
    pieces: Vec<(Piece, f64)>,
}

impl Tubes {
    /// An empty union (every point outside); add pieces with the builder methods.
    pub fn new() -> Self {
        Tubes::default()
    }

    /// Add a straight tube of `radius_mm` around the segment a → b (hemispherical ends).
    pub fn with_segment(mut self, a_mm: DVec3, b_mm: DVec3, radius_mm: f64) -> Self {
        self.pieces
            .push((Piece::Segment { a: a_mm, b: b_mm }, radius_mm));
        self
    }

    /// Add a bent tube: a circular arc of centerline radius `bend_radius_mm` that starts
    /// at `start_mm` heading along unit `dir`, turns toward unit `toward` (⊥ `dir`) by
    /// `angle_rad`. Returns the tube and the arc's end point and end direction.
    pub fn with_arc(
        mut self,
        start_mm: DVec3,
        dir: DVec3,
        toward: DVec3,
        bend_radius_mm: f64,
        angle_rad: f64,
        radius_mm: f64,
    ) -> (Self, DVec3, DVec3) {
        let center = start_mm + toward * bend_radius_mm;
        let e0 = -toward;
        let normal = e0.cross(dir); // so that normal × e0 = dir
        let e1 = normal.cross(e0);
        let end = center + (e0 * angle_rad.cos() + e1 * angle_rad.sin()) * bend_radius_mm;
        let end_dir = -e0 * angle_rad.sin() + e1 * angle_rad.cos();
        self.pieces.push((
            Piece::Arc {
                center,
                normal,
                e0,
                radius: bend_radius_mm,
                angle: angle_rad,
            },
            radius_mm,
        ));
        (self, end, end_dir)
    }

    /// A straight tube along unit `dir` through `point_mm`, extending `behind_mm` back and
    /// `ahead_mm` forward.
    pub fn straight(
        point_mm: DVec3,
        dir: DVec3,
        radius_mm: f64,
        behind_mm: f64,
        ahead_mm: f64,
    ) -> Self {
        Tubes::new().with_segment(
            point_mm - dir * behind_mm,
            point_mm + dir * ahead_mm,
            radius_mm,
        )
    }

    /// A bent tube: from `start_mm` straight along `dir` for `lead_mm`, then an arc of
    /// centerline radius `bend_radius_mm` turning toward `toward` by `angle_rad`, then
    /// straight for `exit_mm`. Also extends 20 mm behind the start.
    #[allow(clippy::too_many_arguments)]
    pub fn bent(
        start_mm: DVec3,
        dir: DVec3,
        toward: DVec3,
        lead_mm: f64,
        bend_radius_mm: f64,
        angle_rad: f64,
        exit_mm: f64,
        radius_mm: f64,
    ) -> Self {
        let a = start_mm - dir * 20.0;
        let b = start_mm + dir * lead_mm;
        let (t, end, end_dir) = Tubes::new().with_segment(a, b, radius_mm).with_arc(
            b,
            dir,
            toward,
            bend_radius_mm,
            angle_rad,
            radius_mm,
        );
        t.with_segment(end, end + end_dir * exit_mm, radius_mm)
    }

    /// A Y bifurcation: a parent tube along `dir` from `start_mm − 20·dir` to the junction
    /// at `start_mm + parent_mm·dir`, and two daughters leaving the junction at ±`half_angle_rad`
    /// from `dir` in the plane spanned by `dir` and `side` (daughter A toward +side, B
    /// toward −side), each `daughter_mm` long.
    #[allow(clippy::too_many_arguments)]
    pub fn y_bifurcation(
        start_mm: DVec3,
        dir: DVec3,
        side: DVec3,
        parent_mm: f64,
        parent_radius_mm: f64,
        half_angle_rad: f64,
        daughter_mm: f64,
        daughter_radius_mm: f64,
    ) -> Self {
        let j = start_mm + dir * parent_mm;
        let (c, s) = (half_angle_rad.cos(), half_angle_rad.sin());
        let da = dir * c + side * s;
        let db = dir * c - side * s;
        Tubes::new()
            .with_segment(start_mm - dir * 20.0, j, parent_radius_mm)
            .with_segment(j, j + da * daughter_mm, daughter_radius_mm)
            .with_segment(j, j + db * daughter_mm, daughter_radius_mm)
    }

    /// Signed distance to the wall of piece `k` alone (mm, negative inside).
    pub fn piece_signed_distance_mm(&self, k: usize, p_mm: DVec3) -> f64 {
        let (piece, r) = &self.pieces[k];
        p_mm.distance(piece.closest(p_mm)) - r
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.pieces.len()
    }

    /// True when the union has no pieces.
    pub fn is_empty(&self) -> bool {
        self.pieces.is_empty()
    }
}

impl Lumen for Tubes {
    fn wall(&self, p_mm: DVec3) -> WallSample {
        let mut best = WallSample {
            signed_distance_mm: f64::INFINITY,
            normal: DVec3::Z,
        };
        for (piece, r) in &self.pieces {
            let c = piece.closest(p_mm);
            let d = p_mm - c;
            let len = d.length();
            let sd = len - r;
            if sd < best.signed_distance_mm {
                let normal = if len > 1e-12 {
                    d / len
                } else {
                    let t = match piece {
                        Piece::Segment { a, b } => (*b - *a).normalize(),
                        Piece::Arc { normal, .. } => *normal,
                    };
                    any_perpendicular(t)
                };
                best = WallSample {
                    signed_distance_mm: sd,
                    normal,
                };
            }
        }
        best
    }
}

/// A straight tube closed by a flat wall: interior = {radial distance < radius, axial
/// coordinate < `length_mm`} around the axis through `origin_mm` along unit `axis`
/// (open, i.e. infinite, behind the origin).
#[derive(Clone, Copy, Debug)]
pub struct ClosedTube {
    /// A point on the axis, mm.
    pub origin_mm: DVec3,
    /// Unit axis direction (toward the closed end).
    pub axis: DVec3,
    /// Lumen radius, mm.
    pub radius_mm: f64,
    /// Axial distance from the origin to the end wall, mm.
    pub length_mm: f64,
}

impl Lumen for ClosedTube {
    fn wall(&self, p_mm: DVec3) -> WallSample {
        let q = p_mm - self.origin_mm;
        let t = q.dot(self.axis);
        let radial = q - self.axis * t;
        let rho = radial.length();
        let er = if rho > 1e-12 {
            radial / rho
        } else {
            any_perpendicular(self.axis)
        };
        let dr = rho - self.radius_mm;
        let dt = t - self.length_mm;
        let (sd, normal) = if dr <= 0.0 && dt <= 0.0 {
            if dr > dt {
                (dr, er)
            } else {
                (dt, self.axis)
            }
        } else if dr > 0.0 && dt > 0.0 {
            let sd = (dr * dr + dt * dt).sqrt();
            (sd, (er * dr + self.axis * dt) / sd)
        } else if dr > 0.0 {
            (dr, er)
        } else {
            (dt, self.axis)
        };
        WallSample {
            signed_distance_mm: sd,
            normal,
        }
    }
}

/// A lumen closed by a flat end wall: the part of `inner` behind the plane through
/// `point_mm` with outward unit normal `normal`. The signed distance is the larger of the
/// two (exact where one of them is nearer, conservative at the rim where they meet).
#[derive(Clone, Debug)]
pub struct Capped<L> {
    /// The open lumen.
    pub inner: L,
    /// A point of the end wall, mm.
    pub point_mm: DVec3,
    /// The end wall's outward unit normal (pointing out of the lumen).
    pub normal: DVec3,
}

impl<L: Lumen> Lumen for Capped<L> {
    fn wall(&self, p_mm: DVec3) -> WallSample {
        let w = self.inner.wall(p_mm);
        let d = (p_mm - self.point_mm).dot(self.normal);
        if d > w.signed_distance_mm {
            WallSample {
                signed_distance_mm: d,
                normal: self.normal,
            }
        } else {
            w
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Finite-difference gradient of the signed distance equals the reported normal.
    fn check_normals(l: &dyn Lumen, pts: &[DVec3]) {
        for &p in pts {
            let w = l.wall(p);
            let h = 1e-6;
            let g = DVec3::new(
                l.wall(p + DVec3::X * h).signed_distance_mm
                    - l.wall(p - DVec3::X * h).signed_distance_mm,
                l.wall(p + DVec3::Y * h).signed_distance_mm
                    - l.wall(p - DVec3::Y * h).signed_distance_mm,
                l.wall(p + DVec3::Z * h).signed_distance_mm
                    - l.wall(p - DVec3::Z * h).signed_distance_mm,
            ) / (2.0 * h);
            assert!(
                (g - w.normal).length() < 1e-5,
                "at {p}: fd {g} vs normal {}",
                w.normal
            );
            assert!((w.normal.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn straight_tube_distances_and_normals() {
        let t = Tubes::straight(DVec3::ZERO, DVec3::Z, 1.5, 10.0, 50.0);
        assert!((t.wall(DVec3::new(0.0, 0.0, 5.0)).signed_distance_mm + 1.5).abs() < 1e-12);
        assert!((t.wall(DVec3::new(1.0, 0.0, 5.0)).signed_distance_mm + 0.5).abs() < 1e-12);
        assert!((t.wall(DVec3::new(0.0, 2.0, 5.0)).signed_distance_mm - 0.5).abs() < 1e-12);
        check_normals(
            &t,
            &[DVec3::new(0.3, -0.7, 3.0), DVec3::new(2.0, 1.0, 20.0)],
        );
    }

    #[test]
    fn bent_tube_follows_its_arc() {
        let t = Tubes::bent(
            DVec3::ZERO,
            DVec3::Z,
            DVec3::X,
            10.0,
            8.0,
            std::f64::consts::FRAC_PI_2,
            10.0,
            1.0,
        );
        // arc centre at (8, 0, 10); the arc's midpoint is on the centerline
        let mid = DVec3::new(8.0, 0.0, 10.0) + DVec3::new(-1.0, 0.0, 1.0).normalize() * 8.0;
        assert!((t.wall(mid).signed_distance_mm + 1.0).abs() < 1e-12);
        // the exit leg runs along +x at z = 18
        assert!((t.wall(DVec3::new(14.0, 0.0, 18.0)).signed_distance_mm + 1.0).abs() < 1e-12);
        assert!((t.wall(DVec3::new(14.0, 0.0, 18.5)).signed_distance_mm + 0.5).abs() < 1e-12);
        check_normals(
            &t,
            &[mid + DVec3::new(0.3, 0.2, 0.1), DVec3::new(3.0, 0.4, 16.0)],
        );
    }

    #[test]
    fn closed_tube_has_an_end_wall() {
        let t = ClosedTube {
            origin_mm: DVec3::ZERO,
            axis: DVec3::Z,
            radius_mm: 1.0,
            length_mm: 30.0,
        };
        let w = t.wall(DVec3::new(0.0, 0.0, 29.8));
        assert!((w.signed_distance_mm + 0.2).abs() < 1e-12);
        assert_eq!(w.normal, DVec3::Z);
        assert!((t.wall(DVec3::new(0.5, 0.0, 10.0)).signed_distance_mm + 0.5).abs() < 1e-12);
        let c = t.wall(DVec3::new(1.3, 0.0, 30.4));
        assert!((c.signed_distance_mm - 0.5).abs() < 1e-12);
        check_normals(
            &t,
            &[
                DVec3::new(0.2, 0.1, 29.5),
                DVec3::new(1.3, 0.0, 30.4),
                DVec3::new(0.5, 0.5, 3.0),
            ],
        );
    }

    #[test]
    fn y_bifurcation_has_two_daughters() {
        let y = Tubes::y_bifurcation(DVec3::ZERO, DVec3::Z, DVec3::X, 30.0, 1.5, 0.6, 30.0, 1.2);
        let j = DVec3::new(0.0, 0.0, 30.0);
        let a = j + DVec3::new(0.6f64.sin(), 0.0, 0.6f64.cos()) * 15.0;
        let b = j + DVec3::new(-(0.6f64.sin()), 0.0, 0.6f64.cos()) * 15.0;
        assert!((y.wall(a).signed_distance_mm + 1.2).abs() < 1e-12);
        assert!((y.wall(b).signed_distance_mm + 1.2).abs() < 1e-12);
        assert!(
            y.wall(j + DVec3::Z * 15.0).signed_distance_mm > 0.0,
            "crotch is outside"
        );
        assert!(y.piece_signed_distance_mm(1, a) < 0.0 && y.piece_signed_distance_mm(2, a) > 0.0);
        assert_eq!(y.len(), 3);
    }

    #[test]
    fn capped_tube_ends_at_its_plane() {
        let t = Capped {
            inner: Tubes::straight(DVec3::ZERO, DVec3::Z, 1.0, 10.0, 30.0),
            point_mm: DVec3::Z * 25.0,
            normal: DVec3::Z,
        };
        let w = t.wall(DVec3::new(0.1, 0.0, 24.5));
        assert!((w.signed_distance_mm + 0.5).abs() < 1e-12);
        assert_eq!(w.normal, DVec3::Z);
        assert!((t.wall(DVec3::new(0.8, 0.0, 5.0)).signed_distance_mm + 0.2).abs() < 1e-12);
        check_normals(&t, &[DVec3::new(0.2, 0.1, 24.7), DVec3::new(0.5, 0.5, 3.0)]);
    }

    #[test]
    fn free_space_is_everywhere_inside() {
        assert!(FreeSpace.wall(DVec3::splat(1e6)).signed_distance_mm < -1e8);
    }
}
