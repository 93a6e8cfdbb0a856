//! The case picture: AP and lateral panels (or any list of C-arm views) of the lumen with
//! branch labels, insertion arrows, numbered targets, orientation letters and a scale bar,
//! so a person can check a case by eye. The panels share one scale.

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use draw::{draw_scale_bar, Anchor, Canvas, Rect, Rgb, TextStyle};

use super::lumen::{draw_lumen, LumenStyle};
use super::panel::{projected_bounds, Panel};
use super::projection::Projection;
use crate::case::{Case, Insertion, Target};
use crate::error::{AnatomyError, Result};
use crate::tree::{Artery, VesselTree};

/// Length of the insertion arrow, mm (along the insertion direction, before projection).
pub const INSERTION_ARROW_MM: f64 = 15.0;

/// Smallest panel width accepted by [`render_case`], px.
pub const MIN_PANEL_WIDTH_PX: u32 = 200;

/// What [`render_case`] draws.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderOptions {
    /// Width of the whole picture, px (default 1600). The height follows from the case.
    pub width_px: u32,
    /// The panels, left to right (default AP, lateral).
    pub projections: Vec<Projection>,
    /// Branch names at branch midpoints (default true).
    pub branch_labels: bool,
    /// Insertion arrows and numbered target circles (default true).
    pub markers: bool,
    /// Title, legend, panel names with orientation letters, scale bars (default true).
    /// Off, the picture holds only the lumen and the markers.
    pub annotations: bool,
    /// Title text; `None` writes the case name and provenance (default `None`).
    pub title: Option<String>,
    /// Empty border around the lumen in each panel, mm (default 8).
    pub margin_mm: f64,
    /// Background colour (default white).
    pub background: Rgb,
    /// Lumen shading.
    pub lumen: LumenStyle,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width_px: 1600,
            projections: vec![Projection::anterior_posterior(), Projection::lateral()],
            branch_labels: true,
            markers: true,
            annotations: true,
            title: None,
            margin_mm: 8.0,
            background: Rgb::WHITE,
            lumen: LumenStyle::default(),
        }
    }
}

/// A rendered picture and where its panels are, so that callers can draw more on it
/// (device shapes, trajectories via [`super::draw_polyline_mm`]) or cut it into frames.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The picture.
    pub canvas: Canvas,
    /// One panel per projection, left to right.
    pub panels: Vec<Panel>,
    /// Free space under each panel, right of its scale bar (for a colour bar or legend);
    /// zero-height when annotations are off.
    pub footers: Vec<Rect>,
    /// Font sizes used (title, panel, label), px; reuse them for matching overlays.
    pub text_px: [f64; 3],
}

impl Figure {
    /// Write the picture as PNG.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        Ok(self.canvas.save_png(path)?)
    }
}

/// Colour of the patient's right side in pictures (blue).
pub const RIGHT_SIDE_COLOUR: Rgb = Rgb::new(0.10, 0.35, 0.78);
/// Colour of the patient's left side in pictures (red).
pub const LEFT_SIDE_COLOUR: Rgb = Rgb::new(0.80, 0.15, 0.12);
/// Colour of midline or unsided items (dark grey).
pub const MIDLINE_COLOUR: Rgb = Rgb::new(0.25, 0.25, 0.25);

/// The side colour: [`RIGHT_SIDE_COLOUR`], [`LEFT_SIDE_COLOUR`] or [`MIDLINE_COLOUR`].
pub fn side_colour(side: Option<crate::tree::Side>) -> Rgb {
    match side {
        Some(crate::tree::Side::Right) => RIGHT_SIDE_COLOUR,
        Some(crate::tree::Side::Left) => LEFT_SIDE_COLOUR,
        None => MIDLINE_COLOUR,
    }
}

