//! Triangle surface meshes (lumen walls), mm.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{AnatomyError, Result};

/// An indexed triangle mesh, vertices in mm (world frame), triangles counter-clockwise
/// seen from outside (normals point out of the lumen).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    /// Vertex positions, mm.
    pub vertices_mm: Vec<DVec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Basic checks: non-empty, finite vertices, indices in range, no degenerate index triples.
    /// (Manifoldness is checked by the importers, which know the file.)
    pub fn validate(&self) -> Result<()> {
        if self.triangles.is_empty() {
            return Err(AnatomyError::Invalid("wall mesh has no triangles".into()));
        }
        if let Some(i) = self.vertices_mm.iter().position(|v| !v.is_finite()) {
            return Err(AnatomyError::Invalid(format!(
                "wall mesh vertex {i} is not finite"
            )));
        }
        let n = self.vertices_mm.len() as u32;
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i >= n) {
                return Err(AnatomyError::Invalid(format!(
                    "wall mesh triangle {t} refers to a vertex beyond {n}"
                )));
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return Err(AnatomyError::Invalid(format!(
                    "wall mesh triangle {t} repeats a vertex"
                )));
            }
        }
        Ok(())
    }
}
