//! Procedural generator of bilateral anterior cerebral circulations.
//!
//! Why: the paper trained on twelve patient CTAs that are not public. A seeded generator
//! that follows the published anatomy (NOTES.md, "Anatomy numbers") gives any number of
//! plausible vasculatures, and with morphometry targets it reproduces the paper's Table 1
//! (the built-in cases are made by it with fixed parameters).
//!
//! **What it draws**, per side, in LPS mm with the ICA termini near the origin (z ≈ 0):
//! a cervical ICA from the carotid bifurcation in the neck (z ≈ −130) to the skull base, the
//! petrous segment with its genu (vertical ≈ 12 mm, horizontal ≈ 20 mm), the cavernous
//! siphon in one of four shapes (U 36 %, V 31 %, C 27 %, S 6 %), the supraclinoid ICA with
//! ophthalmic, posterior communicating and anterior choroidal side branches, and the
//! terminus split into the M1 (22.5 ± 4 mm, continuing into superior and inferior M2
//! trunks) and the A1, which runs medially and anteriorly to the midline where the A2 goes
//! up and one AComm joins the two sides. Circle-of-Willis variants are drawn at their
//! population frequencies: a hypoplastic A1 (16 % of cases, one side) and a fetal PCA
//! (15 % per side, a large PComm continuing into a PCA).
//!
//! **Tortuosity.** The ICA is first drawn as a smooth spline through anatomical landmarks
//! (the "natural" course), whose bends are widened where needed to at least 1.6 lumen
//! radii. One shape knob `k` then reshapes it: every turn of the centerline is scaled by
//! a curvature gain (`k` for `k ≤ 1`, rising to 1.15 at `k = 2`) and the course is
//! re-integrated from the terminus backward in its parallel-transport frame, so arc length
//! is kept, curvature is scaled exactly (a flatter ICA never gets a tighter bend), and the
//! terminus and its last ≈15 mm never move. The cervical segment is then turned back to its
//! natural orientation below the skull base, and half of the skull base's horizontal drift
//! is undone by a smooth displacement that fades out toward the terminus (undoing all of
//! it would leave no room for the straightest Table 1 ICAs). Above `k = 1` a helical cervical coil of
//! amplitude `(k − 1) × 5 mm` is added (the coiled cervical ICA of older patients). A
//! bracketing scan over `k ∈ [0.3, 5]` plus Illinois regula falsi finds the `k` that gives
//! the asked tortuosity to 1e-6. Requests outside `[1.02, 2.5]`, or outside what the drawn
//! anatomy can reach (typically ≈1.03 to 1.7–2.2), are errors naming the reachable range.
//!
//! **Terminus.** The M1 and the A1 leave the ICA at their take-off angles, drawn from the
//! literature (MCA 43.7 ± 9.4°, total bifurcation 143.7 ± 10.7°, so the ACA ≈ 100°; Acta
//! Neurochir, doi 10.1007/s00701-005-0682-4) against the ICA's last 4 mm, and keep them over
//! their first 5.5 mm (or less on a short branch), where a wire tip meets them and where
//! `anatomy::morphometry` reads its 3 and 5 mm take-off angles; only then do they curve.
//! The ICA tapers to a terminus radius 1.0–1.4 × the M1 origin radius (ICA/MCA ≈ 1.16 at
//! the terminus, same source), so the M1's tube starts inside the ICA's.
//!
//! **Junctions.** Every child branch starts exactly at its host point with a radius at most
//! the host's; continuing branches (A2 after the A1, PCA after a fetal PComm) start with the
//! host's end tangent and radius; side branches leave at 65–100° with a radius at most 60 %
//! of the host's, so the union of tubes is watertight with no step into a child.

mod branches;
mod curves;
mod ica;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::case::{standard_insertion, standard_targets, Case, Provenance, CASE_FORMAT_VERSION};
use crate::error::{AnatomyError, Result};
use crate::tree::{Side, VesselTree};

pub use ica::{MAX_TORTUOSITY, MIN_TORTUOSITY};

/// Shape of the cavernous siphon in a lateral view (Krayenbühl's classes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SiphonShape {
    /// Round anterior genu with near-parallel limbs (36 %).
    U,
    /// Sharp anterior genu with diverging limbs (31 %).
    V,
    /// Wide, open C-shaped curve (27 %).
    C,
    /// Double (S-shaped) siphon with an extra loop in the cavernous segment (6 %).
    S,
}

impl SiphonShape {
    /// All shapes in the order of [`GeneratorParams::siphon_shape_frequencies`].
    pub const ALL: [SiphonShape; 4] = [
        SiphonShape::U,
        SiphonShape::V,
        SiphonShape::C,
        SiphonShape::S,
    ];
}

