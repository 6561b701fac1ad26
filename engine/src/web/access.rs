//! Who may talk to skyshow's servers (the rehearsal view and the Foxglove
//! stream): the `Host` and `Origin` rules and the token (docs/SAFETY.md,
//! §6b).
//!
//! - `Host` (and an absolute request target's authority) must name this
//!   server exactly, port included, case aside: `localhost`, `127.0.0.1`,
//!   `[::1]` or the address it listens on; for a wildcard address
//!   (`0.0.0.0`, `[::]`) also the machine's host names and the addresses of
//!   its interfaces. Anything else (a DNS-rebound name) is refused 421.
//! - `Origin`, when a request has one, must be `http://` and one of those
//!   hosts, one of the origins the server adds (the Foxglove stream:
//!   `file://`, Foxglove's desktop app), or an origin `--allow-origin`
//!   names; anything else is refused 403. A request without `Origin` (a tool,
//!   Foxglove's desktop app, the Python clients) passes on its `Host`
//!   alone: browsers send `Origin` on every WebSocket upgrade and every
//!   cross-origin fetch.
//! - A server that listens on an address other than loopback asks for a
//!   token (128 random bits, hex, made at start and printed in the URL):
//!   `?token=` in the request target, an `Authorization: Bearer` header, or
//!   the cookie the view sets when its page is opened with the token. It is
//!   compared in constant time. On loopback there is none.
//!
//! A refusal is a status and one line of text, never anything the server
//! holds.

use std::net::{IpAddr, SocketAddr};

use hyper::header::{AUTHORIZATION, COOKIE, HOST, HeaderMap, ORIGIN};

/// Why a request is refused: its status and the line it is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// No `Host`, or more than one `Host` or `Origin`.
    Malformed,
    /// `Host` names another server (DNS rebinding, a mistyped address).
    ForeignHost,
    /// `Origin` is a page of another site.
    ForeignOrigin,
    /// No token, or the wrong one, where one is needed.
    Token,
}

impl Refusal {
    pub fn status(self) -> u16 {
        match self {
            Refusal::Malformed => 400,
            Refusal::ForeignHost => 421,
            Refusal::ForeignOrigin => 403,
            Refusal::Token => 401,
        }
    }

    pub fn line(self) -> &'static str {
        match self {
            Refusal::Malformed => "a request needs one Host header and at most one Origin\n",
            Refusal::ForeignHost => {
                "this is skyshow, and the Host header names another server (address it as 127.0.0.1:PORT, localhost:PORT or the address it listens on)\n"
            }
            Refusal::ForeignOrigin => {
                "skyshow does not serve pages of other sites (skyshow run --allow-origin ORIGIN adds one)\n"
            }
            Refusal::Token => {
                "this server needs its token: open the URL skyshow printed at start, with its ?token=\n"
            }
        }
    }
}

/// The rules for one listening server.
#[derive(Debug, Clone)]
pub struct Access {
    /// Allowed `Host` values, lowercase (`name:port`).
    hosts: Vec<String>,
    /// Allowed `Origin` values, lowercase, without a trailing `/`.
    origins: Vec<String>,
    token: Option<String>,
    port: u16,
}

impl Access {
    /// The rules for a server listening on `local`: its names (the
    /// machine's too for a wildcard address), the origins `extra` (the
    /// server's own additions) and `allowed` (`--allow-origin`), and a new
    /// token if `local` is not loopback.
    pub fn for_listener(
        local: SocketAddr,
        allowed: &[String],
        extra: &[&str],
    ) -> std::io::Result<Access> {
        let mut names = vec![host_of(local.ip())];
        if local.ip().is_unspecified() {
            names.extend(machine_names());
        }
        let token = if local.ip().is_loopback() {
            None
        } else {
            Some(new_token()?)
        };
        let mut origins: Vec<String> = extra.iter().map(|o| o.to_string()).collect();
        origins.extend(allowed.iter().cloned());
        Ok(Access::with(local.port(), &names, &origins, token))
    }

