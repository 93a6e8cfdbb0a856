//! Structure-aware mutation: valid files changed field by field, plus byte-level damage and
//! random bytes.
//!
//! "Field" is found lexically, so one mutator serves JSON, TOML, XML (VTP), CSV and OBJ: a
//! number token, a double-quoted string, or a line. Binary formats (binary STL, raw VTP
//! blocks) get machine words overwritten with huge counts, NaN and inf.

use rand::{Rng, RngExt};

/// One generated input and how it was made (for the report's counts).
#[derive(Clone, Debug)]
pub struct Mutant {
    /// The bytes to feed the reader.
    pub bytes: Vec<u8>,
    /// The mutation operators applied, in order.
    pub ops: Vec<&'static str>,
}

/// Replacements for a number: extremes, non-finite spellings, wrong types.
const NUMBER_SUBSTITUTES: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e309",
    "-1e309",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0",
    "-1",
    "0.0",
    "2147483647",
    "-2147483648",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999999",
    "1000000000",
    "\"x\"",
    "null",
    "true",
    "[]",
    "{}",
    "",
];

/// Replacements for a string's contents.
const STRING_SUBSTITUTES: &[&str] = &[
    "",
    "x",
    "..",
    "/etc/passwd",
    "vasc99",
    "R9",
    "\\u0000",
    "\u{FFFD}\u{1F600}",
    "left",
    "right",
    "both",
    "ICA",
    "MCA",
    "binary",
    "ascii",
    "appended",
    "vtkZLibDataCompressor",
    "UInt64",
    "Float32",
    "Int8",
];

/// A number token's byte range: an optional sign, digits, optional fraction and exponent.
fn number_tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            || ((b[i] == b'-' || b[i] == b'+' || b[i] == b'.')
                && b.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        let after_word = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        if starts && !after_word {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || b[i] == b'.'
                    || b[i] == b'e'
                    || b[i] == b'E'
                    || ((b[i] == b'-' || b[i] == b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// The contents of each double-quoted string (without the quotes).
fn string_tokens(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'"' {
            let s = i + 1;
            let mut j = s;
            while j < b.len() && b[j] != b'"' && b[j] != b'\n' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            if j < b.len() && b[j] == b'"' {
                out.push((s, j));
            }
            i = j + 1;
        } else {
            i += 1;
        }
    }
    out
}

fn line_ranges(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((s, i + 1));
            s = i + 1;
        }
    }
    if s < b.len() {
        out.push((s, b.len()));
    }
    out
}

fn replace(b: &mut Vec<u8>, (s, e): (usize, usize), with: &[u8]) {
    b.splice(s..e, with.iter().copied());
}

fn pick<R: Rng>(rng: &mut R, ranges: &[(usize, usize)]) -> Option<(usize, usize)> {
    if ranges.is_empty() {
        None
    } else {
        Some(ranges[rng.random_range(0..ranges.len())])
    }
}

/// Applies one operator to `b` in place; returns its name, or `None` when it did not apply
/// (e.g. no number token in a binary file).
fn apply<R: Rng>(rng: &mut R, b: &mut Vec<u8>, other: &[u8]) -> Option<&'static str> {
    let op = rng.random_range(0..14u32);
    match op {
        0..=2 => {
            let t = pick(rng, &number_tokens(b))?;
            let w = NUMBER_SUBSTITUTES[rng.random_range(0..NUMBER_SUBSTITUTES.len())];
            replace(b, t, w.as_bytes());
            Some("number")
        }
        3 => {
            let t = pick(rng, &string_tokens(b))?;
            let w = STRING_SUBSTITUTES[rng.random_range(0..STRING_SUBSTITUTES.len())];
            replace(b, t, w.as_bytes());
            Some("string")
        }
        4 => {
            let l = pick(rng, &line_ranges(b))?;
            replace(b, l, b"");
            Some("drop-line")
        }
        5 => {
            let l = pick(rng, &line_ranges(b))?;
            let copy = b[l.0..l.1].to_vec();
            let times = if rng.random_bool(0.8) {
                1
            } else {
                rng.random_range(2..200)
            };
            for _ in 0..times {
                b.splice(l.1..l.1, copy.iter().copied());
            }
            Some("repeat-line")
        }
        6 => {
            let lines = line_ranges(b);
            let (x, y) = (pick(rng, &lines)?, pick(rng, &lines)?);
            let (x, y) = if x.0 <= y.0 { (x, y) } else { (y, x) };
            if x == y || x.1 > y.0 {
                return None;
            }
            let (lx, ly) = (b[x.0..x.1].to_vec(), b[y.0..y.1].to_vec());
            replace(b, y, &lx);
            replace(b, x, &ly);
            Some("swap-lines")
        }
        7 => {
            if b.is_empty() {
                return None;
            }
            let n = rng.random_range(0..b.len());
            b.truncate(n);
            Some("truncate")
        }
        8 => {
            if b.is_empty() {
                return None;
            }
            for _ in 0..rng.random_range(1..8) {
                let i = rng.random_range(0..b.len());
                b[i] ^= 1 << rng.random_range(0..8);
            }
            Some("bit-flip")
        }
        9 => {
            // A machine word set to a huge count, NaN or inf (binary headers and blocks).
            if b.len() <= 8 {
                return None;
            }
            let i = rng.random_range(0..b.len() - 8) & !3;
            let words: [&[u8]; 7] = [
                &u32::MAX.to_le_bytes(),
                &0x7fff_ffffu32.to_le_bytes(),
                &f32::NAN.to_le_bytes(),
                &f32::INFINITY.to_le_bytes(),
                &u64::MAX.to_le_bytes(),
                &f64::NAN.to_le_bytes(),
                &(1u64 << 40).to_le_bytes(),
            ];
            let w = words[rng.random_range(0..words.len())];
            b[i..i + w.len()].copy_from_slice(w);
            Some("word")
        }
        10 => {
            let depth = rng.random_range(100..20_000);
            let (open, close): (&[u8], &[u8]) = match rng.random_range(0..3) {
                0 => (b"[", b"]"),
                1 => (b"{\"a\":", b"}"),
                _ => (b"<a>", b"</a>"),
            };
            let at = rng.random_range(0..=b.len());
            let mut nest = Vec::with_capacity(depth * (open.len() + close.len()));
            for _ in 0..depth {
                nest.extend_from_slice(open);
            }
            if rng.random_bool(0.5) {
                for _ in 0..depth {
                    nest.extend_from_slice(close);
                }
            }
            b.splice(at..at, nest);
            Some("nesting")
        }
        11 => {
            if b.is_empty() || other.is_empty() {
                return None;
            }
            let cut = rng.random_range(0..b.len());
            let from = rng.random_range(0..other.len());
            b.truncate(cut);
            b.extend_from_slice(&other[from..]);
            Some("splice")
        }
        12 => {
            let at = rng.random_range(0..=b.len());
            let n = rng.random_range(1..64);
            let junk: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            b.splice(at..at, junk);
            Some("insert-bytes")
        }
        _ => {
            if b.is_empty() {
                return None;
            }
            let s = rng.random_range(0..b.len());
            let e = (s + rng.random_range(1..256)).min(b.len());
            b.drain(s..e);
            Some("delete-range")
        }
    }
}

