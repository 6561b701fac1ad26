//! The live Foxglove stream's front (`--foxglove ADDR`): the foxglove
//! crate's WebSocket server listens on a private loopback port, and this
//! server, on the address the user gave, checks each client by the rules
//! every skyshow server has (`web/`: Host, Origin, the token beyond
//! loopback, connections per address, silent clients let go) before it
//! relays the client's WebSocket to it, frame by frame both ways.
//!
//! The crate's server has no hook for a request's headers, hence the
//! front. The subprotocol (`foxglove.sdk.v1`, `foxglove.sdk.v1.1`) is the
//! one the crate's server picks from what the client offers. Besides the
//! address's own origins, Foxglove's desktop app is let in (it sends no
//! `Origin`, or `file://`); its web app only when `--allow-origin` names
//! `https://app.foxglove.dev`.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::time::Duration;

use futures_util::StreamExt;
use hyper::Request;
use hyper::body::Incoming;
use hyper::header::{HeaderValue, SEC_WEBSOCKET_PROTOCOL};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::protocol::WebSocketConfig;

use crate::web::{self, Answer, Conn, Handler, socket};

/// The origins the stream lets in besides its own and `--allow-origin`'s:
/// Foxglove's desktop app (a page loaded from a file).
pub const FOXGLOVE_DESKTOP_ORIGINS: &[&str] = &["file://"];
/// The largest message a client may send (subscriptions and the like).
const CLIENT_MESSAGE_BYTES: usize = 64 << 10;
/// The largest message the crate's server may send (a camera image).
const SERVER_MESSAGE_BYTES: usize = 64 << 20;
/// How long the private server may take to take a client.
const BACKEND_LIMIT: Duration = Duration::from_secs(3);

/// Why the stream could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("cannot listen: {0}")]
    Listen(std::io::Error),
    #[error("cannot start its server: {0}")]
    Foxglove(foxglove::FoxgloveError),
    #[error("cannot start its front: {0}")]
    Front(std::io::Error),
}

/// The running stream: the crate's server and the front.
pub struct Live {
    foxglove: Option<foxglove::WebSocketServerHandle>,
    front: web::Server,
    backend: SocketAddr,
}

impl Live {
    /// Serves `ctx`'s channels on `host:port` (the crate's server on a
    /// private loopback address behind it), to clients the rules let in,
    /// with `allow_origins` besides.
    pub fn start(
        ctx: &Arc<foxglove::Context>,
        name: String,
        host: &str,
        port: u16,
        allow_origins: &[String],
    ) -> Result<Live, LiveError> {
        let listener = std::net::TcpListener::bind((host, port)).map_err(LiveError::Listen)?;
        let local = listener.local_addr().map_err(LiveError::Listen)?;
        let access = web::Access::for_listener(local, allow_origins, FOXGLOVE_DESKTOP_ORIGINS)
            .map_err(LiveError::Front)?;
        let start = |ip: Ipv4Addr| {
            ctx.websocket_server()
                .name(name.clone())
                .bind(ip.to_string(), 0)
                .start_blocking()
                .map(|handle| (handle, ip))
        };
        // A random address of 127.0.0.0/8 where the system has them all
        // (Linux), else 127.0.0.1.
        let (foxglove, ip) = match private_address().map(start) {
            Some(Ok(started)) => started,
            _ => start(Ipv4Addr::LOCALHOST).map_err(LiveError::Foxglove)?,
        };
        let backend = SocketAddr::from((ip, foxglove.port()));
        let runtime = web::runtime("skyshow-foxglove-front").map_err(LiveError::Front)?;
        let front = web::Server::start(runtime, listener, access, Arc::new(Relay { backend }))
            .map_err(LiveError::Front)?;
        Ok(Live {
            foxglove: Some(foxglove),
            front,
            backend,
        })
    }

    /// Where the crate's server listens (a loopback address no client is
    /// told of).
    pub fn backend(&self) -> SocketAddr {
        self.backend
    }

    /// The port the front listens on.
    pub fn port(&self) -> u16 {
        self.front.local().port()
    }

    /// The token a client needs (beyond loopback).
    pub fn token(&self) -> Option<&str> {
        self.front.access().token()
    }

    /// The origins let in besides the address's own.
    pub fn origins(&self) -> Vec<&str> {
        self.front.access().foreign_origins()
    }

    /// Stops the front and the crate's server.
    pub fn stop(mut self) {
        self.front.stop(Duration::from_millis(500));
        if let Some(f) = self.foxglove.take() {
            drop(f.stop());
        }
    }
}

/// Relays each admitted WebSocket to the crate's server.
struct Relay {
    backend: SocketAddr,
}

