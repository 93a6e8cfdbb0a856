//! 3D Slicer markups JSON (`.mrk.json`) curves.
//!
//! *Why:* Slicer (with SlicerVMTK's "Extract Centerline") is the common way to get vessel
//! centerlines out of a CTA/MRA; it writes markup curves with a per-point `Radius`
//! measurement. The JSON is walked by hand (not through serde structs) so that every error
//! names its JSON path, e.g. `markups[0].controlPoints[3].position`.

use std::path::Path;

use glam::DVec3;
use serde_json::{json, Value};

use super::{check_curve, stem, Curve};
use crate::error::{AnatomyError, Result};

/// Markup types read as curves.
const CURVE_TYPES: [&str; 2] = ["Curve", "Line"];

/// Read every curve markup of a Slicer `.mrk.json` file.
///
/// Each markup becomes one [`Curve`]: `controlPoints[].position` (converted from RAS to LPS
/// when `coordinateSystem` is `"RAS"`, scaled to mm by `coordinateUnits`) and the per-point
/// radius from the measurement named `Radius` (`controlPointValues`). The curve's name is
/// the markup's `name` when present, else the file stem (plus `#k` when the file holds
/// several markups).
pub fn read_slicer_curve(path: &Path) -> Result<Vec<Curve>> {
    let text = std::fs::read_to_string(path).map_err(|e| AnatomyError::io(path, e))?;
    parse_slicer_curve(&text, path)
}

fn unit_scale(path: &Path, loc: &str, v: Option<&Value>) -> Result<Option<f64>> {
    let Some(v) = v else { return Ok(None) };
    let Some(s) = v.as_str() else {
        return Err(AnatomyError::format(
            path,
            loc,
            "expected a unit string such as \"mm\"",
        ));
    };
    let scale = match s {
        "mm" => 1.0,
        "um" | "µm" => 1e-3,
        "cm" => 10.0,
        "m" => 1000.0,
        other => {
            return Err(AnatomyError::format(
                path,
                loc,
                format!("unsupported unit '{other}' (expected mm, um, cm or m)"),
            ))
        }
    };
    Ok(Some(scale))
}

