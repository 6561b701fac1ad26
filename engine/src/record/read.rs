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

/// The largest take `replay` reads (it is read whole).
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

impl Take {
    /// Reads the take at `path`.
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
        let data = std::fs::read(path).map_err(read_err)?;
        Take::parse(path, &data)
    }

    /// Reads a take from its bytes.
    pub fn parse(path: &Path, data: &[u8]) -> Result<Take, TakeError> {
        let p = || path.to_path_buf();
        if !data.starts_with(mcap::MAGIC) {
            return Err(TakeError::NotMcap { path: p() });
        }
        let mut take = Take {
            path: p(),
            ..Default::default()
        };
        let reader = mcap::read::ChunkFlattener::new_with_options(
            data,
            mcap::read::Options::IgnoreEndMagic | mcap::read::Options::ValidateChunkCrcs,
        )
        .map_err(|e| TakeError::Damaged {
            path: p(),
            message: e.to_string(),
        })?;
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut profile: Option<String> = None;
        let mut start_unix_ns: u64 = 0;
        let mut closed = false;
        let mut last_log_ns = 0u64;
        for (records, record) in reader.enumerate() {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    if records == 0 || matches!(e, mcap::McapError::BadChunkCrc { .. }) {
                        return Err(TakeError::Damaged {
                            path: p(),
                            message: e.to_string(),
                        });
                    }
                    take.truncated = Some(format!(
                        "it ends early ({e}); it reads up to {:.2} s",
                        last_log_ns.saturating_sub(start_unix_ns) as f64 * 1e-9
                    ));
                    break;
                }
            };
            use mcap::records::Record;
            match record {
                Record::Header(h) => profile = Some(h.profile),
                Record::Metadata(m) if m.name == RUN_METADATA => {
                    start_unix_ns = m
                        .metadata
                        .get("start_unix_ns")
                        .and_then(|s| s.parse().ok())
                        .unwrap_or(0);
                    take.run = m.metadata;
                }
                Record::Attachment { header, data, .. } => {
                    if header.log_time > start_unix_ns && !take.files.is_empty() {
                        take.versions.push((
                            header.log_time - start_unix_ns,
                            header.name,
                            data.into_owned(),
                        ));
                    } else {
                        take.files.insert(header.name, data.into_owned());
                    }
                }
                Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                Record::Message { header, data } => {
                    last_log_ns = header.log_time;
                    let Some(topic) = topics.get(&header.channel_id) else {
                        continue;
                    };
                    let t_ns = header.log_time.saturating_sub(start_unix_ns);
                    take.message(topic, t_ns, &data)
                        .map_err(|message| TakeError::Damaged {
                            path: p(),
                            message: format!("a message on {topic}: {message}"),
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
                    Some(pr) => format!("its profile is `{pr}`"),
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
                "it was not closed (the run was killed); it reads up to {:.2} s",
                last_log_ns.saturating_sub(start_unix_ns) as f64 * 1e-9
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
