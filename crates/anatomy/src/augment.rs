//! Augmentation as in the paper: independent random scaling of a case's height and width.
//!
//! Why: the paper trained on ten vasculatures "with augmentation applied during training via
//! random scaling (0.7 to 1.3 for height and width)". Height is the superior axis z and
//! width the patient's left–right axis x, i.e. the two axes of the anterior–posterior
//! fluoroscopy view; the anterior–posterior depth y is left unchanged (the paper scales the
//! two image axes only). The scaling is about the centre of the centerlines' bounding box.
//! Lumen radii are unchanged: the vessels become longer or shorter, wider or narrower in
//! their layout, but keep their calibre (so the devices still fit the same way).

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::case::Case;
use crate::error::{AnatomyError, Result};

/// Smallest scale factor [`scale`] accepts.
pub const MIN_SCALE: f64 = 0.1;
/// Largest scale factor [`scale`] accepts.
pub const MAX_SCALE: f64 = 10.0;

/// The point about which [`scale`] scales: the centre of the bounding box of all
/// centerline points, mm.
pub fn scale_center(case: &Case) -> DVec3 {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for b in &case.tree.branches {
        for p in &b.points_mm {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    if lo.is_finite() && hi.is_finite() {
        (lo + hi) * 0.5
    } else {
        DVec3::ZERO
    }
}

/// The map [`scale`] applies to every point: height (z) × `height` and width (x) × `width`
/// about `center_mm`, y unchanged; mm in, mm out.
pub(crate) fn scale_point(p: DVec3, center_mm: DVec3, height: f64, width: f64) -> DVec3 {
    let s = DVec3::new(width, 1.0, height);
    // p·s + c·(1 − s): the same affine map as c + (p − c)·s, exact where a factor is 1.
    p * s + center_mm * (DVec3::ONE - s)
}

/// Arc length, on the scaled branch, of the point at arc `arc_mm` of the original branch
/// (a linear map keeps each point's segment and fraction within it).
fn scaled_arc(orig: &[DVec3], scaled: &[DVec3], arc_mm: f64) -> f64 {
    let mut acc = 0.0;
    let mut acc_new = 0.0;
    for i in 1..orig.len() {
        let seg = orig[i].distance(orig[i - 1]);
        let seg_new = scaled[i].distance(scaled[i - 1]);
        if acc + seg >= arc_mm || i == orig.len() - 1 {
            let f = if seg > 0.0 {
                ((arc_mm - acc) / seg).clamp(0.0, 1.0)
            } else {
                0.0
            };
            return acc_new + f * seg_new;
        }
        acc += seg;
        acc_new += seg_new;
    }
    0.0
}

/// Scale a case's height (z) by `height` and width (x) by `width` about [`scale_center`];
/// y and all radii are unchanged. Points, insertions, targets and any wall mesh move
/// together; insertion directions are transformed as tangents and renormalised; arc
/// lengths are recomputed on the scaled branches. The result is validated.
pub fn scale(case: &Case, height: f64, width: f64) -> Result<Case> {
    for (name, f) in [("height", height), ("width", width)] {
        if !(f.is_finite() && (MIN_SCALE..=MAX_SCALE).contains(&f)) {
            return Err(AnatomyError::Param {
                name,
                message: format!("scale factor must be in [{MIN_SCALE}, {MAX_SCALE}], is {f}"),
            });
        }
    }
    let c = scale_center(case);
    let s = DVec3::new(width, 1.0, height);
    let map = |p: DVec3| scale_point(p, c, height, width);
    let mut out = case.clone();
    for b in &mut out.tree.branches {
        for p in &mut b.points_mm {
            *p = map(*p);
        }
    }
    for ins in &mut out.insertions {
        ins.point_mm = map(ins.point_mm);
        ins.direction = (ins.direction * s).normalize();
        if let (Some(o), Some(n)) = (
            case.tree.branches.get(ins.branch),
            out.tree.branches.get(ins.branch),
        ) {
            ins.arc_mm = scaled_arc(&o.points_mm, &n.points_mm, ins.arc_mm);
        }
    }
    for t in &mut out.targets {
        t.point_mm = map(t.point_mm);
        if let (Some(o), Some(n)) = (
            case.tree.branches.get(t.branch),
            out.tree.branches.get(t.branch),
        ) {
            t.arc_mm = scaled_arc(&o.points_mm, &n.points_mm, t.arc_mm);
        }
    }
    if let Some(m) = &mut out.wall_mesh {
        for v in &mut m.vertices_mm {
            *v = map(*v);
        }
    }
    out.validate()?;
    Ok(out)
}

/// The paper's augmentation: draw height and width factors independently and uniformly in
/// [`min_scale`, `max_scale`] (0.7 and 1.3 in the paper) from `seed`, and [`scale`].
/// The new case is named `<name>-aug<seed>` with provenance "augmented".
///
/// ```
/// let case = anatomy::builtin_case("vasc01").unwrap();
/// let aug = anatomy::augment(&case, 3, 0.7, 1.3).unwrap();
/// let (height, width) = anatomy::augment_factors(3, 0.7, 1.3);
/// assert!((0.7..=1.3).contains(&height) && (0.7..=1.3).contains(&width));
/// assert_eq!(aug.name, "vasc01-aug3");
/// ```
pub fn augment(case: &Case, seed: u64, min_scale: f64, max_scale: f64) -> Result<Case> {
    if !(min_scale.is_finite()
        && max_scale.is_finite()
        && MIN_SCALE <= min_scale
        && min_scale <= max_scale
        && max_scale <= MAX_SCALE)
    {
        return Err(AnatomyError::Param {
            name: "min_scale/max_scale",
            message: format!(
                "need {MIN_SCALE} ≤ min_scale ≤ max_scale ≤ {MAX_SCALE}, have {min_scale} and {max_scale}"
            ),
        });
    }
    let (height, width) = augment_factors(seed, min_scale, max_scale);
    let mut out = scale(case, height, width)?;
    out.name = format!("{}-aug{seed}", case.name);
    out.provenance = crate::case::Provenance {
        source: "augmented".into(),
        seed: Some(seed),
        note: format!(
            "height (z) x{height:.4}, width (x) x{width:.4} about the bounding-box centre, from '{}' ({})",
            case.name, case.provenance.source
        ),
    };
    Ok(out)
}

/// The (height, width) factors [`augment`] draws for `seed`.
pub fn augment_factors(seed: u64, min_scale: f64, max_scale: f64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut f = || min_scale + (max_scale - min_scale) * rng.random::<f64>();
    let h = f();
    let w = f();
    (h, w)
}

/// The morphometry of `draws` augmented copies of `case`, drawn as [`augment`] draws them
/// with seeds `seed`, `seed + 1`, …: what the devices feel under the paper's augmentation
/// (height and width scaled, depth and radii not, so take-off and bend angles change; see
/// docs/anatomy.md). The unaugmented case is not included.
pub fn augmented_morphometry(
    case: &Case,
    draws: usize,
    seed: u64,
    min_scale: f64,
    max_scale: f64,
) -> Result<Vec<crate::morphometry::Morphometry>> {
    (0..draws as u64)
        .map(|k| {
            augment(case, seed.wrapping_add(k), min_scale, max_scale)
                .map(|c| crate::morphometry::morphometry(&c))
        })
        .collect()
}
