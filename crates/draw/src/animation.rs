//! Animated GIF output with one fixed palette.

use std::path::Path;
use std::sync::OnceLock;

use crate::canvas::Canvas;
use crate::error::{DrawError, Result};

/// Write `frames` as a looping animated GIF, each shown for `frame_delay_ms` (stored in
/// GIF's 10 ms units). All frames must have the same size.
///
/// Colours map through one fixed 256-entry palette (64 greys and a 6×6×5 colour cube)
/// with a lookup table, so encoding costs little more than the compression: these
/// pictures are mostly grey, and per-frame palette training (NeuQuant) was ~10× slower.
pub fn save_gif(path: impl AsRef<Path>, frames: &[Canvas], frame_delay_ms: u32) -> Result<()> {
    let path = path.as_ref();
    let Some(first) = frames.first() else {
        return Err(DrawError::Param {
            name: "frames",
            message: "a GIF needs at least one frame".into(),
        });
    };
    if let Some(k) = frames
        .iter()
        .position(|f| f.width() != first.width() || f.height() != first.height())
    {
        return Err(DrawError::Param {
            name: "frames",
            message: format!(
                "frame {k} is {}×{} px but frame 0 is {}×{} px",
                frames[k].width(),
                frames[k].height(),
                first.width(),
                first.height()
            ),
        });
    }
    let (palette, lut) = gif_palette();
    let gif_err = |e: gif::EncodingError| match e {
        gif::EncodingError::Io(io) => DrawError::io(path, io),
        other => DrawError::io(path, std::io::Error::other(other.to_string())),
    };
    let file = std::fs::File::create(path).map_err(|e| DrawError::io(path, e))?;
    if first.width() > u16::MAX as u32 || first.height() > u16::MAX as u32 {
        return Err(DrawError::Param {
            name: "frames",
            message: "a GIF frame is at most 65535 px on a side".into(),
        });
    }
    let (w, h) = (first.width() as u16, first.height() as u16);
    let mut enc =
        gif::Encoder::new(std::io::BufWriter::new(file), w, h, palette).map_err(gif_err)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
    let delay_cs = ((frame_delay_ms as f64 / 10.0).round() as u64).min(u16::MAX as u64) as u16;
    for f in frames {
        let idx: Vec<u8> = f
            .pixmap
            .data()
            .chunks_exact(4)
            .map(|p| {
                let (r, g, b) = (p[0] as usize, p[1] as usize, p[2] as usize);
                lut[((r >> 3) << 11) | ((g >> 2) << 5) | (b >> 3)]
            })
            .collect();
        let mut frame = gif::Frame::from_indexed_pixels(w, h, idx, None);
        frame.delay = delay_cs;
        enc.write_frame(&frame).map_err(gif_err)?;
    }
    Ok(())
}

/// The fixed GIF palette (RGB triples) and a 5-6-5-bit colour → palette index table.
fn gif_palette() -> &'static (Vec<u8>, Vec<u8>) {
    static PALETTE: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    PALETTE.get_or_init(|| {
        let mut pal: Vec<[u8; 3]> = (0..64u32).map(|i| [(i * 255 / 63) as u8; 3]).collect();
        for r in 0..6u32 {
            for g in 0..6u32 {
                for b in 0..5u32 {
                    pal.push([(r * 51) as u8, (g * 51) as u8, (b * 255 / 4) as u8]);
                }
            }
        }
        pal.resize(256, [0; 3]);
        let mut lut = vec![0u8; 1 << 16];
        for (key, slot) in lut.iter_mut().enumerate() {
            // Bin representatives spread over 0–255, so black and white map exactly.
            let r = (((key >> 11) & 31) * 255 / 31) as i32;
            let g = (((key >> 5) & 63) * 255 / 63) as i32;
            let b = ((key & 31) * 255 / 31) as i32;
            let mut best = (i32::MAX, 0u8);
            for (i, c) in pal.iter().enumerate().take(244) {
                let (dr, dg, db) = (r - c[0] as i32, g - c[1] as i32, b - c[2] as i32);
                // Weights ≈ perceived brightness contribution.
                let d = 3 * dr * dr + 6 * dg * dg + db * db;
                if d < best.0 {
                    best = (d, i as u8);
                }
            }
            *slot = best.1;
        }
        (pal.concat(), lut)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palette_maps_black_white_and_greys_exactly() {
        let (pal, lut) = gif_palette();
        let idx = |r: usize, g: usize, b: usize| {
            lut[((r >> 3) << 11) | ((g >> 2) << 5) | (b >> 3)] as usize
        };
        for (v, want) in [(0usize, 0u8), (255, 255)] {
            let i = idx(v, v, v);
            assert_eq!(&pal[3 * i..3 * i + 3], &[want; 3]);
        }
        let i = idx(128, 128, 128);
        assert!(pal[3 * i].abs_diff(128) <= 4, "{}", pal[3 * i]);
    }
}
