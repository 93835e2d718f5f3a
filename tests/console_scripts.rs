//! Every `tests/scripts/*.script` run headless on simulated time, each snapshot compared with
//! its stored copy in `tests/scripts/snapshots/` (insta; `cargo insta review` after a change you
//! mean). The same script gives the same screens byte for byte, so a difference is a change.

mod common;

use myopilot::console::script::{prepare, run_script};
use myopilot::console::setup::ConsoleOptions;
use std::path::Path;

fn run(stem: &str) -> common::Scratch {
    common::portable_kernels();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scripts");
    let path = dir.join(format!("{stem}.script"));
    let text = std::fs::read_to_string(&path).expect("script");
    let scratch = common::tmpdir(&format!("script-{stem}"));
    let mut base = ConsoleOptions::demo();
    base.sessions_dir = scratch.join("sessions");
    base.profiles_dir = scratch.join("profiles");
    let name = format!("tests/scripts/{stem}.script");
    // Scripts name files relative to the repository root.
    std::env::set_current_dir(env!("CARGO_MANIFEST_DIR")).expect("cwd");
    let mut app = prepare(&text, &name, base).unwrap_or_else(|e| panic!("{e}"));
    let snaps = run_script(&mut app, &text, &name).unwrap_or_else(|e| panic!("{e}"));
    assert!(!snaps.is_empty(), "{name} takes no snapshot");
    for s in snaps {
        insta::with_settings!({
            snapshot_path => dir.join("snapshots"),
            prepend_module_to_snapshot => false,
            omit_expression => true,
            description => format!("{name}: snapshot {}", s.name),
        }, {
            insta::assert_snapshot!(format!("{stem}-{}", s.name), s.text);
        });
    }
    scratch
}

#[test]
fn default_start() {
    run("default-start");
}

#[test]
fn help_scroll() {
    run("help-scroll");
}

#[test]
fn operate_flight() {
    run("operate-flight");
}

#[test]
fn replay_annotate() {
    run("replay-annotate");
}

#[test]
fn calibrate_synthetic() {
    let scratch = run("calibrate-synthetic");
    // The saved profile carries the IMU step's neutral pose and range, and loads.
    let profile =
        myopilot::profile::Profile::load(&scratch.join("profiles/anna")).expect("profile");
    let imu = profile.file.imu.expect("an [imu] table");
    let [roll, pitch, yaw] = myopilot::runtime::source::SYNTHETIC_NEUTRAL_DEG;
    assert!((imu.neutral.roll_deg - roll).abs() < 0.5, "{imu:?}");
    assert!((imu.neutral.pitch_deg - pitch).abs() < 0.5, "{imu:?}");
    assert!((imu.neutral.yaw_deg - yaw).abs() < 0.5, "{imu:?}");
    let [pitch_amp, roll_amp] = myopilot::runtime::source::SYNTHETIC_SWEEP_DEG;
    assert!((imu.pitch_range_deg[1] - pitch_amp).abs() < 3.0, "{imu:?}");
    assert!((imu.roll_range_deg[0] + roll_amp).abs() < 3.0, "{imu:?}");
}

#[test]
fn calibrate_quick() {
    let scratch = run("calibrate-quick");
    // The saved profile is the general model's shape with this user's weights, takes and
    // report, no longer a general model, and it loads.
    let dir = scratch.join("profiles/cleo");
    let profile = myopilot::profile::Profile::load(&dir).expect("profile");
    assert!(profile.file.general.is_none());
    assert!(profile.file.trained_on.contains("quick calibration"));
    assert!(profile.file.imu.is_some());
    let report = std::fs::read_to_string(dir.join("report.json")).expect("report");
    assert!(report.contains("\"calibration\": \"quick\""), "{report}");
    let takes = std::fs::read_dir(dir.join("calibration"))
        .expect("takes")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "jsonl"))
        })
        .count();
    // One take of each gesture (and a labels file beside each gesture's).
    assert!(takes >= 6, "{takes}");
}

#[test]
fn calibrate_finish() {
    run("calibrate-finish");
}

#[test]
fn ur5_operate() {
    run("ur5-operate");
}

#[test]
fn ur5_narrow() {
    run("ur5-narrow");
}

#[test]
fn every_script_has_a_test() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scripts");
    let me = include_str!("console_scripts.rs");
    for e in std::fs::read_dir(dir).expect("scripts dir").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(stem) = name.strip_suffix(".script") {
            assert!(
                me.contains(&format!("run(\"{stem}\")")),
                "{name} is not run by a test"
            );
        }
    }
}

#[test]
fn adapt() {
    run("adapt");
}

#[test]
fn feedback() {
    run("feedback");
}

#[test]
fn finish_replay_source() {
    run("finish-replay-source");
}

#[test]
fn fit() {
    run("fit");
}
