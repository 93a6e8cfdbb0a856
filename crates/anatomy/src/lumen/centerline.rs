//! Nearest centerline location: which branch, how far along it, for any point.
//!
//! Why: rewards and observations speak in centerline terms (the device tip's branch and arc
//! length, its path distance to the target). The same sparse grid as the wall index keeps
//! this O(1); its candidates are the segments whose centerline distance can be the minimum
//! anywhere in the cell (same Lipschitz argument, see the grid module).

use glam::DVec3;

use super::grid::{GridSpec, GridStats, SparseGrid};
use super::tube::check_tree;
use crate::error::Result;
use crate::tree::{BranchId, VesselTree};

/// A location on a branch centerline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CenterlineLocation {
    /// The branch.
    pub branch: BranchId,
    /// Arc length from the branch's first point, mm (as [`crate::Branch::arc_lengths_mm`]).
    pub arc_mm: f64,
    /// The centerline point itself, mm (world frame).
    pub point_mm: DVec3,
    /// Distance from the query point to `point_mm`, mm (0 for a location built from a branch
    /// and arc length rather than found from a point).
    pub distance_mm: f64,
}

impl CenterlineLocation {
    /// The location `arc_mm` along `branch` of `tree` (clamped to the branch), with
    /// `distance_mm = 0`. `None` when the branch does not exist, has no points, or `arc_mm`
    /// is not finite.
    pub fn on_branch(tree: &VesselTree, branch: BranchId, arc_mm: f64) -> Option<Self> {
        let b = tree.branches.get(branch)?;
        if b.is_empty() || !arc_mm.is_finite() {
            return None;
        }
        let arc = arc_mm.clamp(0.0, b.length_mm());
        Some(CenterlineLocation {
            branch,
            arc_mm: arc,
            point_mm: b.sample(arc).0,
            distance_mm: 0.0,
        })
    }
}

/// One centerline segment, precomputed.
#[derive(Clone, Copy, Debug)]
struct Segment {
    a: DVec3,
    /// Unit direction a → b.
    axis: DVec3,
    /// Length, mm.
    len: f64,
    /// Arc length at `a`, mm.
    arc0: f64,
    branch: u32,
}

impl Segment {
    /// Squared distance and parameter (mm along the segment) of the closest point.
    #[inline(always)]
    fn closest(&self, p: DVec3) -> (f64, f64) {
        let pa = p - self.a;
        let t = pa.dot(self.axis).clamp(0.0, self.len);
        ((pa - self.axis * t).length_squared(), t)
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        let b = self.a + self.axis * self.len;
        (self.a.min(b), self.a.max(b))
    }
}

/// Grid index over all centerline segments of a tree.
#[derive(Clone, Debug)]
pub struct CenterlineIndex {
    segments: Vec<Segment>,
    grid: SparseGrid,
}

impl CenterlineIndex {
    /// Index `tree`'s centerlines: 1 mm cells, fast within 5 mm of any centerline.
    pub fn new(tree: &VesselTree) -> Result<CenterlineIndex> {
        CenterlineIndex::with_cell(tree, 1.0, 5.0)
    }

