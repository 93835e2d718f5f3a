//! EPN JSON: the committed real excerpt, every file of ../shared/data, round trips through
//! session files, and bad files.

mod common;

use common::{shared_data, tmpdir, EXCERPT};
use myopilot::gesture::Gesture;
use myopilot::session::{
    export_epn, import_epn, join_epn, labels_path, read_epn, read_labels, read_session, Split,
};
use myopilot::signal::{Featurizer, FeaturizerConfig, Padding};
use serde_json::Value;
use std::path::{Path, PathBuf};

#[test]
fn the_committed_excerpt_loads_with_its_labels() {
    let user = read_epn(Path::new(EXCERPT)).unwrap();
    assert_eq!(user.name, "12345");
    assert_eq!(user.samples.len(), 12);
    for split in [Split::Training, Split::Testing] {
        let gestures: Vec<Gesture> = user.split(split).filter_map(|s| s.gesture).collect();
        assert_eq!(gestures, Gesture::ALL.to_vec());
    }
    for s in &user.samples {
        assert_eq!(s.emg.len(), 1000);
        assert!(!s.has_imu(), "myo-readings has no IMU");
        assert!(s
            .frames()
            .iter()
            .all(|f| !f.imu_present && f.quat == [0.0; 4]));
        match s.gesture {
            Some(Gesture::NoGesture) => assert!(s.ground_truth.is_none()),
            _ => {
                let gt = s.ground_truth.as_ref().unwrap();
                let [b, e] = s.ground_truth_index.unwrap();
                assert!(gt[b - 1] && gt[e - 1]);
                assert_eq!(s.start_point, Some(b));
            }
        }
    }
    assert!(user.find("testing/idx_7").is_some());
    assert_eq!(user.find("idx_7").unwrap().split, Split::Training);
    assert!(user.find("idx_2").is_none());
}

fn json_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_file_in_shared_data_loads() {
    let Some(data) = shared_data("every_file_in_shared_data_loads") else {
        return;
    };
    let readings = json_files(&data.join("myo-readings"));
    assert_eq!(readings.len(), 16, "the 16 myo-readings participants");
    let mut featurizer = Featurizer::new(FeaturizerConfig::default()).unwrap();
    for path in &readings {
        let user = read_epn(path).unwrap();
        let training = user.split(Split::Training).count();
        let testing = user.split(Split::Testing).count();
        assert!(
            training >= 60 && testing >= 30,
            "{}: {training}/{testing}",
            path.display()
        );
        for (i, s) in user.samples.iter().enumerate() {
            assert!(s.gesture.is_some() && !s.has_imu());
            if i % 10 != 0 {
                continue; // featurize a tenth of them: loading is the point here
            }
            let obs = featurizer.featurize_recording(&s.frames(), Padding::Zero);
            assert_eq!(obs.len(), s.emg.len().div_ceil(40));
            assert!(obs.iter().all(|o| o.data.iter().all(|v| v.is_finite())));
        }
        eprintln!("{}: {training} training, {testing} testing", user.name);
    }
    let epn = read_epn(&data.join("epn612-sample/user1-sync.json")).unwrap();
    assert_eq!(epn.name, "user1");
    let sync: Vec<_> = epn.split(Split::Sync).collect();
    assert_eq!(sync.len(), 5);
    for s in sync {
        assert_eq!(s.gesture, Some(Gesture::WaveOut));
        assert!(s.has_imu());
        assert!((s.emg.len() as f64 / s.imu.len() as f64 - 4.0).abs() < 0.05);
        for imu in &s.imu {
            let norm: f64 = imu.quat.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 0.01, "unit quaternion, got {norm}");
        }
        let frames = s.frames();
        assert!(frames.iter().all(|f| f.imu_present));
        assert_eq!(
            frames[4].quat,
            s.imu[1].quat.map(|v| v as f32),
            "held 4 frames per IMU"
        );
    }
}

/// Deep equality with numbers compared by value (EPN files write `0`, exports `0.0`).
fn num_eq(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| num_eq(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| num_eq(v, w)))
        }
        _ => a == b,
    }
}

/// Sample-by-sample equality of two EPN JSON documents on the fields the project carries.
fn assert_same_samples(original: &Value, exported: &Value) {
    for split in [
        "trainingSamples",
        "testingSamples",
        "synchronizationGesture",
    ] {
        let Some(orig) = original.get(split).and_then(Value::as_object) else {
            continue;
        };
        let back = exported[split].as_object().unwrap();
        assert_eq!(orig.len(), back.len(), "{split}");
        for (id, o) in orig {
            let b = &back[id];
            for field in [
                "emg",
                "groundTruth",
                "groundTruthIndex",
                "quaternion",
                "gyroscope",
                "accelerometer",
            ] {
                assert!(num_eq(&o[field], &b[field]), "{split}/{id}.{field}");
            }
            if let Some(g) = o.get("gestureName") {
                assert_eq!(g, &b["gestureName"], "{split}/{id}");
            }
        }
    }
}