/// Render `case` as side-by-side panels (default AP | lateral).
pub fn render_case(case: &Case, opts: &RenderOptions) -> Result<Figure> {
    let n = opts.projections.len() as u32;
    if n == 0 {
        return Err(AnatomyError::Param {
            name: "projections",
            message: "at least one projection is needed".into(),
        });
    }
    if opts.width_px < MIN_PANEL_WIDTH_PX * n || opts.width_px > draw::MAX_CANVAS_PX {
        return Err(AnatomyError::Param {
            name: "width_px",
            message: format!(
                "{} px is outside {}..={} px for {n} panel(s)",
                opts.width_px,
                MIN_PANEL_WIDTH_PX * n,
                draw::MAX_CANVAS_PX
            ),
        });
    }
    if !(opts.margin_mm.is_finite() && opts.margin_mm >= 0.0) {
        return Err(AnatomyError::Param {
            name: "margin_mm",
            message: format!("must be ≥ 0 mm, got {}", opts.margin_mm),
        });
    }
    case.tree.validate()?;

    // Layout: one column per panel, a shared scale so sizes compare across views.
    let pw = (opts.width_px / n) as f64;
    let k = (pw / 800.0).clamp(0.6, 2.5);
    // Font sizes follow the panel width but never drop below legible sizes.
    let (title_px, panel_px) = ((20.0 * k).max(15.0), (16.0 * k).max(12.0));
    let (label_px, small_px) = ((12.5 * k).max(10.0), (11.0 * k).max(9.0));
    let gap = (6.0 * k).round();
    let header_h = if opts.annotations {
        (gap + title_px * 1.25 + small_px * 1.6 + gap).round()
    } else {
        0.0
    };
    let band_h = if opts.annotations {
        (panel_px * 1.7).round()
    } else {
        0.0
    };
    let footer_h = if opts.annotations {
        (label_px * 3.0).round()
    } else {
        0.0
    };
    let bounds: Vec<([f64; 2], [f64; 2])> = opts
        .projections
        .iter()
        .map(|p| case_bounds(case, p, opts.margin_mm))
        .collect();
    let inner_w = pw - 2.0 * gap;
    let mut scale = f64::INFINITY;
    for (lo, hi) in &bounds {
        let (ex, ey) = (hi[0] - lo[0], hi[1] - lo[1]);
        if ex > 0.0 {
            scale = scale.min(inner_w / ex);
        }
        if ey > 0.0 {
            scale = scale.min(2.0 * pw / ey); // never taller than two panel widths
        }
    }
    if !(scale.is_finite() && scale > 0.0) {
        scale = 1.0;
    }
    let draw_h = bounds
        .iter()
        .map(|(lo, hi)| (hi[1] - lo[1]) * scale)
        .fold(0.0, f64::max)
        .ceil()
        .max(1.0);
    let height = (header_h + band_h + draw_h + footer_h).ceil() as u32;
    let mut canvas = Canvas::new(opts.width_px, height, opts.background)?;
    let panels: Vec<Panel> = opts
        .projections
        .iter()
        .zip(&bounds)
        .enumerate()
        .map(|(i, (p, (lo, hi)))| Panel {
            projection: *p,
            rect: Rect::from_xywh(i as f64 * pw + gap, header_h + band_h, inner_w, draw_h),
            px_per_mm: scale,
            center_mm: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
        })
        .collect();

    let text = |size: f64, colour: Rgb| TextStyle::new(size, colour).halo(opts.background);
    // The paper's MCA targets (the other sets would crowd the numbering).
    let mca_targets: Vec<Target> = case
        .targets
        .iter()
        .filter(|t| t.set == crate::targets::TargetSet::Mca)
        .copied()
        .collect();
    let mut footers = Vec::new();
    for (i, panel) in panels.iter().enumerate() {
        canvas.clear_reserved();
        canvas.set_clip(Some(panel.rect));
        draw_lumen(&mut canvas, panel, &case.tree, &opts.lumen);
        if opts.markers {
            for ins in &case.insertions {
                draw_insertion(&mut canvas, panel, ins);
            }
            draw_targets(&mut canvas, panel, &mca_targets);
        }
        if opts.branch_labels {
            draw_branch_labels(&mut canvas, panel, &case.tree, &text(label_px, Rgb::BLACK));
        }
        if opts.markers {
            for ins in &case.insertions {
                let at = panel.to_px(ins.point_mm);
                let away = panel.dir_to_px(-ins.direction);
                let cands = ring_candidates(at, away, &[8.0 * k, 18.0 * k, 32.0 * k], 8);
                let style = text(label_px, side_colour(Some(ins.side)));
                canvas.place_label(
                    &format!("{} insertion", ins.side.letter()),
                    &style,
                    &cands,
                    Some(Rgb::grey(0.5)),
                );
            }
            draw_target_numbers(
                &mut canvas,
                panel,
                &mca_targets,
                &case.tree,
                &text(small_px, Rgb::BLACK),
            );
        }
        canvas.set_clip(None);

        let col_x = i as f64 * pw;
        if opts.annotations {
            // Panel band: view name in the middle, patient-direction letters at the edges.
            let band_y = header_h + 0.5 * band_h;
            let [left, right, _, _] = panel.projection.edge_letters();
            let name = match panel.projection.name().as_str() {
                "AP" => "AP (anterior–posterior)".to_string(),
                "lateral" => "Lateral (from the patient's left)".to_string(),
                other => other.to_string(),
            };
            let dark = Rgb::grey(0.15);
            canvas.text(
                [col_x + 0.5 * pw, band_y],
                &name,
                &TextStyle::new(panel_px, dark).anchor(Anchor::Center),
            );
            let letter = TextStyle::new(panel_px * 1.15, dark);
            canvas.text(
                [panel.rect.x0 + 2.0, band_y],
                left,
                &letter.anchor(Anchor::Left),
            );
            canvas.text(
                [panel.rect.x1 - 2.0, band_y],
                right,
                &letter.anchor(Anchor::Right),
            );
            // Footer: scale bar, then free space.
            let fy = panel.rect.y1;
            let bar = draw_scale_bar(
                &mut canvas,
                panel.px_per_mm,
                [panel.rect.x0 + 2.0 * gap, fy + 0.5 * footer_h],
                0.25 * panel.rect.width(),
                &TextStyle::new(label_px, dark),
            );
            let fx = bar.x1 + 3.0 * gap;
            footers.push(Rect::from_xywh(
                fx,
                fy,
                (panel.rect.x1 - fx).max(0.0),
                footer_h,
            ));
            if i > 0 {
                canvas.fill_rect(
                    Rect::from_xywh(col_x - 0.5, header_h, 1.0, band_h + draw_h + footer_h),
                    Rgb::grey(0.8),
                );
            }
        } else {
            footers.push(Rect::from_xywh(
                panel.rect.x0,
                panel.rect.y1,
                panel.rect.width(),
                0.0,
            ));
        }
    }
    if opts.annotations {
        let title = opts.title.clone().unwrap_or_else(|| {
            let mut t = case.name.clone();
            let p = &case.provenance;
            if !p.source.is_empty() {
                t.push_str(&format!(" — {}", p.source));
            }
            if let Some(seed) = p.seed {
                t.push_str(&format!(", seed {seed}"));
            }
            t
        });
        canvas.text(
            [gap * 2.0, gap],
            &title,
            &TextStyle::new(title_px, Rgb::BLACK),
        );
        let wall = if case.wall_mesh.is_some() {
            " · lumen drawn from centerlines"
        } else {
            ""
        };
        let room = opts.width_px as f64 - 4.0 * gap;
        let legend = [
            format!(
                "blue: patient right · red: patient left · arrow: insertion (guide catheter \
                 tip) · circles: targets (numbered along the MCA) · parallel projection, \
                 {scale:.1} px/mm{wall}"
            ),
            format!(
                "blue: right · red: left · arrow: insertion · circles: targets · {scale:.1} px/mm"
            ),
            "blue: right · red: left".to_string(),
        ]
        .into_iter()
        .find(|l| Canvas::text_size(l, small_px).0 <= room)
        .unwrap_or_default();
        canvas.text(
            [gap * 2.0, gap + title_px * 1.25],
            &legend,
            &TextStyle::new(small_px, Rgb::grey(0.3)),
        );
        canvas.fill_rect(
            Rect::from_xywh(0.0, header_h - 1.0, opts.width_px as f64, 1.0),
            Rgb::grey(0.8),
        );
    }
    Ok(Figure {
        canvas,
        panels,
        footers,
        text_px: [title_px, panel_px, label_px],
    })
}

