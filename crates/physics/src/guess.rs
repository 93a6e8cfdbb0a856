//! The initial guess of a substep after actuation: where the rod's new nodes start before
//! the Newton iterations.
//!
//! **Why it matters.** The re-meshing carries the old centreline along and extends it
//! straight beyond the old tip. A node that starts deep in the wall costs the solver many
//! iterations (its wall term alone is k_w·g, 10 mN per 0.1 mm), and a tip edge squashed
//! against a wall costs ~E·A/ℓ·Δ of spurious axial force; these moves put such nodes back
//! inside the lumen at their edge lengths, and the wall term of the energy does the rest.

use anatomy::Lumen;

use crate::rod::Rod;

/// Whether any node from `from` on puts the rod surface deeper than `depth_mm` into the
/// wall.
pub(crate) fn any_deeper<L: Lumen + ?Sized>(
    rod: &Rod,
    lumen: &L,
    from: usize,
    depth_mm: f64,
) -> bool {
    (from.max(1)..rod.x.len())
        .any(|k| lumen.wall(rod.x[k]).signed_distance_mm + rod.radius[k] > depth_mm)
}

/// Nodes the catheter has just covered (beyond `old_cath_mm`) are thicker now (its outer
/// radius instead of the wire's): where that puts them in the wall they are moved in by the
/// difference (a wire lying on the wall would otherwise start the substep with k_w·0.1 mm
/// of wall force).
pub(crate) fn fit_newly_covered<L: Lumen + ?Sized>(rod: &mut Rod, lumen: &L, old_cath_mm: f64) {
    for k in 1..rod.x.len() {
        let q = rod.s[k];
        if q <= old_cath_mm || !rod.cath_outer[k] {
            continue;
        }
        let w = lumen.wall(rod.x[k]);
        let g = w.signed_distance_mm + rod.radius[k];
        if g > 0.0 {
            rod.x[k] -= w.normal * g;
        }
    }
}

/// New tip material (nodes from `first_new` on, extrapolated beyond the old distal end):
/// a tip pushed head-on, deep into a wall (more than half its last edge), spreads the extra
/// length over the rod instead ([`Rod::squeeze_into_old`]); other new nodes in the wall are
/// pulled onto it, then put back at their edge length from the previous node and pulled on
/// again (a shortened last edge would cost ~E·A/ℓ·Δ ≈ 1 N of spurious axial force).
/// `advanced`: a device advanced this substep.
pub(crate) fn place_new_tip<L: Lumen + ?Sized>(
    rod: &mut Rod,
    lumen: &L,
    first_new: usize,
    advanced: bool,
) {
    let n = rod.edges();
    if n >= 1 && first_new <= n && advanced {
        let w = lumen.wall(rod.x[n]);
        if w.signed_distance_mm + rod.radius[n] > 0.5 * rod.rest_len[n - 1] {
            rod.squeeze_into_old();
        }
    }
    for k in first_new.max(1)..rod.x.len() {
        let w = lumen.wall(rod.x[k]);
        let g = w.signed_distance_mm + rod.radius[k];
        if g > 0.0 {
            let onto = rod.x[k] - w.normal * g;
            let prev = rod.x[k - 1];
            let len = rod.rest_len[k - 1];
            let mut q = prev + (onto - prev).normalize_or(rod.dir) * len;
            let w2 = lumen.wall(q);
            let g2 = w2.signed_distance_mm + rod.radius[k];
            if g2 > 0.0 {
                q -= w2.normal * g2;
            }
            rod.x[k] = q;
        }
    }
}