#[test]
fn import_then_export_gives_back_the_excerpt() {
    let dir = tmpdir("epn-roundtrip");
    let written = import_epn(Path::new(EXCERPT), &dir.join("sessions")).unwrap();
    assert_eq!(written.len(), 12);
    let s = read_session(&written[3]).unwrap();
    assert_eq!(s.frames().len(), 1000);
    let out = dir.join("back.json");
    assert_eq!(export_epn(&written, &out, None).unwrap(), 12);
    let original: Value = serde_json::from_slice(&std::fs::read(EXCERPT).unwrap()).unwrap();
    let exported: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(exported["userInfo"]["name"], "12345");
    assert_same_samples(&original, &exported);
    // A second import into the same folder refuses and leaves it as it was.
    let err = import_epn(Path::new(EXCERPT), &dir.join("sessions")).unwrap_err();
    assert!(err.to_string().contains("already exists"), "{err}");
}

#[test]
fn import_then_export_keeps_real_imu_exactly() {
    let Some(data) = shared_data("import_then_export_keeps_real_imu_exactly") else {
        return;
    };
    let src = data.join("epn612-sample/user1-sync.json");
    let dir = tmpdir("epn-imu");
    let written = import_epn(&src, &dir.join("s")).unwrap();
    assert_eq!(written.len(), 5);
    let out = dir.join("back.json");
    export_epn(&written, &out, None).unwrap();
    let original: Value = serde_json::from_slice(&std::fs::read(&src).unwrap()).unwrap();
    let exported: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_same_samples(&original, &exported);
}

/// An annotated recording (the excerpt's training samples joined into one session, each
/// sample's groundTruth a label) exports one sample per label: each the sample it was joined
/// from, point for point, plus up to a second of the next sample's lead-in rest. Importing that
/// export, exporting again and importing again gives the same samples and labels.
#[test]
fn an_annotated_recording_exports_one_sample_per_label_and_round_trips() {
    let dir = tmpdir("epn-annotated");
    let joined = dir.join("joined.jsonl");
    assert_eq!(
        join_epn(Path::new(EXCERPT), Split::Training, 1, &joined, None).unwrap(),
        6
    );
    let first = dir.join("first.json");
    assert_eq!(
        export_epn(std::slice::from_ref(&joined), &first, None).unwrap(),
        6
    );
    let original = read_epn(Path::new(EXCERPT)).unwrap();
    let exported = read_epn(&first).unwrap();
    assert_eq!(exported.samples.len(), 6);
    // join_epn's order; one span of each gesture, so all of them are training samples.
    let order = [
        Gesture::NoGesture,
        Gesture::WaveOut,
        Gesture::Open,
        Gesture::WaveIn,
        Gesture::Pinch,
        Gesture::Fist,
    ];
    for (k, (g, s)) in order.iter().zip(&exported.samples).enumerate() {
        assert_eq!(s.gesture, Some(*g), "{}", s.id);
        assert_eq!(
            (s.split, s.id.as_str()),
            (Split::Training, &*format!("idx_{}", k + 1))
        );
        let o = original
            .split(Split::Training)
            .find(|o| o.gesture == Some(*g))
            .unwrap();
        // A gesture keeps the next sample's first second (rest, up to its label) after it;
        // noGesture is its span only; the last sample ends with the recording.
        let extra = if *g == Gesture::NoGesture || k == 5 {
            0
        } else {
            200
        };
        assert_eq!(s.emg.len(), o.emg.len() + extra, "{g}");
        assert_eq!(&s.emg[..o.emg.len()], &o.emg[..], "{g}");
        assert_eq!(s.ground_truth_index, o.ground_truth_index, "{g}");
        assert_eq!(s.start_point, o.start_point, "{g}");
        match (&s.ground_truth, &o.ground_truth) {
            (None, None) => assert_eq!(*g, Gesture::NoGesture),
            (Some(gt), Some(ogt)) => {
                assert_eq!(&gt[..ogt.len()], &ogt[..], "{g}");
                assert!(gt[ogt.len()..].iter().all(|b| !b), "{g}: the rest after");
            }
            other => panic!("{g}: groundTruth {other:?}"),
        }
    }
    let s1 = import_epn(&first, &dir.join("s1")).unwrap();
    assert_eq!(s1.len(), 6);
    // Each imported sample's label is its span, shifted to the sample's start (5 k s).
    let joined_labels = read_labels(&labels_path(&joined)).unwrap();
    for (k, (path, jl)) in s1.iter().zip(&joined_labels).enumerate() {
        let labels = read_labels(&labels_path(path)).unwrap();
        assert_eq!(labels.len(), 1, "{}", path.display());
        assert_eq!(labels[0].gesture, jl.gesture);
        let offset = 5.0 * k as f64;
        assert!((labels[0].start_s + offset - jl.start_s).abs() < 1e-9);
        assert!((labels[0].end_s + offset - jl.end_s).abs() < 1e-9);
    }
    let second = dir.join("second.json");
    assert_eq!(export_epn(&s1, &second, None).unwrap(), 6);
    assert_eq!(read_epn(&second).unwrap().samples, exported.samples);
    // Beside EPN imports holding training idx_1..6, the recording's samples take the next keys.
    let mixed = dir.join("mixed.json");
    let inputs: Vec<PathBuf> = s1.iter().chain([&joined]).cloned().collect();
    assert_eq!(export_epn(&inputs, &mixed, None).unwrap(), 12);
    let mixed = read_epn(&mixed).unwrap();
    let ids: Vec<&str> = mixed
        .split(Split::Training)
        .map(|s| s.id.as_str())
        .collect();
    let expected: Vec<String> = (1..=12).map(|n| format!("idx_{n}")).collect();
    assert_eq!(ids, expected);
    for (m, e) in mixed.samples[6..].iter().zip(&exported.samples) {
        assert_eq!((m.gesture, &m.emg), (e.gesture, &e.emg), "{}", m.id);
        assert_eq!(m.ground_truth, e.ground_truth, "{}", m.id);
    }
    let s2 = import_epn(&second, &dir.join("s2")).unwrap();
    assert_eq!(s2.len(), 6);
    for (a, b) in s1.iter().zip(&s2) {
        assert_eq!(a.file_name(), b.file_name());
        assert_eq!(
            read_session(a).unwrap().records,
            read_session(b).unwrap().records
        );
        assert_eq!(
            read_labels(&labels_path(a)).unwrap(),
            read_labels(&labels_path(b)).unwrap()
        );
    }
}