/// Detector bounds of everything a case picture shows (lumen, insertion arrows), ± margin.
fn case_bounds(case: &Case, projection: &Projection, margin_mm: f64) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = projected_bounds(&case.tree, projection);
    for ins in &case.insertions {
        for p in [
            ins.point_mm,
            ins.point_mm + ins.direction * INSERTION_ARROW_MM,
        ] {
            let q = projection.project(p);
            for k in 0..2 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
    }
    (
        [lo[0] - margin_mm, lo[1] - margin_mm],
        [hi[0] + margin_mm, hi[1] + margin_mm],
    )
}

/// Label candidates around `at`: for each distance, `n` directions starting at `prefer`
/// (pixel-space direction; zero prefers "up"), alternating either side of it.
fn ring_candidates(
    at: [f64; 2],
    prefer: [f64; 2],
    dists: &[f64],
    n: usize,
) -> Vec<([f64; 2], [f64; 2])> {
    let l = prefer[0].hypot(prefer[1]);
    let base = if l > 1e-9 {
        prefer[1].atan2(prefer[0])
    } else {
        -std::f64::consts::FRAC_PI_2
    };
    let mut out = Vec::new();
    for &d in dists {
        for j in 0..n {
            // 0, +1, −1, +2, −2, … steps of 360°/n
            let m = j.div_ceil(2) as f64 * if j % 2 == 1 { 1.0 } else { -1.0 };
            let a = base + m * std::f64::consts::TAU / n as f64;
            out.push((at, [d * a.cos(), d * a.sin()]));
        }
    }
    out
}

