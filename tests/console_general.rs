//! The general model in the console: the bundled one loads, the none calibration turns it to
//! a new user without training, the modes are refused when it is missing, and the general
//! model itself is never recalibrated in place.

mod common;

use common::{key, message};
use myopilot::console::calibrate::{CalibrationMode, Phase};
use myopilot::console::setup::{PlatformSpec, SourceSpec};
use myopilot::platform::heli::station::HELI_SIM;

fn practice(name: &str) -> common::ScratchConsole {
    common::console(
        SourceSpec::Synthetic { seed: 1 },
        PlatformSpec::of(&HELI_SIM),
        name,
    )
}

fn advance_s(app: &mut myopilot::console::App, s: f64) {
    for _ in 0..(s / 0.01).round() as usize {
        app.advance(0.01);
    }
}

#[test]
fn the_bundled_general_model_loads_and_says_what_it_was_trained_on() {
    let g = myopilot::console::bundled::general_profile().expect("profiles/general");
    let general = g.file.general.as_ref().expect("a [general] table");
    assert!(!general.users.is_empty());
    assert!(
        g.file.sync.is_some(),
        "the canonical pod order's waveOut pattern"
    );
    // The copy on disk is the one compiled in.
    let disk = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/general");
    let on_disk = myopilot::profile::Profile::load(&disk).expect("profiles/general on disk");
    assert_eq!(
        common::all_weights(&on_disk.varmap),
        common::all_weights(&g.varmap)
    );
}

#[test]
fn the_none_calibration_turns_the_general_model_to_the_user_without_training() {
    let mut c = practice("general-none");
    let app = &mut c.app;
    key(app, "2");
    key(app, "right");
    key(app, "right");
    assert_eq!(app.calibration.mode, CalibrationMode::SyncOnly);
    for ch in ["d", "a", "n"] {
        key(app, ch);
    }
    key(app, "enter");
    advance_s(app, 5.3);
    assert!(matches!(app.calibration.phase, Phase::Review(_)));
    key(app, "y");
    // The practice armband has an IMU: its neutral hold and sweep, then the result.
    advance_s(app, 12.5);
    assert!(matches!(app.calibration.phase, Phase::PoseReview(_)));
    key(app, "y");
    advance_s(app, 0.1);
    assert!(
        matches!(app.calibration.phase, Phase::Recalibrated(_)),
        "{}",
        message(app)
    );
    key(app, "y");
    assert!(
        matches!(&app.calibration.phase, Phase::Saved(n, None) if n == "dan"),
        "{}",
        message(app)
    );
    let saved = myopilot::profile::Profile::load(&c.scratch.join("profiles/dan")).expect("dan");
    let general = myopilot::console::bundled::general_profile().expect("general");
    // No training: the general model's weights, this user's name, takes and turn.
    assert_eq!(
        common::all_weights(&saved.varmap),
        common::all_weights(&general.varmap)
    );
    assert!(saved.file.general.is_none());
    assert_eq!(saved.file.user, "dan");
    assert_eq!(saved.file.sync, general.file.sync);
    assert!(saved.file.trained_on.contains("none calibration"));
    // In use, with its turn applied to the frames.
    assert_eq!(app.profile_name(), "dan");
    let pl = app.pipeline().expect("in use");
    let want = saved
        .file
        .rotation
        .unwrap_or(myopilot::hgr::adapt::Rotation::IDENTITY);
    assert_eq!(pl.rotation, want);
}

#[test]
fn without_a_general_model_only_the_full_calibration_is_offered() {
    let mut c = practice("general-missing");
    let app = &mut c.app;
    app.general = None;
    key(app, "2");
    key(app, "right");
    assert_eq!(app.calibration.mode, CalibrationMode::Full);
    assert!(
        message(app).contains("no general model"),
        "{}",
        message(app)
    );
}

#[test]
fn the_general_model_in_use_is_not_recalibrated_in_place() {
    let mut c = practice("general-inuse");
    let app = &mut c.app;
    let general = myopilot::console::bundled::general_profile().expect("general");
    app.flight.use_profile(
        "general".into(),
        myopilot::runtime::LivePipeline::new(general).expect("pipeline"),
    );
    key(app, "2");
    key(app, "tab");
    assert!(!app.calibration.recalibrate);
    assert!(
        message(app).contains("general model is everyone's"),
        "{}",
        message(app)
    );
}
