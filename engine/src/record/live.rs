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

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use futures_util::StreamExt;
use hyper::body::Incoming;
use hyper::header::{HeaderValue, SEC_WEBSOCKET_PROTOCOL};
use hyper::Request;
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

/// The running stream: the crate's server and the front.
pub struct Live {
    foxglove: Option<foxglove::WebSocketServerHandle>,
    front: web::Server,
}

impl Live {
    /// Serves `ctx`'s channels on `host:port` (the crate's server on
    /// `127.0.0.1:0` behind it), to clients the rules let in, with
    /// `allow_origins` besides.
    pub fn start(
        ctx: &Arc<foxglove::Context>,
        name: String,
        host: &str,
        port: u16,
        allow_origins: &[String],
    ) -> Result<Live, String> {
        let listener = std::net::TcpListener::bind((host, port)).map_err(|e| e.to_string())?;
        let local = listener.local_addr().map_err(|e| e.to_string())?;
        let access = web::Access::for_listener(local, allow_origins, FOXGLOVE_DESKTOP_ORIGINS)
            .map_err(|e| e.to_string())?;
        let foxglove = ctx
            .websocket_server()
            .name(name)
            .bind("127.0.0.1", 0)
            .start_blocking()
            .map_err(|e| e.to_string())?;
        let backend = SocketAddr::from(([127, 0, 0, 1], foxglove.port()));
        let runtime = web::runtime("skyshow-foxglove-front").map_err(|e| e.to_string())?;
        let front = web::Server::start(runtime, listener, access, Arc::new(Relay { backend }))
            .map_err(|e| e.to_string())?;
        Ok(Live {
            foxglove: Some(foxglove),
            front,
        })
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
