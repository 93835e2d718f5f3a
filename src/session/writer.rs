//! The crash-safe session recorder.

use super::format::{HeaderLine, Record, SessionHeader};
use super::SessionError;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The writer pushes buffered records to the OS at least this often (in milliseconds) while
/// records keep coming, and on every [`SessionWriter::tick`] past it, so a crash loses at most
/// this much.
pub const FLUSH_INTERVAL_MS: u64 = 100;

/// Appends records to a new session file, one whole JSON line each.
///
/// Lines are written whole, so a crash can only tear the last one, which the reader drops with a
/// warning. The header is flushed on creation; records are flushed when [`FLUSH_INTERVAL_MS`]
/// has passed since the last flush (checked on every append and every `tick`), on
/// [`finish`](SessionWriter::finish) and on drop.
#[derive(Debug)]
pub struct SessionWriter {
    path: PathBuf,
    out: BufWriter<File>,
    last_flush: Instant,
    pending: bool,
    last_t: f64,
    written: u64,
    line: String,
}

impl SessionWriter {
    /// Creates `path` (which must not exist yet: a recording is never overwritten) and writes
    /// the header.
    pub fn create(path: &Path, header: &SessionHeader) -> Result<SessionWriter, SessionError> {
        header
            .validate()
            .map_err(|msg| SessionError::file(path, msg))?;
        if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| SessionError::io(dir, e))?;
        }
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|e| SessionError::io(path, e))?;
        let mut w = SessionWriter {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 16, file),
            last_flush: Instant::now(),
            pending: false,
            last_t: 0.0,
            written: 0,
            line: String::with_capacity(256),
        };
        let line = serde_json::to_string(&HeaderLine {
            kind: "header".into(),
            header: header.clone(),
        })
        .map_err(|e| SessionError::file(path, e.to_string()))?;
        w.out
            .write_all(line.as_bytes())
            .and_then(|_| w.out.write_all(b"\n"))
            .and_then(|_| w.out.flush())
            .map_err(|e| SessionError::io(path, e))?;
        Ok(w)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Records appended so far.
    pub fn records_written(&self) -> u64 {
        self.written
    }

    /// Appends one record. Refuses (and writes nothing for) a record that fails
    /// [`Record::validate`], goes back in time, or is [`Record::Unknown`].
    pub fn append(&mut self, record: &Record) -> Result<(), SessionError> {
        let t = record
            .t()
            .ok_or_else(|| SessionError::file(&self.path, "cannot write an unknown record"))?;
        record
            .validate()
            .map_err(|msg| SessionError::file(&self.path, format!("refused record: {msg}")))?;
        if t + 1e-9 < self.last_t {
            return Err(SessionError::file(
                &self.path,
                format!(
                    "refused record: time {t} s is before the last one written ({} s)",
                    self.last_t
                ),
            ));
        }
        self.line.clear();
        // Serialising a validated record into a String cannot fail.
        let json = serde_json::to_string(record)
            .map_err(|e| SessionError::file(&self.path, e.to_string()))?;
        self.line.push_str(&json);
        self.line.push('\n');
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| SessionError::io(&self.path, e))?;
        self.last_t = self.last_t.max(t);
        self.written += 1;
        self.pending = true;
        self.tick()
    }

    /// Flushes if records are waiting and [`FLUSH_INTERVAL_MS`] has passed since the last flush.
    /// Call it from the console's tick so an idle stream is still flushed on time.
    pub fn tick(&mut self) -> Result<(), SessionError> {
        if self.pending && self.last_flush.elapsed() >= Duration::from_millis(FLUSH_INTERVAL_MS) {
            self.flush()?;
        }
        Ok(())
    }

    /// Pushes everything buffered to the OS now.
    pub fn flush(&mut self) -> Result<(), SessionError> {
        self.out
            .flush()
            .map_err(|e| SessionError::io(&self.path, e))?;
        self.pending = false;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Flushes and syncs the file to disk, ending the recording.
    pub fn finish(mut self) -> Result<PathBuf, SessionError> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(|e| SessionError::io(&self.path, e))?;
        Ok(self.path.clone())
    }
}

impl Drop for SessionWriter {
    fn drop(&mut self) {
        // Best effort: an error here has nowhere to go, and the reader copes with a torn tail.
        let _ = self.out.flush();
    }
}