/// A mutant of one of `seeds` (1–3 operators), or random bytes in 1 case of 16.
pub fn mutant<R: Rng>(rng: &mut R, seeds: &[Vec<u8>]) -> Mutant {
    if seeds.is_empty() || rng.random_range(0..16) == 0 {
        let n = rng.random_range(0..4096);
        return Mutant {
            bytes: (0..n).map(|_| rng.random()).collect(),
            ops: vec!["random-bytes"],
        };
    }
    let seed = &seeds[rng.random_range(0..seeds.len())];
    let other = &seeds[rng.random_range(0..seeds.len())];
    let mut bytes = seed.clone();
    let mut ops = Vec::new();
    for _ in 0..rng.random_range(1..=3) {
        for _attempt in 0..4 {
            if let Some(op) = apply(rng, &mut bytes, other) {
                ops.push(op);
                break;
            }
        }
    }
    Mutant { bytes, ops }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn tokens_are_found_lexically() {
        let t = br#"{"a_1": -1.5e3, "b": "x y", "c": [2, 3]}"#;
        let nums: Vec<&[u8]> = number_tokens(t).iter().map(|&(s, e)| &t[s..e]).collect();
        assert_eq!(nums, vec![&b"-1.5e3"[..], b"2", b"3"]);
        let strs: Vec<&[u8]> = string_tokens(t).iter().map(|&(s, e)| &t[s..e]).collect();
        assert_eq!(strs, vec![&b"a_1"[..], b"b", b"x y", b"c"]);
    }

    #[test]
    fn same_seed_same_mutants() {
        let seeds = vec![b"x = 1.0\ny = \"a\"\n".to_vec()];
        let a: Vec<Vec<u8>> = {
            let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            (0..50).map(|_| mutant(&mut r, &seeds).bytes).collect()
        };
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let b: Vec<Vec<u8>> = (0..50).map(|_| mutant(&mut r, &seeds).bytes).collect();
        assert_eq!(a, b);
        assert!(
            a.iter().any(|m| m != &seeds[0]),
            "the mutator changed nothing"
        );
    }
}
