//! `endonav anatomy table | generate | augment` end to end.

mod common;
use common::run_text;

#[test]
fn table_json_has_the_issue_keys_and_matches_table1() {
    let (ok, out, err) = run_text(&["anatomy", "table", "--json"]);
    assert!(ok, "{err}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    assert_eq!(rows.len(), 12);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row["case"], format!("vasc{:02}", k + 1));
        for key in [
            "rica_tortuosity",
            "lica_tortuosity",
            "rica_radius_mm",
            "rmca_radius_mm",
            "lica_radius_mm",
            "lmca_radius_mm",
        ] {
            let got = row[key].as_f64().unwrap();
            let want = row["paper"][key].as_f64().unwrap();
            let tol = if key.ends_with("tortuosity") {
                0.02
            } else {
                0.05 * want
            };
            assert!(
                (got - want).abs() <= tol,
                "{}: {key} {got} vs {want}",
                row["case"]
            );
        }
    }
    // The device-relevant measures, both sides, under their documented keys.
    for row in &rows {
        for side in ["r", "l"] {
            for key in [
                "mca_takeoff_3mm_deg",
                "mca_takeoff_5mm_deg",
                "aca_takeoff_3mm_deg",
                "aca_takeoff_5mm_deg",
                "max_turn_10mm_deg",
                "max_turn_from_terminus_mm",
                "c4_bend_deg",
                "terminus_radius_ratio",
            ] {
                let v = row[format!("{side}_{key}")].as_f64();
                assert!(
                    v.is_some_and(f64::is_finite),
                    "{}: {side}_{key} = {:?}",
                    row["case"],
                    row[format!("{side}_{key}")]
                );
            }
        }
    }
    let (ok, text, _) = run_text(&["anatomy", "table"]);
    assert!(ok && text.contains("vasc12") && text.contains("largest deviation"));
    assert!(text.contains("What the devices feel") && text.contains("C4 bend"));
    // Any case, without the paper's columns.
    let (ok, out, err) = run_text(&["anatomy", "table", "--case", "vasc03", "--json"]);
    assert!(ok, "{err}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    assert_eq!(rows.len(), 1);
    assert!(rows[0].get("paper").is_none() && rows[0]["r_c4_bend_deg"].is_number());
    let (ok, _, err) = run_text(&["anatomy", "table", "--case", "no-such-case"]);
    assert!(!ok && err.contains("no-such-case"), "{err}");
}

#[test]
fn table_summarises_augmented_draws() {
    let args = ["anatomy", "table", "--case", "vasc03", "--augmented", "5"];
    let (ok, out, err) = run_text(&[&args[..], &["--json"]].concat());
    assert!(ok, "{err}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    let aug = &rows[0]["augmented"];
    // Five draws, both sides pooled.
    assert_eq!(aug["mca_takeoff_3mm_deg"]["n"], 10, "{aug}");
    // Radii are not scaled: the terminus ratio keeps (nearly) its unaugmented value, while
    // the take-off angles spread.
    let r = rows[0]["r_terminus_radius_ratio"].as_f64().unwrap();
    let l = rows[0]["l_terminus_radius_ratio"].as_f64().unwrap();
    let ratio = &aug["terminus_radius_ratio"];
    let (lo, hi) = (
        ratio["min"].as_f64().unwrap(),
        ratio["max"].as_f64().unwrap(),
    );
    assert!(
        lo > r.min(l) - 0.05 && hi < r.max(l) + 0.05,
        "{ratio} vs {r} {l}"
    );
    assert!(
        aug["mca_takeoff_3mm_deg"]["sd"].as_f64().unwrap() > 0.5,
        "{aug}"
    );
    let (ok, text, err) = run_text(&args);
    assert!(ok && text.contains("Under augmentation: 5 draws"), "{err}");
    let (ok, _, err) = run_text(&[&args[..], &["--min-scale", "0.01"]].concat());
    assert!(
        !ok && err.contains("min_scale") && err.contains("vasc03"),
        "{err}"
    );
}

#[test]
fn generate_then_augment_round_trip() {
    let dir = std::env::temp_dir().join(format!("endonav-cli-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let case = dir.join("case.json");
    let aug = dir.join("aug.json");
    let (ok, out, err) = run_text(&[
        "anatomy",
        "generate",
        "--seed",
        "9",
        "--out",
        case.to_str().unwrap(),
        "--rica-tortuosity",
        "1.3",
        "--lmca-radius-mm",
        "1.2",
        "--name",
        "demo",
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("ICA tortuosity 1.3000"), "{out}");
    let c = anatomy::Case::load(&case).unwrap();
    assert_eq!(c.name, "demo");
    let m = anatomy::morphometry(&c);
    assert!((m.rica_tortuosity.unwrap() - 1.3).abs() < 1e-4);
    assert!((m.lmca_radius_mm.unwrap() - 1.2).abs() < 1e-12);
    let (ok, _, err) = run_text(&[
        "anatomy",
        "augment",
        case.to_str().unwrap(),
        "--seed",
        "2",
        "--out",
        aug.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    anatomy::Case::load(&aug).unwrap();
    // Unreachable requests fail with a message, not a panic.
    let (ok, _, err) = run_text(&[
        "anatomy",
        "generate",
        "--seed",
        "9",
        "--out",
        case.to_str().unwrap(),
        "--lica-tortuosity",
        "3",
    ]);
    assert!(!ok && err.contains("unreachable"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
