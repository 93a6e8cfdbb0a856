//! Fuzzing the viewer's WebSocket client messages with structure-aware mutants (fuzzkit),
//! issue 18: every message type of the protocol as a valid seed, mutated field by field
//! (numbers to extremes, wrong types, dropped or doubled parts, truncation, bit flips, deep
//! nesting, splices) plus random bytes.
//!
//! Two targets:
//! - `viewer-message`: the parser alone (`viewer::protocol::parse_client`): no panic,
//!   bounded time and heap; how many mutants are JSON at all is the syntax count;
//! - `viewer-session`: each mutant sent as a text frame to a live server (episodes of 6
//!   steps on vasc01; a demonstration set and an episode file in its runs folder, so
//!   replays open real files). The property is the issue's: whatever arrives, the server
//!   answers a following message on the same connection (it keeps serving), and errors come
//!   back as `error` frames. A connection the server dropped is a failure.
//!
//! `ENDONAV_FUZZ_CASES=N` runs N cases per target (scripts/fuzz.sh).

mod support;

use std::net::TcpStream;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use env::{evaluation::make_env, run_episode, CaseSet, DemoWriter, PushOnly};
use fuzzkit::run;
use tungstenite::{stream::MaybeTlsStream, Message, WebSocket};

#[global_allocator]
static ALLOC: fuzzkit::CountingAlloc = fuzzkit::CountingAlloc;

const SUITE: fuzzkit::Suite = fuzzkit::Suite {
    crate_name: "viewer",
    manifest_dir: env!("CARGO_MANIFEST_DIR"),
    tmp_dir: env!("CARGO_TARGET_TMPDIR"),
};

/// One valid message of every client type (what the page sends), as seeds.
fn seeds() -> Vec<Vec<u8>> {
    [
        r#"{"type":"watch","pick":{"case":0,"episode":1,"seed":3,"side":"left","target":2},"controller":"expert","speed":null}"#,
        r#"{"type":"watch","pick":{"case":0},"controller":"push","speed":5}"#,
        r#"{"type":"watch","pick":{"case":0},"controller":"policy","checkpoint":"run/best"}"#,
        r#"{"type":"teleop","pick":{"case":0,"side":"right","target":0},"keep_failures":true,"record":false}"#,
        r#"{"type":"replay","root":"runs","path":"demos","episode":0}"#,
        r#"{"type":"replay","root":"runs","path":"eval/push.jsonl","episode":1,"checkpoint":"x"}"#,
        r#"{"type":"replay","root":"record","path":"set","episode":0}"#,
        r#"{"type":"pause","paused":true}"#,
        r#"{"type":"pause","paused":false}"#,
        r#"{"type":"step"}"#,
        r#"{"type":"speed","factor":20}"#,
        r#"{"type":"speed","factor":null}"#,
        r#"{"type":"keys","held":["wire_push","cath_rotate_neg","wire_rotate_pos"]}"#,
        r#"{"type":"stop"}"#,
        r#"{"type":"list"}"#,
    ]
    .iter()
    .flat_map(|s| {
        // Each as the page sends it (one line) and pretty-printed (one field a line, so that
        // the line operators drop, repeat and swap fields).
        let v: serde_json::Value = serde_json::from_str(s).expect("seed JSON");
        [
            s.as_bytes().to_vec(),
            serde_json::to_string_pretty(&v).unwrap().into_bytes(),
        ]
    })
    .collect()
}

/// The seeds a live server accepts in any state (not `step`, which needs a paused episode,
/// nor a policy, which needs a trained checkpoint), pretty-printed only: the line operators
/// then drop, repeat and swap whole fields, so more mutants reach the session's logic.
fn session_seeds() -> Vec<Vec<u8>> {
    seeds()
        .into_iter()
        .filter(|s| {
            let t = String::from_utf8_lossy(s);
            t.contains('\n') && !t.contains("\"step\"") && !t.contains("policy")
        })
        .collect()
}

#[test]
fn client_messages_survive_mutation_in_the_parser() {
    for s in seeds() {
        let text = std::str::from_utf8(&s).unwrap();
        assert!(
            viewer::protocol::parse_client(text).is_ok(),
            "seed {text} must be valid"
        );
    }
    let t = SUITE.target("viewer-message", seeds(), 1000, "", Duration::from_secs(5));
    let r = run(
        &t,
        |b| {
            let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
            viewer::protocol::parse_client(text).map(|_| ())
        },
        fuzzkit::is_json,
    );
    SUITE.check(&r, "viewer-message");
}

type Conn = WebSocket<MaybeTlsStream<TcpStream>>;

fn connect(addr: std::net::SocketAddr) -> Conn {
    let (mut ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).expect("connecting");
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    }
    // The greeting: welcome, listing, scene.
    for want in ["welcome", "listing", "scene"] {
        let m = next_json(&mut ws).expect("greeting");
        assert_eq!(m["type"], want, "{m}");
    }
    ws
}

