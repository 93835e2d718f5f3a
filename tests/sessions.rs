//! Session files: writer and reader round trip, torn tails, unknown records, bad input.

mod common;

use common::tmpdir;
use myopilot::gesture::Gesture;
use myopilot::session::{
    export_epn, labels_path, read_epn, read_labels, read_session, write_labels, ImuKind, Label,
    Record, SessionHeader, SessionInfo, SessionWriter, Split,
};
use std::io::Write;
use std::path::Path;

fn header() -> SessionHeader {
    SessionHeader::new_myo(Some("tester".into()), ImuKind::Real)
}

/// Writes `seconds` of a 200 Hz EMG / 50 Hz IMU stream.
fn write_stream(path: &Path, seconds: f64) -> usize {
    let mut w = SessionWriter::create(path, &header()).unwrap();
    let mut n = 0;
    let records = (seconds * 100.0) as usize;
    for k in 0..records {
        let t = (2 * k + 1) as f64 / 200.0;
        if k % 2 == 0 {
            w.append(&Record::Imu {
                t: k as f64 / 100.0,
                quat: [1.0, 0.0, 0.0, 0.0],
                accel_g: [0.0, 0.0, 1.0],
                gyro_dps: [0.0; 3],
            })
            .unwrap();
            n += 1;
        }
        w.append(&Record::Emg {
            t,
            frames: vec![[(k % 100) as i8; 8], [-((k % 100) as i8); 8]],
        })
        .unwrap();
        n += 1;
    }
    w.append(&Record::Gesture {
        t: seconds,
        gesture: Gesture::Fist,
        confidence: 0.9,
    })
    .unwrap();
    w.finish().unwrap();
    n + 1
}

#[test]
fn written_sessions_read_back_with_measured_rates() {
    let dir = tmpdir("roundtrip");
    let path = dir.join("s.jsonl");
    let n = write_stream(&path, 2.0);
    let s = read_session(&path).unwrap();
    assert_eq!(s.records.len(), n);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert!(!s.torn_tail);
    assert_eq!(s.header.user.as_deref(), Some("tester"));
    let frames = s.frames();
    assert_eq!(frames.len(), 400);
    assert!((frames[1].t - frames[0].t - 0.005).abs() < 1e-9);
    assert!(frames.iter().all(|f| f.frame.imu_present));
    let info = SessionInfo::of(&s);
    assert_eq!(info.emg_frames, 400);
    assert!((info.emg_rate_hz.unwrap() - 200.0).abs() < 1.0);
    assert!((info.imu_rate_hz.unwrap() - 50.0).abs() < 1.0);
    assert!(info.gaps.is_empty());
    assert_eq!(info.counts["gesture"], 1);
}

