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

/// Builds the session records and header of one EPN sample: EMG as raw int8 in 2-frame
/// records (`t` = time of the record's last frame, frame i at i/200 s), IMU at j/50 s, and a
/// header whose `source` names the user, split, sample and gesture.
pub fn session_from_epn_sample(
    user: &EpnUser,
    sample: &EpnSample,
) -> Result<(SessionHeader, Vec<Record>, Vec<Label>), String> {
    let mut records = Vec::new();
    let imu = &sample.imu;
    let dt = 1.0 / EMG_RATE_HZ;
    let mut next_imu = 0usize;
    let raw_of = |row: &[f32; EMG_CHANNELS], i: usize| -> Result<[i8; EMG_CHANNELS], String> {
        let mut out = [0i8; EMG_CHANNELS];
        for (c, &v) in row.iter().enumerate() {
            let r = f64::from(v) * 128.0;
            if r.fract() != 0.0 || !(-128.0..=127.0).contains(&r) {
                return Err(format!(
                    "emg ch{} point {} = {v} is not a Myo reading (a multiple of 1/128 in [-1, 127/128])",
                    c + 1,
                    i + 1
                ));
            }
            out[c] = r as i8;
        }
        Ok(out)
    };
    for (pair_index, pair) in sample.emg.chunks(2).enumerate() {
        let first = pair_index * 2;
        let last = first + pair.len() - 1;
        let t_last = last as f64 * dt;
        // IMU samples up to this record's time go first, so the file stays in time order.
        while next_imu < imu.len() && next_imu as f64 / IMU_RATE_HZ <= t_last + 1e-9 {
            let s = &imu[next_imu];
            records.push(Record::Imu {
                t: next_imu as f64 / IMU_RATE_HZ,
                quat: s.quat,
                accel_g: s.accel_g,
                gyro_dps: s.gyro_dps,
            });
            next_imu += 1;
        }
        let frames = pair
            .iter()
            .enumerate()
            .map(|(k, row)| raw_of(row, first + k))
            .collect::<Result<Vec<_>, _>>()?;
        records.push(Record::Emg { t: t_last, frames });
    }
    for (j, s) in imu.iter().enumerate().skip(next_imu) {
        records.push(Record::Imu {
            t: j as f64 / IMU_RATE_HZ,
            quat: s.quat,
            accel_g: s.accel_g,
            gyro_dps: s.gyro_dps,
        });
    }
    let mut header = SessionHeader::new_myo(
        Some(user.name.clone()),
        if sample.has_imu() {
            ImuKind::Real
        } else {
            ImuKind::None
        },
    );
    header.source = Some(json!({
        "kind": "epn",
        "file": user.path.file_name().map(|f| f.to_string_lossy().into_owned()),
        "user": user.name,
        "split": sample.split.short(),
        "sample": sample.id,
        "gesture": sample.gesture.map(Gesture::name),
        "ground_truth_index": sample.ground_truth_index,
        "start_point": sample.start_point,
        "points": sample.emg.len(),
    }));
    let mut labels = Vec::new();
    if let (Some(g), Some(gt)) = (sample.gesture, &sample.ground_truth) {
        let mut i = 0;
        while i < gt.len() {
            if gt[i] {
                let start = i;
                while i < gt.len() && gt[i] {
                    i += 1;
                }
                labels.push(Label {
                    start_s: start as f64 * dt,
                    end_s: i as f64 * dt,
                    gesture: g,
                    note: "groundTruth".into(),
                });
            } else {
                i += 1;
            }
        }
    } else if sample.gesture == Some(Gesture::NoGesture) {
        labels.push(Label {
            start_s: 0.0,
            end_s: sample.emg.len() as f64 * dt,
            gesture: Gesture::NoGesture,
            note: "whole sample".into(),
        });
    }
    Ok((header, records, labels))
}

