//! Everything beyond the ICA: terminus (M1 → M2 trunks, A1 → A2), side branches of the
//! supraclinoid ICA (ophthalmic, PComm with an optional fetal PCA, anterior choroidal), and
//! the AComm.
//!
//! Built in the side-local frame (ℓ lateral, y posterior, z superior) like the ICA; points
//! are mirrored onto world x when a branch is added to the tree.

use glam::DVec3;

use super::curves::{hermite_dirs, perpendicular, resample, smoothstep, turn, Pen};
use super::ica::BuiltIca;
use super::{Draw, GeneratorParams, SharedDraws, SideDraws};
use crate::error::Result;
use crate::tree::{
    Artery, Branch, BranchEnd, BranchId, IcaSegment, Joint, Label, Side, VesselTree,
};

const LATERAL: DVec3 = DVec3::X;
const MEDIAL: DVec3 = DVec3::NEG_X;
const ANTERIOR: DVec3 = DVec3::NEG_Y;
const POSTERIOR: DVec3 = DVec3::Y;
const UP: DVec3 = DVec3::Z;

/// Largest side-branch radius as a fraction of the host radius at the take-off.
const SIDE_BRANCH_MAX_RATIO: f64 = 0.6;

/// MCA take-off from the ICA axis, mean and SD, degrees: 43.7 ± 9.4° (ICA bifurcation
/// morphometry, Acta Neurochir, doi 10.1007/s00701-005-0682-4).
const MCA_MEAN_DEG: f64 = 43.7;
/// See [`MCA_MEAN_DEG`].
const MCA_SD_DEG: f64 = 9.4;
/// Total bifurcation angle (M1–A1), mean and SD, degrees: 143.7 ± 10.7° (same source), so
/// the ACA leaves the ICA axis at ≈ 100°.
const BIFURCATION_MEAN_DEG: f64 = 143.7;
/// See [`BIFURCATION_MEAN_DEG`].
const BIFURCATION_SD_DEG: f64 = 10.7;
/// SD of the ACA take-off, degrees: the source reports the ACA only as the difference
/// of the two angles above (≈ 100°); its spread is taken as the bifurcation's, ≈ 11°.
const ACA_SD_DEG: f64 = 11.0;
/// ICA terminus radius over the M1 origin radius (drawn with SD 0.08, in [1, 1.4]; never
/// below 1, so the M1's tube starts inside the ICA's). With the ICA's taper and the M1's,
/// the morphometry's ratio read 2 mm either side of the terminus comes out ≈ 1.16, the ICA
/// over MCA diameter at the terminus, 2.9 / 2.5 mm (same source); it is reported, not
/// forced, and Table 1's origin radii stay as given.
const TERMINUS_RATIO_MEAN: f64 = 1.10;
/// Straight first part of the M1 and of the A1, mm: the branch leaves the terminus at its
/// take-off angle and keeps it over the first millimetres a wire tip meets (the 3–5 mm
/// chords of the morphometry), then curves. On the A1 it is at most 0.3 of the chord to
/// the A1/A2 junction (≈ 4 mm), so that the rest can still turn to the junction without a
/// bend tighter than its lumen; the Hermite curve after it starts with the same tangent.
const TAKEOFF_LEAD_MM: f64 = 5.5;
/// Arc over which the M1, after its straight take-off, turns on into its horizontal
/// (sphenoidal) course, mm: ≈ the arc of the M1's single bend before issue 11 (5 mm radius
/// × 62°), so a 40° turn bends at ≈ 8.6 mm radius, far above the M1 lumen (0.9–1.9 mm).
const M1_TURN_MM: f64 = 6.0;
/// Chord over the ICA's last millimetres whose direction is the axis the take-off angles
/// are drawn from, mm: 4 mm, between the morphometry's 3 and 5 mm chords
/// ([`crate::morphometry::TAKEOFF_CHORDS_MM`]).
const APPROACH_CHORD_MM: f64 = 4.0;