/// How the generator draws the cavernous siphon.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SiphonModel {
    /// Splines through per-class landmark templates, scaled with the ICA's shape knob (the
    /// built-ins' siphon; its C4 bend reads ≈ 20° below the literature and it has no loop
    /// ≥ 100° over 10 mm).
    #[default]
    Landmarks,
    /// Circular-arc bends drawn from the CTA literature (C4 87.2 ± 16.7°, C5
    /// 49.2 ± 16.0°; see `docs/anatomy.md`), the V class with the tightest genu, kept
    /// (not tightened) by the shape knob; the ICA gets a clinoid segment mark. Used by the
    /// hard cases.
    Drawn,
}

/// What to ask of one side; every `None` is drawn from the seed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SideSpec {
    /// Target ICA tortuosity (geodesic / euclidean length, in [1.02, 2.5]); default `None`:
    /// drawn from N([`GeneratorParams::tortuosity_mean`], [`GeneratorParams::tortuosity_sd`]).
    pub ica_tortuosity: Option<f64>,
    /// ICA radius at its cervical origin, mm; default `None`: drawn from N(2.9, 0.45) in [1.8, 4.5].
    pub ica_radius_mm: Option<f64>,
    /// MCA (M1) radius at its origin, mm; default `None`: drawn from N(1.35, 0.18) in [0.9, 1.9].
    pub mca_radius_mm: Option<f64>,
    /// Siphon shape; default `None`: drawn at [`GeneratorParams::siphon_shape_frequencies`].
    pub siphon_shape: Option<SiphonShape>,
    /// Fetal PCA on this side; default `None`: drawn with [`GeneratorParams::fetal_pca_probability`].
    pub fetal_pca: Option<bool>,
    /// Hypoplastic A1 on this side; default `None`: drawn with
    /// [`GeneratorParams::hypoplastic_a1_probability`] (per case, one side).
    pub hypoplastic_a1: Option<bool>,
    /// Siphon C4 (genu) bend, degrees, in [45.6, 128.9] (the CTA literature's
    /// 87.2 ± 16.7° ± 2.5 SD); default `None`: drawn from that distribution.
    pub c4_bend_deg: Option<f64>,
    /// Siphon C5 bend, degrees, in [9.2, 89.2] (49.2 ± 16.0° ± 2.5 SD); default `None`:
    /// drawn from that distribution.
    pub c5_bend_deg: Option<f64>,
}

/// Parameters of the generator. `Default` gives a typical anatomy with population
/// frequencies for the variants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorParams {
    /// Case name written into the case; default `"generated"`.
    pub name: String,
    /// Requests for the right side; default: nothing asked.
    pub right: SideSpec,
    /// Requests for the left side; default: nothing asked.
    pub left: SideSpec,
    /// Centerline point spacing, mm (upper bound; each branch uses the largest uniform
    /// spacing ≤ this); default 0.75, allowed [0.3, 1.0].
    pub point_spacing_mm: f64,
    /// Mean of the drawn ICA tortuosity when none is asked; default 1.27 (Table 1 mean).
    pub tortuosity_mean: f64,
    /// Standard deviation of the drawn ICA tortuosity; default 0.12 (Table 1 spread).
    /// Draws are clamped to [1.08, 1.65] and to what the drawn anatomy can reach.
    pub tortuosity_sd: f64,
    /// Probabilities of the siphon shapes U, V, C, S (normalised); default [0.36, 0.31, 0.27, 0.06].
    pub siphon_shape_frequencies: [f64; 4],
    /// Probability of a fetal PCA, per side; default 0.15.
    pub fetal_pca_probability: f64,
    /// Probability that a case has a hypoplastic A1 (on one side, chosen evenly); default 0.16.
    pub hypoplastic_a1_probability: f64,
    /// Mean cervical ICA length (bifurcation to skull base), mm; default 85 (SD 10, in [65, 110]).
    pub cervical_length_mm: f64,
    /// Mean M1 length, mm; default 22.5 (SD 4, in [15, 32]).
    pub m1_length_mm: f64,
    /// ICA radius taper from the cavernous segment to the terminus, mm per mm; default 0.04.
    pub ica_taper_mm_per_mm: f64,
    /// How the siphon is drawn; default [`SiphonModel::Landmarks`].
    pub siphon_model: SiphonModel,
}

