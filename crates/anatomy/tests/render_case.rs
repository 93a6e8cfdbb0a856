//! The case picture: decodes, puts lumen where the documented projection says, keeps the
//! background clean, darkens true overlaps but not seams, and draws markers in side colours.

use anatomy::render::{render_case, Figure, Projection, RenderOptions};
use anatomy::{
    standard_insertion, standard_targets, Artery, Branch, BranchEnd, Case, Joint, Label,
    Provenance, Side, VesselTree, CASE_FORMAT_VERSION,
};
use draw::{Canvas, Rgb};
use glam::DVec3;

/// A polyline sampled every ~1 mm through the given control points, with a linear radius.
fn branch(name: &str, label: Label, ctrl: &[DVec3], r0: f64, r1: f64) -> Branch {
    let mut pts = vec![ctrl[0]];
    for w in ctrl.windows(2) {
        let n = (w[0].distance(w[1]).ceil() as usize).max(1);
        for k in 1..=n {
            pts.push(w[0].lerp(w[1], k as f64 / n as f64));
        }
    }
    let m = pts.len();
    let radii = (0..m)
        .map(|i| r0 + (r1 - r0) * i as f64 / (m - 1) as f64)
        .collect();
    Branch {
        name: name.into(),
        label,
        points_mm: pts,
        radii_mm: radii,
        segments: vec![],
    }
}

/// A mirror-symmetric bilateral toy: two ICAs with a forward bend, M1 and A1 on each
/// side, an AComm between the A1 ends. Branch order: R ICA, R M1, R A1, L ICA, L M1,
/// L A1, AComm.
fn toy_case() -> Case {
    let mut branches = Vec::new();
    for side in Side::BOTH {
        let sx = if side == Side::Right { -1.0 } else { 1.0 };
        let v = |x: f64, y: f64, z: f64| DVec3::new(sx * x, y, z);
        let ica = branch(
            &format!("{} ICA", side.letter()),
            Label::new(Artery::Ica, side),
            &[
                v(22.0, 10.0, 0.0),
                v(20.0, 10.0, 50.0),
                v(18.0, -8.0, 70.0),
                v(16.0, 0.0, 90.0),
            ],
            2.5,
            1.8,
        );
        let top = *ica.points_mm.last().unwrap();
        let m1 = branch(
            &format!("{} M1", side.letter()),
            Label::new(Artery::M1, side),
            &[top, v(45.0, 2.0, 94.0)],
            1.4,
            1.2,
        );
        let a1 = branch(
            &format!("{} A1", side.letter()),
            Label::new(Artery::A1, side),
            &[top, v(3.0, -12.0, 100.0)],
            1.1,
            1.0,
        );
        branches.extend([ica, m1, a1]);
    }
    let ra1_end = *branches[2].points_mm.last().unwrap();
    let la1_end = *branches[5].points_mm.last().unwrap();
    branches.push(branch(
        "AComm",
        Label {
            artery: Artery::AComm,
            side: None,
        },
        &[ra1_end, la1_end],
        0.8,
        0.8,
    ));
    let last = |b: usize| branches[b].points_mm.len() - 1;
    let mut joints = Vec::new();
    for (ica, m1, a1) in [(0, 1, 2), (3, 4, 5)] {
        for child in [m1, a1] {
            joints.push(Joint {
                branch: child,
                end: BranchEnd::Start,
                host: ica,
                host_point: last(ica),
            });
        }
    }
    joints.push(Joint {
        branch: 6,
        end: BranchEnd::Start,
        host: 2,
        host_point: last(2),
    });
    joints.push(Joint {
        branch: 6,
        end: BranchEnd::End,
        host: 5,
        host_point: last(5),
    });
    let tree = VesselTree { branches, joints };
    tree.validate().expect("toy tree is valid");
    let insertions = Side::BOTH
        .iter()
        .filter_map(|s| standard_insertion(&tree, *s))
        .collect();
    let targets = Side::BOTH
        .iter()
        .flat_map(|s| standard_targets(&tree, *s))
        .collect();
    let case = Case {
        format_version: CASE_FORMAT_VERSION,
        name: "toy".into(),
        provenance: Provenance {
            source: "hand-built".into(),
            seed: None,
            note: String::new(),
        },
        tree,
        insertions,
        targets,
        wall_mesh: None,
    };
    case.validate().expect("toy case is valid");
    case
}

fn lumen_only() -> RenderOptions {
    RenderOptions {
        branch_labels: false,
        markers: false,
        annotations: false,
        ..RenderOptions::default()
    }
}

/// The documented mapping, written out independently of `Projection::project`:
/// AP keeps (x, z), lateral keeps (y, z); then the panel's centre and scale, y down.
fn expected_px(fig: &Figure, panel: usize, p: DVec3) -> [f64; 2] {
    let pn = &fig.panels[panel];
    let q = if panel == 0 { [p.x, p.z] } else { [p.y, p.z] };
    let c = pn.rect.center();
    [
        c[0] + (q[0] - pn.center_mm[0]) * pn.px_per_mm,
        c[1] - (q[1] - pn.center_mm[1]) * pn.px_per_mm,
    ]
}

