//! VTK XML poly data (`.vtp`): VMTK centerlines (line cells) and surface meshes (polys).
//!
//! *Why:* VMTK's `vmtkcenterlines` / `vmtkbranchextractor` / `vmtkcenterlinemerge` and
//! Slicer's VMTK extension write centerlines as `.vtp` with a `MaximumInscribedSphereRadius`
//! point array; segmentation tools write lumen surfaces as `.vtp` polys.
//!
//! Parsing goes through `vtkio` 0.6, which reads what `vtkXMLPolyDataWriter` writes by
//! default (appended, base64, zlib-compressed, UInt32 or UInt64 headers) as well as raw
//! appended, inline binary and ASCII data (tested on files written by VTK 9). Any panic
//! inside the parser is caught and reported as a format error.

use std::path::Path;

use glam::DVec3;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, Piece,
    PolyDataPiece, Version, VertexNumbers, Vtk,
};

use super::{check_curve, stem, Curve};
use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;

/// Point-data arrays accepted as the lumen radius, in order of preference.
const RADIUS_ARRAYS: [&str; 2] = ["MaximumInscribedSphereRadius", "Radius"];

fn load_pieces(path: &Path) -> Result<Vec<PolyDataPiece>> {
    // vtkio is not written against hostile input; keep its panics from reaching callers.
    let imported = std::panic::catch_unwind(|| Vtk::import(path));
    let vtk = match imported {
        Ok(Ok(v)) => v,
        Ok(Err(vtkio::Error::IO(e))) => return Err(AnatomyError::io(path, e)),
        Ok(Err(e)) => {
            return Err(AnatomyError::format(
                path,
                "VTK XML",
                format!("cannot parse: {e}"),
            ))
        }
        Err(_) => {
            return Err(AnatomyError::format(
                path,
                "VTK XML",
                "cannot parse (the VTK reader failed on this file)",
            ))
        }
    };
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        return Err(AnatomyError::format(
            path,
            "VTKFile",
            "not PolyData (expected a .vtp poly data file)",
        ));
    };
    let mut out = Vec::with_capacity(pieces.len());
    for (k, piece) in pieces.into_iter().enumerate() {
        let loaded = std::panic::catch_unwind(|| piece.into_loaded_piece_data(Some(path)));
        match loaded {
            Ok(Ok(p)) => out.push(p),
            Ok(Err(e)) => {
                return Err(AnatomyError::format(
                    path,
                    format!("Piece {k}"),
                    format!("cannot load piece data: {e}"),
                ))
            }
            Err(_) => {
                return Err(AnatomyError::format(
                    path,
                    format!("Piece {k}"),
                    "cannot load piece data",
                ))
            }
        }
    }
    if out.is_empty() {
        return Err(AnatomyError::format(path, "PolyData", "no pieces"));
    }
    Ok(out)
}

fn points_of(path: &Path, k: usize, piece: &PolyDataPiece) -> Result<Vec<DVec3>> {
    let v: Vec<f64> = piece.points.clone().cast_into::<f64>().ok_or_else(|| {
        AnatomyError::format(path, format!("Piece {k} Points"), "unsupported number type")
    })?;
    if v.len() % 3 != 0 {
        return Err(AnatomyError::format(
            path,
            format!("Piece {k} Points"),
            format!("{} values is not a multiple of 3", v.len()),
        ));
    }
    Ok(v.chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect())
}

/// Cells of a topology as lists of point indices.
fn cells_of(
    path: &Path,
    loc: &str,
    vn: &VertexNumbers,
    n_points: usize,
) -> Result<Vec<Vec<usize>>> {
    let mut cells: Vec<Vec<usize>> = Vec::new();
    match vn {
        VertexNumbers::XML {
            connectivity,
            offsets,
        } => {
            let mut start = 0usize;
            for (c, &end) in offsets.iter().enumerate() {
                let end = end as usize;
                if end < start || end > connectivity.len() {
                    return Err(AnatomyError::format(
                        path,
                        format!("{loc} offsets[{c}]"),
                        format!("offset {end} out of range"),
                    ));
                }
                cells.push(
                    connectivity[start..end]
                        .iter()
                        .map(|&i| i as usize)
                        .collect(),
                );
                start = end;
            }
        }
        VertexNumbers::Legacy { vertices, .. } => {
            let mut i = 0;
            while i < vertices.len() {
                let n = vertices[i] as usize;
                if i + 1 + n > vertices.len() {
                    return Err(AnatomyError::format(path, loc, "truncated cell list"));
                }
                cells.push(
                    vertices[i + 1..i + 1 + n]
                        .iter()
                        .map(|&v| v as usize)
                        .collect(),
                );
                i += 1 + n;
            }
        }
    }
    for (c, cell) in cells.iter().enumerate() {
        if let Some(&bad) = cell.iter().find(|&&i| i >= n_points) {
            return Err(AnatomyError::format(
                path,
                format!("{loc} cell {c}"),
                format!("refers to point {bad}, but the piece has {n_points} points"),
            ));
        }
    }
    Ok(cells)
}

fn point_array(piece: &PolyDataPiece, name: &str) -> Option<IOBuffer> {
    piece.data.point.iter().find_map(|a| match a {
        Attribute::DataArray(d) if d.name == name => Some(d.data.clone()),
        _ => None,
    })
}

