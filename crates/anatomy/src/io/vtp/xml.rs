//! The XML layer of a `.vtp` file: the `<VTKFile>` header, its pieces and their
//! `<DataArray>` elements (not yet decoded), and any appended data block.

use std::collections::HashMap;
use std::path::Path;

use crate::error::AnatomyError;
use crate::error::Result;

/// One `<DataArray>` as found in the XML, not yet decoded.
#[derive(Clone, Debug)]
pub(super) struct ArrayRef {
    /// Enclosing section: "Points", "PointData", "CellData", "Lines", "Polys", ...
    pub(super) section: String,
    pub(super) attrs: HashMap<String, String>,
    /// Inline text content (ASCII numbers or base64).
    pub(super) text: String,
}

impl ArrayRef {
    pub(super) fn name(&self) -> &str {
        self.attrs.get("Name").map(String::as_str).unwrap_or("")
    }
    pub(super) fn describe(&self) -> String {
        format!("{} DataArray '{}'", self.section, self.name())
    }
}

#[derive(Clone, Debug, Default)]
pub(super) struct PieceRef {
    pub(super) arrays: Vec<ArrayRef>,
}

pub(super) struct VtpFile {
    pub(super) little_endian: bool,
    pub(super) header_u64: bool,
    pub(super) zlib: bool,
    pub(super) pieces: Vec<PieceRef>,
    /// Appended data after the '_' marker, and whether it is base64.
    pub(super) appended: Option<(Vec<u8>, bool)>,
}

pub(super) fn err(path: &Path, loc: impl Into<String>, msg: impl Into<String>) -> AnatomyError {
    AnatomyError::format(path, loc, msg)
}

pub(super) fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Parse `name="v" name2='w'` attributes.
pub(super) fn parse_attrs(s: &str) -> HashMap<String, String> {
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

pub(super) fn parse_file(path: &Path, bytes: &[u8]) -> Result<VtpFile> {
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

pub(super) fn push_array(file: &mut VtpFile, a: ArrayRef) {
    if file.pieces.is_empty() {
        file.pieces.push(PieceRef::default());
    }
    file.pieces
        .last_mut()
        .expect("a piece was just ensured")
        .arrays
        .push(a);
}