    /// The rules for port `port` with the host names `names` (loopback's
    /// are always added), the origins `origins` besides the hosts' own, and
    /// the token `token`.
    pub fn with(port: u16, names: &[String], origins: &[String], token: Option<String>) -> Access {
        let mut all: Vec<String> = ["localhost", "127.0.0.1", "[::1]"]
            .iter()
            .map(|n| n.to_string())
            .collect();
        for n in names {
            let n = n.to_ascii_lowercase();
            if !all.contains(&n) {
                all.push(n);
            }
        }
        let mut hosts = Vec::new();
        for n in &all {
            hosts.push(format!("{n}:{port}"));
            // A browser leaves out the scheme's default port.
            if port == 80 {
                hosts.push(n.clone());
            }
        }
        let mut allowed: Vec<String> = hosts.iter().map(|h| format!("http://{h}")).collect();
        allowed.extend(origins.iter().map(|o| normal_origin(o)));
        allowed.dedup();
        Access {
            hosts,
            origins: allowed,
            token,
            port,
        }
    }

    /// The token this server asks for, if it asks for one.
    pub fn token(&self) -> Option<&str> {
        self.token.as_deref()
    }

    /// The origins allowed besides the server's own `http://` ones (for
    /// the console's line at start).
    pub fn foreign_origins(&self) -> Vec<&str> {
        self.origins
            .iter()
            .filter(|o| !o.starts_with("http://") || !self.hosts.contains(&o[7..].to_string()))
            .map(String::as_str)
            .collect()
    }

    /// The cookie that carries the token for this server's port (a cookie
    /// is the host's, whatever the port, so the name has it).
    pub fn cookie_name(&self) -> String {
        format!("skyshow_token_{}", self.port)
    }

    /// Checks a request's headers (and its target's authority and query).
    pub fn check(&self, uri: &hyper::Uri, headers: &HeaderMap) -> Result<(), Refusal> {
        let mut host = headers.get_all(HOST).iter();
        let (Some(h), None) = (host.next(), host.next()) else {
            return Err(Refusal::Malformed);
        };
        let mut origin = headers.get_all(ORIGIN).iter();
        let o = origin.next();
        if origin.next().is_some() {
            return Err(Refusal::Malformed);
        }
        let h = h.to_str().map_err(|_| Refusal::ForeignHost)?;
        if let Some(a) = uri.authority()
            && !self.host_allowed(a.as_str())
        {
            return Err(Refusal::ForeignHost);
        }
        let o = match o {
            None => None,
            Some(o) => Some(o.to_str().map_err(|_| Refusal::ForeignOrigin)?),
        };
        self.check_parts(h, o)?;
        if let Some(token) = &self.token {
            let given = self.tokens_given(uri, headers);
            // Every candidate is compared whole, in constant time.
            let ok = given
                .iter()
                .fold(false, |ok, g| same(g.as_bytes(), token.as_bytes()) | ok);
            if !ok {
                return Err(Refusal::Token);
            }
        }
        Ok(())
    }

    /// The `Host` and `Origin` rules alone.
    pub fn check_parts(&self, host: &str, origin: Option<&str>) -> Result<(), Refusal> {
        if !self.host_allowed(host) {
            return Err(Refusal::ForeignHost);
        }
        match origin {
            Some(o) if !self.origins.contains(&normal_origin(o)) => Err(Refusal::ForeignOrigin),
            _ => Ok(()),
        }
    }

    fn host_allowed(&self, host: &str) -> bool {
        let host = host.trim().to_ascii_lowercase();
        self.hosts.contains(&host)
    }

    /// The tokens a request offers: `?token=`, `Authorization: Bearer`, the
    /// port's cookie.
    fn tokens_given<'a>(&self, uri: &'a hyper::Uri, headers: &'a HeaderMap) -> Vec<&'a str> {
        let mut out: Vec<&str> = query_value(uri.query().unwrap_or(""), "token")
            .into_iter()
            .collect();
        for v in headers.get_all(AUTHORIZATION) {
            if let Some(t) = v.to_str().ok().and_then(|v| v.strip_prefix("Bearer ")) {
                out.push(t.trim());
            }
        }
        let name = self.cookie_name();
        for v in headers.get_all(COOKIE) {
            for pair in v.to_str().unwrap_or("").split(';') {
                if let Some((k, v)) = pair.trim().split_once('=')
                    && k == name
                {
                    out.push(v);
                }
            }
        }
        out
    }
}

