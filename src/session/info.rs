//! `session info`: what a session holds, measured from its timestamps.

use super::format::Record;
use super::reader::Session;
use serde::Serialize;
use std::collections::BTreeMap;

/// A pause in the EMG stream longer than expected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeGap {
    /// Time of the last EMG record before the gap, seconds.
    pub after_s: f64,
    /// Length of the gap, seconds.
    pub length_s: f64,
}

/// Summary of a session, measured from its timestamps (not taken from the header's claims).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionInfo {
    /// Time from the first record to the last, seconds.
    pub duration_s: f64,
    /// EMG frames in the file.
    pub emg_frames: usize,
    /// EMG frames per second measured over the EMG span (`None` with fewer than two records).
    pub emg_rate_hz: Option<f64>,
    /// IMU samples in the file.
    pub imu_samples: usize,
    /// IMU samples per second measured over the IMU span.
    pub imu_rate_hz: Option<f64>,
    /// Records per type.
    pub counts: BTreeMap<String, usize>,
    /// EMG gaps longer than 2.5 × the nominal interval between records.
    pub gaps: Vec<TimeGap>,
    /// The reader's warnings (torn tail, skipped records).
    pub warnings: Vec<String>,
}

impl SessionInfo {
    /// Measures a session.
    pub fn of(session: &Session) -> SessionInfo {
        let mut counts = BTreeMap::new();
        let (mut first, mut last) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut emg_times = Vec::new();
        let mut emg_frames = 0usize;
        let mut frames_after_first = 0usize;
        let mut imu_times = Vec::new();
        for r in &session.records {
            *counts.entry(r.kind().to_string()).or_insert(0) += 1;
            if let Some(t) = r.t() {
                first = first.min(t);
                last = last.max(t);
            }
            match r {
                Record::Emg { t, frames } => {
                    if !emg_times.is_empty() {
                        frames_after_first += frames.len();
                    }
                    emg_frames += frames.len();
                    emg_times.push(*t);
                }
                Record::Imu { t, .. } => imu_times.push(*t),
                _ => {}
            }
        }
        let rate = |times: &[f64], items: usize| -> Option<f64> {
            let span = times.last()? - times.first()?;
            (times.len() >= 2 && span > 0.0).then(|| items as f64 / span)
        };
        // Nominal spacing of EMG records: frames per record / rate.
        let per_record = if emg_times.is_empty() {
            2.0
        } else {
            emg_frames as f64 / emg_times.len() as f64
        };
        let nominal = per_record / session.header.emg_rate_hz;
        let gaps = emg_times
            .windows(2)
            .filter(|w| w[1] - w[0] > 2.5 * nominal)
            .map(|w| TimeGap {
                after_s: w[0],
                length_s: w[1] - w[0],
            })
            .collect();
        SessionInfo {
            duration_s: if last >= first { last - first } else { 0.0 },
            emg_frames,
            emg_rate_hz: rate(&emg_times, frames_after_first),
            imu_samples: imu_times.len(),
            imu_rate_hz: rate(&imu_times, imu_times.len().saturating_sub(1)),
            counts,
            gaps,
            warnings: session.warnings.clone(),
        }
    }
}
