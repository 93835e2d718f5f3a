//! Console finish (issue 22): messages say what is true on the platform in use, a long message
//! is shown whole, and the status line keeps the arm state however narrow the terminal.

mod common;

use myopilot::console::setup::{PlatformSpec, SourceSpec};
use myopilot::console::App;
use myopilot::platform::heli::station::{HELI_SIM, HELI_XBEE};
use myopilot::platform::link::LinkConfig;
use myopilot::platform::ur5::station::UR5_SIM;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

use common::{key, message};

fn console(platform: PlatformSpec, name: &str) -> common::ScratchConsole {
    common::console(SourceSpec::Demo, platform, &format!("finish-{name}"))
}

fn screen(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("terminal");
    t.draw(|f| myopilot::console::draw::draw(app, f))
        .expect("draw");
    myopilot::console::script::screen_text(&t)
}

#[test]
fn the_stop_message_fits_the_platform() {
    let mut app = console(PlatformSpec::of(&UR5_SIM), "ur5stop");
    key(&mut app, "space");
    assert!(message(&app).contains("the arm holds"), "{}", message(&app));
    assert!(!message(&app).contains("fly"), "{}", message(&app));
}

#[test]
fn arming_with_the_radio_link_down_is_refused_and_says_why() {
    let mut app = console(
        PlatformSpec::over(&HELI_XBEE, LinkConfig::new("/nonexistent/ttyUSB9")),
        "linkdown",
    );
    for _ in 0..30 {
        app.advance(0.01);
    }
    key(&mut app, "a");
    // A link that came up later would otherwise start flying a machine armed blind.
    assert!(!app.armed());
    assert!(
        message(&app).contains("not armed: the radio link is"),
        "{}",
        message(&app)
    );
    assert!(
        message(&app).contains("arm once it connects"),
        "{}",
        message(&app)
    );
}

#[test]
fn imu_mode_on_a_source_without_an_imu_says_so() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "noimu");
    key(&mut app, "m");
    assert!(message(&app).contains("no IMU"), "{}", message(&app));
}

#[test]
fn recording_says_where_the_file_goes() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "recdir");
    key(&mut app, "r");
    assert!(message(&app).contains("sessions/"), "{}", message(&app));
    key(&mut app, "r");
}

#[test]
fn a_long_message_is_shown_whole_and_the_arm_state_is_never_cut() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "wrap");
    let fix = "on Linux install and start bluez (the fix at the end)";
    app.message = Some((
        0.0,
        format!("{} — {fix}", "Bluetooth is not available here".repeat(3)),
    ));
    let s = screen(&app, 80, 24);
    assert!(s.contains("(the fix at the end)"), "{s}");
    let first = s.lines().next().unwrap_or_default();
    assert!(first.contains("ARMED"), "{first}");
    assert!(first.contains("watchdog"), "{first}");
}

#[test]
fn dropped_stale_data_is_shown_on_operate_only_when_there_is_some() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "stale");
    for _ in 0..100 {
        app.advance(0.01);
    }
    let before = screen(&app, 100, 30);
    assert!(!before.contains("stale"), "{before}");
    // One long tick (a loop that stalled for a second): its first frames are older than the
    // watchdog's 300 ms when their windows are processed, and are dropped.
    app.advance(1.0);
    let stale = app.flight.heli_commander().expect("a helicopter").stale;
    assert!(stale.windows > 0, "{stale:?}");
    let after = screen(&app, 100, 30);
    assert!(after.contains("stale (>300 ms), dropped:"), "{after}");
    assert!(
        after.contains(&format!("windows {}", stale.windows)),
        "{after}"
    );
}

#[test]
fn a_sync_take_on_a_replay_says_it_takes_the_replay_not_a_performer() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "syncreplay");
    key(&mut app, "s");
    let m = message(&app);
    assert!(m.contains("from the replay"), "{m}");
    assert!(!m.contains("perform "), "{m}");
}