/// Random draws for the distal vessels of one side (mm, degrees).
#[derive(Clone, Debug)]
pub(crate) struct DistalDraws {
    m1_len: f64,
    /// MCA take-off from the ICA axis, degrees.
    mca_takeoff_deg: f64,
    /// ACA (A1) take-off from the ICA axis, degrees.
    aca_takeoff_deg: f64,
    /// ICA terminus radius over the M1 origin radius.
    pub(crate) terminus_ratio: f64,
    m1_tilt: f64,
    /// Total turn of the M1 from the ICA axis into its horizontal course, degrees.
    m1_turn_deg: f64,
    m1_curve_deg: f64,
    m1_curve_up: f64,
    m2_beta_deg: [f64; 2],
    m2_len: [f64; 2],
    m2_back_deg: [f64; 2],
    a1_radius: f64,
    a2_len: f64,
    a2_dx: f64,
    oph_radius: f64,
    oph_len: f64,
    oph_angle_deg: f64,
    pcomm_radius: f64,
    pcomm_fetal_radius: f64,
    pcomm_len: f64,
    pcomm_from_end: f64,
    pcomm_angle_deg: f64,
    pca_len: f64,
    acha_radius: f64,
    acha_len: f64,
    acha_from_end: f64,
    acha_angle_deg: f64,
}

impl DistalDraws {
    pub(crate) fn draw(d: &mut Draw, params: &GeneratorParams) -> Self {
        let m1 = params.m1_length_mm;
        // SD 4 mm in [0.67, 1.42] × the mean (GeneratorParams::m1_length_mm); the
        // literature spread (22.5 ± 8.1 mm, docs/anatomy.md) is wider, but a short M1 leaves
        // no room for ten MCA targets clear of the terminus until issue 11's item 3 (targets
        // continuing into the M2) lands.
        let m1_len = d.normal(m1, 4.0, 0.67 * m1, 1.42 * m1);
        // The two take-offs are drawn jointly so that the MCA (43.7 ± 9.4°), the ACA
        // (≈ 100 ± 11°) and their sum, the total bifurcation angle (143.7 ± 10.7°), all
        // have their literature spread: Var(M + A) = Var(M) + Var(A) + 2ρ·SD(M)·SD(A)
        // gives ρ = (10.7² − 9.4² − 11²) / (2 · 9.4 · 11) ≈ −0.46. Draws are kept within
        // ±2.5 SD (MCA 20–67°). The 3D angle between the M1 and the A1 reads ≈ 4° below
        // the sum, as the A1 also runs anteriorly (≈ 19° off the M1's plane).
        let (z1, z2) = (d.normal(0.0, 1.0, -2.5, 2.5), d.normal(0.0, 1.0, -2.5, 2.5));
        let rho = (BIFURCATION_SD_DEG.powi(2) - MCA_SD_DEG.powi(2) - ACA_SD_DEG.powi(2))
            / (2.0 * MCA_SD_DEG * ACA_SD_DEG);
        let mca_takeoff_deg = MCA_MEAN_DEG + MCA_SD_DEG * z1;
        let z_aca = (rho * z1 + (1.0 - rho * rho).sqrt() * z2).clamp(-2.5, 2.5);
        let aca_takeoff_deg = BIFURCATION_MEAN_DEG - MCA_MEAN_DEG + ACA_SD_DEG * z_aca;
        DistalDraws {
            m1_len,
            mca_takeoff_deg,
            aca_takeoff_deg,
            terminus_ratio: d.normal(TERMINUS_RATIO_MEAN, 0.08, 1.0, 1.4),
            m1_tilt: d.normal(0.0, 0.15, -0.3, 0.3),
            m1_turn_deg: d.normal(62.0, 6.0, 48.0, 76.0),
            m1_curve_deg: d.normal(15.0, 8.0, 0.0, 35.0),
            m1_curve_up: d.normal(0.5, 0.3, -0.2, 1.0),
            m2_beta_deg: [
                d.normal(38.0, 7.0, 25.0, 55.0),
                d.normal(38.0, 7.0, 25.0, 55.0),
            ],
            m2_len: [
                d.normal(25.0, 4.0, 18.0, 35.0),
                d.normal(25.0, 4.0, 18.0, 35.0),
            ],
            m2_back_deg: [
                d.normal(55.0, 12.0, 25.0, 85.0),
                d.normal(55.0, 12.0, 25.0, 85.0),
            ],
            a1_radius: d.normal(1.05, 0.1, 0.8, 1.3),
            a2_len: d.normal(35.0, 4.0, 25.0, 45.0),
            a2_dx: d.normal(3.0, 1.0, 1.5, 5.0),
            oph_radius: d.normal(0.7, 0.07, 0.55, 0.85),
            oph_len: d.normal(18.0, 2.0, 14.0, 22.0),
            oph_angle_deg: d.normal(80.0, 6.0, 65.0, 95.0),
            pcomm_radius: d.normal(0.5, 0.1, 0.3, 0.7),
            pcomm_fetal_radius: d.normal(1.0, 0.1, 0.8, 1.2),
            pcomm_len: d.normal(13.0, 2.0, 9.0, 17.0),
            pcomm_from_end: d.normal(5.5, 1.0, 4.0, 8.0),
            pcomm_angle_deg: d.normal(85.0, 6.0, 70.0, 100.0),
            pca_len: d.normal(35.0, 4.0, 28.0, 45.0),
            acha_radius: d.normal(0.45, 0.05, 0.35, 0.55),
            acha_len: d.normal(16.0, 2.0, 12.0, 20.0),
            acha_from_end: d.normal(2.5, 0.5, 1.5, 3.5),
            acha_angle_deg: d.normal(75.0, 6.0, 65.0, 90.0),
        }
    }
}

