//! Issue 11, item 3, from the command line: `anatomy export` writes any case as a case file
//! that re-imports with identical targets (the Slicer output stays), and `--targets` selects
//! the beyond-paper sets.

mod common;
use common::run;
use std::path::PathBuf;
use std::process::Output;

use anatomy::{Case, Side, TargetSet};

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-issue11-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn export_writes_a_case_file_that_reimports_with_identical_targets() {
    let dir = tmp("export");
    let builtin = anatomy::builtin_case("vasc02").unwrap();
    let out = dir.join("vasc02.case.json");
    let text = ok(run(&[
        "anatomy",
        "export",
        "vasc02",
        "--out",
        out.to_str().unwrap(),
    ]));
    let said = String::from_utf8_lossy(&text.stdout);
    assert!(said.contains("mca R 10/L 10"), "{said}");
    let back = Case::load(&out).unwrap();
    assert_eq!(back.targets, builtin.targets);
    assert_eq!(back.insertions, builtin.insertions);
    assert_eq!(back.tree, builtin.tree);

    // A generated case file, exported again with --case-file under another extension.
    let gen = dir.join("g.json");
    ok(run(&[
        "anatomy",
        "generate",
        "--seed",
        "11",
        "--out",
        gen.to_str().unwrap(),
    ]));
    let again = dir.join("g-export.json");
    ok(run(&[
        "anatomy",
        "export",
        gen.to_str().unwrap(),
        "--case-file",
        "--out",
        again.to_str().unwrap(),
    ]));
    let g = Case::load(&gen).unwrap();
    let e = Case::load(&again).unwrap();
    assert_eq!(e.targets, g.targets);
    for side in Side::BOTH {
        assert_eq!(
            e.targets_in(side, TargetSet::Mca).len(),
            anatomy::TARGETS_PER_SIDE
        );
    }

    // .mrk.json still writes Slicer centerlines.
    let mrk = dir.join("vasc02.mrk.json");
    ok(run(&[
        "anatomy",
        "export",
        "vasc02",
        "--out",
        mrk.to_str().unwrap(),
    ]));
    let curves = anatomy::read_slicer_curve(&mrk).unwrap();
    assert_eq!(curves.len(), builtin.tree.branches.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_runs_on_the_beyond_paper_target_sets() {
    for set in ["aca", "m2-superior"] {
        let out = ok(run(&[
            "eval",
            "--controller",
            "push",
            "--cases",
            "vasc05",
            "--targets",
            set,
            "--episodes",
            "2",
            "--threads",
            "1",
            "--json",
        ]));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["overall"].is_object(), "{v}");
    }
    let out = run(&["eval", "--targets", "m2", "--episodes", "1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("m2-superior"), "{err}");
}
