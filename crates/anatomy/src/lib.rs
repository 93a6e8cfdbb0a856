//! Cerebral vessel anatomy for endonav.
//!
//! **Model.** A case is a [`VesselTree`] (centerline polylines with a lumen radius per
//! point, anatomical labels, joints at bifurcations) plus the devices' insertion point in
//! each cervical ICA and ten targets along each MCA. The lumen is the union of the
//! branches' tubes (or an imported wall mesh when a case carries one).
//!
//! **Units and frame.** Millimetres everywhere; world frame is LPS as in DICOM and 3D
//! Slicer markups: +x toward the patient's left, +y posterior, +z superior. The
//! anterior–posterior projection looks along +y and keeps (x, z).
//!
//! **Invariants.** A validated tree has ≥ 2 finite, distinct points per branch, one
//! positive radius per point, joints that refer to existing points, and is connected.
//! Every random operation takes an explicit seed.
#![warn(missing_docs)]

mod augment;
mod builtin;
mod case;
mod error;
mod generate;
mod io;
mod lumen;
mod mesh;
mod morphometry;
mod paths;
pub mod render;
mod targets;
mod tree;

pub use augment::{augment, augment_factors, augmented_morphometry, scale, scale_center};
pub use builtin::{
    builtin_case, builtin_params, hard_params, hard_seed, BuiltinSpec, BUILTIN_NAMES,
    BUILTIN_SPECS, HARD_NAMES,
};
pub use case::{
    standard_insertion, standard_targets, Case, Insertion, Provenance, Target, CASE_FORMAT_VERSION,
    INSERTION_ARC_MM, TARGETS_PER_SIDE,
};
pub use error::{AnatomyError, Result};
pub use generate::{
    generate, generate_detailed, Generated, GeneratorParams, SideSpec, SideVariant, SiphonModel,
    SiphonShape, MAX_TORTUOSITY, MIN_TORTUOSITY,
};
pub use io::{
    assemble, build_case, check_manifold, curve_files, curve_format, enclosed_volume_mm3,
    import_folder, lumen_surface, parse_label, read_csv_curve, read_curves, read_mesh,
    read_mesh_report, read_slicer_curve, read_vtp_centerlines, tree_surface, weld_vertices,
    write_csv_curves, write_mesh, write_obj, write_slicer_curve, write_stl, write_tree_csv,
    write_vtp_centerlines, BranchSelector, Curve, CurveFormat, CurveSpec, EdgeStats, ImportReport,
    ImportSpec, InsertionSpec, JoinKind, JoinRecord, ManifoldError, MeshReport, TargetSpec,
    Unjoined,
};
pub use lumen::{
    brute_force_wall, CaseLumen, CenterlineIndex, CenterlineLocation, GridStats, Lumen, MeshLumen,
    TubeLumen, TubeLumenParams, WallSample,
};
pub use mesh::TriMesh;
pub use morphometry::{
    angle_deg, morphometry, self_clearance, side_morphometry, tortuosity, Distribution,
    Morphometry, Polyline, SelfClearance, SideMorphometry, ANGLE_CHORD_MM, BEND_GAP_MM,
    BEND_LIMB_MM, DISTAL_ICA_MM, SELF_CLEARANCE_ARC_EXTRA_MM, SELF_CLEARANCE_ARC_RADII,
    SIPHON_SEARCH_MM, TAKEOFF_CHORDS_MM, TERMINUS_RADIUS_OFFSET_MM, TURN_WINDOW_MM,
};
pub use paths::{CenterlinePath, DistanceField, PathGraph};
pub use render::{render_case, Projection, RenderOptions};
pub use targets::{
    check_targets, m2_trunks, place_targets, place_targets_with, TargetRule, TargetSet,
    TargetViolation, CANDIDATE_STEP_MM, MIN_AUGMENT_SCALE, PLACEMENT_MARGIN_MM, SUCCESS_RADIUS_MM,
    TARGET_SPACING_MM,
};
pub use tree::{
    Artery, Branch, BranchEnd, BranchId, IcaSegment, Joint, Label, SegmentMark, Side, VesselTree,
};