/// The bundled demo session (18 labelled spans, 3 of each gesture) exports 18 samples, each
/// its span's gesture with groundTruth exactly on the span, context as `EXPORT_CONTEXT_S`
/// says, and every third span of a gesture in testingSamples so `train` can score.
#[test]
fn the_demo_session_exports_one_sample_per_labelled_span() {
    let demo = Path::new("sessions/demo-12345.jsonl");
    let frames = read_session(demo).unwrap().frames();
    assert_eq!(frames.len(), 18_000);
    let mut labels = read_labels(&labels_path(demo)).unwrap();
    labels.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    assert_eq!(labels.len(), 18);
    let scratch = tmpdir("epn-demo");
    let out = scratch.join("demo-12345.epn.json");
    assert_eq!(export_epn(&[demo.to_path_buf()], &out, None).unwrap(), 18);
    let user = read_epn(&out).unwrap();
    assert_eq!(user.samples.len(), 18);
    for g in Gesture::ALL {
        let of = |split| user.split(split).filter(|s| s.gesture == Some(g)).count();
        assert_eq!((of(Split::Training), of(Split::Testing)), (2, 1), "{g}");
    }
    let end_s = 90.0;
    let mut seen = [0usize; 6];
    let mut next_id = [0usize; 2];
    for (i, l) in labels.iter().enumerate() {
        let k = &mut seen[l.gesture.index()];
        let (split, slot) = if *k % 3 == 2 {
            (Split::Testing, 1)
        } else {
            (Split::Training, 0)
        };
        *k += 1;
        next_id[slot] += 1;
        let spec = format!("{}/idx_{}", split.short(), next_id[slot]);
        let s = user.find(&spec).unwrap();
        assert_eq!(s.gesture, Some(l.gesture), "{spec}");
        let (lo, hi) = if l.gesture == Gesture::NoGesture {
            (l.start_s, l.end_s)
        } else {
            let before = if i == 0 { 0.0 } else { labels[i - 1].end_s };
            let after = labels.get(i + 1).map_or(end_s, |n| n.start_s);
            (
                (l.start_s - 1.0).max(before),
                (l.end_s + 1.0).min(after).min(end_s),
            )
        };
        let (a, b) = ((lo * 200.0).round() as usize, (hi * 200.0).round() as usize);
        let emg: Vec<_> = frames[a..b].iter().map(|f| f.frame.emg).collect();
        assert_eq!(s.emg, emg, "{spec}: {lo}..{hi} s of the session");
        if l.gesture == Gesture::NoGesture {
            assert!(
                s.ground_truth.is_none() && s.ground_truth_index.is_none(),
                "{spec}"
            );
            continue;
        }
        let gt = s.ground_truth.as_ref().unwrap();
        for (j, f) in frames[a..b].iter().enumerate() {
            let inside = f.t >= l.start_s - 0.0025 && f.t < l.end_s - 0.0025;
            assert_eq!(gt[j], inside, "{spec}: point {} at {} s", j + 1, f.t);
        }
        let points = ((l.end_s - l.start_s) * 200.0).round() as usize;
        assert_eq!(gt.iter().filter(|b| **b).count(), points, "{spec}");
        let begin = ((l.start_s - lo) * 200.0).round() as usize + 1;
        assert_eq!(
            s.ground_truth_index,
            Some([begin, begin + points - 1]),
            "{spec}"
        );
        assert_eq!(s.start_point, Some(begin), "{spec}");
    }
}

