//! The rehearsal view: what the figure is doing and why, live in a browser
//! (`skyshow run SHOW --view [ADDR]`; docs/VIEW.md).
//!
//! The loop's end, [`View`], turns what the console and the recording get
//! each tick (the show's view of the world, the transitions, the lines it
//! says, the reloads, and why each waiting transition has not fired) into
//! small JSON messages and hands them to the view's thread without ever
//! waiting: a full queue drops the message and counts it. That thread
//! (`server.rs`) keeps what a page that joins late needs (the show's graph
//! and figure, the last tick, the history, the log, the reload status) and
//! serves the page, whose every asset is inside the binary (`page/`), and
//! a WebSocket that streams the messages, through `web/` (hyper; the Host,
//! Origin and token rules and the limits). A page that stops reading is
//! let go; nothing a browser does reaches the loop.
//!
//! The messages (`type` says which): `hello` (the show: its graph as SVG,
//! its edges, its figure's joints and limits, the catching plane and its
//! feasible region; plus the snapshot), `tick`, `transition`, `log`,
//! `reload`. Their fields are the structs below.
//!
//! The graph's layout (`show::layout`: Graphviz's dot, which may take up
//! to its time limit, or the built-in layout) never runs on the loop's
//! thread: a reload hands the new show's [`ShowInfo`] over unlaid, and the
//! view's layout thread (`relayout.rs`) lays it out and gives it to the
//! hub, which then sends the pages a fresh `hello`. A page that folds a
//! group asks for `/graph.svg?fold=GROUP,...`, laid out on the server's
//! blocking threads, one at a time.

mod relayout;
mod server;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam::channel::{Sender, TrySendError, bounded};
use serde::Serialize;

use crate::figure::{Figure, IkKind, Pose};
use crate::runtime::TickInput;
use crate::show::Show;
use crate::show::layout::Graph;
use crate::show::runtime::{Explained, LastTransition, ShowView, reason_text};

/// The address the view listens on unless told otherwise (loopback: the
/// view is for the rehearsal hall's own machine unless an address is
/// given).
pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";

/// Messages the loop may be ahead of the view's thread by.
const QUEUE: usize = 512;

/// Why the view could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error(
        "--view {addr}: expected HOST:PORT with an address of this machine (for example 127.0.0.1:8080, or 0.0.0.0:8080 to serve the hall's network; port 0 picks a free one)"
    )]
    Address { addr: String },
    #[error("the view cannot listen on {addr}: {error}")]
    Bind { addr: String, error: std::io::Error },
    #[error("the view cannot start its thread: {0}")]
    Thread(std::io::Error),
}

/// What the page draws that does not change from tick to tick: the show
/// (its graph) and its figure.
#[derive(Debug, Clone, Serialize)]
pub struct ShowInfo {
    pub show: String,
    pub path: String,
    /// Counts the accepted reloads (0: as loaded at the start).
    pub version: u64,
    pub loaded_at_s: f64,
    pub initial: String,
    pub states: Vec<StateInfo>,
    /// The show's groups, which the page may fold.
    pub groups: Vec<String>,
    /// The graph as `skyshow graph --format svg` draws it (empty until it
    /// is laid out).
    pub graph_svg: String,
    /// `dot` or `built-in`: which layout drew it.
    pub graph_engine: String,
    /// Why the built-in layout drew it, if it did.
    pub graph_note: Option<String>,
    pub edges: Vec<EdgeInfo>,
    /// What the drawing shows, for the layouts with groups folded.
    #[serde(skip)]
    pub graph: Arc<Graph>,
    pub joints: Vec<JointInfo>,
    pub plane_z_m: f64,
    pub region: Option<RegionInfo>,
    pub colors: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct StateInfo {
    pub name: String,
    pub tags: Vec<String>,
}

/// An edge of the drawing: a transition to one of its targets.
#[derive(Debug, Clone, Serialize)]
pub struct EdgeInfo {
    pub id: usize,
    pub from: String,
    pub to: String,
    pub at: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct JointInfo {
    pub name: String,
    pub min_rad: f64,
    pub max_rad: f64,
}

/// The catching plane's feasible region (the IK's calibration): cell
/// centres from (x0, y0) in steps of `cell_m`, rows along y, `1` inside.
#[derive(Debug, Clone, Serialize)]
pub struct RegionInfo {
    pub x0_m: f64,
    pub y0_m: f64,
    pub cell_m: f64,
    pub rows: Vec<String>,
}

impl ShowInfo {
    /// The page's picture of `show`, version `version` loaded at
    /// `loaded_at_s`, its graph laid out (by dot, which may take up to
    /// its time limit: not for the loop's thread).
    pub fn of(show: &Show, version: u64, loaded_at_s: f64) -> ShowInfo {
        let mut info = ShowInfo::unlaid(show, version, loaded_at_s);
        info.lay_out();
        info
    }

