//! Data time end to end: every frame keeps its arrival on the console's clock through the
//! pipeline, the watchdog judges each window by it, and the recorder writes it. The live
//! armband here is the fake one on paused tokio time playing the bundled real recording; a
//! "stall" is the console's loop not running for 2 s while the armband keeps streaming, after
//! which the terminal's loop advances the console by one clamped tick (0.1 s).

mod common;

use myopilot::console::app::App;
use myopilot::console::setup::{build, ConsoleOptions};
use myopilot::console::Action;
use myopilot::myo::fake::{FakeArmband, FakeConfig};
use myopilot::myo::{DriverConfig, LiveArmband};
use std::time::Duration;
use tokio::time::Instant;

/// The console on the fake live armband playing the demo's EMG, armed.
fn live_console(options: &ConsoleOptions) -> App {
    let emg = common::demo_emg();
    let fake = FakeArmband::new(FakeConfig {
        emg,
        ..Default::default()
    });
    let mut app = build(options).expect("console");
    app.use_live(LiveArmband::start_on(fake, DriverConfig::default()));
    app.update(Action::ToggleArm);
    assert!(app.armed(), "armed");
    app
}

/// Ticks of 10 ms on the console's clock, in step with tokio's (paused) clock, from tokio
/// time `from_s` to `to_s` after `t0`.
async fn run_ticks(app: &mut App, t0: Instant, from_s: f64, to_s: f64) {
    let mut t = from_s;
    while t + 0.01 <= to_s + 1e-9 {
        t += 0.01;
        tokio::time::sleep_until(t0 + Duration::from_secs_f64(t)).await;
        app.advance(0.01);
    }
}

/// The helicopter's setpoint as the mapping holds it: (travel, elevation), degrees.
fn setpoint(app: &App) -> (f64, f64) {
    let sp = common::heli_mapper(app).setpoint();
    (sp.travel_deg, sp.elevation_deg)
}

/// On the demo stream the first gesture event is a waveOut whose window arrives about 9.4 s
/// after the fake armband starts; without a stall it turns the travel setpoint to 30°.
const WAVE_OUT_BY_S: f64 = 9.6;

#[tokio::test(start_paused = true)]
async fn without_a_stall_the_demo_streams_wave_out_moves_the_setpoint() {
    let mut app = live_console(&ConsoleOptions::demo().scripted());
    let t0 = Instant::now();
    run_ticks(&mut app, t0, 0.0, 8.0).await;
    assert_eq!(setpoint(&app), (0.0, 0.0), "nothing recognised before 8 s");
    run_ticks(&mut app, t0, 8.0, 12.0).await;
    let wave = app
        .events
        .iter()
        .find(|e| e.gesture == myopilot::gesture::Gesture::WaveOut)
        .expect("a waveOut event");
    assert!(wave.applied && wave.t < WAVE_OUT_BY_S, "{wave:?}");
    assert_eq!(setpoint(&app), (30.0, 0.0));
    assert_eq!(
        app.flight
            .heli_commander()
            .expect("a helicopter")
            .stale
            .total(),
        0,
        "nothing is stale at 10 ms ticks"
    );
}

/// The console's loop does not run from 8 s to 10 s while the armband streams on (the
/// waveOut's window arrives at about 9.4 s), then advances by `tick_s`: 0.1 s as the terminal's
/// loop clamps it, or the whole 2 s.
async fn stall_then_advance(tick_s: f64) {
    let mut app = live_console(&ConsoleOptions::demo().scripted());
    let t0 = Instant::now();
    run_ticks(&mut app, t0, 0.0, 8.0).await;
    let before = setpoint(&app);
    assert_eq!(before, (0.0, 0.0));
    let events_before = app.events.len();
    tokio::time::sleep_until(t0 + Duration::from_secs(10)).await;
    app.advance(tick_s);
    let stale = app.flight.heli_commander().expect("a helicopter").stale;
    // 2 s of frames at once: ten windows, of which all but the newest one or two (arrived
    // within 0.3 s of the tick) are stale; the waveOut's among them.
    assert!(stale.windows >= 8, "{stale:?}");
    assert!(stale.gestures >= 1, "{stale:?}");
    assert!(stale.attitudes >= 80, "{stale:?}");
    let new_events: Vec<_> = app.events.iter().skip(events_before).collect();
    assert!(
        new_events
            .iter()
            .any(|e| e.gesture == myopilot::gesture::Gesture::WaveOut),
        "{new_events:?}"
    );
    assert!(
        new_events.iter().all(|e| !e.applied),
        "a stale window's gesture was applied: {new_events:?}"
    );
    assert_eq!(
        setpoint(&app),
        before,
        "the setpoint did not move for stale windows"
    );
    // The newest windows were fresh: control resumes at once, from where it was.
    assert_eq!(app.safety(), myopilot::control::SafetyState::Active);
    run_ticks(&mut app, t0, 10.0, 12.0).await;
    assert_eq!(
        setpoint(&app),
        before,
        "the dropped waveOut never comes back"
    );
    assert_eq!(app.safety(), myopilot::control::SafetyState::Active);
}

