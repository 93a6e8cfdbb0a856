//! Episode pictures: an episode along vasc01's right route, drawn and checked pixel-wise.

use std::sync::Arc;

use anatomy::{builtin_case, Side};
use draw::Rgb;
use env::{
    episode_case, episode_picture, run_episode, CaseSet, Centerlines, Course, Env, EnvParams,
    EpisodeSpec, PushOnly, StubParams, StubSim,
};

#[test]
fn an_episode_picture_shows_the_trajectory_and_the_target() {
    let case = builtin_case("vasc01").unwrap();
    let cl = Centerlines::new(&case).unwrap();
    let ins = case.insertion(Side::Right).unwrap();
    let route = Course::new(&cl, ins, case.targets_on(Side::Right)[3])
        .route_mm()
        .to_vec();
    let p = EnvParams {
        cases: vec!["vasc01".into()],
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let stub = StubSim::new(StubParams {
        routes_mm: vec![route.clone()],
        ..StubParams::default()
    });
    let mut env = Env::new(p.clone(), cases, stub).unwrap();
    let spec = EpisodeSpec {
        case_index: 0,
        side: Side::Right,
        target_index: 3,
        catheter_rotation_rad: 0.0,
        guidewire_rotation_rad: 0.0,
        height_scale: 1.0,
        width_scale: 1.0,
    };
    let log = run_episode(&mut env, &mut PushOnly::default(), Some(spec), 1).unwrap();
    assert!(
        log.metrics.success,
        "following the route reaches the target"
    );
    let canvas = episode_picture(&episode_case(&case, &log).unwrap(), &p, &log, 900).unwrap();
    assert_eq!(canvas.width(), 900);
    // Re-create the panel mapping from a plain render to find where things land.
    let fig = anatomy::render_case(
        &case,
        &anatomy::RenderOptions {
            width_px: 900,
            projections: vec![p.projection.to_projection()],
            branch_labels: true,
            markers: false,
            title: Some("x".into()),
            ..anatomy::RenderOptions::default()
        },
    )
    .unwrap();
    let panel = fig.panels[0];
    // Halfway along the trajectory the pixel is drawn in the force colour map (green at
    // zero force: more green than red or blue), not the grey lumen.
    let mid = log.steps[log.steps.len() / 2].guidewire_mm[0];
    let q = panel.to_px(mid);
    let c = canvas.pixel(q[0] as u32, q[1] as u32).unwrap();
    assert!(c.g > c.r + 0.2 && c.g > c.b + 0.2, "{c:?}");
    // The target's centre is marked in green.
    let t = panel.to_px(log.reset.target_mm);
    let c = canvas.pixel(t[0] as u32, t[1] as u32).unwrap();
    assert!(c != Rgb::WHITE && c.g > c.r, "{c:?}");
    let dir = std::env::temp_dir().join(format!("endonav-env-pic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("episode.png");
    canvas.save_png(&file).unwrap();
    assert!(std::fs::metadata(&file).unwrap().len() > 10_000);
    if let Ok(keep) = std::env::var("ENDONAV_KEEP_PICTURE") {
        std::fs::copy(&file, keep).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}
