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

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use glam::DVec3;

use super::{check_curve, stem, Curve};
use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;

/// Point-data arrays accepted as the lumen radius, in order of preference.
const RADIUS_ARRAYS: [&str; 2] = ["MaximumInscribedSphereRadius", "Radius"];

/// One `<DataArray>` as found in the XML, not yet decoded.
#[derive(Clone, Debug)]
struct ArrayRef {
    /// Enclosing section: "Points", "PointData", "CellData", "Lines", "Polys", ...
    section: String,
    attrs: HashMap<String, String>,
    /// Inline text content (ASCII numbers or base64).
    text: String,
}

impl ArrayRef {
    fn name(&self) -> &str {
        self.attrs.get("Name").map(String::as_str).unwrap_or("")
    }
    fn describe(&self) -> String {
        format!("{} DataArray '{}'", self.section, self.name())
    }
}

#[derive(Clone, Debug, Default)]
struct PieceRef {
    arrays: Vec<ArrayRef>,
}

struct VtpFile {
    little_endian: bool,
    header_u64: bool,
    zlib: bool,
    pieces: Vec<PieceRef>,
    /// Appended data after the '_' marker, and whether it is base64.
    appended: Option<(Vec<u8>, bool)>,
}

fn err(path: &Path, loc: impl Into<String>, msg: impl Into<String>) -> AnatomyError {
    AnatomyError::format(path, loc, msg)
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Parse `name="v" name2='w'` attributes.
fn parse_attrs(s: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let b = s.as_bytes();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let ns = i;
        while i < b.len() && b[i] != b'=' && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        let name = &s[ns..i];
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= b.len() || b[i] != b'=' {
            break;
        }
        i += 1;
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= b.len() || (b[i] != b'"' && b[i] != b'\'') {
            break;
        }
        let q = b[i];
        i += 1;
        let vs = i;
        while i < b.len() && b[i] != q {
            i += 1;
        }
        out.insert(name.to_string(), unescape(&s[vs..i.min(b.len())]));
        i += 1;
    }
    out
}