    /// Lays the graph out (dot, or the built-in layout with a note).
    pub fn lay_out(&mut self) {
        let layout = self.graph.layout();
        self.graph_svg = layout.to_svg();
        self.graph_engine = layout.engine.name().to_string();
        self.graph_note = layout.note.clone();
        self.edges = layout
            .edges
            .iter()
            .map(|e| EdgeInfo {
                id: e.id,
                from: e.from.clone(),
                to: e.to.clone(),
                at: e.at.clone(),
            })
            .collect();
    }

    /// Whether [`ShowInfo::lay_out`] has run.
    pub fn laid_out(&self) -> bool {
        !self.graph_engine.is_empty()
    }

    /// The page's picture of `show` without its graph's layout: quick
    /// enough for the loop's thread ([`ShowInfo::lay_out`] on another).
    pub fn unlaid(show: &Show, version: u64, loaded_at_s: f64) -> ShowInfo {
        let figure: &Figure = &show.figure;
        let map = match show.ik {
            IkKind::Linear => "linear_feasible_map",
            IkKind::Local => "local_feasible_map",
        };
        let region = show
            .calibration
            .evaluation
            .as_ref()
            .and_then(|e| crate::ik::map::Region::from_json(&e[map]))
            .map(|r| RegionInfo {
                x0_m: r.x0_m,
                y0_m: r.y0_m,
                cell_m: r.cell_m,
                rows: r
                    .rows
                    .iter()
                    .map(|row| row.iter().map(|&c| if c { '1' } else { '0' }).collect())
                    .collect(),
            });
        ShowInfo {
            show: show.name.clone(),
            path: show.path.display().to_string(),
            version,
            loaded_at_s,
            initial: show.initial.clone(),
            states: show
                .states
                .values()
                .map(|s| StateInfo {
                    name: s.name.clone(),
                    tags: s.tags.clone(),
                })
                .collect(),
            groups: show.groups.keys().cloned().collect(),
            graph_svg: String::new(),
            graph_engine: String::new(),
            graph_note: None,
            edges: Vec::new(),
            graph: Arc::new(Graph::of(show)),
            joints: figure
                .joints
                .iter()
                .map(|j| JointInfo {
                    name: j.name.clone(),
                    min_rad: j.min_rad,
                    max_rad: j.max_rad,
                })
                .collect(),
            plane_z_m: show.calibration.plane_z_m,
            region,
            colors: show.colors.clone(),
        }
    }
}

/// A tick, as the page gets it.
#[derive(Debug, Clone, Serialize)]
pub struct TickMsg {
    pub tick: u64,
    pub t_s: f64,
    pub late_ms: f64,
    /// Ticks the loop has missed so far (deadlines skipped after a tick
    /// ran late), as this end saw them.
    pub missed_ticks: u64,
    pub state: String,
    pub ball_m: Option<[f64; 3]>,
    pub catch: Option<CatchMsg>,
    pub hand_target_m: Option<[f64; 3]>,
    /// The palm where the safe setpoints put it (worked out on the view's
    /// thread, not the loop's).
    pub hand_m: Option<[f64; 3]>,
    pub guest_m: Option<[f64; 3]>,
    pub desired_rad: Vec<f64>,
    pub safe_rad: Vec<f64>,
    /// Why each of the current state's transitions has not fired.
    pub waiting: Option<Explained>,
    /// The show's vars and their values, by name.
    pub vars: Vec<(String, String)>,
    /// Messages the view's queue dropped so far.
    pub dropped: u64,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct CatchMsg {
    pub x_m: f64,
    pub y_m: f64,
    pub t_catch_s: f64,
    /// Seconds from this tick to the predicted crossing.
    pub in_s: f64,
    pub frozen: bool,
}

/// A transition, as the page gets it.
#[derive(Debug, Clone, Serialize)]
pub struct TransitionMsg {
    pub t_s: f64,
    pub from: String,
    pub to: String,
    /// The trigger, its guard and the cues, as the console says it.
    pub reason: String,
    pub at: Option<String>,
    /// The tags of the state it went to.
    pub to_tags: Vec<String>,
    /// Wall time when the loop made it (milliseconds since 1970), so a
    /// page can measure how late it shows it.
    pub wall_unix_ms: f64,
}

/// A line the show or the console said.
#[derive(Debug, Clone, Serialize)]
pub struct LogMsg {
    pub t_s: f64,
    pub text: String,
}

/// The reload status: which version runs, and whether the files on disk
/// load.
#[derive(Debug, Clone, Serialize)]
pub struct ReloadMsg {
    pub t_s: f64,
    pub accepted: bool,
    pub version: u64,
    pub running_since_s: f64,
    /// Set while the files on disk do not load: since when, and what is
    /// wrong, each problem with its file's lines around it.
    pub disk: Option<DiskProblem>,
}

#[derive(Debug, Clone, Serialize)]
pub struct DiskProblem {
    pub broken_since_s: f64,
    pub text: String,
    pub diagnostics: Vec<Diagnostic>,
}

/// One `file:line:col: error: message` of a refused reload, with its
/// file's lines around the place.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Diagnostic {
    pub file: String,
    pub line: usize,
    pub col: usize,
    pub severity: String,
    pub message: String,
    /// (line number, text) around `line`.
    pub excerpt: Vec<(usize, String)>,
}

/// What goes from the loop to the view's thread.
#[derive(Debug)]
enum Update {
    Tick(Box<TickMsg>),
    Transition(TransitionMsg),
    Log(LogMsg),
    /// A reload's status.
    Reload(ReloadMsg),
    /// A show's picture, laid out.
    Info(Box<ShowInfo>),
    Stop,
}

/// The loop's end of the view.
pub struct View {
    tx: Sender<Update>,
    dropped: Arc<AtomicU64>,
    local: std::net::SocketAddr,
    thread: Option<JoinHandle<()>>,
    server: Option<crate::web::Server>,
    /// The layout thread's in-tray.
    relayout: Option<relayout::Relayout>,
    last_tick: Option<u64>,
    missed_ticks: u64,
}

impl View {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free one) and starts
    /// the view's thread with the show's picture. Pages of the origins in
    /// `allow_origins` may read it too (`--allow-origin`; the rules are
    /// `web::access`'s).
    pub fn start(
        addr: &str,
        info: ShowInfo,
        figure: Arc<Figure>,
        allow_origins: &[String],
    ) -> Result<View, ViewError> {
        use std::net::ToSocketAddrs;
        // `:8080` is loopback's port 8080.
        let full = if addr.starts_with(':') {
            format!("127.0.0.1{addr}")
        } else {
            addr.to_string()
        };
        let bad = || ViewError::Address {
            addr: addr.to_string(),
        };
        let candidates: Vec<_> = full.to_socket_addrs().map_err(|_| bad())?.collect();
        if candidates.is_empty() {
            return Err(bad());
        }
        let listener =
            std::net::TcpListener::bind(&candidates[..]).map_err(|error| ViewError::Bind {
                addr: addr.to_string(),
                error,
            })?;
        let local = listener.local_addr().map_err(|error| ViewError::Bind {
            addr: addr.to_string(),
            error,
        })?;
        let access = crate::web::Access::for_listener(local, allow_origins, &[])
            .map_err(ViewError::Thread)?;
        let cookie = access
            .token()
            .map(|t| format!("{}={t}", access.cookie_name()));
        let (tx, rx) = bounded(QUEUE);
        let relayout = relayout::Relayout::start(tx.clone()).map_err(ViewError::Thread)?;
        let (hub, thread) = server::start_hub(rx, info, figure).map_err(ViewError::Thread)?;
        let runtime = crate::web::runtime("skyshow-view-net").map_err(ViewError::Thread)?;
        let handler = Arc::new(server::ViewHandler {
            hub,
            cookie,
            folding: Arc::new(tokio::sync::Semaphore::new(1)),
        });
        let server = crate::web::Server::start(runtime, listener, access, handler)
            .map_err(ViewError::Thread)?;
        Ok(View {
            tx,
            dropped: Arc::new(AtomicU64::new(0)),
            local,
            thread: Some(thread),
            server: Some(server),
            relayout: Some(relayout),
            last_tick: None,
            missed_ticks: 0,
        })
    }

