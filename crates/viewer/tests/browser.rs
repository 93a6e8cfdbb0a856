//! The viewer in a real browser (headless Chromium over the DevTools protocol): the page
//! loads and draws the vessels, watching the expert sustains a frame rate (measured at real
//! time and as fast as the simulator runs; printed and written to
//! `target/tmp/viewer-fps.txt`), holding ↑ advances the guidewire, a tele-operated episode
//! is recorded as a demonstration set on disk that `env::read_demonstrations` (what `demo
//! stats` calls) reads, and that recording replays with play/scrub.
//!
//! Needs Chromium (Debian: `apt-get install chromium`; `.ci/run` installs it). Without one
//! this test fails, unless `ENDONAV_SKIP_BROWSER=1` opts out explicitly. Screenshots of
//! the page are written to `target/tmp/viewer.png` (watching; docs/viewer.png is a copy of
//! one) and `target/tmp/viewer-replay.png`.

mod support;

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;
use support::cdp::{browser_or_skip, Browser, Page};
use support::{task, temp_dir};

/// Page size of the test, CSS px.
const WIDTH: u32 = 1600;
const HEIGHT: u32 = 1000;

async fn state(page: &Page<'_>) -> Value {
    page.eval("endonav.state()").await.expect("endonav.state()")
}

async fn open_page<'a>(browser: &'a Browser, srv: &viewer::Server) -> Page<'a> {
    let page = browser.open(&srv.url(), WIDTH, HEIGHT).await.unwrap();
    page.wait_for(
        "!!(window.endonav && endonav.state().connected && endonav.state().scene && endonav.state().scene.loaded)",
        Duration::from_secs(60),
    )
    .await
    .unwrap();
    page
}

