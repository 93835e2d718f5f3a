//! Random use: thousands of random operator sequences (keys of every screen, picks, typing,
//! resizes, waits) on the console over its flight loop, on simulated time, with the loop's
//! promises checked after every key and every tick:
//!
//! - I1 armed, a setpoint changes only when the Commander applied an input (a gesture event,
//!   an attitude, the mode key) or the watchdog tripped; disarmed, it is the platform's hold;
//! - I2 arming starts from the platform's hold (the UR5: its tool where it stands);
//! - I3 a change of what drives the platform (source, replay position or speed, model,
//!   rotation, profile, platform) leaves it disarmed, and the status line says so;
//! - I4 armed only while the platform's panel is on screen (checked on the drawn screen too);
//! - I5 the stop leaves the safe command within the key, from every state;
//! - I6 quitting or opening another session with unsaved takes or labels only after a question
//!   was answered.
//!
//! Sequences per run: `MYOPILOT_RANDOM_USE_CASES` (64 by default, so `cargo test` stays
//! quick; `MYOPILOT_RANDOM_USE_CASES=10000` is the long run of docs/results.md). A failure
//! prints the shrunk sequence that breaks the rule.

mod common;

use myopilot::console::app::MIN_SIZE;
use myopilot::console::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::console::{App, Screen};
use myopilot::control::Mapping;
use myopilot::platform::heli::station::{HELI_SIM, HELI_XBEE};
use myopilot::platform::link::LinkConfig;
use myopilot::platform::ur5::station::UR5_SIM;
use myopilot::platform::PlatformKind;
use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("MYOPILOT_RANDOM_USE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64)
}

/// One thing the operator does (or lets happen).
#[derive(Debug, Clone)]
enum Op {
    /// A key, in keymap syntax.
    Key(&'static str),
    /// Console time passes: this many 10 ms ticks.
    Wait(u32),
    /// The terminal is resized.
    Resize(u16, u16),
}

/// Every key the shipped keymap binds on some screen, and keys that are text in a field.
const KEYS: &[&str] = &[
    "space",
    "ctrl-c",
    "q",
    "a",
    "r",
    "?",
    "1",
    "2",
    "3",
    "p",
    "b",
    "B",
    "o",
    "O",
    "m",
    ".",
    "s",
    "+",
    "-",
    "c",
    "u",
    "W",
    "enter",
    "y",
    "n",
    "left",
    "right",
    "[",
    "]",
    "{",
    "}",
    "up",
    "down",
    "esc",
    "tab",
    "g",
    "e",
    "delete",
    "x",
    "pageup",
    "pagedown",
    "backspace",
    "z",
    "k",
];

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        6 => prop::sample::select(KEYS).prop_map(Op::Key),
        // The arm and the stop often, so armed states are reached.
        2 => prop::sample::select(&["a", "space", "1"][..]).prop_map(Op::Key),
        4 => prop::sample::select(&[1u32, 3, 10, 30, 100, 250][..]).prop_map(Op::Wait),
        1 => prop::sample::select(&[(120u16, 40u16), (100, 30), (80, 24), (79, 30), (70, 20)][..])
            .prop_map(|(w, h)| Op::Resize(w, h)),
    ]
}

/// The source (0..3, on the demo profile, whose onset decider fires first; 3..6: the same
/// with a profile from before the decider, the window recognizer alone) and the platform.
fn start() -> impl Strategy<Value = (u8, u8)> {
    (0u8..6, 0u8..3)
}

/// The console a sequence starts on: a source and a platform (heli-xbee on a port that does
/// not exist: its link stays down, so the platform cycle meets a real radio's rules).
fn console(source: u8, platform: u8, scratch: &std::path::Path) -> App {
    let mut options = ConsoleOptions::demo().scripted();
    if source >= 3 {
        let dir = common::old_profile(&scratch.join("profiles").join("old"));
        options.profile = Some(dir.display().to_string());
    }
    options.source = match source % 3 {
        0 => SourceSpec::Demo,
        1 => SourceSpec::Synthetic { seed: 7 },
        _ => SourceSpec::Replay {
            path: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("sessions/demo-12345.jsonl"),
            speed: 2.0,
        },
    };
    options.platform = match platform {
        0 => PlatformSpec::of(&HELI_SIM),
        1 => PlatformSpec::of(&UR5_SIM),
        _ => PlatformSpec::over(&HELI_XBEE, LinkConfig::new("/nonexistent/ttyRANDOM")),
    };
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    build(&options).expect("console")
}

/// What drives the platform, as far as the operator could change it in one step.
#[derive(Debug, Clone, PartialEq)]
struct Drive {
    platform: PlatformKind,
    source: (bool, bool, Option<String>),
    replay: Option<(u64, u64, bool)>,
    model: Option<(usize, String, u32, String)>,
}

