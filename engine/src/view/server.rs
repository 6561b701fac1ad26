//! The view's thread and its connections: the page's files, a JSON
//! snapshot (`/api/state`) and the WebSocket stream (`/ws`).
//!
//! One thread (the hub) takes the loop's updates, keeps the snapshot and
//! hands each message to every connected page's queue; it also accepts
//! connections. Each connection has a thread of its own: it reads one
//! request (16 KiB and 3 s for the whole of it), answers, and for `/ws`
//! streams its queue until the page goes away, stops reading (its queue
//! fills) or the run ends. At most [`MAX_CONNECTIONS`] at once.

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{Receiver, RecvTimeoutError, Sender, TrySendError, bounded};
use serde::Serialize;
use serde_json::json;

use super::{ReloadMsg, ShowInfo, TransitionMsg, Update};

/// Connections served at once (pages, snapshots).
pub const MAX_CONNECTIONS: usize = 16;
/// Messages a page may be behind by before it is let go.
const PAGE_QUEUE: usize = 600;
/// Transitions and log lines a page that joins late is given.
const HISTORY: usize = 200;
const LOG_LINES: usize = 300;
/// A request's line and headers, at most.
const REQUEST_BYTES: usize = 16 << 10;
/// How long a request may take to arrive, and a write to go out.
const IO_LIMIT: Duration = Duration::from_secs(3);
/// The largest message a page may send (it sends none but control frames).
const PAGE_MESSAGE_BYTES: usize = 4096;
/// Lines of a file shown either side of a diagnostic.
const EXCERPT_LINES: usize = 2;

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

/// What a page that joins is told first.
#[derive(Default)]
struct Snapshot {
    info: Option<ShowInfo>,
    tick: Option<serde_json::Value>,
    history: VecDeque<TransitionMsg>,
    log: VecDeque<super::LogMsg>,
    reload: Option<ReloadMsg>,
}

impl Snapshot {
    fn hello(&self) -> String {
        json!({
            "type": "hello",
            "info": self.info,
            "tick": self.tick,
            "history": self.history,
            "log": self.log,
            "reload": self.reload,
        })
        .to_string()
    }
}

struct Hub {
    snapshot: Snapshot,
    pages: Vec<Sender<Arc<str>>>,
    /// For the palm's place (forward kinematics of the safe setpoints).
    figure: Arc<crate::figure::Figure>,
}

fn lock(hub: &Mutex<Hub>) -> MutexGuard<'_, Hub> {
    // A connection thread cannot panic while holding it; if one did, the
    // data is still whole (every change is one assignment or push).
    hub.lock().unwrap_or_else(|e| e.into_inner())
}

/// A message for the pages: its type and its fields.
fn message<T: Serialize>(kind: &str, body: &T) -> Option<Arc<str>> {
    typed(kind, serde_json::to_value(body).ok()?)
}

/// `v` (an object) with its `type`, as text.
fn typed(kind: &str, mut v: serde_json::Value) -> Option<Arc<str>> {
    v.as_object_mut()?
        .insert("type".into(), serde_json::Value::from(kind));
    Some(Arc::from(v.to_string()))
}

/// Starts the hub on `listener`, fed by `rx`.
pub(super) fn start(
    listener: TcpListener,
    rx: Receiver<Update>,
    info: ShowInfo,
    figure: Arc<crate::figure::Figure>,
) -> std::io::Result<JoinHandle<()>> {
    listener.set_nonblocking(true)?;
    let hub = Arc::new(Mutex::new(Hub {
        snapshot: Snapshot {
            info: Some(info),
            ..Default::default()
        },
        pages: Vec::new(),
        figure,
    }));
    std::thread::Builder::new()
        .name("skyshow-view".into())
        .spawn(move || run_hub(&listener, &rx, &hub))
}

