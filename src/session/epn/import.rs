//! EPN samples into session files: one per sample (`import_epn`) or joined (`join_epn`).

use super::*;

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