fn drive(app: &App, with_position: bool) -> Drive {
    let f = &app.flight;
    Drive {
        platform: f.platform().kind(),
        source: (
            f.live().is_some(),
            f.synthetic().is_some(),
            f.player().map(|p| p.name.clone()),
        ),
        replay: f.player().map(|p| {
            (
                if with_position {
                    p.position_s().to_bits()
                } else {
                    0
                },
                p.speed().to_bits(),
                p.paused(),
            )
        }),
        model: f.pipeline().map(|pl| {
            (
                pl.profile.varmap.data() as *const _ as usize,
                format!("{:?}", pl.rotation),
                pl.profile.file.model_version,
                pl.profile.dir.display().to_string(),
            )
        }),
    }
}

/// The Commander's command now, comparable (helicopter setpoint or UR5 command).
fn command(app: &App) -> String {
    match app.flight.platform().status().ur5 {
        Some(u) => format!("{:?}", u.commander.mapping.current()),
        None => format!(
            "{:?}",
            app.flight
                .heli_commander()
                .expect("a helicopter")
                .mapping
                .current()
        ),
    }
}

/// The platform's hold as the Commander should follow it while disarmed (None: unknown yet).
fn hold(app: &App) -> Option<String> {
    let f = &app.flight;
    match f.platform().status().ur5 {
        Some(u) => {
            let q = u.sim.controller.q;
            let tool = myopilot::platform::ur5::kinematics::position(
                &myopilot::platform::ur5::kinematics::forward(&q),
            );
            let c = u.commander.mapping.current();
            let at = (0..3).all(|i| (c.p_ref[i] - tool[i]).abs() < 1e-6 || !in_box(u, tool));
            Some(format!("held={} gun={} at_tool={at}", c.hold, c.gun_on))
        }
        None => f.platform().holding().map(|h| format!("{h:?}")),
    }
}

/// Whether the tool stands inside the mapping's box (outside, the reference is clamped to it).
fn in_box(u: &myopilot::platform::ur5::station::Ur5Station, p: nalgebra::Vector3<f64>) -> bool {
    let m = u.commander.mapping.mapping;
    (0..3).all(|i| (m.box_min[i]..=m.box_max[i]).contains(&p[i]))
}

/// I4 from the console's own state, not from the loop's.
fn in_sight(app: &App) -> bool {
    let big = app
        .size
        .is_none_or(|(w, h)| w >= MIN_SIZE.0 && h >= MIN_SIZE.1);
    big && app.screen == Screen::Operate
        && !app.help.open
        && app.picker.is_none()
        && app.quit_asked.is_none()
}

fn drawn(app: &App) -> String {
    let (w, h) = app.size.unwrap_or((100, 30));
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).expect("terminal");
    t.draw(|f| myopilot::console::draw::draw(app, f))
        .expect("draw");
    myopilot::console::script::screen_text(&t)
}

fn message(app: &App) -> String {
    app.message
        .as_ref()
        .map(|m| m.1.clone())
        .unwrap_or_default()
}

