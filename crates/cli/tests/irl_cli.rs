//! `endonav irl train` and `endonav irl eval` end to end on a tiny set (issue 14): expert
//! demonstrations recorded with `endonav demo record` on vasc01, a few hundred iterations,
//! the run folder holds what docs/irl.md lists, and the checks are printed. Bad input is an
//! error message, not a panic.

mod common;
use common::run;
use std::path::{Path, PathBuf};
use std::process::Output;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-irl-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn irl_train_then_eval_on_expert_demonstrations() {
    let root = tmp("run");
    let demos = root.join("demos");
    let model = root.join("irl-right");
    // 2 demonstrations per side on vasc01 (the paper's protocol, for one case).
    ok(&run(&[
        "demo",
        "record",
        "--per-case",
        "2",
        "--cases",
        "vasc01",
        "--threads",
        "2",
        "--out",
        s(&demos),
    ]));
    let train = run(&[
        "irl",
        "train",
        "--demos",
        s(&demos),
        "--side",
        "right",
        "--out",
        s(&model),
        "--iterations",
        "200",
        "--threads",
        "2",
    ]);
    ok(&train);
    let stdout = String::from_utf8_lossy(&train.stdout);
    assert!(
        stdout.contains("demonstration vs random states"),
        "{stdout}"
    );

    // The run folder: a model env loads, the resolved config, the loss curve.
    let net = env::IrlRewardNet::load(&model).unwrap();
    assert_eq!(net.side, Some(anatomy::Side::Right));
    assert_eq!(net.info.iterations, 200);
    assert_eq!(net.info.demonstrations, 2);
    assert!(net.info.background > 0);
    assert!(
        !net.input_mask[26..30].iter().any(|&m| m),
        "previous action masked"
    );
    let config = std::fs::read_to_string(model.join("config.toml")).unwrap();
    let config: toml::Value = toml::from_str(&config).unwrap();
    assert_eq!(config["iterations"].as_integer(), Some(200));
    assert_eq!(config["alpha"].as_float(), Some(0.1));
    let csv = std::fs::read_to_string(model.join("loss.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[0].starts_with("iteration,loss"));
    // iteration 1, every 10th, the last
    assert_eq!(rows.len(), 1 + 1 + 20);
    let losses: Vec<f64> = rows[1..]
        .iter()
        .map(|r| r.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(losses.iter().all(|l| l.is_finite() && *l >= 0.0));
    assert!(
        losses.last() < losses.first(),
        "the loss descends: {losses:?}"
    );
    let png = std::fs::read(model.join("loss_curve.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // A second train into the same folder needs --force.
    let again = run(&[
        "irl",
        "train",
        "--demos",
        s(&demos),
        "--side",
        "right",
        "--out",
        s(&model),
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));

    // eval: the checks, as JSON, on new background rollouts (seed 1).
    let eval = run(&[
        "irl",
        "eval",
        s(&model),
        "--demos",
        s(&demos),
        "--threads",
        "2",
        "--json",
    ]);
    ok(&eval);
    let r: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(r["side"], "right");
    assert_eq!(r["demonstrations"].as_u64(), Some(2));
    let rep = &r["report"];
    for k in ["route_vs_wrong_branch", "demo_vs_random", "demo_vs_push"] {
        let a = &rep[k];
        assert!(a["positives"].as_u64().is_some(), "{k}: {a}");
        if let Some(v) = a["auc"].as_f64() {
            assert!((0.0..=1.0).contains(&v), "{k}: {v}");
        }
    }
    let demo_vs_random = rep["demo_vs_random"]["auc"].as_f64();
    assert!(
        demo_vs_random.is_some(),
        "random rollouts share distance bins with the demonstrations"
    );
    assert!(rep["learned_term_sd"].as_f64().unwrap() >= 0.0);
    assert!(rep["dense_term_mean_abs"].as_f64().unwrap() > 0.0);
    // The table form prints the same checks.
    let table = run(&[
        "irl",
        "eval",
        s(&model),
        "--demos",
        s(&demos),
        "--threads",
        "2",
    ]);
    ok(&table);
    let text = String::from_utf8_lossy(&table.stdout);
    for line in [
        "on-route vs wrong-branch states",
        "demonstration vs random states",
        "R3's learned term",
    ] {
        assert!(text.contains(line), "{text}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn irl_bad_input_is_an_error_message() {
    let root = tmp("bad");
    let out_dir = root.join("out");
    let o = s(&out_dir);
    for (args, want) in [
        (
            vec![
                "irl",
                "train",
                "--demos",
                "/nonexistent/demos",
                "--side",
                "right",
                "--out",
                o,
            ],
            "/nonexistent/demos",
        ),
        (
            vec!["irl", "train", "--demos", "x", "--side", "both", "--out", o],
            "right or left",
        ),
        (
            vec!["irl", "eval", "/nonexistent/model", "--demos", "x"],
            "/nonexistent/model",
        ),
        (
            vec!["irl", "eval", "m", "--demos", "x", "--bin-mm", "0"],
            "--bin-mm",
        ),
    ] {
        let out = run(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
