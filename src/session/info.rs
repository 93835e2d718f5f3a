//! `session info`: what a session holds, measured from its timestamps.

use super::format::{ImuKind, Record};
use super::reader::Session;
use serde::Serialize;
use std::collections::BTreeMap;

/// Times in the JSON to the microsecond, rates to the millihertz: the figures a session's
/// timestamps support, without a float's noise (`199.99999999999997`).
const TIME_STEP_S: f64 = 1e-6;
const RATE_STEP_HZ: f64 = 1e-3;

fn rounded(v: f64, step: f64) -> f64 {
    let r = (v / step).round() * step;
    // The shortest decimal of the rounded value: 89.99 rather than 89.99000000000001.
    let digits = (-step.log10()).ceil().max(0.0) as usize;
    format!("{r:.digits$}").parse().unwrap_or(r)
}

fn time_json<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(rounded(*v, TIME_STEP_S))
}

fn rate_json<S: serde::Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => s.serialize_some(&rounded(*v, RATE_STEP_HZ)),
        None => s.serialize_none(),
    }
}

/// A pause in the EMG stream longer than expected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeGap {
    /// Time of the last EMG record before the gap, seconds.
    #[serde(serialize_with = "time_json")]
    pub after_s: f64,
    /// Length of the gap, seconds.
    #[serde(serialize_with = "time_json")]
    pub length_s: f64,
}

/// Summary of a session, measured from its timestamps (not taken from the header's claims).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionInfo {
    /// Time from the first record to the last, seconds.
    #[serde(serialize_with = "time_json")]
    pub duration_s: f64,
    /// EMG frames in the file.
    pub emg_frames: usize,
    /// EMG frames per second measured over the EMG span (`None` with fewer than two records).
    #[serde(serialize_with = "rate_json")]
    pub emg_rate_hz: Option<f64>,
    /// IMU samples in the file.
    pub imu_samples: usize,
    /// IMU samples per second measured over the IMU span.
    #[serde(serialize_with = "rate_json")]
    pub imu_rate_hz: Option<f64>,
    /// Where the header says the orientation channels came from (real, none, synthetic).
    pub imu: ImuKind,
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
            imu: session.header.imu,
            counts,
            gaps,
            warnings: session.warnings.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_figures_are_rounded_to_what_timestamps_support() {
        assert_eq!(rounded(199.99999999999997, RATE_STEP_HZ), 200.0);
        assert_eq!(rounded(49.98765, RATE_STEP_HZ), 49.988);
        assert_eq!(rounded(89.99000000000001, TIME_STEP_S), 89.99);
        assert_eq!(rounded(0.0000004, TIME_STEP_S), 0.0);
        let gap = TimeGap {
            after_s: 1.0000000000000002,
            length_s: 0.30000000000000004,
        };
        assert_eq!(
            serde_json::to_string(&gap).unwrap(),
            r#"{"after_s":1.0,"length_s":0.3}"#
        );
    }
}