fn px(c: &Canvas, p: [f64; 2]) -> Rgb {
    c.pixel(p[0].floor() as u32, p[1].floor() as u32)
        .expect("inside the canvas")
}

fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("endonav-render-{}-{name}", std::process::id()))
}

#[test]
fn png_decodes_with_the_expected_size() {
    let case = toy_case();
    let fig = render_case(&case, &RenderOptions::default()).unwrap();
    let path = temp_path("toy.png");
    fig.save_png(&path).unwrap();
    let mut reader =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()))
            .read_info()
            .unwrap();
    let mut img = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut img).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.width, 1600);
    assert_eq!(info.height, fig.canvas.height());
    assert!(
        info.height > 400 && info.height < 3200,
        "height {}",
        info.height
    );
    // What was written is what was drawn.
    let (x, y) = (800, info.height / 2);
    let i = 3 * (y * info.width + x) as usize;
    assert_eq!(img[i..i + 3], fig.canvas.pixel(x, y).unwrap().to_u8());
    // The panels sit side by side within the picture.
    assert_eq!(fig.panels.len(), 2);
    assert!(fig.panels[0].rect.x1 <= fig.panels[1].rect.x0);
    assert!(fig.panels[1].rect.x1 <= 1600.0);

    let small = RenderOptions {
        width_px: 500,
        ..RenderOptions::default()
    };
    let fig = render_case(&case, &small).unwrap();
    assert_eq!(fig.canvas.width(), 500);
}

