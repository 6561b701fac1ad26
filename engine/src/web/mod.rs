//! What skyshow's two web servers (the rehearsal view, `view/`, and the
//! Foxglove stream's front, `record/live.rs`) share: HTTP/1.1 served by
//! hyper on a tokio runtime of its own, the access rules (`access.rs`),
//! WebSocket upgrades and their liveness (`socket.rs`), and the limits that
//! keep a slow, greedy or silent client from holding the server:
//!
//! - at most [`MAX_CONNECTIONS`] connections at once, [`MAX_PER_ADDRESS`]
//!   from one address; past that a connection is answered 503 at once;
//! - a request's line and headers: [`REQUEST_BYTES`] and
//!   [`REQUEST_LIMIT`] for the whole of them (408 after that), and
//!   [`REQUEST_LIMIT`] idle between two requests on a kept-alive
//!   connection;
//! - a connection that moves no byte either way for [`STALL_LIMIT`]
//!   (a client that stopped reading its answer) is closed;
//! - a WebSocket must answer the pings sent every [`PING_EVERY`] (browsers
//!   and client libraries do so by themselves) or is let go after
//!   [`SILENCE_LIMIT`]; a message that cannot be written within
//!   [`WRITE_LIMIT`] lets it go too.
//!
//! Nothing here is on the loop's thread: the loop hands its messages over
//! with a bounded `try_send` and never waits for a connection.

pub mod access;
pub(crate) mod socket;

use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use http_body_util::Full;
use hyper::body::{Bytes, Incoming};
use hyper::{Request, Response};
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio::sync::watch;

pub use access::{Access, Refusal};

/// Connections served at once.
pub const MAX_CONNECTIONS: usize = 16;
/// Connections served at once to one client address.
pub const MAX_PER_ADDRESS: usize = 4;
/// A request's line and headers, at most.
pub const REQUEST_BYTES: usize = 16 << 10;
/// How long a request's line and headers may take to arrive.
pub const REQUEST_LIMIT: Duration = Duration::from_secs(3);
/// How long a connection may move no byte before it is closed.
pub const STALL_LIMIT: Duration = Duration::from_secs(4);
/// How long one WebSocket message may take to go out.
pub const WRITE_LIMIT: Duration = Duration::from_secs(3);
/// How long a refused or late client is given to take its one line.
const TELL_LIMIT: Duration = Duration::from_millis(500);
/// How often a WebSocket is pinged.
pub const PING_EVERY: Duration = Duration::from_secs(1);
/// How long a WebSocket may stay silent (no pong, no frame) before it is
/// let go.
pub const SILENCE_LIMIT: Duration = Duration::from_secs(4);

/// A response's body: all of it at once.
pub type Body = Full<Bytes>;

/// What a handler's answer is.
pub type Answer = Pin<Box<dyn Future<Output = Response<Body>> + Send>>;

/// A server's own part: what it answers to a request that passed the
/// access rules.
pub trait Handler: Send + Sync + 'static {
    fn answer(self: Arc<Self>, req: Request<Incoming>, conn: Conn) -> Answer;
}

/// What a handler gets with each request: the connection's slot (a
/// WebSocket's task keeps it while it streams) and the server's stop.
#[derive(Clone)]
pub struct Conn {
    pub slot: Arc<Slot>,
    pub stop: watch::Receiver<bool>,
    pub peer: SocketAddr,
    /// Set by a handler that answers 101: the connection lives on as a
    /// WebSocket.
    pub upgraded: Arc<AtomicBool>,
}

/// A plain-text answer: a status and one line.
pub fn text(status: u16, line: &str) -> Response<Body> {
    let mut r = Response::new(Full::new(Bytes::from(line.to_string())));
    *r.status_mut() = hyper::StatusCode::from_u16(status).unwrap_or(hyper::StatusCode::BAD_REQUEST);
    r.headers_mut().insert(
        hyper::header::CONTENT_TYPE,
        hyper::header::HeaderValue::from_static("text/plain; charset=utf-8"),
    );
    r.headers_mut().insert(
        hyper::header::CACHE_CONTROL,
        hyper::header::HeaderValue::from_static("no-store"),
    );
    r
}

/// A tokio runtime of one worker thread for a server.
pub fn runtime(name: &str) -> io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name(name)
        .enable_io()
        .enable_time()
        .build()
}

/// A running server: its runtime, its address, its stop.
pub struct Server {
    runtime: Option<tokio::runtime::Runtime>,
    stop: watch::Sender<bool>,
    local: SocketAddr,
    access: Arc<Access>,
}

