//! The console on the live armband (the fake one, on simulated time, playing the bundled real
//! recording): frames reach the recognizer, the status line shows the armband and its measured
//! rates, and when the link drops the safety watchdog trips within its bound; the armband comes
//! back by itself.

mod common;

use myopilot::console::setup::{build, ConsoleOptions};
use myopilot::control::SafetyState;
use myopilot::myo::fake::{FakeArmband, FakeConfig, Fault};
use myopilot::myo::{DriverConfig, LiveArmband};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use std::time::Duration;
use tokio::time::Instant;

#[tokio::test(start_paused = true)]
async fn the_watchdog_trips_when_the_armband_link_drops_and_flight_resumes_after() {
    let emg = common::demo_emg();
    assert!(emg.len() > 10_000);
    let fake = FakeArmband::new(FakeConfig {
        emg,
        faults: vec![Fault::Disconnect {
            at_s: 30.0,
            absent_s: 3.0,
        }],
        ..Default::default()
    });
    let mut app = build(&ConsoleOptions::demo().scripted()).expect("console");
    app.use_live(LiveArmband::start_on(fake.clone(), DriverConfig::default()));
    let t0 = Instant::now();
    let mut active_before = false;
    let mut tripped_at = None;
    let mut active_after = false;
    let mut status_streaming = String::new();
    let mut terminal = Terminal::new(TestBackend::new(160, 50)).unwrap();
    for step in 1..=4500u32 {
        let now = f64::from(step) * 0.01;
        tokio::time::sleep_until(t0 + Duration::from_secs_f64(now) + Duration::from_micros(500))
            .await;
        app.advance(0.01);
        if (20.0..30.0).contains(&now) && app.safety() == SafetyState::Active {
            active_before = true;
        }
        if step == 2500 {
            terminal
                .draw(|f| myopilot::console::draw::draw(&app, f))
                .unwrap();
            status_streaming = myopilot::console::script::screen_text(&terminal);
        }
        if now > 30.0 && tripped_at.is_none() && app.safety().is_tripped() {
            tripped_at = Some(now);
        }
        if now > 36.0 && app.safety() == SafetyState::Active {
            active_after = true;
        }
    }
    assert!(
        active_before,
        "confident recognition on the live stream before the drop"
    );
    let trip = tripped_at.expect("the watchdog tripped");
    assert!(
        trip - 30.0 <= 0.31,
        "tripped {:.2} s after the link dropped",
        trip - 30.0
    );
    assert!(active_after, "recognition resumed after the reconnect");
    let live = app.flight.live().expect("still live");
    assert_eq!(live.connections(), 2);
    let first_line = status_streaming
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(
        first_line.contains("D2:3B:85:94:32:8E streaming") && first_line.contains("EMG 200.0"),
        "{first_line}"
    );
    assert!(first_line.contains("bat 87%"), "{first_line}");
}

#[test]
fn an_armband_scan_opens_a_picker_or_says_why_not() {
    use myopilot::console::app::{PickItem, PickerKind};
    use myopilot::console::jobs::JobResult;
    use myopilot::myo::{Advert, DeviceReport, TransportError};
    let mut app = build(&ConsoleOptions::demo().scripted()).expect("console");
    // A scan's report arrives on the jobs' one channel, as the console's own scan job's does.
    let tx = app.jobs.sender();
    let advert = |mac: &str, rssi| Advert {
        id: mac.into(),
        mac: Some(mac.into()),
        name: Some("Myo".into()),
        rssi: Some(rssi),
        services: vec![myopilot::myo::protocol::CONTROL_SERVICE],
    };
    tx.send(JobResult::ArmbandScan(Ok(vec![
        DeviceReport {
            advert: advert("D2:3B:85:94:32:8E", -60),
            battery: Some(87),
            firmware: None,
            note: None,
        },
        DeviceReport {
            advert: advert("11:22:33:44:55:66", -75),
            battery: None,
            firmware: None,
            note: Some("connect timed out".into()),
        },
    ])))
    .unwrap();
    app.advance(0.01);
    let picker = app.picker.as_ref().expect("picker open");
    assert_eq!(picker.kind, PickerKind::Armband);
    assert_eq!(picker.items.len(), 2);
    assert!(picker.items[0].0.contains("D2:3B:85:94:32:8E") && picker.items[0].0.contains("87 %"));
    assert_eq!(
        picker.items[1].1,
        PickItem::Armband("11:22:33:44:55:66".into())
    );
    // No Bluetooth: one line, no picker.
    app.picker = None;
    tx.send(JobResult::ArmbandScan(Err(TransportError::NoAdapter)))
        .unwrap();
    app.advance(0.01);
    assert!(app.picker.is_none());
    let msg = app.message.clone().unwrap().1;
    assert!(msg.contains("no adapter"), "{msg}");
    // Scripts never scan.
    app.update(myopilot::console::Action::PickArmband);
    assert!(app
        .message
        .clone()
        .unwrap()
        .1
        .contains("not available in scripted runs"));
}

#[test]
fn operate_marks_the_answer_the_profiles_check_found_unsure() {
    // A copy of the demo profile whose check read every take as relax: every gesture but relax
    // was never named right, relax is named for everything. Operate says so beside the answer.
    let dir = common::tmpdir("operate-unsure");
    let profile = common::old_profile(&dir.join("doubtful"));
    let mut file = myopilot::profile::Profile::load(&profile)
        .expect("the copy")
        .file;
    let mut counts = [[0usize; 6]; 6];
    for row in &mut counts {
        row[0] = 5;
    }
    file.check = Some(myopilot::hgr::check::TakeCheck::new(
        myopilot::hgr::check::CheckUnit::Windows,
        false,
        &counts,
    ));
    std::fs::write(
        profile.join("profile.toml"),
        toml::to_string(&file).expect("TOML"),
    )
    .expect("profile.toml");
    let mut options = ConsoleOptions::demo().scripted();
    options.profile = Some(profile.to_string_lossy().into_owned());
    let mut app = build(&options).expect("console");
    for _ in 0..800 {
        app.advance(0.01);
    }
    let mut terminal = Terminal::new(TestBackend::new(160, 50)).unwrap();
    terminal
        .draw(|f| myopilot::console::draw::draw(&app, f))
        .unwrap();
    let screen = myopilot::console::script::screen_text(&terminal);
    let marked = ["RELAX", "WAVE IN", "WAVE OUT", "FIST", "OPEN", "PINCH"]
        .iter()
        .any(|g| {
            screen.contains(&format!("{g}   unsure")) || screen.contains(&format!("{g} unsure"))
        });
    assert!(marked, "{screen}");
}