/// Imports every sample of an EPN user file into `out_dir` as one session file each,
/// `<user>-<split>-<id>.jsonl`, with a labels sidecar from `groundTruth`. Returns the paths.
/// Refuses to overwrite existing sessions.
pub fn import_epn(path: &Path, out_dir: &Path) -> Result<Vec<PathBuf>, SessionError> {
    let user = read_epn(path)?;
    std::fs::create_dir_all(out_dir).map_err(|e| SessionError::io(out_dir, e))?;
    let safe_name: String = user
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    // Check everything first, so a bad sample leaves no half-imported folder behind.
    let mut planned = Vec::new();
    for sample in &user.samples {
        let (header, records, labels) = session_from_epn_sample(&user, sample).map_err(|m| {
            SessionError::file(path, format!("{}/{}: {m}", sample.split.key(), sample.id))
        })?;
        let out = out_dir.join(format!(
            "{safe_name}-{}-{}.jsonl",
            sample.split.short(),
            sample.id
        ));
        if out.exists() {
            return Err(SessionError::file(
                &out,
                "already exists; import into an empty folder",
            ));
        }
        planned.push((out, header, records, labels));
    }
    let mut written = Vec::new();
    for (out, header, records, labels) in planned {
        let mut w = SessionWriter::create(&out, &header)?;
        for r in &records {
            w.append(r)?;
        }
        let p = w.finish()?;
        if !labels.is_empty() {
            write_labels(&labels_path(&p), &labels)?;
        }
        written.push(p);
    }
    Ok(written)
}

/// Joins samples of one EPN user file into one continuous session at `out` (never overwritten),
/// with every sample's groundTruth as labels in the sidecar: the bundled demo sessions are made
/// this way. `split` picks the samples (training or testing), `per_gesture` how many of each
/// gesture, taken in file order and interleaved (relax, waveOut, open, waveIn, pinch, fist, …)
/// so a replay shows every gesture early. `note` goes into the header's `source` (e.g. the data's
/// licence line). Returns the number of samples joined.
pub fn join_epn(
    path: &Path,
    split: Split,
    per_gesture: usize,
    out: &Path,
    note: Option<&str>,
) -> Result<usize, SessionError> {
    let user = read_epn(path)?;
    let order = [
        Gesture::NoGesture,
        Gesture::WaveOut,
        Gesture::Open,
        Gesture::WaveIn,
        Gesture::Pinch,
        Gesture::Fist,
    ];
    let mut queues: Vec<Vec<&EpnSample>> = order
        .iter()
        .map(|g| {
            user.split(split)
                .filter(|s| s.gesture == Some(*g))
                .take(per_gesture)
                .collect()
        })
        .collect();
    let mut chosen = Vec::new();
    for round in 0..per_gesture {
        for q in queues.iter_mut() {
            if let Some(s) = q.get(round) {
                chosen.push(*s);
            }
        }
    }
    if chosen.is_empty() {
        return Err(SessionError::file(
            path,
            format!("no labelled {} samples to join", split.key()),
        ));
    }
    if out.exists() {
        return Err(SessionError::file(out, "already exists; choose a new name"));
    }
    let dt = 1.0 / EMG_RATE_HZ;
    let mut records = Vec::new();
    let mut labels = Vec::new();
    let mut offset = 0.0;
    let mut ids = Vec::new();
    let mut imu = ImuKind::None;
    for sample in &chosen {
        let (header, recs, labs) = session_from_epn_sample(&user, sample).map_err(|m| {
            SessionError::file(path, format!("{}/{}: {m}", sample.split.key(), sample.id))
        })?;
        if header.imu == ImuKind::Real {
            imu = ImuKind::Real;
        }
        for mut r in recs {
            match &mut r {
                Record::Emg { t, .. } | Record::Imu { t, .. } => *t += offset,
                _ => {}
            }
            records.push(r);
        }
        for mut l in labs {
            l.start_s += offset;
            l.end_s += offset;
            l.note = format!("groundTruth of {}/{}", sample.split.short(), sample.id);
            labels.push(l);
        }
        ids.push(format!("{}/{}", sample.split.short(), sample.id));
        offset += sample.emg.len() as f64 * dt;
    }
    let mut header = SessionHeader::new_myo(Some(user.name.clone()), imu);
    header.source = Some(json!({
        "kind": "epn-joined",
        "file": user.path.file_name().map(|f| f.to_string_lossy().into_owned()),
        "user": user.name,
        "split": split.short(),
        "samples": ids,
        "note": note,
    }));
    let mut w = SessionWriter::create(out, &header)?;
    for r in &records {
        w.append(r)?;
    }
    let p = w.finish()?;
    write_labels(&labels_path(&p), &labels)?;
    Ok(chosen.len())
}