impl Server {
    /// Serves `listener` on `runtime` with `access`'s rules, answering
    /// what passes them with `handler`.
    pub fn start(
        runtime: tokio::runtime::Runtime,
        listener: std::net::TcpListener,
        access: Access,
        handler: Arc<dyn Handler>,
    ) -> io::Result<Server> {
        let local = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let listener = {
            let _guard = runtime.enter();
            tokio::net::TcpListener::from_std(listener)?
        };
        let (stop, stopped) = watch::channel(false);
        let access = Arc::new(access);
        let shared = Arc::new(Shared {
            access: access.clone(),
            handler,
            slots: Arc::new(Slots::default()),
            stop: stopped,
        });
        runtime.spawn(accept(listener, shared));
        Ok(Server {
            runtime: Some(runtime),
            stop,
            local,
            access,
        })
    }

    /// The address it listens on.
    pub fn local(&self) -> SocketAddr {
        self.local
    }

    /// Its access rules (the token, the origins).
    pub fn access(&self) -> &Access {
        &self.access
    }

    /// A receiver that turns true when the server stops.
    pub fn stopping(&self) -> watch::Receiver<bool> {
        self.stop.subscribe()
    }

    /// Stops accepting, ends every connection, and waits at most `wait`
    /// for them.
    pub fn stop(&mut self, wait: Duration) {
        let _ = self.stop.send(true);
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_timeout(wait);
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop(Duration::from_millis(500));
    }
}

struct Shared {
    access: Arc<Access>,
    handler: Arc<dyn Handler>,
    slots: Arc<Slots>,
    stop: watch::Receiver<bool>,
}

/// The connections held, in all and by address.
#[derive(Default)]
pub struct Slots {
    by_address: Mutex<HashMap<IpAddr, usize>>,
}

/// One connection's place, given back when the last holder drops it.
pub struct Slot {
    slots: Arc<Slots>,
    ip: IpAddr,
}

impl Slots {
    fn take(self: &Arc<Self>, ip: IpAddr) -> Option<Slot> {
        let mut m = self.by_address.lock().unwrap_or_else(|e| e.into_inner());
        let total: usize = m.values().sum();
        let mine = m.get(&ip).copied().unwrap_or(0);
        if total >= MAX_CONNECTIONS || mine >= MAX_PER_ADDRESS {
            return None;
        }
        m.insert(ip, mine + 1);
        Some(Slot {
            slots: self.clone(),
            ip,
        })
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut m = self
            .slots
            .by_address
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(n) = m.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                m.remove(&self.ip);
            }
        }
    }
}

async fn accept(listener: tokio::net::TcpListener, shared: Arc<Shared>) {
    let mut stop = shared.stop.clone();
    loop {
        tokio::select! {
            r = listener.accept() => match r {
                Ok((stream, peer)) => {
                    let _ = stream.set_nodelay(true);
                    tokio::spawn(connection(stream, peer, shared.clone()));
                }
                // Out of descriptors, say: try again shortly.
                Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            },
            _ = stop.changed() => break,
        }
    }
}

/// Every slot (or this address's share) is taken: 503 at once, then
/// closed gently (what the client still sends is read, so it gets the
/// answer rather than a reset).
async fn busy(mut stream: TcpStream) {
    const BUSY: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: 56\r\nCache-Control: no-store\r\nConnection: close\r\n\r\nskyshow is serving as many clients as it can; try again\n";
    tell(&mut stream, BUSY).await;
    linger(stream).await;
}

/// Writes `bytes` within [`TELL_LIMIT`]: a client that does not take them
/// is not waited for.
async fn tell(stream: &mut TcpStream, bytes: &[u8]) {
    use tokio::io::AsyncWriteExt;
    let _ = tokio::time::timeout(TELL_LIMIT, stream.write_all(bytes)).await;
}

/// Closes the way that lets a client read what it was told: our side
/// first, then what it still sends read for a moment.
async fn linger(stream: TcpStream) {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut stream = stream;
    let _ = stream.shutdown().await;
    let mut sink = [0u8; 4096];
    let end = Instant::now() + Duration::from_millis(200);
    for _ in 0..16 {
        let left = end.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, stream.read(&mut sink)).await {
            Ok(Ok(n)) if n > 0 => {}
            _ => break,
        }
    }
}