/// What the AComm needs from one side.
pub(crate) struct SideEnd {
    /// The A1 branch.
    pub a1: BranchId,
}

/// Adds branches of one side, mirroring side-local points onto world x.
struct Builder<'a> {
    tree: &'a mut VesselTree,
    side: Side,
    spacing: f64,
}

impl Builder<'_> {
    fn world(&self, p: DVec3) -> DVec3 {
        match self.side {
            Side::Right => DVec3::new(-p.x, p.y, p.z),
            Side::Left => p,
        }
    }

    /// Resample `dense` (side-local), give it radii from `radius(u)` (u ∈ [0, 1] along the
    /// branch), attach its start to `host` point `host_point`, and add it.
    fn add(
        &mut self,
        name: &str,
        artery: Artery,
        dense: &[DVec3],
        radius: impl Fn(f64) -> f64,
        host: Option<(BranchId, usize)>,
    ) -> (BranchId, Vec<DVec3>) {
        let (local, _) = resample(dense, self.spacing, 2);
        let n = local.len();
        let radii = (0..n).map(|i| radius(i as f64 / (n - 1) as f64)).collect();
        let id = self.tree.branches.len();
        self.tree.branches.push(Branch {
            name: format!("{} {name}", self.side.letter()),
            label: Label::new(artery, self.side),
            points_mm: local.iter().map(|p| self.world(*p)).collect(),
            radii_mm: radii,
            segments: Vec::new(),
        });
        if let Some((host, host_point)) = host {
            self.tree.joints.push(Joint {
                branch: id,
                end: BranchEnd::Start,
                host,
                host_point,
            });
        }
        (id, local)
    }
}

/// Unit tangent of a polyline at point `i` (central difference inside, one-sided at ends).
fn tangent(points: &[DVec3], i: usize) -> DVec3 {
    let a = points[i.saturating_sub(1)];
    let b = points[(i + 1).min(points.len() - 1)];
    (b - a).normalize()
}

/// Linear taper from `r0` to `r0 × end_ratio`.
fn taper(r0: f64, end_ratio: f64) -> impl Fn(f64) -> f64 {
    move |u| r0 * (1.0 - (1.0 - end_ratio) * u)
}

