//! Issue 20: evaluation reports must not merge cases that share a name.
//!
//! Two different generated cases named alike, evaluated together, give two rows whose numbers
//! equal the two single-case evaluations, and the overall figure is the episode-weighted
//! mean of the rows; `anatomy generate` without `--name` names a case after its file.

mod common;
use common::run;
use std::path::{Path, PathBuf};
use std::process::Output;

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-issue20-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn generate(dir: &Path, seed: &str, file: &str, name: Option<&str>) -> String {
    let out = dir.join(file);
    let mut args = vec![
        "anatomy",
        "generate",
        "--seed",
        seed,
        "--rica-tortuosity",
        "1.6",
        "--lica-tortuosity",
        "1.6",
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(n) = name {
        args.extend(["--name", n]);
    }
    ok(run(&args));
    out.to_str().unwrap().to_string()
}

fn case_name(path: &str) -> String {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["name"].as_str().unwrap().to_string()
}

fn eval(cases: &str) -> serde_json::Value {
    let out = ok(run(&[
        "eval",
        "--controller",
        "push",
        "--cases",
        cases,
        "--episodes",
        "4",
        "--json",
    ]));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn cases_with_one_name_get_one_row_each_equal_to_their_own_evaluation() {
    let dir = tmp("rows");
    let a = generate(&dir, "1", "a.json", Some("same"));
    let b = generate(&dir, "4", "b.json", Some("same"));
    assert_eq!(case_name(&a), case_name(&b));
    let both = eval(&format!("{a},{b}"));
    let per_case = both["per_case"].as_object().unwrap();
    assert_eq!(
        per_case.keys().collect::<Vec<_>>(),
        ["same#1", "same#2"],
        "{per_case:?}"
    );
    // The report says which file each key is.
    let cases = both["cases"].as_array().unwrap();
    assert_eq!(cases[0]["key"], "same#1");
    assert_eq!(cases[0]["source"], a.as_str());
    assert_eq!(cases[1]["source"], b.as_str());
    assert_eq!(cases[1]["name"], "same");
    // Each row equals that case evaluated alone (same episodes: seeds follow the case name).
    for (key, file) in [("same#1", &a), ("same#2", &b)] {
        let alone = eval(file);
        assert_eq!(
            both["per_case"][key], alone["per_case"]["same"],
            "{key} ({file})"
        );
    }
    // The two cases differ, so merging them would have been visible.
    assert_ne!(
        both["per_case"]["same#1"]["trajectory_length_mm"],
        both["per_case"]["same#2"]["trajectory_length_mm"]
    );
    // Overall = episode-weighted mean of the rows.
    let (mut n, mut s, mut steps) = (0.0, 0.0, 0.0);
    for m in per_case.values() {
        let e = m["episodes"].as_f64().unwrap();
        n += e;
        s += e * m["success_rate"].as_f64().unwrap();
        steps += e * m["steps"].as_f64().unwrap();
    }
    let overall = &both["overall"];
    assert_eq!(overall["episodes"].as_f64(), Some(n));
    assert!((overall["success_rate"].as_f64().unwrap() - s / n).abs() < 1e-12);
    assert!((overall["steps"].as_f64().unwrap() - steps / n).abs() < 1e-9);
    // The text table has both rows and says where each came from.
    let text = ok(run(&[
        "eval",
        "--controller",
        "push",
        "--cases",
        &format!("{a},{b}"),
        "--episodes",
        "1",
    ]));
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("same#1") && text.contains("same#2") && text.contains(&b),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn generate_names_the_case_after_its_file_unless_told() {
    let dir = tmp("names");
    let hard1 = generate(&dir, "1", "hard1.json", None);
    assert_eq!(case_name(&hard1), "hard1");
    let named = generate(&dir, "1", "x.json", Some("mine"));
    assert_eq!(case_name(&named), "mine");
    std::fs::remove_dir_all(&dir).unwrap();
}
