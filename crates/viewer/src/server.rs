//! The HTTP + WebSocket server: the page and its assets (embedded in the binary), the lumen
//! pictures, and `/ws`, where each connection gets a [`session`](crate::session) thread.
//!
//! Every client message passes three checks before a session sees it: size (a larger
//! message gets an error frame; one beyond the transport limit closes only that
//! connection), rate (a token bucket; excess messages are dropped with an error frame) and
//! form (JSON of a known type and fields). Requests whose `Host` is not this machine are
//! refused while the server listens on loopback (DNS rebinding), and WebSocket upgrades
//! whose `Origin` is another site are refused (cross-site WebSocket hijacking).

use std::net::SocketAddr;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::{SinkExt, StreamExt};
use tokio::sync::{mpsc, oneshot};

use crate::assets;
use crate::config::ViewerConfig;
use crate::error::{Result, ViewerError};
use crate::protocol::{parse_client, ServerMsg};
use crate::session::{self, Out};
use crate::shared::Shared;

/// Frames sent in one `frames` message at most.
const MAX_BATCH: usize = 256;
/// Shortest time between two `too_frequent` error frames to one client.
const RATE_ERROR_EVERY: Duration = Duration::from_millis(250);

/// A running server; dropped or [`Server::stop`]ped, it stops.
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// The address it listens on (the port is the real one when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's URL.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Stop serving and wait for the server thread (open connections are closed).
    pub fn stop(mut self) {
        self.shutdown_now();
    }

    /// Serve until the process ends (or another thread calls `stop` on a clone of the
    /// shutdown; used by the CLI, which ends on Ctrl-C).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    fn shutdown_now(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.shutdown_now();
    }
}

/// Check `config`, load its cases, bind its address and serve on a background thread.
pub fn start(config: ViewerConfig) -> Result<Server> {
    let addr = SocketAddr::new(config.bind, config.port);
    let shared = Arc::new(Shared::new(config)?);
    let listen_err = |e: std::io::Error| ViewerError::Listen {
        addr: addr.to_string(),
        message: e.to_string(),
    };
    let std_listener = std::net::TcpListener::bind(addr).map_err(listen_err)?;
    std_listener.set_nonblocking(true).map_err(listen_err)?;
    let local = std_listener.local_addr().map_err(listen_err)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("endonav-viewer-io")
        .enable_all()
        .build()
        .map_err(listen_err)?;
    let listener = {
        let _guard = rt.enter();
        tokio::net::TcpListener::from_std(std_listener).map_err(listen_err)?
    };
    let app = router(shared);
    let (tx, rx) = oneshot::channel::<()>();
    let thread = std::thread::Builder::new()
        .name("endonav-viewer".into())
        .spawn(move || {
            rt.block_on(async move {
                let serve = axum::serve(
                    listener,
                    app.into_make_service_with_connect_info::<SocketAddr>(),
                );
                tokio::select! {
                    _ = serve => {}
                    _ = rx => {}
                }
            });
            rt.shutdown_timeout(Duration::from_secs(2));
        })
        .map_err(listen_err)?;
    Ok(Server {
        addr: local,
        shutdown: Some(tx),
        thread: Some(thread),
    })
}

fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/app.js", get(app_js))
        .route("/style.css", get(style_css))
        .route("/lumen/{file}", get(lumen))
        .route("/ws", get(ws))
        .fallback(not_found)
        .with_state(shared)
}

/// The host part of a `Host` header (`[::1]:8017` → `::1`).
fn host_name(host: &str) -> &str {
    if let Some(rest) = host.strip_prefix('[') {
        return rest.split(']').next().unwrap_or("");
    }
    host.rsplit_once(':').map_or(host, |(h, _)| h)
}

/// Refuse requests addressed to another name while serving loopback only.
fn check_host(shared: &Shared, headers: &HeaderMap) -> Result<(), Response> {
    if shared.config.is_remote() {
        return Ok(());
    }
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    let name = host_name(host).to_ascii_lowercase();
    let local = name == "localhost"
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback());
    if local {
        Ok(())
    } else {
        Err((
            StatusCode::FORBIDDEN,
            format!("this server answers requests to this machine only, not to host '{host}'"),
        )
            .into_response())
    }
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    let mut r = body.into_response();
    let h = r.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'self'; img-src 'self'; connect-src 'self'; style-src 'self'; \
             script-src 'self'; object-src 'none'; frame-ancestors 'none'",
        ),
    );
    r
}