#[tokio::test(start_paused = true)]
async fn windows_queued_behind_a_stall_are_dropped_not_applied() {
    stall_then_advance(0.1).await;
}

#[tokio::test(start_paused = true)]
async fn windows_queued_behind_a_stall_are_dropped_even_when_the_clock_catches_up() {
    stall_then_advance(2.0).await;
}

/// A fresh folder for this test's recordings.
#[tokio::test(start_paused = true)]
async fn a_recording_across_a_stall_keeps_the_frames_arrival_times() {
    use myopilot::session::{read_session, Record};
    let dir = common::tmpdir("stall");
    let mut options = ConsoleOptions::demo().scripted();
    options.sessions_dir = dir.to_path_buf();
    let mut app = live_console(&options);
    let t0 = Instant::now();
    // Scanning and connecting take about 2 s; record once the armband streams.
    run_ticks(&mut app, t0, 0.0, 4.5).await;
    assert!(
        app.emg_rate_hz > 190.0,
        "streaming at {} Hz",
        app.emg_rate_hz
    );
    app.update(Action::ToggleRecording);
    assert!(app.recording().is_some());
    run_ticks(&mut app, t0, 4.5, 5.5).await;
    // The loop stalls for 2 s; the terminal then advances the console by 0.1 s.
    tokio::time::sleep_until(t0 + Duration::from_secs_f64(7.5)).await;
    app.advance(0.1);
    run_ticks(&mut app, t0, 7.5, 8.5).await;
    app.update(Action::ToggleRecording);
    assert!(app.recording().is_none());
    let path = std::fs::read_dir(&dir)
        .expect("sessions dir")
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "jsonl"))
        .expect("the recording");
    let session = read_session(&path).expect("a valid session (times never go back)");
    let emg: Vec<f64> = session
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Emg { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    let imu: Vec<f64> = session
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Imu { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    // 4 s of streaming at 200 frames/s, two frames a record.
    assert!(
        (395..=405).contains(&emg.len()),
        "{} EMG records",
        emg.len()
    );
    let span = |v: &[f64]| v.last().copied().unwrap_or(0.0) - v.first().copied().unwrap_or(0.0);
    // The real span (4 s), not the console's 2.1 s.
    assert!(
        (span(&emg) - 4.0).abs() < 0.03,
        "EMG spans {:.3} s",
        span(&emg)
    );
    assert!(
        (span(&imu) - 4.0).abs() < 0.05,
        "IMU spans {:.3} s",
        span(&imu)
    );
    // The predictions are stamped with their windows' data time, inside the data's span.
    let predictions: Vec<f64> = session
        .records
        .iter()
        .filter_map(|r| match r {
            Record::Prediction { t, .. } => Some(*t),
            _ => None,
        })
        .collect();
    assert!(predictions.len() >= 18, "{} predictions", predictions.len());
    let gaps: Vec<f64> = predictions.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        gaps.iter().all(|g| (g - 0.2).abs() < 0.011),
        "one window per 0.2 s of data: {gaps:?}"
    );
    // Spaced as they arrived: no pile-up on the tick after the stall, no hole before it.
    let gaps: Vec<f64> = emg.windows(2).map(|w| w[1] - w[0]).collect();
    let (min, max) = gaps
        .iter()
        .fold((f64::MAX, 0.0f64), |(lo, hi), g| (lo.min(*g), hi.max(*g)));
    assert!(
        min > 0.008 && max < 0.012,
        "EMG record gaps {min:.4} … {max:.4} s"
    );
}

/// The runtime (shared by the console, the commands and these tests) stamps each window with its
/// newest frame's arrival.
#[test]
fn a_window_carries_its_newest_frames_arrival() {
    let (_, profile) =
        myopilot::console::setup::load_profile(&None, std::path::Path::new("profiles"))
            .expect("bundled profile");
    let mut pl = myopilot::runtime::LivePipeline::new(profile).expect("pipeline");
    let player = myopilot::console::setup::demo_player().expect("bundled demo");
    let mut outputs = Vec::new();
    for (k, f) in player.frames_between(0.0, 3.0).iter().enumerate() {
        let arrived_s = 100.0 + k as f64 * 0.005;
        if let Some(out) = pl.push(&f.frame, arrived_s).window {
            outputs.push((arrived_s, out));
        }
    }
    assert!(outputs.len() >= 5);
    for (arrived_s, out) in &outputs {
        assert_eq!(out.arrived_s, *arrived_s);
    }
    // One window per stride (40 frames, 0.2 s of arrival).
    assert!((outputs[1].1.arrived_s - outputs[0].1.arrived_s - 0.2).abs() < 1e-9);
}