impl Default for GeneratorParams {
    fn default() -> Self {
        GeneratorParams {
            name: "generated".into(),
            right: SideSpec::default(),
            left: SideSpec::default(),
            point_spacing_mm: 0.75,
            tortuosity_mean: 1.27,
            tortuosity_sd: 0.12,
            siphon_shape_frequencies: [0.36, 0.31, 0.27, 0.06],
            fetal_pca_probability: 0.15,
            hypoplastic_a1_probability: 0.16,
            cervical_length_mm: 85.0,
            m1_length_mm: 22.5,
            ica_taper_mm_per_mm: 0.04,
            siphon_model: SiphonModel::Landmarks,
        }
    }
}

impl GeneratorParams {
    /// The request for `side`.
    pub fn side(&self, side: Side) -> &SideSpec {
        match side {
            Side::Right => &self.right,
            Side::Left => &self.left,
        }
    }

    /// The request for `side`, mutable.
    pub fn side_mut(&mut self, side: Side) -> &mut SideSpec {
        match side {
            Side::Right => &mut self.right,
            Side::Left => &mut self.left,
        }
    }

    /// Check ranges; errors name the parameter.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, message: String| Err(AnatomyError::Param { name, message });
        if !(0.3..=1.0).contains(&self.point_spacing_mm) {
            return bad(
                "point_spacing_mm",
                format!("must be in [0.3, 1.0] mm, is {}", self.point_spacing_mm),
            );
        }
        let probs = [
            ("fetal_pca_probability", self.fetal_pca_probability),
            (
                "hypoplastic_a1_probability",
                self.hypoplastic_a1_probability,
            ),
        ];
        for (name, p) in probs {
            if !(0.0..=1.0).contains(&p) {
                return bad(name, format!("must be a probability in [0, 1], is {p}"));
            }
        }
        let f = self.siphon_shape_frequencies;
        if f.iter().any(|x| !(x.is_finite() && *x >= 0.0)) || f.iter().sum::<f64>() <= 0.0 {
            return bad(
                "siphon_shape_frequencies",
                format!("must be ≥ 0 with a positive sum, are {f:?}"),
            );
        }
        if !(1.0..=2.5).contains(&self.tortuosity_mean)
            || !(0.0..=0.5).contains(&self.tortuosity_sd)
        {
            return bad(
                "tortuosity_mean",
                format!(
                    "mean must be in [1, 2.5] and SD in [0, 0.5], are {} and {}",
                    self.tortuosity_mean, self.tortuosity_sd
                ),
            );
        }
        if !(50.0..=130.0).contains(&self.cervical_length_mm) {
            return bad(
                "cervical_length_mm",
                format!("must be in [50, 130] mm, is {}", self.cervical_length_mm),
            );
        }
        if !(10.0..=40.0).contains(&self.m1_length_mm) {
            return bad(
                "m1_length_mm",
                format!("must be in [10, 40] mm, is {}", self.m1_length_mm),
            );
        }
        if !(0.0..=0.1).contains(&self.ica_taper_mm_per_mm) {
            return bad(
                "ica_taper_mm_per_mm",
                format!("must be in [0, 0.1] mm/mm, is {}", self.ica_taper_mm_per_mm),
            );
        }
        for side in Side::BOTH {
            let s = self.side(side);
            let l = side.letter();
            if let Some(t) = s.ica_tortuosity {
                if !(MIN_TORTUOSITY..=MAX_TORTUOSITY).contains(&t) {
                    return bad(
                        "ica_tortuosity",
                        format!(
                            "{l}ICA tortuosity {t} is unreachable: the generator makes ICAs with \
                             tortuosity in [{MIN_TORTUOSITY}, {MAX_TORTUOSITY}]"
                        ),
                    );
                }
            }
            if let Some(r) = s.ica_radius_mm {
                if !(0.5..=8.0).contains(&r) {
                    return bad(
                        "ica_radius_mm",
                        format!("{l}ICA radius must be in [0.5, 8] mm, is {r}"),
                    );
                }
            }
            for (name, v, range) in [
                ("c4_bend_deg", s.c4_bend_deg, ica::C4_RANGE_DEG),
                ("c5_bend_deg", s.c5_bend_deg, ica::C5_RANGE_DEG),
            ] {
                if let Some(v) = v {
                    if !(range.0..=range.1).contains(&v) {
                        return bad(
                            name,
                            format!(
                                "{l}ICA {name} must be in [{:.1}, {:.1}]° (the literature's \
                                 mean ± 2.5 SD), is {v}",
                                range.0, range.1
                            ),
                        );
                    }
                }
            }
            if let Some(r) = s.mca_radius_mm {
                if !(0.4..=3.0).contains(&r) {
                    return bad(
                        "mca_radius_mm",
                        format!("{l}MCA radius must be in [0.4, 3] mm, is {r}"),
                    );
                }
            }
        }
        Ok(())
    }
}

