//! Augmentation: independent random scaling of height (z) and width (x).

use anatomy::{augment, augment_factors, builtin_case, scale, AnatomyError, Case};
use glam::DVec3;

fn extents(case: &Case) -> DVec3 {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for b in &case.tree.branches {
        for p in &b.points_mm {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    hi - lo
}

fn check_consistent(case: &Case) {
    case.validate().unwrap();
    // Insertions and targets still lie on their branches at their arc lengths.
    for ins in &case.insertions {
        let (p, _) = case.tree.branches[ins.branch].sample(ins.arc_mm);
        assert!(
            p.distance(ins.point_mm) < 1e-9,
            "insertion off its branch by {}",
            p.distance(ins.point_mm)
        );
        assert!((ins.direction.length() - 1.0).abs() < 1e-12);
        // …and still points along the ICA, distally.
        let ahead = case.tree.branches[ins.branch].sample(ins.arc_mm + 1.0).0;
        assert!((ahead - ins.point_mm).normalize().dot(ins.direction) > 0.95);
    }
    for t in &case.targets {
        let (p, _) = case.tree.branches[t.branch].sample(t.arc_mm);
        assert!(
            p.distance(t.point_mm) < 1e-9,
            "target off its branch by {}",
            p.distance(t.point_mm)
        );
    }
}

#[test]
fn augment_scales_height_and_width_within_bounds() {
    let base = builtin_case("vasc03").unwrap();
    let e0 = extents(&base);
    let mut seen_h = (f64::INFINITY, 0.0f64);
    for seed in 0..40 {
        let aug = augment(&base, seed, 0.7, 1.3).unwrap();
        check_consistent(&aug);
        let e = extents(&aug);
        let (h, w) = (e.z / e0.z, e.x / e0.x);
        assert!(
            (0.7..=1.3).contains(&h) && (0.7..=1.3).contains(&w),
            "seed {seed}: {h} {w}"
        );
        assert!((e.y - e0.y).abs() < 1e-9, "depth (y) unchanged");
        let (fh, fw) = augment_factors(seed, 0.7, 1.3);
        assert!((h - fh).abs() < 1e-9 && (w - fw).abs() < 1e-9);
        seen_h = (seen_h.0.min(h), seen_h.1.max(h));
        // Radii untouched, topology untouched.
        for (a, b) in aug.tree.branches.iter().zip(&base.tree.branches) {
            assert_eq!(a.radii_mm, b.radii_mm);
            assert_eq!(a.segments, b.segments);
        }
        assert_eq!(aug.tree.joints, base.tree.joints);
        assert_eq!(aug.provenance.source, "augmented");
        assert_eq!(aug.name, format!("vasc03-aug{seed}"));
    }
    // Independent draws spread over the range.
    assert!(seen_h.0 < 0.8 && seen_h.1 > 1.2, "{seen_h:?}");
    assert_eq!(
        augment(&base, 5, 0.7, 1.3).unwrap(),
        augment(&base, 5, 0.7, 1.3).unwrap()
    );
    assert_ne!(augment_factors(5, 0.7, 1.3), augment_factors(6, 0.7, 1.3));
}

#[test]
fn scale_is_exact_and_about_the_box_centre() {
    let base = builtin_case("vasc01").unwrap();
    let c = anatomy::scale_center(&base);
    let s = scale(&base, 1.2, 0.8).unwrap();
    check_consistent(&s);
    for (a, b) in s.tree.branches.iter().zip(&base.tree.branches) {
        for (p, q) in a.points_mm.iter().zip(&b.points_mm) {
            let want = c + (*q - c) * DVec3::new(0.8, 1.0, 1.2);
            assert!(p.distance(want) < 1e-12);
        }
    }
    assert!(anatomy::scale_center(&s).distance(c) < 1e-9);
    assert_eq!(scale(&base, 1.0, 1.0).unwrap().tree, base.tree);
    // The ICA gets longer when the height grows.
    let ica = base.ica(anatomy::Side::Right).unwrap();
    assert!(s.tree.branches[ica].length_mm() > base.tree.branches[ica].length_mm());
}

#[test]
fn bad_scales_are_errors() {
    let base = builtin_case("vasc01").unwrap();
    assert!(matches!(
        scale(&base, 0.0, 1.0),
        Err(AnatomyError::Param { .. })
    ));
    assert!(matches!(
        scale(&base, 1.0, f64::NAN),
        Err(AnatomyError::Param { .. })
    ));
    assert!(matches!(
        augment(&base, 1, 1.3, 0.7),
        Err(AnatomyError::Param { .. })
    ));
    assert!(matches!(
        augment(&base, 1, -1.0, 1.3),
        Err(AnatomyError::Param { .. })
    ));
}