#[test]
fn a_recording_is_never_overwritten() {
    let dir = tmpdir("overwrite");
    let path = dir.join("s.jsonl");
    write_stream(&path, 0.1);
    let before = std::fs::read(&path).unwrap();
    let err = SessionWriter::create(&path, &header())
        .unwrap_err()
        .to_string();
    assert!(err.contains("s.jsonl"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn writer_refuses_bad_records_and_keeps_the_file_valid() {
    let dir = tmpdir("refuse");
    let path = dir.join("s.jsonl");
    let mut w = SessionWriter::create(&path, &header()).unwrap();
    w.append(&Record::Note {
        t: 1.0,
        text: "hi".into(),
    })
    .unwrap();
    assert!(w
        .append(&Record::Note {
            t: 0.5,
            text: "back in time".into()
        })
        .is_err());
    assert!(w
        .append(&Record::Emg {
            t: f64::NAN,
            frames: vec![[0; 8]]
        })
        .is_err());
    assert!(w
        .append(&Record::Emg {
            t: 2.0,
            frames: vec![[0; 8]; 3]
        })
        .is_err());
    drop(w);
    let s = read_session(&path).unwrap();
    assert_eq!(s.records.len(), 1);
}

#[test]
fn flushes_reach_the_file_without_finish() {
    let dir = tmpdir("flush");
    let path = dir.join("s.jsonl");
    let mut w = SessionWriter::create(&path, &header()).unwrap();
    w.append(&Record::Note {
        t: 0.0,
        text: "a".into(),
    })
    .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(
        myopilot::session::FLUSH_INTERVAL_MS + 20,
    ));
    w.tick().unwrap();
    // Another process (the reader) sees the record while the writer is still open.
    let s = read_session(&path).unwrap();
    assert_eq!(s.records.len(), 1);
    drop(w);
}

#[test]
fn a_torn_last_line_is_reported_and_everything_before_it_kept() {
    let dir = tmpdir("torn");
    let path = dir.join("s.jsonl");
    let n = write_stream(&path, 1.0);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.extend_from_slice(br#"{"type":"emg","t":9.0,"frames":[[1,2,3"#);
    std::fs::write(&path, &bytes).unwrap();
    let s = read_session(&path).unwrap();
    assert!(s.torn_tail);
    assert_eq!(s.records.len(), n);
    assert!(s.warnings.iter().any(|w| w.contains("cut short")));
    // Cut in the middle of a multi-byte character: still a torn tail, not an error.
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(bytes.len() - 20);
    bytes.extend_from_slice("{\"type\":\"note\",\"t\":9.0,\"text\":\"é".as_bytes());
    bytes.pop();
    std::fs::write(&path, &bytes).unwrap();
    assert!(read_session(&path).unwrap().torn_tail);
}

#[test]
fn unknown_record_types_are_skipped_with_a_warning() {
    let dir = tmpdir("unknown");
    let path = dir.join("s.jsonl");
    write_stream(&path, 0.1);
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    writeln!(f, r#"{{"type":"hologram","t":5.0,"whatever":[1,2]}}"#).unwrap();
    writeln!(f, r#"{{"type":"note","t":5.0,"text":"after"}}"#).unwrap();
    drop(f);
    let s = read_session(&path).unwrap();
    assert!(s
        .warnings
        .iter()
        .any(|w| w.contains("hologram") && w.contains("skipped 1")));
    assert!(matches!(s.records.last(), Some(Record::Note { .. })));
}

/// Every bad input gives an error that names the file and, where it applies, the line.
#[test]
fn bad_session_files_are_one_line_errors_naming_file_and_line() {
    let dir = tmpdir("bad");
    let good_header = {
        let p = dir.join("h.jsonl");
        SessionWriter::create(&p, &header())
            .unwrap()
            .finish()
            .unwrap();
        std::fs::read_to_string(&p).unwrap()
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", vec![], "empty"),
        ("binary", vec![0xff, 0xfe, 0x00, 0x13, b'\n', 0x80], "not UTF-8"),
        ("not-json", b"hello world\n".to_vec(), "line 1"),
        (
            "wrong-first",
            b"{\"type\":\"emg\",\"t\":0,\"frames\":[[0,0,0,0,0,0,0,0]]}\n".to_vec(),
            "line 1",
        ),
        (
            "channels",
            format!("{good_header}{{\"type\":\"emg\",\"t\":0.1,\"frames\":[[1,2,3]]}}\n").into_bytes(),
            "line 2",
        ),
        (
            "huge-value",
            format!("{good_header}{{\"type\":\"emg\",\"t\":0.1,\"frames\":[[1,2,3,4,5,6,7,900]]}}\n")
                .into_bytes(),
            "line 2",
        ),
        (
            "nan",
            format!("{good_header}{{\"type\":\"note\",\"t\":NaN,\"text\":\"x\"}}\n").into_bytes(),
            "line 2",
        ),
        (
            "negative-time",
            format!("{good_header}{{\"type\":\"note\",\"t\":-1.0,\"text\":\"x\"}}\n").into_bytes(),
            "line 2",
        ),
        (
            "backwards",
            format!(
                "{good_header}{{\"type\":\"note\",\"t\":2.0,\"text\":\"x\"}}\n{{\"type\":\"note\",\"t\":1.0,\"text\":\"y\"}}\n"
            )
            .into_bytes(),
            "line 3",
        ),
        (
            "huge-quat",
            format!("{good_header}{{\"type\":\"imu\",\"t\":0.1,\"quat\":[1e300,0,0,0]}}\n").into_bytes(),
            "line 2",
        ),
        (
            "mid-file-garbage",
            format!("{good_header}garbage\n{{\"type\":\"note\",\"t\":1.0,\"text\":\"y\"}}\n").into_bytes(),
            "line 2",
        ),
    ];
    for (name, bytes, expect) in cases {
        let path = dir.join(format!("{name}.jsonl"));
        std::fs::write(&path, &bytes).unwrap();
        let err = read_session(&path).expect_err(name).to_string();
        assert!(err.contains(&format!("{name}.jsonl")), "{name}: {err}");
        assert!(err.contains(expect), "{name}: {err}");
        assert!(!err.contains('\n'), "{name}: not one line: {err}");
        eprintln!("{err}");
    }
    // A directory and a missing file.
    assert!(read_session(&dir)
        .unwrap_err()
        .to_string()
        .contains("directory"));
    assert!(read_session(&dir.join("missing.jsonl")).is_err());
}

#[test]
fn a_2_gb_file_is_refused_before_reading() {
    let dir = tmpdir("huge");
    let path = dir.join("huge.jsonl");
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(2_000_000_000).unwrap(); // sparse: costs no disk
    let err = read_session(&path).unwrap_err().to_string();
    assert!(
        err.contains("huge.jsonl") && err.contains("2.0 GB"),
        "{err}"
    );
    let err = myopilot::session::read_epn(&path).unwrap_err().to_string();
    assert!(err.contains("2.0 GB"), "{err}");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn labels_round_trip_atomically_and_bad_labels_name_the_line() {
    let dir = tmpdir("labels");
    let session = dir.join("s.jsonl");
    let path = labels_path(&session);
    assert_eq!(path.file_name().unwrap(), "s.labels.jsonl");
    assert!(read_labels(&path).unwrap().is_empty());
    let labels = vec![
        Label {
            start_s: 3.0,
            end_s: 4.0,
            gesture: Gesture::Open,
            note: String::new(),
        },
        Label {
            start_s: 1.0,
            end_s: 2.0,
            gesture: Gesture::Fist,
            note: "strong".into(),
        },
    ];
    write_labels(&path, &labels).unwrap();
    let back = read_labels(&path).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0].gesture, Gesture::Fist);
    std::fs::write(
        &path,
        "{\"start_s\":1,\"end_s\":2,\"gesture\":\"fist\"}\n{\"start_s\":3,\"end_s\":2,\"gesture\":\"fist\"}\n",
    )
    .unwrap();
    let err = read_labels(&path).unwrap_err().to_string();
    assert!(err.contains("line 2"), "{err}");
    std::fs::write(&path, "{\"start_s\":1,\"end_s\":2,\"gesture\":\"wave\"}\n").unwrap();
    assert!(read_labels(&path)
        .unwrap_err()
        .to_string()
        .contains("line 1"));
}

/// EPN export of a recorded session: without labels it is refused in one line naming the file
/// (exporting it whole would teach one class for all of it), overlapping labels likewise; a
/// failed export leaves no file or the earlier one; with labels, one sample per label.
#[test]
fn a_session_exports_one_epn_sample_per_label_and_never_unlabelled() {
    let dir = tmpdir("export");
    let path = dir.join("s.jsonl");
    write_stream(&path, 2.0);
    let out = dir.join("s.epn.json");
    let export = || export_epn(std::slice::from_ref(&path), &out, None);
    let err = export().unwrap_err().to_string();
    assert!(err.contains("s.jsonl: has no labels"), "{err}");
    assert!(!err.contains('\n'), "{err}");
    assert!(!out.exists());
    std::fs::write(&out, "earlier").unwrap();
    assert!(export().is_err());
    let label = |start_s, end_s, gesture| Label {
        start_s,
        end_s,
        gesture,
        note: String::new(),
    };
    write_labels(
        &labels_path(&path),
        &[
            label(0.2, 1.0, Gesture::Fist),
            label(0.9, 1.5, Gesture::Open),
        ],
    )
    .unwrap();
    let err = export().unwrap_err().to_string();
    assert!(
        err.contains("s.labels.jsonl") && err.contains("overlap"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    write_labels(
        &labels_path(&path),
        &[
            label(1.2, 1.8, Gesture::NoGesture),
            label(0.5, 1.0, Gesture::Fist),
        ],
    )
    .unwrap();
    assert_eq!(export().unwrap(), 2);
    let frames = read_session(&path).unwrap().frames();
    let user = read_epn(&out).unwrap();
    assert_eq!(user.name, "tester");
    let fist = user.find("training/idx_1").unwrap();
    assert_eq!(fist.gesture, Some(Gesture::Fist));
    // 0.5 s of rest before (the recording's start), 0.2 s after (up to the noGesture label).
    assert_eq!(fist.emg.len(), 240);
    assert_eq!(fist.ground_truth_index, Some([101, 200]));
    assert_eq!(fist.start_point, Some(101));
    let emg: Vec<_> = frames[..240].iter().map(|f| f.frame.emg).collect();
    assert_eq!(fist.emg, emg);
    let rest = user.find("training/idx_2").unwrap();
    assert_eq!(rest.gesture, Some(Gesture::NoGesture));
    assert_eq!(rest.emg.len(), 120);
    assert!(rest.ground_truth.is_none());
    assert_eq!(user.split(Split::Testing).count(), 0);
    // The IMU of each sample's stretch at 50 Hz, from the one held onto its first point.
    for s in [fist, rest] {
        assert_eq!(s.imu.len(), s.emg.len() / 4, "{}", s.id);
        assert!(s.frames().iter().all(|f| f.imu_present));
    }
}
