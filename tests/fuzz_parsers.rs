//! Property tests (proptest) of every parser that reads outside input: whatever the bytes, the
//! answer is a value or an error naming the file, never a panic.

mod common;

use common::tmpdir;
use myopilot::session::{read_epn, read_labels, read_session};
use myopilot::signal::{Featurizer, FeaturizerConfig, Frame};
use proptest::prelude::*;

const HEADER: &str = r#"{"type":"header","format":"myopilot-session","version":1,"device":{"name":"Myo Armband"},"emg_rate_hz":200.0,"imu_rate_hz":50.0,"start_time":"2026-01-01T00:00:00Z","imu":"real"}"#;

/// Lines that look like records, with their fields shuffled among plausible and hostile values.
fn record_line() -> impl Strategy<Value = String> {
    let value = prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e308".to_string()),
        Just("NaN".to_string()),
        Just("\"x\"".to_string()),
        Just("null".to_string()),
        Just("[1,2,3,4,5,6,7,8]".to_string()),
        Just("[[1,2,3,4,5,6,7,8]]".to_string()),
        Just("[[1,2,3,4,5,6,7,800]]".to_string()),
        Just("[1,0,0,0]".to_string()),
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
    ];
    let kind = prop_oneof![
        Just("emg"),
        Just("imu"),
        Just("battery"),
        Just("prediction"),
        Just("gesture"),
        Just("command"),
        Just("note"),
        Just("future_thing"),
    ];
    let field = prop_oneof![
        Just("t"),
        Just("frames"),
        Just("quat"),
        Just("percent"),
        Just("gesture"),
        Just("q"),
        Just("confidence"),
        Just("text"),
        Just("setpoint"),
    ];
    (kind, prop::collection::vec((field, value), 0..5)).prop_map(|(k, fields)| {
        let body: Vec<String> = fields.iter().map(|(f, v)| format!("\"{f}\":{v}")).collect();
        format!("{{\"type\":\"{k}\",{}}}", body.join(",")).replace(",}", "}")
    })
}

proptest! {
    // PROPTEST_CASES=N runs longer (the README gives the long run's figure).
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(300),
        .. ProptestConfig::default()
    })]

    #[test]
    fn session_reader_never_panics_on_raw_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let dir = tmpdir("fuzz-raw");
        let path = dir.join("f.jsonl");
        std::fs::write(&path, &bytes).unwrap();
        if let Err(e) = read_session(&path) {
            prop_assert!(e.to_string().contains("f.jsonl"));
        }
        let _ = read_labels(&path);
    }

    #[test]
    fn session_reader_never_panics_on_hostile_records(
        lines in prop::collection::vec(record_line(), 0..12),
        cut in 0usize..400,
    ) {
        let dir = tmpdir("fuzz-records");
        let path = dir.join("r.jsonl");
        let mut text = format!("{HEADER}\n{}\n", lines.join("\n"));
        // Sometimes tear the end, as a crash would.
        if cut < text.len() && cut % 3 == 0 {
            text.truncate(text.len() - cut.min(text.len() - HEADER.len() - 1));
        }
        std::fs::write(&path, text.as_bytes()).unwrap();
        match read_session(&path) {
            Ok(s) => {
                for r in &s.records {
                    prop_assert!(r.validate().is_ok());
                }
                let _ = s.frames();
                let _ = myopilot::session::SessionInfo::of(&s);
            }
            Err(e) => prop_assert!(e.to_string().contains("r.jsonl")),
        }
    }

    #[test]
    fn epn_reader_never_panics_on_mutated_files(
        flips in prop::collection::vec((0usize..1200, any::<u8>()), 0..6),
        cut in 0usize..1200,
    ) {
        let base = br#"{"userInfo":{"name":"u"},"trainingSamples":{"idx_1":{"gestureName":"fist","emg":{"ch1":[0.0,0.5],"ch2":[0,0],"ch3":[0,0],"ch4":[0,0],"ch5":[0,0],"ch6":[0,0],"ch7":[0,0],"ch8":[0,-1]},"groundTruth":[0,1],"groundTruthIndex":[2,2],"quaternion":{"quaternion1":[1,0,0,0]},"gyroscope":{"x":[0],"y":[0],"z":[0]}}}}"#;
        let mut bytes = base.to_vec();
        for (at, b) in flips {
            let i = at % bytes.len();
            bytes[i] = b;
        }
        bytes.truncate(bytes.len() - cut.min(bytes.len()) / 4);
        let dir = tmpdir("fuzz-epn");
        let path = dir.join("u.json");
        std::fs::write(&path, &bytes).unwrap();
        match read_epn(&path) {
            Ok(user) => {
                for s in &user.samples {
                    let _ = s.frames();
                }
            }
            Err(e) => prop_assert!(e.to_string().contains("u.json")),
        }
    }

    #[test]
    fn featurizer_never_panics_and_stays_finite_on_extreme_frames(
        values in prop::collection::vec(prop_oneof![Just(-1.0f32), Just(0.9921875f32), -1.0f32..1.0], 12..40),
    ) {
        let mut f = Featurizer::new(FeaturizerConfig::default()).unwrap();
        for i in 0..400 {
            let v = values[i % values.len()];
            let frame = Frame { emg: [v; 8], quat: [v, -v, v, 1.0], imu_present: true };
            if let Some(o) = f.push(&frame) {
                prop_assert!(o.data.iter().all(|x| x.is_finite() && *x >= 0.0));
            }
        }
    }
}