/// The insertion point: a dot at the guide catheter tip and an arrow along the insertion
/// direction ([`INSERTION_ARROW_MM`] long before projection, so it foreshortens).
pub fn draw_insertion(canvas: &mut Canvas, panel: &Panel, ins: &Insertion) {
    let col = side_colour(Some(ins.side));
    let a = panel.to_px(ins.point_mm);
    let b = panel.to_px(ins.point_mm + ins.direction * INSERTION_ARROW_MM);
    let k = (panel.rect.width() / 780.0).clamp(0.6, 2.5);
    canvas.arrow(a, b, 2.5 * k, 9.0 * k, col);
    canvas.disc(a, 3.5 * k, col);
    for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        canvas.reserve(Rect::from_xywh(
            p[0] - 4.0 * k,
            p[1] - 4.0 * k,
            8.0 * k,
            8.0 * k,
        ));
    }
}

/// Target rings (side colour), each reserved against labels.
pub fn draw_targets(canvas: &mut Canvas, panel: &Panel, targets: &[Target]) {
    let k = (panel.rect.width() / 780.0).clamp(0.6, 2.5);
    let r = (3.0 * k).max(0.5 * panel.px_per_mm);
    for t in targets {
        let c = panel.to_px(t.point_mm);
        canvas.ring(c, r, 1.4 * k, side_colour(Some(t.side)));
        canvas.reserve(Rect::from_xywh(c[0] - r, c[1] - r, 2.0 * r, 2.0 * r));
    }
}

/// Numbers 1, 2, … beside each side's targets (in case order), placed perpendicular to
/// the vessel, alternating sides. Where targets crowd in projection (an M1 seen end-on)
/// only those at least one text height from an already numbered one get a number (the
/// first and last first); a number that finds no free spot is left out.
pub fn draw_target_numbers(
    canvas: &mut Canvas,
    panel: &Panel,
    targets: &[Target],
    tree: &VesselTree,
    style: &TextStyle,
) {
    let k = (panel.rect.width() / 780.0).clamp(0.6, 2.5);
    let r = (3.0 * k).max(0.5 * panel.px_per_mm);
    for side in crate::tree::Side::BOTH {
        let on_side: Vec<&Target> = targets.iter().filter(|t| t.side == side).collect();
        let n = on_side.len();
        let mut order: Vec<usize> = Vec::with_capacity(n);
        if n > 0 {
            order.push(0);
        }
        if n > 1 {
            order.push(n - 1);
        }
        order.extend(1..n.saturating_sub(1));
        let mut numbered: Vec<[f64; 2]> = Vec::new();
        for i in order {
            let t = on_side[i];
            let at = panel.to_px(t.point_mm);
            if numbered
                .iter()
                .any(|q| (q[0] - at[0]).hypot(q[1] - at[1]) < style.size_px)
            {
                continue;
            }
            let normal = tree
                .branches
                .get(t.branch)
                .map(|b| normal_px(panel, b, t.arc_mm))
                .unwrap_or([0.0, -1.0]);
            let sgn = if i % 2 == 0 { 1.0 } else { -1.0 };
            let mut cands = Vec::new();
            for d in [r + 2.0, r + 2.0 + style.size_px * 0.8] {
                for s in [sgn, -sgn] {
                    cands.push((at, [normal[0] * d * s, normal[1] * d * s]));
                }
            }
            let st = TextStyle {
                colour: side_colour(Some(side)),
                ..*style
            };
            if canvas
                .place_label(&format!("{}", i + 1), &st, &cands, None)
                .is_some()
            {
                numbered.push(at);
            }
        }
    }
}