impl Handler for Relay {
    fn answer(self: Arc<Self>, mut req: Request<Incoming>, conn: Conn) -> Answer {
        Box::pin(async move {
            if req.method() != hyper::Method::GET {
                return web::text(405, "skyshow's Foxglove stream answers GET requests only\n");
            }
            if !socket::wants_upgrade(&req) {
                return web::text(
                    400,
                    "this is skyshow's Foxglove stream: open it in Foxglove (Open connection, Foxglove WebSocket)\n",
                );
            }
            let offered = socket::offered_protocols(&req);
            // The crate's server, asked for what the client offers.
            let Ok(mut ask) = format!("ws://{}/", self.backend).into_client_request() else {
                return web::text(500, "the stream cannot reach its server\n");
            };
            if !offered.is_empty() {
                match HeaderValue::from_str(&offered.join(", ")) {
                    Ok(v) => {
                        ask.headers_mut().insert(SEC_WEBSOCKET_PROTOCOL, v);
                    }
                    Err(_) => return web::text(400, "a bad Sec-WebSocket-Protocol\n"),
                }
            }
            let config = WebSocketConfig::default()
                .max_message_size(Some(SERVER_MESSAGE_BYTES))
                .max_frame_size(Some(SERVER_MESSAGE_BYTES));
            let connected = tokio::time::timeout(
                BACKEND_LIMIT,
                tokio_tungstenite::connect_async_with_config(ask, Some(config), true),
            )
            .await;
            let (backend, answer) = match connected {
                Ok(Ok(pair)) => pair,
                Ok(Err(tokio_tungstenite::tungstenite::Error::Http(r))) => {
                    let text = r
                        .body()
                        .as_ref()
                        .map(|b| String::from_utf8_lossy(b).into_owned())
                        .unwrap_or_default();
                    return web::text(r.status().as_u16(), &format!("{}\n", text.trim()));
                }
                _ => return web::text(503, "the stream's server did not answer\n"),
            };
            let chosen = answer
                .headers()
                .get(SEC_WEBSOCKET_PROTOCOL)
                .and_then(|v| v.to_str().ok())
                .map(str::to_string);
            let response = match socket::switching(&req, chosen.as_deref()) {
                Ok(r) => r,
                Err(line) => return web::text(400, line),
            };
            let upgrade = hyper::upgrade::on(&mut req);
            conn.upgraded
                .store(true, std::sync::atomic::Ordering::SeqCst);
            tokio::spawn(async move {
                if let Ok(upgraded) = upgrade.await {
                    let client = socket::server_socket(upgraded, CLIENT_MESSAGE_BYTES).await;
                    relay(client, backend, conn).await;
                }
            });
            response
        })
    }
}

/// Frames both ways until either side closes, the client falls silent or
/// cannot be written to, or the stream stops.
async fn relay<B>(
    mut client: socket::Socket,
    mut backend: tokio_tungstenite::WebSocketStream<B>,
    conn: Conn,
) where
    B: tokio::io::AsyncRead + tokio::io::AsyncWrite + Unpin,
{
    let mut stop = conn.stop.clone();
    let mut pings = socket::pings();
    let mut alive = socket::Liveness::new();
    loop {
        tokio::select! {
            f = client.next() => match f {
                Some(Ok(m @ (Message::Text(_) | Message::Binary(_)))) => {
                    alive.heard();
                    if !socket::send(&mut backend, m).await { break }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => alive.heard(),
            },
            f = backend.next() => match f {
                Some(Ok(m @ (Message::Text(_) | Message::Binary(_)))) => {
                    if !socket::send(&mut client, m).await { return }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
            _ = pings.tick() => {
                if alive.gone() || !socket::send(&mut client, socket::ping()).await {
                    return;
                }
            },
            _ = stop.changed() => break,
        }
    }
    let _ = tokio::time::timeout(Duration::from_secs(1), client.close(None)).await;
    let _ = tokio::time::timeout(Duration::from_secs(1), backend.close(None)).await;
}

/// A random address of 127.0.0.0/8 other than 127.0.0.1, for the crate's
/// server: a web page that looks for it by trying loopback ports would
/// have some 10^12 address and port pairs to try rather than 28 000.
/// This hides the port; it does not check who connects (docs/SAFETY.md
/// §6b says what stays unchecked).
fn private_address() -> Option<Ipv4Addr> {
    let token = web::access::new_token().ok()?;
    let bytes = u32::from_str_radix(token.get(..8)?, 16).ok()?.to_be_bytes();
    // 127.1.0.1 to 127.254.255.254: never the usual 127.0.0.1, never a
    // network or broadcast look-alike.
    let a = bytes[0].clamp(1, 254);
    let c = bytes[2].clamp(1, 254);
    Some(Ipv4Addr::new(127, a, bytes[1], c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_private_address_is_loopback_and_not_the_usual_one() {
        for _ in 0..100 {
            let ip = private_address().expect("/dev/urandom");
            assert!(ip.is_loopback(), "{ip}");
            assert_ne!(ip, Ipv4Addr::LOCALHOST);
            let [_, a, _, c] = ip.octets();
            assert!((1..=254).contains(&a) && (1..=254).contains(&c), "{ip}");
        }
    }

    #[test]
    fn the_crates_server_listens_where_no_client_is_told() {
        let ctx = foxglove::Context::new();
        let live = Live::start(&ctx, "test".into(), "127.0.0.1", 0, &[]).expect("a stream");
        let backend = live.backend();
        assert!(backend.ip().is_loopback());
        assert_ne!(backend.port(), live.port());
        // Linux has all of 127.0.0.0/8.
        #[cfg(target_os = "linux")]
        assert_ne!(backend.ip(), std::net::IpAddr::V4(Ipv4Addr::LOCALHOST));
        assert_eq!(live.token(), None);
        assert_eq!(live.origins(), vec!["file://"]);
        live.stop();
    }
}
