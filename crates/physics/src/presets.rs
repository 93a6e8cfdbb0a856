//! Device presets from product and literature data, and whole-scene presets, selectable by
//! name in [`SimParams`]' serde form.
//!
//! **Why named presets.** A study names its devices ("Echelon 10 with a 45° tip"); a config
//! file should too, instead of copying diameters and moduli. Names resolve to plain
//! [`DeviceParams`] when read, and a saved config writes the resolved numbers, so a run
//! folder records what the run used even if a preset changes later. Sources and the choice
//! of the default are in `docs/devices.md`.
//!
//! In TOML (any `SimParams` table, e.g. the env's `[physics]`):
//! ```toml
//! preset = "steve-dualdevice"   # a whole scene: both devices and the wall friction
//! catheter = "echelon10-90"     # then any field overrides it: a device by name ...
//! friction = 0.05
//! [guidewire]                   # ... or as a table with every field
//! outer_diameter_mm = 0.356
//! inner_diameter_mm = 0.0
//! young_modulus_mpa = 43.0
//! poisson_ratio = 0.49
//! length_mm = 300.0
//! tip = { radius_mm = 3.0, angle_rad = 1.0472 }
//! ```

use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_4, PI};
use std::fmt;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};

use crate::params::{DeviceParams, DistalSection, MeshParams, SimParams, SolverParams, TipShape};

/// stEVE's JShaped tip (`eve/intervention/device/jshaped.py` defaults), used for *both*
/// devices of stEVE_bench's two-device scenes: a planar arc of radius 12.1 mm through
/// 0.4π (72°), 15.2 mm long.
pub const STEVE_J_TIP: TipShape = TipShape {
    radius_mm: 12.1,
    angle_rad: 0.4 * PI,
};

/// Arc length over which the pre-shaped Echelon 10 tips turn, mm: an assumption (the
/// product literature we could read shows the bend within the distal few millimetres but
/// gives no dimension); see `docs/devices.md`.
pub const ECHELON_SHAPED_ARC_MM: f64 = 5.0;

/// A named device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DevicePreset {
    /// `synchro14-j`: Stryker Synchro 14 micro-guidewire (0.356 mm, 43 MPa, the paper's)
    /// with stEVE's J tip (12.1 mm, 72°), the tip of the framework the paper builds on.
    Synchro14J,
    /// `synchro14-angled`: Synchro 14 with a hand-shaped 3 mm / 60° curve (lateral reach
    /// 1.5 mm, inside the ICA/M1 lumen radius), endonav's default before the presets.
    Synchro14Angled,
    /// `synchro14-straight`: Synchro 14 as shipped (shapeable, straight tip).
    Synchro14Straight,
    /// `echelon10`: Medtronic Echelon 10 micro-catheter (0.57/0.43 mm, 47 MPa, the
    /// paper's), straight tip.
    Echelon10,
    /// `echelon10-45`: Echelon 10 pre-shaped 45° (turning over the distal 5 mm).
    Echelon10Angle45,
    /// `echelon10-90`: Echelon 10 pre-shaped 90° (turning over the distal 5 mm).
    Echelon10Angle90,
    /// `echelon10-j`: Echelon 10 with stEVE's J tip (12.1 mm, 72°).
    Echelon10J,
    /// `steve-micro-guidewire`: the micro-guidewire of stEVE_bench's two-device scenes
    /// (0.36 mm, 1 MPa, J tip 12.1 mm / 72°, 900 mm).
    SteveMicroGuidewire,
    /// `steve-micro-catheter`: the micro-catheter of stEVE_bench's two-device scenes
    /// (0.7/0.57 mm shaft, 0.6/0.57 mm over its 15.2 mm tip arc, 1 MPa, J tip, 900 mm).
    SteveMicroCatheter,
}

impl DevicePreset {
    /// Every device preset.
    pub const ALL: [DevicePreset; 9] = [
        DevicePreset::Synchro14J,
        DevicePreset::Synchro14Angled,
        DevicePreset::Synchro14Straight,
        DevicePreset::Echelon10,
        DevicePreset::Echelon10Angle45,
        DevicePreset::Echelon10Angle90,
        DevicePreset::Echelon10J,
        DevicePreset::SteveMicroGuidewire,
        DevicePreset::SteveMicroCatheter,
    ];

