//! The lumen as an angiogram-like projection: every vessel a light-grey tube with a darker
//! outline, composited multiplicatively so that vessels crossing in projection read darker
//! and the far vessel's outline shows through the near one, as contrast does on X-ray.
//!
//! Vessels that merely *continue* into each other must not darken at the seam. Each branch
//! is cut into pieces of about [`LumenStyle::piece_mm`], and at a pixel two pieces are one
//! body of contrast, united (minimum signed distance) before shading, when
//! - their depth intervals on the pixel's ray overlap (each piece knows the depth of its
//!   nearest centerline point and how far its tube extends along the ray there: radius /
//!   sin of the angle to the view direction, capped by the segment), or
//! - they meet there, i.e. they are consecutive pieces of a branch or a child and its host
//!   at a joint, and the pixel lies within 2.5 radii of the seam's projection (this covers
//!   seams where a vessel runs almost along the view and depths change fast).
//!
//! Pieces apart in depth (left and right ICAs in the lateral view, the two limbs of a
//! carotid siphon in AP) multiply, like stacked contrast.
//!
//! Why a distance field here and not tiny-skia paths like the rest of the pictures: the
//! union rule needs, at every pixel, each piece's signed distance (for the anti-aliased
//! edge and the outline ring) *and* the depth of its nearest centerline point, which a
//! coverage rasteriser does not give. The field is evaluated per piece over its own pixel
//! window ([`PieceField`]); the result is written with [`Canvas::attenuate`].

use serde::{Deserialize, Serialize};

use draw::{Canvas, Rect, Rgb};

use super::panel::Panel;
use crate::tree::{BranchEnd, VesselTree};

/// How the lumen is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LumenStyle {
    /// Transmittance of one vessel layer: the background is multiplied by this colour where
    /// a vessel covers it (default grey 0.80, i.e. light grey on white).
    pub fill: Rgb,
    /// Transmittance of the outline ring (default grey 0.40).
    pub outline: Rgb,
    /// Outline ring width, px, inside the lumen boundary (default 1.5).
    pub outline_px: f64,
    /// Length of the pieces a branch is cut into for overlap shading, mm (default 10;
    /// never shorter than four radii).
    pub piece_mm: f64,
}

impl Default for LumenStyle {
    fn default() -> Self {
        LumenStyle {
            fill: Rgb::grey(0.80),
            outline: Rgb::grey(0.40),
            outline_px: 1.5,
            piece_mm: 10.0,
        }
    }
}

