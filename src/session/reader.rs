//! Reading a session file back: header, records, frames.

use super::format::{HeaderLine, Record, SessionHeader, FORMAT_VERSION};
use super::{check_size, SessionError};
use crate::signal::{Frame, ImuSample};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Largest session file the reader accepts: 1 GiB (about 35 hours of armband data).
pub const MAX_SESSION_BYTES: u64 = 1 << 30;

/// A frame with its time in seconds since the session started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedFrame {
    /// Seconds since the session started.
    pub t: f64,
    /// The frame, IMU held onto it.
    pub frame: Frame,
}

/// A whole session file in memory.
#[derive(Debug, Clone)]
pub struct Session {
    /// The file it came from.
    pub path: PathBuf,
    /// Its first line.
    pub header: SessionHeader,
    /// Every readable record after the header, in file order ([`Record::Unknown`] excluded).
    pub records: Vec<Record>,
    /// Things the reader skipped or noticed, one line each (torn tail, unknown record types).
    pub warnings: Vec<String>,
    /// Whether the last line was cut short (a crash mid-write) and dropped.
    pub torn_tail: bool,
}

/// Reads a session file. A torn last line is dropped with a warning, everything before it is
/// kept; unknown record types (from a newer version) are skipped with a warning; anything else
/// wrong is an error naming the file and line.
pub fn read_session(path: &Path) -> Result<Session, SessionError> {
    check_size(path, MAX_SESSION_BYTES)?;
    let file = std::fs::File::open(path).map_err(|e| SessionError::io(path, e))?;
    read_session_from(path, BufReader::with_capacity(1 << 16, file))
}

/// Reads a session held in memory (the bundled demo session); `path` names it in errors.
pub fn read_session_bytes(path: &Path, bytes: &[u8]) -> Result<Session, SessionError> {
    read_session_from(path, bytes)
}

fn read_session_from(path: &Path, mut reader: impl BufRead) -> Result<Session, SessionError> {
    let mut buf = Vec::new();
    let mut line_no = 0usize;
    let mut header: Option<SessionHeader> = None;
    let mut records = Vec::new();
    let mut warnings = Vec::new();
    let mut torn_tail = false;
    let mut last_t = 0.0f64;
    let mut unknown = std::collections::BTreeMap::<String, usize>::new();
    loop {
        buf.clear();
        let n = reader
            .by_ref()
            .take(MAX_SESSION_BYTES)
            .read_until(b'\n', &mut buf)
            .map_err(|e| SessionError::io(path, e))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        let complete = buf.last() == Some(&b'\n');
        let text = match std::str::from_utf8(&buf) {
            Ok(s) => s.trim(),
            Err(_) if !complete => {
                torn_tail = true;
                break;
            }
            Err(e) => {
                return Err(SessionError::line(
                    path,
                    line_no,
                    format!("not UTF-8 text (byte {})", e.valid_up_to()),
                ))
            }
        };
        if text.is_empty() {
            continue;
        }
        if header.is_none() {
            let h = parse_header(path, line_no, text, complete)?;
            if h.version > FORMAT_VERSION {
                warnings.push(format!(
                    "written by a newer myopilot (format {}, this build reads {FORMAT_VERSION}): unknown records are skipped",
                    h.version
                ));
            }
            header = Some(h);
            continue;
        }
        let record: Record = match serde_json::from_str(text) {
            Ok(r) => r,
            Err(_) if !complete => {
                torn_tail = true;
                break;
            }
            Err(e) => return Err(SessionError::line(path, line_no, describe_json_error(&e))),
        };
        if let Record::Unknown = record {
            let kind = serde_json::from_str::<TypeOnly>(text)
                .map(|t| t.kind)
                .unwrap_or_else(|_| "?".into());
            *unknown.entry(kind).or_default() += 1;
            continue;
        }
        record
            .validate()
            .map_err(|msg| SessionError::line(path, line_no, msg))?;
        if let Some(t) = record.t() {
            if t + 1e-9 < last_t {
                return Err(SessionError::line(
                    path,
                    line_no,
                    format!("time {t} s goes backwards (the previous record was at {last_t} s)"),
                ));
            }
            last_t = last_t.max(t);
        }
        records.push(record);
    }
    let Some(header) = header else {
        return Err(SessionError::file(
            path,
            if torn_tail {
                "the header line is incomplete"
            } else {
                "empty: a session file starts with a header line"
            },
        ));
    };
    if torn_tail {
        warnings.push(format!(
            "line {line_no} is cut short (the recording was interrupted); kept the {} records before it",
            records.len()
        ));
    }
    for (kind, count) in unknown {
        warnings.push(format!(
            "skipped {count} record(s) of unknown type {kind:?} (from a newer version?)"
        ));
    }
    Ok(Session {
        path: path.to_path_buf(),
        header,
        records,
        warnings,
        torn_tail,
    })
}

