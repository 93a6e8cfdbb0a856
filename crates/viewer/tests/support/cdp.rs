//! A small Chrome DevTools Protocol client over the WebSocket crate the viewer already
//! uses: start headless Chromium, open a page, evaluate JavaScript, press keys, take a
//! screenshot. Enough for the browser test and the frame-rate benchmark, without a
//! browser-driving crate (chromiumoxide generates bindings for the whole protocol and
//! would dominate the build).
//!
//! The browser is found as `$ENDONAV_CHROMIUM`, else `chromium`, `chromium-browser`,
//! `google-chrome` on the PATH. Without one the test fails, unless `ENDONAV_SKIP_BROWSER=1`
//! opts out explicitly.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use base64::Engine;
use futures_util::stream::SplitSink;
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio::sync::oneshot;
use tokio_tungstenite::tungstenite::Message;

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;
type Pending = Arc<Mutex<HashMap<u64, oneshot::Sender<Value>>>>;

/// The flags a headless Chromium needs in a container or CI machine without network: no
/// sandbox (runs as root there), no GPU, no background connections to Google's hosts.
const FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--mute-audio",
    "--window-size=1600,1200",
    "--remote-debugging-port=0",
];

/// Where the browser binary is, if anywhere.
pub fn find_browser() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("ENDONAV_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for name in [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// The variable that opts out of the browser test explicitly (`ENDONAV_SKIP_BROWSER=1`).
pub const SKIP_VAR: &str = "ENDONAV_SKIP_BROWSER";

/// The browser to use, or `None` to skip when [`SKIP_VAR`] is `1`. Without a browser and
/// without that opt-out this panics: CI (and `cargo test --workspace --release` anywhere)
/// must not pass silently without the browser test.
pub fn browser_or_skip(what: &str) -> Option<PathBuf> {
    if std::env::var(SKIP_VAR).as_deref() == Ok("1") {
        eprintln!("SKIPPED: {what}: {SKIP_VAR}=1");
        return None;
    }
    match find_browser() {
        Some(p) => Some(p),
        None => panic!(
            "{what}: no Chromium found: install it (Debian: apt-get install chromium; .ci/run \
             does) or set ENDONAV_CHROMIUM to its binary; {SKIP_VAR}=1 skips this test \
             explicitly"
        ),
    }
}

/// A running headless browser.
pub struct Browser {
    child: Child,
    sink: tokio::sync::Mutex<SplitSink<Ws, Message>>,
    pending: Pending,
    events: Arc<Mutex<Vec<Value>>>,
    next_id: AtomicU64,
    _profile: TempProfile,
}

struct TempProfile(PathBuf);

impl Drop for TempProfile {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A page (a target attached with a flat session).
pub struct Page<'a> {
    browser: &'a Browser,
    session: String,
}

impl Browser {
    /// Start `binary` headless and connect to its DevTools socket.
    pub async fn launch(binary: &std::path::Path) -> Result<Browser, String> {
        let profile = std::env::temp_dir().join(format!(
            "endonav-chromium-{}-{}",
            std::process::id(),
            Instant::now().elapsed().as_nanos()
        ));
        let _ = std::fs::remove_dir_all(&profile);
        std::fs::create_dir_all(&profile).map_err(|e| e.to_string())?;
        let mut child = Command::new(binary)
            .args(FLAGS)
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", binary.display()))?;
        let stderr = child.stderr.take().ok_or("no stderr")?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut sent = false;
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if !sent {
                    if let Some(url) = line.split("DevTools listening on ").nth(1) {
                        let _ = tx.send(url.trim().to_string());
                        sent = true;
                    }
                }
            }
        });
        let url = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(u) => u,
            Err(_) => {
                let _ = child.kill();
                return Err("Chromium did not print its DevTools address within 60 s".into());
            }
        };
        let (ws, _) = tokio_tungstenite::connect_async(url.as_str())
            .await
            .map_err(|e| format!("DevTools socket {url}: {e}"))?;
        let (sink, mut stream) = ws.split();
        let pending: Pending = Arc::new(Mutex::new(HashMap::new()));
        let events = Arc::new(Mutex::new(Vec::new()));
        let (p2, e2) = (pending.clone(), events.clone());
        tokio::spawn(async move {
            while let Some(Ok(m)) = stream.next().await {
                let Ok(text) = m.to_text() else { continue };
                let Ok(v) = serde_json::from_str::<Value>(text) else {
                    continue;
                };
                if let Some(id) = v["id"].as_u64() {
                    if let Some(tx) = p2.lock().unwrap().remove(&id) {
                        let _ = tx.send(v);
                    }
                } else {
                    e2.lock().unwrap().push(v);
                }
            }
        });
        Ok(Browser {
            child,
            sink: tokio::sync::Mutex::new(sink),
            pending,
            events,
            next_id: AtomicU64::new(1),
            _profile: TempProfile(profile),
        })
    }

    /// Call `method` (in `session`, or on the browser) and return its result.
    pub async fn call(
        &self,
        method: &str,
        params: Value,
        session: Option<&str>,
    ) -> Result<Value, String> {
        let id = self.next_id.fetch_add(1, Ordering::SeqCst);
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = session {
            msg["sessionId"] = json!(s);
        }
        let (tx, rx) = oneshot::channel();
        self.pending.lock().unwrap().insert(id, tx);
        self.sink
            .lock()
            .await
            .send(Message::Text(msg.to_string().into()))
            .await
            .map_err(|e| format!("{method}: {e}"))?;
        let v = tokio::time::timeout(Duration::from_secs(60), rx)
            .await
            .map_err(|_| format!("{method}: no answer within 60 s"))?
            .map_err(|_| format!("{method}: the browser went away"))?;
        if v.get("error").is_some() {
            return Err(format!("{method}: {}", v["error"]));
        }
        Ok(v["result"].clone())
    }

    /// Open `url` in a new page of `width` × `height` CSS px.
    pub async fn open(&self, url: &str, width: u32, height: u32) -> Result<Page<'_>, String> {
        let t = self
            .call("Target.createTarget", json!({"url": "about:blank"}), None)
            .await?;
        let target = t["targetId"].as_str().ok_or("no targetId")?.to_string();
        let a = self
            .call(
                "Target.attachToTarget",
                json!({"targetId": target, "flatten": true}),
                None,
            )
            .await?;
        let session = a["sessionId"].as_str().ok_or("no sessionId")?.to_string();
        let page = Page {
            browser: self,
            session,
        };
        page.call("Page.enable", json!({})).await?;
        page.call("Runtime.enable", json!({})).await?;
        page.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": false}),
        )
        .await?;
        page.call("Page.navigate", json!({"url": url})).await?;
        Ok(page)
    }

    /// JavaScript exceptions and console errors seen so far.
    pub fn page_errors(&self) -> Vec<String> {
        self.events
            .lock()
            .unwrap()
            .iter()
            .filter_map(|e| match e["method"].as_str() {
                Some("Runtime.exceptionThrown") => {
                    Some(format!("exception: {}", e["params"]["exceptionDetails"]))
                }
                Some("Runtime.consoleAPICalled") if e["params"]["type"] == "error" => {
                    Some(format!("console.error: {}", e["params"]["args"]))
                }
                _ => None,
            })
            .collect()
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Virtual key codes of the keys the page uses.
fn key_code(key: &str) -> (i64, &'static str) {
    match key {
        "ArrowUp" => (38, "ArrowUp"),
        "ArrowDown" => (40, "ArrowDown"),
        "ArrowLeft" => (37, "ArrowLeft"),
        "ArrowRight" => (39, "ArrowRight"),
        " " => (32, "Space"),
        "w" => (87, "KeyW"),
        "a" => (65, "KeyA"),
        "s" => (83, "KeyS"),
        "d" => (68, "KeyD"),
        "r" => (82, "KeyR"),
        _ => (0, ""),
    }
}

impl Page<'_> {
    /// Call `method` in this page's session.
    pub async fn call(&self, method: &str, params: Value) -> Result<Value, String> {
        self.browser.call(method, params, Some(&self.session)).await
    }

    /// Evaluate `expr` (awaiting a promise) and return its value as JSON.
    pub async fn eval(&self, expr: &str) -> Result<Value, String> {
        let r = self
            .call(
                "Runtime.evaluate",
                json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
            )
            .await?;
        if let Some(ex) = r.get("exceptionDetails") {
            return Err(format!("{expr}: {ex}"));
        }
        Ok(r["result"]["value"].clone())
    }

    /// Evaluate `expr` every 100 ms until it is `true` (or fail after `within`).
    pub async fn wait_for(&self, expr: &str, within: Duration) -> Result<(), String> {
        let t0 = Instant::now();
        loop {
            if self.eval(expr).await.ok() == Some(Value::Bool(true)) {
                return Ok(());
            }
            if t0.elapsed() > within {
                let state = self
                    .eval("JSON.stringify(window.endonav && endonav.state())")
                    .await;
                return Err(format!(
                    "timed out waiting for `{expr}`; page state: {state:?}"
                ));
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Press (`down`) or release a key, as the keyboard does.
    pub async fn key(&self, key: &str, down: bool) -> Result<(), String> {
        let (vk, code) = key_code(key);
        let mut p = json!({
            "type": if down { "keyDown" } else { "keyUp" },
            "key": key, "code": code,
            "windowsVirtualKeyCode": vk, "nativeVirtualKeyCode": vk,
        });
        if down && key.len() == 1 {
            p["text"] = json!(key);
        }
        self.call("Input.dispatchKeyEvent", p).await.map(|_| ())
    }

    /// Click the element with this id.
    pub async fn click(&self, id: &str) -> Result<(), String> {
        self.eval(&format!("document.getElementById('{id}').click(), true"))
            .await
            .map(|_| ())
    }

    /// A PNG screenshot of the page.
    pub async fn screenshot(&self) -> Result<Vec<u8>, String> {
        let r = self
            .call("Page.captureScreenshot", json!({"format": "png"}))
            .await?;
        let data = r["data"].as_str().ok_or("no screenshot data")?;
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| e.to_string())
    }
}
