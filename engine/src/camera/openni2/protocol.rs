//! The pipe between skyshow and its OpenNI2 reader process.
//!
//! The reader (`super::reader`, run as `skyshow openni2-reader`) writes
//! messages to its standard output; skyshow writes one byte per request to
//! its standard input ([`REQUEST_NEXT`] for the next frame of a file,
//! [`REQUEST_QUIT`]). A message is `SKO`, a kind byte, a little-endian u32
//! length and that many bytes. Everything skyshow reads from the pipe is
//! checked as untrusted input: the kind, the length (at most
//! [`MAX_MESSAGE_BYTES`]), a frame's size against its length, the info's
//! JSON against its schema.

use std::io::{Read, Write};

use serde::{Deserialize, Serialize};

/// The largest message: a 2048x2048 frame pair and its header.
pub const MAX_MESSAGE_BYTES: usize = 2048 * 2048 * 5 + 64;
/// The largest frame side the reader sends.
pub const MAX_SIDE_PX: u32 = 2048;

pub const REQUEST_NEXT: u8 = b'n';
pub const REQUEST_QUIT: u8 = b'q';

const MAGIC: &[u8; 3] = b"SKO";
const KIND_INFO: u8 = 1;
const KIND_FRAME: u8 = 2;
const KIND_END: u8 = 3;
const KIND_ERROR: u8 = 4;
const KIND_NOTE: u8 = 5;

/// One stream's mode, as the device or file has it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    pub width: u32,
    pub height: u32,
    pub fps: u32,
    /// OpenNI2's pixel format number.
    pub format: i32,
}

/// What the reader opened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Info {
    pub vendor: String,
    pub name: String,
    pub uri: String,
    /// A recording played by OpenNI2's file driver (not a live device).
    pub file: bool,
    /// Frames per stream, for a file.
    pub frames: Option<u32>,
    pub depth: Mode,
    pub color: Mode,
    /// `depth_to_color` (registered by the device), `off`, or
    /// `unsupported` (a file's driver cannot say).
    pub registration: String,
    /// The depth stream's field of view, radians (0 if unknown).
    pub depth_hfov_rad: f64,
    pub depth_vfov_rad: f64,
}

/// A colour and depth frame taken together.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePair {
    pub width: u32,
    pub height: u32,
    /// The device's timestamps, microseconds.
    pub depth_us: u64,
    pub color_us: u64,
    /// The depth frame's index in its stream.
    pub index: u32,
    /// Frames read since the last pair that found no partner.
    pub unpaired: u32,
    /// BGR, 3 bytes a pixel.
    pub color_bgr: Vec<u8>,
    /// Millimetres, 0 for no reading.
    pub depth_mm: Vec<u16>,
}

/// A message from the reader.
#[derive(Debug, Clone, PartialEq)]
pub enum Msg {
    Info(Info),
    Frame(FramePair),
    /// A file's last frame was sent.
    End,
    /// The reader cannot go on, and why.
    Error(String),
    /// Something worth saying that does not stop the stream.
    Note(String),
}

fn put(out: &mut impl Write, kind: u8, payload: &[u8]) -> std::io::Result<()> {
    out.write_all(MAGIC)?;
    out.write_all(&[kind])?;
    out.write_all(&(payload.len() as u32).to_le_bytes())?;
    out.write_all(payload)?;
    out.flush()
}

/// Writes `msg` (the reader's side).
pub fn write(out: &mut impl Write, msg: &Msg) -> std::io::Result<()> {
    match msg {
        Msg::Info(info) => put(
            out,
            KIND_INFO,
            &serde_json::to_vec(info).map_err(std::io::Error::other)?,
        ),
        Msg::Frame(f) => {
            let mut p = Vec::with_capacity(32 + f.color_bgr.len() + 2 * f.depth_mm.len());
            p.extend_from_slice(&f.width.to_le_bytes());
            p.extend_from_slice(&f.height.to_le_bytes());
            p.extend_from_slice(&f.depth_us.to_le_bytes());
            p.extend_from_slice(&f.color_us.to_le_bytes());
            p.extend_from_slice(&f.index.to_le_bytes());
            p.extend_from_slice(&f.unpaired.to_le_bytes());
            p.extend_from_slice(&f.color_bgr);
            for d in &f.depth_mm {
                p.extend_from_slice(&d.to_le_bytes());
            }
            put(out, KIND_FRAME, &p)
        }
        Msg::End => put(out, KIND_END, &[]),
        Msg::Error(text) => put(out, KIND_ERROR, text.as_bytes()),
        Msg::Note(text) => put(out, KIND_NOTE, text.as_bytes()),
    }
}

