//! Setpoints to a figure on a show-control network: DMX512 over Art-Net or
//! sACN (ANSI E1.31), through a [`Patch`].
//!
//! Every tick each universe the patch uses goes out as one UDP packet with
//! all its 512 slots: controllers hold the last values they got and treat a
//! silent source as lost after a timeout (Art-Net nodes and E1.31 receivers
//! both), so a setpoint is sent whether it changed or not. The socket never
//! blocks the loop: a packet the network does not take is counted as
//! dropped, and the output fails (the loop eases the figure to rest through
//! the others, and the figure's controllers fall back to their own
//! loss-of-signal behaviour) only after [`FAIL_AFTER`] of nothing sent.
//! At the end of a run an sACN stream is terminated as E1.31 6.2.6 asks
//! (three packets with the Stream_Terminated option), so receivers release
//! the figure at once instead of waiting out their timeout.
//!
//! Packet layouts: Art-Net 4's ArtDmx (`Art-Net\0`, OpCode 0x5000, protocol
//! 14, a sequence, the 15-bit port-address, 512 slots) to port 6454; E1.31's
//! root, framing and DMP layers (638 bytes for 512 slots, start code 0 in
//! slot 0 of the property values) to port 5568, multicast to
//! 239.255.{universe high}.{universe low} unless a host is given.
//!
//! Each tick's frame ends with a sync packet, so a figure whose joints span
//! several universes (or several nodes) moves them all on the same edge:
//! Art-Net's ArtSync (OpCode 0x5200) to every address the tick's ArtDmx
//! went to, and E1.31's Universe Synchronization packet (E1.31-2016 6.3) on
//! the synchronization universe, which is the lowest universe sent and which
//! every data packet names in its framing layer. A receiver that does not
//! know sync ignores both and acts on the data at once.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, ToSocketAddrs, UdpSocket};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use crate::envelope::SafePose;
use crate::figure::Figure;

use super::patch::{ChannelEncoder, Patch, SLOTS};
use super::{FigureOutput, OutputError, Standby};

/// Art-Net's UDP port.
pub const ARTNET_PORT: u16 = 6454;
/// sACN's UDP port.
pub const SACN_PORT: u16 = 5568;
/// The longest the network may refuse every packet before the output has
/// failed.
pub const FAIL_AFTER: Duration = Duration::from_secs(1);
/// E1.31's default priority.
pub const SACN_PRIORITY: u8 = 100;

/// Which protocol, and where to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DmxTarget {
    /// `artnet:HOST[:PORT]` (a node's address, or a broadcast address).
    ArtNet { host: String, port: u16 },
    /// `sacn` (every patched universe, multicast), `sacn:UNIVERSE` (that
    /// universe only), `sacn:HOST[:PORT]` (every universe, unicast) or
    /// `sacn:UNIVERSE@HOST[:PORT]`.
    Sacn {
        universe: Option<u16>,
        host: Option<String>,
        port: u16,
    },
}

impl DmxTarget {
    /// Parses the part after `artnet:` or `sacn:` (`HOST`, `HOST:PORT`,
    /// `[v6]`, `[v6]:PORT`, a bare v6 address); port 0 (nothing can be
    /// sent there) and unbalanced brackets are refused.
    pub fn parse_host(s: &str, default_port: u16) -> Option<(String, u16)> {
        if s.is_empty() {
            return None;
        }
        if let Ok(addr) = s.parse::<SocketAddr>() {
            return (addr.port() > 0).then(|| (addr.ip().to_string(), addr.port()));
        }
        if let Some(rest) = s.strip_prefix('[') {
            // `[v6]` or `[v6]:PORT`.
            let (host, after) = rest.split_once(']')?;
            let port = match after {
                "" => default_port,
                p => p
                    .strip_prefix(':')?
                    .parse::<u16>()
                    .ok()
                    .filter(|&p| p > 0)?,
            };
            return (host.parse::<std::net::Ipv6Addr>().is_ok()).then(|| (host.to_string(), port));
        }
        if s.contains(['[', ']']) {
            return None;
        }
        match s.rsplit_once(':') {
            Some((host, port)) if !host.contains(':') => {
                let port = port_number(port)?;
                (!host.is_empty()).then(|| (host.to_string(), port))
            }
            // A bare v6 address (it has colons of its own).
            Some(_) => s
                .parse::<std::net::Ipv6Addr>()
                .is_ok()
                .then(|| (s.to_string(), default_port)),
            None => Some((s.to_string(), default_port)),
        }
    }