/// Rest kept on each side of a labelled gesture span when it is exported as an EPN sample, in
/// seconds: at most this much, less where a neighbouring label or the recording's start or end
/// is nearer.
///
/// EPN samples are about 5 s with the gesture inside and rest around it (myo-readings: 1 s of
/// rest, then the gesture); the rest is what teaches the onset and the release, so a sample keeps
/// some. One second is the myo-readings samples' lead-in; stopping at the neighbouring labels
/// means another annotated gesture is never taught as rest; and the cap keeps unannotated
/// activity further away (a long unlabelled stretch is not known to be rest) out of the sample.
/// noGesture spans are exported exactly as labelled: every point of them is rest already.
pub const EXPORT_CONTEXT_S: f64 = 1.0;

/// How labelled spans are split: of the spans of each gesture, in export order, every
/// `EXPORT_TESTING_EVERY`-th (the 3rd, 6th, …) goes to `testingSamples`, the others to
/// `trainingSamples`. `myopilot train --data` learns from the training split and scores the
/// testing split, so an export must have both; two of three for training keeps most of what was
/// annotated for learning. A gesture annotated only once or twice is training only.
pub const EXPORT_TESTING_EVERY: usize = 3;

/// Where one label's sample lies in a session's EMG frames (indices, end exclusive).
#[derive(Debug, Clone, PartialEq)]
struct Cut {
    /// The label's gesture.
    gesture: Gesture,
    /// The sample's frames: the span and its context.
    sample: std::ops::Range<usize>,
    /// The labelled span's frames, inside `sample`.
    span: std::ops::Range<usize>,
}

fn describe_label(l: &Label) -> String {
    format!("{:.2}–{:.2} s {}", l.start_s, l.end_s, l.gesture.name())
}

/// Cuts a session's frames (their times `times`, seconds, in order; `rate` in Hz) into one sample
/// per label. A frame belongs to a label `[start, end)` when it is the nearest frame to a time
/// in it (`start − ½/rate ≤ t < end − ½/rate`), so spans in whole frames round as EPN's indices
/// do. Labels sharing a frame, or holding none, are refused: a point is one gesture.
fn cut_labels(times: &[f64], rate: f64, labels: &[Label]) -> Result<Vec<Cut>, String> {
    let half = 0.5 / rate;
    let at = |t: f64| times.partition_point(|&ft| ft < t - half);
    let mut sorted: Vec<&Label> = labels.iter().collect();
    sorted.sort_by(|a, b| {
        a.start_s
            .total_cmp(&b.start_s)
            .then(a.end_s.total_cmp(&b.end_s))
    });
    let spans: Vec<std::ops::Range<usize>> =
        sorted.iter().map(|l| at(l.start_s)..at(l.end_s)).collect();
    for (l, s) in sorted.iter().zip(&spans) {
        if s.is_empty() {
            let (first, last) = match (times.first(), times.last()) {
                (Some(a), Some(b)) => (*a, *b + 1.0 / rate),
                _ => (0.0, 0.0),
            };
            return Err(format!(
                "label {} holds no EMG point of the recording (its EMG runs {first:.2}–{last:.2} s)",
                describe_label(l)
            ));
        }
    }
    for i in 1..sorted.len() {
        if spans[i - 1].end > spans[i].start {
            return Err(format!(
                "labels {} and {} overlap: a point can be only one gesture, so shorten or delete one",
                describe_label(sorted[i - 1]),
                describe_label(sorted[i])
            ));
        }
    }
    let mut cuts = Vec::with_capacity(sorted.len());
    for (i, (l, span)) in sorted.iter().zip(&spans).enumerate() {
        let sample = if l.gesture == Gesture::NoGesture {
            span.clone()
        } else {
            let before = i.checked_sub(1).map_or(0, |p| spans[p].end);
            let after = spans.get(i + 1).map_or(times.len(), |n| n.start);
            let lo = at(l.start_s - EXPORT_CONTEXT_S).max(before);
            let hi = at(l.end_s + EXPORT_CONTEXT_S).min(after);
            lo..hi
        };
        cuts.push(Cut {
            gesture: l.gesture,
            sample,
            span: span.clone(),
        });
    }
    Ok(cuts)
}

/// `emg.ch1..ch8` of some frames, raw/128 as the frames hold them.
fn emg_json<'a>(frames: impl Iterator<Item = &'a TimedFrame> + Clone) -> Value {
    let mut emg_obj = Map::new();
    for c in 0..EMG_CHANNELS {
        let ch: Vec<f64> = frames.clone().map(|f| f64::from(f.frame.emg[c])).collect();
        emg_obj.insert(format!("ch{}", c + 1), json!(ch));
    }
    Value::Object(emg_obj)
}