fn next_json(ws: &mut Conn) -> Result<serde_json::Value, String> {
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => {
                return serde_json::from_str(t.as_str())
                    .map_err(|e| format!("server sent non-JSON: {e}"))
            }
            Ok(Message::Close(c)) => {
                return Err(format!("the server closed the connection: {c:?}"))
            }
            Ok(_) => continue,
            Err(e) => return Err(format!("the connection failed: {e}")),
        }
    }
}

/// A runs folder with a demonstration set (`demos`), an episode file (`eval/push.jsonl`)
/// and a set in the record folder (`keyboard-demos/set`), as the seeds name them.
fn runs_folder(params: &env::EnvParams) -> std::path::PathBuf {
    let runs = support::temp_dir("fuzz-session");
    let cases = Arc::new(CaseSet::load(&params.cases).unwrap());
    let mut e = make_env(params, &cases).unwrap();
    let log = run_episode(&mut e, &mut PushOnly::default(), None, 1).unwrap();
    for set in ["demos", "keyboard-demos/set"] {
        let mut w = DemoWriter::create(runs.join(set), e.params()).unwrap();
        w.write_episode(log.meta(), &log.steps).unwrap();
    }
    let make = || env::evaluation::make_controller("push");
    let evals = env::evaluation::run_schedule(&make, params, &cases, 2, 0, false).unwrap();
    let mut text = String::new();
    for r in &evals {
        let line = serde_json::json!({
            "controller": "push", "case": "vasc01", "case_key": "vasc01", "source": "vasc01",
            "episode": r.episode.k, "seed": r.episode.seed, "spec": r.episode.spec,
            "metrics": r.metrics,
        });
        text.push_str(&format!("{line}\n"));
    }
    std::fs::create_dir_all(runs.join("eval")).unwrap();
    std::fs::write(runs.join("eval/push.jsonl"), text).unwrap();
    runs
}

#[test]
fn client_messages_survive_mutation_on_a_live_server() {
    let params = support::task(6);
    let runs = runs_folder(&params);
    let mut cfg = viewer::ViewerConfig::new(params, &runs);
    cfg.port = 0;
    cfg.cases = vec!["vasc01".into()];
    // No rate limit here: the fuzzer sends as fast as the server answers (the limit has its
    // own test in tests/protocol.rs).
    cfg.limits.messages_per_s = 1e9;
    cfg.limits.burst = 1e9;
    let srv = viewer::start(cfg).unwrap();
    let addr = srv.addr();
    let conn: Arc<Mutex<Option<Conn>>> = Arc::new(Mutex::new(None));
    let answered_errors = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let sentinels = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let (c2, e2, c3) = (conn.clone(), answered_errors.clone(), sentinels.clone());
    let t = SUITE.target(
        "viewer-session",
        session_seeds(),
        400,
        "",
        Duration::from_secs(30),
    );
    let t0 = Instant::now();
    let r = run(
        &t,
        move |b| {
            let mut guard = c2.lock().unwrap_or_else(|p| p.into_inner());
            let ws = guard.get_or_insert_with(|| connect(addr));
            let text = String::from_utf8_lossy(b).into_owned();
            // The sentinel: a `speed` message with a factor unique to this case, answered by
            // a `status` echoing it; everything before that answer is this mutant's.
            let n = c3.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let factor = 500.0 + n as f64 / 1024.0;
            let sentinel = format!(r#"{{"type":"speed","factor":{factor}}}"#);
            let sent = ws
                .send(Message::Text(text.into()))
                .and_then(|_| ws.send(Message::Text(sentinel.into())));
            if let Err(e) = sent {
                *guard = None;
                panic!("sending failed: the server dropped the connection: {e}");
            }
            let mut error = None;
            loop {
                match next_json(ws) {
                    Ok(m) if m["type"] == "status" && m["speed"].as_f64() == Some(factor) => break,
                    Ok(m) if m["type"] == "error" => {
                        assert!(m["code"].is_string() && m["message"].is_string(), "{m}");
                        error = Some(m["message"].as_str().unwrap_or("").to_string());
                    }
                    Ok(_) => {}
                    Err(e) => {
                        *guard = None;
                        panic!("after this message the server stopped serving: {e}");
                    }
                }
            }
            match error {
                Some(m) => {
                    e2.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    Err(m)
                }
                None => Ok(()),
            }
        },
        fuzzkit::is_json,
    );
    println!(
        "viewer-session: {} error frames; {:.1} s",
        answered_errors.load(std::sync::atomic::Ordering::Relaxed),
        t0.elapsed().as_secs_f64()
    );
    SUITE.check(&r, "viewer-session");
    // And a fresh client is served normally afterwards.
    let mut ws = connect(addr);
    ws.send(Message::Text(r#"{"type":"list"}"#.into())).unwrap();
    assert_eq!(next_json(&mut ws).unwrap()["type"], "listing");
    srv.stop();
}