    /// The port the view listens on.
    pub fn port(&self) -> u16 {
        self.local.port()
    }

    /// The token the view asks for (when it listens beyond loopback).
    pub fn token(&self) -> Option<&str> {
        self.server.as_ref().and_then(|s| s.access().token())
    }

    /// The page's address for a browser on this machine (an address that
    /// listens on every interface is reached through loopback), with its
    /// token if it has one.
    pub fn url(&self) -> String {
        let ip = self.local.ip();
        let host = match ip {
            std::net::IpAddr::V4(v4) if v4.is_unspecified() => "127.0.0.1".to_string(),
            std::net::IpAddr::V6(v6) if v6.is_unspecified() => "[::1]".to_string(),
            std::net::IpAddr::V6(_) => format!("[{ip}]"),
            std::net::IpAddr::V4(_) => ip.to_string(),
        };
        self.url_at(&host)
    }

    /// The page's addresses for other machines: one per address of this
    /// machine's interfaces beyond loopback, when the view listens on all
    /// of them (empty otherwise).
    pub fn network_urls(&self) -> Vec<String> {
        if !self.local.ip().is_unspecified() {
            return Vec::new();
        }
        let v6 = self.local.is_ipv6();
        crate::web::access::interface_addresses()
            .into_iter()
            .filter(|a| !a.is_loopback() && (v6 || a.is_ipv4()))
            .map(|a| match a {
                std::net::IpAddr::V4(v4) => self.url_at(&v4.to_string()),
                std::net::IpAddr::V6(v6) => self.url_at(&format!("[{v6}]")),
            })
            .collect()
    }