/// Draw the projected lumen of `tree` into `panel` (clipped to the canvas clip ∩ panel).
pub fn draw_lumen(canvas: &mut Canvas, panel: &Panel, tree: &VesselTree, style: &LumenStyle) {
    let s = panel.px_per_mm;
    let piece_mm = if style.piece_mm.is_finite() && style.piece_mm > 0.0 {
        style.piece_mm
    } else {
        LumenStyle::default().piece_mm
    };
    let view = panel.projection.view_dir();

    // 1. Per piece, over its own pixel window: (pixel, piece, signed distance px,
    //    depth mm, depth half-extent mm) of the nearest segment.
    let width = canvas.width() as i64;
    let clip = canvas.clip().intersection(&panel.rect);
    let mut entries: Vec<(u32, u32, f32, f32, f32)> = Vec::new();
    let mut piece_id = 0u32;
    // Piece of each segment, per branch; seam zones (centre px, radius px, the two pieces).
    let mut seg_piece: Vec<Vec<u32>> = Vec::with_capacity(tree.branches.len());
    let mut seams: Vec<([f64; 2], f64, [u32; 2])> = Vec::new();
    for b in &tree.branches {
        let n = b.points_mm.len().min(b.radii_mm.len());
        let mut map = vec![0u32; n.saturating_sub(1)];
        if n < 2 {
            seg_piece.push(map);
            continue;
        }
        let arc = b.arc_lengths_mm();
        let mut lo = 0;
        while lo < n - 1 {
            let mut hi = lo + 1;
            let mut rmax = b.radii_mm[lo].max(b.radii_mm[hi]);
            while hi < n - 1 && arc[hi] - arc[lo] < piece_mm.max(4.0 * rmax) {
                hi += 1;
                rmax = rmax.max(b.radii_mm[hi]);
            }
            // Do not leave a stub shorter than half a piece at the end.
            if hi < n - 1 && arc[n - 1] - arc[hi] < 0.5 * piece_mm.max(4.0 * rmax) {
                hi = n - 1;
            }
            for m in &mut map[lo..hi] {
                *m = piece_id;
            }
            if lo > 0 {
                let zone = 2.5 * b.radii_mm[lo] * s + 2.0;
                seams.push((panel.to_px(b.points_mm[lo]), zone, [piece_id - 1, piece_id]));
            }
            let pts: Vec<[f64; 2]> = (lo..=hi).map(|i| panel.to_px(b.points_mm[i])).collect();
            let mut bb = Rect::from_xywh(pts[0][0], pts[0][1], 0.0, 0.0);
            for p in &pts {
                bb.x0 = bb.x0.min(p[0]);
                bb.y0 = bb.y0.min(p[1]);
                bb.x1 = bb.x1.max(p[0]);
                bb.y1 = bb.y1.max(p[1]);
            }
            if let Some(mut layer) = PieceField::new(bb.inflate(rmax * s + 1.0), clip) {
                for i in lo..hi {
                    let (p0, p1) = (b.points_mm[i], b.points_mm[i + 1]);
                    let (r0, r1) = (b.radii_mm[i], b.radii_mm[i + 1]);
                    let seg = p1 - p0;
                    let len = seg.length();
                    let cos = if len > 0.0 {
                        (seg.dot(view) / len).abs()
                    } else {
                        1.0
                    };
                    let sin = (1.0 - cos * cos).max(0.0).sqrt();
                    let half = |r: f64| (r / sin.max(0.05)).min(0.5 * len * cos + r) as f32;
                    let d0 = panel.projection.depth_mm(p0) as f32;
                    let d1 = panel.projection.depth_mm(p1) as f32;
                    layer.capsule(
                        pts[i - lo],
                        pts[i + 1 - lo],
                        [r0 * s, r1 * s],
                        [[d0, half(r0)], [d1, half(r1)]],
                    );
                }
                for y in 0..layer.h {
                    for x in 0..layer.w {
                        let k = (y * layer.w + x) as usize;
                        let sd = layer.sdf[k];
                        if sd < 0.5 {
                            let gx = (layer.x0 + x) as i64;
                            let gy = (layer.y0 + y) as i64;
                            let [z, h] = layer.aux[k];
                            entries.push(((gy * width + gx) as u32, piece_id, sd, z, h));
                        }
                    }
                }
            }
            piece_id += 1;
            lo = hi;
        }
        seg_piece.push(map);
    }
    // Joints: the child's end piece meets the host's piece(s) at the host point.
    for j in &tree.joints {
        let (Some(host), Some(child)) = (tree.branches.get(j.host), tree.branches.get(j.branch))
        else {
            continue;
        };
        let (hp, cp) = (&seg_piece[j.host], &seg_piece[j.branch]);
        if j.host_point >= host.len() || hp.is_empty() || cp.is_empty() {
            continue;
        }
        let (child_piece, child_r) = match j.end {
            BranchEnd::Start => (cp[0], child.radii_mm[0]),
            BranchEnd::End => (cp[cp.len() - 1], child.radii_mm[child.len() - 1]),
        };
        let zone = 2.5 * host.radii_mm[j.host_point].max(child_r) * s + 2.0;
        let at = panel.to_px(host.points_mm[j.host_point]);
        for seg in [j.host_point.checked_sub(1), Some(j.host_point)] {
            if let Some(&host_piece) = seg.and_then(|k| hp.get(k)) {
                seams.push((at, zone, [host_piece, child_piece]));
            }
        }
    }
    let mut piece_seams: Vec<Vec<u32>> = vec![Vec::new(); piece_id as usize];
    for (k, (_, _, pair)) in seams.iter().enumerate() {
        piece_seams[pair[0] as usize].push(k as u32);
    }
    entries.sort_unstable_by_key(|e| (e.0, e.1));

    // 2. Per pixel: unite pieces whose depth intervals overlap, then attenuate once per
    //    remaining layer (fill, plus the outline ring just inside the boundary).
    let w = style.outline_px.max(0.0) as f32;
    let mut parent: Vec<usize> = Vec::new();
    let mut comp_sdf: Vec<f32> = Vec::new();
    let mut start = 0;
    while start < entries.len() {
        let pix = entries[start].0;
        let mut end = start + 1;
        while end < entries.len() && entries[end].0 == pix {
            end += 1;
        }
        let group = &entries[start..end];
        let (x, y) = ((pix as i64 % width) as i32, (pix as i64 / width) as i32);
        parent.clear();
        parent.extend(0..group.len());
        let p = [x as f64 + 0.5, y as f64 + 0.5];
        let meet = |pa: u32, pb: u32| {
            let seam = |lo: u32, hi: u32| {
                piece_seams[lo as usize].iter().any(|&k| {
                    let (c, zone, pair) = &seams[k as usize];
                    pair[1] == hi && (p[0] - c[0]).hypot(p[1] - c[1]) <= *zone
                })
            };
            seam(pa, pb) || seam(pb, pa)
        };
        for a in 0..group.len() {
            for b in a + 1..group.len() {
                let (ea, eb) = (&group[a], &group[b]);
                if (ea.3 - eb.3).abs() <= ea.4 + eb.4 || meet(ea.1, eb.1) {
                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                    if ra != rb {
                        parent[rb] = ra;
                    }
                }
            }
        }
        comp_sdf.clear();
        comp_sdf.resize(group.len(), f32::INFINITY);
        for (i, e) in group.iter().enumerate() {
            let r = find(&mut parent, i);
            comp_sdf[r] = comp_sdf[r].min(e.2);
        }
        for &sd in comp_sdf.iter().filter(|v| v.is_finite()) {
            let fill = (0.5 - sd).clamp(0.0, 1.0);
            let ring = fill - (0.5 - (sd + w)).clamp(0.0, 1.0);
            canvas.attenuate(x, y, style.fill, fill);
            if ring > 0.0 {
                canvas.attenuate(x, y, style.outline, ring);
            }
        }
        start = end;
    }
}