async fn index(State(sh): State<Arc<Shared>>, headers: HeaderMap) -> Response {
    if let Err(r) = check_host(&sh, &headers) {
        return r;
    }
    asset("text/html; charset=utf-8", assets::INDEX_HTML)
}

async fn app_js(State(sh): State<Arc<Shared>>, headers: HeaderMap) -> Response {
    if let Err(r) = check_host(&sh, &headers) {
        return r;
    }
    asset("text/javascript; charset=utf-8", assets::APP_JS)
}

async fn style_css(State(sh): State<Arc<Shared>>, headers: HeaderMap) -> Response {
    if let Err(r) = check_host(&sh, &headers) {
        return r;
    }
    asset("text/css; charset=utf-8", assets::STYLE_CSS)
}

async fn not_found() -> Response {
    (StatusCode::NOT_FOUND, "not found").into_response()
}

async fn lumen(
    State(sh): State<Arc<Shared>>,
    headers: HeaderMap,
    Path(file): Path<String>,
) -> Response {
    if let Err(r) = check_host(&sh, &headers) {
        return r;
    }
    let Some(index) = file
        .strip_suffix(".png")
        .and_then(|n| n.parse::<usize>().ok())
    else {
        return not_found().await;
    };
    let scene = match sh.rendered_scene(index) {
        Some(s) => Ok(s),
        None => {
            let sh2 = sh.clone();
            match tokio::task::spawn_blocking(move || sh2.scene(index)).await {
                Ok(r) => r,
                Err(e) => Err(ViewerError::request(e.to_string())),
            }
        }
    };
    match scene {
        Ok(s) => {
            let mut r = s.png.clone().into_response();
            r.headers_mut()
                .insert(header::CONTENT_TYPE, HeaderValue::from_static("image/png"));
            r.headers_mut()
                .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            r
        }
        Err(_) => not_found().await,
    }
}

async fn ws(
    State(sh): State<Arc<Shared>>,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    if let Err(r) = check_host(&sh, &headers) {
        return r;
    }
    // A page of another site must not drive this server through the user's browser.
    if let Some(origin) = headers.get(header::ORIGIN).and_then(|o| o.to_str().ok()) {
        let host = headers
            .get(header::HOST)
            .and_then(|h| h.to_str().ok())
            .unwrap_or("");
        let same = origin.eq_ignore_ascii_case(&format!("http://{host}"));
        if !same {
            return (
                StatusCode::FORBIDDEN,
                format!("WebSocket from another origin ({origin}) refused"),
            )
                .into_response();
        }
    }
    let limit = sh.config.limits.max_transport_bytes;
    upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| client(socket, sh))
}

/// A token bucket: `rate` messages per second sustained, `burst` at once.
struct Bucket {
    tokens: f64,
    last: Instant,
    rate: f64,
    burst: f64,
}

