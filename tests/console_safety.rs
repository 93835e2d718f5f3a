//! The interlock and the text fields, driven as an operator drives the console (keys through
//! the shipped keymap, simulated time): everything that changes what drives the platform
//! disarms it and says so, arming is refused where it cannot be meant, calibration takes never
//! move the platform, and no key typed into a field runs a command.

mod common;

use common::{key, message};
use myopilot::console::setup::{ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::console::{Action, App, Screen};
use myopilot::control::HeliSetpoint;
use myopilot::myo::fake::FakeArmband;
use myopilot::myo::fake::{FakeConfig, Fault};
use myopilot::myo::{DriverConfig, LiveArmband, TransportError};
use myopilot::platform::link::LinkConfig;
use std::time::Duration;
use tokio::time::Instant;

fn console(source: SourceSpec, name: &str) -> common::ScratchConsole {
    console_on(source, PlatformSpec::HeliSim, name)
}

/// heli-xbee on a port that does not exist: the link is down, the console's side is real.
fn on_xbee() -> PlatformSpec {
    PlatformSpec::HeliXbee(LinkConfig::new("/nonexistent/ttyUSB9"))
}

fn console_on(source: SourceSpec, platform: PlatformSpec, name: &str) -> common::ScratchConsole {
    common::console(source, platform, &format!("safety-{name}"))
}

fn wait(app: &mut App, s: f64) {
    for _ in 0..(s / 0.01).round() as u64 {
        app.advance(0.01);
    }
}

fn armed_and_flying(app: &mut App) {
    if !app.armed {
        key(app, "a");
    }
    wait(app, 3.0);
    assert!(app.armed, "armed on {:?}: {}", app.screen, message(app));
}

/// The setpoint the platform was last sent.
fn last_setpoint(app: &App) -> Option<HeliSetpoint> {
    app.last_command.map(|c| c.1)
}

#[test]
fn calibrating_disarms_refuses_arming_and_its_takes_never_move_the_platform() {
    let mut app = console(SourceSpec::Synthetic { seed: 1 }, "calibrate");
    armed_and_flying(&mut app);
    key(&mut app, "2");
    assert_eq!(app.screen, Screen::Calibrate);
    assert!(!app.armed);
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
    let held = last_setpoint(&app).expect("the safe command was sent");
    let limits = app.commander.mapping.mapper.limits;
    assert_eq!(
        held,
        held.safe(&limits),
        "what was sent is the safe command"
    );
    // The arm key does not arm here, typed or not.
    for c in "anna".chars() {
        key(&mut app, &c.to_string());
    }
    assert!(!app.armed);
    key(&mut app, "enter");
    key(&mut app, "a");
    assert!(!app.armed, "arming refused on the Calibrate screen");
    assert!(message(&app).contains("not armed"), "{}", message(&app));
    // The guided takes (the practice armband makes each gesture): nothing but the safe command
    // leaves, whatever the loaded profile reads in them.
    for _ in 0..3000 {
        app.advance(0.01);
        if let Some(sp) = last_setpoint(&app) {
            assert_eq!(sp, held, "a calibration take moved the platform");
        }
    }
}

#[test]
fn every_change_of_what_drives_the_platform_disarms_it() {
    // (what the operator does, on a console armed and flying on the synthetic armband)
    let changes: [(&str, &[&str]); 5] = [
        ("replay screen", &["3"]),
        ("profile picked", &["o", "enter"]),
        ("session picked", &["O", "enter"]),
        ("platform switched", &["p"]),
        ("sync take", &["s"]),
    ];
    for (what, keys) in changes {
        let mut app = console(SourceSpec::Synthetic { seed: 2 }, what);
        armed_and_flying(&mut app);
        for k in keys {
            key(&mut app, k);
        }
        assert!(!app.armed, "{what}: still armed");
        assert!(
            message(&app).contains("DISARMED"),
            "{what}: the status line does not say so: {}",
            message(&app)
        );
        if what == "sync take" {
            assert!(
                app.adapt.sync_take.is_some(),
                "the demo profile has a sync reference"
            );
            key(&mut app, "a");
            assert!(!app.armed, "arming refused during the sync take");
            wait(&mut app, 5.0);
            assert!(app.adapt.sync_take.is_none(), "the take ended");
        }
        // Re-arming is the operator's act, and it works.
        key(&mut app, "esc");
        key(&mut app, "1");
        wait(&mut app, 0.5);
        assert!(!app.armed, "{what}: armed again by itself");
        key(&mut app, "a");
        assert!(app.armed, "{what}: cannot arm again: {}", message(&app));
    }
}

#[test]
fn a_text_field_owns_the_keyboard_and_disarms() {
    let mut app = console(SourceSpec::Demo, "note");
    key(&mut app, "3");
    key(&mut app, "a");
    assert!(app.armed, "arming works on Replay: {}", message(&app));
    key(&mut app, "down");
    assert!(app.replay.selected.is_some(), "the demo has labels");
    key(&mut app, "e");
    assert!(app.replay.note_input.is_some());
    assert!(!app.armed, "an open text field disarms");
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
    // Keys that are commands elsewhere are text here: space (stop), o (profile picker),
    // q (quit), a (arm), m (mark), x (export), ? (help).
    let typed = " left hand, o q a m x ?";
    for c in typed.chars() {
        app.handle_key(crossterm::event::KeyEvent::new(
            crossterm::event::KeyCode::Char(c),
            crossterm::event::KeyModifiers::NONE,
        ));
    }
    assert!(!app.quit && app.picker.is_none() && !app.help.open && !app.armed);
    assert_eq!(
        app.replay.note_input.as_deref().map(|n| n.ends_with(typed)),
        Some(true)
    );
    key(&mut app, "enter");
    assert!(app.replay.note_input.is_none());
    let i = app.replay.selected.expect("selected");
    let note = &app.player.as_ref().expect("player").labels[i].note;
    assert!(note.ends_with(typed), "{note:?}");
    // Esc cancels.
    key(&mut app, "e");
    key(&mut app, "z");
    key(&mut app, "esc");
    assert!(app.replay.note_input.is_none());
    let note = &app.player.as_ref().expect("player").labels[i].note;
    assert!(!note.ends_with('z'));
}

#[test]
fn the_script_type_step_types_spaces() {
    let scratch = common::tmpdir("safety-type");
    let mut base = ConsoleOptions::demo();
    base.sessions_dir = scratch.join("sessions");
    base.profiles_dir = scratch.join("profiles");
    let text =
        "key 3\nkey down\nkey e\ntype \"two words \"\nkey enter\nkey e\ntype and more\nkey enter\n";
    let mut app = myopilot::console::script::prepare(text, "type.script", base).expect("prepare");
    myopilot::console::script::run_script(&mut app, text, "type.script").expect("runs");
    let i = app.replay.selected.expect("selected");
    let note = &app.player.as_ref().expect("player").labels[i].note;
    assert!(note.ends_with("two words and more"), "{note:?}");
}

#[test]
fn an_armband_that_fails_while_armed_on_heli_xbee_disarms_before_the_fallback_replay() {
    let mut app = console_on(SourceSpec::Demo, on_xbee(), "fails");
    assert!(!app.armed, "a real platform never starts armed");
    let live = LiveArmband::start_thread(DriverConfig::default(), || async {
        Err::<FakeArmband, _>(TransportError::Other("no Bluetooth adapter (test)".into()))
    });
    app.use_live(live);
    key(&mut app, "a");
    assert!(app.armed, "{}", message(&app));
    for _ in 0..300 {
        std::thread::sleep(std::time::Duration::from_millis(2));
        app.advance(0.01);
        if app.live.is_none() {
            break;
        }
    }
    assert!(app.live.is_none(), "the failed armband was dropped");
    assert!(
        app.player.is_some(),
        "the console goes on with the demo replay"
    );
    assert!(
        !app.armed,
        "the fallback replay must not fly: {}",
        message(&app)
    );
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
    assert!(
        message(&app).contains("no Bluetooth adapter"),
        "{}",
        message(&app)
    );
}

#[test]
fn releasing_the_armband_disarms() {
    let mut app = console(SourceSpec::Demo, "release");
    let fake = FakeArmband::new(Default::default());
    app.use_live(LiveArmband::start_thread(
        DriverConfig::default(),
        move || async move { Ok(fake) },
    ));
    key(&mut app, "a");
    assert!(app.armed);
    app.update(Action::ToggleArmband);
    assert!(app.live.is_none());
    assert!(!app.armed);
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
}

#[tokio::test(start_paused = true)]
async fn an_armband_link_lost_while_armed_on_heli_xbee_disarms_and_stays_disarmed() {
    let emg = common::demo_emg();
    let fake = FakeArmband::new(FakeConfig {
        emg,
        faults: vec![Fault::Disconnect {
            at_s: 10.0,
            absent_s: 2.0,
        }],
        ..Default::default()
    });
    let mut app = console_on(SourceSpec::Demo, on_xbee(), "lost");
    app.use_live(LiveArmband::start_on(fake, DriverConfig::default()));
    let t0 = Instant::now();
    let mut disarmed_at = None;
    for step in 1..=2000u32 {
        let now = f64::from(step) * 0.01;
        tokio::time::sleep_until(t0 + Duration::from_secs_f64(now) + Duration::from_micros(500))
            .await;
        app.advance(0.01);
        if step == 500 {
            key(&mut app, "a");
            assert!(app.armed, "armed while streaming: {}", message(&app));
        }
        if step > 500 && disarmed_at.is_none() && !app.armed {
            disarmed_at = Some(now);
            assert!(
                message(&app).contains("armband link lost"),
                "{}",
                message(&app)
            );
            assert!(message(&app).contains("DISARMED"), "{}", message(&app));
        }
    }
    let at = disarmed_at.expect("the link loss disarmed the console");
    eprintln!("armband lost at 10.0 s (armband time): disarmed at {at:.2} s console time");
    assert!((10.0..11.0).contains(&at), "disarmed at {at}");
    assert!(
        !app.armed,
        "the armband came back; arming is still the operator's act"
    );
    assert!(
        app.live.as_ref().is_some_and(|l| l.connections() >= 2),
        "it reconnected"
    );
}

#[test]
fn quitting_mid_calibration_asks_and_an_existing_profile_name_is_refused() {
    let mut app = console(SourceSpec::Synthetic { seed: 5 }, "calq");
    key(&mut app, "2");
    for c in "demo".chars() {
        key(&mut app, &c.to_string());
    }
    key(&mut app, "enter");
    assert!(
        message(&app).contains("a profile named demo exists"),
        "{}",
        message(&app)
    );
    for _ in 0..4 {
        key(&mut app, "backspace");
    }
    for c in "zoe".chars() {
        key(&mut app, &c.to_string());
    }
    key(&mut app, "enter");
    wait(&mut app, 5.3);
    key(&mut app, "y");
    assert!(app.calibration_unsaved(), "a take was accepted");
    key(&mut app, "q");
    assert!(!app.quit, "q mid-calibration asks first");
    assert!(message(&app).contains("not saved yet"), "{}", message(&app));
    key(&mut app, "esc");
    assert!(!app.quit);
    key(&mut app, "q");
    key(&mut app, "y");
    assert!(app.quit);
}