#[derive(serde::Deserialize)]
struct TypeOnly {
    #[serde(rename = "type")]
    kind: String,
}

fn parse_header(
    path: &Path,
    line_no: usize,
    text: &str,
    complete: bool,
) -> Result<SessionHeader, SessionError> {
    if let Ok(TypeOnly { kind }) = serde_json::from_str::<TypeOnly>(text) {
        if kind != "header" {
            return Err(SessionError::line(
                path,
                line_no,
                format!("the first record is of type {kind:?}; a session starts with its header"),
            ));
        }
    }
    let line: HeaderLine = serde_json::from_str(text).map_err(|e| {
        if complete {
            SessionError::line(
                path,
                line_no,
                format!(
                    "not a myopilot session header ({})",
                    describe_json_error(&e)
                ),
            )
        } else {
            SessionError::file(path, "the header line is incomplete")
        }
    })?;
    if line.kind != "header" {
        return Err(SessionError::line(
            path,
            line_no,
            format!(
                "the first record is of type {:?}; a session starts with its header",
                line.kind
            ),
        ));
    }
    line.header
        .validate()
        .map_err(|msg| SessionError::line(path, line_no, msg))?;
    Ok(line.header)
}

/// serde_json's message without its own "at line 1 column N" suffix duplication.
pub(crate) fn describe_json_error(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    match msg.rfind(" at line ") {
        Some(i) => format!("{} (column {})", &msg[..i], e.column()),
        None => msg,
    }
}

impl Session {
    /// The session's EMG frames with their times, the IMU held onto each (the latest IMU record
    /// at or before the frame; none before the first IMU record).
    pub fn frames(&self) -> Vec<TimedFrame> {
        let dt = 1.0 / self.header.emg_rate_hz;
        let imu: Vec<(f64, ImuSample)> = self.imu_samples();
        let mut next_imu = 0usize;
        let mut held: Option<[f64; 4]> = None;
        let mut out = Vec::new();
        for r in &self.records {
            if let Record::Emg { t, frames } = r {
                let n = frames.len();
                for (k, raw) in frames.iter().enumerate() {
                    let ft = t - dt * (n - 1 - k) as f64;
                    while next_imu < imu.len() && imu[next_imu].0 <= ft + 1e-9 {
                        held = Some(imu[next_imu].1.quat);
                        next_imu += 1;
                    }
                    let mut frame = Frame::from_raw_emg(*raw);
                    if let Some(q) = held {
                        frame.quat = q.map(|v| v as f32);
                        frame.imu_present = true;
                    }
                    out.push(TimedFrame { t: ft, frame });
                }
            }
        }
        out
    }

    /// The session's IMU samples with their times.
    pub fn imu_samples(&self) -> Vec<(f64, ImuSample)> {
        self.records
            .iter()
            .filter_map(|r| match r {
                Record::Imu {
                    t,
                    quat,
                    accel_g,
                    gyro_dps,
                } => Some((
                    *t,
                    ImuSample {
                        quat: *quat,
                        accel_g: *accel_g,
                        gyro_dps: *gyro_dps,
                    },
                )),
                _ => None,
            })
            .collect()
    }
}