impl Bucket {
    fn take(&mut self) -> bool {
        let now = Instant::now();
        self.tokens =
            (self.tokens + now.duration_since(self.last).as_secs_f64() * self.rate).min(self.burst);
        self.last = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

async fn client(socket: WebSocket, sh: Arc<Shared>) {
    let (mut sink, mut stream) = socket.split();
    let limits = sh.config.limits;
    if sh.clients.fetch_add(1, Ordering::SeqCst) >= limits.max_clients {
        sh.clients.fetch_sub(1, Ordering::SeqCst);
        let m = ServerMsg::error(
            "busy",
            format!(
                "the server serves {} pages at most; close one",
                limits.max_clients
            ),
        );
        let _ = sink.send(Message::Text(m.to_json().into())).await;
        let _ = sink
            .send(Message::Close(Some(CloseFrame {
                code: 1013,
                reason: "busy".into(),
            })))
            .await;
        return;
    }
    let id = sh.next_session.fetch_add(1, Ordering::SeqCst);
    let (cmd_tx, cmd_rx) = std::sync::mpsc::channel();
    let (out_tx, out_rx) = mpsc::channel::<Out>(64);
    let session_out = out_tx.clone();
    let sh2 = sh.clone();
    let thread = std::thread::Builder::new()
        .name(format!("endonav-viewer-session-{id}"))
        .spawn(move || session::run(sh2, cmd_rx, session_out, id));
    if thread.is_err() {
        let m = ServerMsg::error("busy", "cannot start a session thread");
        let _ = sink.send(Message::Text(m.to_json().into())).await;
        sh.clients.fetch_sub(1, Ordering::SeqCst);
        return;
    }
    let writer = tokio::spawn(write_loop(sink, out_rx));

    let mut bucket = Bucket {
        tokens: limits.burst,
        last: Instant::now(),
        rate: limits.messages_per_s,
        burst: limits.burst,
    };
    let mut last_rate_error: Option<Instant> = None;
    while let Some(msg) = stream.next().await {
        let reply = match msg {
            Ok(Message::Text(text)) => {
                if !bucket.take() {
                    let now = Instant::now();
                    if last_rate_error.is_some_and(|t| now.duration_since(t) < RATE_ERROR_EVERY) {
                        continue;
                    }
                    last_rate_error = Some(now);
                    Some(ServerMsg::error(
                        "too_frequent",
                        format!(
                            "more than {} messages per second: messages are dropped",
                            limits.messages_per_s
                        ),
                    ))
                } else if text.len() > limits.max_message_bytes {
                    Some(ServerMsg::error(
                        "too_large",
                        format!(
                            "a message of {} bytes; the limit is {}",
                            text.len(),
                            limits.max_message_bytes
                        ),
                    ))
                } else {
                    match parse_client(text.as_str()) {
                        Ok(m) => {
                            if cmd_tx.send(m).is_err() {
                                break; // the session ended
                            }
                            None
                        }
                        Err(e) => Some(ServerMsg::error("malformed", e)),
                    }
                }
            }
            Ok(Message::Binary(_)) => Some(ServerMsg::error(
                "binary",
                "binary frames are not part of the protocol: send JSON text",
            )),
            Ok(Message::Close(_)) => break,
            Ok(_) => None,   // ping/pong: answered by the transport
            Err(_) => break, // transport error (e.g. beyond the transport size limit)
        };
        if let Some(r) = reply {
            if out_tx.send(Out::Msg(Box::new(r))).await.is_err() {
                break;
            }
        }
    }
    drop(cmd_tx);
    drop(out_tx);
    let _ = writer.await;
    sh.clients.fetch_sub(1, Ordering::SeqCst);
}

/// Send what the session produces; consecutive frames go out as one `frames` message, with
/// device shapes only in the newest (the page draws the newest; the charts use them all).
async fn write_loop(
    mut sink: futures_util::stream::SplitSink<WebSocket, Message>,
    mut rx: mpsc::Receiver<Out>,
) {
    let mut pending: Option<Out> = None;
    loop {
        let first = match pending.take() {
            Some(o) => o,
            None => match rx.recv().await {
                Some(o) => o,
                None => break,
            },
        };
        let text = match first {
            Out::Msg(m) => m.to_json(),
            Out::Frame(f) => {
                let mut frames = vec![*f];
                while frames.len() < MAX_BATCH {
                    match rx.try_recv() {
                        Ok(Out::Frame(f)) => frames.push(*f),
                        Ok(other) => {
                            pending = Some(other);
                            break;
                        }
                        Err(_) => break,
                    }
                }
                let n = frames.len();
                for f in &mut frames[..n - 1] {
                    f.catheter_mm = None;
                    f.guidewire_mm = None;
                }
                ServerMsg::Frames { frames }.to_json()
            }
        };
        if sink.send(Message::Text(text.into())).await.is_err() {
            break;
        }
    }
    let _ = sink.close().await;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_names() {
        assert_eq!(host_name("127.0.0.1:8017"), "127.0.0.1");
        assert_eq!(host_name("[::1]:8017"), "::1");
        assert_eq!(host_name("localhost"), "localhost");
        assert_eq!(host_name("evil.example:80"), "evil.example");
    }
}
