//! `endonav serve` end to end (issue 16): the binary serves the page on loopback, refuses a
//! non-loopback address without `--allow-remote`, and a keyboard-driven episode it records
//! is read by `endonav demo stats` unchanged.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use tungstenite::{Message, WebSocket};

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills the server when the test ends, passed or not.
struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn next<S: std::io::Read + std::io::Write>(ws: &mut WebSocket<S>) -> serde_json::Value {
    loop {
        match ws.read().expect("the server answers") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Close(c) => panic!("closed: {c:?}"),
            _ => {}
        }
    }
}

fn expect<S: std::io::Read + std::io::Write>(ws: &mut WebSocket<S>, ty: &str) -> serde_json::Value {
    loop {
        let m = next(ws);
        if m["type"] == ty {
            return m;
        }
        assert_ne!(m["type"], "error", "waiting for {ty}: {m}");
    }
}

fn send<S: std::io::Read + std::io::Write>(ws: &mut WebSocket<S>, v: serde_json::Value) {
    ws.send(Message::Text(v.to_string().into())).unwrap();
}

#[test]
fn a_keyboard_episode_recorded_by_serve_is_read_by_demo_stats() {
    let dir = tmp("serve");
    let task = dir.join("task.toml");
    std::fs::write(&task, "cases = [\"vasc01\"]\nmax_steps = 8\n").unwrap();
    let runs = dir.join("runs");
    let child = Command::new(env!("CARGO_BIN_EXE_endonav"))
        .args(["serve", "--port", "0", "--task"])
        .arg(&task)
        .arg("--runs")
        .arg(&runs)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut child = Killed(child);
    let stdout = child.0.stdout.take().unwrap();
    let mut reader = BufReader::new(stdout);
    let mut line = String::new();
    reader.read_line(&mut line).unwrap();
    // Keep reading what the server prints (a closed pipe would end it with SIGPIPE).
    std::thread::spawn(move || std::io::copy(&mut reader, &mut std::io::sink()));
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://127.0.0.1:"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    let ws_url = format!("{}ws", url.replacen("http://", "ws://", 1));
    let (mut ws, _) = tungstenite::connect(ws_url).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    }
    let welcome = expect(&mut ws, "welcome");
    assert!(welcome["task_toml"]
        .as_str()
        .unwrap()
        .contains("max_steps = 8"));
    send(
        &mut ws,
        serde_json::json!({"type": "pause", "paused": true}),
    );
    expect(&mut ws, "status");
    send(
        &mut ws,
        serde_json::json!({"type": "teleop", "pick": {"case": 0}, "keep_failures": true}),
    );
    expect(&mut ws, "episode");
    send(
        &mut ws,
        serde_json::json!({"type": "keys", "held": ["wire_push", "cath_push"]}),
    );
    for _ in 0..8 {
        send(&mut ws, serde_json::json!({"type": "step"}));
    }
    let end = expect(&mut ws, "end");
    let rel = end["recorded"].as_str().expect("recorded").to_string();
    let set = runs
        .join("keyboard-demos")
        .join(rel.rsplit_once('/').unwrap().0);
    drop(child);
    let out = Command::new(env!("CARGO_BIN_EXE_endonav"))
        .args(["demo", "stats"])
        .arg(&set)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.starts_with("1 episodes"), "{text}");
    assert!(
        text.contains("vasc01") && text.contains("8 steps"),
        "{text}"
    );

    // Beyond loopback only with the explicit flag.
    let out = Command::new(env!("CARGO_BIN_EXE_endonav"))
        .args(["serve", "--bind", "0.0.0.0", "--port", "0", "--runs"])
        .arg(&runs)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--allow-remote"), "{err}");
}