fn number(path: &Path, loc: &str, v: &Value) -> Result<f64> {
    match v.as_f64() {
        Some(x) => Ok(x),
        None => Err(AnatomyError::format(
            path,
            loc,
            format!("expected a number, found {}", short(v)),
        )),
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

/// Parse Slicer markups JSON text; `path` names the file in errors.
pub(crate) fn parse_slicer_curve(text: &str, path: &Path) -> Result<Vec<Curve>> {
    let root: Value = serde_json::from_str(text).map_err(|e| {
        AnatomyError::format(
            path,
            format!("line {}, column {}", e.line(), e.column()),
            format!("malformed JSON: {e}"),
        )
    })?;
    let markups = root
        .get("markups")
        .and_then(Value::as_array)
        .ok_or_else(|| AnatomyError::format(path, "markups", "missing or not an array"))?;
    if markups.is_empty() {
        return Err(AnatomyError::format(
            path,
            "markups",
            "the file holds no markups",
        ));
    }
    let file_stem = stem(path);
    let mut curves = Vec::with_capacity(markups.len());
    for (mi, m) in markups.iter().enumerate() {
        let mloc = format!("markups[{mi}]");
        if !m.is_object() {
            return Err(AnatomyError::format(path, mloc, "expected an object"));
        }
        if let Some(t) = m.get("type") {
            let t = t.as_str().unwrap_or("");
            if !CURVE_TYPES.contains(&t) {
                return Err(AnatomyError::format(
                    path,
                    format!("{mloc}.type"),
                    format!("markup type '{t}' is not a curve (expected Curve or Line)"),
                ));
            }
        }
        let ras = match m.get("coordinateSystem") {
            None => false,
            Some(v) => match v.as_str() {
                Some("LPS") => false,
                Some("RAS") => true,
                _ => {
                    return Err(AnatomyError::format(
                        path,
                        format!("{mloc}.coordinateSystem"),
                        format!("expected \"LPS\" or \"RAS\", found {}", short(v)),
                    ))
                }
            },
        };
        let coord_scale = unit_scale(
            path,
            &format!("{mloc}.coordinateUnits"),
            m.get("coordinateUnits"),
        )?
        .unwrap_or(1.0);
        let cps = m
            .get("controlPoints")
            .and_then(Value::as_array)
            .ok_or_else(|| {
                AnatomyError::format(
                    path,
                    format!("{mloc}.controlPoints"),
                    "missing or not an array",
                )
            })?;
        if cps.is_empty() {
            return Err(AnatomyError::format(
                path,
                format!("{mloc}.controlPoints"),
                "the curve is empty (no control points)",
            ));
        }
        let mut points = Vec::with_capacity(cps.len());
        for (ci, cp) in cps.iter().enumerate() {
            let cloc = format!("{mloc}.controlPoints[{ci}]");
            if let Some(st) = cp.get("positionStatus").and_then(Value::as_str) {
                if st == "missing" || st == "undefined" {
                    return Err(AnatomyError::format(
                        path,
                        format!("{cloc}.positionStatus"),
                        format!("control point has no position (positionStatus '{st}')"),
                    ));
                }
            }
            let ploc = format!("{cloc}.position");
            let pos = cp
                .get("position")
                .ok_or_else(|| AnatomyError::format(path, &ploc, "missing coordinates"))?;
            let arr = pos.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                AnatomyError::format(
                    path,
                    &ploc,
                    format!("expected 3 coordinates [x, y, z], found {}", short(pos)),
                )
            })?;
            let mut xyz = [0.0; 3];
            for k in 0..3 {
                xyz[k] = number(path, &format!("{ploc}[{k}]"), &arr[k])? * coord_scale;
            }
            let mut p = DVec3::from_array(xyz);
            if ras {
                p.x = -p.x;
                p.y = -p.y;
            }
            points.push(p);
        }
        let measurements = m.get("measurements").and_then(Value::as_array);
        let radius = measurements.and_then(|ms| {
            ms.iter().enumerate().find(|(_, x)| {
                x.get("name")
                    .and_then(Value::as_str)
                    .is_some_and(|n| n.eq_ignore_ascii_case("radius"))
            })
        });
        let Some((ri, rm)) = radius else {
            return Err(AnatomyError::format(
                path,
                format!("{mloc}.measurements"),
                "no measurement named \"Radius\" (per-point lumen radius, mm) on this curve",
            ));
        };
        let rloc = format!("{mloc}.measurements[{ri}]");
        let r_scale =
            unit_scale(path, &format!("{rloc}.units"), rm.get("units"))?.unwrap_or(coord_scale);
        let values = rm
            .get("controlPointValues")
            .and_then(Value::as_array)
            .ok_or_else(|| {
                AnatomyError::format(
                    path,
                    format!("{rloc}.controlPointValues"),
                    "missing or not an array",
                )
            })?;
        if values.len() != points.len() {
            return Err(AnatomyError::format(
                path,
                format!("{rloc}.controlPointValues"),
                format!(
                    "{} radius values for {} control points",
                    values.len(),
                    points.len()
                ),
            ));
        }
        let mut radii = Vec::with_capacity(values.len());
        for (k, v) in values.iter().enumerate() {
            radii.push(number(path, &format!("{rloc}.controlPointValues[{k}]"), v)? * r_scale);
        }
        let loc = |i: usize, is_r: bool| {
            if is_r {
                format!("{rloc}.controlPointValues[{i}]")
            } else {
                format!("{mloc}.controlPoints[{i}].position")
            }
        };
        let (points_mm, radii_mm) =
            check_curve(path, &format!("{mloc}.controlPoints"), points, radii, &loc)?;
        let name = match m.get("name").and_then(Value::as_str) {
            Some(n) if !n.trim().is_empty() => n.trim().to_string(),
            _ if markups.len() > 1 => format!("{file_stem}#{mi}"),
            _ => file_stem.clone(),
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

/// Write curves as one Slicer markups JSON file (LPS, mm, one `Curve` markup per curve,
/// radius as a `Radius` measurement), readable by Slicer and by [`read_slicer_curve`].
pub fn write_slicer_curve(path: &Path, curves: &[Curve]) -> Result<()> {
    let markups: Vec<Value> = curves
        .iter()
        .map(|c| {
            let cps: Vec<Value> = c
                .points_mm
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    json!({
                        "id": (i + 1).to_string(),
                        "label": format!("{}-{}", c.name, i + 1),
                        "position": [p.x, p.y, p.z],
                        "positionStatus": "defined",
                    })
                })
                .collect();
            json!({
                "type": "Curve",
                "name": c.name,
                "coordinateSystem": "LPS",
                "coordinateUnits": "mm",
                "controlPoints": cps,
                "measurements": [{
                    "name": "Radius",
                    "enabled": false,
                    "units": "mm",
                    "controlPointValues": c.radii_mm,
                }],
            })
        })
        .collect();
    let doc = json!({
        "@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#",
        "markups": markups,
    });
    let text = serde_json::to_string_pretty(&doc).expect("a JSON value always serialises");
    std::fs::write(path, text).map_err(|e| AnatomyError::io(path, e))
}
