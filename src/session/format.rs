//! The records of a session file and its header.

use crate::gesture::Gesture;
use crate::signal::EMG_CHANNELS;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `format` field every session header carries.
pub const FORMAT_NAME: &str = "myopilot-session";
/// The newest format version this build writes and fully understands.
pub const FORMAT_VERSION: u32 = 1;

/// Where the orientation channels of a session came from, so nobody mistakes one for another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ImuKind {
    /// Measured by the armband.
    Real,
    /// Not recorded: the quaternion channels are zero and flagged absent.
    #[default]
    None,
    /// Made up (demo sessions built from EMG-only data); never train on it as if it were real.
    Synthetic,
}

/// The armband (or other device) a session came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DeviceInfo {
    /// Model name, e.g. "Myo Armband".
    pub name: String,
    /// Bluetooth address, when recorded live.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mac: Option<String>,
    /// Firmware version string, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub firmware: Option<String>,
}

/// First line of a session file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionHeader {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Format version that wrote the file; newer versions are read with unknown records skipped.
    pub version: u32,
    /// The device recorded.
    pub device: DeviceInfo,
    /// The user (profile name), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user: Option<String>,
    /// Nominal EMG rate in Hz (200 for the Myo).
    pub emg_rate_hz: f64,
    /// Nominal IMU rate in Hz (50 for the Myo).
    pub imu_rate_hz: f64,
    /// Wall-clock start, RFC 3339 UTC. Record times `t` count seconds from here.
    pub start_time: String,
    /// Where the IMU channels came from.
    #[serde(default)]
    pub imu: ImuKind,
    /// Provenance, e.g. `{"kind": "epn", "split": "training", "sample": "idx_3", ...}` for an
    /// imported EPN sample. Free-form so other importers can add their own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<serde_json::Value>,
}

impl SessionHeader {
    /// A version-[`FORMAT_VERSION`] header for a Myo recording starting now.
    pub fn new_myo(user: Option<String>, imu: ImuKind) -> SessionHeader {
        SessionHeader {
            format: FORMAT_NAME.to_string(),
            version: FORMAT_VERSION,
            device: DeviceInfo {
                name: "Myo Armband".to_string(),
                mac: None,
                firmware: None,
            },
            user,
            emg_rate_hz: crate::signal::EMG_RATE_HZ,
            imu_rate_hz: crate::signal::IMU_RATE_HZ,
            start_time: super::rfc3339_utc_now(),
            imu,
            source: None,
        }
    }

    /// Checks the values a reader relies on; the message says which field is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.format != FORMAT_NAME {
            return Err(format!(
                "header format is {:?}, not {FORMAT_NAME:?}",
                self.format
            ));
        }
        if self.version == 0 {
            return Err("header version 0 does not exist".into());
        }
        for (name, v) in [
            ("emg_rate_hz", self.emg_rate_hz),
            ("imu_rate_hz", self.imu_rate_hz),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 100_000.0) {
                return Err(format!(
                    "header {name} = {v} is not a rate in (0, 100000] Hz"
                ));
            }
        }
        Ok(())
    }
}

/// The header as it sits on the first line: the header's fields plus `"type": "header"`.
#[derive(Serialize, Deserialize)]
pub(crate) struct HeaderLine {
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(flatten)]
    pub header: SessionHeader,
}

/// One line of a session after the header. Every record carries `t`, seconds since the session
/// started (non-negative, never decreasing down the file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Record {
    /// One BLE EMG notification: one or two frames of 8 raw int8 readings (the armband's own
    /// values; divide by 128 for the pipeline). `t` is the arrival time of the notification,
    /// which is the time of its last frame; earlier frames are 1/emg_rate before.
    Emg {
        /// Seconds since the start.
        t: f64,
        /// 1 or 2 frames of raw readings.
        frames: Vec<[i8; EMG_CHANNELS]>,
    },
    /// One IMU sample in physical units.
    Imu {
        /// Seconds since the start.
        t: f64,
        /// Orientation quaternion (w, x, y, z).
        quat: [f64; 4],
        /// Accelerometer, g.
        #[serde(default)]
        accel_g: [f64; 3],
        /// Gyroscope, degrees per second.
        #[serde(default)]
        gyro_dps: [f64; 3],
    },
    /// Battery level reading.
    Battery {
        /// Seconds since the start.
        t: f64,
        /// Charge in percent, 0..=100.
        percent: u8,
    },
    /// The agent's output for one window.
    Prediction {
        /// Seconds since the start (the window's last frame).
        t: f64,
        /// The greedy gesture.
        gesture: Gesture,
        /// The six Q-values in gesture-index order.
        q: [f32; 6],
    },
    /// A recognised gesture event from the streaming recognizer.
    Gesture {
        /// Seconds since the start.
        t: f64,
        /// What was recognised.
        gesture: Gesture,
        /// Confidence in [0, 1].
        confidence: f32,
    },
    /// A command sent to a platform.
    Command {
        /// Seconds since the start.
        t: f64,
        /// Platform name, e.g. "heli-sim".
        platform: String,
        /// Whether the console was armed (a disarmed console sends only safe commands).
        #[serde(default)]
        armed: bool,
        /// Setpoint values by name with units in the name, e.g. `travel_deg`.
        setpoint: BTreeMap<String, f64>,
    },
    /// Telemetry returned by a platform.
    Telemetry {
        /// Seconds since the start.
        t: f64,
        /// Platform name.
        platform: String,
        /// Values by name with units in the name.
        values: BTreeMap<String, f64>,
    },
    /// A control-mode change, e.g. "gesture" → "imu".
    Mode {
        /// Seconds since the start.
        t: f64,
        /// The new mode.
        mode: String,
    },
    /// Link quality measured by the live armband's driver (about once a second while
    /// recording), so a session says whether it lost data.
    Rates {
        /// Seconds since the start.
        t: f64,
        /// EMG frames per second over the last 2 s.
        emg_hz: f64,
        /// IMU samples per second over the last 2 s.
        imu_hz: f64,
        /// Pauses between EMG notifications over 50 ms so far.
        gaps: u64,
        /// EMG frames lost so far, estimated from timing (no sequence numbers on the wire).
        lost_frames: u64,
    },
    /// A free-text note (connection events, operator remarks).
    Note {
        /// Seconds since the start.
        t: f64,
        /// The note.
        text: String,
    },
    /// A record type from a newer version: skipped with a warning.
    #[serde(other)]
    Unknown,
}