    fn url_at(&self, host: &str) -> String {
        match self.token() {
            Some(t) => format!("http://{host}:{}/?token={t}", self.port()),
            None => format!("http://{host}:{}/", self.port()),
        }
    }

    fn send(&self, u: Update) {
        if let Err(TrySendError::Full(_)) = self.tx.try_send(u) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// This tick: what the show saw and aimed for, what it asked for, what
    /// the envelope let through last tick, and why its transitions wait.
    pub fn tick(
        &mut self,
        input: &TickInput,
        view: &ShowView,
        desired: &Pose,
        explained: Option<Explained>,
        vars: Vec<(String, String)>,
    ) {
        if let Some(k) = self.last_tick {
            self.missed_ticks += input.tick.saturating_sub(k + 1);
        }
        self.last_tick = Some(input.tick);
        let now_s = input.t_ns as f64 * 1e-9;
        let safe = input.commanded.pose();
        let msg = TickMsg {
            tick: input.tick,
            t_s: now_s,
            late_ms: input.late_ns as f64 * 1e-6,
            missed_ticks: self.missed_ticks,
            state: view.state.clone(),
            ball_m: view.ball_m.map(Into::into),
            catch: view.catch.map(|c| CatchMsg {
                x_m: c.x_m,
                y_m: c.y_m,
                t_catch_s: c.t_catch_s,
                in_s: c.t_catch_s - now_s,
                frozen: c.frozen,
            }),
            hand_target_m: view.hand_target_m.map(Into::into),
            hand_m: None,
            guest_m: view.guest_m.map(Into::into),
            desired_rad: desired.rad.clone(),
            safe_rad: safe.rad.clone(),
            waiting: explained,
            vars,
            dropped: self.dropped.load(Ordering::Relaxed),
        };
        self.send(Update::Tick(Box::new(msg)));
    }

    /// A transition the show made.
    pub fn transition(&self, t: &LastTransition) {
        let wall_unix_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1e3);
        self.send(Update::Transition(TransitionMsg {
            t_s: t.t_s,
            from: t.from.clone(),
            to: t.to.clone(),
            reason: reason_text(t),
            at: t.at.clone(),
            to_tags: t.to_tags.clone(),
            wall_unix_ms,
        }));
    }

