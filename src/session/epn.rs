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
use super::reader::{describe_json_error, read_session};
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

/// Which part of a user file a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Split {
    /// `trainingSamples`.
    Training,
    /// `testingSamples`.
    Testing,
    /// `synchronizationGesture`.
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

/// Exports session files as one EPN user JSON file at `out` (written atomically).
///
/// Each session becomes one sample. Sessions imported from EPN go back to their split and key;
/// others go to `trainingSamples` as `idx_N` in order. The gesture is the header's, else the
/// first label's gesture that is not noGesture, else noGesture; `groundTruth` marks the points
/// inside that gesture's labels.
pub fn export_epn(
    sessions: &[PathBuf],
    out: &Path,
    user_name: Option<&str>,
) -> Result<usize, SessionError> {
    if sessions.is_empty() {
        return Err(SessionError::file(out, "no session files to export"));
    }
    let mut splits: BTreeMap<Split, Vec<(String, Value)>> = BTreeMap::new();
    let mut name = user_name.map(str::to_string);
    let mut next_idx = 1usize;
    for path in sessions {
        let session = read_session(path)?;
        let labels = read_labels(&labels_path(path))?;
        let source = session.header.source.clone().unwrap_or(Value::Null);
        let is_epn = source.get("kind").and_then(Value::as_str) == Some("epn");
        if name.is_none() {
            name = session.header.user.clone();
        }
        let split = if is_epn {
            source
                .get("split")
                .and_then(Value::as_str)
                .and_then(Split::parse)
                .unwrap_or(Split::Training)
        } else {
            Split::Training
        };
        let id = match source.get("sample").and_then(Value::as_str) {
            Some(id) if is_epn => id.to_string(),
            _ => {
                let id = format!("idx_{next_idx}");
                next_idx += 1;
                id
            }
        };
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
        splits.entry(split).or_default().push((id, value));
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
    let mut count = 0;
    for (split, entries) in splits {
        let mut m = Map::new();
        for (id, v) in entries {
            if m.insert(id.clone(), v).is_some() {
                return Err(SessionError::file(
                    out,
                    format!("two sessions both export as {}/{id}", split.key()),
                ));
            }
            count += 1;
        }
        root.insert(split.key().into(), Value::Object(m));
    }
    let text = serde_json::to_vec(&Value::Object(root))
        .map_err(|e| SessionError::file(out, e.to_string()))?;
    write_atomically(out, &text)?;
    Ok(count)
}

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
    let mut emg: Vec<Vec<f64>> = (0..EMG_CHANNELS)
        .map(|_| Vec::with_capacity(frames.len()))
        .collect();
    for f in &frames {
        for (c, ch) in emg.iter_mut().enumerate() {
            ch.push(f64::from(f.frame.emg[c]));
        }
    }
    let mut obj = Map::new();
    if let Some(g) = gesture {
        obj.insert("gestureName".into(), json!(g.name()));
    }
    let mut emg_obj = Map::new();
    for (c, ch) in emg.into_iter().enumerate() {
        emg_obj.insert(format!("ch{}", c + 1), json!(ch));
    }
    obj.insert("emg".into(), Value::Object(emg_obj));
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
    let imu = session.records.iter().filter_map(|r| match r {
        Record::Imu {
            quat,
            accel_g,
            gyro_dps,
            ..
        } => Some((quat, accel_g, gyro_dps)),
        _ => None,
    });
    let mut quat = Map::new();
    let (mut gx, mut gy, mut gz, mut ax, mut ay, mut az) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (j, (q, a, g)) in imu.enumerate() {
        quat.insert(format!("quaternion{}", j + 1), json!(q));
        gx.push(g[0]);
        gy.push(g[1]);
        gz.push(g[2]);
        ax.push(a[0]);
        ay.push(a[1]);
        az.push(a[2]);
    }
    if !quat.is_empty() {
        obj.insert("quaternion".into(), Value::Object(quat));
        obj.insert("gyroscope".into(), json!({"x": gx, "y": gy, "z": gz}));
        obj.insert("accelerometer".into(), json!({"x": ax, "y": ay, "z": az}));
    }
    Ok(Value::Object(obj))
}