/// Build one side's ICA and distal vessels. `junction` is the A1/A2 junction (side-local).
pub(crate) fn build_side(
    tree: &mut VesselTree,
    sd: &SideDraws,
    ica: BuiltIca,
    hypoplastic_a1: bool,
    shared: &SharedDraws,
    junction: DVec3,
    spacing: f64,
) -> Result<SideEnd> {
    let d = &sd.distal;
    let mut b = Builder {
        tree,
        side: sd.side,
        spacing,
    };
    let ica_id = b.tree.branches.len();
    let n = ica.points.len();
    b.tree.branches.push(Branch {
        name: format!("{} ICA", sd.side.letter()),
        label: Label::new(Artery::Ica, sd.side),
        points_mm: ica.points.iter().map(|p| b.world(*p)).collect(),
        radii_mm: ica.radii.clone(),
        segments: ica.segments.clone(),
    });
    let term = ica.points[n - 1];
    // The ICA axis the take-offs are drawn from: its chord over the last APPROACH_CHORD_MM
    // (what the morphometry reads on 3 and 5 mm chords), not its last segment's tangent.
    let back = ((APPROACH_CHORD_MM / ica.spacing_mm).round() as usize).clamp(1, n - 1);
    let t_end = (ica.points[n - 1] - ica.points[n - 1 - back]).normalize();
    let r_term = ica.radii[n - 1];

    // M1: leaves the terminus at the MCA take-off angle (laterally), straight over its
    // first TAKEOFF_LEAD_MM, turns on over M1_TURN_MM into its horizontal course (in all
    // m1_turn_deg from the ICA axis, as before issue 11), then a gentle curve over the rest.
    let r_m1 = sd.mca_radius_mm;
    let lateral = LATERAL + ANTERIOR * d.m1_tilt;
    let m1_dir0 = turn(t_end, lateral, d.mca_takeoff_deg.to_radians());
    let mut pen = Pen::new(term, m1_dir0);
    let lead = TAKEOFF_LEAD_MM.min(0.4 * d.m1_len);
    pen.arc(lead, 0.0, LATERAL);
    let on = (d.m1_turn_deg - d.mca_takeoff_deg).max(0.0).to_radians();
    let on_len = M1_TURN_MM.min(0.3 * d.m1_len);
    pen.arc(on_len, on, lateral);
    let rest = d.m1_len - lead - on_len;
    let curve_dir = UP * d.m1_curve_up + POSTERIOR * (1.0 - d.m1_curve_up.abs());
    pen.arc(rest, d.m1_curve_deg.to_radians(), curve_dir);
    let (m1, m1_local) = b.add(
        "M1",
        Artery::M1,
        &pen.points,
        taper(r_m1, 0.8),
        Some((ica_id, n - 1)),
    );
    let m1_n = m1_local.len();
    let m1_end = m1_local[m1_n - 1];
    let m1_t = (m1_local[m1_n - 1] - m1_local[m1_n - 2]).normalize();
    let r_m1_end = 0.8 * r_m1;

    // M2 trunks: diverge up and down from the M1 end, then sweep back over the insula.
    let up_e = perpendicular(UP, m1_t);
    for (k, (name, sign, ratio)) in [("M2 sup", 1.0, 0.75), ("M2 inf", -1.0, 0.7)]
        .into_iter()
        .enumerate()
    {
        let start = turn(m1_t, up_e * sign, d.m2_beta_deg[k].to_radians());
        let mut pen = Pen::new(m1_end, start);
        let len = d.m2_len[k];
        pen.arc(0.45 * len, d.m2_back_deg[k].to_radians(), POSTERIOR);
        pen.arc(0.55 * len, 10f64.to_radians(), UP * sign);
        b.add(
            name,
            Artery::M2,
            &pen.points,
            taper(ratio * r_m1_end, 0.8),
            Some((m1, m1_n - 1)),
        );
    }

    // A1: leaves the terminus medially and anteriorly, ends at the A1/A2 junction heading
    // anterior-superior; the A2 continues from there.
    let a1_dir0 = turn(
        t_end,
        MEDIAL + ANTERIOR * 0.35,
        d.aca_takeoff_deg.to_radians(),
    );
    let j_dir = DVec3::new(0.12, -0.55, 0.85).normalize();
    let a1_lead = TAKEOFF_LEAD_MM.min(0.3 * term.distance(junction));
    let lead_end = term + a1_dir0 * a1_lead;
    let mut a1_dense = vec![term];
    a1_dense.extend(hermite_dirs(lead_end, a1_dir0, junction, j_dir, 1.0));
    let r_a2 = 0.95 * d.a1_radius;
    let r_a1 = d.a1_radius.min(0.85 * r_term);
    let a1_radius: Box<dyn Fn(f64) -> f64> = if hypoplastic_a1 {
        let r_h = shared.hypoplastic_radius_mm.min(0.85 * r_term);
        Box::new(move |u| r_h + (r_a2 - r_h) * smoothstep((u - 0.75) / 0.25))
    } else {
        Box::new(move |u| r_a1 + (r_a1.min(r_a2) - r_a1) * u)
    };
    let r_a1_end = a1_radius(1.0);
    let (a1, a1_local) = b.add(
        "A1",
        Artery::A1,
        &a1_dense,
        a1_radius,
        Some((ica_id, n - 1)),
    );
    let a1_n = a1_local.len();
    let a1_t = (a1_local[a1_n - 1] - a1_local[a1_n - 2]).normalize();
    let a2_end = junction
        + DVec3::new(d.a2_dx, 0.0, 0.0)
        + DVec3::new(0.0, -0.3, 0.95).normalize() * (0.9 * d.a2_len);
    let a2_dense = hermite_dirs(
        junction,
        a1_t,
        a2_end,
        DVec3::new(0.0, 0.4, 0.9).normalize(),
        1.0,
    );
    b.add(
        "A2",
        Artery::A2,
        &a2_dense,
        taper(r_a1_end, 0.85),
        Some((a1, a1_n - 1)),
    );

    // Side branches of the supraclinoid ICA.
    let h = ica.spacing_mm;
    let sc_start = ica
        .segments
        .iter()
        .find(|m| m.segment == IcaSegment::Supraclinoid)
        .map_or(n / 2, |m| m.start_point);
    let at_from_end = |mm: f64| ((n - 1) as f64 - mm / h).round().max(sc_start as f64) as usize;
    let side_branch = |b: &mut Builder,
                       name: &str,
                       artery,
                       host_i: usize,
                       toward: DVec3,
                       angle_deg: f64,
                       len: f64,
                       end_dir: DVec3,
                       r: f64| {
        let p = ica.points[host_i];
        let t = tangent(&ica.points, host_i);
        let d0 = turn(t, toward, angle_deg.to_radians());
        let end_dir = end_dir.normalize();
        let dense = hermite_dirs(p, d0, p + end_dir * len, end_dir, 0.8);
        let r = r.min(SIDE_BRANCH_MAX_RATIO * ica.radii[host_i]);
        b.add(name, artery, &dense, taper(r, 0.8), Some((ica_id, host_i)))
    };
    let oph_i = (sc_start + (1.5 / h).round() as usize).min(n - 2);
    side_branch(
        &mut b,
        "OphA",
        Artery::Ophthalmic,
        oph_i,
        ANTERIOR + LATERAL * 0.3 + UP * 0.3,
        d.oph_angle_deg,
        d.oph_len,
        ANTERIOR + LATERAL * 0.35 + UP * 0.15,
        d.oph_radius,
    );
    let pcomm_r = if sd.fetal_pca {
        d.pcomm_fetal_radius
    } else {
        d.pcomm_radius
    };
    let (pcomm, pcomm_local) = side_branch(
        &mut b,
        "PComm",
        Artery::PComm,
        at_from_end(d.pcomm_from_end),
        POSTERIOR + MEDIAL * 0.4 - UP * 0.2,
        d.pcomm_angle_deg,
        d.pcomm_len,
        POSTERIOR + MEDIAL * 0.3 - UP * 0.25,
        pcomm_r,
    );
    if sd.fetal_pca {
        let pn = pcomm_local.len();
        let p_end = pcomm_local[pn - 1];
        let p_t = (pcomm_local[pn - 1] - pcomm_local[pn - 2]).normalize();
        let dir = (POSTERIOR + LATERAL * 0.6 + UP * 0.1).normalize();
        let dense = hermite_dirs(p_end, p_t, p_end + dir * d.pca_len, dir, 1.0);
        let r_end = b.tree.branches[pcomm].radii_mm[pn - 1];
        b.add(
            "PCA",
            Artery::Pca,
            &dense,
            taper(r_end, 0.85),
            Some((pcomm, pn - 1)),
        );
    }
    side_branch(
        &mut b,
        "AChA",
        Artery::AntChoroidal,
        at_from_end(d.acha_from_end),
        POSTERIOR + LATERAL * 0.7,
        d.acha_angle_deg,
        d.acha_len,
        POSTERIOR + LATERAL * 0.8 + UP * 0.15,
        d.acha_radius,
    );
    Ok(SideEnd { a1 })
}