    /// A line the show or the console said.
    pub fn log(&self, t_s: f64, text: &str) {
        self.send(Update::Log(LogMsg {
            t_s,
            text: text.to_string(),
        }));
    }

    /// A reload: accepted (with the new show's picture, laid out here if
    /// it is not yet, on the view's layout thread) or refused, and the
    /// status after it. The diagnostics' excerpts are read on the view's
    /// thread, not here.
    pub fn reload(&self, status: ReloadMsg, info: Option<ShowInfo>) {
        self.send(Update::Reload(status));
        match info {
            Some(info) if info.laid_out() => self.send(Update::Info(Box::new(info))),
            Some(info) => {
                if let Some(r) = &self.relayout {
                    r.lay_out(info);
                }
            }
            None => {}
        }
    }

    /// Stops the view (waits at most `wait` for its thread).
    pub fn finish(mut self, wait: Duration) {
        self.stop(wait);
    }

    fn stop(&mut self, wait: Duration) {
        // The layout thread ends after the layout it may be running.
        self.relayout = None;
        let _ = self.tx.send_timeout(Update::Stop, wait);
        if let Some(t) = self.thread.take() {
            let start = std::time::Instant::now();
            while !t.is_finished() && start.elapsed() < wait {
                std::thread::sleep(Duration::from_millis(5));
            }
            if t.is_finished() {
                let _ = t.join();
            }
        }
        if let Some(mut s) = self.server.take() {
            s.stop(wait);
        }
    }
}

impl Drop for View {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(1));
    }
}

/// The `file:line:col: error: message` lines of a refused reload's text,
/// each with up to `context` lines of its file either side (files read
/// with the engine's size cap; a file that cannot be read has no excerpt).
pub fn diagnostics(text: &str, context: usize) -> Vec<Diagnostic> {
    let mut out: Vec<Diagnostic> = Vec::new();
    for line in text.lines() {
        let Some(d) = parse_located(line) else {
            continue;
        };
        if out.len() >= 20 || out.contains(&d) {
            continue;
        }
        out.push(d);
    }
    for d in &mut out {
        let Ok(src) = crate::diag::read_text(Path::new(&d.file), crate::diag::caps::YAML_BYTES)
        else {
            continue;
        };
        let first = d.line.saturating_sub(context).max(1);
        d.excerpt = src
            .lines()
            .enumerate()
            .skip(first - 1)
            .take(d.line + context + 1 - first)
            .map(|(i, l)| (i + 1, l.chars().take(200).collect()))
            .collect();
    }
    out
}

/// `file:line:col: severity: message`, if `line` is one.
fn parse_located(line: &str) -> Option<Diagnostic> {
    let line = line.trim_start();
    for severity in ["error", "warning"] {
        let marker = format!(": {severity}: ");
        let Some(i) = line.find(&marker) else {
            continue;
        };
        let place = &line[..i];
        let mut parts = place.rsplitn(3, ':');
        let col = parts.next()?.parse().ok()?;
        let row = parts.next()?.parse().ok()?;
        let file = parts.next()?.to_string();
        return Some(Diagnostic {
            file,
            line: row,
            col,
            severity: severity.to_string(),
            message: line[i + marker.len()..].to_string(),
            excerpt: Vec::new(),
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_located_line_is_read_back() {
        let d = parse_located("shows/catch.yaml:12:5: error: unknown state `x`").unwrap();
        assert_eq!(
            (d.file.as_str(), d.line, d.col),
            ("shows/catch.yaml", 12, 5)
        );
        assert_eq!(d.message, "unknown state `x`");
        assert!(parse_located("reload refused, the last good version keeps running:").is_none());
        assert!(parse_located("a:b:c: error: x").is_none());
    }
}
