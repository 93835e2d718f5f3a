//! The EPN dataset layout (EMG-EPN-612, EMG-IMU-EPN-100 and the myo-readings conversion):
//! reading a per-user JSON file, turning its samples into session files and back.
//!
//! A user file holds `userInfo.name` and up to three maps of samples: `trainingSamples`,
//! `testingSamples` (keys `idx_N`) and `synchronizationGesture` (keys `sampleN` or `idx_N`,
//! all waveOut). A sample has `gestureName`, `emg.ch1..ch8` (raw/128), and optionally
//! `groundTruth` (0/1 per point), `groundTruthIndex` (1-based begin, end),
//! `startPointforGestureExecution`, `quaternion` (`quaternionN: [w,x,y,z]` at 50 Hz),
//! `gyroscope` and `accelerometer` (`{x, y, z}` arrays). Missing IMU is allowed: the sample's
//! `imu` is then empty and its frames flag the quaternion channels absent.

use super::format::{Record, SessionHeader};
use super::labels::{labels_path, read_labels, write_labels, Label};
use super::reader::{describe_json_error, read_session, TimedFrame};
use super::writer::SessionWriter;
use super::{check_size, write_atomically, ImuKind, SessionError};
use crate::gesture::Gesture;
use crate::signal::{hold_imu_onto_emg, Frame, ImuSample, EMG_CHANNELS, EMG_RATE_HZ, IMU_RATE_HZ};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod export;
mod import;

pub use export::{export_epn, EXPORT_CONTEXT_S, EXPORT_TESTING_EVERY};
pub use import::{import_epn, join_epn, session_from_epn_sample};

/// Largest EPN JSON file accepted: 512 MiB (real per-user files are tens of MB).
pub const MAX_EPN_BYTES: u64 = 512 << 20;

/// Which part of a user file a sample belongs to (also `--split`, by its short name or JSON
/// key, as [`Split::parse`] reads them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, clap::ValueEnum)]
pub enum Split {
    /// `trainingSamples`.
    #[value(alias = "trainingSamples")]
    Training,
    /// `testingSamples`.
    #[value(alias = "testingSamples")]
    Testing,
    /// `synchronizationGesture`.
    #[value(alias = "synchronizationGesture")]
    Sync,
}

impl Split {
    /// All splits in file order.
    pub const ALL: [Split; 3] = [Split::Training, Split::Testing, Split::Sync];

    /// The JSON key of this split.
    pub fn key(self) -> &'static str {
        match self {
            Split::Training => "trainingSamples",
            Split::Testing => "testingSamples",
            Split::Sync => "synchronizationGesture",
        }
    }

    /// Short name used in file names and on the command line: training, testing, sync.
    pub fn short(self) -> &'static str {
        match self {
            Split::Training => "training",
            Split::Testing => "testing",
            Split::Sync => "sync",
        }
    }

    /// Parses a short name or the JSON key.
    pub fn parse(s: &str) -> Option<Split> {
        Split::ALL
            .into_iter()
            .find(|sp| sp.short().eq_ignore_ascii_case(s) || sp.key().eq_ignore_ascii_case(s))
    }
}

/// One recording of one gesture.
#[derive(Debug, Clone, PartialEq)]
pub struct EpnSample {
    /// Its key in the file, e.g. `idx_12` or `sample3`.
    pub id: String,
    /// The split it came from.
    pub split: Split,
    /// The gesture performed; `None` where the file hides it (EPN testing users).
    pub gesture: Option<Gesture>,
    /// EMG, raw/128, one row of 8 channels per 200 Hz point.
    pub emg: Vec<[f32; EMG_CHANNELS]>,
    /// IMU at 50 Hz, empty when the file has none.
    pub imu: Vec<ImuSample>,
    /// 1 where the gesture is, per EMG point; `None` for noGesture or hidden labels.
    pub ground_truth: Option<Vec<bool>>,
    /// `groundTruthIndex` as written (1-based begin, end), when present.
    pub ground_truth_index: Option<[usize; 2]>,
    /// `startPointforGestureExecution` (1-based), when present.
    pub start_point: Option<usize>,
}