#[test]
fn the_interlock_on_the_ur5_does_not_say_fly() {
    let mut app = console(PlatformSpec::of(&UR5_SIM), "ur5interlock");
    if !app.armed() {
        key(&mut app, "a");
    }
    assert!(app.armed(), "{}", message(&app));
    key(&mut app, "3");
    let m = message(&app);
    assert!(m.contains("DISARMED") && m.contains("move the arm"), "{m}");
    assert!(!m.contains("fly"), "{m}");
}

#[test]
fn a_recording_of_the_practice_armband_names_it_in_its_header() {
    let mut app = common::console(
        SourceSpec::Synthetic { seed: 1 },
        PlatformSpec::of(&HELI_SIM),
        "finish-practicerec",
    );
    key(&mut app, "r");
    for _ in 0..50 {
        app.advance(0.01);
    }
    let path = app.recording().expect("recording").to_path_buf();
    key(&mut app, "r");
    let session = myopilot::session::read_session(&path).expect("the recording");
    assert_eq!(
        session.header.device.name,
        myopilot::console::app::PRACTICE_DEVICE
    );
}

#[test]
fn heli_xbee_at_80x24_keeps_the_link_state_and_every_hint() {
    let mut app = console(
        PlatformSpec::over(&HELI_XBEE, LinkConfig::new("/nonexistent/ttyUSB9")),
        "xbee80",
    );
    // The port is opened in the background: wait (bounded) until its failure has come back.
    let mut s = String::new();
    for _ in 0..1000 {
        app.advance(0.01);
        s = screen(&app, 80, 24);
        if !s.contains("link connecting") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(s.contains("link down: sent 0 recv 0"), "{s}");
    // The port's error is shown whole (wrapped), not cut after its first characters.
    assert!(s.contains("ttyUSB9"), "{s}");
    for hint in ["space STOP", "? help", "q quit"] {
        assert!(s.contains(hint), "{hint}:\n{s}");
    }
}

#[test]
fn the_help_says_what_each_gesture_does_on_the_platform_in_use() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "gesture-help");
    key(&mut app, "?");
    let s = screen(&app, 120, 40);
    assert!(s.contains("[gestures → heli-sim, gesture mode]"), "{s}");
    assert!(s.contains("travel +30° (wave in: −30°)"), "{s}");
    assert!(s.contains("elevation +5° (pinch: −5°)"), "{s}");
    key(&mut app, "esc");
    key(&mut app, "p");
    key(&mut app, "?");
    let s = screen(&app, 120, 40);
    assert!(s.contains("[gestures → ur5-sim]"), "{s}");
    assert!(s.contains("paint gun on / off"), "{s}");
}

#[test]
fn a_question_or_a_note_field_shows_its_own_keys_in_the_hints() {
    let mut app = console(PlatformSpec::of(&HELI_SIM), "own-hints");
    key(&mut app, "3");
    key(&mut app, "down");
    key(&mut app, "e");
    let s = screen(&app, 120, 40);
    assert!(
        s.contains("typing a note (every key is text, space too)"),
        "{s}"
    );
    assert!(!s.contains("space STOP"), "space is text in the field: {s}");
    key(&mut app, "esc");
    key(&mut app, "delete");
    key(&mut app, "q");
    let s = screen(&app, 120, 40);
    assert!(s.contains("y / n / esc answer the question above"), "{s}");
}

#[test]
fn a_keymap_that_leaves_an_action_without_a_key_says_so_at_start() {
    // The new user's tryout: rebinding `o` to the platform key left the profile picker with
    // no key, and nothing said so.
    common::portable_kernels();
    let scratch = common::tmpdir("registry-keymap-lost");
    let overlay = scratch.join("k.toml");
    std::fs::write(&overlay, "[global]\no = \"next_platform\"\np = \"none\"\n").expect("write");
    let mut options = myopilot::console::setup::ConsoleOptions::demo().scripted();
    options.keymap = Some(overlay);
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    let app = myopilot::console::setup::build(&options).expect("console");
    let said = common::message(&app);
    assert!(
        said.contains("keymap: no key does pick_profile now"),
        "{said}"
    );
}