    /// Index with cell edge `cell_mm`; queries within `reach_mm` of a centerline are fast,
    /// farther ones scan every segment (same answer, slower).
    pub fn with_cell(tree: &VesselTree, cell_mm: f64, reach_mm: f64) -> Result<CenterlineIndex> {
        check_tree(tree)?;
        let mut segments = Vec::new();
        for (bi, b) in tree.branches.iter().enumerate() {
            let mut arc = 0.0;
            for k in 1..b.points_mm.len() {
                let d = b.points_mm[k] - b.points_mm[k - 1];
                let len = d.length();
                if len > 0.0 {
                    segments.push(Segment {
                        a: b.points_mm[k - 1],
                        axis: d / len,
                        len,
                        arc0: arc,
                        branch: bi as u32,
                    });
                }
                arc += len;
            }
            if segments.last().is_none_or(|s| s.branch != bi as u32) {
                // Every point of this branch coincides: keep it as a point.
                segments.push(Segment {
                    a: b.points_mm[0],
                    axis: DVec3::X,
                    len: 0.0,
                    arc0: 0.0,
                    branch: bi as u32,
                });
            }
        }
        let bounds: Vec<_> = segments.iter().map(Segment::bounds).collect();
        let h = 0.5 * 3f64.sqrt() * cell_mm;
        let grid = SparseGrid::build(
            &GridSpec {
                cell_mm,
                cover_mm: reach_mm.max(0.0) + h,
                bounds: &bounds,
            },
            |i, c| segments[i].closest(c).0.sqrt(),
            // Subgradient: away from the closest point (zero on the segment itself).
            |i, c| {
                let s = &segments[i];
                let t = s.closest(c).1;
                (c - (s.a + s.axis * t))
                    .try_normalize()
                    .unwrap_or(DVec3::ZERO)
            },
        )?;
        Ok(CenterlineIndex { segments, grid })
    }

    /// The nearest point on any centerline to `p_mm`; ties go to the lower branch, then the
    /// earlier segment. A non-finite `p_mm` gives branch 0 with NaN arc, point and distance.
    pub fn nearest(&self, p_mm: DVec3) -> CenterlineLocation {
        let mut best = f64::INFINITY;
        let mut win = None;
        match self.grid.candidates(p_mm) {
            Some((list, offset)) => {
                // Sorted by lower bound: stop once no later segment can be as close; skip a
                // segment whose bound at this point is already too far.
                for c in list {
                    let lower = c.lower_mm as f64;
                    if lower > 0.0 && lower * lower > best {
                        break;
                    }
                    let here = c.bound(offset);
                    if here > 0.0 && here * here > best {
                        continue;
                    }
                    let (d2, t) = self.segments[c.index as usize].closest(p_mm);
                    if d2 < best || (d2 == best && win.is_some_and(|(w, _)| (c.index as usize) < w))
                    {
                        best = d2;
                        win = Some((c.index as usize, t));
                    }
                }
            }
            None => {
                for (i, s) in self.segments.iter().enumerate() {
                    let (d2, t) = s.closest(p_mm);
                    if d2 < best {
                        best = d2;
                        win = Some((i, t));
                    }
                }
            }
        }
        match win {
            Some((i, t)) => {
                let s = &self.segments[i];
                CenterlineLocation {
                    branch: s.branch as usize,
                    arc_mm: s.arc0 + t,
                    point_mm: s.a + s.axis * t,
                    distance_mm: best.sqrt(),
                }
            }
            None => CenterlineLocation {
                branch: 0,
                arc_mm: f64::NAN,
                point_mm: DVec3::NAN,
                distance_mm: f64::NAN,
            },
        }
    }

    /// Slow reference for [`CenterlineIndex::nearest`]: scans every segment.
    pub fn nearest_brute_force(&self, p_mm: DVec3) -> CenterlineLocation {
        let mut best = f64::INFINITY;
        let mut win = None;
        for (i, s) in self.segments.iter().enumerate() {
            let (d2, t) = s.closest(p_mm);
            if d2 < best {
                best = d2;
                win = Some((i, t));
            }
        }
        match win {
            Some((i, t)) => {
                let s = &self.segments[i];
                CenterlineLocation {
                    branch: s.branch as usize,
                    arc_mm: s.arc0 + t,
                    point_mm: s.a + s.axis * t,
                    distance_mm: best.sqrt(),
                }
            }
            None => CenterlineLocation {
                branch: 0,
                arc_mm: f64::NAN,
                point_mm: DVec3::NAN,
                distance_mm: f64::NAN,
            },
        }
    }

    /// Size of the index.
    pub fn grid_stats(&self) -> GridStats {
        self.grid.stats()
    }
}