impl EpnSample {
    /// The sample as pipeline frames: EMG with the IMU quaternion held onto each point.
    pub fn frames(&self) -> Vec<Frame> {
        let held = hold_imu_onto_emg(self.emg.len(), self.imu.len(), EMG_RATE_HZ, IMU_RATE_HZ);
        self.emg
            .iter()
            .enumerate()
            .map(|(i, emg)| match held.get(i) {
                Some(&j) => Frame {
                    emg: *emg,
                    quat: self.imu[j].quat.map(|v| v as f32),
                    imu_present: true,
                },
                None => Frame {
                    emg: *emg,
                    quat: [0.0; 4],
                    imu_present: false,
                },
            })
            .collect()
    }

    /// Whether this sample carries IMU data.
    pub fn has_imu(&self) -> bool {
        !self.imu.is_empty()
    }
}

/// One user's file.
#[derive(Debug, Clone, PartialEq)]
pub struct EpnUser {
    /// The file it was read from.
    pub path: PathBuf,
    /// `userInfo.name` (or the file stem when absent).
    pub name: String,
    /// `generalInfo` as found, carried through export.
    pub general_info: Value,
    /// `userInfo` as found, carried through export.
    pub user_info: Value,
    /// All samples, splits in file order, each split in numeric key order.
    pub samples: Vec<EpnSample>,
}

impl EpnUser {
    /// The samples of one split.
    pub fn split(&self, split: Split) -> impl Iterator<Item = &EpnSample> {
        self.samples.iter().filter(move |s| s.split == split)
    }

