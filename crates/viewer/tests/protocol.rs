//! The viewer's WebSocket protocol, end to end over a real socket: watching, stepping,
//! tele-operating with recording, replays, and clients that misbehave (malformed,
//! oversized, binary, too frequent messages; paths out of the folders; other origins).

mod support;

use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Value};
use support::{frames, server, task, Client};

/// Episode 0 of vasc01 by the expert, as `endonav eval --cases vasc01 --episodes 1` runs it.
fn eval_episode0(controller: &str, max_steps: usize) -> env::EpisodeMetrics {
    let params = task(max_steps);
    let cases = Arc::new(env::CaseSet::load(&params.cases).unwrap());
    let make = || env::evaluation::make_controller(controller);
    let runs = env::evaluation::run_schedule(&make, &params, &cases, 1, 0, false).unwrap();
    runs[0].metrics.clone()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_watched_episode_is_the_evaluated_one() {
    let (srv, _runs) = server("watch", 200);
    let (mut c, welcome) = Client::connect(srv.addr()).await;
    assert_eq!(welcome["protocol"], 1);
    assert_eq!(welcome["cases"][0]["key"], "vasc01");
    assert!(welcome["controllers"]
        .as_array()
        .unwrap()
        .contains(&json!("expert")));
    assert!(welcome["task_toml"]
        .as_str()
        .unwrap()
        .contains("max_steps = 200"));
    c.send(json!({"type": "watch", "pick": {"case": 0, "episode": 0}, "controller": "expert", "speed": null}))
        .await;
    let msgs = c.collect_until("end").await;
    let ep = msgs
        .iter()
        .find(|m| m["type"] == "episode")
        .expect("an episode message");
    assert_eq!(ep["mode"], "watch");
    let end = msgs.last().unwrap();
    let fr = frames(&msgs);
    let want = eval_episode0("expert", 200);
    assert_eq!(
        end["outcome"]["metrics"],
        serde_json::to_value(&want).unwrap(),
        "the viewer's episode 0 differs from eval's"
    );
    // One frame per state, steps 0, 1, …, n; the newest of each batch carries the shapes.
    assert_eq!(fr.len(), want.steps + 1);
    assert!(fr.iter().enumerate().all(|(i, f)| f["t"] == i));
    let last = fr.last().unwrap();
    assert!(last["guidewire_mm"].as_array().unwrap().len() >= 6);
    assert!(last["inserted_mm"][1].as_f64().unwrap() > 20.0, "{last}");
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pause_step_speed_and_stop() {
    let (srv, _runs) = server("pause", 200);
    let (mut c, _) = Client::connect(srv.addr()).await;
    c.send(json!({"type": "pause", "paused": true})).await;
    assert_eq!(c.expect("status").await["paused"], true);
    c.send(json!({"type": "watch", "pick": {"case": 0}, "controller": "push"}))
        .await;
    let ep = c.expect("episode").await;
    assert_eq!(ep["paused"], true);
    let f0 = frames(&[c.expect("frames").await]);
    assert_eq!(f0[0]["t"], 0);
    // Paused: nothing arrives on its own; `step` advances exactly one step.
    assert!(c.try_next(Duration::from_millis(600)).await.is_none());
    for t in 1..=3 {
        c.send(json!({"type": "step"})).await;
        let f = frames(&[c.expect("frames").await]);
        assert_eq!(f[0]["t"], t);
        assert_eq!(f[0]["action"][0], 1.0, "push-only pushes the catheter");
    }
    c.send(json!({"type": "speed", "factor": 2000})).await;
    assert_eq!(c.expect("error").await["code"], "bad_request");
    c.send(json!({"type": "speed", "factor": 5})).await;
    assert_eq!(c.expect("status").await["speed"], 5.0);
    c.send(json!({"type": "pause", "paused": false})).await;
    c.expect("frames").await;
    c.send(json!({"type": "stop"})).await;
    let end = c.expect("end").await;
    assert_eq!(end["outcome"]["reason"], "stopped");
    c.send(json!({"type": "step"})).await;
    assert_eq!(c.expect("error").await["code"], "bad_request");
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_messages_get_error_frames_and_nobody_else_notices() {
    let (srv, _runs) = server("bad", 200);
    let (mut watcher, _) = Client::connect(srv.addr()).await;
    watcher
        .send(json!({"type": "watch", "pick": {"case": 0}, "controller": "expert", "speed": 5}))
        .await;
    watcher.expect("episode").await;
    let (mut bad, welcome) = Client::connect(srv.addr()).await;
    let limit = welcome["max_message_bytes"].as_u64().unwrap() as usize;
    let mut codes = Vec::new();
    for text in [
        "{".to_string(),
        "[1, 2]".into(),
        json!({"type": "teleport"}).to_string(),
        json!({"type": "watch", "pick": {"case": 0}, "controller": "expert", "sped": 1})
            .to_string(),
        format!("{{\"type\":\"list\",\"x\":\"{}\"}}", "a".repeat(limit + 10)),
    ] {
        bad.send_text(text).await;
        codes.push(
            bad.expect("error").await["code"]
                .as_str()
                .unwrap()
                .to_string(),
        );
    }
    assert_eq!(
        codes,
        [
            "malformed",
            "malformed",
            "malformed",
            "malformed",
            "too_large"
        ]
    );
    bad.send_binary(vec![0, 159, 146, 150]).await;
    assert_eq!(bad.expect("error").await["code"], "binary");
    // Well-formed but impossible requests.
    for (m, what) in [
        (
            json!({"type": "watch", "pick": {"case": 7}, "controller": "expert"}),
            "case 7",
        ),
        (
            json!({"type": "watch", "pick": {"case": 0}, "controller": "telepathy"}),
            "telepathy",
        ),
        (
            json!({"type": "teleop", "pick": {"case": 0, "target": 12}}),
            "target 12",
        ),
        (
            json!({"type": "replay", "root": "runs", "path": "../../etc/passwd"}),
            "..",
        ),
        (
            json!({"type": "replay", "root": "runs", "path": "/etc/passwd"}),
            "relative",
        ),
        (
            json!({"type": "watch", "pick": {"case": 0}, "controller": "policy", "checkpoint": "nowhere"}),
            "does not exist",
        ),
    ] {
        bad.send(m).await;
        let e = bad.expect("error").await;
        assert_eq!(e["code"], "bad_request", "{e}");
        assert!(e["message"].as_str().unwrap().contains(what), "{e}");
    }
    // A flood: the excess is dropped with (throttled) error frames.
    for _ in 0..400 {
        bad.send(json!({"type": "pause", "paused": true})).await;
    }
    let mut too_frequent = 0;
    let mut statuses = 0;
    while let Some(m) = bad.try_next(Duration::from_millis(800)).await {
        match m["type"].as_str() {
            Some("error") if m["code"] == "too_frequent" => too_frequent += 1,
            Some("status") => statuses += 1,
            _ => {}
        }
    }
    assert!(too_frequent >= 1, "no too_frequent error");
    assert!(
        statuses < 400,
        "every message of the flood was served ({statuses})"
    );
    // After a pause the client is served again.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    bad.send(json!({"type": "list"})).await;
    bad.expect("listing").await;
    // The other client's episode went on and ends normally.
    let end = watcher.expect("end").await;
    assert!(end["outcome"]["metrics"].is_object(), "{end}");
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_transport_frames_close_only_that_connection() {
    let (srv, _runs) = server("huge", 200);
    let (mut ok, _) = Client::connect(srv.addr()).await;
    let (mut huge, _) = Client::connect(srv.addr()).await;
    huge.send_text("x".repeat(2 * 1024 * 1024)).await;
    // The connection ends (status 1009 or a reset), without an answer.
    let mut ended = false;
    for _ in 0..5 {
        match huge.try_next(Duration::from_secs(2)).await {
            None => {
                ended = true;
                break;
            }
            Some(m) if m["type"] == "other" => {
                ended = true;
                break;
            }
            Some(_) => {}
        }
    }
    assert!(ended, "a 2 MiB message did not end its connection");
    ok.send(json!({"type": "list"})).await;
    ok.expect("listing").await;
    let (mut fresh, _) = Client::connect(srv.addr()).await;
    fresh.send(json!({"type": "list"})).await;
    fresh.expect("listing").await;
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keyboard_episodes_are_recorded_as_demonstrations_and_replay() {
    let max_steps = 12;
    let (srv, runs) = server("teleop", max_steps);
    let (mut c, welcome) = Client::connect(srv.addr()).await;
    let dt = welcome["dt_s"].as_f64().unwrap();
    let ramp = welcome["ramp_s"].as_f64().unwrap();
    c.send(json!({"type": "pause", "paused": true})).await;
    c.expect("status").await;
    c.send(json!({"type": "teleop", "pick": {"case": 0, "side": "right", "target": 0}, "keep_failures": true}))
        .await;
    let ep = c.expect("episode").await;
    assert_eq!(ep["mode"], "teleop");
    assert_eq!(ep["spec"]["target_index"], 0);
    c.expect("frames").await;
    c.send(json!({"type": "keys", "held": ["wire_push", "cath_push"]}))
        .await;
    let mut inserted = Vec::new();
    let mut end = Value::Null;
    for _ in 0..max_steps {
        c.send(json!({"type": "step"})).await;
        loop {
            let m = c.next().await;
            if m["type"] == "frames" {
                for f in m["frames"].as_array().unwrap() {
                    inserted.push(f["inserted_mm"][1].as_f64().unwrap());
                }
            }
            if m["type"] == "end" {
                end = m;
                break;
            }
            if m["type"] == "frames" {
                break;
            }
        }
        if !end.is_null() {
            break;
        }
    }
    if end.is_null() {
        end = c.expect("end").await;
    }
    assert!(
        inserted.windows(2).all(|w| w[1] > w[0]),
        "the wire advances: {inserted:?}"
    );
    let rel = end["recorded"].as_str().expect("recorded").to_string();
    let set = rel.rsplit_once('/').unwrap().0.to_string();
    // `endonav demo stats` reads sets with env::read_demonstrations.
    let d = env::read_demonstrations(runs.join("keyboard-demos").join(&set)).unwrap();
    assert_eq!(d.episodes.len(), 1);
    let e = &d.episodes[0];
    assert_eq!(e.meta.controller, "keyboard");
    assert_eq!(e.meta.case, "vasc01");
    assert_eq!(e.meta.target_index, 0);
    assert_eq!(e.steps.len(), e.meta.steps + 1);
    // The keyboard rule: n steps after pressing, the push is min(1, n·dt/ramp).
    for s in &e.steps[1..] {
        let a = s.action.unwrap();
        let want = (s.t as f64 * dt / ramp).min(1.0);
        assert!(
            (a[env::GUIDEWIRE_TRANSLATION] - want).abs() < 1e-12,
            "step {}: {a:?}",
            s.t
        );
        assert!((a[env::CATHETER_TRANSLATION] - want).abs() < 1e-12);
        assert_eq!(a[env::GUIDEWIRE_ROTATION], 0.0);
    }
    assert!(env::tip_force_stats(&d).is_some());
    // The recording is listed and replays with its tracking points.
    c.send(json!({"type": "list"})).await;
    let l = c.expect("listing").await;
    assert!(
        l["demonstrations"]
            .as_array()
            .unwrap()
            .iter()
            .any(|x| x["root"] == "record" && x["path"] == set.as_str()),
        "{l}"
    );
    c.send(json!({"type": "replay", "root": "record", "path": set, "episode": 0}))
        .await;
    let r = c.expect("replay").await;
    assert_eq!(r["shapes"], "tracking");
    assert_eq!(r["frames"].as_array().unwrap().len(), e.steps.len());
    assert_eq!(r["controller"], "keyboard");
    c.send(json!({"type": "replay", "root": "record", "path": set, "episode": 3}))
        .await;
    assert!(c.expect("error").await["message"]
        .as_str()
        .unwrap()
        .contains("holds 1 episodes"));
    // A failed episode without `keep_failures` is not recorded.
    c.send(json!({"type": "teleop", "pick": {"case": 0}})).await;
    c.expect("episode").await;
    c.send(json!({"type": "keys", "held": []})).await;
    for _ in 0..max_steps {
        c.send(json!({"type": "step"})).await;
    }
    let end = c.expect("end").await;
    assert!(end["recorded"].is_null());
    assert!(
        end["note"].as_str().unwrap().contains("not recorded"),
        "{end}"
    );
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn episode_files_replay_by_resimulation() {
    let (srv, runs) = server("replay", 200);
    // A file as `endonav eval --cases vasc01 --episodes 2 --controller push --episodes-out`
    // writes it.
    let params = task(200);
    let cases = Arc::new(env::CaseSet::load(&params.cases).unwrap());
    let make = || env::evaluation::make_controller("push");
    let evals = env::evaluation::run_schedule(&make, &params, &cases, 2, 0, false).unwrap();
    let mut text = String::new();
    for r in &evals {
        let line = json!({
            "controller": "push", "case": "vasc01", "case_key": "vasc01", "source": "vasc01",
            "episode": r.episode.k, "seed": r.episode.seed, "spec": r.episode.spec,
            "metrics": r.metrics,
        });
        text.push_str(&format!("{line}\n"));
    }
    std::fs::create_dir_all(runs.join("eval")).unwrap();
    std::fs::write(runs.join("eval/push.jsonl"), text).unwrap();
    let (mut c, _) = Client::connect(srv.addr()).await;
    c.send(json!({"type": "list"})).await;
    let l = c.expect("listing").await;
    assert_eq!(l["episode_files"][0]["path"], "eval/push.jsonl", "{l}");
    assert_eq!(l["episode_files"][0]["episodes"], 2);
    c.send(json!({"type": "replay", "root": "runs", "path": "eval/push.jsonl", "episode": 1}))
        .await;
    let r = c.expect("replay").await;
    assert_eq!(r["shapes"], "full");
    assert!(
        r["note"].as_str().unwrap().contains("the same metrics"),
        "{}",
        r["note"]
    );
    assert_eq!(
        r["outcome"]["metrics"],
        serde_json::to_value(&evals[1].metrics).unwrap()
    );
    let fr = r["frames"].as_array().unwrap();
    assert_eq!(fr.len(), evals[1].metrics.steps + 1);
    assert!(fr
        .iter()
        .all(|f| f["guidewire_mm"].as_array().is_some_and(|a| a.len() >= 6)));
    // A file whose metrics do not match is still shown, and says so.
    let mut line: Value = serde_json::from_str(
        std::fs::read_to_string(runs.join("eval/push.jsonl"))
            .unwrap()
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    line["metrics"]["steps"] = json!(1);
    std::fs::write(runs.join("eval/edited.jsonl"), format!("{line}\n")).unwrap();
    c.send(json!({"type": "replay", "root": "runs", "path": "eval/edited.jsonl"}))
        .await;
    let r = c.expect("replay").await;
    assert!(
        r["note"].as_str().unwrap().contains("differ"),
        "{}",
        r["note"]
    );
    // A policy's file without its checkpoint is refused with a reason.
    line["controller"] = json!("sac");
    std::fs::write(runs.join("eval/sac.jsonl"), format!("{line}\n")).unwrap();
    c.send(json!({"type": "replay", "root": "runs", "path": "eval/sac.jsonl"}))
        .await;
    let e = c.expect("error").await;
    assert!(e["message"].as_str().unwrap().contains("checkpoint"), "{e}");
    srv.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn other_hosts_origins_and_too_many_clients_are_refused() {
    let runs = support::temp_dir("refuse");
    let mut cfg = viewer::ViewerConfig::new(task(200), &runs);
    cfg.port = 0;
    cfg.cases = vec!["vasc01".into()];
    cfg.limits.max_clients = 2;
    let srv = viewer::start(cfg).unwrap();
    let addr = srv.addr();
    // Plain HTTP: the page, its script, the lumen picture; another Host is refused.
    let get = |path: &str, host: &str| {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        write!(
            s,
            "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut b = Vec::new();
        s.read_to_end(&mut b).unwrap();
        String::from_utf8_lossy(&b).to_string()
    };
    let here = addr.to_string();
    let page = get("/", &here);
    assert!(page.starts_with("HTTP/1.1 200"), "{page}");
    assert!(page.contains("<canvas id=\"scene\""));
    assert!(page.to_lowercase().contains("content-security-policy"));
    assert!(get("/app.js", &here).contains("window.endonav"));
    let png = get("/lumen/0.png", &here);
    assert!(png.starts_with("HTTP/1.1 200") && png.contains("image/png"));
    assert!(get("/lumen/9.png", &here).starts_with("HTTP/1.1 404"));
    assert!(get("/../../etc/passwd", &here).starts_with("HTTP/1.1 404"));
    assert!(get("/", "evil.example:8017").starts_with("HTTP/1.1 403"));
    // A WebSocket opened by another site's page is refused.
    let mut req = tokio_tungstenite::tungstenite::client::IntoClientRequest::into_client_request(
        format!("ws://{addr}/ws"),
    )
    .unwrap();
    req.headers_mut()
        .insert("Origin", "http://evil.example".parse().unwrap());
    assert!(tokio_tungstenite::connect_async(req).await.is_err());
    // Two clients at most.
    let (_a, _) = Client::connect(addr).await;
    let (mut b, _) = Client::connect(addr).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws"))
        .await
        .unwrap();
    use futures_util::StreamExt;
    let m = ws.next().await.unwrap().unwrap();
    let v: Value = serde_json::from_str(m.to_text().unwrap()).unwrap();
    assert_eq!(v["code"], "busy", "{v}");
    b.send(json!({"type": "list"})).await;
    b.expect("listing").await;
    srv.stop();
}

/// Copy a file or folder tree.
fn copy_tree(from: &std::path::Path, to: &std::path::Path) {
    if from.is_dir() {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            copy_tree(&e.path(), &to.join(e.file_name()));
        }
    } else {
        std::fs::copy(from, to).unwrap();
    }
}

/// A checkpoint's policy watched live is the policy `endonav eval --checkpoint` runs: the
/// committed experiment-1 run (results/exp1-vasc01-r1, R1 on vasc01) copied into the runs
/// folder, its episode 0 compared with the evaluation schedule's.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_checkpoint_policy_is_watched_as_it_is_evaluated() {
    let (srv, runs) = server("policy", 200);
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/exp1-vasc01-r1");
    let run = runs.join("exp1");
    std::fs::create_dir_all(&run).unwrap();
    for f in ["env.toml", "config.toml", "best"] {
        copy_tree(&src.join(f), &run.join(f));
    }
    let (mut c, _) = Client::connect(srv.addr()).await;
    c.send(
        json!({"type": "watch", "pick": {"case": 0, "episode": 0}, "controller": "policy",
                  "checkpoint": "exp1/best", "speed": null}),
    )
    .await;
    let msgs = c.collect_until("end").await;
    assert!(
        !msgs.iter().any(|m| m["type"] == "error"),
        "{:?}",
        msgs.iter().find(|m| m["type"] == "error")
    );
    let end = msgs.last().unwrap();
    // The same episode through the evaluation schedule, with the run's own task settings.
    let dir = run.join("best");
    let (_, eval) = agent::EnvSpec::load_near(&dir)
        .unwrap()
        .nav_params()
        .unwrap();
    let params = env::EnvParams {
        cases: vec!["vasc01".into()],
        ..eval
    };
    let (_, snapshot) = agent::load_policy(&dir).unwrap();
    let cases = Arc::new(env::CaseSet::load(&params.cases).unwrap());
    let make = || -> env::Result<Box<dyn env::Controller>> {
        Ok(Box::new(
            agent::PolicyController::new(snapshot.clone(), "policy").unwrap(),
        ))
    };
    let want = env::evaluation::run_schedule(&make, &params, &cases, 1, 0, false).unwrap();
    assert_eq!(
        end["outcome"]["metrics"],
        serde_json::to_value(&want[0].metrics).unwrap(),
        "the watched policy episode differs from the evaluated one"
    );
    assert_eq!(frames(&msgs).len(), want[0].metrics.steps + 1);
    srv.stop();
}