/// Fraction of non-white pixels in the panels of the scene canvas, and whether the
/// insertion point of each side lands on a vessel (darker than the background).
const LUMEN_PROBE: &str = r#"(() => {
  const c = document.getElementById('scene'), ctx = c.getContext('2d');
  const st = endonav.state(), sc = window.endonav.scene();
  let dark = 0, total = 0;
  for (const p of sc.panels) {
    const [x0, y0, w, h] = p.rect_px.map(Math.round);
    const d = ctx.getImageData(x0, y0, w, h).data;
    for (let i = 0; i < d.length; i += 4 * 7) { total++; if (d[i] < 200 && d[i + 1] < 200 && d[i + 2] < 200) dark++; }
  }
  const hits = [];
  for (const s of sc.sides) for (const p of sc.panels) {
    const q = s.insertion_mm;
    const u = q[0] * p.right[0] + q[1] * p.right[1] + q[2] * p.right[2];
    const v = q[0] * p.up[0] + q[1] * p.up[1] + q[2] * p.up[2];
    const x = p.rect_px[0] + 0.5 * p.rect_px[2] + (u - p.center_mm[0]) * p.px_per_mm;
    const y = p.rect_px[1] + 0.5 * p.rect_px[3] - (v - p.center_mm[1]) * p.px_per_mm;
    const px = ctx.getImageData(Math.round(x), Math.round(y), 1, 1).data;
    hits.push(Math.max(px[0], px[1], px[2]));
  }
  return { dark: dark / Math.max(1, total), insertion_max_channel: hits, case: st.scene.key };
})()"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_watches_teleoperates_records_and_replays() {
    let Some(binary) = browser_or_skip("viewer browser test") else {
        return;
    };
    let t0 = Instant::now();
    let browser = Browser::launch(&binary).await.expect("Chromium starts");

    // ---- watching: the vessels are drawn, and the frame rate at 1× and as fast as possible.
    let runs = temp_dir("browser-watch");
    let mut cfg = viewer::ViewerConfig::new(task(200), &runs);
    cfg.port = 0;
    cfg.cases = vec!["vasc01".into()];
    let srv = viewer::start(cfg).unwrap();
    let page = open_page(&browser, &srv).await;
    // Wait for the first draw of the lumen picture.
    page.wait_for(
        "endonav.stats().draws > 0 || endonav.state().scene.loaded",
        Duration::from_secs(10),
    )
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let probe = page.eval(LUMEN_PROBE).await.unwrap();
    println!("lumen probe: {probe}");
    let dark = probe["dark"].as_f64().unwrap();
    assert!(dark > 0.01, "the panels are (nearly) blank: {probe}");
    for m in probe["insertion_max_channel"].as_array().unwrap() {
        assert!(
            m.as_f64().unwrap() < 235.0,
            "an insertion point is not on a vessel: {probe}"
        );
    }

    // Watch the expert at real time.
    page.eval("document.getElementById('speed').value = '1'; true")
        .await
        .unwrap();
    page.click("watch-start").await.unwrap();
    page.wait_for(
        "endonav.state().running && endonav.state().frames > 2",
        Duration::from_secs(30),
    )
    .await
    .unwrap();
    page.eval("endonav.resetStats(), true").await.unwrap();
    tokio::time::sleep(Duration::from_secs(4)).await;
    let s1 = page.eval("endonav.stats()").await.unwrap();
    let secs1 = s1["elapsed_ms"].as_f64().unwrap() / 1000.0;
    let fps1 = s1["draws"].as_f64().unwrap() / secs1;
    let states1 = s1["statesRx"].as_f64().unwrap() / secs1;
    let st = state(&page).await;
    assert_eq!(st["episode"]["controller"], "expert", "{st}");
    let last = &st["last"];
    assert!(
        last["guidewire_mm"]
            .as_array()
            .is_some_and(|a| a.len() >= 6),
        "{st}"
    );

    // A screenshot of the page while it watches the expert (docs/viewer.png is one).
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let shot = page.screenshot().await.unwrap();
    std::fs::write(out.join("viewer.png"), &shot).unwrap();

    // As fast as the simulator runs: episodes 1, 2, … back to back for at least 5 s.
    page.eval("document.getElementById('speed').value = 'max'; true")
        .await
        .unwrap();
    page.click("stop").await.unwrap();
    page.wait_for("!endonav.state().running", Duration::from_secs(10))
        .await
        .unwrap();
    page.eval("endonav.resetStats(), true").await.unwrap();
    let fast_t0 = Instant::now();
    let mut k = 1usize;
    while fast_t0.elapsed() < Duration::from_secs(5) {
        page.eval(&format!(
            "document.getElementById('episode').value = {k}; true"
        ))
        .await
        .unwrap();
        page.click("watch-start").await.unwrap();
        page.wait_for(
            &format!("!!endonav.state().episode && endonav.state().episode.episode === {k} && !endonav.state().running"),
            Duration::from_secs(120),
        )
        .await
        .unwrap();
        k += 1;
    }
    let s2 = page.eval("endonav.stats()").await.unwrap();
    let secs2 = s2["elapsed_ms"].as_f64().unwrap() / 1000.0;
    let fps2 = s2["draws"].as_f64().unwrap() / secs2;
    let states2 = s2["statesRx"].as_f64().unwrap() / secs2;
    // The same episodes without server or page: the simulator's own rate on this machine
    // now, the ceiling of fast mode.
    let params = task(200);
    let cases = std::sync::Arc::new(env::CaseSet::load(&params.cases).unwrap());
    let mut e = env::evaluation::make_env(&params, &cases).unwrap();
    let sim_t0 = Instant::now();
    let mut sim_states = 0usize;
    for j in 1..k {
        let ep = env::evaluation::scheduled_episode(&params, &cases, 0, 0, j).unwrap();
        let mut c = env::evaluation::make_controller("expert").unwrap();
        let log = env::run_episode(&mut e, c.as_mut(), Some(ep.spec), ep.seed).unwrap();
        sim_states += log.steps.len();
    }
    let sim_rate = sim_states as f64 / sim_t0.elapsed().as_secs_f64();
    let dt = 1.0 / 7.5;
    let line = format!(
        "viewer frame rate (expert on vasc01, headless Chromium, page {WIDTH}x{HEIGHT}): \
         real time: {fps1:.1} frames/s drawn, {states1:.2} states/s ({:.2}x real time); \
         fast: {fps2:.1} frames/s drawn, {states2:.1} states/s ({:.1}x real time) over {secs2:.1} s \
         ({} episodes); the simulator alone on the same episodes: {sim_rate:.1} states/s ({:.1}x)",
        states1 * dt,
        states2 * dt,
        k - 1,
        sim_rate * dt
    );
    println!("{line}");
    std::fs::write(out.join("viewer-fps.txt"), format!("{line}\n")).unwrap();
    // A floor far below the goal (30 frames/s, 10x): a shared CI machine must not make
    // this flaky; the figures themselves are recorded in BENCHMARKS.md.
    assert!(fps1 >= 5.0, "{line}");
    assert!(
        states1 * dt > 0.5 && states1 * dt < 1.5,
        "1x is not real time: {line}"
    );
    assert!(
        states2 * dt > 1.5,
        "fast mode is not faster than real time: {line}"
    );
    srv.stop();

    // ---- tele-operation: holding ↑ advances the wire; the episode is recorded.
    let runs = temp_dir("browser-teleop");
    let mut cfg = viewer::ViewerConfig::new(task(30), &runs);
    cfg.port = 0;
    cfg.cases = vec!["vasc01".into()];
    let srv = viewer::start(cfg).unwrap();
    let page = open_page(&browser, &srv).await;
    page.click("tab-teleop").await.unwrap();
    page.eval("document.getElementById('keep-failures').checked = true; true")
        .await
        .unwrap();
    // The key legend is on the page.
    let legend = page
        .eval("document.getElementById('legend').innerText")
        .await
        .unwrap();
    let legend = legend.as_str().unwrap_or_default().to_string();
    for k in ["↑", "↓", "←", "→", "W", "S", "A", "D", "R"] {
        assert!(legend.contains(k), "the legend lacks {k}: {legend}");
    }
    page.key("r", true).await.unwrap();
    page.key("r", false).await.unwrap();
    page.wait_for(
        "endonav.state().running && endonav.state().episode.mode === 'teleop'",
        Duration::from_secs(30),
    )
    .await
    .unwrap();
    let before = state(&page).await["last"]["inserted_mm"][1]
        .as_f64()
        .unwrap();
    page.key("ArrowUp", true).await.unwrap();
    page.wait_for(
        "endonav.state().held.includes('wire_push')",
        Duration::from_secs(5),
    )
    .await
    .unwrap();
    tokio::time::sleep(Duration::from_millis(1500)).await;
    page.key("ArrowUp", false).await.unwrap();
    let after = state(&page).await["last"]["inserted_mm"][1]
        .as_f64()
        .unwrap();
    assert!(
        after > before + 2.0,
        "holding ↑ for 1.5 s did not advance the guidewire: {before} → {after} mm"
    );
    // The episode runs to its step limit (30 steps, 4 s) and is recorded.
    page.wait_for(
        "endonav.state().recorded.length > 0",
        Duration::from_secs(60),
    )
    .await
    .unwrap();
    let st = state(&page).await;
    let rel = st["recorded"][0].as_str().unwrap().to_string();
    let file = runs.join("keyboard-demos").join(&rel);
    assert!(
        file.is_file(),
        "the recorded file {} is not on disk",
        file.display()
    );
    let set = file.parent().unwrap().to_path_buf();
    let d = env::read_demonstrations(&set).expect("demo stats reads the recording");
    assert_eq!(d.episodes.len(), 1);
    assert_eq!(d.episodes[0].meta.controller, "keyboard");
    assert_eq!(d.episodes[0].steps.len(), 31);
    let pushed = d.episodes[0]
        .steps
        .iter()
        .filter_map(|s| s.action)
        .filter(|a| a[env::GUIDEWIRE_TRANSLATION] > 0.0)
        .count();
    assert!(pushed >= 5, "the recording holds {pushed} pushing steps");

    // ---- replay of that recording: play, then scrub.
    page.click("tab-replay").await.unwrap();
    page.wait_for(
        "[...document.getElementById('replay-file').options].some(o => o.value.includes('record'))",
        Duration::from_secs(20),
    )
    .await
    .unwrap();
    page.eval(
        "(() => { const f = document.getElementById('replay-file'); \
         f.value = [...f.options].find(o => o.value.includes('record')).value; return true; })()",
    )
    .await
    .unwrap();
    page.click("replay-load").await.unwrap();
    page.wait_for("!!endonav.state().replay", Duration::from_secs(30))
        .await
        .unwrap();
    let r = state(&page).await["replay"].clone();
    assert_eq!(r["n"], 31, "{r}");
    page.wait_for("endonav.state().replay.idx > 3", Duration::from_secs(20))
        .await
        .unwrap();
    page.eval(
        "(() => { const s = document.getElementById('scrub'); s.value = 7; \
         s.dispatchEvent(new Event('input')); return true; })()",
    )
    .await
    .unwrap();
    let r = state(&page).await["replay"].clone();
    assert_eq!(r["idx"], 7, "{r}");
    assert_eq!(r["playing"], false, "{r}");
    let shot = page.screenshot().await.unwrap();
    std::fs::write(out.join("viewer-replay.png"), &shot).unwrap();
    let errors = browser.page_errors();
    assert!(errors.is_empty(), "the page reported errors: {errors:?}");
    srv.stop();
    println!("browser test: {:.1} s", t0.elapsed().as_secs_f64());
}