/// Read VMTK-style centerlines: each line cell of a `.vtp` is one [`Curve`], with the
/// radius from the point array `MaximumInscribedSphereRadius` (or `Radius`), mm.
///
/// Curves are named `<file stem>#<cell>` (just the stem when the file holds one line).
/// Coordinates are taken as LPS mm, as VMTK and Slicer write them (no conversion).
pub fn read_vtp_centerlines(path: &Path) -> Result<Vec<Curve>> {
    let pieces = load_pieces(path)?;
    let file_stem = stem(path);
    let mut raw: Vec<(String, Vec<DVec3>, Vec<f64>, Vec<usize>, &str)> = Vec::new();
    for (k, piece) in pieces.iter().enumerate() {
        let points = points_of(path, k, piece)?;
        let Some(lines) = &piece.lines else { continue };
        let cells = cells_of(path, &format!("Piece {k} Lines"), lines, points.len())?;
        if cells.is_empty() {
            continue;
        }
        let (rname, rbuf) = RADIUS_ARRAYS
            .iter()
            .find_map(|n| point_array(piece, n).map(|b| (*n, b)))
            .ok_or_else(|| {
                AnatomyError::format(
                    path,
                    format!("Piece {k} PointData"),
                    "no 'MaximumInscribedSphereRadius' (or 'Radius') array: the centerlines carry no radius",
                )
            })?;
        let radii: Vec<f64> = rbuf.cast_into::<f64>().ok_or_else(|| {
            AnatomyError::format(
                path,
                format!("PointData '{rname}'"),
                "unsupported number type",
            )
        })?;
        if radii.len() != points.len() {
            return Err(AnatomyError::format(
                path,
                format!("PointData '{rname}'"),
                format!("{} values for {} points", radii.len(), points.len()),
            ));
        }
        for (c, cell) in cells.into_iter().enumerate() {
            let pts: Vec<DVec3> = cell.iter().map(|&i| points[i]).collect();
            let rs: Vec<f64> = cell.iter().map(|&i| radii[i]).collect();
            raw.push((format!("Piece {k} line {c}"), pts, rs, cell, rname));
        }
    }
    if raw.is_empty() {
        return Err(AnatomyError::format(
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
    let pieces = load_pieces(path)?;
    let mut mesh = TriMesh::default();
    for (k, piece) in pieces.iter().enumerate() {
        let points = points_of(path, k, piece)?;
        let base = mesh.vertices_mm.len() as u32;
        if let Some(polys) = &piece.polys {
            for poly in cells_of(path, &format!("Piece {k} Polys"), polys, points.len())? {
                // Fan triangulation (exact for triangles, fine for convex polygons).
                for i in 1..poly.len().saturating_sub(1) {
                    mesh.triangles.push([
                        base + poly[0] as u32,
                        base + poly[i] as u32,
                        base + poly[i + 1] as u32,
                    ]);
                }
            }
        }
        if let Some(strips) = &piece.strips {
            for strip in cells_of(path, &format!("Piece {k} Strips"), strips, points.len())? {
                for i in 0..strip.len().saturating_sub(2) {
                    let (a, b, c) = (strip[i] as u32, strip[i + 1] as u32, strip[i + 2] as u32);
                    let t = if i % 2 == 0 { [a, b, c] } else { [b, a, c] };
                    mesh.triangles.push(t.map(|v| base + v));
                }
            }
        }
        mesh.vertices_mm.extend(points);
    }
    if mesh.triangles.is_empty() {
        return Err(AnatomyError::format(
            path,
            "Polys",
            "the file holds no polygons (no surface)",
        ));
    }
    Ok(mesh)
}

/// Write curves as a `.vtp` in VMTK's layout: one line cell per curve, radius as the point
/// array `MaximumInscribedSphereRadius` (Float64), readable by VTK, VMTK and
/// [`read_vtp_centerlines`].
pub fn write_vtp_centerlines(path: &Path, curves: &[Curve]) -> Result<()> {
    let mut coords = Vec::new();
    let mut radii = Vec::new();
    let mut connectivity = Vec::new();
    let mut offsets = Vec::new();
    for c in curves {
        for (p, r) in c.points_mm.iter().zip(&c.radii_mm) {
            connectivity.push((coords.len() / 3) as u64);
            coords.extend_from_slice(&[p.x, p.y, p.z]);
            radii.push(*r);
        }
        offsets.push(connectivity.len() as u64);
    }
    let piece = PolyDataPiece {
        points: IOBuffer::F64(coords),
        lines: Some(VertexNumbers::XML {
            connectivity,
            offsets,
        }),
        data: Attributes {
            point: vec![Attribute::DataArray(DataArray {
                name: RADIUS_ARRAYS[0].to_string(),
                elem: ElementType::Scalars {
                    num_comp: 1,
                    lookup_table: None,
                },
                data: IOBuffer::F64(radii),
            })],
            cell: Vec::new(),
        },
        ..Default::default()
    };
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::PolyData {
            meta: None,
            pieces: vec![Piece::Inline(Box::new(piece))],
        },
        file_path: None,
    };
    vtk.export(path).map_err(|e| match e {
        vtkio::Error::IO(e) => AnatomyError::io(path, e),
        other => AnatomyError::format(path, "VTK XML", format!("cannot write: {other}")),
    })
}
