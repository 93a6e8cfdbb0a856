//! The soak in CI: `endonav bench soak` over 10⁴ control steps (every built-in case,
//! augmentation, random device presets and friction, random and expert episodes) must end
//! with no panic, no non-finite value and no escape from the lumen; the full 10⁶-step run's
//! figures are in BENCHMARKS.md.

use std::process::Command;

#[test]
fn ten_thousand_step_soak_is_clean() {
    let out = Command::new(env!("CARGO_BIN_EXE_endonav"))
        .args([
            "bench",
            "soak",
            "--steps",
            "10000",
            "--threads",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    println!("{v}");
    assert!(v["steps"].as_u64().unwrap() >= 10_000);
    assert!(
        v["episodes"].as_u64().unwrap() >= 24,
        "every case, both controllers"
    );
    for k in ["panics", "non_finite", "escapes"] {
        assert_eq!(v[k], 0, "{k}: {v}");
    }
    assert!(v["worst_penetration_mm"].as_f64().unwrap() < 0.5);
}