    /// Parses what follows `sacn` (`:UNIVERSE`, `:HOST[:PORT]`,
    /// `:UNIVERSE@HOST[:PORT]`, `@HOST[:PORT]`); a universe is 1 to 63999.
    pub fn parse_sacn(s: &str) -> Option<DmxTarget> {
        let universe = |u: &str| u.parse::<u16>().ok().filter(|n| (1..=63_999).contains(n));
        let (universe, host) = match s.split_once('@') {
            Some(("", h)) => (None, Some(h)),
            Some((u, h)) => (Some(universe(u)?), Some(h)),
            None if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) => {
                (Some(universe(s)?), None)
            }
            None => (None, Some(s)),
        };
        let (host, port) = match host {
            Some(h) => {
                let (h, p) = Self::parse_host(h, SACN_PORT)?;
                (Some(h), p)
            }
            None => (None, SACN_PORT),
        };
        Some(DmxTarget::Sacn {
            universe,
            host,
            port,
        })
    }

    /// How the target is written on the command line.
    pub fn spec(&self) -> String {
        // A v6 address in brackets, so that its port reads apart.
        let at = |host: &str, port: &u16| {
            if host.contains(':') {
                format!("[{host}]:{port}")
            } else {
                format!("{host}:{port}")
            }
        };
        match self {
            DmxTarget::ArtNet { host, port } => format!("artnet:{}", at(host, port)),
            DmxTarget::Sacn {
                universe,
                host,
                port,
            } => {
                let mut s = "sacn".to_string();
                if let Some(u) = universe {
                    s += &format!(":{u}");
                }
                if let Some(h) = host {
                    s += if universe.is_some() { "@" } else { ":" };
                    s += &at(h, port);
                }
                s
            }
        }
    }
}

/// A port written in digits only, 1 to 65535.
fn port_number(s: &str) -> Option<u16> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse::<u16>().ok().filter(|&p| p > 0)
}

/// Writes an ArtDmx packet for `universe` (15-bit port-address) into `out`.
pub fn artdmx_packet(universe: u16, sequence: u8, data: &[u8; SLOTS], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(b"Art-Net\0");
    out.extend_from_slice(&0x5000u16.to_le_bytes());
    out.extend_from_slice(&14u16.to_be_bytes());
    out.push(sequence);
    out.push(0); // physical port
    out.push((universe & 0xff) as u8); // SubUni
    out.push(((universe >> 8) & 0x7f) as u8); // Net
    out.extend_from_slice(&(SLOTS as u16).to_be_bytes());
    out.extend_from_slice(data);
}

/// What an E1.31 data packet says beyond its slots.
#[derive(Debug, Clone, Copy)]
pub struct SacnHeader<'a> {
    pub cid: &'a [u8; 16],
    pub source_name: &'a str,
    pub priority: u8,
    pub sequence: u8,
    pub universe: u16,
    /// The universe whose sync packets release this frame (0: none).
    pub sync_universe: u16,
    pub terminated: bool,
}

/// Starts `out` afresh with the ACN root layer of an E1.31 packet `len`
/// bytes long: preamble, the ACN identifier, flags and length, `vector`,
/// the source's CID.
fn root_layer(len: usize, vector: u32, cid: &[u8; 16], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&0x0010u16.to_be_bytes());
    out.extend_from_slice(&0u16.to_be_bytes());
    out.extend_from_slice(b"ASC-E1.17\0\0\0");
    out.extend_from_slice(&(0x7000 | (len - 16) as u16).to_be_bytes());
    out.extend_from_slice(&vector.to_be_bytes());
    out.extend_from_slice(cid);
}