#[test]
fn bad_epn_files_are_clear_errors() {
    let dir = tmpdir("epn-bad");
    let emg = |n: usize, v: &str| -> String {
        (1..=8)
            .map(|c| format!("\"ch{c}\":[{}]", vec![v; n].join(",")))
            .collect::<Vec<_>>()
            .join(",")
    };
    let sample = |body: String| {
        format!("{{\"userInfo\":{{\"name\":\"u\"}},\"trainingSamples\":{{\"idx_1\":{{{body}}}}}}}")
    };
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", String::new(), "empty"),
        ("truncated", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}}", emg(4, "0.0")))[..60].to_string(), "not an EPN user file"),
        ("wrong-shape", "[1,2,3]".into(), "not an EPN user file"),
        ("no-samples", "{\"userInfo\":{\"name\":\"u\"}}".into(), "no samples"),
        ("seven-channels", sample("\"gestureName\":\"fist\",\"emg\":{\"ch1\":[0],\"ch2\":[0],\"ch3\":[0],\"ch4\":[0],\"ch5\":[0],\"ch6\":[0],\"ch7\":[0]}".into()), "no ch8"),
        ("ragged", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{},\"ch9\":[0]}}", emg(3, "0.0"))), "extra channel ch9"),
        ("huge", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}}", emg(3, "300.0"))), "outside the raw/128 range"),
        ("nan", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}}", emg(3, "NaN"))), "not an EPN user file"),
        ("gesture", sample(format!("\"gestureName\":\"thumbsUp\",\"emg\":{{{}}}", emg(3, "0.0"))), "unknown gesture"),
        ("gt-length", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}},\"groundTruth\":[0,1]", emg(3, "0.0"))), "groundTruth has 2 points but emg has 3"),
        ("gt-index", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}},\"groundTruthIndex\":[3,1]", emg(3, "0.0"))), "ends before it begins"),
        ("quat", sample(format!("\"gestureName\":\"fist\",\"emg\":{{{}}},\"quaternion\":{{\"quaternion1\":[1,0,0]}}", emg(3, "0.0"))), "has 3 values, not 4"),
    ];
    for (name, text, expect) in cases {
        let path = dir.join(format!("{name}.json"));
        std::fs::write(&path, text).unwrap();
        let err = read_epn(&path).expect_err(name).to_string();
        assert!(err.contains(&format!("{name}.json")), "{name}: {err}");
        assert!(err.contains(expect), "{name}: {err}");
        assert!(!err.contains('\n'));
        eprintln!("{err}");
    }
    let path = dir.join("binary.json");
    std::fs::write(&path, [0x89u8, 0x50, 0x4e, 0x47, 0, 0, 0xff]).unwrap();
    assert!(read_epn(&path)
        .unwrap_err()
        .to_string()
        .contains("binary.json"));
    // A sample that is not a Myo reading cannot become a session: import refuses, writes nothing.
    let path = dir.join("not-myo.json");
    std::fs::write(
        &path,
        sample(format!(
            "\"gestureName\":\"fist\",\"emg\":{{{}}}",
            emg(3, "0.001")
        )),
    )
    .unwrap();
    let out = dir.join("not-myo-out");
    let err = import_epn(&path, &out).unwrap_err().to_string();
    assert!(err.contains("not a Myo reading"), "{err}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
}
