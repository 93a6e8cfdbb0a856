//! `endonav simulate` end to end: the committed push-and-rotate sequence into the right MCA
//! of vasc01 replays to its target (the simulator is deterministic and the defaults
//! unchanged), with modest tip forces, and writes frames and a GIF.
//!
//! The sequence is open loop: a deliberate change to the mechanics or its defaults may move
//! the end point; re-record it then with
//! `endonav simulate --case vasc01 --pilot 9 --out DIR` (its `actions.csv`, with the comment
//! header kept) and look at the GIF.

use std::process::Command;

use anatomy::{builtin_case, Side};
use glam::DVec3;

#[test]
fn push_and_rotate_sequence_reaches_the_distal_m1() {
    let csv = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/vasc01_right_mca_push_rotate.csv"
    );
    let dir = std::env::temp_dir().join(format!("endonav-cli-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_endonav"))
        .args(["simulate", "--case", "vasc01", "--actions", csv, "--out"])
        .arg(&dir)
        .args(["--every", "16", "--width-px", "600"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let tip: Vec<f64> = summary["guidewire_tip_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let tip = DVec3::new(tip[0], tip[1], tip[2]);
    let case = builtin_case("vasc01").unwrap();
    let target = case.targets_on(Side::Right)[9].point_mm;
    let max_force = summary["max_end_of_step_tip_force_n"].as_f64().unwrap();
    let peak = summary["max_tip_force_n"].as_f64().unwrap();
    eprintln!(
        "tip {:.2} mm from target 9, max tip force {max_force:.2e} N at the end of a step, {peak:.2e} N at the end of a substep",
        tip.distance(target)
    );
    assert!(
        tip.distance(target) < 5.0,
        "the wire tip ends at the target"
    );
    assert!(
        max_force > 0.0 && max_force < 0.01,
        "tip forces of order a millinewton"
    );
    // the end of a substep may be far from equilibrium (the solver carries an unconverged
    // substep into the next one): its peak is bounded by the drive's slip force, not by
    // the equilibrium forces
    assert!(peak >= max_force && peak < 0.1, "substep peak {peak} N");
    assert_eq!(summary["rejected_substeps"].as_u64(), Some(0));
    assert!(dir.join("simulation.gif").is_file());
    assert!(dir.join("frame_0000.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}