    /// The name used in config files.
    pub fn name(self) -> &'static str {
        match self {
            DevicePreset::Synchro14J => "synchro14-j",
            DevicePreset::Synchro14Angled => "synchro14-angled",
            DevicePreset::Synchro14Straight => "synchro14-straight",
            DevicePreset::Echelon10 => "echelon10",
            DevicePreset::Echelon10Angle45 => "echelon10-45",
            DevicePreset::Echelon10Angle90 => "echelon10-90",
            DevicePreset::Echelon10J => "echelon10-j",
            DevicePreset::SteveMicroGuidewire => "steve-micro-guidewire",
            DevicePreset::SteveMicroCatheter => "steve-micro-catheter",
        }
    }

    /// The preset of that name, if there is one.
    pub fn from_name(name: &str) -> Option<DevicePreset> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }

    /// The device's parameters.
    pub fn params(self) -> DeviceParams {
        match self {
            DevicePreset::Synchro14J => synchro14(STEVE_J_TIP),
            DevicePreset::Synchro14Angled => synchro14(TipShape {
                radius_mm: 3.0,
                angle_rad: FRAC_PI_3,
            }),
            DevicePreset::Synchro14Straight => synchro14(TipShape::STRAIGHT),
            DevicePreset::Echelon10 => echelon10(TipShape::STRAIGHT),
            DevicePreset::Echelon10Angle45 => echelon10(shaped(FRAC_PI_4)),
            DevicePreset::Echelon10Angle90 => echelon10(shaped(FRAC_PI_2)),
            DevicePreset::Echelon10J => echelon10(STEVE_J_TIP),
            DevicePreset::SteveMicroGuidewire => DeviceParams {
                outer_diameter_mm: 0.36,
                inner_diameter_mm: 0.0,
                young_modulus_mpa: 1.0,
                poisson_ratio: 0.49,
                length_mm: 900.0,
                tip: STEVE_J_TIP,
                distal: None,
            },
            DevicePreset::SteveMicroCatheter => DeviceParams {
                outer_diameter_mm: 0.7,
                inner_diameter_mm: 0.57,
                young_modulus_mpa: 1.0,
                poisson_ratio: 0.49,
                length_mm: 900.0,
                tip: STEVE_J_TIP,
                distal: Some(DistalSection {
                    length_mm: STEVE_J_TIP.arc_length_mm(),
                    outer_diameter_mm: 0.6,
                    inner_diameter_mm: 0.57,
                    young_modulus_mpa: 1.0,
                }),
            },
        }
    }
}

/// Synchro 14: 0.014 in (0.356 mm) solid wire, E = 43 MPa (the paper's tensile test).
fn synchro14(tip: TipShape) -> DeviceParams {
    DeviceParams {
        outer_diameter_mm: 0.356,
        inner_diameter_mm: 0.0,
        young_modulus_mpa: 43.0,
        poisson_ratio: 0.49,
        length_mm: 300.0,
        tip,
        distal: None,
    }
}

/// Echelon 10: 1.7 F (0.57 mm) distal outer and 0.017 in (0.43 mm) inner diameter,
/// E = 47 MPa (the paper's tensile test).
fn echelon10(tip: TipShape) -> DeviceParams {
    DeviceParams {
        outer_diameter_mm: 0.57,
        inner_diameter_mm: 0.43,
        young_modulus_mpa: 47.0,
        poisson_ratio: 0.49,
        length_mm: 300.0,
        tip,
        distal: None,
    }
}

/// A pre-shaped catheter tip turning through `angle_rad` over [`ECHELON_SHAPED_ARC_MM`].
fn shaped(angle_rad: f64) -> TipShape {
    TipShape {
        radius_mm: ECHELON_SHAPED_ARC_MM / angle_rad,
        angle_rad,
    }
}

/// A named scene: both devices and the wall friction (mesh and solver at their defaults).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// `paper` (the default): the paper's named devices, Synchro 14 inside Echelon 10, with
    /// their tensile-test moduli and the J tips (12.1 mm, 72°) that the two-device scenes of
    /// stEVE — the framework the paper builds on — give both devices; wall friction 0.02
    /// (coated devices, see `docs/devices.md`).
    Paper,
    /// `steve-dualdevice`: stEVE_bench's two-device scene (DualDeviceNav and the
    /// neurovascular two-instrument scene): its micro-guidewire and micro-catheter, both J
    /// tips, E = 1 MPa, wall friction 0.001.
    SteveDualdevice,
    /// `straight-catheter`: Synchro 14 with a 3 mm / 60° tip in a straight Echelon 10,
    /// friction 0.02: endonav's default before the presets, kept so earlier results can be
    /// reproduced.
    StraightCatheter,
}

impl Preset {
    /// Every scene preset.
    pub const ALL: [Preset; 3] = [
        Preset::Paper,
        Preset::SteveDualdevice,
        Preset::StraightCatheter,
    ];

