//! Reading a take back: its metadata, its attached files and the records
//! replay needs, from a whole file or from one cut short by a crash.
//!
//! The reader walks the file from the start ([`mcap::read::ChunkFlattener`]),
//! so a take whose writer was killed reads up to its last complete chunk
//! (the writer closes one every second): [`Take::truncated`] then says
//! where it ends. A file that is not MCAP, or not a skyshow take, or is
//! damaged before its first records, is a [`TakeError`] naming the file.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use prost::Message;

use super::topics::*;

/// The largest take `replay` reads.
pub const TAKE_MAX_BYTES: u64 = 8 << 30;

#[derive(Debug, thiserror::Error)]
pub enum TakeError {
    #[error("{path}: cannot read the take: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: the take is {bytes} bytes, more than replay reads ({TAKE_MAX_BYTES})")]
    TooBig { path: PathBuf, bytes: u64 },
    #[error("{path}: not an MCAP file (it does not start with MCAP's magic bytes)")]
    NotMcap { path: PathBuf },
    #[error("{path}: an MCAP file, but not a skyshow take ({why})")]
    Foreign { path: PathBuf, why: String },
    #[error("{path}: the take is damaged: {message}")]
    Damaged { path: PathBuf, message: String },
}

/// A take, read.
#[derive(Debug, Clone, Default)]
pub struct Take {
    pub path: PathBuf,
    /// The `skyshow.run` metadata: command line, seed, version, show...
    pub run: BTreeMap<String, String>,
    /// Attached files by the name the take gives them, as the run started.
    pub files: BTreeMap<String, Vec<u8>>,
    /// Files attached later, by accepted reloads: engine time, name, bytes.
    pub versions: Vec<(u64, String, Vec<u8>)>,
    pub ticks: Vec<TickRecord>,
    pub observations: Vec<ObservationRecord>,
    pub transitions: Vec<TransitionRecord>,
    pub reloads: Vec<ReloadRecord>,
    /// The safe setpoints sent each tick: engine time and one value per
    /// joint in the figure's order.
    pub safe: Vec<(u64, Vec<f64>)>,
    /// The simulator's truth, one JSON object per frame.
    pub truth: Vec<serde_json::Value>,
    /// The console's lines, with their engine times.
    pub logs: Vec<(u64, String)>,
    /// Where the take ends early, if its writer did not close it.
    pub truncated: Option<String>,
}

/// The longest record a take may hold (a camera frame is under 1 MB; the
/// show's files are small): a forged length is refused, not allocated.
const RECORD_MAX_BYTES: usize = 64 << 20;
/// The largest record replay keeps of a JSON channel or the log (a tick's
/// record is a few hundred bytes, a frame's truth a few kilobytes).
const KEPT_RECORD_MAX_BYTES: usize = 1 << 20;
/// What replay keeps of a take's records in all: an eight-hour take holds
/// about 300 MB. A take whose chunks unpack to more is refused (a few
/// megabytes of zstd can hold gigabytes of JSON).
const KEPT_MAX_BYTES: usize = 2 << 30;
/// The most files a take may carry (a show has tens), and their bytes.
const ATTACHMENTS_MAX: usize = 10_000;
const ATTACHED_MAX_BYTES: usize = 256 << 20;
/// The range of a believable `start_unix_ns`: the years 2000 to 2300.
const START_UNIX_NS: std::ops::RangeInclusive<u64> =
    946_684_800_000_000_000..=10_413_792_000_000_000_000;

/// An attachment as read, classified once the run's start is known.
struct Attached {
    log_time: u64,
    name: String,
    data: Vec<u8>,
}