/// A piece's signed distance (px) over a pixel window: the minimum over its tapered
/// capsules, with the depth and depth half-extent (mm) of the nearest one at each pixel.
struct PieceField {
    x0: i32,
    y0: i32,
    w: i32,
    h: i32,
    sdf: Vec<f32>,
    /// Depth and depth half-extent of the nearest capsule, mm, interpolated along it.
    aux: Vec<[f32; 2]>,
}

impl PieceField {
    /// A field covering `bounds` (px) clipped to `clip`; `None` when nothing is visible.
    fn new(bounds: Rect, clip: Rect) -> Option<PieceField> {
        let r = bounds.inflate(1.0).intersection(&clip);
        let x0 = r.x0.floor() as i32;
        let y0 = r.y0.floor() as i32;
        let x1 = r.x1.ceil() as i32;
        let y1 = r.y1.ceil() as i32;
        if x1 <= x0 || y1 <= y0 || !r.x0.is_finite() || !r.y0.is_finite() {
            return None;
        }
        let (w, h) = (x1 - x0, y1 - y0);
        let n = (w as usize) * (h as usize);
        Some(PieceField {
            x0,
            y0,
            w,
            h,
            sdf: vec![f32::INFINITY; n],
            aux: vec![[0.0; 2]; n],
        })
    }

    /// A tapered capsule from `a` to `b` (px) with radius (px) and aux values given at
    /// both ends and interpolated between them; evaluated at pixel centres within 1 px.
    fn capsule(&mut self, a: [f64; 2], b: [f64; 2], [ra, rb]: [f64; 2], [va, vb]: [[f32; 2]; 2]) {
        let rmax = ra.max(rb);
        let lo = [a[0].min(b[0]) - rmax, a[1].min(b[1]) - rmax];
        let hi = [a[0].max(b[0]) + rmax, a[1].max(b[1]) + rmax];
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        let xa = ((lo[0] - 1.0).floor() as i32).max(self.x0);
        let ya = ((lo[1] - 1.0).floor() as i32).max(self.y0);
        let xb = ((hi[0] + 1.0).ceil() as i32).min(self.x0 + self.w);
        let yb = ((hi[1] + 1.0).ceil() as i32).min(self.y0 + self.h);
        for y in ya..yb {
            let py = y as f64 + 0.5;
            let row = ((y - self.y0) * self.w) as usize;
            for x in xa..xb {
                let ap = [x as f64 + 0.5 - a[0], py - a[1]];
                let t = if len2 > 1e-18 {
                    ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1]);
                let sd = (d - (ra + t * (rb - ra))) as f32;
                let i = row + (x - self.x0) as usize;
                if sd < 1.0 && sd < self.sdf[i] {
                    let tf = t as f32;
                    self.sdf[i] = sd;
                    self.aux[i] = [va[0] + (vb[0] - va[0]) * tf, va[1] + (vb[1] - va[1]) * tf];
                }
            }
        }
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}