impl Record {
    /// Sets the record's time, seconds (a record without one is left as it is).
    pub fn set_t(&mut self, to: f64) {
        match self {
            Record::Emg { t, .. }
            | Record::Imu { t, .. }
            | Record::Prediction { t, .. }
            | Record::Gesture { t, .. }
            | Record::Command { t, .. }
            | Record::Telemetry { t, .. }
            | Record::Mode { t, .. }
            | Record::Note { t, .. }
            | Record::Rates { t, .. }
            | Record::Battery { t, .. } => *t = to,
            Record::Unknown => {}
        }
    }

    /// The record's time in seconds, or `None` for [`Record::Unknown`].
    pub fn t(&self) -> Option<f64> {
        match self {
            Record::Emg { t, .. }
            | Record::Imu { t, .. }
            | Record::Battery { t, .. }
            | Record::Prediction { t, .. }
            | Record::Gesture { t, .. }
            | Record::Command { t, .. }
            | Record::Telemetry { t, .. }
            | Record::Mode { t, .. }
            | Record::Rates { t, .. }
            | Record::Note { t, .. } => Some(*t),
            Record::Unknown => None,
        }
    }

    /// The `type` name as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            Record::Emg { .. } => "emg",
            Record::Imu { .. } => "imu",
            Record::Battery { .. } => "battery",
            Record::Prediction { .. } => "prediction",
            Record::Gesture { .. } => "gesture",
            Record::Command { .. } => "command",
            Record::Telemetry { .. } => "telemetry",
            Record::Mode { .. } => "mode",
            Record::Rates { .. } => "rates",
            Record::Note { .. } => "note",
            Record::Unknown => "unknown",
        }
    }

    /// Checks values JSON can carry but a session must not: times that are not finite or are
    /// negative, frame counts other than 1–2, non-finite or out-of-range floats.
    pub fn validate(&self) -> Result<(), String> {
        let Some(t) = self.t() else { return Ok(()) };
        if !t.is_finite() || !(0.0..=1.0e7).contains(&t) {
            return Err(format!("time {t} s is not in [0, 1e7] s"));
        }
        let finite = |name: &str, vs: &[f64], max: f64| -> Result<(), String> {
            match vs.iter().find(|v| !v.is_finite() || v.abs() > max) {
                Some(v) => Err(format!("{name} value {v:e} is not finite within ±{max}")),
                None => Ok(()),
            }
        };
        match self {
            Record::Emg { frames, .. } if frames.is_empty() || frames.len() > 2 => Err(format!(
                "an emg record holds 1 or 2 frames, this one {}",
                frames.len()
            )),
            Record::Imu {
                quat,
                accel_g,
                gyro_dps,
                ..
            } => {
                finite("quat", quat, 1.01)?;
                finite("accel_g", accel_g, 16.0)?;
                finite("gyro_dps", gyro_dps, 4000.0)
            }
            Record::Battery { percent, .. } if *percent > 100 => {
                Err(format!("battery {percent} % is above 100"))
            }
            Record::Prediction { q, .. } => {
                let q: Vec<f64> = q.iter().map(|&v| f64::from(v)).collect();
                finite("q", &q, 1e9)
            }
            Record::Gesture { confidence, .. } if !(0.0..=1.0).contains(confidence) => {
                Err(format!("confidence {confidence} is not in [0, 1]"))
            }
            Record::Command { setpoint: m, .. } | Record::Telemetry { values: m, .. } => {
                let vs: Vec<f64> = m.values().copied().collect();
                finite("setpoint/telemetry", &vs, 1e9)
            }
            Record::Rates { emg_hz, imu_hz, .. } => finite("rates", &[*emg_hz, *imu_hz], 1e6),
            _ => Ok(()),
        }
    }
}