/// Writes an E1.31 data packet (512 slots after the start code) into `out`.
pub fn sacn_packet(h: &SacnHeader, data: &[u8; SLOTS], out: &mut Vec<u8>) {
    const LEN: usize = 126 + SLOTS;
    let flags_len = |from: usize| (0x7000 | (LEN - from) as u16).to_be_bytes();
    root_layer(LEN, 4, h.cid, out); // VECTOR_ROOT_E131_DATA
    // Framing layer.
    out.extend_from_slice(&flags_len(38));
    out.extend_from_slice(&2u32.to_be_bytes()); // VECTOR_E131_DATA_PACKET
    let mut name = [0u8; 64];
    let bytes = h.source_name.as_bytes();
    let n = bytes.len().min(63);
    name[..n].copy_from_slice(&bytes[..n]);
    out.extend_from_slice(&name);
    out.push(h.priority);
    out.extend_from_slice(&h.sync_universe.to_be_bytes());
    out.push(h.sequence);
    out.push(if h.terminated { 0x40 } else { 0 });
    out.extend_from_slice(&h.universe.to_be_bytes());
    // DMP layer.
    out.extend_from_slice(&flags_len(115));
    out.push(0x02); // VECTOR_DMP_SET_PROPERTY
    out.push(0xa1);
    out.extend_from_slice(&0u16.to_be_bytes());
    out.extend_from_slice(&1u16.to_be_bytes());
    out.extend_from_slice(&(SLOTS as u16 + 1).to_be_bytes());
    out.push(0); // start code
    out.extend_from_slice(data);
    debug_assert_eq!(out.len(), LEN);
}

/// Writes an ArtSync packet into `out`.
pub fn artsync_packet(out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(b"Art-Net\0");
    out.extend_from_slice(&0x5200u16.to_le_bytes());
    out.extend_from_slice(&14u16.to_be_bytes());
    out.extend_from_slice(&[0, 0]); // Aux1, Aux2
}

/// Writes an E1.31 Universe Synchronization packet (49 bytes) into `out`.
pub fn sacn_sync_packet(cid: &[u8; 16], sequence: u8, sync_universe: u16, out: &mut Vec<u8>) {
    const LEN: usize = 49;
    let flags_len = |from: usize| (0x7000 | (LEN - from) as u16).to_be_bytes();
    root_layer(LEN, 8, cid, out); // VECTOR_ROOT_E131_EXTENDED
    out.extend_from_slice(&flags_len(38));
    out.extend_from_slice(&1u32.to_be_bytes()); // VECTOR_E131_EXTENDED_SYNCHRONIZATION
    out.push(sequence);
    out.extend_from_slice(&sync_universe.to_be_bytes());
    out.extend_from_slice(&[0, 0]); // reserved
    debug_assert_eq!(out.len(), LEN);
}

/// Where and how a tick's sync packet goes.
struct Sync {
    /// Art-Net: every distinct address the ArtDmx packets went to; sACN:
    /// the synchronization universe's address.
    to: Vec<SocketAddr>,
    /// sACN's synchronization universe (0 for Art-Net).
    universe: u16,
    sequence: u8,
}

/// One universe on its way out.
struct Universe {
    number: u16,
    to: SocketAddr,
    sequence: u8,
    slots: [u8; SLOTS],
}

/// The Art-Net or sACN figure output.
///
/// Its state sits behind a lock shared with its [`DmxStandby`], so that the
/// watchdog's thread can take the wire over when the loop stops ticking
/// (`runtime::watchdog`): from then on the loop's sends go nowhere.
pub struct DmxOutput {
    wire: Arc<Mutex<DmxWire>>,
    spec: String,
}

/// Everything an Art-Net or sACN stream needs between two packets.
struct DmxWire {
    target: DmxTarget,
    patch: Patch,
    socket: UdpSocket,
    universes: Vec<Universe>,
    /// The universe (index into `universes`) of each of the patch's
    /// channels, if this output carries it.
    routes: Vec<Option<usize>>,
    /// Per channel of the patch: the steps it may send.
    encoders: Vec<ChannelEncoder>,
    sync: Sync,
    cid: [u8; 16],
    source_name: String,
    packet: Vec<u8>,
    /// When the packets started being refused (engine time), if they are.
    first_refused_ns: Option<u64>,
    counts: PacketCounts,
    failed: bool,
    /// Set when the watchdog took the wire over: the loop sends nothing
    /// more.
    taken_over: bool,
    /// Set once the stream was ended (sACN: terminated).
    ended: bool,
}