/// The value of `key` in a query string, if it is there.
pub fn query_value<'a>(query: &'a str, key: &str) -> Option<&'a str> {
    query
        .split('&')
        .filter_map(|p| p.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// An origin as compared: lowercase, without a trailing `/` (but
/// `file://` whole: a scheme's `//` is not a path).
fn normal_origin(o: &str) -> String {
    let o = o.trim().to_ascii_lowercase();
    if o.ends_with("://") {
        return o;
    }
    o.trim_end_matches('/').to_string()
}

/// An address as a `Host` header names it.
fn host_of(ip: IpAddr) -> String {
    match ip {
        IpAddr::V4(v4) => v4.to_string(),
        IpAddr::V6(v6) => format!("[{v6}]"),
    }
}

/// Equal, in a time that does not depend on where they differ.
fn same(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// 128 random bits from the kernel, as 32 hex digits.
pub fn new_token() -> std::io::Result<String> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut bytes)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// This machine's host name (and its `.local` name) and the addresses of
/// its interfaces (IPv6 link-local ones aside: they need a zone), as
/// `Host` headers name them.
pub fn machine_names() -> Vec<String> {
    let mut out = Vec::new();
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is writable for its length; the name is cut at
    // its first NUL below.
    if unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) } == 0 {
        let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
        if let Ok(name) = std::str::from_utf8(&buf[..end]) {
            let name = name.to_ascii_lowercase();
            if !name.is_empty() {
                out.push(format!("{name}.local"));
                out.push(name);
            }
        }
    }
    out.extend(interface_addresses().into_iter().map(host_of));
    out
}