/// Adds `quaternion` (`quaternionN`, 1-based), `gyroscope` and `accelerometer` for some IMU
/// samples; nothing when there are none.
fn insert_imu<'a>(obj: &mut Map<String, Value>, imu: impl Iterator<Item = &'a ImuSample>) {
    let mut quat = Map::new();
    let (mut gx, mut gy, mut gz, mut ax, mut ay, mut az) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (j, s) in imu.enumerate() {
        quat.insert(format!("quaternion{}", j + 1), json!(s.quat));
        gx.push(s.gyro_dps[0]);
        gy.push(s.gyro_dps[1]);
        gz.push(s.gyro_dps[2]);
        ax.push(s.accel_g[0]);
        ay.push(s.accel_g[1]);
        az.push(s.accel_g[2]);
    }
    if !quat.is_empty() {
        obj.insert("quaternion".into(), Value::Object(quat));
        obj.insert("gyroscope".into(), json!({"x": gx, "y": gy, "z": gz}));
        obj.insert("accelerometer".into(), json!({"x": ax, "y": ay, "z": az}));
    }
}

/// One exported sample before its key is known.
struct Planned {
    split: Split,
    /// The key an EPN import goes back to; `None`: the next free `idx_N` of its split.
    id: Option<String>,
    value: Value,
    from: PathBuf,
}

/// Exports session files as one EPN user JSON file at `out`, written atomically (a temporary
/// file in the same folder, renamed over `out`): a failure leaves no file, or the old one,
/// never half of one. Returns the number of samples written.
///
/// - A session imported from EPN (header `source.kind` "epn", one sample each) goes back to
///   its split and key as it was; its gesture is the header's and `groundTruth` marks the points
///   inside that gesture's labels.
/// - Any other session becomes **one sample per labelled span** of its labels sidecar, each
///   with the span's gesture. A gesture span keeps up to [`EXPORT_CONTEXT_S`] of rest on each
///   side (up to the neighbouring labels, clipped to the recording) and carries `groundTruth`
///   (1 on the span's points), `groundTruthIndex` (1-based first and last point of the span)
///   and `startPointforGestureExecution` (its first point); a noGesture span is a noGesture
///   sample of exactly the span, without them, as in EPN. Spans are split between
///   `trainingSamples` and `testingSamples` by [`EXPORT_TESTING_EVERY`] and keyed `idx_N` in
///   order, numbers an EPN import already holds skipped. IMU records from the one held onto the
///   sample's first point to its last point come along (EPN's 50 Hz `quaternionN` from 1).
/// - Such a session without labels is refused (exporting it whole would teach one class for
///   every gesture in it), as are labels that share a point or hold none.
pub fn export_epn(
    sessions: &[PathBuf],
    out: &Path,
    user_name: Option<&str>,
) -> Result<usize, SessionError> {
    if sessions.is_empty() {
        return Err(SessionError::file(out, "no session files to export"));
    }
    let mut planned: Vec<Planned> = Vec::new();
    let mut name = user_name.map(str::to_string);
    let mut spans_of = [0usize; crate::gesture::GESTURE_COUNT];
    for path in sessions {
        let session = read_session(path)?;
        let lpath = labels_path(path);
        let labels = read_labels(&lpath)?;
        let source = session.header.source.clone().unwrap_or(Value::Null);
        let is_epn = source.get("kind").and_then(Value::as_str) == Some("epn");
        if name.is_none() {
            name = session.header.user.clone();
        }
        if is_epn {
            let split = source
                .get("split")
                .and_then(Value::as_str)
                .and_then(Split::parse)
                .unwrap_or(Split::Training);
            let id = source
                .get("sample")
                .and_then(Value::as_str)
                .map(str::to_string);
            let header_gesture = source
                .get("gesture")
                .and_then(Value::as_str)
                .and_then(|g| g.parse::<Gesture>().ok());
            let gesture = header_gesture.or_else(|| {
                labels
                    .iter()
                    .map(|l| l.gesture)
                    .find(|g| *g != Gesture::NoGesture)
                    .or(labels.first().map(|l| l.gesture))
            });
            let value = sample_json(&session, &labels, gesture, &source)
                .map_err(|m| SessionError::file(path, m))?;
            planned.push(Planned {
                split,
                id,
                value,
                from: path.clone(),
            });
            continue;
        }
        if labels.is_empty() {
            let sidecar = lpath
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            return Err(SessionError::file(
                path,
                format!(
                    "has no labels ({sidecar} is missing or empty) and is not an EPN import, so there is no gesture to export: label its gestures first (replay it in the console: m marks a span, g picks its gesture, s saves)"
                ),
            ));
        }
        let frames = session.frames();
        if frames.is_empty() {
            return Err(SessionError::file(path, "has no emg records to export"));
        }
        let times: Vec<f64> = frames.iter().map(|f| f.t).collect();
        let cuts = cut_labels(&times, session.header.emg_rate_hz, &labels)
            .map_err(|m| SessionError::file(&lpath, m))?;
        let imu = session.imu_samples();
        for cut in cuts {
            let count = &mut spans_of[cut.gesture.index()];
            let split = if *count % EXPORT_TESTING_EVERY == EXPORT_TESTING_EVERY - 1 {
                Split::Testing
            } else {
                Split::Training
            };
            *count += 1;
            planned.push(Planned {
                split,
                id: None,
                value: cut_json(&frames, &imu, &cut),
                from: path.clone(),
            });
        }
    }
    let mut taken: BTreeMap<(Split, String), PathBuf> = BTreeMap::new();
    for p in &planned {
        if let Some(id) = &p.id {
            if let Some(first) = taken.insert((p.split, id.clone()), p.from.clone()) {
                return Err(SessionError::file(
                    out,
                    format!(
                        "{} and {} both export as {}/{id}",
                        first.display(),
                        p.from.display(),
                        p.split.key()
                    ),
                ));
            }
        }
    }
    let mut next: BTreeMap<Split, usize> = BTreeMap::new();
    let mut splits: BTreeMap<Split, Map<String, Value>> = BTreeMap::new();
    let count = planned.len();
    for p in planned {
        let id = match p.id {
            Some(id) => id,
            None => {
                let n = next.entry(p.split).or_insert(0);
                loop {
                    *n += 1;
                    let id = format!("idx_{n}");
                    if !taken.contains_key(&(p.split, id.clone())) {
                        break id;
                    }
                }
            }
        };
        splits.entry(p.split).or_default().insert(id, p.value);
    }
    let mut root = Map::new();
    root.insert(
        "generalInfo".into(),
        json!({
            "deviceModel": "Myo Armband",
            "samplingFrequencyInHertz": EMG_RATE_HZ,
            "source": "exported by myopilot",
        }),
    );
    root.insert(
        "userInfo".into(),
        json!({ "name": name.unwrap_or_else(|| "unknown".into()) }),
    );
    for (split, m) in splits {
        root.insert(split.key().into(), Value::Object(m));
    }
    let text = serde_json::to_vec(&Value::Object(root))
        .map_err(|e| SessionError::file(out, e.to_string()))?;
    write_atomically(out, &text)?;
    Ok(count)
}

