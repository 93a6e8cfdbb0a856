//! Surface meshes: OBJ, STL and VTP in, OBJ and binary STL out; welding and manifold checks.
//!
//! *Why:* an imported case may carry its segmented lumen wall for lumen queries and
//! rendering, and the generated lumen goes out to other tools (Blender, 3D printing, SOFA
//! scenes). Lumen queries need a clean surface: STL repeats every vertex per triangle, so
//! vertices are welded; a non-manifold mesh is refused with the offending edge named.

use std::collections::HashMap;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use glam::DVec3;

use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;

/// Default welding tolerance, mm: vertices closer than this are merged.
pub const WELD_TOLERANCE_MM: f64 = 1e-4;

/// What reading a mesh found and fixed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshReport {
    /// Vertices in the file.
    pub vertices_read: usize,
    /// Vertices after welding duplicates.
    pub vertices_welded: usize,
    /// Triangles dropped because welding collapsed two of their corners.
    pub degenerate_dropped: usize,
    /// Edge statistics of the welded mesh.
    pub edges: EdgeStats,
}

/// Edge statistics of a manifold triangle mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeStats {
    /// Distinct (undirected) edges.
    pub edges: usize,
    /// Edges used by one triangle only (open boundary: inlets and outlets of a cut vessel).
    pub boundary_edges: usize,
    /// Closed loops formed by the boundary edges (number of openings).
    pub boundary_loops: usize,
}

/// A mesh that is not an oriented 2-manifold (with boundary).
#[derive(Clone, Debug, PartialEq)]
pub struct ManifoldError {
    /// The offending edge as vertex indices.
    pub edge: [u32; 2],
    /// Midpoint of that edge, mm.
    pub at_mm: DVec3,
    /// What is wrong with it.
    pub message: String,
}

impl std::fmt::Display for ManifoldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "edge ({}, {}) at ({:.3}, {:.3}, {:.3}) mm: {}",
            self.edge[0], self.edge[1], self.at_mm.x, self.at_mm.y, self.at_mm.z, self.message
        )
    }
}

/// Check that every edge is used by at most two triangles and that triangles sharing an
/// edge traverse it in opposite directions (consistent orientation). Open boundaries are
/// allowed and counted. Vertex indices must be in range ([`TriMesh::validate`]).
pub fn check_manifold(mesh: &TriMesh) -> std::result::Result<EdgeStats, ManifoldError> {
    // Undirected edge -> (uses, triangle of first use, direction of first use).
    let mut edges: HashMap<(u32, u32), (u32, usize, bool)> = HashMap::new();
    let mid = |a: u32, b: u32| 0.5 * (mesh.vertices_mm[a as usize] + mesh.vertices_mm[b as usize]);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            let forward = a < b;
            let e = edges.entry(key).or_insert((0, t, forward));
            e.0 += 1;
            if e.0 == 2 && e.2 == forward {
                return Err(ManifoldError {
                    edge: [key.0, key.1],
                    at_mm: mid(a, b),
                    message: format!(
                        "triangles {} and {t} traverse it in the same direction \
                         (inconsistent orientation)",
                        e.1
                    ),
                });
            }
            if e.0 > 2 {
                return Err(ManifoldError {
                    edge: [key.0, key.1],
                    at_mm: mid(a, b),
                    message: format!(
                        "shared by more than two triangles (triangles {}, …, {t}): non-manifold",
                        e.1
                    ),
                });
            }
        }
    }
    let boundary: Vec<(u32, u32)> = edges
        .iter()
        .filter(|(_, v)| v.0 == 1)
        .map(|(k, _)| *k)
        .collect();
    // Count boundary loops as connected components of the boundary edge graph.
    let mut parent: HashMap<u32, u32> = HashMap::new();
    fn find(parent: &mut HashMap<u32, u32>, x: u32) -> u32 {
        let mut r = x;
        while let Some(&p) = parent.get(&r) {
            if p == r {
                break;
            }
            r = p;
        }
        let mut y = x;
        while y != r {
            let p = parent[&y];
            parent.insert(y, r);
            y = p;
        }
        r
    }
    for &(a, b) in &boundary {
        parent.entry(a).or_insert(a);
        parent.entry(b).or_insert(b);
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent.insert(ra.max(rb), ra.min(rb));
        }
    }
    let keys: Vec<u32> = parent.keys().copied().collect();
    let loops = keys
        .into_iter()
        .filter(|&v| find(&mut parent, v) == v)
        .count();
    Ok(EdgeStats {
        edges: edges.len(),
        boundary_edges: boundary.len(),
        boundary_loops: loops,
    })
}