/// The addresses of this machine's interfaces (getifaddrs).
pub fn interface_addresses() -> Vec<IpAddr> {
    let mut out = Vec::new();
    let mut list: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs fills `list` with a linked list that
    // freeifaddrs releases; each node and its address are read only while
    // the list lives, and each address is read as the family it says.
    unsafe {
        if libc::getifaddrs(&mut list) != 0 {
            return out;
        }
        let mut node = list;
        while !node.is_null() {
            let addr = (*node).ifa_addr;
            if !addr.is_null() {
                match i32::from((*addr).sa_family) {
                    libc::AF_INET => {
                        let a = &*(addr as *const libc::sockaddr_in);
                        out.push(IpAddr::from(u32::from_be(a.sin_addr.s_addr).to_be_bytes()));
                    }
                    libc::AF_INET6 => {
                        let a = &*(addr as *const libc::sockaddr_in6);
                        let ip = std::net::Ipv6Addr::from(a.sin6_addr.s6_addr);
                        // fe80::/10 needs a zone in a URL.
                        if ip.segments()[0] & 0xffc0 != 0xfe80 {
                            out.push(IpAddr::V6(ip));
                        }
                    }
                    _ => {}
                }
            }
            node = (*node).ifa_next;
        }
        libc::freeifaddrs(list);
    }
    out.sort();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.append(
                hyper::header::HeaderName::from_bytes(k.as_bytes()).unwrap(),
                v.parse().unwrap(),
            );
        }
        h
    }

    fn loopback() -> Access {
        Access::for_listener("127.0.0.1:8080".parse().unwrap(), &[], &[]).unwrap()
    }

    #[test]
    fn loopback_names_with_the_port_pass_and_others_are_refused() {
        let a = loopback();
        for h in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST:8080",
            "[::1]:8080",
        ] {
            assert_eq!(a.check_parts(h, None), Ok(()), "{h}");
        }
        for h in [
            "evil.example:8080",
            "127.0.0.1:8081",
            "127.0.0.1",
            "localhost",
            "localhost.:8080",
            "127.0.0.1:8080.evil.example",
            "",
        ] {
            assert_eq!(a.check_parts(h, None), Err(Refusal::ForeignHost), "{h}");
        }
        assert_eq!(a.token(), None);
    }

    #[test]
    fn an_origin_must_be_the_servers_own_or_named() {
        let a = loopback();
        assert_eq!(
            a.check_parts("127.0.0.1:8080", Some("http://127.0.0.1:8080")),
            Ok(())
        );
        assert_eq!(
            a.check_parts("127.0.0.1:8080", Some("http://localhost:8080/")),
            Ok(())
        );
        for o in [
            "http://evil.example",
            "http://127.0.0.1:9999",
            "https://127.0.0.1:8080",
            "null",
            "file://",
            "http://127.0.0.1:8080.evil.example",
        ] {
            assert_eq!(
                a.check_parts("127.0.0.1:8080", Some(o)),
                Err(Refusal::ForeignOrigin),
                "{o}"
            );
        }
        let named = Access::for_listener(
            "127.0.0.1:8765".parse().unwrap(),
            &["https://app.foxglove.dev".into()],
            &["file://"],
        )
        .unwrap();
        assert_eq!(
            named.check_parts("127.0.0.1:8765", Some("https://App.Foxglove.dev")),
            Ok(())
        );
        assert_eq!(named.check_parts("127.0.0.1:8765", Some("file://")), Ok(()));
        assert_eq!(
            named.foreign_origins(),
            vec!["file://", "https://app.foxglove.dev"]
        );
    }

    #[test]
    fn a_wildcard_address_adds_the_machines_names_and_asks_for_a_token() {
        let a = Access::for_listener("0.0.0.0:8080".parse().unwrap(), &[], &[]).unwrap();
        let token = a.token().expect("a token beyond loopback").to_string();
        assert_eq!(token.len(), 32);
        assert!(token.chars().all(|c| c.is_ascii_hexdigit()));
        for name in machine_names() {
            let h = format!("{name}:8080");
            assert_eq!(a.check_parts(&h, Some(&format!("http://{h}"))), Ok(()));
        }
        assert_eq!(
            a.check_parts("evil.example:8080", None),
            Err(Refusal::ForeignHost)
        );
        // Two servers, two tokens.
        let b = Access::for_listener("0.0.0.0:8080".parse().unwrap(), &[], &[]).unwrap();
        assert_ne!(a.token(), b.token());
    }

    #[test]
    fn the_token_is_needed_beyond_loopback_in_any_of_its_three_places() {
        let a = Access::with(
            8080,
            &["192.168.1.20".into()],
            &[],
            Some("00112233445566778899aabbccddeeff".into()),
        );
        let host = [("host", "192.168.1.20:8080")];
        let uri = |s: &str| s.parse::<hyper::Uri>().unwrap();
        assert_eq!(a.check(&uri("/"), &headers(&host)), Err(Refusal::Token));
        assert_eq!(
            a.check(
                &uri("/?token=00112233445566778899aabbccddeeff"),
                &headers(&host)
            ),
            Ok(())
        );
        assert_eq!(
            a.check(
                &uri("/?token=00112233445566778899aabbccddeefe"),
                &headers(&host)
            ),
            Err(Refusal::Token)
        );
        assert_eq!(
            a.check(&uri("/?token=0011"), &headers(&host)),
            Err(Refusal::Token)
        );
        let bearer = [
            host[0],
            ("authorization", "Bearer 00112233445566778899aabbccddeeff"),
        ];
        assert_eq!(a.check(&uri("/api/state"), &headers(&bearer)), Ok(()));
        let cookie = [
            host[0],
            (
                "cookie",
                "a=b; skyshow_token_8080=00112233445566778899aabbccddeeff",
            ),
        ];
        assert_eq!(a.check(&uri("/ws"), &headers(&cookie)), Ok(()));
        // Another port's cookie is not this server's.
        let other = [
            host[0],
            (
                "cookie",
                "skyshow_token_8081=00112233445566778899aabbccddeeff",
            ),
        ];
        assert_eq!(a.check(&uri("/ws"), &headers(&other)), Err(Refusal::Token));
        // The token never excuses a foreign host or origin.
        let rebound = [("host", "evil.example:8080")];
        assert_eq!(
            a.check(
                &uri("/?token=00112233445566778899aabbccddeeff"),
                &headers(&rebound)
            ),
            Err(Refusal::ForeignHost)
        );
    }

    #[test]
    fn headers_twice_or_missing_and_absolute_targets_are_checked() {
        let a = loopback();
        let uri = |s: &str| s.parse::<hyper::Uri>().unwrap();
        assert_eq!(a.check(&uri("/"), &headers(&[])), Err(Refusal::Malformed));
        assert_eq!(
            a.check(
                &uri("/"),
                &headers(&[("host", "127.0.0.1:8080"), ("host", "evil.example")])
            ),
            Err(Refusal::Malformed)
        );
        assert_eq!(
            a.check(
                &uri("/"),
                &headers(&[
                    ("host", "127.0.0.1:8080"),
                    ("origin", "http://127.0.0.1:8080"),
                    ("origin", "http://evil.example")
                ])
            ),
            Err(Refusal::Malformed)
        );
        assert_eq!(
            a.check(
                &uri("http://evil.example:8080/api/state"),
                &headers(&[("host", "127.0.0.1:8080")])
            ),
            Err(Refusal::ForeignHost)
        );
    }

    #[test]
    fn port_80_is_also_named_without_it() {
        let a = Access::with(80, &[], &[], None);
        assert_eq!(a.check_parts("localhost", Some("http://localhost")), Ok(()));
        assert_eq!(a.check_parts("localhost:80", None), Ok(()));
    }
}