    /// Finds a sample by `ID` (first match in training, testing, sync order) or `SPLIT/ID`.
    pub fn find(&self, spec: &str) -> Option<&EpnSample> {
        let (split, id) = match spec.split_once('/') {
            Some((sp, id)) => (Some(Split::parse(sp)?), id),
            None => (None, spec),
        };
        self.samples
            .iter()
            .find(|s| s.id == id && split.is_none_or(|sp| sp == s.split))
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawQuaternions {
    Keyed(BTreeMap<String, Vec<f64>>),
    Columns {
        w: Vec<f64>,
        x: Vec<f64>,
        y: Vec<f64>,
        z: Vec<f64>,
    },
}

#[derive(Deserialize)]
struct RawXyz {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawBit {
    Bool(bool),
    Num(f64),
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct RawSample {
    gesture_name: Option<String>,
    emg: Option<BTreeMap<String, Vec<f64>>>,
    quaternion: Option<RawQuaternions>,
    gyroscope: Option<RawXyz>,
    accelerometer: Option<RawXyz>,
    ground_truth: Option<Vec<RawBit>>,
    ground_truth_index: Option<Vec<f64>>,
    #[serde(rename = "startPointforGestureExecution")]
    start_point: Option<f64>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct RawUser {
    general_info: Option<Value>,
    user_info: Option<Value>,
    training_samples: Option<BTreeMap<String, RawSample>>,
    testing_samples: Option<BTreeMap<String, RawSample>>,
    synchronization_gesture: Option<BTreeMap<String, RawSample>>,
}

/// The number at the end of a key (`idx_12` → 12), for ordering keys as the dataset does.
fn key_number(key: &str) -> u64 {
    let digits: String = key
        .chars()
        .rev()
        .take_while(char::is_ascii_digit)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    digits.parse().unwrap_or(u64::MAX)
}

fn sorted_entries<T>(map: BTreeMap<String, T>) -> Vec<(String, T)> {
    let mut v: Vec<(String, T)> = map.into_iter().collect();
    v.sort_by(|a, b| key_number(&a.0).cmp(&key_number(&b.0)).then(a.0.cmp(&b.0)));
    v
}

/// Reads and checks a per-user EPN JSON file, parsing it once.
pub fn read_epn(path: &Path) -> Result<EpnUser, SessionError> {
    check_size(path, MAX_EPN_BYTES)?;
    let bytes = std::fs::read(path).map_err(|e| SessionError::io(path, e))?;
    read_epn_bytes(path, &bytes)
}

/// Reads an EPN user file already in memory (bundled data); `path` names it in messages.
pub fn read_epn_bytes(path: &Path, bytes: &[u8]) -> Result<EpnUser, SessionError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(SessionError::file(path, "empty: no EPN JSON in it"));
    }
    let raw: RawUser = serde_json::from_slice(bytes).map_err(|e| {
        SessionError::file(
            path,
            format!(
                "not an EPN user file: {} at line {}",
                describe_json_error(&e),
                e.line()
            ),
        )
    })?;
    let user_info = raw.user_info.unwrap_or(Value::Null);
    let name = user_info
        .get("name")
        .and_then(|n| match n {
            Value::String(s) => Some(s.clone()),
            Value::Number(x) => Some(x.to_string()),
            _ => None,
        })
        .unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
    let mut samples = Vec::new();
    for (split, map) in [
        (Split::Training, raw.training_samples),
        (Split::Testing, raw.testing_samples),
        (Split::Sync, raw.synchronization_gesture),
    ] {
        for (id, s) in sorted_entries(map.unwrap_or_default()) {
            let sample = convert_sample(split, &id, s)
                .map_err(|msg| SessionError::file(path, format!("{}/{id}: {msg}", split.key())))?;
            samples.push(sample);
        }
    }
    if samples.is_empty() {
        return Err(SessionError::file(
            path,
            "no samples: none of trainingSamples, testingSamples, synchronizationGesture holds any",
        ));
    }
    Ok(EpnUser {
        path: path.to_path_buf(),
        name,
        general_info: raw.general_info.unwrap_or(Value::Null),
        user_info,
        samples,
    })
}

fn convert_sample(split: Split, id: &str, s: RawSample) -> Result<EpnSample, String> {
    let gesture = match (&s.gesture_name, split) {
        (Some(n), _) => Some(n.parse::<Gesture>().map_err(|e| e.to_string())?),
        (None, Split::Sync) => Some(Gesture::WaveOut),
        (None, _) => None,
    };
    let emg_map = s.emg.ok_or("no emg field")?;
    let mut channels = Vec::with_capacity(EMG_CHANNELS);
    for c in 1..=EMG_CHANNELS {
        let ch = emg_map
            .get(&format!("ch{c}"))
            .ok_or_else(|| format!("emg has no ch{c} (an armband has 8 channels)"))?;
        channels.push(ch);
    }
    if let Some(extra) = emg_map.keys().find(|k| key_number(k) > EMG_CHANNELS as u64) {
        return Err(format!(
            "emg has an extra channel {extra} (expected ch1..ch8)"
        ));
    }
    let len = channels[0].len();
    if len == 0 {
        return Err("emg channels are empty".into());
    }
    if let Some((c, ch)) = channels.iter().enumerate().find(|(_, ch)| ch.len() != len) {
        return Err(format!(
            "emg ch{} has {} points but ch1 has {len}",
            c + 1,
            ch.len()
        ));
    }
    let mut emg = vec![[0.0f32; EMG_CHANNELS]; len];
    for (c, ch) in channels.iter().enumerate() {
        for (i, &v) in ch.iter().enumerate() {
            if !v.is_finite() || !(-1.0..=1.0).contains(&v) {
                return Err(format!(
                    "emg ch{} point {} is {v}, outside the raw/128 range [-1, 1]",
                    c + 1,
                    i + 1
                ));
            }
            emg[i][c] = v as f32;
        }
    }
    let imu = convert_imu(s.quaternion, s.gyroscope, s.accelerometer)?;
    let ground_truth = match s.ground_truth {
        None => None,
        Some(bits) => {
            if bits.len() != len {
                return Err(format!(
                    "groundTruth has {} points but emg has {len}",
                    bits.len()
                ));
            }
            let mut gt = Vec::with_capacity(len);
            for (i, b) in bits.into_iter().enumerate() {
                gt.push(match b {
                    RawBit::Bool(b) => b,
                    RawBit::Num(0.0) => false,
                    RawBit::Num(1.0) => true,
                    RawBit::Num(x) => {
                        return Err(format!("groundTruth point {} is {x}, not 0 or 1", i + 1))
                    }
                });
            }
            Some(gt)
        }
    };
    let as_index = |x: f64, what: &str| -> Result<usize, String> {
        if x.is_finite() && x >= 1.0 && x.fract() == 0.0 && x <= len as f64 {
            Ok(x as usize)
        } else {
            Err(format!("{what} {x} is not a point index in 1..={len}"))
        }
    };
    let ground_truth_index = match s.ground_truth_index {
        None => None,
        Some(v) if v.len() == 2 => {
            let b = as_index(v[0], "groundTruthIndex begin")?;
            let e = as_index(v[1], "groundTruthIndex end")?;
            if e < b {
                return Err(format!("groundTruthIndex [{b}, {e}] ends before it begins"));
            }
            Some([b, e])
        }
        Some(v) => {
            return Err(format!(
                "groundTruthIndex has {} values, expected [begin, end]",
                v.len()
            ))
        }
    };
    let start_point = s
        .start_point
        .map(|x| as_index(x, "startPointforGestureExecution"))
        .transpose()?;
    Ok(EpnSample {
        id: id.to_string(),
        split,
        gesture,
        emg,
        imu,
        ground_truth,
        ground_truth_index,
        start_point,
    })
}

fn convert_imu(
    quaternion: Option<RawQuaternions>,
    gyro: Option<RawXyz>,
    accel: Option<RawXyz>,
) -> Result<Vec<ImuSample>, String> {
    let quats: Vec<[f64; 4]> = match quaternion {
        None => return Ok(Vec::new()),
        Some(RawQuaternions::Keyed(map)) => {
            let mut out = Vec::with_capacity(map.len());
            for (k, q) in sorted_entries(map) {
                let q: [f64; 4] = q.try_into().map_err(|v: Vec<f64>| {
                    format!("quaternion {k} has {} values, not 4", v.len())
                })?;
                out.push(q);
            }
            out
        }
        Some(RawQuaternions::Columns { w, x, y, z }) => {
            if !(w.len() == x.len() && x.len() == y.len() && y.len() == z.len()) {
                return Err("quaternion w, x, y, z have different lengths".into());
            }
            (0..w.len()).map(|i| [w[i], x[i], y[i], z[i]]).collect()
        }
    };
    let n = quats.len();
    let xyz = |r: Option<RawXyz>, what: &str, max: f64| -> Result<Vec<[f64; 3]>, String> {
        let Some(r) = r else {
            return Ok(vec![[0.0; 3]; n]);
        };
        if r.x.len() != n || r.y.len() != n || r.z.len() != n {
            return Err(format!(
                "{what} has {}/{}/{} points but quaternion has {n}",
                r.x.len(),
                r.y.len(),
                r.z.len()
            ));
        }
        let v: Vec<[f64; 3]> = (0..n).map(|i| [r.x[i], r.y[i], r.z[i]]).collect();
        if let Some(bad) = v.iter().flatten().find(|x| !x.is_finite() || x.abs() > max) {
            return Err(format!("{what} value {bad:e} is not finite within ±{max}"));
        }
        Ok(v)
    };
    let g = xyz(gyro, "gyroscope", 4000.0)?;
    let a = xyz(accel, "accelerometer", 16.0)?;
    if let Some((i, q)) = quats
        .iter()
        .enumerate()
        .find(|(_, q)| q.iter().any(|v| !v.is_finite() || v.abs() > 1.01))
    {
        return Err(format!(
            "quaternion{} {q:?} is not a unit quaternion",
            i + 1
        ));
    }
    Ok((0..n)
        .map(|i| ImuSample {
            quat: quats[i],
            accel_g: a[i],
            gyro_dps: g[i],
        })
        .collect())
}
