//! The findings of the console's fresh-eye trial that moved or froze an armed machine or lost
//! the user's work (issue 29), one regression test each, driven as an operator drives the
//! console: keys through the shipped keymap, simulated time.

mod common;

use common::{key, message};
use myopilot::console::setup::{ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::console::{Action, App};
use myopilot::platform::heli::station::HELI_SIM;

fn wait(app: &mut App, s: f64) {
    for _ in 0..(s / 0.01).round() as u64 {
        app.advance(0.01);
    }
}

/// A scripted console on the bundled demo with a user's own profile `fred` (a copy of the
/// demo's files), so a model can be kept as a new version.
fn with_own_profile(name: &str) -> common::ScratchConsole {
    common::portable_kernels();
    let scratch = common::tmpdir(name);
    let fred = scratch.join("profiles/fred");
    std::fs::create_dir_all(&fred).expect("profile folder");
    for f in ["profile.toml", "model.safetensors", "report.json"] {
        std::fs::copy(std::path::Path::new("profiles/demo").join(f), fred.join(f)).expect("copy");
    }
    let mut options = ConsoleOptions::demo().scripted();
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    options.profile = Some("fred".into());
    let app = myopilot::console::setup::build(&options).expect("console");
    common::ScratchConsole { app, scratch }
}

#[test]
fn keeping_the_learned_model_while_armed_neither_freezes_nor_flies_on() {
    // Finding 1: with the learned model in use its variables are the ones recognising, and
    // keeping it (W) locked that map twice: the loop froze with the screen saying ARMED.
    let mut app = with_own_profile("keep-armed");
    wait(&mut app, 2.0);
    assert!(app.armed());
    let (net, varmap) = {
        let p = &app.pipeline().expect("fred").profile;
        (p.net.clone(), p.varmap.clone())
    };
    app.adapt.kept = 1;
    app.adapt.learned_in_use = true;
    app.adapt.learning_model = Some((net, varmap));
    key(&mut app, "W");
    assert!(
        !app.armed(),
        "a version kept changes the model: disarmed first"
    );
    assert!(
        message(&app).contains("saved as model v2"),
        "{}",
        message(&app)
    );
    let fred = app.scratch.join("profiles/fred");
    assert!(fred.join("history/model-v1.safetensors").is_file());
    let toml = std::fs::read_to_string(fred.join("profile.toml")).expect("profile");
    assert!(toml.contains("model_version = 2"), "{toml}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(fred.join("model.safetensors"))
            .expect("model")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o644, "readable as the other profile files");
    }
    assert_eq!(
        app.pipeline().expect("fred").profile.file.model_version,
        2,
        "the model in use is the version saved"
    );
    // The loop goes on: time passes, the stop works.
    wait(&mut app, 0.5);
    key(&mut app, "space");
    assert!(app.stopped(), "{}", message(&app));
}

#[test]
fn feedback_learned_while_armed_waits_for_the_disarm() {
    // Finding 3: feedback put a learned model in use under an armed machine.
    let mut app = with_own_profile("learn-armed");
    wait(&mut app, 2.0);
    assert!(app.armed());
    let before = app.pipeline().expect("fred").profile.varmap.data() as *const _;
    let (net, varmap) = {
        let p = &app.pipeline().expect("fred").profile;
        myopilot::hgr::feedback::clone_model(&p.net, &p.varmap).expect("copy")
    };
    let learned = varmap.data() as *const _;
    app.apply_effects(vec![myopilot::console::effect::Effect::UseModel(Box::new(
        myopilot::runtime::flight::ModelUpdate {
            model: Some((net, varmap)),
            file: None,
            rotation: None,
            why: myopilot::runtime::Change::Model,
            learned: true,
        },
    ))]);
    assert!(app.armed(), "learning never disarms the flight by itself");
    assert!(message(&app).contains("next disarm"), "{}", message(&app));
    wait(&mut app, 1.0);
    let in_use = app.pipeline().expect("fred").profile.varmap.data() as *const _;
    assert_eq!(in_use, before, "not in use while armed");
    key(&mut app, "a");
    let in_use = app.pipeline().expect("fred").profile.varmap.data() as *const _;
    assert_eq!(in_use, learned, "in use from the disarm");
    assert!(message(&app).contains("in use now"), "{}", message(&app));
}

#[test]
fn a_terminal_too_small_disarms_and_arming_waits_for_the_panel() {
    // Finding 4: at 70×20 the armed helicopter followed gestures with no panel on screen.
    let mut c = common::console(SourceSpec::Demo, PlatformSpec::of(&HELI_SIM), "small");
    let app = &mut c.app;
    app.resize(100, 30);
    wait(app, 1.0);
    assert!(app.armed());
    app.resize(70, 20);
    assert!(!app.armed(), "out of sight: disarmed");
    assert!(
        message(app).contains("terminal too small"),
        "{}",
        message(app)
    );
    key(app, "a");
    assert!(!app.armed(), "no arming below 80×24");
    app.resize(80, 24);
    wait(app, 0.5);
    assert!(!app.armed(), "shown again: arming is still the operator's");
    key(app, "a");
    assert!(app.armed(), "{}", message(app));
}