    /// The name used in config files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::SteveDualdevice => "steve-dualdevice",
            Preset::StraightCatheter => "straight-catheter",
        }
    }

    /// The preset of that name, if there is one.
    pub fn from_name(name: &str) -> Option<Preset> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The scene's parameters.
    pub fn params(self) -> SimParams {
        let (guidewire, catheter, friction) = match self {
            Preset::Paper => (DevicePreset::Synchro14J, DevicePreset::Echelon10J, 0.02),
            Preset::SteveDualdevice => (
                DevicePreset::SteveMicroGuidewire,
                DevicePreset::SteveMicroCatheter,
                0.001,
            ),
            Preset::StraightCatheter => {
                (DevicePreset::Synchro14Angled, DevicePreset::Echelon10, 0.02)
            }
        };
        SimParams {
            guidewire: guidewire.params(),
            catheter: catheter.params(),
            friction,
            max_push_force_n: 0.1,
            tip_force_length_mm: 3.0,
            mesh: MeshParams::default(),
            solver: SolverParams::default(),
        }
    }
}

fn names<T: Copy>(all: &[T], name: impl Fn(T) -> &'static str) -> String {
    all.iter()
        .map(|&t| format!("\"{}\"", name(t)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every field of a device, as a table gives it (`distal` may be left out).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DeviceTable {
    outer_diameter_mm: f64,
    inner_diameter_mm: f64,
    young_modulus_mpa: f64,
    poisson_ratio: f64,
    length_mm: f64,
    tip: TipShape,
    #[serde(default)]
    distal: Option<DistalSection>,
}

impl<'de> Deserialize<'de> for DeviceParams {
    /// A device is a preset's name or a table of every field.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct DeviceVisitor;
        impl<'de> Visitor<'de> for DeviceVisitor {
            type Value = DeviceParams;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "a device preset name ({}) or a table of every device field",
                    names(&DevicePreset::ALL, DevicePreset::name)
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<DeviceParams, E> {
                DevicePreset::from_name(v)
                    .map(DevicePreset::params)
                    .ok_or_else(|| {
                        E::custom(format!(
                            "unknown device preset \"{v}\" (known: {})",
                            names(&DevicePreset::ALL, DevicePreset::name)
                        ))
                    })
            }
            fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<DeviceParams, M::Error> {
                let t = DeviceTable::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(DeviceParams {
                    outer_diameter_mm: t.outer_diameter_mm,
                    inner_diameter_mm: t.inner_diameter_mm,
                    young_modulus_mpa: t.young_modulus_mpa,
                    poisson_ratio: t.poisson_ratio,
                    length_mm: t.length_mm,
                    tip: t.tip,
                    distal: t.distal,
                })
            }
        }
        deserializer.deserialize_any(DeviceVisitor)
    }
}

/// `SimParams` as a file gives it: a scene preset (default `paper`) and any fields that
/// override it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SimParamsFile {
    preset: Option<String>,
    guidewire: Option<DeviceParams>,
    catheter: Option<DeviceParams>,
    friction: Option<f64>,
    max_push_force_n: Option<f64>,
    tip_force_length_mm: Option<f64>,
    mesh: Option<MeshParams>,
    solver: Option<SolverParams>,
}

impl SimParamsFile {
    /// The preset's parameters with the given fields put in.
    fn resolve(self) -> Result<SimParams, String> {
        let preset = match self.preset.as_deref() {
            None => Preset::Paper,
            Some(name) => Preset::from_name(name).ok_or_else(|| {
                format!(
                    "unknown preset \"{name}\" (known: {})",
                    names(&Preset::ALL, Preset::name)
                )
            })?,
        };
        let base = preset.params();
        Ok(SimParams {
            guidewire: self.guidewire.unwrap_or(base.guidewire),
            catheter: self.catheter.unwrap_or(base.catheter),
            friction: self.friction.unwrap_or(base.friction),
            max_push_force_n: self.max_push_force_n.unwrap_or(base.max_push_force_n),
            tip_force_length_mm: self.tip_force_length_mm.unwrap_or(base.tip_force_length_mm),
            mesh: self.mesh.unwrap_or(base.mesh),
            solver: self.solver.unwrap_or(base.solver),
        })
    }
}

impl<'de> Deserialize<'de> for SimParams {
    /// A scene preset (`preset = "…"`, default `paper`) and any fields that override it;
    /// unknown fields are errors.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        SimParamsFile::deserialize(deserializer)?
            .resolve()
            .map_err(de::Error::custom)
    }
}