/// Unit normal (pixel space) of branch `b` at arc length `s_mm`; "up" when the branch
/// runs along the view direction there.
fn normal_px(panel: &Panel, b: &crate::tree::Branch, s_mm: f64) -> [f64; 2] {
    let p0 = panel.to_px(b.sample((s_mm - 1.5).max(0.0)).0);
    let p1 = panel.to_px(b.sample(s_mm + 1.5).0);
    let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
    let l = dx.hypot(dy);
    if l < 1e-6 {
        [0.0, -1.0]
    } else {
        [-dy / l, dx / l]
    }
}

/// Branch names near their midpoints (side colour), big arteries first; each label goes
/// to the free spot over the emptiest background, with a leader line when displaced.
pub fn draw_branch_labels(
    canvas: &mut Canvas,
    panel: &Panel,
    tree: &VesselTree,
    style: &TextStyle,
) {
    let rank = |a: Artery| match a {
        Artery::Ica => 0,
        Artery::M1 => 1,
        Artery::A1 => 2,
        Artery::AComm => 3,
        Artery::M2 | Artery::A2 => 4,
        Artery::PComm | Artery::Pca => 5,
        _ => 6,
    };
    let mut order: Vec<usize> = (0..tree.branches.len()).collect();
    order.sort_by(|&a, &b| {
        let (ba, bb) = (&tree.branches[a], &tree.branches[b]);
        rank(ba.label.artery)
            .cmp(&rank(bb.label.artery))
            .then(bb.length_mm().total_cmp(&ba.length_mm()))
    });
    for bi in order {
        let b = &tree.branches[bi];
        let len = b.length_mm();
        let text = short_name(&b.name);
        let st = TextStyle {
            colour: darker(side_colour(b.label.side)),
            ..*style
        };
        let mut cands = Vec::new();
        for frac in [0.5, 0.35, 0.65, 0.2, 0.8] {
            let (p, r) = b.sample(frac * len);
            let at = panel.to_px(p);
            let n = normal_px(panel, b, frac * len);
            let r_px = r * panel.px_per_mm;
            for d in [
                r_px + 3.0,
                r_px + 3.0 + style.size_px,
                r_px + 3.0 + 2.5 * style.size_px,
            ] {
                cands.push((at, [n[0] * d, n[1] * d]));
                cands.push((at, [-n[0] * d, -n[1] * d]));
            }
        }
        // Last resort: further out in any direction from the midpoint.
        let mid = panel.to_px(b.sample(0.5 * len).0);
        cands.extend(ring_candidates(
            mid,
            [0.0, -1.0],
            &[4.0 * style.size_px, 6.0 * style.size_px],
            12,
        ));
        canvas.place_label(&text, &st, &cands, Some(Rgb::grey(0.55)));
    }
}

/// A label of at most 16 characters: long names keep their start and their end (imported
/// curves often differ only in a suffix such as "#3").
fn short_name(name: &str) -> String {
    let chars: Vec<char> = name.chars().collect();
    if chars.len() <= 16 {
        return name.to_string();
    }
    let mut s: String = chars[..8].iter().collect();
    s.push('…');
    s.extend(&chars[chars.len() - 7..]);
    s
}

fn darker(c: Rgb) -> Rgb {
    c.lerp(Rgb::BLACK, 0.2)
}

/// The midpoint of a branch's centerline by arc length, mm (where its label is anchored).
pub fn branch_midpoint_mm(tree: &VesselTree, branch: usize) -> Option<DVec3> {
    let b = tree.branches.get(branch)?;
    Some(b.sample(0.5 * b.length_mm()).0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_names_keep_both_ends() {
        assert_eq!(short_name("R ICA"), "R ICA");
        assert_eq!(short_name("vmtk_centerlines_ascii#0"), "vmtk_cen…ascii#0");
        assert_eq!(short_name("vmtk_centerlines_ascii#0").chars().count(), 16);
    }
}
