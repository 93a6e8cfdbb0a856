//! Evidence that the learner learns: SAC with LSTM embedders solves the toy point-reaching
//! task (4-D action) to at least 95 % deterministic evaluation success.
//! Runs in well under a minute in release (`cargo test --release`); much slower in debug.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use agent::{EnvRole, Outcome, PointReach, PointReachParams, SacConfig, Trainer};

#[test]
fn sac_learns_point_reaching_to_95_percent() {
    let config = SacConfig::from_toml_str(
        include_str!("../../../configs/toy.toml"),
        "configs/toy.toml".as_ref(),
    )
    .unwrap();
    let make = |_: EnvRole| -> Result<PointReach, agent::EnvError> {
        Ok(PointReach::new(PointReachParams::default()))
    };
    let t0 = Instant::now();
    let mut trainer = Trainer::new(&config, make, None).unwrap();
    let mut best = 0.0f64;
    let mut curve = Vec::new();
    let outcome = trainer
        .run(&AtomicBool::new(false), &mut |p| {
            if let Some(e) = &p.eval {
                best = best.max(e.success_rate);
                curve.push((p.steps, e.success_rate));
            }
        })
        .unwrap();
    assert_eq!(outcome, Outcome::Finished);
    eprintln!(
        "toy learning curve (steps, success): {curve:?}; {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(
        best >= 0.95,
        "best evaluation success {best} < 0.95; curve {curve:?}"
    );
}