impl Take {
    /// Reads the take at `path`, streaming it: only the records replay
    /// uses are kept (a take's camera frames are read past).
    pub fn open(path: &Path) -> Result<Take, TakeError> {
        let read_err = |source| TakeError::Read {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(read_err)?;
        if !meta.is_file() {
            return Err(read_err(std::io::Error::other(
                "it is not a regular file (a folder, a FIFO or a device)",
            )));
        }
        let bytes = meta.len();
        if bytes > TAKE_MAX_BYTES {
            return Err(TakeError::TooBig {
                path: path.to_path_buf(),
                bytes,
            });
        }
        let file = std::fs::File::open(path).map_err(read_err)?;
        use std::io::Read;
        Take::read(path, file.take(TAKE_MAX_BYTES))
    }

    /// Reads a take from its bytes.
    pub fn parse(path: &Path, data: &[u8]) -> Result<Take, TakeError> {
        Take::read(path, data)
    }

    /// Reads a take from `source`, record by record. What a record means
    /// does not depend on where it stands: times are taken from the run's
    /// start once the whole take is read, and the files it carried at the
    /// start are told from the later versions then.
    pub fn read(path: &Path, mut source: impl std::io::Read) -> Result<Take, TakeError> {
        use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
        let p = || path.to_path_buf();
        let damaged = |message: String| TakeError::Damaged { path: p(), message };
        let mut magic = [0u8; mcap::MAGIC.len()];
        let got = read_full(&mut source, &mut magic)
            .map_err(|source| TakeError::Read { path: p(), source })?;
        if got < magic.len() || magic != mcap::MAGIC {
            return Err(TakeError::NotMcap { path: p() });
        }
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_validate_chunk_crcs(true)
                .with_record_length_limit(RECORD_MAX_BYTES),
        );
        let mut take = Take {
            path: p(),
            ..Default::default()
        };
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut profile: Option<String> = None;
        let mut start_text: Option<String> = None;
        let mut attached: Vec<Attached> = Vec::new();
        let mut closed = false;
        let mut last_log_ns = 0u64;
        let mut records = 0usize;
        let mut ended_early: Option<String> = None;
        let mut kept_bytes = 0usize;
        let mut attached_bytes = 0usize;
        let mut runs = 0usize;
        let mut orphans = 0u64;
        while let Some(event) = reader.next_event() {
            let event = match event {
                Ok(e) => e,
                Err(e) => {
                    if records == 0 || matches!(e, mcap::McapError::BadChunkCrc { .. }) {
                        return Err(damaged(e.to_string()));
                    }
                    ended_early = Some(e.to_string());
                    break;
                }
            };
            let (opcode, data) = match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = reader.insert(need.min(1 << 20));
                    let n = source
                        .read(buf)
                        .map_err(|source| TakeError::Read { path: p(), source })?;
                    reader.notify_read(n);
                    continue;
                }
                LinearReadEvent::Record { opcode, data } => (opcode, data),
            };
            let record = match mcap::parse_record(opcode, data) {
                Ok(r) => r,
                Err(e) if records == 0 => return Err(damaged(e.to_string())),
                Err(e) => {
                    ended_early = Some(e.to_string());
                    break;
                }
            };
            records += 1;
            use mcap::records::Record;
            match record {
                Record::Header(h) => profile = Some(h.profile),
                Record::Metadata(m) if m.name == RUN_METADATA => {
                    runs += 1;
                    start_text = m.metadata.get("start_unix_ns").cloned();
                    take.run = m.metadata;
                }
                Record::Attachment { header, data, .. } => {
                    attached_bytes += data.len();
                    if attached.len() >= ATTACHMENTS_MAX || attached_bytes > ATTACHED_MAX_BYTES {
                        return Err(damaged(format!(
                            "it carries more than {ATTACHMENTS_MAX} files or {} MiB of them (a show has tens of files)",
                            ATTACHED_MAX_BYTES >> 20
                        )));
                    }
                    attached.push(Attached {
                        log_time: header.log_time,
                        name: header.name,
                        data: data.into_owned(),
                    });
                }
                Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                Record::Message { header, data } => {
                    last_log_ns = last_log_ns.max(header.log_time);
                    let Some(topic) = topics.get(&header.channel_id) else {
                        // MCAP names a channel before its messages.
                        orphans += 1;
                        continue;
                    };
                    if kept_topic(topic) {
                        if data.len() > KEPT_RECORD_MAX_BYTES {
                            return Err(damaged(format!(
                                "a message on {} of {} bytes, more than a record of it can be ({KEPT_RECORD_MAX_BYTES})",
                                crate::diag::quote(topic),
                                data.len()
                            )));
                        }
                        kept_bytes += data.len();
                        if kept_bytes > KEPT_MAX_BYTES {
                            return Err(damaged(format!(
                                "its records unpack to more than {} GiB (an eight-hour take holds about 0.3 GiB)",
                                KEPT_MAX_BYTES >> 30
                            )));
                        }
                    }
                    // Absolute for now: the run's start may come later.
                    take.message(topic, header.log_time, &data)
                        .map_err(|message| {
                            damaged(format!(
                                "a message on {}: {message}",
                                crate::diag::quote(topic)
                            ))
                        })?;
                }
                Record::Footer(_) => closed = true,
                _ => {}
            }
        }
        if profile.as_deref() != Some(PROFILE) {
            return Err(TakeError::Foreign {
                path: p(),
                why: match profile {
                    Some(pr) if pr.is_empty() => "it names no profile".to_string(),
                    Some(pr) => format!("its profile is `{}`", crate::diag::quote(&pr)),
                    None => "it has no header".to_string(),
                },
            });
        }
        if take.run.is_empty() {
            return Err(TakeError::Foreign {
                path: p(),
                why: format!("it has no `{RUN_METADATA}` metadata"),
            });
        }
        if runs > 1 {
            return Err(damaged(format!(
                "it has {runs} `{RUN_METADATA}` records, and a take is one run"
            )));
        }
        if orphans > 0 {
            return Err(damaged(format!(
                "{orphans} of its messages name a channel it has not described before them"
            )));
        }
        let start_unix_ns: u64 = match &start_text {
            None => {
                return Err(damaged(format!(
                    "its `{RUN_METADATA}` has no `start_unix_ns` (when the run started)"
                )));
            }
            Some(t) => t
                .parse()
                .ok()
                .filter(|v| START_UNIX_NS.contains(v))
                .ok_or_else(|| {
                    damaged(format!(
                        "its `start_unix_ns` `{}` is not a time in nanoseconds between the years 2000 and 2300",
                        crate::diag::quote(t)
                    ))
                })?,
        };
        for (t, _) in &mut take.logs {
            *t = t.saturating_sub(start_unix_ns);
        }
        for (t, _) in &mut take.safe {
            *t = t.saturating_sub(start_unix_ns);
        }
        // The files as the run started, then the versions reloads added.
        for a in attached {
            if a.log_time > start_unix_ns && !take.files.is_empty() {
                take.versions
                    .push((a.log_time - start_unix_ns, a.name, a.data));
            } else {
                take.files.insert(a.name, a.data);
            }
        }
        let reads_to_s = last_log_ns.saturating_sub(start_unix_ns) as f64 * 1e-9;
        if let Some(e) = ended_early {
            take.truncated = Some(format!(
                "it ends early ({e}); it reads up to {reads_to_s:.2} s"
            ));
        }
        let mut next = 0u64;
        for t in &take.ticks {
            if t.tick != next + t.skipped_before {
                return Err(TakeError::Damaged {
                    path: p(),
                    message: format!(
                        "its tick records are not consecutive: tick {} after tick {}",
                        t.tick,
                        next.saturating_sub(1)
                    ),
                });
            }
            next = t.tick + 1;
        }
        if !closed && take.truncated.is_none() {
            take.truncated = Some(format!(
                "it was not closed (the run was killed); it reads up to {reads_to_s:.2} s"
            ));
        }
        Ok(take)
    }

    fn message(&mut self, topic: &str, t_ns: u64, data: &[u8]) -> Result<(), String> {
        fn json<T: serde::de::DeserializeOwned>(data: &[u8]) -> Result<T, String> {
            serde_json::from_slice(data).map_err(|e| e.to_string())
        }
        match topic {
            TICKS => self.ticks.push(json(data)?),
            OBSERVATIONS => self.observations.push(json(data)?),
            TRANSITIONS => self.transitions.push(json(data)?),
            RELOADS => self.reloads.push(json(data)?),
            TRUTH => self.truth.push(json(data)?),
            LOG => {
                let msg = foxglove::messages::Log::decode(data).map_err(|e| e.to_string())?;
                self.logs.push((t_ns, msg.message));
            }
            JOINTS_SAFE => {
                let msg =
                    foxglove::messages::JointStates::decode(data).map_err(|e| e.to_string())?;
                self.safe.push((
                    t_ns,
                    msg.joints
                        .iter()
                        .map(|j| j.position.unwrap_or(f64::NAN))
                        .collect(),
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// The joints' names, in the order of the setpoints.
    pub fn joints(&self) -> Vec<String> {
        self.run
            .get("joints")
            .map(|s| s.split(',').map(str::to_string).collect())
            .unwrap_or_default()
    }
}

/// Whether replay keeps a topic's messages (the camera's images are read
/// past).
fn kept_topic(topic: &str) -> bool {
    matches!(
        topic,
        TICKS | OBSERVATIONS | TRANSITIONS | RELOADS | TRUTH | LOG | JOINTS_SAFE
    )
}

/// Reads until `buf` is full or the source ends; how much was read.
fn read_full(source: &mut impl std::io::Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match source.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}