/// Reads the next message (skyshow's side); `Ok(None)` when the pipe
/// closed between messages.
pub fn read(input: &mut impl Read) -> Result<Option<Msg>, String> {
    let mut head = [0u8; 8];
    let mut got = 0;
    while got < head.len() {
        match input.read(&mut head[got..]) {
            Ok(0) if got == 0 => return Ok(None),
            Ok(0) => return Err("the reader's message was cut short".into()),
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(format!("cannot read from the reader: {e}")),
        }
    }
    if &head[..3] != MAGIC {
        return Err("the reader sent something that is not a message".into());
    }
    let kind = head[3];
    let len = u32::from_le_bytes([head[4], head[5], head[6], head[7]]) as usize;
    if len > MAX_MESSAGE_BYTES {
        return Err(format!(
            "the reader announced a message of {len} bytes, more than a frame pair can be"
        ));
    }
    let mut payload = vec![0u8; len];
    input
        .read_exact(&mut payload)
        .map_err(|e| format!("the reader's message was cut short: {e}"))?;
    let text = |p: Vec<u8>| String::from_utf8_lossy(&p).into_owned();
    let msg = match kind {
        KIND_INFO => serde_json::from_slice(&payload)
            .map(Msg::Info)
            .map_err(|e| format!("the reader's description does not parse: {e}")),
        KIND_FRAME => frame(&payload).map(Msg::Frame),
        KIND_END => Ok(Msg::End),
        KIND_ERROR => Ok(Msg::Error(text(payload))),
        KIND_NOTE => Ok(Msg::Note(text(payload))),
        other => Err(format!("the reader sent a message of unknown kind {other}")),
    };
    msg.map(Some)
}

fn frame(p: &[u8]) -> Result<FramePair, String> {
    if p.len() < 32 {
        return Err("a frame message without its header".into());
    }
    let u32_at = |i: usize| u32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
    let u64_at = |i: usize| u64::from_le_bytes(p[i..i + 8].try_into().expect("eight bytes"));
    let (width, height) = (u32_at(0), u32_at(4));
    if !(1..=MAX_SIDE_PX).contains(&width) || !(1..=MAX_SIDE_PX).contains(&height) {
        return Err(format!("a frame of {width}x{height} pixels"));
    }
    let pixels = width as usize * height as usize;
    if p.len() != 32 + 5 * pixels {
        return Err(format!(
            "a {width}x{height} frame message of {} bytes (it should have {})",
            p.len(),
            32 + 5 * pixels
        ));
    }
    let color_bgr = p[32..32 + 3 * pixels].to_vec();
    let depth_mm = p[32 + 3 * pixels..]
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect();
    Ok(FramePair {
        width,
        height,
        depth_us: u64_at(8),
        color_us: u64_at(16),
        index: u32_at(24),
        unpaired: u32_at(28),
        color_bgr,
        depth_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_lies_are_refused() {
        let pair = FramePair {
            width: 2,
            height: 1,
            depth_us: 11_680,
            color_us: 0,
            index: 1,
            unpaired: 0,
            color_bgr: vec![1, 2, 3, 4, 5, 6],
            depth_mm: vec![628, 4581],
        };
        let mut buf = Vec::new();
        for m in [
            Msg::Frame(pair.clone()),
            Msg::End,
            Msg::Error("no".into()),
            Msg::Note("hm".into()),
        ] {
            write(&mut buf, &m).unwrap();
        }
        let mut r = &buf[..];
        assert_eq!(read(&mut r).unwrap(), Some(Msg::Frame(pair)));
        assert_eq!(read(&mut r).unwrap(), Some(Msg::End));
        assert_eq!(read(&mut r).unwrap(), Some(Msg::Error("no".into())));
        assert_eq!(read(&mut r).unwrap(), Some(Msg::Note("hm".into())));
        assert_eq!(read(&mut r).unwrap(), None);
        // A length past the cap, a frame that says more pixels than it has.
        let mut lie = b"SKO\x02".to_vec();
        lie.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(
            read(&mut &lie[..])
                .unwrap_err()
                .contains("more than a frame pair")
        );
        let mut short = b"SKO\x02".to_vec();
        let mut p = vec![0u8; 32];
        p[0..4].copy_from_slice(&640u32.to_le_bytes());
        p[4..8].copy_from_slice(&480u32.to_le_bytes());
        short.extend_from_slice(&(p.len() as u32).to_le_bytes());
        short.extend_from_slice(&p);
        assert!(
            read(&mut &short[..])
                .unwrap_err()
                .contains("640x480 frame message of 32 bytes")
        );
        assert!(read(&mut &b"XYZ\x01\0\0\0\0"[..]).is_err());
        assert!(
            read(&mut &b"SKO\x01\0\0"[..])
                .unwrap_err()
                .contains("cut short")
        );
    }
}