#[test]
fn the_replay_screen_never_flies_and_its_seeks_and_speed_move_no_armed_machine() {
    // Finding 4: arming was allowed on Replay, where the platform is never shown.
    let mut c = common::console(SourceSpec::Demo, PlatformSpec::of(&HELI_SIM), "replay-arm");
    let app = &mut c.app;
    assert!(app.armed());
    key(app, "3");
    assert!(!app.armed());
    key(app, "a");
    assert!(!app.armed(), "{}", message(app));
    for k in ["left", "right", "[", "]", ".", "tab"] {
        key(app, k);
        assert!(!app.armed(), "{k}");
    }
    // On Operate the replay's play/pause key goes through the loop too: armed, it disarms.
    key(app, "1");
    key(app, "a");
    assert!(app.armed(), "{}", message(app));
    key(app, ".");
    assert!(!app.armed(), "pausing the data that drives it disarms");
    assert!(message(app).contains("replay paused"), "{}", message(app));
}

#[test]
fn picking_another_session_asks_before_the_unsaved_labels_go() {
    // Finding 5: Delete a label, O, pick another session, Enter: the edit was gone.
    let mut c = common::console(SourceSpec::Demo, PlatformSpec::of(&HELI_SIM), "labels-pick");
    let app = &mut c.app;
    key(app, "3");
    key(app, "down");
    let n = app.player().expect("demo").labels.len();
    key(app, "delete");
    assert!(app.replay.dirty, "{}", message(app));
    let pick = |app: &mut App| {
        key(app, "O");
        assert!(app.picker.is_some(), "{}", message(app));
        key(app, "enter");
    };
    pick(app);
    assert!(app.quit_asked.is_some(), "asked: {}", message(app));
    assert!(message(app).contains("not saved"), "{}", message(app));
    key(app, "esc");
    assert!(app.replay.dirty, "stayed, the edit kept");
    assert_eq!(app.player().expect("demo").labels.len(), n - 1);
    // y saves them (as a copy of the bundled demo), then opens the session picked.
    pick(app);
    key(app, "y");
    assert!(!app.replay.dirty, "{}", message(app));
    let saved = std::fs::read_dir(c.scratch.join("sessions"))
        .expect("the copy's folder")
        .flatten()
        .any(|e| e.file_name().to_string_lossy().ends_with(".labels.jsonl"));
    assert!(saved, "the labels were saved before the session changed");
    let app = &mut c.app;
    // n opens without saving, after the question.
    key(app, "3");
    key(app, "down");
    key(app, "delete");
    assert!(app.replay.dirty);
    pick(app);
    key(app, "n");
    assert!(
        !app.replay.dirty,
        "the other session is open: {}",
        message(app)
    );
    app.update(Action::Back);
}

#[test]
fn a_recalibration_goes_only_to_the_profile_it_was_made_for() {
    // Helper trial: takes for fred, another profile picked, the result was saved into that one.
    let mut app = with_own_profile("recal-other");
    std::fs::create_dir_all(app.scratch.join("profiles/other")).expect("folder");
    for f in ["profile.toml", "model.safetensors", "report.json"] {
        std::fs::copy(
            std::path::Path::new("profiles/demo").join(f),
            app.scratch.join("profiles/other").join(f),
        )
        .expect("copy");
    }
    key(&mut app, "2");
    key(&mut app, "tab");
    assert!(app.calibration.recalibrate, "{}", message(&app));
    // One take, accepted (the replay's stretch is taken as the cued gesture).
    key(&mut app, "enter");
    wait(&mut app, 6.0);
    key(&mut app, "y");
    assert!(!app.calibration.takes.is_empty(), "{}", message(&app));
    // Another profile picked: asked first; Esc keeps the takes and the profile.
    key(&mut app, "o");
    let i = app
        .picker
        .as_ref()
        .and_then(|p| p.items.iter().position(|(l, _)| l == "other"))
        .expect("other listed");
    for _ in 0..i {
        key(&mut app, "down");
    }
    key(&mut app, "enter");
    assert!(message(&app).contains("not saved"), "{}", message(&app));
    key(&mut app, "esc");
    assert_eq!(app.profile_name(), "fred");
    assert!(!app.calibration.takes.is_empty());
}

#[test]
fn quitting_with_a_learned_model_not_kept_asks() {
    let mut app = with_own_profile("learned-quit");
    app.adapt.kept = 2;
    app.adapt.learned_in_use = true;
    key(&mut app, "q");
    assert!(!app.quit, "quit without a question");
    assert!(message(&app).contains("not kept"), "{}", message(&app));
    key(&mut app, "esc");
    assert!(!app.quit);
    key(&mut app, "q");
    key(&mut app, "y");
    assert!(app.quit);
}
