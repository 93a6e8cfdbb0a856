//! Shared by the viewer's integration tests: a server on a free port over a temporary runs
//! folder, and a WebSocket client of its protocol.
#![allow(dead_code)]

pub mod cdp;

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio_tungstenite::tungstenite::Message;

/// A fresh folder under the target directory.
pub fn temp_dir(tag: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("viewer-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The task of these tests: vasc01, the paper's settings, `max_steps` steps.
pub fn task(max_steps: usize) -> env::EnvParams {
    env::EnvParams {
        cases: vec!["vasc01".into()],
        max_steps,
        ..env::EnvParams::default()
    }
}

/// A loopback server on a free port offering vasc01 only.
pub fn server(tag: &str, max_steps: usize) -> (viewer::Server, PathBuf) {
    let runs = temp_dir(tag);
    let mut c = viewer::ViewerConfig::new(task(max_steps), &runs);
    c.port = 0;
    c.cases = vec!["vasc01".into()];
    (viewer::start(c).expect("the server starts"), runs)
}

/// A WebSocket client of the viewer protocol.
pub struct Client {
    ws: tokio_tungstenite::WebSocketStream<
        tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>,
    >,
}

impl Client {
    /// Connect and read the greeting (`welcome`, `listing`, `scene`).
    pub async fn connect(addr: SocketAddr) -> (Client, Value) {
        let (ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws"))
            .await
            .expect("the WebSocket connects");
        let mut c = Client { ws };
        let welcome = c.next().await;
        assert_eq!(welcome["type"], "welcome", "{welcome}");
        c.expect("listing").await;
        c.expect("scene").await;
        (c, welcome)
    }

    /// Send a JSON message.
    pub async fn send(&mut self, v: Value) {
        self.send_text(v.to_string()).await;
    }

    /// Send raw text.
    pub async fn send_text(&mut self, t: String) {
        self.ws.send(Message::Text(t.into())).await.expect("send");
    }

    /// Send a binary frame.
    pub async fn send_binary(&mut self, b: Vec<u8>) {
        self.ws.send(Message::Binary(b.into())).await.expect("send");
    }

    /// The next JSON message (fails after 120 s).
    pub async fn next(&mut self) -> Value {
        loop {
            let m = tokio::time::timeout(Duration::from_secs(120), self.ws.next())
                .await
                .expect("a message within 120 s")
                .expect("the connection is open")
                .expect("a valid frame");
            match m {
                Message::Text(t) => return serde_json::from_str(t.as_str()).expect("JSON"),
                Message::Close(c) => panic!("the server closed the connection: {c:?}"),
                _ => continue,
            }
        }
    }

    /// The next message, or `None` when the connection ended.
    pub async fn try_next(&mut self, within: Duration) -> Option<Value> {
        match tokio::time::timeout(within, self.ws.next()).await {
            Ok(Some(Ok(Message::Text(t)))) => serde_json::from_str(t.as_str()).ok(),
            Ok(Some(Ok(_))) => Some(json!({"type": "other"})),
            _ => None,
        }
    }

    /// Read until a message of type `ty`, returning it.
    pub async fn expect(&mut self, ty: &str) -> Value {
        loop {
            let m = self.next().await;
            if m["type"] == ty {
                return m;
            }
            assert_ne!(m["type"], "error", "waiting for {ty}: {m}");
        }
    }

    /// Read until a message of type `ty`; every message before it and it.
    pub async fn collect_until(&mut self, ty: &str) -> Vec<Value> {
        let mut v = Vec::new();
        loop {
            let m = self.next().await;
            let done = m["type"] == ty;
            v.push(m);
            if done {
                return v;
            }
        }
    }
}

/// All frames in a list of messages, in order.
pub fn frames(msgs: &[Value]) -> Vec<Value> {
    msgs.iter()
        .filter(|m| m["type"] == "frames")
        .flat_map(|m| m["frames"].as_array().cloned().unwrap_or_default())
        .collect()
}
