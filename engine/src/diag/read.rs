//! Reading the files people write: regular files only (not a device, a
//! FIFO or a folder, wherever a link points), at most a size cap
//! ([`caps`], bytes), UTF-8 ([`read_text`], [`ReadError`]); and paths
//! joined without `..` detours ([`join_clean`]). Called by every loader.

use std::path::Path;

/// Why a file people write could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReadError {
    #[error("{0}")]
    Io(String),
    #[error("it is not a regular file (a folder, a device or a FIFO{0})")]
    NotAFile(String),
    #[error("it is {size} bytes, more than the {cap} bytes such a file may have")]
    TooLarge { size: u64, cap: u64 },
    #[error("it is not UTF-8 text (byte {0})")]
    NotUtf8(usize),
}

/// Size caps for the files people write.
pub mod caps {
    /// Show, figure, animation, perception, camera and scenario files.
    pub const YAML_BYTES: u64 = 1 << 20;
    /// A calibration file (thousands of samples).
    pub const CALIBRATION_BYTES: u64 = 16 << 20;
    /// A Rhai script or module.
    pub const SCRIPT_BYTES: u64 = 256 << 10;
    /// A CSV of measurements or frames.
    pub const CSV_BYTES: u64 = 256 << 20;
}

/// `dir` joined with `rel`, with `.` and `name/..` taken out, so messages
/// name `shows/animations/x.yaml` rather than `shows/../shows/animations/x.yaml`;
/// the path as joined if the shorter one would name another file (a link
/// on the way).
pub fn join_clean(dir: &Path, rel: impl AsRef<Path>) -> std::path::PathBuf {
    use std::path::Component;
    let joined = dir.join(rel);
    let mut out = std::path::PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.as_os_str().is_empty() {
        return joined;
    }
    let same = match (std::fs::canonicalize(&joined), std::fs::canonicalize(&out)) {
        (Ok(a), Ok(b)) => a == b,
        (Err(_), Err(_)) => true,
        _ => false,
    };
    if same { out } else { joined }
}

/// Reads a text file of at most `cap` bytes. Links are followed, but what
/// they lead to must be a regular file: `/dev/zero` or a FIFO is refused
/// before a byte is read (reading one would never end).
pub fn read_text(path: &Path, cap: u64) -> Result<String, ReadError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| ReadError::Io(e.to_string()))?;
    if !meta.is_file() {
        let target = std::fs::canonicalize(path)
            .ok()
            .filter(|t| t != path)
            .map(|t| format!(": it leads to {}", t.display()))
            .unwrap_or_default();
        return Err(ReadError::NotAFile(target));
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            cap,
        });
    }
    let file = open_regular(path)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the two looks: never read past the cap.
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(ReadError::TooLarge {
            size: bytes.len() as u64,
            cap,
        });
    }
    String::from_utf8(bytes).map_err(|e| ReadError::NotUtf8(e.utf8_error().valid_up_to()))
}

/// Opens a regular file of at most `cap` bytes for reading line by line
/// (CSV files): the same checks as [`read_text`], and reading stops at the
/// cap whatever the file does meanwhile.
pub fn open_capped(path: &Path, cap: u64) -> Result<std::io::Take<std::fs::File>, ReadError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| ReadError::Io(e.to_string()))?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile(String::new()));
    }
    if meta.len() > cap {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            cap,
        });
    }
    let file = open_regular(path)?;
    Ok(file.take(cap))
}

/// Opens `path` for reading without waiting, and checks that what was
/// opened is a regular file: a file swapped for a FIFO after the first look
/// would otherwise block the open.
pub(super) fn open_regular(path: &Path) -> Result<std::fs::File, ReadError> {
    use std::os::unix::fs::OpenOptionsExt;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| ReadError::Io(e.to_string()))?;
    match file.metadata() {
        Ok(m) if m.is_file() => Ok(file),
        Ok(_) => Err(ReadError::NotAFile(String::new())),
        Err(e) => Err(ReadError::Io(e.to_string())),
    }
}
