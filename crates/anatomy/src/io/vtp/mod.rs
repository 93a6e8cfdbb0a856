//! VTK XML poly data (`.vtp`): VMTK centerlines (line cells) and surface meshes (polys).
//!
//! *Why:* VMTK's `vmtkcenterlines` / `vmtkbranchextractor` / `vmtkcenterlinemerge` and
//! Slicer's VMTK extension write centerlines as `.vtp` with a `MaximumInscribedSphereRadius`
//! point array; segmentation tools write lumen surfaces as `.vtp` polys.
//!
//! The reader is written here rather than taken from `vtkio` 0.6: that crate failed on
//! every file VTK 9's `vtkXMLPolyDataWriter` wrote in testing (zlib-compressed appended
//! data, raw appended data, inline binary, and it panicked on ASCII files with empty
//! arrays). This one reads what VTK writes: ASCII, inline base64 binary, appended data
//! (base64 or raw), uncompressed or zlib-compressed (`vtkZLibDataCompressor`), UInt32 or
//! UInt64 headers, either byte order; tested on files written by VTK 9 (`tests/data`).
//! Not supported: LZ4/LZMA compression, multi-piece parallel files (`.pvtp`).
//!
//! Split by job: `xml` finds the VTK XML structure (pieces and their `<DataArray>`s),
//! `data` decodes an array's values (ASCII, base64, appended, zlib); this file turns poly
//! data into curves and meshes and writes centerlines.

mod data;
mod xml;

use std::path::Path;

use glam::DVec3;

use super::{check_curve, stem, Curve};
use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;
use xml::{err, parse_file, ArrayRef};

/// Point-data arrays accepted as the lumen radius, in order of preference.
const RADIUS_ARRAYS: [&str; 2] = ["MaximumInscribedSphereRadius", "Radius"];

struct PolyData {
    points: Vec<DVec3>,
    point_arrays: Vec<(String, Vec<f64>)>,
    lines: Vec<Vec<usize>>,
    polys: Vec<Vec<usize>>,
    strips: Vec<Vec<usize>>,
}

fn load(path: &Path) -> Result<Vec<PolyData>> {
    let bytes = std::fs::read(path).map_err(|e| AnatomyError::io(path, e))?;
    let file = parse_file(path, &bytes)?;
    if file.pieces.is_empty() {
        return Err(err(path, "PolyData", "no <Piece>"));
    }
    let mut out = Vec::new();
    for (k, piece) in file.pieces.iter().enumerate() {
        let loc = |a: &ArrayRef| format!("Piece {k} {}", a.describe());
        let find = |section: &str, name: &str| {
            piece
                .arrays
                .iter()
                .find(|a| a.section == section && (name.is_empty() || a.name() == name))
        };
        let mut points = Vec::new();
        if let Some(a) = find("Points", "") {
            let v = file.values(path, a)?;
            if v.len() % 3 != 0 {
                return Err(err(
                    path,
                    loc(a),
                    format!("{} values is not a multiple of 3", v.len()),
                ));
            }
            points = v
                .chunks_exact(3)
                .map(|c| DVec3::new(c[0], c[1], c[2]))
                .collect();
        }
        let cells = |section: &str| -> Result<Vec<Vec<usize>>> {
            let (Some(conn), Some(offs)) =
                (find(section, "connectivity"), find(section, "offsets"))
            else {
                return Ok(Vec::new());
            };
            let c = file.values(path, conn)?;
            let o = file.values(path, offs)?;
            let mut cells = Vec::with_capacity(o.len());
            let mut start = 0usize;
            for (i, &end) in o.iter().enumerate() {
                let end = end as usize;
                if end < start || end > c.len() {
                    return Err(err(
                        path,
                        format!("{}[{i}]", loc(offs)),
                        format!("offset {end} out of range"),
                    ));
                }
                let cell: Vec<usize> = c[start..end].iter().map(|&x| x as usize).collect();
                if let Some(&bad) = cell.iter().find(|&&x| x >= points.len()) {
                    return Err(err(
                        path,
                        format!("Piece {k} {section} cell {i}"),
                        format!(
                            "refers to point {bad}, but the piece has {} points",
                            points.len()
                        ),
                    ));
                }
                cells.push(cell);
                start = end;
            }
            Ok(cells)
        };
        let lines = cells("Lines")?;
        let polys = cells("Polys")?;
        let strips = cells("Strips")?;
        let mut point_arrays = Vec::new();
        for a in piece.arrays.iter().filter(|a| a.section == "PointData") {
            if RADIUS_ARRAYS.contains(&a.name()) {
                point_arrays.push((a.name().to_string(), file.values(path, a)?));
            }
        }
        out.push(PolyData {
            points,
            point_arrays,
            lines,
            polys,
            strips,
        });
    }
    Ok(out)
}