fn parse_file(path: &Path, bytes: &[u8]) -> Result<VtpFile> {
    // Raw appended data may hold any bytes: split it off before treating the rest as text.
    let marker = b"<AppendedData";
    let head_end = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap_or(bytes.len());
    let head = std::str::from_utf8(&bytes[..head_end])
        .map_err(|e| err(path, "XML", format!("not UTF-8 text: {e}")))?;
    let mut file = VtpFile {
        little_endian: true,
        header_u64: false,
        zlib: false,
        pieces: Vec::new(),
        appended: None,
    };
    let mut saw_vtkfile = false;
    let mut stack: Vec<String> = Vec::new();
    let mut pos = 0;
    let mut open_array: Option<ArrayRef> = None;
    while let Some(lt) = head[pos..].find('<') {
        let start = pos + lt;
        // Only text directly inside the DataArray (not in nested <InformationKey>s).
        if let Some(a) = open_array.as_mut() {
            if stack.last().map(String::as_str) == Some("DataArray") {
                a.text.push_str(&head[pos..start]);
            }
        }
        let rest = &head[start..];
        if rest.starts_with("<?") {
            pos = start
                + rest
                    .find("?>")
                    .ok_or_else(|| err(path, "XML", "unterminated <?"))?
                + 2;
            continue;
        }
        if rest.starts_with("<!--") {
            pos = start
                + rest
                    .find("-->")
                    .ok_or_else(|| err(path, "XML", "unterminated comment"))?
                + 3;
            continue;
        }
        let gt = rest
            .find('>')
            .ok_or_else(|| err(path, "XML", "a tag is not closed (truncated file?)"))?;
        let tag = &rest[1..gt];
        pos = start + gt + 1;
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim();
            match stack.pop() {
                Some(open) if open == name => {}
                other => {
                    return Err(err(
                        path,
                        "XML",
                        format!(
                            "</{name}> closes {}",
                            other.map_or("nothing".into(), |o| format!("<{o}>"))
                        ),
                    ))
                }
            }
            if name == "DataArray" {
                if let Some(a) = open_array.take() {
                    push_array(&mut file, a);
                }
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let (name, attr_text) = match tag.find(|c: char| c.is_ascii_whitespace()) {
            Some(i) => (&tag[..i], &tag[i..]),
            None => (tag, ""),
        };
        let attrs = parse_attrs(attr_text);
        match name {
            "VTKFile" => {
                saw_vtkfile = true;
                if let Some(t) = attrs.get("type") {
                    if t != "PolyData" {
                        return Err(err(path, "VTKFile", format!("type '{t}' is not PolyData")));
                    }
                }
                file.little_endian =
                    attrs.get("byte_order").map(String::as_str) != Some("BigEndian");
                file.header_u64 = attrs.get("header_type").map(String::as_str) == Some("UInt64");
                match attrs.get("compressor").map(String::as_str) {
                    None | Some("") => {}
                    Some("vtkZLibDataCompressor") => file.zlib = true,
                    Some(other) => {
                        return Err(err(
                            path,
                            "VTKFile compressor",
                            format!("'{other}' is not supported (only vtkZLibDataCompressor)"),
                        ))
                    }
                }
            }
            "Piece" => file.pieces.push(PieceRef::default()),
            "DataArray" => {
                let section = stack
                    .iter()
                    .rev()
                    .find(|s| s.as_str() != "DataArray")
                    .cloned()
                    .unwrap_or_default();
                let a = ArrayRef {
                    section,
                    attrs,
                    text: String::new(),
                };
                if self_closing {
                    push_array(&mut file, a);
                } else {
                    open_array = Some(a);
                }
            }
            _ => {}
        }
        if !self_closing {
            stack.push(name.to_string());
        }
    }
    if !saw_vtkfile {
        return Err(err(path, "XML", "no <VTKFile> element: not a VTK XML file"));
    }
    if open_array.is_some() {
        return Err(err(
            path,
            "XML",
            "a <DataArray> is not closed (truncated file?)",
        ));
    }
    if head_end < bytes.len() {
        let rest = &bytes[head_end..];
        let gt = rest
            .iter()
            .position(|&b| b == b'>')
            .ok_or_else(|| err(path, "AppendedData", "tag not closed"))?;
        let attrs = parse_attrs(std::str::from_utf8(&rest[marker.len()..gt]).unwrap_or(""));
        let base64 = attrs.get("encoding").map(String::as_str) != Some("raw");
        let body = &rest[gt + 1..];
        let us = body
            .iter()
            .position(|&b| b == b'_')
            .ok_or_else(|| err(path, "AppendedData", "no '_' marker before the data"))?;
        let mut data = body[us + 1..].to_vec();
        if base64 {
            // Text: cut at the closing tag.
            if let Some(end) = data.iter().position(|&b| b == b'<') {
                data.truncate(end);
            }
        }
        file.appended = Some((data, base64));
    }
    Ok(file)
}

fn push_array(file: &mut VtpFile, a: ArrayRef) {
    if file.pieces.is_empty() {
        file.pieces.push(PieceRef::default());
    }
    file.pieces
        .last_mut()
        .expect("a piece was just ensured")
        .arrays
        .push(a);
}

/// Decode base64 quad by quad, so that separately padded streams concatenated (VTK writes
/// the compression header and the data that way) decode as one. Whitespace is skipped.
fn base64_decode(text: &[u8]) -> std::result::Result<Vec<u8>, String> {
    fn val(c: u8) -> Option<u8> {
        match c {
            b'A'..=b'Z' => Some(c - b'A'),
            b'a'..=b'z' => Some(c - b'a' + 26),
            b'0'..=b'9' => Some(c - b'0' + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut quad = [0u8; 4];
    let mut n = 0;
    for &c in text {
        if c.is_ascii_whitespace() {
            continue;
        }
        quad[n] = c;
        n += 1;
        if n == 4 {
            n = 0;
            let pad = quad.iter().filter(|&&c| c == b'=').count();
            let mut v = [0u8; 4];
            for k in 0..4 - pad {
                v[k] =
                    val(quad[k]).ok_or_else(|| format!("'{}' is not base64", quad[k] as char))?;
            }
            let bits = (v[0] as u32) << 18 | (v[1] as u32) << 12 | (v[2] as u32) << 6 | v[3] as u32;
            let bytes = [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8];
            out.extend_from_slice(&bytes[..3 - pad.min(2)]);
        }
    }
    if n != 0 {
        return Err("base64 data ends mid-quad (truncated)".into());
    }
    Ok(out)
}

/// Element type name → (size in bytes, is float, is signed).
fn elem_type(t: &str) -> Option<(usize, bool, bool)> {
    Some(match t {
        "Int8" | "Char" => (1, false, true),
        "UInt8" | "UChar" => (1, false, false),
        "Int16" | "Short" => (2, false, true),
        "UInt16" | "UShort" => (2, false, false),
        "Int32" | "Int" => (4, false, true),
        "UInt32" | "UInt" => (4, false, false),
        "Int64" | "Long" | "IdType" => (8, false, true),
        "UInt64" | "ULong" => (8, false, false),
        "Float32" | "Float" => (4, true, true),
        "Float64" | "Double" => (8, true, true),
        _ => return None,
    })
}

fn read_uint(b: &[u8], le: bool) -> u64 {
    let mut v = 0u64;
    if le {
        for (i, &x) in b.iter().enumerate() {
            v |= (x as u64) << (8 * i);
        }
    } else {
        for &x in b {
            v = (v << 8) | x as u64;
        }
    }
    v
}

fn to_values(raw: &[u8], t: (usize, bool, bool), le: bool) -> Vec<f64> {
    raw.chunks_exact(t.0)
        .map(|c| {
            let u = read_uint(c, le);
            match t {
                (4, true, _) => f32::from_bits(u as u32) as f64,
                (8, true, _) => f64::from_bits(u),
                (n, false, true) => {
                    let shift = 64 - 8 * n as u32;
                    (((u << shift) as i64) >> shift) as f64
                }
                (_, false, false) => u as f64,
                _ => f64::NAN,
            }
        })
        .collect()
}

impl VtpFile {
    /// Decode an array's values as f64.
    fn values(&self, path: &Path, a: &ArrayRef) -> Result<Vec<f64>> {
        let loc = a.describe();
        let tname = a.attrs.get("type").map(String::as_str).unwrap_or("");
        let t = elem_type(tname)
            .ok_or_else(|| err(path, &loc, format!("unsupported type '{tname}'")))?;
        let format = a.attrs.get("format").map(String::as_str).unwrap_or("ascii");
        match format {
            "ascii" => a
                .text
                .split_ascii_whitespace()
                .enumerate()
                .map(|(i, w)| {
                    w.parse::<f64>().map_err(|_| {
                        err(
                            path,
                            format!("{loc} value {i}"),
                            format!("'{w}' is not a number"),
                        )
                    })
                })
                .collect(),
            "binary" => {
                let bytes = base64_decode(a.text.as_bytes()).map_err(|m| err(path, &loc, m))?;
                let raw = self.unpack(path, &loc, &bytes)?;
                Ok(to_values(&raw, t, self.little_endian))
            }
            "appended" => {
                let (data, b64) = self.appended.as_ref().ok_or_else(|| {
                    err(
                        path,
                        &loc,
                        "format=\"appended\" but the file has no <AppendedData>",
                    )
                })?;
                let offset: usize = a
                    .attrs
                    .get("offset")
                    .and_then(|o| o.trim().parse().ok())
                    .ok_or_else(|| err(path, &loc, "appended array without a valid offset"))?;
                if offset > data.len() {
                    return Err(err(
                        path,
                        &loc,
                        format!("offset {offset} beyond the appended data"),
                    ));
                }
                let bytes = if *b64 {
                    // Decode up to the next array's offset (or the end).
                    let next = self
                        .pieces
                        .iter()
                        .flat_map(|p| &p.arrays)
                        .filter_map(|x| {
                            x.attrs
                                .get("offset")
                                .and_then(|o| o.trim().parse::<usize>().ok())
                        })
                        .filter(|&o| o > offset)
                        .min()
                        .unwrap_or(data.len())
                        .min(data.len());
                    base64_decode(&data[offset..next]).map_err(|m| err(path, &loc, m))?
                } else {
                    data[offset..].to_vec()
                };
                let raw = self.unpack(path, &loc, &bytes)?;
                Ok(to_values(&raw, t, self.little_endian))
            }
            other => Err(err(path, &loc, format!("unsupported format '{other}'"))),
        }
    }

    /// Strip VTK's binary header (and decompress), returning the array's bytes.
    fn unpack(&self, path: &Path, loc: &str, bytes: &[u8]) -> Result<Vec<u8>> {
        let hs = if self.header_u64 { 8 } else { 4 };
        let word = |i: usize| -> Result<usize> {
            bytes
                .get(i * hs..(i + 1) * hs)
                .map(|b| read_uint(b, self.little_endian) as usize)
                .ok_or_else(|| err(path, loc, "binary header truncated"))
        };
        if !self.zlib {
            let n = word(0)?;
            return hs
                .checked_add(n)
                .and_then(|end| bytes.get(hs..end))
                .map(<[u8]>::to_vec)
                .ok_or_else(|| err(path, loc, format!("declares {n} bytes but fewer follow")));
        }
        let blocks = word(0)?;
        let block_size = word(1)?;
        let last_size = word(2)?;
        if blocks > bytes.len() {
            return Err(err(path, loc, "compression header is corrupt"));
        }
        let mut at = hs * (3 + blocks);
        // The header's sizes are not trusted for allocation: zlib inflates by at most ≈ 1 032×
        // (RFC 1950/1951), so the output is bounded by the compressed bytes that are present,
        // and each block is inflated only up to the size its header declares (+1 to detect
        // more), so a file declaring 10⁹ bytes cannot make the reader allocate them
        // (fuzz_readers: vtp).
        let present_bound = bytes.len().saturating_mul(1032);
        let mut out = Vec::with_capacity(blocks.saturating_mul(block_size).min(present_bound));
        for b in 0..blocks {
            let csize = word(3 + b)?;
            let chunk = at
                .checked_add(csize)
                .and_then(|end| bytes.get(at..end))
                .ok_or_else(|| err(path, loc, format!("compressed block {b} truncated")))?;
            let want = if b + 1 == blocks && last_size != 0 {
                last_size
            } else {
                block_size
            };
            if want > present_bound {
                return Err(err(
                    path,
                    loc,
                    format!("compressed block {b} declares {want} bytes, more than the file can hold"),
                ));
            }
            let mut dec = Vec::new();
            flate2::read::ZlibDecoder::new(chunk)
                .take(want as u64 + 1)
                .read_to_end(&mut dec)
                .map_err(|e| err(path, loc, format!("compressed block {b}: {e}")))?;
            if dec.len() != want {
                return Err(err(
                    path,
                    loc,
                    format!(
                        "compressed block {b} inflates to {} bytes, header says {want}",
                        dec.len()
                    ),
                ));
            }
            out.extend_from_slice(&dec);
            at += csize;
        }
        Ok(out)
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_decodes_concatenated_padded_streams() {
        // "Ma" → "TWE=", "n" → "bg==": concatenated they must give "Man".
        assert_eq!(base64_decode(b"TWE=bg==").unwrap(), b"Man");
        assert_eq!(base64_decode(b"TWFu\n TWFu").unwrap(), b"ManMan");
        assert!(base64_decode(b"TWF").is_err());
        assert!(base64_decode(b"T*Fu").is_err());
    }

    #[test]
    fn signed_integers_sign_extend() {
        let raw = (-3i32).to_le_bytes();
        assert_eq!(to_values(&raw, (4, false, true), true), vec![-3.0]);
        let raw = (-3i64).to_be_bytes();
        assert_eq!(to_values(&raw, (8, false, true), false), vec![-3.0]);
    }
}
