//! The rehearsal view (issue 15): the page and its data over HTTP and
//! WebSocket, the page itself in headless Chromium, the drawing of the
//! graph (`graph --format svg`), and the runtime's account of why each
//! transition waits.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::{Sandbox, repo};

mod graph;

/// A `skyshow run --view` in the background.
struct Run {
    child: Child,
    port: u16,
    /// The token the console printed in the view's URL, if any.
    token: Option<String>,
}

impl Run {
    fn start(show: &Path, extra: &[&str]) -> Run {
        Run::start_at(show, "127.0.0.1:0", extra)
    }

    fn start_at(show: &Path, view: &str, extra: &[&str]) -> Run {
        let mut child = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("run")
            .arg(show)
            .args(["--view", view, "--no-record", "--status-s", "0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut seen = String::new();
        let (port, token) = loop {
            let mut line = String::new();
            assert!(
                out.read_line(&mut line).unwrap() > 0,
                "no view address in:\n{seen}"
            );
            seen += &line;
            if let Some(rest) = line.split("rehearsal view is at http://127.0.0.1:").nth(1) {
                let (port, after) = rest.trim().split_once('/').unwrap();
                let token = after.strip_prefix("?token=").map(str::to_string);
                break (port.parse().unwrap(), token);
            }
        };
        // Keep reading, so the console never blocks the run.
        std::thread::spawn(move || for _ in out.lines() {});
        Run { child, port, token }
    }

    /// `GET path` as a tool sends it (no Origin), with `headers` besides
    /// the Host; the status line and the body.
    fn get_with(&self, path: &str, headers: &str) -> (String, String) {
        let host = format!("127.0.0.1:{}", self.port);
        self.raw(&format!(
            "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n{headers}\r\n"
        ))
    }

    fn get(&self, path: &str) -> (String, String) {
        self.get_with(path, "")
    }

    /// Sends `request` as it is; the status line and the body.
    fn raw(&self, request: &str) -> (String, String) {
        raw_request(self.port, request)
    }
}

/// Sends `request` from 127.0.0.1; its status line and body.
fn raw_request(port: u16, request: &str) -> (String, String) {
    let (head, body) = raw_from(TcpStream::connect(("127.0.0.1", port)).unwrap(), request);
    (head.lines().next().unwrap_or("").to_string(), body)
}

/// Sends `request` on `s`; the whole head and the body.
fn raw_from(mut s: TcpStream, request: &str) -> (String, String) {
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut text = Vec::new();
    let _ = s.read_to_end(&mut text);
    let text = String::from_utf8_lossy(&text).into_owned();
    let (head, body) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    (head.to_string(), body.to_string())
}

/// A connection to 127.0.0.1:`port` from the loopback address `from`
/// (127.0.0.0/8 is all this machine's), so a test can be several clients.
pub fn connect_from(from: &str, port: u16) -> TcpStream {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()
        .unwrap();
    let s = rt
        .block_on(async {
            let s = tokio::net::TcpSocket::new_v4()?;
            s.bind(format!("{from}:0").parse().unwrap())?;
            s.connect(([127, 0, 0, 1], port).into()).await
        })
        .unwrap()
        .into_std()
        .unwrap();
    s.set_nonblocking(false).unwrap();
    s
}

/// A WebSocket upgrade request for `path` as a browser sends it, with
/// `host` and `origin`.
fn upgrade_request(path: &str, host: &str, origin: Option<&str>) -> String {
    let origin = origin
        .map(|o| format!("Origin: {o}\r\n"))
        .unwrap_or_default();
    format!(
        "GET {path} HTTP/1.1\r\nHost: {host}\r\n{origin}Connection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n"
    )
}

/// The view's WebSocket with `origin`, or the status it was refused with.
fn ws_with_origin(port: u16, path: &str, origin: &str) -> Result<Socket, u16> {
    use tungstenite::client::IntoClientRequest;
    let mut req = format!("ws://127.0.0.1:{port}{path}")
        .into_client_request()
        .unwrap();
    req.headers_mut().insert("origin", origin.parse().unwrap());
    match tungstenite::connect(req) {
        Ok((ws, _)) => Ok(ws),
        Err(tungstenite::Error::Http(r)) => Err(r.status().as_u16()),
        Err(e) => panic!("{e}"),
    }
}

/// A refusal: one line, nothing of the run in it.
fn assert_refusal(status: &str, body: &str, code: &str) {
    assert!(status.contains(code), "{status}: {body}");
    assert_eq!(body.trim_end().lines().count(), 1, "{body}");
    for secret in ["catch", "\"tick\"", "yaml"] {
        assert!(!body.contains(secret), "{body}");
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

/// The next JSON message, within `limit`.
fn next(ws: &mut Socket, limit: Duration) -> Option<serde_json::Value> {
    let start = Instant::now();
    while start.elapsed() < limit {
        match ws.read() {
            Ok(tungstenite::Message::Text(t)) => return serde_json::from_str(t.as_str()).ok(),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => panic!("the view's WebSocket failed: {e}"),
        }
    }
    None
}

/// Reads messages until one satisfies `want` (within `limit`).
fn until(
    ws: &mut Socket,
    limit: Duration,
    mut want: impl FnMut(&serde_json::Value) -> bool,
) -> Option<serde_json::Value> {
    let start = Instant::now();
    while start.elapsed() < limit {
        let m = next(ws, limit.saturating_sub(start.elapsed()))?;
        if want(&m) {
            return Some(m);
        }
    }
    None
}

#[test]
fn the_view_serves_its_page_and_streams_the_run_with_reasons_and_reloads() {
    let sandbox = Sandbox::new();
    let run = Run::start(&sandbox.show(), &["--max-s", "120"]);
    // The page's files, all from the binary.
    let (status, html) = run.get("/");
    assert!(status.contains("200"), "{status}");
    assert!(html.contains("<script src=\"/app.js\">"), "{html}");
    let (status, js) = run.get("/app.js");
    assert!(
        status.contains("200") && js.contains("new WebSocket"),
        "{status}"
    );
    assert!(run.get("/style.css").0.contains("200"));
    assert!(run.get("/nothing-here").0.contains("404"));
    let (answer, _) = run.raw("HELLO\r\n\r\n");
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");

    // The snapshot: the show's graph, edges and figure.
    let (status, body) = run.get("/api/state");
    assert!(status.contains("200"), "{status}");
    let state: serde_json::Value = serde_json::from_str(&body).unwrap();
    let info = &state["info"];
    assert_eq!(info["show"], "catch");
    let svg = info["graph_svg"].as_str().unwrap();
    let edges = info["edges"].as_array().unwrap();
    assert_eq!(svg.matches("class=\"edge\"").count(), edges.len());
    for s in info["states"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        assert!(svg.contains(&format!("id=\"state-{name}\"")), "{name}");
    }
    let joints = info["joints"].as_array().unwrap();
    assert_eq!(joints.len(), crate::util::sky().joints.len());
    assert!(
        info["region"]["rows"]
            .as_array()
            .is_some_and(|r| !r.is_empty())
    );

    // The stream: hello, then ticks that say why transitions wait, and
    // the transitions as they happen.
    let (mut ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{}/ws", run.port)).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
    }
    let hello = next(&mut ws, Duration::from_secs(10)).expect("a hello");
    assert_eq!(hello["type"], "hello");
    let show = skyshow::show::Show::load(&sandbox.show()).unwrap();
    let mut last_tick = None;
    let mut ticks = 0;
    let mut transition = None;
    let mut state_after = None;
    let start = Instant::now();
    while (ticks < 90 || state_after.is_none()) && start.elapsed() < Duration::from_secs(60) {
        let Some(m) = next(&mut ws, Duration::from_secs(5)) else {
            break;
        };
        match m["type"].as_str() {
            Some("tick") => {
                let k = m["tick"].as_u64().unwrap();
                assert!(
                    last_tick.is_none_or(|l| k > l),
                    "tick {k} after {last_tick:?}"
                );
                last_tick = Some(k);
                ticks += 1;
                let w = &m["waiting"];
                let st = &show.states[w["state"].as_str().unwrap()];
                let listed = w["transitions"].as_array().unwrap();
                assert_eq!(listed.len(), st.on.len(), "{w}");
                for (t, written) in listed.iter().zip(&st.on) {
                    assert_eq!(t["at"], written.at.as_str());
                    assert!(t["status"]["kind"].is_string(), "{t}");
                }
                // The show's vars and their values (issue 31).
                let vars = m["vars"].as_array().expect("the vars");
                assert_eq!(vars.len(), show.vars.len(), "{m}");
                assert_eq!(vars[0][0], "misses_in_row_count", "{m}");
                assert!(
                    vars[0][1]
                        .as_str()
                        .is_some_and(|v| v.parse::<u32>().is_ok()),
                    "{m}"
                );
                if transition.is_some() && state_after.is_none() {
                    state_after = Some(m["state"].clone());
                }
            }
            Some("transition") if transition.is_none() => {
                let at = m["at"].as_str().expect("a fired transition is located");
                assert!(
                    edges.iter().any(|e| e["at"] == at && e["to"] == m["to"]),
                    "{m} is not an edge of the drawing"
                );
                transition = Some(m);
            }
            _ => {}
        }
    }
    assert!(ticks >= 90, "{ticks} ticks streamed");
    let transition = transition.expect("the figure caught a throw");
    assert_eq!(
        state_after.as_ref(),
        Some(&transition["to"]),
        "the tick after {transition}"
    );

    // A broken save: the reload status names the file and line and shows
    // the line; fixing it clears it.
    let good = std::fs::read_to_string(sandbox.show()).unwrap();
    let broken = good.replacen(
        "- {event: ball_incoming, to: catch}",
        "- {event: ball_incoming, to: no_such_state}",
        1,
    );
    let line = broken
        .lines()
        .position(|l| l.contains("no_such_state"))
        .unwrap()
        + 1;
    std::fs::write(sandbox.show(), &broken).unwrap();
    let refused = until(&mut ws, Duration::from_secs(30), |m| m["type"] == "reload")
        .expect("a reload status");
    assert_eq!(refused["accepted"], false, "{refused}");
    let d = &refused["disk"]["diagnostics"][0];
    assert!(d["file"].as_str().unwrap().ends_with("catch.yaml"), "{d}");
    assert_eq!(d["line"], line, "{d}");
    let excerpt = d["excerpt"].as_array().unwrap();
    assert!(
        excerpt
            .iter()
            .any(|e| e[0] == line && e[1].as_str().unwrap().contains("no_such_state")),
        "{d}"
    );
    assert_eq!(refused["version"], 0);
    // Still in the snapshot for a page that opens now.
    let (_, body) = run.get("/api/state");
    let now: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(now["reload"]["disk"]["diagnostics"][0]["line"], line);
    std::fs::write(sandbox.show(), &good).unwrap();
    let fixed = until(&mut ws, Duration::from_secs(30), |m| m["type"] == "reload")
        .expect("a reload status");
    assert_eq!(fixed["accepted"], true, "{fixed}");
    assert!(fixed["disk"].is_null(), "{fixed}");
    assert_eq!(fixed["version"], 1);
    // The new graph follows in a hello once the view's layout thread has
    // laid it out.
    let hello = until(&mut ws, Duration::from_secs(30), |m| m["type"] == "hello")
        .expect("a hello with the reloaded show");
    assert_eq!(hello["info"]["version"], 1, "{hello}");
    let (_, body) = run.get("/api/state");
    let now: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(now["info"]["version"], 1);
    assert!(now["reload"]["disk"].is_null());
}

#[test]
fn the_page_in_chromium_shows_the_run_and_a_broken_save() {
    let sandbox = Sandbox::new();
    let out = Command::new("python3")
        .arg(repo().join("tests/python/view_browser.py"))
        .args(["--skyshow", env!("CARGO_BIN_EXE_skyshow"), "--show"])
        .arg(sandbox.show())
        .arg("--check")
        .output()
        .expect("python3 with websockets (.ci/test installs it)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(r["loaded"], true, "{r}");
    assert_eq!(r["state_matches"], true, "{r}");
    assert_eq!(r["broken_located"], true, "{r}");
    assert_eq!(r["cleared"], true, "{r}");
    assert_eq!(r["errors"], serde_json::json!([]), "{r}");
    assert_eq!(r["skyshow_panicked"], false, "{r}");
}

#[test]
fn graph_svg_draws_every_state_and_every_transition_target() {
    let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
        .args(["graph", "--format", "svg"])
        .arg(repo().join("shows/juggle.yaml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let svg = String::from_utf8(out.stdout).unwrap();
    let show = skyshow::show::Show::load(&repo().join("shows/juggle.yaml")).unwrap();
    assert_eq!(svg.matches("<g class=\"state").count(), show.states.len());
    let targets: usize = show
        .states
        .values()
        .flat_map(|s| &s.on)
        .map(|t| t.to.len())
        .sum();
    assert_eq!(svg.matches("class=\"edge\"").count(), targets);
    assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
    // Well-formed, as a browser or an editor reads it.
    let check = Command::new("python3")
        .args([
            "-c",
            "import sys, xml.etree.ElementTree as E; E.fromstring(sys.stdin.read())",
        ])
        .stdin(Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            c.stdin.take().unwrap().write_all(svg.as_bytes())?;
            c.wait()
        })
        .unwrap();
    assert!(check.success());
}

#[test]
fn the_runtime_says_why_each_transition_waits_with_what_its_guard_read() {
    use skyshow::show::runtime::{ShowRuntime, WhyNot};
    let s = Sandbox::new();
    // A timer and a guard first among `wait`'s own transitions (after
    // its group's `ball_incoming`).
    s.edit(
        "shows/catch.yaml",
        "    body_follows: true\n    on:\n",
        "    body_follows: true\n    on:\n      - {after_s: 2.5, guard: \"settle_s > 2.0 && !ball_seen()\", to: catch}\n",
    );
    let show = skyshow::show::Show::load(&s.show()).unwrap();
    let figure = show.figure.clone();
    let mut rt = ShowRuntime::new(show, 1);
    rt.explain = true;
    let env = skyshow::envelope::Envelope::new(figure.clone(), &figure.rest_pose());
    let commanded = env.current();
    let mut at = |t_s: f64| {
        let input = skyshow::runtime::TickInput {
            tick: (t_s * 30.0) as u64,
            t_ns: (t_s * 1e9) as u64,
            late_ns: 0,
            clock_start_ns: 0,
            new: &[],
            commanded: &commanded,
        };
        skyshow::runtime::Controller::tick(&mut rt, &input);
        rt.explained.clone().expect("explained")
    };
    let e = at(1.0);
    assert_eq!(e.state, "wait");
    assert_eq!(
        e.transitions[0].status,
        WhyNot::EventNotRaised {
            event: "ball_incoming".into()
        }
    );
    match &e.transitions[1].status {
        WhyNot::TimeLeft { left_s } => assert!((left_s - 1.5).abs() < 1e-9, "{left_s}"),
        other => panic!("{other:?}"),
    }
    let e = at(3.0);
    assert_eq!(
        e.transitions[1].status,
        WhyNot::GuardFalse {
            reads: vec![
                ("settle_s".into(), "0.25".into()),
                ("ball_seen()".into(), "false".into()),
            ]
        }
    );
    assert_eq!(
        e.transitions[1].guard.as_deref(),
        Some("settle_s > 2.0 && !ball_seen()")
    );
}

#[test]
fn the_view_does_not_change_the_run() {
    // The same seeded run, with and without the view (which evaluates a
    // false guard's reads again): the same transitions, the same throws.
    let run = |view: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_skyshow"));
        c.arg("run").arg(repo().join("shows/catch.yaml")).args([
            "--fast",
            "--throws",
            "4",
            "--no-record",
            "--status-s",
            "0",
        ]);
        if view {
            c.args(["--view", "127.0.0.1:0"]);
        }
        let out = c.output().unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with('['))
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let (plain, viewed) = (run(false), run(true));
    assert!(plain.iter().any(|l| l.contains("-> catch")), "{plain:?}");
    assert_eq!(plain, viewed);
}

#[test]
fn a_slow_a_greedy_or_a_wrong_client_is_answered_and_let_go() {
    let sandbox = Sandbox::new();
    let run = Run::start(&sandbox.show(), &["--max-s", "60"]);
    // A request sent a byte at a time, slower than the limit allows in
    // all: answered 408 within the limit (3 s), not after each pause.
    let mut slow = TcpStream::connect(("127.0.0.1", run.port)).unwrap();
    slow.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let start = Instant::now();
    let mut answer = Vec::new();
    for b in b"GET / HTTP/1.1\r\nX-Slow: ".iter().cycle() {
        if slow.write_all(&[*b]).is_err() {
            break;
        }
        let mut buf = [0u8; 256];
        match slow.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => answer.extend_from_slice(&buf[..n]),
            Err(_) => {}
        }
        if !answer.is_empty() || start.elapsed() > Duration::from_secs(20) {
            break;
        }
        std::thread::sleep(Duration::from_millis(400));
    }
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer:?}");
    // Too large a request, another method.
    let (status, _) = run.get(&format!("/{}", "x".repeat(20_000)));
    assert!(status.contains("431"), "{status}");
    let (text, _) = run.raw(&format!(
        "POST / HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nContent-Length: 0\r\n\r\n",
        run.port
    ));
    assert!(text.starts_with("HTTP/1.1 405"), "{text}");
    // A page that sends a large message is closed, and the view goes on.
    let (mut ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{}/ws", run.port)).unwrap();
    let _ = ws.send(tungstenite::Message::binary(vec![0u8; 1 << 20]));
    let closed = (0..50).any(|_| matches!(ws.read(), Err(_) | Ok(tungstenite::Message::Close(_))));
    assert!(closed, "the view kept a page that sent 1 MiB");
    assert!(run.get("/api/state").0.contains("200"));
}

#[test]
fn the_view_address_is_checked_and_said_whole() {
    let sandbox = Sandbox::new();
    // `:0` is loopback, any free port.
    let run = Run::start_at(&sandbox.show(), ":0", &["--max-s", "5"]);
    assert!(run.get("/").0.contains("200"));
    drop(run);
    for bad in ["garbage", "999.1.1.1:1", "127.0.0.1:99999"] {
        let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("run")
            .arg(sandbox.show())
            .args(["--fast", "--throws", "1", "--no-record", "--view", bad])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains(&format!("--view {bad}: expected HOST:PORT")),
            "{bad}: {err}"
        );
    }
}

#[test]
fn foreign_pages_and_rebound_names_are_refused_and_tools_are_served() {
    let sandbox = Sandbox::new();
    let run = Run::start(
        &sandbox.show(),
        &[
            "--max-s",
            "60",
            "--allow-origin",
            "http://tablet.example:9000",
        ],
    );
    let p = run.port;
    // A tool (no Origin) that names the server: served, by any of its
    // loopback names.
    for host in [
        format!("127.0.0.1:{p}"),
        format!("localhost:{p}"),
        format!("[::1]:{p}"),
    ] {
        let (status, body) = run.raw(&format!(
            "GET /api/state HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
        ));
        assert!(status.contains("200"), "{host}: {status}");
        assert!(body.contains("\"show\""), "{host}");
    }
    // The page's own origin, and one --allow-origin names.
    for origin in [
        format!("http://127.0.0.1:{p}"),
        "http://tablet.example:9000".into(),
    ] {
        let (status, _) = run.get_with("/api/state", &format!("Origin: {origin}\r\n"));
        assert!(status.contains("200"), "{origin}: {status}");
    }
    // A page of another site (or a sandboxed frame, `null`), or the view's
    // own address on another port: 403 and one line.
    for origin in [
        "http://evil.example".to_string(),
        "null".into(),
        format!("http://127.0.0.1:{}", p + 1),
        format!("https://127.0.0.1:{p}"),
    ] {
        let (status, body) = run.get_with("/api/state", &format!("Origin: {origin}\r\n"));
        assert_refusal(&status, &body, "403");
        let (status, body) = run.raw(&upgrade_request(
            "/ws",
            &format!("127.0.0.1:{p}"),
            Some(&origin),
        ));
        assert_refusal(&status, &body, "403");
    }
    // DNS rebinding: a foreign name that resolved to this machine, with
    // or without its page's origin: 421, for the snapshot, the page and
    // the stream.
    let rebound = format!("evil.example:{p}");
    for origin in [None, Some(format!("http://{rebound}"))] {
        for path in ["/api/state", "/"] {
            let origin_line = origin
                .as_ref()
                .map(|o| format!("Origin: {o}\r\n"))
                .unwrap_or_default();
            let (status, body) = run.raw(&format!(
                "GET {path} HTTP/1.1\r\nHost: {rebound}\r\n{origin_line}Connection: close\r\n\r\n"
            ));
            assert_refusal(&status, &body, "421");
        }
        let (status, body) = run.raw(&upgrade_request("/ws", &rebound, origin.as_deref()));
        assert_refusal(&status, &body, "421");
    }
    // No Host at all, or two.
    let (status, _) = run.raw("GET /api/state HTTP/1.1\r\nConnection: close\r\n\r\n");
    assert!(status.contains("400"), "{status}");
    let (status, _) = run.raw(&format!(
        "GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:{p}\r\nHost: evil.example\r\nConnection: close\r\n\r\n"
    ));
    assert!(status.contains("400"), "{status}");
    // The stream, through a real WebSocket client: the page's own origin
    // and a named one get the hello; a foreign one is refused.
    for origin in [
        format!("http://localhost:{p}"),
        "http://tablet.example:9000".into(),
    ] {
        let mut ws = ws_with_origin(p, "/ws", &origin).expect("the page's own origin");
        assert_eq!(
            next(&mut ws, Duration::from_secs(10)).unwrap()["type"],
            "hello"
        );
    }
    assert_eq!(
        ws_with_origin(p, "/ws", "http://evil.example").err(),
        Some(403)
    );
}

#[test]
fn idle_and_greedy_clients_never_lock_the_page_out_for_long() {
    let sandbox = Sandbox::new();
    let run = Run::start(&sandbox.show(), &["--max-s", "120"]);
    let p = run.port;
    let get_from = |from: &str| {
        let (head, body) = raw_from(
            connect_from(from, p),
            &format!("GET / HTTP/1.1\r\nHost: 127.0.0.1:{p}\r\nConnection: close\r\n\r\n"),
        );
        (head.lines().next().unwrap_or("").to_string(), body)
    };
    // Waits for the page from `from`, for at most `limit`; how long it took.
    let page_within = |from: &str, limit: Duration| {
        let start = Instant::now();
        loop {
            let (status, _) = get_from(from);
            if status.contains("200") {
                return start.elapsed();
            }
            assert!(status.contains("503"), "{status}");
            assert!(
                start.elapsed() < limit,
                "no page for {from} within {limit:?}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    };
    // 16 connections that never send a byte, 4 from each of 4 addresses:
    // every place is taken. A fifth address is told so at once (503), not
    // left waiting.
    let idle: Vec<TcpStream> = (1..=4)
        .flat_map(|a| (0..4).map(move |_| connect_from(&format!("127.0.0.{a}"), p)))
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let start = Instant::now();
    let (status, body) = get_from("127.0.0.5");
    assert_refusal(&status, &body, "503");
    assert!(start.elapsed() < Duration::from_secs(2));
    // They are let go at the request limit (3 s): the page comes within a
    // few seconds, while they are still open.
    let waited = page_within("127.0.0.5", Duration::from_secs(6));
    assert!(waited < Duration::from_secs(6), "{waited:?}");
    drop(idle);

    // A greedy address gets 4 places; its fifth connection is refused,
    // another address is served meanwhile.
    page_within("127.0.0.1", Duration::from_secs(6));
    let greedy: Vec<TcpStream> = (0..4).map(|_| connect_from("127.0.0.1", p)).collect();
    std::thread::sleep(Duration::from_millis(300));
    let (status, _) = get_from("127.0.0.1");
    assert!(status.contains("503"), "{status}");
    let (status, _) = get_from("127.0.0.2");
    assert!(status.contains("200"), "{status}");
    drop(greedy);

    // Pages that open the stream and never read (a laptop lid closed):
    // let go once silent for a few seconds; a new page gets in meanwhile.
    page_within("127.0.0.1", Duration::from_secs(6));
    let silent: Vec<Socket> = (0..4)
        .map(|_| {
            tungstenite::connect(format!("ws://127.0.0.1:{p}/ws"))
                .expect("a stream")
                .0
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let (status, _) = get_from("127.0.0.1");
    assert!(status.contains("503"), "{status}");
    let waited = page_within("127.0.0.1", Duration::from_secs(10));
    assert!(waited < Duration::from_secs(10), "{waited:?}");
    drop(silent);
    // A page that reads is kept: still streaming after the silent ones
    // were let go.
    let (mut ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{p}/ws")).unwrap();
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
    }
    // For twice the silence limit: it answers the pings (tungstenite does
    // as it reads), so it is never let go and its ticks keep coming.
    let start = Instant::now();
    let mut last_tick = None;
    while start.elapsed() < Duration::from_secs(8) {
        if next(&mut ws, Duration::from_secs(1)).is_some_and(|m| m["type"] == "tick") {
            last_tick = Some(start.elapsed());
        }
    }
    assert!(
        last_tick.is_some_and(|t| t > Duration::from_secs(6)),
        "the reading page's last tick came at {last_tick:?}"
    );
}

#[test]
fn a_view_beyond_loopback_asks_for_the_token_it_printed() {
    let sandbox = Sandbox::new();
    // Every interface: not loopback, so a token (reached here through
    // loopback, the only address a test may use).
    let run = Run::start_at(&sandbox.show(), "0.0.0.0:0", &["--max-s", "60"]);
    let token = run.token.clone().expect("the printed URL has a token");
    assert_eq!(token.len(), 32, "{token}");
    let p = run.port;
    // Without it, or with another: 401 and one line.
    for path in [
        "/",
        "/api/state",
        "/app.js",
        "/?token=0123456789abcdef0123456789abcdef",
    ] {
        let (status, body) = run.get(path);
        assert_refusal(&status, &body, "401");
    }
    let (status, body) = run.raw(&upgrade_request("/ws", &format!("127.0.0.1:{p}"), None));
    assert_refusal(&status, &body, "401");
    // The printed URL opens the page and sets the cookie the page's other
    // requests carry.
    let (head, body) = raw_from(
        TcpStream::connect(("127.0.0.1", p)).unwrap(),
        &format!(
            "GET /?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{p}\r\nConnection: close\r\n\r\n"
        ),
    );
    assert!(head.starts_with("HTTP/1.1 200"), "{head}");
    assert!(body.contains("<script src=\"/app.js\">"));
    let cookie = format!("skyshow_token_{p}={token}");
    assert!(
        head.contains(&cookie) && head.contains("HttpOnly"),
        "{head}"
    );
    let (status, _) = run.get_with("/app.js", &format!("Cookie: {cookie}\r\n"));
    assert!(status.contains("200"), "{status}");
    // A tool: the header.
    let (status, body) = run.get_with("/api/state", &format!("Authorization: Bearer {token}\r\n"));
    assert!(
        status.contains("200") && body.contains("\"show\""),
        "{status}"
    );
    // The stream, as the page opens it (the token in its URL).
    let (mut ws, _) = tungstenite::connect(format!("ws://127.0.0.1:{p}/ws?token={token}")).unwrap();
    assert_eq!(
        next(&mut ws, Duration::from_secs(10)).unwrap()["type"],
        "hello"
    );
    // The token never excuses a foreign page.
    let (status, body) = run.get_with(
        &format!("/api/state?token={token}"),
        "Origin: http://evil.example\r\n",
    );
    assert_refusal(&status, &body, "403");
}

#[test]
fn an_allowed_origin_must_be_an_origin() {
    let sandbox = Sandbox::new();
    for bad in [
        "evil.example",
        "http://evil.example/path",
        "http://user@evil.example",
        "http://",
        "://x",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_skyshow"))
            .arg("run")
            .arg(sandbox.show())
            .args([
                "--fast",
                "--throws",
                "1",
                "--no-record",
                "--view",
                "127.0.0.1:0",
            ])
            .args(["--allow-origin", bad])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("expected an origin"), "{bad}: {err}");
    }
}