/// Read VMTK-style centerlines: each line cell of a `.vtp` is one [`Curve`], with the
/// radius from the point array `MaximumInscribedSphereRadius` (or `Radius`), mm.
///
/// Curves are named `<file stem>#<cell>` (just the stem when the file holds one line).
/// Coordinates are taken as LPS mm, as VMTK and Slicer write them (no conversion).
pub fn read_vtp_centerlines(path: &Path) -> Result<Vec<Curve>> {
    let pieces = load(path)?;
    let file_stem = stem(path);
    let mut raw = Vec::new();
    for (k, piece) in pieces.iter().enumerate() {
        if piece.lines.is_empty() {
            continue;
        }
        let (rname, radii) = RADIUS_ARRAYS
            .iter()
            .find_map(|n| piece.point_arrays.iter().find(|(a, _)| a == n))
            .ok_or_else(|| {
                err(
                    path,
                    format!("Piece {k} PointData"),
                    "no 'MaximumInscribedSphereRadius' (or 'Radius') array: the centerlines carry no radius",
                )
            })?;
        if radii.len() != piece.points.len() {
            return Err(err(
                path,
                format!("Piece {k} PointData '{rname}'"),
                format!("{} values for {} points", radii.len(), piece.points.len()),
            ));
        }
        for (c, cell) in piece.lines.iter().enumerate() {
            let pts: Vec<DVec3> = cell.iter().map(|&i| piece.points[i]).collect();
            let rs: Vec<f64> = cell.iter().map(|&i| radii[i]).collect();
            raw.push((
                format!("Piece {k} line {c}"),
                pts,
                rs,
                cell.clone(),
                rname.clone(),
            ));
        }
    }
    if raw.is_empty() {
        return Err(err(
            path,
            "Lines",
            "the file holds no line cells (no centerlines)",
        ));
    }
    let many = raw.len() > 1;
    let mut curves = Vec::with_capacity(raw.len());
    for (c, (loc, pts, rs, ids, rname)) in raw.into_iter().enumerate() {
        let ploc = |i: usize, is_r: bool| {
            if is_r {
                format!("PointData '{rname}'[{}] ({loc})", ids[i])
            } else {
                format!("Points[{}] ({loc})", ids[i])
            }
        };
        let (points_mm, radii_mm) = check_curve(path, &loc, pts, rs, &ploc)?;
        curves.push(Curve {
            name: if many {
                format!("{file_stem}#{c}")
            } else {
                file_stem.clone()
            },
            points_mm,
            radii_mm,
            source: path.to_path_buf(),
        });
    }
    Ok(curves)
}

/// Read the polygons (and triangle strips) of a `.vtp` as a triangle mesh, unwelded.
pub(crate) fn read_vtp_polys(path: &Path) -> Result<TriMesh> {
    let pieces = load(path)?;
    let mut mesh = TriMesh::default();
    for piece in &pieces {
        let base = mesh.vertices_mm.len() as u32;
        for poly in &piece.polys {
            // Fan triangulation (exact for triangles, fine for convex polygons).
            for i in 1..poly.len().saturating_sub(1) {
                mesh.triangles
                    .push([poly[0], poly[i], poly[i + 1]].map(|v| base + v as u32));
            }
        }
        for strip in &piece.strips {
            for i in 0..strip.len().saturating_sub(2) {
                let (a, b, c) = (strip[i], strip[i + 1], strip[i + 2]);
                let t = if i % 2 == 0 { [a, b, c] } else { [b, a, c] };
                mesh.triangles.push(t.map(|v| base + v as u32));
            }
        }
        mesh.vertices_mm.extend(&piece.points);
    }
    if mesh.triangles.is_empty() {
        return Err(err(
            path,
            "Polys",
            "the file holds no polygons (no surface)",
        ));
    }
    Ok(mesh)
}

/// Write curves as an ASCII `.vtp` in VMTK's layout: one line cell per curve, radius as
/// the Float64 point array `MaximumInscribedSphereRadius` (full precision), readable by VTK,
/// VMTK, Slicer and [`read_vtp_centerlines`].
pub fn write_vtp_centerlines(path: &Path, curves: &[Curve]) -> Result<()> {
    use std::fmt::Write;
    let n_points: usize = curves.iter().map(|c| c.points_mm.len()).sum();
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(s, "  <PolyData>");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        curves.len()
    );
    let _ = writeln!(s, "      <PointData Scalars=\"{}\">", RADIUS_ARRAYS[0]);
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"{}\" format=\"ascii\">",
        RADIUS_ARRAYS[0]
    );
    for c in curves {
        for r in &c.radii_mm {
            let _ = writeln!(s, "          {r}");
        }
    }
    let _ = writeln!(
        s,
        "        </DataArray>\n      </PointData>\n      <Points>"
    );
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for c in curves {
        for p in &c.points_mm {
            let _ = writeln!(s, "          {} {} {}", p.x, p.y, p.z);
        }
    }
    let _ = writeln!(s, "        </DataArray>\n      </Points>\n      <Lines>");
    let _ = writeln!(
        s,
        "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    );
    let mut k = 0usize;
    let mut offsets = Vec::new();
    for c in curves {
        let ids: Vec<String> = (k..k + c.points_mm.len()).map(|i| i.to_string()).collect();
        let _ = writeln!(s, "          {}", ids.join(" "));
        k += c.points_mm.len();
        offsets.push(k.to_string());
    }
    let _ = writeln!(s, "        </DataArray>");
    let _ = writeln!(
        s,
        "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n          {}\n        </DataArray>",
        offsets.join(" ")
    );
    let _ = writeln!(s, "      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>");
    std::fs::write(path, s).map_err(|e| AnatomyError::io(path, e))
}