impl DmxOutput {
    /// Opens the socket and resolves the destinations (a host name is
    /// looked up once, here).
    pub fn open(target: DmxTarget, patch: Patch, figure: &Figure) -> Result<Self, OutputError> {
        let fail = |message: String| OutputError::Dmx {
            target: target.spec(),
            message,
        };
        let mut numbers = patch.universes();
        if numbers.is_empty() {
            return Err(fail(format!(
                "the patch {} has no channels",
                patch.path.display()
            )));
        }
        if let DmxTarget::Sacn {
            universe: Some(only),
            ..
        } = &target
        {
            if !numbers.contains(only) {
                return Err(fail(format!(
                    "the patch {} puts no joint on universe {only} (it uses {})",
                    patch.path.display(),
                    numbers
                        .iter()
                        .map(u16::to_string)
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            numbers = vec![*only];
        }
        let mut universes = Vec::new();
        for &number in &numbers {
            let to = match &target {
                DmxTarget::ArtNet { host, port } => {
                    if number > 0x7fff {
                        return Err(OutputError::Patch(patch.universe_error(
                            number,
                            format!(
                                "universe {number} does not exist in Art-Net (0 to 32767): give the joints on it another `universe:`, or send them with sACN"
                            ),
                        )));
                    }
                    resolve(host, *port).map_err(&fail)?
                }
                DmxTarget::Sacn { host, port, .. } => {
                    if number == 0 {
                        return Err(OutputError::Patch(patch.universe_error(
                            number,
                            "universe 0 does not exist in sACN (1 to 63999)".to_string(),
                        )));
                    }
                    match host {
                        Some(h) => resolve(h, *port).map_err(&fail)?,
                        None => sacn_multicast(number, *port),
                    }
                }
            };
            universes.push(Universe {
                number,
                to,
                sequence: 0,
                slots: [0; SLOTS],
            });
        }
        let bind: SocketAddr = if universes.iter().all(|u| u.to.is_ipv6()) {
            "[::]:0".parse().expect("a literal address")
        } else {
            "0.0.0.0:0".parse().expect("a literal address")
        };
        let socket =
            UdpSocket::bind(bind).map_err(|e| fail(format!("cannot open a socket: {e}")))?;
        socket
            .set_nonblocking(true)
            .and_then(|_| socket.set_broadcast(true))
            .map_err(|e| fail(format!("cannot set up the socket: {e}")))?;
        let _ = socket.set_multicast_ttl_v4(4);
        // A channel on a universe this output does not carry has no route.
        let routes = patch
            .channels
            .iter()
            .map(|c| numbers.iter().position(|&n| n == c.universe))
            .collect();
        let sync = match &target {
            DmxTarget::ArtNet { .. } => {
                let mut to: Vec<SocketAddr> = universes.iter().map(|u| u.to).collect();
                to.dedup();
                Sync {
                    to,
                    universe: 0,
                    sequence: 0,
                }
            }
            DmxTarget::Sacn { host, port, .. } => {
                let universe = numbers[0];
                let to = match host {
                    Some(_) => universes[0].to,
                    None => sacn_multicast(universe, *port),
                };
                Sync {
                    to: vec![to],
                    universe,
                    sequence: 0,
                }
            }
        };
        let encoders = patch
            .channels
            .iter()
            .map(|c| ChannelEncoder::new(c, &figure.joints[c.joint], figure.control_rate_hz))
            .collect();
        let spec = target.spec();
        Ok(DmxOutput {
            wire: Arc::new(Mutex::new(DmxWire {
                routes,
                encoders,
                sync,
                cid: component_id(&figure.name),
                source_name: format!("skyshow {}", figure.name),
                target,
                patch,
                socket,
                universes,
                packet: Vec::with_capacity(700),
                first_refused_ns: None,
                counts: PacketCounts::default(),
                failed: false,
                taken_over: false,
                ended: false,
            })),
            spec,
        })
    }

    fn wire(&self) -> MutexGuard<'_, DmxWire> {
        self.wire.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The patch it sends through.
    pub fn patch(&self) -> Patch {
        self.wire().patch.clone()
    }

    /// The packets sent and dropped so far.
    pub fn counts(&self) -> PacketCounts {
        self.wire().counts
    }
}

impl DmxWire {
    /// Puts `pose` into the universes' slots, through each channel's
    /// encoder.
    fn encode(&mut self, pose: &SafePose) {
        let rad = &pose.pose().rad;
        for ((ch, &route), enc) in self
            .patch
            .channels
            .iter()
            .zip(&self.routes)
            .zip(&mut self.encoders)
        {
            let Some(k) = route else { continue };
            // The envelope never hands over a value that is not a number;
            // should one come, the encoder holds the channel's last step.
            let value = rad.get(ch.joint).copied().unwrap_or(f64::NAN);
            let (bytes, n) = ch.bytes_of_step(enc.step(ch, value));
            self.universes[k].slots[ch.slot..ch.slot + n].copy_from_slice(&bytes[..n]);
        }
    }

    /// Sends one tick: the pose's universes, then the sync packet.
    fn send_pose(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        if self.failed || self.ended {
            return Ok(());
        }
        self.encode(pose);
        match self.send_all(false) {
            Ok(()) => {
                self.first_refused_ns = None;
                Ok(())
            }
            Err(e) => {
                let since = *self.first_refused_ns.get_or_insert(t_ns);
                if t_ns.saturating_sub(since) >= FAIL_AFTER.as_nanos() as u64 {
                    self.failed = true;
                    return Err(OutputError::Dmx {
                        target: self.target.spec(),
                        message: format!(
                            "the network took nothing for {:.1} s ({} packets dropped): {e}",
                            (t_ns - since) as f64 * 1e-9,
                            self.counts.dropped
                        ),
                    });
                }
                Ok(())
            }
        }
    }

    /// Ends the stream once: sACN sends the last frame three times with
    /// the Stream_Terminated option (E1.31 6.2.6), so receivers let go at
    /// once; Art-Net has no such packet and simply stops, and its nodes
    /// apply their own loss-of-signal behaviour.
    fn end(&mut self) {
        if self.ended || self.failed {
            self.ended = true;
            return;
        }
        self.ended = true;
        if matches!(self.target, DmxTarget::Sacn { .. }) {
            for _ in 0..3 {
                let _ = self.send_all(true);
            }
        }
    }

    /// Sends every universe's packet; the last refusal if any was refused.
    fn send_all(&mut self, terminated: bool) -> Result<(), std::io::Error> {
        let mut refused = None;
        for u in &mut self.universes {
            u.sequence = u.sequence.wrapping_add(1);
            match &self.target {
                DmxTarget::ArtNet { .. } => {
                    // Art-Net's sequence 0 means "no sequence": skip it.
                    if u.sequence == 0 {
                        u.sequence = 1;
                    }
                    artdmx_packet(u.number, u.sequence, &u.slots, &mut self.packet)
                }
                DmxTarget::Sacn { .. } => sacn_packet(
                    &SacnHeader {
                        cid: &self.cid,
                        source_name: &self.source_name,
                        priority: SACN_PRIORITY,
                        sequence: u.sequence,
                        universe: u.number,
                        sync_universe: self.sync.universe,
                        terminated,
                    },
                    &u.slots,
                    &mut self.packet,
                ),
            }
            if let Err(e) = send(&self.socket, &self.packet, u.to, &mut self.counts) {
                refused = Some(e);
            }
        }
        if !terminated {
            self.sync.sequence = self.sync.sequence.wrapping_add(1);
            match &self.target {
                DmxTarget::ArtNet { .. } => artsync_packet(&mut self.packet),
                DmxTarget::Sacn { .. } => sacn_sync_packet(
                    &self.cid,
                    self.sync.sequence,
                    self.sync.universe,
                    &mut self.packet,
                ),
            }
            for &to in &self.sync.to {
                if let Err(e) = send(&self.socket, &self.packet, to, &mut self.counts) {
                    refused = Some(e);
                }
            }
        }
        refused.map_or(Ok(()), Err)
    }
}

/// The watchdog's hold on a DMX output (see `output::Standby`).
pub struct DmxStandby {
    wire: Arc<Mutex<DmxWire>>,
    spec: String,
}

impl DmxStandby {
    fn wire(&self) -> MutexGuard<'_, DmxWire> {
        self.wire.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Standby for DmxStandby {
    fn take_over(&mut self) {
        self.wire().taken_over = true;
    }
    fn send(&mut self, t_ns: u64, pose: &SafePose) {
        let _ = self.wire().send_pose(t_ns, pose);
    }
    fn end(&mut self) {
        self.wire().end();
    }
    fn name(&self) -> String {
        self.spec.clone()
    }
}

/// Packets the network took and refused.
#[derive(Debug, Default, Clone, Copy)]
pub struct PacketCounts {
    pub sent: u64,
    pub dropped: u64,
}

/// Sends one packet without blocking, counting it.
fn send(
    socket: &UdpSocket,
    packet: &[u8],
    to: SocketAddr,
    counts: &mut PacketCounts,
) -> Result<(), std::io::Error> {
    match socket.send_to(packet, to) {
        Ok(_) => {
            counts.sent += 1;
            Ok(())
        }
        Err(e) => {
            counts.dropped += 1;
            Err(e)
        }
    }
}

/// E1.31's multicast group for a universe.
fn sacn_multicast(universe: u16, port: u16) -> SocketAddr {
    SocketAddr::V4(SocketAddrV4::new(
        Ipv4Addr::new(239, 255, (universe >> 8) as u8, (universe & 0xff) as u8),
        port,
    ))
}

/// A host and port to one address (IPv4 preferred).
fn resolve(host: &str, port: u16) -> Result<SocketAddr, String> {
    let addrs: Vec<SocketAddr> = (host, port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot find the host `{host}`: {e}"))?
        .collect();
    addrs
        .iter()
        .find(|a| a.is_ipv4())
        .or(addrs.first())
        .copied()
        .ok_or_else(|| format!("the host `{host}` has no address"))
}

/// A component identifier (E1.31's CID, a UUID) that stays the same for a
/// figure on a machine: receivers tell sources apart by it.
fn component_id(figure: &str) -> [u8; 16] {
    let host = std::fs::read_to_string("/etc/machine-id").unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut out = [0u8; 16];
    for (k, b) in host.trim().bytes().chain(figure.bytes()).enumerate() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
        out[k % 16] ^= (h >> 24) as u8;
    }
    out[..8]
        .iter_mut()
        .zip(h.to_be_bytes())
        .for_each(|(o, b)| *o ^= b);
    // A version-4-shaped UUID.
    out[6] = (out[6] & 0x0f) | 0x40;
    out[8] = (out[8] & 0x3f) | 0x80;
    out
}

impl FigureOutput for DmxOutput {
    fn send(&mut self, t_ns: u64, pose: &SafePose) -> Result<(), OutputError> {
        let mut wire = self.wire();
        if wire.taken_over {
            return Ok(());
        }
        wire.send_pose(t_ns, pose)
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }

    fn alive(&self) -> bool {
        let wire = self.wire();
        !wire.failed && !wire.taken_over
    }

    fn adopt(&mut self, figure: &Figure) {
        let mut wire = self.wire();
        let DmxWire {
            patch, encoders, ..
        } = &mut *wire;
        for (c, e) in patch.channels.iter().zip(encoders) {
            if let Some(j) = figure.joints.get(c.joint) {
                e.adopt(c, j, figure.control_rate_hz);
            }
        }
    }

    fn standby(&mut self) -> Option<Box<dyn Standby>> {
        Some(Box::new(DmxStandby {
            wire: self.wire.clone(),
            spec: self.spec.clone(),
        }))
    }
}

impl Drop for DmxOutput {
    fn drop(&mut self) {
        let mut wire = self.wire();
        if !wire.taken_over {
            wire.end();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_that_takes_nothing_fails_the_output_after_a_second() {
        let figure = Arc::new(
            Figure::load(std::path::Path::new("shows/figures/sky.yaml"))
                .expect("the shipped figure"),
        );
        let patch = Patch::load(
            std::path::Path::new("shows/figures/sky.patch.yaml"),
            &figure,
        )
        .expect("the shipped patch");
        // Port 0 cannot be sent to (EINVAL): every packet is refused.
        let target = DmxTarget::ArtNet {
            host: "127.0.0.1".into(),
            port: 0,
        };
        let mut out = DmxOutput::open(target, patch, &figure).unwrap();
        let pose = crate::envelope::Envelope::new(figure.clone(), &figure.rest_pose()).current();
        let t = |k| crate::clock::deadline_ns(k, 30);
        for k in 0..30 {
            assert!(out.send(t(k), &pose).is_ok(), "tick {k}: within the second");
            assert!(out.alive());
        }
        let e = out.send(t(30), &pose).unwrap_err().to_string();
        assert!(e.contains("the network took nothing for 1.0 s"), "{e}");
        assert!(e.contains("artnet:127.0.0.1:0"), "{e}");
        assert!(!out.alive());
        // Each tick: one ArtDmx and one ArtSync.
        assert_eq!(out.counts().dropped, 62);
        // Once failed, it takes nothing more and says nothing more.
        assert!(out.send(t(31), &pose).is_ok());
        assert_eq!(out.counts().dropped, 62);
    }

    #[test]
    fn hosts_parse() {
        assert_eq!(
            DmxTarget::parse_host("10.0.0.5", 6454),
            Some(("10.0.0.5".into(), 6454))
        );
        assert_eq!(
            DmxTarget::parse_host("10.0.0.5:7000", 6454),
            Some(("10.0.0.5".into(), 7000))
        );
        assert_eq!(
            DmxTarget::parse_host("node-3.local", 6454),
            Some(("node-3.local".into(), 6454))
        );
        assert_eq!(
            DmxTarget::parse_host("[::1]:6000", 6454),
            Some(("::1".into(), 6000))
        );
        assert_eq!(
            DmxTarget::parse_host("::1", 5568),
            Some(("::1".into(), 5568))
        );
        assert_eq!(DmxTarget::parse_host("host:0", 6454), None);
        // Before: accepted, then failing after a second of refused sends.
        assert_eq!(DmxTarget::parse_host("127.0.0.1:0", 6454), None);
        assert_eq!(DmxTarget::parse_host("[::1]:0", 6454), None);
        // Before: accepted as the host `::1`.
        assert_eq!(DmxTarget::parse_host("[::1", 6454), None);
        assert_eq!(DmxTarget::parse_host("::1]", 6454), None);
        assert_eq!(DmxTarget::parse_host("[::1]x", 6454), None);
        assert_eq!(
            DmxTarget::parse_host("[::1]", 6454),
            Some(("::1".into(), 6454))
        );
        assert_eq!(DmxTarget::parse_host("[node]:5", 6454), None);
        assert_eq!(DmxTarget::parse_host("host:x", 6454), None);
        assert_eq!(DmxTarget::parse_host("host:+5", 6454), None);
        assert_eq!(DmxTarget::parse_host("", 6454), None);
    }

    #[test]
    fn artdmx_layout() {
        let mut data = [0u8; SLOTS];
        data[0] = 0xab;
        data[511] = 0xcd;
        let mut p = Vec::new();
        artdmx_packet(0x1234, 7, &data, &mut p);
        assert_eq!(p.len(), 18 + 512);
        assert_eq!(&p[..8], b"Art-Net\0");
        assert_eq!(&p[8..12], &[0x00, 0x50, 0x00, 14]);
        assert_eq!(p[12], 7);
        assert_eq!((p[14], p[15]), (0x34, 0x12));
        assert_eq!(&p[16..18], &[2, 0]);
        assert_eq!((p[18], p[529]), (0xab, 0xcd));
    }

    #[test]
    fn e131_layout() {
        let data = [9u8; SLOTS];
        let mut p = Vec::new();
        sacn_packet(
            &SacnHeader {
                cid: &[1; 16],
                source_name: "skyshow Sky",
                priority: 100,
                sequence: 3,
                universe: 258,
                sync_universe: 7,
                terminated: true,
            },
            &data,
            &mut p,
        );
        assert_eq!(p.len(), 638);
        assert_eq!(&p[4..16], b"ASC-E1.17\0\0\0");
        assert_eq!(u16::from_be_bytes([p[16], p[17]]), 0x7000 | 622);
        assert_eq!(u16::from_be_bytes([p[38], p[39]]), 0x7000 | 600);
        assert_eq!(u16::from_be_bytes([p[115], p[116]]), 0x7000 | 523);
        assert_eq!(&p[44..55], b"skyshow Sky");
        assert_eq!((p[108], p[111], p[112]), (100, 3, 0x40));
        assert_eq!(u16::from_be_bytes([p[109], p[110]]), 7);
        assert_eq!(u16::from_be_bytes([p[113], p[114]]), 258);
        assert_eq!(u16::from_be_bytes([p[123], p[124]]), 513);
        assert_eq!((p[125], p[126], p[637]), (0, 9, 9));
    }
}