/// Merge vertices closer than `tolerance_mm` (the first of each cluster wins, in index
/// order), remap triangles and drop those that collapse. Returns the number of triangles
/// dropped. Deterministic.
pub fn weld_vertices(mesh: &mut TriMesh, tolerance_mm: f64) -> usize {
    let tol = tolerance_mm.max(1e-12);
    let cell = |p: DVec3| {
        let q = (p / tol).floor();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let mut new_vertices: Vec<DVec3> = Vec::new();
    let mut remap = Vec::with_capacity(mesh.vertices_mm.len());
    for &p in &mesh.vertices_mm {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&(c.0 + dx, c.1 + dy, c.2 + dz)) {
                        for &i in list {
                            if new_vertices[i as usize].distance(p) <= tol {
                                found = Some(i);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let idx = found.unwrap_or_else(|| {
            let i = new_vertices.len() as u32;
            new_vertices.push(p);
            grid.entry(c).or_default().push(i);
            i
        });
        remap.push(idx);
    }
    let before = mesh.triangles.len();
    mesh.triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    mesh.vertices_mm = new_vertices;
    before - mesh.triangles.len()
}

fn read_obj(path: &Path) -> Result<TriMesh> {
    let file = std::fs::File::open(path).map_err(|e| AnatomyError::io(path, e))?;
    let mut reader = BufReader::new(file);
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &opts, |_| {
        // Materials are irrelevant for a lumen wall; never open .mtl files.
        Ok(Default::default())
    })
    .map_err(|e| AnatomyError::format(path, "OBJ", format!("cannot parse: {e}")))?;
    let mut mesh = TriMesh::default();
    for (mi, m) in models.iter().enumerate() {
        let base = mesh.vertices_mm.len() as u32;
        let pos = &m.mesh.positions;
        if pos.len() % 3 != 0 {
            return Err(AnatomyError::format(
                path,
                format!("object {mi} '{}'", m.name),
                "positions are not xyz triples",
            ));
        }
        let n = (pos.len() / 3) as u32;
        mesh.vertices_mm
            .extend(pos.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])));
        for (t, tri) in m.mesh.indices.chunks(3).enumerate() {
            if tri.len() != 3 || tri.iter().any(|&i| i >= n) {
                return Err(AnatomyError::format(
                    path,
                    format!("object {mi} '{}', face {t}", m.name),
                    "face refers to a missing vertex",
                ));
            }
            mesh.triangles
                .push([base + tri[0], base + tri[1], base + tri[2]]);
        }
    }
    Ok(mesh)
}

fn read_stl(path: &Path) -> Result<TriMesh> {
    let file = std::fs::File::open(path).map_err(|e| AnatomyError::io(path, e))?;
    let mut reader = BufReader::new(file);
    let stl = std::panic::catch_unwind(move || stl_io::read_stl(&mut reader))
        .map_err(|_| AnatomyError::format(path, "STL", "cannot parse (the STL reader failed)"))?
        .map_err(|e| AnatomyError::format(path, "STL", format!("cannot parse: {e}")))?;
    let n = stl.vertices.len();
    let mut mesh = TriMesh {
        vertices_mm: stl
            .vertices
            .iter()
            .map(|v| DVec3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64))
            .collect(),
        triangles: Vec::with_capacity(stl.faces.len()),
    };
    for (t, f) in stl.faces.iter().enumerate() {
        if f.vertices.iter().any(|&i| i >= n) {
            return Err(AnatomyError::format(
                path,
                format!("facet {t}"),
                "refers to a missing vertex",
            ));
        }
        mesh.triangles.push(f.vertices.map(|i| i as u32));
    }
    Ok(mesh)
}