/// The AComm: a straight vessel between the two A1/A2 junctions (right to left).
pub(crate) fn build_acomm(
    tree: &mut VesselTree,
    ends: &[SideEnd],
    shared: &SharedDraws,
    spacing: f64,
) {
    let (ra, la) = (ends[0].a1, ends[1].a1);
    let rb = &tree.branches[ra];
    let lb = &tree.branches[la];
    let (p0, p1) = (*rb.points_mm.last().unwrap(), *lb.points_mm.last().unwrap());
    let r = shared.acomm_radius_mm.min(
        0.9 * rb
            .radii_mm
            .last()
            .unwrap()
            .min(*lb.radii_mm.last().unwrap()),
    );
    let (pts, _) = resample(&[p0, p1], spacing.min(0.5), 3);
    let (rn, ln) = (rb.len(), lb.len());
    let id = tree.branches.len();
    tree.branches.push(Branch {
        name: "AComm".into(),
        label: Label {
            artery: Artery::AComm,
            side: None,
        },
        radii_mm: vec![r; pts.len()],
        points_mm: pts,
        segments: Vec::new(),
    });
    tree.joints.push(Joint {
        branch: id,
        end: BranchEnd::Start,
        host: ra,
        host_point: rn - 1,
    });
    tree.joints.push(Joint {
        branch: id,
        end: BranchEnd::End,
        host: la,
        host_point: ln - 1,
    });
}