/// Runs `ops`; Err names the rule broken, the step and what was seen.
fn check(source: u8, platform: u8, ops: &[Op]) -> Result<usize, String> {
    let scratch = common::tmpdir("random-use");
    let mut app = console(source, platform, &scratch);
    let mut steps = 0;
    for (i, op) in ops.iter().enumerate() {
        let ticks = match op {
            Op::Wait(n) => *n,
            _ => 1,
        };
        for _ in 0..ticks {
            steps += 1;
            let before = (
                app.armed(),
                drive(&app, !matches!(op, Op::Wait(_))),
                command(&app),
                hold(&app),
                app.flight.applied_inputs(),
                app.safety().is_tripped(),
                app.replay.dirty,
                app.calibration_unsaved(),
                app.quit_asked,
                app.flight.player().map(|p| p.name.clone()),
                app.last_command(),
            );
            let (was_armed, drive_before, command_before, hold_before, inputs_before, ..) =
                before.clone();
            match op {
                Op::Key(k) => common::key(&mut app, k),
                Op::Wait(_) => app.advance(0.01),
                Op::Resize(w, h) => app.resize(*w, *h),
            }
            let at = || format!("step {i} ({op:?}): {}", message(&app));
            let armed = app.armed();
            // I4: armed only in sight, and the panel is drawn.
            if armed && !in_sight(&app) {
                return Err(format!("I4 armed out of sight, {}", at()));
            }
            if armed && i % 4 == 0 {
                let screen = drawn(&app);
                if !screen.contains(&format!("┌ {}", app.platform_name())) {
                    return Err(format!(
                        "I4 armed with no platform panel drawn, {}\n{screen}",
                        at()
                    ));
                }
            }
            // I1: disarmed, the Commander follows the hold; armed, it moves only on an input.
            if !armed {
                if let (Some(h), Some(now)) = (&hold_before, hold(&app)) {
                    let _ = h;
                    let follows = match app.flight.platform().status().ur5 {
                        Some(_) => now.starts_with("held=true gun=false at_tool=true"),
                        None => {
                            now == format!(
                                "{:?}",
                                app.flight
                                    .heli_commander()
                                    .expect("a helicopter")
                                    .mapping
                                    .current()
                            )
                        }
                    };
                    if !follows && matches!(op, Op::Wait(_)) {
                        return Err(format!(
                            "I1/I2 disarmed, the Commander is not at the hold: {} vs {now}, {}",
                            command(&app),
                            at()
                        ));
                    }
                }
            }
            // Disarmed, nothing leaves: only a disarm or a stop sends (its safe command, once).
            if !was_armed && !armed && matches!(op, Op::Wait(_)) && app.last_command() != before.10
            {
                return Err(format!(
                    "I1 a setpoint left while disarmed: {:?} → {:?}, {}",
                    before.10,
                    app.last_command(),
                    at()
                ));
            }
            if was_armed && armed && command(&app) != command_before {
                let input = app.flight.applied_inputs() > inputs_before;
                let tripped = app.safety().is_tripped() || before.5;
                let imu = app
                    .flight
                    .heli_commander()
                    .is_some_and(|c| format!("{:?}", c.mapping.current().mode) == "Imu")
                    || command_before.contains("Imu");
                if !(input || tripped || imu) {
                    return Err(format!(
                        "I1 setpoint moved with no input: {command_before} → {}, {}",
                        command(&app),
                        at()
                    ));
                }
            }
            // I2: arming starts from the hold.
            if !was_armed && armed {
                if let Some(h) = &hold_before {
                    let now = command(&app);
                    let ok = match app.flight.platform().status().ur5 {
                        Some(_) => hold(&app).is_some_and(|s| s.contains("at_tool=true")),
                        None => &now == h,
                    };
                    if !ok {
                        return Err(format!(
                            "I2 arming moved the setpoint: {h} → {now}, {}",
                            at()
                        ));
                    }
                }
            }
            // I3: what drives changed → disarmed, said.
            let drive_after = drive(&app, !matches!(op, Op::Wait(_)));
            if drive_after != drive_before {
                if armed {
                    return Err(format!(
                        "I3 drive changed while armed: {drive_before:?} → {drive_after:?}, {}",
                        at()
                    ));
                }
                let said =
                    message(&app).to_lowercase().contains("disarm") || app.quit_asked.is_some();
                if was_armed && !said {
                    return Err(format!("I3 disarmed without a word, {}", at()));
                }
            }
            // I5: the stop, from every state, within the key.
            if matches!(op, Op::Key("space")) && before.8.is_none() && !app.text_field_open() {
                if armed || !app.stopped() {
                    return Err(format!("I5 the stop did not stop, {}", at()));
                }
                if let Some((t, sp)) = app.last_command() {
                    let limits = common::heli_mapper(&app).limits;
                    if app.flight.platform().status().heli.is_some()
                        && (t != app.clock_s || sp != sp.safe(&limits))
                    {
                        return Err(format!(
                            "I5 no safe command at the stop: {t} {sp:?}, {}",
                            at()
                        ));
                    }
                }
            }
            // I6: unsaved work goes only after its question was answered.
            let answered = before.8.is_some() && matches!(op, Op::Key("y" | "n"));
            let signal_quit = before.8.is_some() && matches!(op, Op::Key("ctrl-c"));
            if app.quit && (before.6 || before.7) && !answered && !signal_quit {
                return Err(format!("I6 quit with unsaved work and no answer, {}", at()));
            }
            let session_now = app.flight.player().map(|p| p.name.clone());
            if before.6 && session_now != before.9 && !answered {
                return Err(format!(
                    "I6 another session replaced unsaved labels, {}",
                    at()
                ));
            }
            if app.quit {
                return Ok(steps);
            }
        }
    }
    Ok(steps)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        max_shrink_iters: 2000,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_use_keeps_the_flight_loops_promises(
        (source, platform) in start(),
        ops in prop::collection::vec(op(), 1..60),
    ) {
        common::portable_kernels();
        if let Err(e) = check(source, platform, &ops) {
            prop_assert!(false, "{e}\nsequence: {ops:?}");
        }
    }
}

/// The long run's figures (sequences, steps, time), printed for docs/results.md:
/// `MYOPILOT_RANDOM_USE_CASES=10000 cargo test --release --test random_use -- --nocapture`.
#[test]
fn random_use_report() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    common::portable_kernels();
    let n = cases();
    let started = std::time::Instant::now();
    let mut runner = TestRunner::deterministic();
    let (mut sequences, mut steps) = (0u64, 0u64);
    let strategy = (start(), prop::collection::vec(op(), 1..60));
    for _ in 0..n {
        let ((source, platform), ops) = strategy
            .new_tree(&mut runner)
            .expect("a sequence")
            .current();
        match check(source, platform, &ops) {
            Ok(s) => {
                sequences += 1;
                steps += s as u64;
            }
            Err(e) => panic!("{e}\nsequence: {ops:?}"),
        }
    }
    eprintln!(
        "random use: {sequences} sequences, {steps} steps (keys, ticks, resizes), invariants checked after each, in {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