fn run_hub(listener: &TcpListener, rx: &Receiver<Update>, hub: &Arc<Mutex<Hub>>) {
    let stop = Arc::new(AtomicBool::new(false));
    let open = Arc::new(AtomicUsize::new(0));
    loop {
        accept_all(listener, hub, &stop, &open);
        match rx.recv_timeout(Duration::from_millis(10)) {
            Ok(Update::Stop) | Err(RecvTimeoutError::Disconnected) => break,
            Ok(u) => {
                apply(hub, u);
                // What else is queued, in one go.
                while let Ok(u) = rx.try_recv() {
                    if matches!(u, Update::Stop) {
                        stop.store(true, Ordering::SeqCst);
                        return;
                    }
                    apply(hub, u);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
        }
    }
    stop.store(true, Ordering::SeqCst);
    lock(hub).pages.clear();
}

/// Takes the update into the snapshot and hands it to every page.
fn apply(hub: &Mutex<Hub>, u: Update) {
    let mut h = lock(hub);
    let msg = match u {
        Update::Tick(mut t) => {
            let figure = &h.figure;
            t.hand_m = (t.safe_rad.len() == figure.joints.len())
                .then(|| {
                    let pose = crate::figure::Pose {
                        rad: t.safe_rad.clone(),
                    };
                    figure.left_arm.forward(&pose).position_m
                })
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .map(Into::into);
            let v = serde_json::to_value(&*t).ok();
            h.snapshot.tick = v.clone();
            v.and_then(|v| typed("tick", v))
        }
        Update::Transition(t) => {
            let m = message("transition", &t);
            push_capped(&mut h.snapshot.history, t, HISTORY);
            m
        }
        Update::Log(l) => {
            let m = message("log", &l);
            push_capped(&mut h.snapshot.log, l, LOG_LINES);
            m
        }
        Update::Reload(mut r, info) => {
            if let Some(d) = &mut r.disk {
                d.diagnostics = super::diagnostics(&d.text, EXCERPT_LINES);
            }
            let m = message("reload", &r);
            h.snapshot.reload = Some(r);
            if let Some(info) = info {
                h.snapshot.info = Some(*info);
                // A page redraws the graph from a fresh hello (which has
                // the new reload status too).
                let hello = Arc::<str>::from(h.snapshot.hello());
                h.pages.retain(|p| p.try_send(hello.clone()).is_ok());
            }
            m
        }
        Update::Stop => None,
    };
    if let Some(m) = msg {
        // A page whose queue is full has stopped reading: let it go.
        h.pages.retain(|p| match p.try_send(m.clone()) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => false,
        });
    }
}

fn push_capped<T>(q: &mut VecDeque<T>, item: T, cap: usize) {
    if q.len() >= cap {
        q.pop_front();
    }
    q.push_back(item);
}

fn accept_all(
    listener: &TcpListener,
    hub: &Arc<Mutex<Hub>>,
    stop: &Arc<AtomicBool>,
    open: &Arc<AtomicUsize>,
) {
    while let Ok((stream, _)) = listener.accept() {
        if open.load(Ordering::SeqCst) >= MAX_CONNECTIONS {
            busy(stream);
            continue;
        }
        open.fetch_add(1, Ordering::SeqCst);
        let (hub, stop, count) = (hub.clone(), stop.clone(), open.clone());
        let spawned = std::thread::Builder::new()
            .name("skyshow-view-page".into())
            .spawn(move || {
                serve(stream, &hub, &stop);
                count.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            // No thread: the connection is closed with the closure, and
            // its slot is free again.
            open.fetch_sub(1, Ordering::SeqCst);
        }
    }
}

/// Every slot is taken: a short answer, never waiting (the hub's thread
/// sends it). What the client sent so far is read first, so it gets the
/// answer rather than a reset.
fn busy(mut stream: TcpStream) {
    let _ = stream.set_nonblocking(true);
    let mut sink = [0u8; 4096];
    for _ in 0..4 {
        if !matches!(stream.read(&mut sink), Ok(n) if n > 0) {
            break;
        }
    }
    let _ = respond(
        &mut stream,
        "503 Service Unavailable",
        "text/plain",
        b"the view is serving as many pages as it can; try again\n",
    );
    let _ = stream.shutdown(std::net::Shutdown::Write);
}

/// A request's path and whether it asks for a WebSocket, with its key.
struct Request {
    path: String,
    websocket_key: Option<String>,
}

/// Why a request is not answered: its status and a line for the client.
struct Refusal(&'static str, &'static str);

/// Reads a request's line and headers: at most [`REQUEST_BYTES`], all
/// within [`IO_LIMIT`] (a client that sends a byte now and then is cut
/// off at the limit, not at each pause).
fn read_request(stream: &mut TcpStream) -> Result<Request, Refusal> {
    const TOO_SLOW: Refusal = Refusal("408 Request Timeout", "the request took too long\n");
    let deadline = std::time::Instant::now() + IO_LIMIT;
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        if buf.len() > REQUEST_BYTES {
            return Err(Refusal(
                "431 Request Header Fields Too Large",
                "the request is larger than 16 KiB\n",
            ));
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() || stream.set_read_timeout(Some(left)).is_err() {
            return Err(TOO_SLOW);
        }
        match stream.read(&mut chunk) {
            Ok(0) => return Err(Refusal("400 Bad Request", "the request ended early\n")),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return Err(TOO_SLOW),
        }
    };
    let head = String::from_utf8_lossy(&buf[..end]);
    let mut lines = head.split("\r\n");
    let mut parts = lines.next().unwrap_or_default().split_whitespace();
    let method = parts.next().unwrap_or_default();
    let Some(path) = parts.next() else {
        return Err(Refusal("400 Bad Request", "not an HTTP request\n"));
    };
    if method != "GET" {
        return Err(Refusal(
            "405 Method Not Allowed",
            "skyshow's view answers GET requests only\n",
        ));
    }
    let mut upgrade = false;
    let mut key = None;
    for line in lines {
        let Some((name, value)) = line.split_once(':') else {
            continue;
        };
        let value = value.trim();
        match name.trim().to_ascii_lowercase().as_str() {
            "upgrade" => upgrade = value.eq_ignore_ascii_case("websocket"),
            "sec-websocket-key" => key = Some(value.to_string()),
            _ => {}
        }
    }
    Ok(Request {
        path: path.to_string(),
        websocket_key: key.filter(|_| upgrade),
    })
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    stream.flush()
}

fn serve(mut stream: TcpStream, hub: &Mutex<Hub>, stop: &AtomicBool) {
    if stream.set_nonblocking(false).is_err() || stream.set_write_timeout(Some(IO_LIMIT)).is_err() {
        return;
    }
    let req = match read_request(&mut stream) {
        Ok(req) => req,
        Err(Refusal(status, text)) => {
            let _ = respond(&mut stream, status, "text/plain", text.as_bytes());
            // Read (a little of) what the client is still sending, so the
            // close does not reset the connection before it reads the
            // answer.
            let _ = stream.shutdown(std::net::Shutdown::Write);
            let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
            let mut sink = [0u8; 4096];
            for _ in 0..16 {
                if !matches!(stream.read(&mut sink), Ok(n) if n > 0) {
                    break;
                }
            }
            return;
        }
    };
    let path = req.path.split('?').next().unwrap_or_default();
    let _ = match (path, &req.websocket_key) {
        ("/ws", Some(key)) => {
            stream_page(stream, key, hub, stop);
            return;
        }
        ("/" | "/index.html", _) => respond(
            &mut stream,
            "200 OK",
            "text/html; charset=utf-8",
            INDEX_HTML.as_bytes(),
        ),
        ("/app.js", _) => respond(
            &mut stream,
            "200 OK",
            "text/javascript; charset=utf-8",
            APP_JS.as_bytes(),
        ),
        ("/style.css", _) => respond(
            &mut stream,
            "200 OK",
            "text/css; charset=utf-8",
            STYLE_CSS.as_bytes(),
        ),
        ("/api/state", _) => {
            let body = lock(hub).snapshot.hello();
            respond(&mut stream, "200 OK", "application/json", body.as_bytes())
        }
        ("/graph.svg", _) => {
            let svg = lock(hub)
                .snapshot
                .info
                .as_ref()
                .map(|i| i.graph_svg.clone())
                .unwrap_or_default();
            respond(&mut stream, "200 OK", "image/svg+xml", svg.as_bytes())
        }
        ("/favicon.ico", _) => respond(&mut stream, "204 No Content", "text/plain", b""),
        _ => respond(&mut stream, "404 Not Found", "text/plain", b"not found\n"),
    };
}

/// Upgrades to a WebSocket and streams the hub's messages, hello first.
fn stream_page(mut stream: TcpStream, key: &str, hub: &Mutex<Hub>, stop: &AtomicBool) {
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n\r\n"
    );
    if stream.write_all(head.as_bytes()).is_err() {
        return;
    }
    let (tx, rx) = bounded::<Arc<str>>(PAGE_QUEUE);
    {
        let mut h = lock(hub);
        if tx.try_send(Arc::from(h.snapshot.hello())).is_err() {
            return;
        }
        h.pages.push(tx);
    }
    // Short reads, so the thread also answers pings and sees a close.
    if stream
        .set_read_timeout(Some(Duration::from_millis(5)))
        .is_err()
    {
        return;
    }
    // A page sends nothing but pings and its close: small limits, so a
    // client cannot make the view hold megabytes.
    let config = tungstenite::protocol::WebSocketConfig::default()
        .read_buffer_size(4096)
        .max_message_size(Some(PAGE_MESSAGE_BYTES))
        .max_frame_size(Some(PAGE_MESSAGE_BYTES));
    let mut ws = tungstenite::WebSocket::from_raw_socket(
        stream,
        tungstenite::protocol::Role::Server,
        Some(config),
    );
    while !stop.load(Ordering::SeqCst) {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(m) => {
                if ws.send(tungstenite::Message::text(m.as_ref())).is_err() {
                    return;
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            // The hub let this page go (it fell behind) or stopped.
            Err(RecvTimeoutError::Disconnected) => break,
        }
        match ws.read() {
            Ok(tungstenite::Message::Close(_)) => break,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return,
        }
    }
    let _ = ws.close(None);
    let _ = ws.flush();
}
