//! `endonav eval` and `endonav demo` end to end: the JSON report has the documented keys and
//! consistent numbers, the expert beats the baselines, demonstrations round-trip through
//! their on-disk format, bad input is an error message (not a panic).

mod common;
use common::run;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn eval_json_report_has_the_paper_metrics_per_case() {
    let render = tmp("render");
    let out = run(&[
        "eval",
        "--controller",
        "expert",
        "--baselines",
        "--cases",
        "vasc01,vasc11",
        "--episodes",
        "4",
        "--json",
        "--render",
        render.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let keys = [
        "episodes",
        "success_rate",
        "procedure_time_s",
        "path_ratio",
        "mean_tip_force_n",
        "max_tip_force_n",
    ];
    for m in [
        &r["overall"],
        &r["per_case"]["vasc01"],
        &r["per_case"]["vasc11"],
    ] {
        for k in keys {
            assert!(!m[k].is_null(), "missing {k} in {m}");
        }
        let s = m["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s));
    }
    assert_eq!(r["overall"]["episodes"].as_u64(), Some(8));
    assert_eq!(r["per_case"]["vasc01"]["episodes"].as_u64(), Some(4));
    let expert = r["overall"]["success_rate"].as_f64().unwrap();
    assert!(expert >= 0.75, "expert success {expert}");
    let random = r["baselines"]["random"]["overall"]["success_rate"]
        .as_f64()
        .unwrap_or_else(|| panic!("no random baseline in {}", r["baselines"]));
    assert!(random < expert);
    // Every baseline of the library's list, on the same episodes, with the force keys.
    for b in env::evaluation::BASELINES {
        let o = &r["baselines"][*b]["overall"];
        assert_eq!(o["episodes"].as_u64(), Some(8), "baseline {b}: {o}");
    }
    for k in [
        "mean_catheter_tip_force_n",
        "max_catheter_tip_force_n",
        "mean_lead_tip_force_n",
        "max_lead_tip_force_n",
        "force_penalised_step_share",
        "force_penalty_per_step",
        "max_force_penalty",
        "dense_reward_per_step",
        "progress_reward_per_step",
    ] {
        let v = r["overall"][k]
            .as_f64()
            .unwrap_or_else(|| panic!("missing {k}"));
        assert!(v.is_finite(), "{k} = {v}");
    }
    // A covered pair's tip presses the wall too: the catheter's and the lead's tip forces
    // are reported, and the lead's maximum is one of the two devices' maxima at most.
    let o = &r["overall"];
    let f = |k: &str| o[k].as_f64().unwrap();
    assert!(f("max_lead_tip_force_n") <= f("max_tip_force_n").max(f("max_catheter_tip_force_n")));
    assert!((0.0..=1.0).contains(&f("force_penalised_step_share")));
    let pngs = std::fs::read_dir(render.join("expert"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    assert_eq!(pngs, 8, "one picture per expert episode");
}

#[test]
fn demonstrations_round_trip_through_the_file_format() {
    let dir = tmp("demo");
    let out = run(&[
        "demo",
        "record",
        "--controller",
        "expert",
        "--per-case",
        "1",
        "--cases",
        "vasc01,vasc02",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let demos = env::read_demonstrations(&dir).unwrap();
    // One per case and side.
    assert_eq!(demos.episodes.len(), 4);
    for ep in &demos.episodes {
        assert!(ep.steps.len() >= 2);
        let last = ep.steps.last().unwrap();
        assert!(
            last.terminated,
            "a recorded expert demonstration reaches its target"
        );
        for w in ep.steps.windows(2) {
            assert_eq!(w[1].t, w[0].t + 1);
            assert!(w[1].action.is_some());
        }
    }
    let stats = run(&["demo", "stats", dir.to_str().unwrap()]);
    assert!(
        stats.status.success(),
        "{}",
        String::from_utf8_lossy(&stats.stderr)
    );
    // Recording into a non-empty set is refused.
    let again = run(&[
        "demo",
        "record",
        "--cases",
        "vasc01",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!again.status.success());
}

#[test]
fn eval_rejects_bad_input_with_a_message() {
    for args in [
        vec!["eval", "--controller", "wizard", "--episodes", "1"],
        vec!["eval", "--cases", "vasc99", "--episodes", "1"],
        vec![
            "eval",
            "--cases",
            "vasc01",
            "--targets",
            "some",
            "--episodes",
            "1",
        ],
    ] {
        let out = run(&args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.trim().is_empty());
    }
}