/// The variants one side of a generated case ended up with.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideVariant {
    /// Siphon shape.
    pub siphon_shape: SiphonShape,
    /// Fetal PCA on this side.
    pub fetal_pca: bool,
    /// Hypoplastic A1 on this side.
    pub hypoplastic_a1: bool,
    /// The ICA shape knob the tortuosity solve settled on (1 = the natural course).
    pub shape_knob: f64,
    /// The ICA tortuosity it was solved for.
    pub target_tortuosity: f64,
}

/// A generated case and what was drawn for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// The case.
    pub case: Case,
    /// Right-side variants.
    pub right: SideVariant,
    /// Left-side variants.
    pub left: SideVariant,
}

impl Generated {
    /// The variants of `side`.
    pub fn side(&self, side: Side) -> &SideVariant {
        match side {
            Side::Right => &self.right,
            Side::Left => &self.left,
        }
    }
}

/// Generate a case from `params` and `seed` (same inputs → same case, bit for bit).
///
/// ```
/// use anatomy::{generate, morphometry, GeneratorParams};
/// let mut params = GeneratorParams::default();
/// params.right.ica_tortuosity = Some(1.3);
/// params.right.mca_radius_mm = Some(1.2);
/// let case = generate(&params, 7).unwrap();
/// let m = morphometry(&case);
/// assert!((m.rica_tortuosity.unwrap() - 1.3).abs() < 1e-4);
/// assert_eq!(m.rmca_radius_mm, Some(1.2));
/// assert_eq!(case, generate(&params, 7).unwrap());
/// ```
pub fn generate(params: &GeneratorParams, seed: u64) -> Result<Case> {
    generate_detailed(params, seed).map(|g| g.case)
}

/// Random draws for one side (all drawn, in a fixed order, whatever is asked, so that a
/// seed gives the same anatomy with or without targets).
#[derive(Clone, Debug)]
pub(crate) struct SideDraws {
    pub side: Side,
    pub siphon_shape: SiphonShape,
    pub fetal_pca: bool,
    pub target_tortuosity: f64,
    pub target_is_asked: bool,
    pub ica_radius_mm: f64,
    pub mca_radius_mm: f64,
    pub ica: ica::IcaDraws,
    pub distal: branches::DistalDraws,
}

impl SideDraws {
    /// The ICA radius at the terminus, mm: the M1 origin radius times the drawn terminus
    /// ratio (≥ 1, so the M1's tube starts inside the ICA's).
    pub(crate) fn ica_terminus_radius_mm(&self) -> f64 {
        self.mca_radius_mm * self.distal.terminus_ratio
    }
}

/// Draws shared by both sides.
#[derive(Clone, Debug)]
pub(crate) struct SharedDraws {
    pub hypoplastic_radius_mm: f64,
    pub acomm_length_mm: f64,
    pub acomm_radius_mm: f64,
    /// A1/A2 junction offset from the termini's mean (y, z), mm.
    pub junction_dy_mm: f64,
    pub junction_dz_mm: f64,
}

/// Mixed into the seed of the drawn siphon's random stream.
const SIPHON_STREAM: u64 = 0x5199_0A11_C4C5_0011;

/// Seeded sampling helpers.
pub(crate) struct Draw(ChaCha8Rng);

impl Draw {
    /// Normal(mean, sd) clamped to [lo, hi].
    pub fn normal(&mut self, mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
        let z: f64 = self.0.sample(StandardNormal);
        (mean + sd * z).clamp(lo, hi)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.random::<f64>()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.0.random::<f64>() < p
    }
}

fn draw_side(d: &mut Draw, ds: &mut Draw, params: &GeneratorParams, side: Side) -> SideDraws {
    let spec = params.side(side);
    let f = params.siphon_shape_frequencies;
    let u = d.uniform(0.0, f.iter().sum());
    let mut acc = 0.0;
    let mut shape = SiphonShape::S;
    for (k, s) in SiphonShape::ALL.iter().enumerate() {
        acc += f[k];
        if u < acc {
            shape = *s;
            break;
        }
    }
    let fetal = d.chance(params.fetal_pca_probability);
    let tort = d.normal(params.tortuosity_mean, params.tortuosity_sd, 1.08, 1.65);
    let r_ica = d.normal(2.9, 0.45, 1.8, 4.5);
    let r_mca = d.normal(1.35, 0.18, 0.9, 1.9);
    let mut ica = ica::IcaDraws::draw(d, ds, params);
    ica.ask_bends(spec.c4_bend_deg, spec.c5_bend_deg);
    let distal = branches::DistalDraws::draw(d, params);
    SideDraws {
        side,
        siphon_shape: spec.siphon_shape.unwrap_or(shape),
        fetal_pca: spec.fetal_pca.unwrap_or(fetal),
        target_tortuosity: spec.ica_tortuosity.unwrap_or(tort),
        target_is_asked: spec.ica_tortuosity.is_some(),
        ica_radius_mm: spec.ica_radius_mm.unwrap_or(r_ica),
        mca_radius_mm: spec.mca_radius_mm.unwrap_or(r_mca),
        ica,
        distal,
    }
}

