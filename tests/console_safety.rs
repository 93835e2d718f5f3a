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
use myopilot::platform::heli::station::{HELI_SIM, HELI_XBEE};
use myopilot::platform::link::LinkConfig;
use myopilot::platform::ur5::station::UR5_SIM;
use std::time::Duration;
use tokio::time::Instant;

fn console(source: SourceSpec, name: &str) -> common::ScratchConsole {
    console_on(source, PlatformSpec::of(&HELI_SIM), name)
}

/// heli-xbee on a port that does not exist: the link is down, the console's side is real.
fn on_xbee() -> PlatformSpec {
    PlatformSpec::over(&HELI_XBEE, LinkConfig::new("/nonexistent/ttyUSB9"))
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
    if !app.armed() {
        key(app, "a");
    }
    wait(app, 3.0);
    assert!(app.armed(), "armed on {:?}: {}", app.screen, message(app));
}

/// The setpoint the platform was last sent.
fn last_setpoint(app: &App) -> Option<HeliSetpoint> {
    app.last_command().map(|c| c.1)
}

#[test]
fn calibrating_disarms_refuses_arming_and_its_takes_never_move_the_platform() {
    let mut app = console(SourceSpec::Synthetic { seed: 1 }, "calibrate");
    armed_and_flying(&mut app);
    key(&mut app, "2");
    assert_eq!(app.screen, Screen::Calibrate);
    assert!(!app.armed());
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
    let held = last_setpoint(&app).expect("the safe command was sent");
    let limits = common::heli_mapper(&app).limits;
    assert_eq!(
        held,
        held.safe(&limits),
        "what was sent is the safe command"
    );
    // The arm key does not arm here, typed or not.
    for c in "anna".chars() {
        key(&mut app, &c.to_string());
    }
    assert!(!app.armed());
    key(&mut app, "enter");
    key(&mut app, "a");
    assert!(!app.armed(), "arming refused on the Calibrate screen");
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
        // The first key disarms already (a picker covers the platform) and says so.
        key(&mut app, keys[0]);
        assert!(!app.armed(), "{what}: still armed");
        assert!(
            message(&app).contains("DISARMED"),
            "{what}: the status line does not say so: {}",
            message(&app)
        );
        for k in &keys[1..] {
            key(&mut app, k);
        }
        assert!(!app.armed(), "{what}: armed again");
        if what == "sync take" {
            assert!(
                app.adapt.sync_take.is_some(),
                "the demo profile has a sync reference"
            );
            key(&mut app, "a");
            assert!(!app.armed(), "arming refused during the sync take");
            wait(&mut app, 5.0);
            assert!(app.adapt.sync_take.is_none(), "the take ended");
        }
        // Re-arming is the operator's act, and it works.
        key(&mut app, "esc");
        key(&mut app, "1");
        wait(&mut app, 0.5);
        assert!(!app.armed(), "{what}: armed again by itself");
        key(&mut app, "a");
        assert!(app.armed(), "{what}: cannot arm again: {}", message(&app));
    }
}

#[test]
fn a_text_field_owns_the_keyboard_and_disarms() {
    let mut app = console(SourceSpec::Demo, "note");
    assert!(app.armed(), "the simulation starts armed");
    key(&mut app, "3");
    // Replay shows no platform: it is disarmed there and arming is refused (out of sight).
    assert!(!app.armed(), "the Replay screen disarms");
    key(&mut app, "a");
    assert!(!app.armed(), "arming refused on Replay: {}", message(&app));
    assert!(message(&app).contains("out of sight"), "{}", message(&app));
    key(&mut app, "down");
    assert!(app.replay.selected.is_some(), "the demo has labels");
    key(&mut app, "e");
    assert!(app.replay.note_input.is_some());
    assert!(!app.armed(), "an open text field never runs armed");
    // Keys that are commands elsewhere are text here: space (stop), o (profile picker),
    // q (quit), a (arm), m (mark), x (export), ? (help).
    let typed = " left hand, o q a m x ?";
    for c in typed.chars() {
        app.handle_key(crossterm::event::KeyEvent::new(
            crossterm::event::KeyCode::Char(c),
            crossterm::event::KeyModifiers::NONE,
        ));
    }
    assert!(!app.quit && app.picker.is_none() && !app.help.open && !app.armed());
    assert_eq!(
        app.replay.note_input.as_deref().map(|n| n.ends_with(typed)),
        Some(true)
    );
    key(&mut app, "enter");
    assert!(app.replay.note_input.is_none());
    let i = app.replay.selected.expect("selected");
    let note = &app.player().expect("player").labels[i].note;
    assert!(note.ends_with(typed), "{note:?}");
    // Esc cancels.
    key(&mut app, "e");
    key(&mut app, "z");
    key(&mut app, "esc");
    assert!(app.replay.note_input.is_none());
    let note = &app.player().expect("player").labels[i].note;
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
    let note = &app.player().expect("player").labels[i].note;
    assert!(note.ends_with("two words and more"), "{note:?}");
}

