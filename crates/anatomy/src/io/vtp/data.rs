//! Decoding a `<DataArray>`'s values: ASCII numbers, inline base64, appended data (base64
//! or raw), with UInt32/UInt64 headers, either byte order, optionally zlib-compressed.

use std::io::Read;
use std::path::Path;

use super::xml::{err, ArrayRef, VtpFile};
use crate::error::Result;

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
    pub(super) fn values(&self, path: &Path, a: &ArrayRef) -> Result<Vec<f64>> {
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
                    format!(
                        "compressed block {b} declares {want} bytes, more than the file can hold"
                    ),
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
