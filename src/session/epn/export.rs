//! A labelled session out as an EPN user file (`export_epn`): one sample per label, with rest around it.

use super::*;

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
    session: &crate::session::Session,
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