/// Read a surface mesh (`.obj`, `.stl` ASCII or binary, `.vtp` polys), weld duplicate
/// vertices ([`WELD_TOLERANCE_MM`]) and check it; see [`read_mesh_report`].
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    read_mesh_report(path).map(|(m, _)| m)
}

/// [`read_mesh`], also returning what was found: welded vertices, dropped degenerate
/// triangles, open boundary edges and loops.
///
/// Errors (naming the file): unknown extension, parse failure, no triangles, non-finite
/// coordinates, a non-manifold edge or inconsistent orientation (naming the edge).
pub fn read_mesh_report(path: &Path) -> Result<(TriMesh, MeshReport)> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut mesh = match ext.as_str() {
        "obj" => read_obj(path)?,
        "stl" => read_stl(path)?,
        "vtp" => super::vtp::read_vtp_polys(path)?,
        _ => {
            return Err(AnatomyError::format(
                path,
                "file name",
                "not a mesh file (expected .obj, .stl or .vtp)",
            ))
        }
    };
    if mesh.triangles.is_empty() {
        return Err(AnatomyError::format(path, "mesh", "no triangles"));
    }
    if let Some(i) = mesh.vertices_mm.iter().position(|v| !v.is_finite()) {
        return Err(AnatomyError::format(
            path,
            format!("vertex {i}"),
            "coordinate is not finite",
        ));
    }
    let vertices_read = mesh.vertices_mm.len();
    let degenerate_dropped = weld_vertices(&mut mesh, WELD_TOLERANCE_MM);
    if mesh.triangles.is_empty() {
        return Err(AnatomyError::format(
            path,
            "mesh",
            "every triangle is degenerate",
        ));
    }
    let edges = check_manifold(&mesh).map_err(|e| {
        AnatomyError::format(
            path,
            format!("edge ({}, {})", e.edge[0], e.edge[1]),
            format!(
                "at ({:.3}, {:.3}, {:.3}) mm: {}",
                e.at_mm.x, e.at_mm.y, e.at_mm.z, e.message
            ),
        )
    })?;
    let report = MeshReport {
        vertices_read,
        vertices_welded: mesh.vertices_mm.len(),
        degenerate_dropped,
        edges,
    };
    Ok((mesh, report))
}

fn create(path: &Path) -> Result<BufWriter<std::fs::File>> {
    std::fs::File::create(path)
        .map(BufWriter::new)
        .map_err(|e| AnatomyError::io(path, e))
}

/// Write a mesh as Wavefront OBJ (`v` and `f` lines, full f64 precision).
pub fn write_obj(path: &Path, mesh: &TriMesh) -> Result<()> {
    let mut w = create(path)?;
    let io = |e| AnatomyError::io(path, e);
    writeln!(w, "# endonav lumen surface, mm, LPS").map_err(io)?;
    for v in &mesh.vertices_mm {
        writeln!(w, "v {} {} {}", v.x, v.y, v.z).map_err(io)?;
    }
    for t in &mesh.triangles {
        writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Write a mesh as binary STL (f32 coordinates, per-facet normals from the winding).
pub fn write_stl(path: &Path, mesh: &TriMesh) -> Result<()> {
    let f = |v: DVec3| stl_io::Vector::new([v.x as f32, v.y as f32, v.z as f32]);
    let tris: Vec<stl_io::Triangle> = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices_mm[i as usize]);
            stl_io::Triangle {
                normal: f((b - a).cross(c - a).normalize_or_zero()),
                vertices: [f(a), f(b), f(c)],
            }
        })
        .collect();
    let mut w = create(path)?;
    stl_io::write_stl(&mut w, tris.iter()).map_err(|e| AnatomyError::io(path, e))?;
    w.flush().map_err(|e| AnatomyError::io(path, e))
}

/// Write a mesh as `.obj` or `.stl`, chosen by the extension of `path`.
pub fn write_mesh(path: &Path, mesh: &TriMesh) -> Result<()> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("obj") => write_obj(path, mesh),
        Some("stl") => write_stl(path, mesh),
        _ => Err(AnatomyError::format(
            path,
            "file name",
            "mesh output must end in .obj or .stl",
        )),
    }
}