/// One connection: hyper reads and answers its requests, under the
/// limits above.
async fn connection(stream: TcpStream, peer: SocketAddr, shared: Arc<Shared>) {
    let Some(slot) = shared.slots.take(peer.ip()) else {
        busy(stream).await;
        return;
    };
    let slot = Arc::new(slot);
    // A second descriptor of the socket, to answer 408 or close gently
    // once hyper has let go of its own.
    let Ok(std) = stream.into_std() else { return };
    let Ok(backup) = std.try_clone() else { return };
    let Ok(stream) = TcpStream::from_std(std) else {
        return;
    };
    let progress = Arc::new(AtomicU64::new(0));
    let started = Instant::now();
    let io = Watched {
        inner: stream,
        progress: progress.clone(),
        started,
    };
    let seen = Arc::new(AtomicBool::new(false));
    let conn = Conn {
        slot: slot.clone(),
        stop: shared.stop.clone(),
        peer,
        upgraded: Arc::new(AtomicBool::new(false)),
    };
    let upgraded = conn.upgraded.clone();
    let service = {
        let (shared, seen) = (shared.clone(), seen.clone());
        hyper::service::service_fn(move |req: Request<Incoming>| {
            seen.store(true, Ordering::SeqCst);
            let (shared, conn) = (shared.clone(), conn.clone());
            async move { Ok::<_, Infallible>(answer(&shared, req, conn).await) }
        })
    };
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        // The first request's limit is kept below (with a 408); this is
        // the idle limit between requests.
        .header_read_timeout(REQUEST_LIMIT + Duration::from_millis(500))
        .max_buf_size(REQUEST_BYTES)
        .max_headers(64);
    let served = builder
        .serve_connection(TokioIo::new(io), service)
        .with_upgrades();
    let mut stop = shared.stop.clone();
    let late = {
        tokio::pin!(served);
        tokio::select! {
            _ = &mut served => false,
            _ = first_request_late(&seen) => true,
            _ = stalled(&progress, started) => false,
            _ = stop.changed() => false,
        }
    };
    drop(slot);
    if upgraded.load(Ordering::SeqCst) {
        // The WebSocket's task has the socket now.
        drop(backup);
        return;
    }
    let Ok(mut backup) = TcpStream::from_std(backup) else {
        return;
    };
    if late {
        const LATE: &[u8] = b"HTTP/1.1 408 Request Timeout\r\nContent-Type: text/plain\r\nContent-Length: 26\r\nCache-Control: no-store\r\nConnection: close\r\n\r\nthe request took too long\n";
        tell(&mut backup, LATE).await;
    }
    linger(backup).await;
}

/// Resolves when the connection's first request has not come within
/// [`REQUEST_LIMIT`].
async fn first_request_late(seen: &AtomicBool) {
    tokio::time::sleep(REQUEST_LIMIT).await;
    if seen.load(Ordering::SeqCst) {
        std::future::pending::<()>().await;
    }
}

/// Resolves when no byte has moved for [`STALL_LIMIT`].
async fn stalled(progress: &AtomicU64, started: Instant) {
    loop {
        tokio::time::sleep(Duration::from_millis(500)).await;
        let last = Duration::from_millis(progress.load(Ordering::Relaxed));
        if started.elapsed().saturating_sub(last) > STALL_LIMIT {
            return;
        }
    }
}

/// The access rules, then the handler; refusals are a status and a line.
/// A refused or failed request's connection is closed after its answer.
async fn answer(shared: &Shared, req: Request<Incoming>, conn: Conn) -> Response<Body> {
    let mut r = match shared.access.check(req.uri(), req.headers()) {
        Err(r) => text(r.status(), r.line()),
        Ok(()) => shared.handler.clone().answer(req, conn).await,
    };
    if r.status().as_u16() >= 400 {
        r.headers_mut().insert(
            hyper::header::CONNECTION,
            hyper::header::HeaderValue::from_static("close"),
        );
    }
    r
}

/// A socket that notes when a byte last moved (ms since `started`).
struct Watched {
    inner: TcpStream,
    progress: Arc<AtomicU64>,
    started: Instant,
}

impl Watched {
    fn moved(&self) {
        self.progress
            .store(self.started.elapsed().as_millis() as u64, Ordering::Relaxed);
    }
}

impl AsyncRead for Watched {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if buf.filled().len() > before {
            self.moved();
        }
        r
    }
}

impl AsyncWrite for Watched {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.moved();
        }
        r
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.moved();
        }
        r
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }
}
