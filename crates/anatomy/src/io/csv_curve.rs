//! Plain CSV curves: one point per line, `x,y,z,r` in mm (LPS).
//!
//! *Why:* the lowest common denominator; any tool (a script, a spreadsheet, MATLAB) can
//! write it, and it is how `endonav anatomy export` hands centerlines to other tools.
//!
//! A first line that is not numeric is a header; it may name the columns (`x`, `y`, `z`,
//! `r`/`radius`, with or without `_mm`, and optionally `name`/`curve`/`branch`) in any
//! order. Without a header the columns are x, y, z, r. With a name column the file holds
//! several curves: consecutive lines with the same name form one curve. Lines starting with
//! `#` and blank lines are skipped.

use std::path::Path;

use glam::DVec3;

use super::{check_curve, stem, Curve};
use crate::error::{AnatomyError, Result};
use crate::tree::VesselTree;

#[derive(Clone, Copy)]
struct Columns {
    x: usize,
    y: usize,
    z: usize,
    r: usize,
    name: Option<usize>,
}

fn header_columns(fields: &[&str]) -> Option<Columns> {
    let find = |names: &[&str]| {
        fields.iter().position(|f| {
            let f = f.trim().to_ascii_lowercase();
            names.iter().any(|n| f == *n)
        })
    };
    Some(Columns {
        x: find(&["x", "x_mm"])?,
        y: find(&["y", "y_mm"])?,
        z: find(&["z", "z_mm"])?,
        r: find(&["r", "r_mm", "radius", "radius_mm"])?,
        name: find(&["name", "curve", "branch"]),
    })
}

/// Read a CSV curve file (see the module docs for the layout); errors name the bad line.
pub fn read_csv_curve(path: &Path) -> Result<Vec<Curve>> {
    let text = std::fs::read_to_string(path).map_err(|e| AnatomyError::io(path, e))?;
    parse_csv_curve(&text, path)
}

pub(crate) fn parse_csv_curve(text: &str, path: &Path) -> Result<Vec<Curve>> {
    let mut cols: Option<Columns> = None;
    let mut seen_data = false;
    // (name, points, radii, line numbers)
    type Pending = (String, Vec<DVec3>, Vec<f64>, Vec<usize>);
    let mut groups: Vec<Pending> = Vec::new();
    for (li, raw) in text.lines().enumerate() {
        let line_no = li + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !seen_data && cols.is_none() && fields.iter().any(|f| f.parse::<f64>().is_err()) {
            // A header line.
            cols = Some(header_columns(&fields).ok_or_else(|| {
                AnatomyError::format(
                    path,
                    format!("line {line_no}"),
                    format!(
                        "header '{line}' must name columns x, y, z and r (or radius); \
                         or leave the header out and give x,y,z,r"
                    ),
                )
            })?);
            continue;
        }
        seen_data = true;
        let c = *cols.get_or_insert(Columns {
            x: 0,
            y: 1,
            z: 2,
            r: 3,
            name: None,
        });
        let need = [c.x, c.y, c.z, c.r]
            .into_iter()
            .chain(c.name)
            .max()
            .unwrap_or(3)
            + 1;
        if fields.len() < need {
            return Err(AnatomyError::format(
                path,
                format!("line {line_no}"),
                format!(
                    "expected {need} columns, found {}: missing coordinates or radius",
                    fields.len()
                ),
            ));
        }
        let num = |k: usize, what: &str| -> Result<f64> {
            let f = fields[k];
            f.parse::<f64>().map_err(|_| {
                AnatomyError::format(
                    path,
                    format!("line {line_no}, column {}", k + 1),
                    if f.is_empty() {
                        format!("{what} is missing")
                    } else {
                        format!("{what} '{f}' is not a number")
                    },
                )
            })
        };
        let p = DVec3::new(num(c.x, "x")?, num(c.y, "y")?, num(c.z, "z")?);
        let r = num(c.r, "radius")?;
        let name = match c.name {
            Some(k) => fields[k].to_string(),
            None => String::new(),
        };
        match groups.last_mut() {
            Some(g) if g.0 == name => {
                g.1.push(p);
                g.2.push(r);
                g.3.push(line_no);
            }
            _ => {
                if groups.iter().any(|g| g.0 == name) {
                    return Err(AnatomyError::format(
                        path,
                        format!("line {line_no}"),
                        format!("curve '{name}' continues after other curves; keep each curve's lines together"),
                    ));
                }
                groups.push((name, vec![p], vec![r], vec![line_no]));
            }
        }
    }
    if groups.is_empty() {
        return Err(AnatomyError::format(
            path,
            "file",
            "the curve is empty (no data lines)",
        ));
    }
    let file_stem = stem(path);
    let many = groups.len() > 1;
    let mut curves = Vec::with_capacity(groups.len());
    for (k, (name, points, radii, lines)) in groups.into_iter().enumerate() {
        let loc = |i: usize, _is_r: bool| format!("line {}", lines[i]);
        let where_ = format!("lines {}–{}", lines[0], lines[lines.len() - 1]);
        let (points_mm, radii_mm) = check_curve(path, &where_, points, radii, &loc)?;
        let name = if !name.is_empty() {
            name
        } else if many {
            format!("{file_stem}#{k}")
        } else {
            file_stem.clone()
        };
        curves.push(Curve {
            name,
            points_mm,
            radii_mm,
            source: path.to_path_buf(),
        });
    }
    Ok(curves)
}

/// Write curves as CSV with a header `name,x_mm,y_mm,z_mm,r_mm`, readable by
/// [`read_csv_curve`]. Names containing commas have them replaced by `;`.
pub fn write_csv_curves(path: &Path, curves: &[Curve]) -> Result<()> {
    use std::fmt::Write;
    let mut s = String::from("name,x_mm,y_mm,z_mm,r_mm\n");
    for c in curves {
        let name = c.name.replace(',', ";");
        for (p, r) in c.points_mm.iter().zip(&c.radii_mm) {
            // `{}` prints the shortest representation that round-trips exactly.
            let _ = writeln!(s, "{name},{},{},{},{}", p.x, p.y, p.z, r);
        }
    }
    std::fs::write(path, s).map_err(|e| AnatomyError::io(path, e))
}

/// Write a tree's centerlines as CSV (one curve per branch, named by branch name).
pub fn write_tree_csv(path: &Path, tree: &VesselTree) -> Result<()> {
    let curves: Vec<Curve> = tree
        .branches
        .iter()
        .map(|b| Curve {
            name: b.name.clone(),
            points_mm: b.points_mm.clone(),
            radii_mm: b.radii_mm.clone(),
            source: path.to_path_buf(),
        })
        .collect();
    write_csv_curves(path, &curves)
}
