//! WebSocket upgrades on hyper (RFC 6455's handshake; the frames are
//! tokio-tungstenite's) and the liveness rule every skyshow WebSocket
//! follows: pinged every [`PING_EVERY`](super::PING_EVERY), let go after
//! [`SILENCE_LIMIT`](super::SILENCE_LIMIT) without a frame from the client,
//! and each message written within [`WRITE_LIMIT`](super::WRITE_LIMIT).

use std::time::Instant;

use futures_util::SinkExt;
use hyper::header::{
    CONNECTION, HeaderValue, SEC_WEBSOCKET_ACCEPT, SEC_WEBSOCKET_KEY, SEC_WEBSOCKET_PROTOCOL,
    SEC_WEBSOCKET_VERSION, UPGRADE,
};
use hyper::upgrade::Upgraded;
use hyper::{Request, Response};
use hyper_util::rt::TokioIo;
use tokio_tungstenite::WebSocketStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::{Role, WebSocketConfig};

use super::Body;

/// A server's side of an upgraded connection.
pub type Socket = WebSocketStream<TokioIo<Upgraded>>;

/// Whether `req` asks for a WebSocket.
pub fn wants_upgrade<B>(req: &Request<B>) -> bool {
    let has_token = |name, token: &str| {
        req.headers().get_all(name).iter().any(|v| {
            v.to_str()
                .unwrap_or("")
                .split(',')
                .any(|t| t.trim().eq_ignore_ascii_case(token))
        })
    };
    has_token(CONNECTION, "upgrade") && has_token(UPGRADE, "websocket")
}

/// The subprotocols a client offers, in its order.
pub fn offered_protocols<B>(req: &Request<B>) -> Vec<String> {
    req.headers()
        .get_all(SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .flat_map(|v| v.to_str().unwrap_or("").split(','))
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// The `101 Switching Protocols` answer to a WebSocket request (with the
/// subprotocol chosen, if any), or why there is none.
pub fn switching<B>(
    req: &Request<B>,
    protocol: Option<&str>,
) -> Result<Response<Body>, &'static str> {
    if req.method() != hyper::Method::GET {
        return Err("a WebSocket is opened with GET\n");
    }
    if req
        .headers()
        .get(SEC_WEBSOCKET_VERSION)
        .map(|v| v.as_bytes())
        != Some(b"13")
    {
        return Err("skyshow speaks WebSocket version 13\n");
    }
    let Some(key) = req.headers().get(SEC_WEBSOCKET_KEY) else {
        return Err("a WebSocket request needs its Sec-WebSocket-Key\n");
    };
    let accept = tokio_tungstenite::tungstenite::handshake::derive_accept_key(key.as_bytes());
    let mut r = Response::new(Body::default());
    *r.status_mut() = hyper::StatusCode::SWITCHING_PROTOCOLS;
    let h = r.headers_mut();
    h.insert(CONNECTION, HeaderValue::from_static("upgrade"));
    h.insert(UPGRADE, HeaderValue::from_static("websocket"));
    h.insert(
        SEC_WEBSOCKET_ACCEPT,
        HeaderValue::from_str(&accept).map_err(|_| "a bad key\n")?,
    );
    if let Some(p) = protocol {
        h.insert(
            SEC_WEBSOCKET_PROTOCOL,
            HeaderValue::from_str(p).map_err(|_| "a bad subprotocol\n")?,
        );
    }
    Ok(r)
}

/// The server's socket once hyper has upgraded the connection, reading
/// messages of at most `max_in` bytes from the client.
pub async fn server_socket(upgraded: Upgraded, max_in: usize) -> Socket {
    let config = WebSocketConfig::default()
        .read_buffer_size(4096)
        .max_message_size(Some(max_in))
        .max_frame_size(Some(max_in));
    WebSocketStream::from_raw_socket(TokioIo::new(upgraded), Role::Server, Some(config)).await
}

/// Sends `m` within the write limit; false if it could not.
pub async fn send<S>(ws: &mut S, m: Message) -> bool
where
    S: futures_util::Sink<Message> + Unpin,
{
    matches!(
        tokio::time::timeout(super::WRITE_LIMIT, ws.send(m)).await,
        Ok(Ok(()))
    )
}

/// When a client was last heard from.
pub struct Liveness {
    heard: Instant,
}

impl Liveness {
    pub fn new() -> Liveness {
        Liveness {
            heard: Instant::now(),
        }
    }

    /// A frame (a pong, a message) came.
    pub fn heard(&mut self) {
        self.heard = Instant::now();
    }

    /// Silent for longer than the limit.
    pub fn gone(&self) -> bool {
        self.heard.elapsed() > super::SILENCE_LIMIT
    }
}

/// The ping every [`PING_EVERY`](super::PING_EVERY).
pub fn pings() -> tokio::time::Interval {
    let mut i = tokio::time::interval(super::PING_EVERY);
    i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    i
}

/// A ping.
pub fn ping() -> Message {
    Message::Ping(Default::default())
}
