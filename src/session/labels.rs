//! The sidecar labels file: annotated time spans of a session, `<name>.labels.jsonl`.
//!
//! Labels are small and edited (added, changed, deleted), so the sidecar is rewritten whole,
//! atomically, on every save; the session file itself is never touched.

use super::reader::describe_json_error;
use super::{check_size, write_atomically, SessionError};
use crate::gesture::Gesture;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One labelled span of a session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// Start of the span, seconds since the session started.
    pub start_s: f64,
    /// End of the span (exclusive), seconds since the session started.
    pub end_s: f64,
    /// The gesture performed during the span.
    pub gesture: Gesture,
    /// Free-text note.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

impl Label {
    fn validate(&self) -> Result<(), String> {
        if !(self.start_s.is_finite() && self.end_s.is_finite()) {
            return Err("label times must be finite".into());
        }
        if self.start_s < 0.0 || self.end_s <= self.start_s {
            return Err(format!(
                "label span {}..{} s is empty or negative",
                self.start_s, self.end_s
            ));
        }
        Ok(())
    }
}

/// The sidecar path of a session: `x.jsonl` → `x.labels.jsonl`.
pub fn labels_path(session: &Path) -> PathBuf {
    let stem = session
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    session.with_file_name(format!("{stem}.labels.jsonl"))
}

/// Reads a labels file; a missing file is no labels.
pub fn read_labels(path: &Path) -> Result<Vec<Label>, SessionError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    check_size(path, 64 << 20)?;
    let bytes = std::fs::read(path).map_err(|e| SessionError::io(path, e))?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| SessionError::file(path, format!("not UTF-8 (byte {})", e.valid_up_to())))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let label: Label = serde_json::from_str(line)
            .map_err(|e| SessionError::line(path, i + 1, describe_json_error(&e)))?;
        label
            .validate()
            .map_err(|m| SessionError::line(path, i + 1, m))?;
        out.push(label);
    }
    Ok(out)
}

/// Writes the labels file atomically (sorted by start time).
pub fn write_labels(path: &Path, labels: &[Label]) -> Result<(), SessionError> {
    let mut sorted = labels.to_vec();
    sorted.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    let mut text = String::new();
    for l in &sorted {
        l.validate().map_err(|m| SessionError::file(path, m))?;
        let line = serde_json::to_string(l).map_err(|e| SessionError::file(path, e.to_string()))?;
        text.push_str(&line);
        text.push('\n');
    }
    write_atomically(path, text.as_bytes())
}
