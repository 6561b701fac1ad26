//! The view's server: the page's files, a JSON snapshot (`/api/state`)
//! and the WebSocket stream (`/ws`), served by hyper through `web/` (the
//! access rules and the limits every skyshow server has).
//!
//! One thread (the hub) takes the loop's updates, keeps the snapshot and
//! hands each message to every connected page's bounded queue without
//! waiting: a page whose queue is full has stopped reading and is let go.
//! Each page's task (on the server's runtime) streams its queue until the
//! page goes away, falls silent ([`web::SILENCE_LIMIT`]) or the run ends.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;

use crossbeam::channel::Receiver;
use futures_util::StreamExt;
use hyper::body::{Bytes, Incoming};
use hyper::header::{CACHE_CONTROL, CONTENT_TYPE, HeaderValue, SET_COOKIE};
use hyper::{Request, Response};
use serde::Serialize;
use serde_json::json;
use tokio::sync::mpsc::{Sender, error::TrySendError};
use tokio_tungstenite::tungstenite::{Message, Utf8Bytes};

use super::{ReloadMsg, ShowInfo, TransitionMsg, Update};
use crate::web::{self, Answer, Body, Conn, Handler, socket};

/// Messages a page may be behind by before it is let go (4 s of ticks).
const PAGE_QUEUE: usize = 120;
/// Transitions and log lines a page that joins late is given.
const HISTORY: usize = 200;
const LOG_LINES: usize = 300;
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

pub(super) struct Hub {
    snapshot: Snapshot,
    pages: Vec<Sender<Utf8Bytes>>,
    /// For the palm's place (forward kinematics of the safe setpoints).
    figure: Arc<crate::figure::Figure>,
}

fn lock(hub: &Mutex<Hub>) -> MutexGuard<'_, Hub> {
    // No page task nor the hub panics while holding it; if one did, the
    // data is still whole (every change is one assignment or push).
    hub.lock().unwrap_or_else(|e| e.into_inner())
}

/// A message for the pages: its type and its fields.
fn message<T: Serialize>(kind: &str, body: &T) -> Option<Utf8Bytes> {
    typed(kind, serde_json::to_value(body).ok()?)
}

/// `v` (an object) with its `type`, as text.
fn typed(kind: &str, mut v: serde_json::Value) -> Option<Utf8Bytes> {
    v.as_object_mut()?
        .insert("type".into(), serde_json::Value::from(kind));
    Some(Utf8Bytes::from(v.to_string()))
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
        Update::Reload(mut r) => {
            if let Some(d) = &mut r.disk {
                d.diagnostics = super::diagnostics(&d.text, EXCERPT_LINES);
            }
            let m = message("reload", &r);
            h.snapshot.reload = Some(r);
            m
        }
        Update::Info(info) => {
            // A layout finished late for a version already replaced is
            // not drawn.
            if h.snapshot
                .info
                .as_ref()
                .is_some_and(|i| i.version > info.version)
            {
                return;
            }
            h.snapshot.info = Some(*info);
            // A page redraws the graph from a fresh hello (which has the
            // latest reload status too).
            let hello = Utf8Bytes::from(h.snapshot.hello());
            h.pages.retain(|p| p.try_send(hello.clone()).is_ok());
            None
        }
        Update::Stop => None,
    };
    if let Some(m) = msg {
        // A page whose queue is full has stopped reading: let it go.
        h.pages.retain(|p| match p.try_send(m.clone()) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Closed(_)) => false,
        });
    }
}

fn push_capped<T>(q: &mut VecDeque<T>, item: T, cap: usize) {
    if q.len() >= cap {
        q.pop_front();
    }
    q.push_back(item);
}

/// Starts the hub's thread, fed by `rx`; the pages it serves are the
/// ones [`ViewHandler`] registers.
pub(super) fn start_hub(
    rx: Receiver<Update>,
    info: ShowInfo,
    figure: Arc<crate::figure::Figure>,
) -> std::io::Result<(Arc<Mutex<Hub>>, JoinHandle<()>)> {
    let hub = Arc::new(Mutex::new(Hub {
        snapshot: Snapshot {
            info: Some(info),
            ..Default::default()
        },
        pages: Vec::new(),
        figure,
    }));
    let h = hub.clone();
    let thread = std::thread::Builder::new()
        .name("skyshow-view".into())
        .spawn(move || run_hub(&rx, &h))?;
    Ok((hub, thread))
}

fn run_hub(rx: &Receiver<Update>, hub: &Mutex<Hub>) {
    while let Ok(u) = rx.recv() {
        if matches!(u, Update::Stop) {
            break;
        }
        apply(hub, u);
    }
    // Each page's task sees its queue close and ends.
    lock(hub).pages.clear();
}

/// The view's answers, behind the access rules.
pub(super) struct ViewHandler {
    pub hub: Arc<Mutex<Hub>>,
    /// The token's cookie (`name=token`), for a server that has one.
    pub cookie: Option<String>,
    /// One folded layout at a time (each may run dot for its time limit).
    pub folding: Arc<tokio::sync::Semaphore>,
}

/// The most groups a fold request may name.
const FOLDS: usize = 64;