/// Generate a case and report the variants drawn for it.
pub fn generate_detailed(params: &GeneratorParams, seed: u64) -> Result<Generated> {
    params.validate()?;
    let mut d = Draw(ChaCha8Rng::seed_from_u64(seed));
    // Shared draws first, then right, then left: a fixed order.
    let hyp = d.chance(params.hypoplastic_a1_probability);
    let hyp_side = if d.chance(0.5) {
        Side::Right
    } else {
        Side::Left
    };
    let shared = SharedDraws {
        hypoplastic_radius_mm: d.normal(0.5, 0.05, 0.35, 0.65),
        acomm_length_mm: d.normal(2.5, 0.5, 1.5, 4.0),
        acomm_radius_mm: d.normal(0.75, 0.1, 0.5, 1.0),
        junction_dy_mm: d.normal(-8.0, 1.2, -11.0, -5.0),
        junction_dz_mm: d.normal(4.5, 1.2, 1.5, 7.5),
    };
    // The drawn siphon's values come from a stream of their own (the landmark siphon's
    // cases stay what they were).
    let mut ds = Draw(ChaCha8Rng::seed_from_u64(seed ^ SIPHON_STREAM));
    let right = draw_side(&mut d, &mut ds, params, Side::Right);
    let left = draw_side(&mut d, &mut ds, params, Side::Left);
    // Explicit hypoplastic-A1 requests override the draw (both sides may be asked).
    let mut hyp_sides = [
        hyp && hyp_side == Side::Right,
        hyp && hyp_side == Side::Left,
    ];
    for (k, side) in Side::BOTH.into_iter().enumerate() {
        if let Some(h) = params.side(side).hypoplastic_a1 {
            hyp_sides[k] = h;
        }
    }

    let spacing = params.point_spacing_mm;
    let icas = [
        ica::build_ica(&right, params, spacing)?,
        ica::build_ica(&left, params, spacing)?,
    ];
    // The A1/A2 junctions sit either side of the midline, anterior to and above the termini.
    let t_mean = (*icas[0].points.last().unwrap() + *icas[1].points.last().unwrap()) * 0.5;
    let junction = DVec3::new(
        0.5 * shared.acomm_length_mm,
        t_mean.y + shared.junction_dy_mm,
        t_mean.z + shared.junction_dz_mm,
    );
    let mut tree = VesselTree::default();
    let mut variants = Vec::new();
    let mut ends = Vec::new();
    for (k, (sd, built)) in [&right, &left].into_iter().zip(icas).enumerate() {
        variants.push(SideVariant {
            siphon_shape: sd.siphon_shape,
            fetal_pca: sd.fetal_pca,
            hypoplastic_a1: hyp_sides[k],
            shape_knob: built.knob,
            target_tortuosity: built.target_tortuosity,
        });
        ends.push(branches::build_side(
            &mut tree,
            sd,
            built,
            hyp_sides[k],
            &shared,
            junction,
            spacing,
        )?);
    }
    branches::build_acomm(&mut tree, &ends, &shared, spacing);

    let insertions = Side::BOTH
        .into_iter()
        .filter_map(|s| standard_insertion(&tree, s))
        .collect();
    let targets = Side::BOTH
        .into_iter()
        .flat_map(|s| standard_targets(&tree, s))
        .collect();
    let note = Side::BOTH
        .into_iter()
        .zip(&variants)
        .map(|(s, v)| {
            format!(
                "{}: siphon {:?}{}{}, knob {:.4}",
                s.letter(),
                v.siphon_shape,
                if v.fetal_pca { ", fetal PCA" } else { "" },
                if v.hypoplastic_a1 {
                    ", hypoplastic A1"
                } else {
                    ""
                },
                v.shape_knob
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let case = Case {
        format_version: CASE_FORMAT_VERSION,
        name: params.name.clone(),
        provenance: Provenance {
            source: "generated".into(),
            seed: Some(seed),
            note,
        },
        tree,
        insertions,
        targets,
        wall_mesh: None,
    };
    case.validate()?;
    Ok(Generated {
        case,
        right: variants[0],
        left: variants[1],
    })
}
