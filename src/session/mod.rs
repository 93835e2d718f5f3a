//! Session files: what the console saw and did, as append-only JSON Lines, plus the sidecar
//! labels file and EPN JSON import/export.
//!
//! Layout of a session file (see `docs/ARCHITECTURE.md`): the first line is a
//! [`SessionHeader`] (`"type": "header"`), every later line one [`Record`] with a time `t` in
//! seconds from the session's start and a `type`. Labels (annotated time spans) live in
//! `<name>.labels.jsonl` beside it, so a recording is never rewritten.

mod epn;
mod format;
mod info;
mod labels;
mod reader;
mod recorder;
mod time;
mod writer;

pub use epn::{
    export_epn, import_epn, join_epn, read_epn, read_epn_bytes, session_from_epn_sample, EpnSample,
    EpnUser, Split, EXPORT_CONTEXT_S, EXPORT_TESTING_EVERY, MAX_EPN_BYTES,
};
pub use format::{DeviceInfo, ImuKind, Record, SessionHeader, FORMAT_NAME, FORMAT_VERSION};
pub use info::{SessionInfo, TimeGap};
pub use labels::{labels_path, read_labels, write_labels, Label};
pub use reader::{read_session, read_session_bytes, Session, TimedFrame, MAX_SESSION_BYTES};
pub use recorder::Recorder;
pub use time::rfc3339_utc_now;
pub use writer::{SessionWriter, FLUSH_INTERVAL_MS};

use std::path::{Path, PathBuf};

/// What can go wrong reading or writing a session, labels or EPN file. Every variant names the
/// file, and where it applies the line, so the one-line message says what and where.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The operating system refused (missing file, permission, disk full).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// One line of a JSON Lines file is wrong.
    #[error("{}: line {line}: {msg}", path.display())]
    Line {
        /// The file concerned.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        msg: String,
    },
    /// The file as a whole is wrong (empty, too large, not the expected format).
    #[error("{}: {msg}", path.display())]
    File {
        /// The file concerned.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
}

impl SessionError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> SessionError {
        SessionError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn file(path: &Path, msg: impl Into<String>) -> SessionError {
        SessionError::File {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }
    pub(crate) fn line(path: &Path, line: usize, msg: impl Into<String>) -> SessionError {
        SessionError::Line {
            path: path.to_path_buf(),
            line,
            msg: msg.into(),
        }
    }
}

/// Refuses files larger than `max` bytes before reading them, with a message in GiB/MiB.
pub(crate) fn check_size(path: &Path, max: u64) -> Result<u64, SessionError> {
    let meta = std::fs::metadata(path).map_err(|e| SessionError::io(path, e))?;
    if meta.is_dir() {
        return Err(SessionError::file(path, "is a directory, not a file"));
    }
    let len = meta.len();
    if len > max {
        return Err(SessionError::file(
            path,
            format!(
                "file is {:.1} GB, larger than the {} MiB this reader accepts",
                len as f64 / 1e9,
                max >> 20
            ),
        ));
    }
    Ok(len)
}

/// Writes `bytes` to `path` atomically ([`crate::atomic::write_atomically`]): a crash leaves
/// either the old file or the new one, never half of one. Labels, EPN exports, profiles and
/// evaluator responses all go through it.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SessionError> {
    crate::atomic::write_atomically(path, bytes).map_err(|e| SessionError::io(&e.path, e.source))
}