#[test]
fn an_armband_that_fails_while_armed_disarms_before_the_fallback_replay() {
    let mut app = console(SourceSpec::Demo, "fails");
    let live = LiveArmband::start_thread(DriverConfig::default(), || async {
        Err::<FakeArmband, _>(TransportError::Other("no Bluetooth adapter (test)".into()))
    });
    app.use_live(live);
    if !app.armed() {
        key(&mut app, "a");
    }
    assert!(app.armed(), "{}", message(&app));
    for _ in 0..300 {
        std::thread::sleep(std::time::Duration::from_millis(2));
        app.advance(0.01);
        if app.flight.live().is_none() {
            break;
        }
    }
    assert!(
        app.flight.live().is_none(),
        "the failed armband was dropped"
    );
    assert!(
        app.player().is_some(),
        "the console goes on with the demo replay"
    );
    assert!(
        !app.armed(),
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
    assert!(app.armed());
    app.update(Action::ToggleArmband);
    assert!(app.flight.live().is_none());
    assert!(!app.armed());
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
}

#[tokio::test(start_paused = true)]
async fn an_armband_link_lost_while_armed_disarms_and_stays_disarmed() {
    let emg = common::demo_emg();
    let fake = FakeArmband::new(FakeConfig {
        emg,
        faults: vec![Fault::Disconnect {
            at_s: 10.0,
            absent_s: 2.0,
        }],
        ..Default::default()
    });
    let mut app = console(SourceSpec::Demo, "lost");
    app.use_live(LiveArmband::start_on(fake, DriverConfig::default()));
    let t0 = Instant::now();
    let mut disarmed_at = None;
    for step in 1..=2000u32 {
        let now = f64::from(step) * 0.01;
        tokio::time::sleep_until(t0 + Duration::from_secs_f64(now) + Duration::from_micros(500))
            .await;
        app.advance(0.01);
        if step == 500 {
            if !app.armed() {
                key(&mut app, "a");
            }
            assert!(app.armed(), "armed while streaming: {}", message(&app));
        }
        if step > 500 && disarmed_at.is_none() && !app.armed() {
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
        !app.armed(),
        "the armband came back; arming is still the operator's act"
    );
    assert!(
        app.flight.live().is_some_and(|l| l.connections() >= 2),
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
    assert!(message(&app).contains("are not saved"), "{}", message(&app));
    key(&mut app, "esc");
    assert!(!app.quit);
    key(&mut app, "q");
    key(&mut app, "y");
    assert!(app.quit);
}

/// Unsaved calibration takes (one accepted on the Calibrate screen) and changed, unsaved
/// replay labels (one deleted on the Replay screen), back on Operate.
fn takes_and_labels_unsaved(name: &str) -> common::ScratchConsole {
    let mut app = console(SourceSpec::Demo, name);
    key(&mut app, "3");
    key(&mut app, "down");
    key(&mut app, "delete");
    assert!(app.replay.dirty, "a label was deleted: {}", message(&app));
    key(&mut app, "2");
    for c in "zoe".chars() {
        key(&mut app, &c.to_string());
    }
    key(&mut app, "enter");
    wait(&mut app, 5.3);
    key(&mut app, "y");
    assert!(app.calibration_unsaved(), "a take was accepted");
    key(&mut app, "1");
    app
}

#[test]
fn quitting_asks_about_the_unsaved_takes_and_then_about_the_unsaved_labels() {
    // n on the takes' question stays (it used to quit, losing the labels unasked).
    let mut app = takes_and_labels_unsaved("quit-both-n");
    key(&mut app, "q");
    assert!(!app.quit);
    let m = message(&app);
    assert!(m.contains("take(s) are not saved"), "{m}");
    assert!(
        m.contains("n or esc stay"),
        "every key says what it does: {m}"
    );
    key(&mut app, "n");
    assert!(!app.quit, "n on the takes' question stays");
    assert!(app.replay.dirty && app.calibration_unsaved());
    // y loses the takes, then the labels are asked about on their own.
    key(&mut app, "q");
    key(&mut app, "y");
    assert!(!app.quit, "the labels are not answered for yet");
    let m = message(&app);
    assert!(
        m.contains("y save labels and quit")
            && m.contains("n quit without saving")
            && m.contains("esc stay"),
        "{m}"
    );
    key(&mut app, "esc");
    assert!(!app.quit, "esc stays");
    assert!(
        app.replay.dirty && app.calibration_unsaved(),
        "nothing lost"
    );
    key(&mut app, "q");
    key(&mut app, "y");
    key(&mut app, "n");
    assert!(app.quit, "both answered: quit without saving");
}

#[test]
fn the_stop_acts_while_the_quit_question_is_open() {
    let mut app = takes_and_labels_unsaved("quit-stop");
    key(&mut app, "a");
    assert!(app.armed(), "{}", message(&app));
    key(&mut app, "q");
    assert!(app.quit_asked.is_some());
    key(&mut app, "space");
    assert!(!app.armed() && app.stopped(), "the stop stopped");
    assert!(!app.quit && app.quit_asked.is_none(), "and stayed");
}

#[test]
fn an_open_picker_or_the_help_owns_the_keyboard_but_the_stop_still_stops() {
    for opener in ["o", "?"] {
        let mut app = console(SourceSpec::Demo, "modal");
        armed_and_flying(&mut app);
        key(&mut app, opener);
        assert!(app.picker.is_some() || app.help.open, "{opener} opened");
        // The overlay hides the platform: it is disarmed under it (I4), and says so.
        assert!(!app.armed(), "{opener}: flying blind under the overlay");
        assert!(message(&app).contains("DISARMED"), "{}", message(&app));
        let platform = app.platform_name();
        for k in ["2", "3", "a", "p", "m", "r", "q", "O", "z"] {
            key(&mut app, k);
        }
        assert_eq!(
            app.screen,
            Screen::Operate,
            "{opener}: no screen change behind"
        );
        assert!(
            !app.armed(),
            "{opener}: the arm key reached the console under the overlay"
        );
        assert_eq!(
            app.platform_name(),
            platform,
            "{opener}: no platform switch"
        );
        assert!(app.recording().is_none(), "{opener}: no recording");
        assert!(!app.quit, "{opener}: q is not the overlay's");
        assert!(
            app.picker.is_some() || app.help.open,
            "{opener}: still open"
        );
        key(&mut app, "space");
        assert!(!app.armed() && app.stopped(), "{opener}: the stop stopped");
        assert!(message(&app).contains("STOP"), "{}", message(&app));
        key(&mut app, "esc");
        assert!(
            app.picker.is_none() && !app.help.open,
            "{opener}: esc closed it"
        );
    }
}

#[test]
fn typing_while_a_picker_is_open_never_fills_the_calibration_name() {
    let mut app = console(SourceSpec::Demo, "modal-name");
    key(&mut app, "2");
    assert!(app.text_field_open(), "the name field is open");
    // A picker opening over the field (an armband scan's report does).
    app.picker = Some(myopilot::console::pickers::Picker {
        kind: myopilot::console::pickers::PickerKind::Gesture,
        items: Vec::new(),
        selected: 0,
    });
    for c in "zoe".chars() {
        key(&mut app, &c.to_string());
    }
    assert_eq!(app.calibration.name, "", "the picker took the keys");
    key(&mut app, "esc");
    assert!(app.picker.is_none());
    key(&mut app, "z");
    assert_eq!(app.calibration.name, "z", "the field has the keys again");
}

#[test]
fn a_terminal_too_small_to_show_the_console_takes_only_stop_and_quit() {
    let mut app = console(SourceSpec::Demo, "small");
    armed_and_flying(&mut app);
    app.size = Some((70, 20));
    let platform = app.platform_name();
    for k in ["2", "3", "a", "p", "o", "?", "r", "m"] {
        key(&mut app, k);
    }
    assert_eq!(app.screen, Screen::Operate);
    assert!(app.armed(), "the arm key did nothing");
    assert_eq!(app.platform_name(), platform);
    assert!(app.picker.is_none() && !app.help.open && app.recording().is_none());
    // The arm state and the stop stay in sight.
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(70, 20)).expect("tty");
    t.draw(|f| myopilot::console::draw::draw(&app, f))
        .expect("draw");
    let shown = myopilot::console::script::screen_text(&t);
    assert!(
        shown.contains("ARMED") && shown.contains("space stops"),
        "{shown}"
    );
    key(&mut app, "space");
    assert!(!app.armed() && app.stopped(), "the stop stopped");
    key(&mut app, "q");
    assert!(app.quit, "q quits");
}

#[test]
fn a_new_platform_starts_from_its_rest_pose_not_the_old_ones_setpoint() {
    let mut app = console(SourceSpec::Demo, "switch-rest");
    let rest = common::heli_mapper(&app).setpoint();
    // heli-sim → ur5-sim → a fresh heli-sim, then armed: nothing jumps to where the old one
    // was.
    key(&mut app, "p");
    key(&mut app, "p");
    assert_eq!(app.platform_name(), "heli-sim");
    assert_eq!(common::heli_mapper(&app).setpoint(), rest);
    key(&mut app, "a");
    assert!(app.armed(), "{}", message(&app));
    app.advance(0.01);
    let sent = last_setpoint(&app).expect("a setpoint");
    assert!(sent.travel_deg.abs() < 1e-9, "{sent:?}");
}

#[test]
fn leaving_the_calibrate_screen_mid_take_drops_the_take_and_typing_comes_back_to_the_name() {
    let mut app = console(SourceSpec::Synthetic { seed: 1 }, "leave-take");
    key(&mut app, "2");
    for ch in ["e", "v", "a"] {
        key(&mut app, ch);
    }
    key(&mut app, "enter");
    wait(&mut app, 2.0);
    assert!(matches!(
        app.calibration.phase,
        myopilot::console::calibrate::Phase::Recording { .. }
    ));
    key(&mut app, "esc");
    assert_eq!(app.screen, Screen::Operate);
    assert!(
        message(&app).contains("take in progress was dropped"),
        "{}",
        message(&app)
    );
    // Nothing records out of sight.
    wait(&mut app, 6.0);
    assert!(matches!(
        app.calibration.phase,
        myopilot::console::calibrate::Phase::Setup
    ));
    // Back on Calibrate the name field has the keys again: `q` is a letter, not quit.
    key(&mut app, "2");
    key(&mut app, "q");
    assert!(!app.quit);
    assert_eq!(app.calibration.name, "evaq");
}

#[test]
fn each_platform_switch_says_disarmed_once() {
    let mut app = console_on(SourceSpec::Demo, on_xbee(), "disarm-once");
    // heli-xbee → ur5-sim → heli-sim → heli-xbee, armed before each switch where it can be
    // (heli-xbee's link is down here: arming it is refused).
    key(&mut app, "a");
    assert!(!app.armed(), "armed with the radio link down");
    assert!(message(&app).contains("radio link is"), "{}", message(&app));
    for next in ["ur5-sim", "heli-sim", "heli-xbee"] {
        if app.platform_name() != "heli-xbee" {
            key(&mut app, "a");
            assert!(app.armed(), "{}", message(&app));
        }
        key(&mut app, "p");
        assert_eq!(app.platform_name(), next);
        let m = message(&app);
        assert_eq!(
            m.to_lowercase().matches("disarm").count(),
            1,
            "{next}: disarmed said once: {m}"
        );
    }
}

#[test]
fn a_recording_made_during_a_4x_replay_keeps_the_sessions_own_timeline() {
    use myopilot::session::{read_session, Record};
    let mut app = console(SourceSpec::Demo, "rec4x");
    key(&mut app, "3");
    key(&mut app, "]");
    key(&mut app, "]");
    let speed = app.player().map(|p| p.speed());
    assert_eq!(speed, Some(4.0), "{}", message(&app));
    key(&mut app, "r");
    assert!(app.recording().is_some(), "{}", message(&app));
    wait(&mut app, 2.0);
    // Slower mid-recording: 1 s at 2×.
    key(&mut app, "[");
    wait(&mut app, 1.0);
    key(&mut app, "r");
    let dir = app.config.sessions_dir.clone();
    let path = std::fs::read_dir(&dir)
        .expect("sessions dir")
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            p.extension().is_some_and(|x| x == "jsonl") && !p.to_string_lossy().contains(".labels.")
        })
        .expect("the recording");
    let session = read_session(&path).expect("a valid session");
    let emg: Vec<f64> = session
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Emg { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    // 2 s of console time at 4× and 1 s at 2×: 10 s of the session, 200 frames/s, two frames
    // a record.
    assert!(
        (995..=1005).contains(&emg.len()),
        "{} EMG records",
        emg.len()
    );
    let span = emg.last().copied().unwrap_or(0.0) - emg.first().copied().unwrap_or(0.0);
    assert!(
        (span - 10.0).abs() < 0.05,
        "the EMG spans {span:.3} s: the session's own 10 s, not the console's 3 s"
    );
}

/// The UR5 tool's position, m.
fn tool_position(app: &App) -> [f64; 3] {
    use myopilot::platform::ur5::kinematics::{forward, position};
    let u = app.flight.platform().status().ur5.expect("ur5-sim");
    let p = position(&forward(&u.sim.controller.q));
    [p.x, p.y, p.z]
}

fn moved_m(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn the_ur5_tool_follows_the_forearm_when_armed_and_holds_when_disarmed() {
    use myopilot::control::{Attitude, ImuCalibration};
    // The practice armband's forearm rests about 35° of yaw from this neutral: past the
    // mapping's 15°, so the reference moves along x at the slow speed (0.01 m/s).
    let mut app = console_on(
        SourceSpec::Synthetic { seed: 1 },
        PlatformSpec::of(&UR5_SIM),
        "ur5-move",
    );
    // The profile's IMU calibration, as a calibration's pose step would save it, in use.
    let mut file = app.pipeline().expect("profile").profile.file.clone();
    file.imu = Some(ImuCalibration {
        neutral: Attitude {
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
        },
        pitch_range_deg: [-40.0, 40.0],
        roll_range_deg: [-40.0, 40.0],
        yaw_range_deg: [-40.0, 40.0],
    });
    app.flight
        .offer_model(myopilot::runtime::flight::ModelUpdate {
            model: None,
            file: Some(Box::new(file)),
            rotation: None,
            why: myopilot::runtime::Change::Profile,
            learned: false,
        });
    if !app.armed() {
        key(&mut app, "a");
    }
    // Before the first recognised gesture: the forearm alone moves the tool (the Commander's
    // safe hold at start used to last until a gesture).
    wait(&mut app, 1.0);
    let p0 = tool_position(&app);
    wait(&mut app, 3.0);
    let p1 = tool_position(&app);
    assert!(
        moved_m(p0, p1) > 0.02,
        "armed, forearm past the limit: the tool moved {:.4} m ({} events)",
        moved_m(p0, p1),
        app.events.len()
    );
    key(&mut app, "space");
    wait(&mut app, 0.5);
    let p2 = tool_position(&app);
    wait(&mut app, 2.0);
    assert!(
        moved_m(p2, tool_position(&app)) < 1e-4,
        "stopped: the tool holds"
    );
    key(&mut app, "a");
    assert!(app.armed(), "{}", message(&app));
    wait(&mut app, 2.0);
    assert!(
        moved_m(p2, tool_position(&app)) > 0.01,
        "armed again: the forearm moves the tool again"
    );
}

#[test]
fn armed_on_the_ur5_with_a_source_without_an_imu_the_screen_says_why_the_tool_is_still() {
    let mut app = console_on(SourceSpec::Demo, PlatformSpec::of(&UR5_SIM), "ur5-still");
    if !app.armed() {
        key(&mut app, "a");
    }
    wait(&mut app, 13.0);
    assert!(!app.events.is_empty(), "gestures were recognised");
    let hint = "tool still: no IMU here, only forearm angles move it";
    assert!(screen(&app).contains(hint), "{}", screen(&app));
    key(&mut app, "space");
    wait(&mut app, 0.1);
    assert!(!screen(&app).contains(hint), "disarmed: no hint");
}

/// The console drawn at 120×40.
fn screen(app: &App) -> String {
    screen_at(app, 120, 40)
}

/// The console drawn at `w`×`h`.
fn screen_at(app: &App, w: u16, h: u16) -> String {
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).expect("terminal");
    t.draw(|f| myopilot::console::draw::draw(app, f))
        .expect("draw");
    myopilot::console::script::screen_text(&t)
}

#[test]
fn a_quit_question_asked_on_a_terminal_too_small_is_shown_there() {
    let mut app = console(SourceSpec::Demo, "small-quit");
    key(&mut app, "3");
    key(&mut app, "down");
    key(&mut app, "delete");
    assert!(app.replay.dirty);
    app.size = Some((70, 20));
    key(&mut app, "q");
    assert!(!app.quit, "unsaved labels: asked first");
    let shown = screen_at(&app, 70, 20);
    assert!(
        shown.to_lowercase().contains("terminal too small")
            && shown.contains("n quit without saving"),
        "{shown}"
    );
    key(&mut app, "n");
    assert!(app.quit);
}

#[test]
fn the_disarmed_messages_name_the_arm_key_the_keymap_binds() {
    let mut app = console(SourceSpec::Demo, "arm-hint");
    app.config
        .keymap
        .overlay(
            "[global]\na = \"none\"\nx = \"toggle_arm\"\n",
            "test overlay",
        )
        .unwrap();
    key(&mut app, "p");
    assert!(
        message(&app).contains("DISARMED, x arms"),
        "{}",
        message(&app)
    );
    key(&mut app, "space");
    assert!(message(&app).contains("x arms again"), "{}", message(&app));
    assert!(!message(&app).contains("a arms"), "{}", message(&app));
}
