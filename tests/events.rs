//! `eval --events` gives the events the console fires: each testing sample of the excerpt
//! replayed alone through the console's pipeline (`runtime::LivePipeline`, frame by frame, as
//! the flight loop feeds it) fires the same gestures at the same points as `eval` writes.

mod common;

use common::{tmpdir, EXCERPT};
use myopilot::gesture::Gesture;
use myopilot::session::Split;
use std::process::Command;

/// Runs `eval --profile PROFILE --data EXCERPT --events` and replays each testing sample alone
/// through the console's pipeline on the same profile: the same events, sample by sample.
/// Returns (samples compared, events fired, events the onset decider fired).
fn compare(profile_dir: &std::path::Path, scratch: &std::path::Path) -> (usize, usize, usize) {
    let file = scratch.join("events.json");
    let out = Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .args(["eval", "--profile"])
        .arg(profile_dir)
        .args(["--data", EXCERPT, "--events"])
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
    let (mut compared, mut fired, mut at_onset) = (0, 0, 0);
    for sample in user.split(Split::Testing) {
        // The console: a fresh pipeline on the profile, one frame at a time.
        let profile = myopilot::profile::Profile::load(profile_dir).expect("profile");
        let mut pipeline = myopilot::runtime::LivePipeline::new(profile).expect("pipeline");
        let mut console = Vec::new();
        for (i, frame) in sample.frames().iter().enumerate() {
            if let Some(ev) = pipeline.push(frame, i as f64 / 200.0).event {
                console.push((ev.gesture, i + 1));
                at_onset += usize::from(ev.at_onset);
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
    (compared, fired, at_onset)
}

#[test]
fn eval_events_are_the_consoles_events_sample_by_sample() {
    common::portable_kernels();
    let scratch = tmpdir("eval-events");
    let old = common::old_profile(&scratch.join("old"));
    let (compared, fired, at_onset) = compare(&old, &scratch);
    // The check compared something: every testing sample, and some of them fired; the profile
    // has no onset model, so the window recognizer fired them all.
    assert_eq!(compared, 6);
    assert!(fired >= 4, "{fired} events");
    assert_eq!(at_onset, 0);
}

#[test]
fn with_an_onset_model_eval_and_the_console_fire_the_decider_first_alike() {
    common::portable_kernels();
    let scratch = tmpdir("eval-events-onset");
    // The demo profile with an onset model fitted on the excerpt's trainingSamples.
    let dir = common::onset_profile(&scratch.join("onset-profile"));
    let reloaded = myopilot::profile::Profile::load(&dir).expect("reloads");
    assert!(reloaded.file.onset.is_some(), "[onset] round-trips");
    let (compared, fired, at_onset) = compare(&dir, &scratch);
    assert_eq!(compared, 6);
    assert!(
        at_onset >= 3,
        "the decider fired {at_onset} of {fired} events"
    );
}

#[test]
fn a_new_profile_file_brings_its_own_decider_or_none() {
    use myopilot::runtime::LivePipeline;
    let scratch = tmpdir("events-set-file");
    let with = myopilot::profile::Profile::load(&common::onset_profile(&scratch.join("p")))
        .expect("onset profile");
    let without = myopilot::profile::Profile::load(&common::old_profile(&scratch.join("old")))
        .expect("old profile");
    let mut pipeline = LivePipeline::new(with).expect("pipeline");
    assert!(pipeline.decides_at_onset());
    // A version without [onset] (an old one, reverted to): the window recognizer alone.
    pipeline.set_file(without.file.clone());
    assert!(!pipeline.decides_at_onset());
    assert!(pipeline.profile.file.onset.is_none());
    // And back: the decider is built again from the file's model.
    let back = myopilot::profile::Profile::load(&scratch.join("p")).expect("onset profile");
    pipeline.set_file(back.file);
    assert!(pipeline.decides_at_onset());
}