/// `/graph.svg?fold=A,B`: the running version's graph with groups A and B
/// folded, laid out on a blocking thread (a second request while one is
/// laid out is told to try again). The answer says its version
/// (`x-skyshow-version`), so a page that has since been sent a newer graph
/// can drop it.
async fn folded_graph(
    hub: &Mutex<Hub>,
    folding: &Arc<tokio::sync::Semaphore>,
    query: &str,
) -> Response<Body> {
    let folds: Vec<String> = query
        .split('&')
        .filter_map(|kv| kv.strip_prefix("fold="))
        .flat_map(|v| v.split(','))
        .filter(|g| !g.is_empty())
        .take(FOLDS)
        .map(str::to_string)
        .collect();
    let Some((graph, version)) = lock(hub)
        .snapshot
        .info
        .as_ref()
        .map(|i| (i.graph.clone(), i.version))
    else {
        return web::text(503, "the view has no show yet\n");
    };
    let Ok(permit) = folding.clone().try_acquire_owned() else {
        return web::text(503, "the view is laying out another fold; try again\n");
    };
    let job = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        graph
            .folded(folds.iter().map(String::as_str))
            .layout()
            .to_svg()
    });
    // The layout is bounded by dot's own limit; this is a second fence.
    let limit = crate::show::layout::DOT_TIME_LIMIT + std::time::Duration::from_secs(3);
    match tokio::time::timeout(limit, job).await {
        Ok(Ok(svg)) => {
            let mut r = file("image/svg+xml", svg);
            if let Ok(v) = HeaderValue::from_str(&version.to_string()) {
                r.headers_mut().insert("x-skyshow-version", v);
            }
            r
        }
        _ => web::text(
            503,
            "the folded graph could not be laid out in time; try again\n",
        ),
    }
}

fn file(kind: &'static str, body: impl Into<Bytes>) -> Response<Body> {
    let mut r = Response::new(Body::new(body.into()));
    let h = r.headers_mut();
    h.insert(CONTENT_TYPE, HeaderValue::from_static(kind));
    h.insert(CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        "x-content-type-options",
        HeaderValue::from_static("nosniff"),
    );
    // The token in the page's URL goes to no other site.
    h.insert("referrer-policy", HeaderValue::from_static("no-referrer"));
    // No other site may frame the page.
    h.insert(
        "content-security-policy",
        HeaderValue::from_static("frame-ancestors 'none'"),
    );
    r
}

impl Handler for ViewHandler {
    fn answer(self: Arc<Self>, mut req: Request<Incoming>, conn: Conn) -> Answer {
        Box::pin(async move {
            if req.method() != hyper::Method::GET {
                return web::text(405, "skyshow's view answers GET requests only\n");
            }
            let path = req.uri().path().to_string();
            match path.as_str() {
                "/ws" if socket::wants_upgrade(&req) => {
                    let response = match socket::switching(&req, None) {
                        Ok(r) => r,
                        Err(line) => return web::text(400, line),
                    };
                    let upgrade = hyper::upgrade::on(&mut req);
                    conn.upgraded
                        .store(true, std::sync::atomic::Ordering::SeqCst);
                    let hub = self.hub.clone();
                    tokio::spawn(async move {
                        if let Ok(upgraded) = upgrade.await {
                            let ws = socket::server_socket(upgraded, PAGE_MESSAGE_BYTES).await;
                            stream_page(ws, &hub, conn).await;
                        }
                    });
                    response
                }
                "/ws" => web::text(400, "/ws is a WebSocket\n"),
                "/" | "/index.html" => {
                    let mut r = file("text/html; charset=utf-8", INDEX_HTML);
                    // Opened with its token: the page's other requests
                    // carry it as a cookie.
                    if let (Some(c), true) = (&self.cookie, req.uri().query().is_some())
                        && let Ok(v) = HeaderValue::from_str(&format!(
                            "{c}; Path=/; HttpOnly; SameSite=Strict"
                        ))
                    {
                        r.headers_mut().insert(SET_COOKIE, v);
                    }
                    r
                }
                "/app.js" => file("text/javascript; charset=utf-8", APP_JS),
                "/style.css" => file("text/css; charset=utf-8", STYLE_CSS),
                "/api/state" => {
                    let body = lock(&self.hub).snapshot.hello();
                    file("application/json", body)
                }
                "/graph.svg" if req.uri().query().is_some_and(|q| q.contains("fold=")) => {
                    let query = req.uri().query().unwrap_or_default().to_string();
                    folded_graph(&self.hub, &self.folding, &query).await
                }
                "/graph.svg" => {
                    let svg = lock(&self.hub)
                        .snapshot
                        .info
                        .as_ref()
                        .map(|i| i.graph_svg.clone())
                        .unwrap_or_default();
                    file("image/svg+xml", svg)
                }
                "/favicon.ico" => {
                    let mut r = web::text(204, "");
                    *r.body_mut() = Body::default();
                    r
                }
                _ => web::text(404, "not found\n"),
            }
        })
    }
}

/// Streams the hub's messages to a page, hello first, until the page
/// goes away, falls silent, cannot be written to, or the run ends.
async fn stream_page(mut ws: socket::Socket, hub: &Mutex<Hub>, conn: Conn) {
    let (tx, mut rx) = tokio::sync::mpsc::channel::<Utf8Bytes>(PAGE_QUEUE);
    {
        let mut h = lock(hub);
        if tx.try_send(Utf8Bytes::from(h.snapshot.hello())).is_err() {
            return;
        }
        h.pages.push(tx);
    }
    let mut stop = conn.stop.clone();
    let mut pings = socket::pings();
    let mut alive = socket::Liveness::new();
    loop {
        tokio::select! {
            m = rx.recv() => match m {
                Some(m) => if !socket::send(&mut ws, Message::Text(m)).await { return },
                // The hub let this page go (it fell behind) or stopped.
                None => break,
            },
            f = ws.next() => match f {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => alive.heard(),
            },
            _ = pings.tick() => {
                if alive.gone() || !socket::send(&mut ws, socket::ping()).await {
                    return;
                }
            },
            _ = stop.changed() => break,
        }
    }
    let _ = tokio::time::timeout(std::time::Duration::from_secs(1), ws.close(None)).await;
}
