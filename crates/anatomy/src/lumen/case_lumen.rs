//! The lumen of a case: its wall mesh when it has one, else its centerline tubes.
//!
//! Why: the simulator should not care where a case came from. Centerline queries always come
//! from the tree, because rewards and targets are defined on centerlines.

use glam::DVec3;

use super::centerline::{CenterlineIndex, CenterlineLocation};
use super::mesh_sdf::MeshLumen;
use super::tube::TubeLumen;
use super::{Lumen, WallSample};
use crate::case::Case;
use crate::error::Result;

/// Margin beyond the largest radius that the centerline index keeps fast, mm.
const CENTERLINE_MARGIN_MM: f64 = 2.0;

/// Which wall model a [`CaseLumen`] uses.
#[derive(Clone, Debug)]
enum Wall {
    Tube(TubeLumen),
    Mesh(MeshLumen, CenterlineIndex),
}

/// Lumen queries for a whole case (see the module doc).
#[derive(Clone, Debug)]
pub struct CaseLumen {
    wall: Wall,
}

impl CaseLumen {
    /// Index `case`: a [`MeshLumen`] over `case.wall_mesh` when present, else a
    /// [`TubeLumen`] over `case.tree`.
    pub fn new(case: &Case) -> Result<CaseLumen> {
        let wall = match &case.wall_mesh {
            Some(mesh) => {
                let r_max = case
                    .tree
                    .branches
                    .iter()
                    .flat_map(|b| b.radii_mm.iter().copied())
                    .fold(0.0, f64::max);
                Wall::Mesh(
                    MeshLumen::new(mesh)?,
                    CenterlineIndex::with_cell(&case.tree, 1.0, r_max + CENTERLINE_MARGIN_MM)?,
                )
            }
            None => Wall::Tube(TubeLumen::new(&case.tree)?),
        };
        Ok(CaseLumen { wall })
    }

    /// True when the wall comes from the case's mesh.
    pub fn uses_mesh(&self) -> bool {
        matches!(self.wall, Wall::Mesh(..))
    }

    /// The nearest point on any branch centerline of the case's tree.
    pub fn nearest_centerline(&self, p_mm: DVec3) -> CenterlineLocation {
        match &self.wall {
            Wall::Tube(t) => t.nearest_centerline(p_mm),
            Wall::Mesh(_, c) => c.nearest(p_mm),
        }
    }
}

impl Lumen for CaseLumen {
    #[inline]
    fn wall(&self, p_mm: DVec3) -> WallSample {
        match &self.wall {
            Wall::Tube(t) => t.wall(p_mm),
            Wall::Mesh(m, _) => m.wall(p_mm),
        }
    }
}