#[test]
fn lumen_lies_on_the_projected_centerlines_and_the_background_stays_clean() {
    let case = toy_case();
    let fig = render_case(&case, &lumen_only()).unwrap();
    let c = &fig.canvas;
    for panel in 0..2 {
        for b in &case.tree.branches {
            for p in &b.points_mm {
                let q = expected_px(&fig, panel, *p);
                let col = px(c, q);
                assert!(
                    col.luma() < 0.9 && (col.r - col.b).abs() < 1e-3,
                    "panel {panel}, {} at {p}: not lumen-coloured: {col:?}",
                    b.name
                );
            }
        }
        // Every pixel farther than 1.5 mm + 2 px from every tube is untouched background.
        let pn = &fig.panels[panel];
        let proj = |p: DVec3| if panel == 0 { [p.x, p.z] } else { [p.y, p.z] };
        let mut checked = 0;
        let mut y = pn.rect.y0 as u32;
        while (y as f64) < pn.rect.y1 {
            let mut x = pn.rect.x0 as u32;
            while (x as f64) < pn.rect.x1 {
                let d_mm = pn.px_to_detector([x as f64 + 0.5, y as f64 + 0.5]);
                let mut clear = f64::INFINITY;
                for b in &case.tree.branches {
                    for (w, r) in b.points_mm.windows(2).zip(b.radii_mm.windows(2)) {
                        let (a, e) = (proj(w[0]), proj(w[1]));
                        let ab = [e[0] - a[0], e[1] - a[1]];
                        let l2 = ab[0] * ab[0] + ab[1] * ab[1];
                        let t = if l2 > 0.0 {
                            (((d_mm[0] - a[0]) * ab[0] + (d_mm[1] - a[1]) * ab[1]) / l2)
                                .clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        let dist = (d_mm[0] - a[0] - t * ab[0]).hypot(d_mm[1] - a[1] - t * ab[1]);
                        clear = clear.min(dist - r[0].max(r[1]));
                    }
                }
                if clear > 1.5 + 2.0 / pn.px_per_mm {
                    assert_eq!(c.pixel(x, y), Some(Rgb::WHITE), "panel {panel} ({x}, {y})");
                    checked += 1;
                }
                x += 5;
            }
            y += 5;
        }
        assert!(checked > 1000, "only {checked} background pixels checked");
    }
    // The documented side convention: in AP the right ICA is on the picture's left.
    let r = expected_px(&fig, 0, case.tree.branches[0].points_mm[0]);
    let l = expected_px(&fig, 0, case.tree.branches[3].points_mm[0]);
    assert!(r[0] < l[0]);
    // And the lumen really is there (not just where our own formula says).
    assert!(px(c, r).luma() < 0.9 && px(c, l).luma() < 0.9);
}

#[test]
fn ap_and_lateral_panels_differ() {
    let fig = render_case(&toy_case(), &lumen_only()).unwrap();
    let (a, b) = (&fig.panels[0].rect, &fig.panels[1].rect);
    let (w, h) = (
        a.width().min(b.width()) as u32,
        a.height().min(b.height()) as u32,
    );
    let mut differ = 0;
    for y in 0..h {
        for x in 0..w {
            let pa = fig.canvas.pixel(a.x0 as u32 + x, a.y0 as u32 + y).unwrap();
            let pb = fig.canvas.pixel(b.x0 as u32 + x, b.y0 as u32 + y).unwrap();
            if pa != pb {
                differ += 1;
            }
        }
    }
    let frac = differ as f64 / (w * h) as f64;
    assert!(frac > 0.03, "only {:.1} % of pixels differ", 100.0 * frac);
}

#[test]
fn crossings_darken_but_seams_do_not() {
    let case = toy_case();
    let fig = render_case(&case, &lumen_only()).unwrap();
    let fill = RenderOptions::default().lumen.fill.r;
    let ica = &case.tree.branches[0];
    // Mid-ICA (a piece boundary falls every ~10 mm along it) in AP: one layer.
    for i in [15, 20, 25, 30, 35, 40] {
        let col = px(&fig.canvas, expected_px(&fig, 0, ica.points_mm[i]));
        assert!((col.r - fill).abs() < 0.02, "AP R ICA point {i}: {col:?}");
    }
    // The ICA terminus, where M1 and A1 start: still one layer in AP.
    let top = *ica.points_mm.last().unwrap();
    let col = px(&fig.canvas, expected_px(&fig, 0, top));
    assert!((col.r - fill).abs() < 0.02, "AP terminus: {col:?}");
    // In lateral the mirror-image ICAs coincide: two layers, fill².
    let col = px(&fig.canvas, expected_px(&fig, 1, ica.points_mm[25]));
    assert!((col.r - fill * fill).abs() < 0.02, "lateral ICAs: {col:?}");
}

#[test]
fn markers_use_side_colours() {
    let case = toy_case();
    let opts = RenderOptions {
        branch_labels: false,
        ..RenderOptions::default()
    };
    let fig = render_case(&case, &opts).unwrap();
    for ins in &case.insertions {
        let col = px(&fig.canvas, expected_px(&fig, 0, ins.point_mm));
        match ins.side {
            Side::Right => assert!(col.b > col.r + 0.3, "right insertion {col:?}"),
            Side::Left => assert!(col.r > col.b + 0.3, "left insertion {col:?}"),
        }
    }
    // Labels change the picture; the lumen-only picture has no side colour at all.
    let plain = render_case(&case, &lumen_only()).unwrap();
    let coloured = (0..plain.canvas.height())
        .flat_map(|y| (0..plain.canvas.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let p = plain.canvas.pixel(x, y).unwrap();
            (p.r - p.b).abs() > 0.01
        })
        .count();
    assert_eq!(coloured, 0);
}

#[test]
fn bad_options_are_errors_not_panics() {
    let case = toy_case();
    for opts in [
        RenderOptions {
            width_px: 100,
            ..RenderOptions::default()
        },
        RenderOptions {
            width_px: 100_000,
            ..RenderOptions::default()
        },
        RenderOptions {
            projections: vec![],
            ..RenderOptions::default()
        },
        RenderOptions {
            margin_mm: f64::NAN,
            ..RenderOptions::default()
        },
    ] {
        assert!(render_case(&case, &opts).is_err(), "{opts:?}");
    }
    let fig = render_case(&case, &RenderOptions::default()).unwrap();
    let err = fig.save_png("/nonexistent-dir/x.png").unwrap_err();
    assert!(err.to_string().contains("/nonexistent-dir/x.png"), "{err}");
}

#[test]
fn single_rotated_panel_renders() {
    let opts = RenderOptions {
        width_px: 600,
        projections: vec![Projection::c_arm(0.5, 0.2)],
        ..RenderOptions::default()
    };
    let fig = render_case(&toy_case(), &opts).unwrap();
    assert_eq!(fig.panels.len(), 1);
    assert_eq!(fig.canvas.width(), 600);
}

#[test]
fn foreshortened_vessel_has_no_seam_marks() {
    // A straight tube at 14.5° to the AP view direction: its 10 mm pieces overlap their
    // neighbours in projection, and depth changes ~3.9 mm per radius across each seam.
    let theta = 0.25f64.asin();
    let dir = DVec3::new(theta.sin(), theta.cos(), 0.0);
    let pts: Vec<DVec3> = (0..=60).map(|i| dir * i as f64).collect();
    let b = Branch {
        name: "tube".into(),
        label: Label::new(Artery::Ica, Side::Right),
        radii_mm: vec![1.0; pts.len()],
        points_mm: pts.clone(),
        segments: vec![],
    };
    let case = Case {
        format_version: CASE_FORMAT_VERSION,
        name: "tube".into(),
        provenance: Provenance::default(),
        tree: VesselTree {
            branches: vec![b],
            joints: vec![],
        },
        insertions: vec![],
        targets: vec![],
        wall_mesh: None,
    };
    let opts = RenderOptions {
        projections: vec![Projection::anterior_posterior()],
        width_px: 400,
        ..lumen_only()
    };
    let fig = render_case(&case, &opts).unwrap();
    let fill = opts.lumen.fill.r;
    let pn = &fig.panels[0];
    // Sample the projected centerline densely, away from the rounded ends.
    for k in 20..=580 {
        let p = dir * (k as f64 * 0.1);
        let col = px(&fig.canvas, pn.to_px(p));
        assert!(
            (col.r - fill).abs() < 0.03,
            "at {:.1} mm: {col:?}",
            k as f64 * 0.1
        );
    }
}