/// One labelled span of a session as an EPN sample (see [`export_epn`]).
fn cut_json(frames: &[TimedFrame], imu: &[(f64, ImuSample)], cut: &Cut) -> Value {
    let sample = &frames[cut.sample.clone()];
    let mut obj = Map::new();
    obj.insert("gestureName".into(), json!(cut.gesture.name()));
    obj.insert("emg".into(), emg_json(sample.iter()));
    if cut.gesture != Gesture::NoGesture {
        let gt: Vec<u8> = cut
            .sample
            .clone()
            .map(|i| u8::from(cut.span.contains(&i)))
            .collect();
        let begin = cut.span.start - cut.sample.start + 1;
        let end = cut.span.end - cut.sample.start;
        obj.insert("groundTruth".into(), json!(gt));
        obj.insert("groundTruthIndex".into(), json!([begin, end]));
        obj.insert("startPointforGestureExecution".into(), json!(begin));
    }
    if let (Some(first), Some(last)) = (sample.first(), sample.last()) {
        let from = imu
            .partition_point(|(t, _)| *t <= first.t + 1e-9)
            .saturating_sub(1);
        let to = imu.partition_point(|(t, _)| *t <= last.t + 1e-9);
        if from < to {
            insert_imu(&mut obj, imu[from..to].iter().map(|(_, s)| s));
        }
    }
    Value::Object(obj)
}

