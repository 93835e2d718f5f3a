//! `eval --events` gives the events the console fires: each testing sample of the excerpt
//! replayed alone through the console's pipeline (`runtime::LivePipeline`, frame by frame, as
//! the flight loop feeds it) fires the same gestures at the same points as `eval` writes.

mod common;

use common::{tmpdir, EXCERPT};
use myopilot::gesture::Gesture;
use myopilot::session::Split;
use std::process::Command;

#[test]
fn eval_events_are_the_consoles_events_sample_by_sample() {
    common::portable_kernels();
    let scratch = tmpdir("eval-events");
    let file = scratch.join("events.json");
    let out = Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .args([
            "eval",
            "--profile",
            "profiles/demo",
            "--data",
            EXCERPT,
            "--events",
        ])
        .arg(&file)
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&file).expect("events file")).expect("JSON");
    let user = myopilot::session::read_epn(std::path::Path::new(EXCERPT)).expect("excerpt");
    let by_key = &written[&user.name]["testing"];
    let mut compared = 0;
    let mut fired = 0;
    for sample in user.split(Split::Testing) {
        // The console: a fresh pipeline on the demo profile, one frame at a time.
        let profile =
            myopilot::profile::Profile::load(std::path::Path::new("profiles/demo")).expect("demo");
        let mut pipeline = myopilot::runtime::LivePipeline::new(profile).expect("pipeline");
        let mut console = Vec::new();
        for (i, frame) in sample.frames().iter().enumerate() {
            if let Some(ev) = pipeline.push(frame, i as f64 / 200.0).and_then(|w| w.event) {
                console.push((ev.gesture, i + 1));
            }
        }
        let eval: Vec<(Gesture, usize)> = by_key[&sample.id]
            .as_array()
            .unwrap_or_else(|| panic!("{} has no events entry", sample.id))
            .iter()
            .map(|e| {
                let g: Gesture = serde_json::from_value(e["gesture"].clone()).expect("EPN name");
                (g, e["point"].as_u64().expect("point") as usize)
            })
            .collect();
        assert_eq!(eval, console, "sample {}", sample.id);
        compared += 1;
        fired += console.len();
    }
    // The check compared something: every testing sample, and some of them fired.
    assert_eq!(compared, 6);
    assert!(fired >= 4, "{fired} events");
}