/// A session imported from EPN as its one sample: every frame and IMU record.
fn sample_json(
    session: &super::Session,
    labels: &[Label],
    gesture: Option<Gesture>,
    source: &Value,
) -> Result<Value, String> {
    let rate = session.header.emg_rate_hz;
    let frames = session.frames();
    if frames.is_empty() {
        return Err("has no emg records to export".into());
    }
    let t0 = frames[0].t;
    let mut obj = Map::new();
    if let Some(g) = gesture {
        obj.insert("gestureName".into(), json!(g.name()));
    }
    obj.insert("emg".into(), emg_json(frames.iter()));
    if let Some(g) = gesture.filter(|g| *g != Gesture::NoGesture) {
        let spans: Vec<(i64, i64)> = labels
            .iter()
            .filter(|l| l.gesture == g)
            .map(|l| {
                (
                    ((l.start_s - t0) * rate).round() as i64,
                    ((l.end_s - t0) * rate).round() as i64,
                )
            })
            .collect();
        if !spans.is_empty() {
            let gt: Vec<u8> = (0..frames.len() as i64)
                .map(|i| u8::from(spans.iter().any(|&(s, e)| i >= s && i < e)))
                .collect();
            if let (Some(b), Some(e)) = (
                gt.iter().position(|&v| v == 1),
                gt.iter().rposition(|&v| v == 1),
            ) {
                obj.insert("groundTruthIndex".into(), json!([b + 1, e + 1]));
            }
            obj.insert("groundTruth".into(), json!(gt));
        }
    }
    if let Some(sp) = source.get("start_point").filter(|v| !v.is_null()) {
        obj.insert("startPointforGestureExecution".into(), sp.clone());
    }
    let imu = session.imu_samples();
    insert_imu(&mut obj, imu.iter().map(|(_, s)| s));
    Ok(Value::Object(obj))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(start_s: f64, end_s: f64, gesture: Gesture) -> Label {
        Label {
            start_s,
            end_s,
            gesture,
            note: String::new(),
        }
    }

    /// 200 Hz frame times of `seconds`.
    fn times(seconds: f64) -> Vec<f64> {
        (0..(seconds * 200.0) as usize)
            .map(|i| i as f64 / 200.0)
            .collect()
    }

    #[test]
    fn a_gesture_keeps_a_second_of_rest_each_side_up_to_its_neighbours() {
        let t = times(20.0);
        let labels = [
            label(6.0, 10.0, Gesture::Fist),
            label(0.0, 5.5, Gesture::NoGesture),
            label(10.5, 12.0, Gesture::Open),
            label(18.5, 19.9999, Gesture::Pinch),
        ];
        let cuts = cut_labels(&t, 200.0, &labels).unwrap();
        let got: Vec<_> = cuts
            .iter()
            .map(|c| (c.gesture, c.sample.clone(), c.span.clone()))
            .collect();
        assert_eq!(
            got,
            vec![
                // noGesture: exactly its span.
                (Gesture::NoGesture, 0..1100, 0..1100),
                // 0.5 s before (the noGesture label ends at 5.5 s), 0.5 s after (open at 10.5).
                (Gesture::Fist, 1100..2100, 1200..2000),
                // 0.5 s before (fist ends at 10), the full second after.
                (Gesture::Open, 2000..2600, 2100..2400),
                // A second before, clipped to the recording's end after; 19.9999 rounds to 20.
                (Gesture::Pinch, 3500..4000, 3700..4000),
            ]
        );
    }

    #[test]
    fn labels_sharing_a_point_or_holding_none_are_refused() {
        let t = times(10.0);
        let err = cut_labels(
            &t,
            200.0,
            &[
                label(1.0, 3.0, Gesture::Fist),
                label(2.99, 4.0, Gesture::Open),
            ],
        )
        .unwrap_err();
        assert!(
            err.contains("1.00–3.00 s fist and 2.99–4.00 s open overlap"),
            "{err}"
        );
        // Touching spans (end exclusive) and a sliver under half a frame are no overlap.
        let cuts = cut_labels(
            &t,
            200.0,
            &[
                label(1.0, 3.0, Gesture::Fist),
                label(2.998, 4.0, Gesture::Open),
            ],
        )
        .unwrap();
        assert_eq!(
            (cuts[0].span.clone(), cuts[1].span.clone()),
            (200..600, 600..800)
        );
        let err = cut_labels(&t, 200.0, &[label(12.0, 13.0, Gesture::Fist)]).unwrap_err();
        assert!(err.contains("holds no EMG point"), "{err}");
        assert!(err.contains("0.00–10.00 s"), "{err}");
    }
}
