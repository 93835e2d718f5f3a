//! The armband driver against the fake armband on simulated time (tokio's paused clock): rates
//! and loss over an hour, reconnection, faults, the choice between devices, a clean exit,
//! Bluetooth missing, recording and the survey.

use myopilot::myo::driver::{self, pick, ArmbandEvent, DriverCommand, DriverConfig, LinkState};
use myopilot::myo::fake::{FakeArmband, FakeConfig, Fault};
use myopilot::myo::protocol::{Command, SleepMode, CONTROL_SERVICE};
use myopilot::myo::record::{record, RecordError};
use myopilot::myo::timing::RateReport;
use myopilot::myo::{survey, Advert, TransportError};
use std::time::Duration;
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};
use tokio::time::{sleep, Instant};

struct Run {
    events: UnboundedReceiver<ArmbandEvent>,
    commands: UnboundedSender<DriverCommand>,
    task: tokio::task::JoinHandle<()>,
}

fn start(fake: &FakeArmband, config: DriverConfig) -> Run {
    let (etx, events) = unbounded_channel();
    let (commands, crx) = unbounded_channel();
    let task = tokio::spawn(driver::run(fake.clone(), config, etx, crx));
    Run {
        events,
        commands,
        task,
    }
}

#[derive(Default, Debug)]
struct Seen {
    frame_times: Vec<f64>,
    imu: u64,
    disconnects: Vec<f64>,
    states: Vec<LinkState>,
    texts: Vec<String>,
    last_rates: Option<RateReport>,
    failed: Option<TransportError>,
    connected: u64,
}

fn drain(run: &mut Run, seen: &mut Seen) {
    while let Ok(ev) = run.events.try_recv() {
        match ev {
            ArmbandEvent::Emg { t_s, .. } => seen.frame_times.extend(t_s),
            ArmbandEvent::Imu { .. } => seen.imu += 1,
            ArmbandEvent::Disconnected { t_s, .. } => seen.disconnects.push(t_s),
            ArmbandEvent::Status { state, text } => {
                seen.states.push(state);
                seen.texts.push(text);
            }
            ArmbandEvent::Rates { report, .. } => seen.last_rates = Some(report),
            ArmbandEvent::Failed(e) => seen.failed = Some(e),
            ArmbandEvent::Connected(_) => seen.connected += 1,
            ArmbandEvent::Battery { .. } => {}
        }
    }
}

/// Sleep until `t_s` on the fake's timeline, then 1 ms more so that everything sent at `t_s`
/// has been handled (the fake sends on 10 ms boundaries).
async fn until(start: Instant, t_s: f64) {
    tokio::time::sleep_until(start + Duration::from_secs_f64(t_s) + Duration::from_millis(1)).await;
}

async fn stop(mut run: Run, seen: &mut Seen) {
    let _ = run.commands.send(DriverCommand::Stop);
    let _ = (&mut run.task).await;
    drain(&mut run, seen);
}

#[tokio::test(start_paused = true)]
async fn an_hour_at_200_and_50_hz_loses_nothing() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig::default());
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    // Drain as the console does, every 100 ms, over one simulated hour.
    for step in 1..=36_000u32 {
        until(t0, f64::from(step) * 0.1).await;
        drain(&mut run, &mut seen);
    }
    let c = fake.counters();
    assert_eq!(c.connections, 1, "one connection for the whole hour");
    assert_eq!(seen.frame_times.len() as u64, 2 * c.emg_notifications);
    assert_eq!(seen.imu, c.imu_notifications);
    // Less the first scan (2 s) and the connection.
    assert!(c.emg_notifications >= 359_700, "{}", c.emg_notifications);
    let span = seen.frame_times.last().unwrap() - seen.frame_times.first().unwrap() + 0.005;
    let emg_hz = seen.frame_times.len() as f64 / span;
    let imu_hz = seen.imu as f64 / span;
    assert!((emg_hz - 200.0).abs() < 0.01, "{emg_hz}");
    assert!((imu_hz - 50.0).abs() < 0.01, "{imu_hz}");
    assert!(seen.frame_times.windows(2).all(|w| w[1] >= w[0]));
    let r = seen.last_rates.expect("rate reports");
    assert_eq!(
        (r.gaps, r.lost_frames, r.duplicates, r.malformed),
        (0, 0, 0, 0)
    );
    assert!((r.emg_hz - 200.0).abs() <= 1.0, "{}", r.emg_hz);
    // Keep-alive every 10 s held the armband awake (its own idle sleep would drop the link).
    let never = Command::SetSleepMode(SleepMode::NeverSleep).encode();
    let keep_alives = c.writes.iter().filter(|(_, w)| *w == never).count();
    assert!(keep_alives >= 359, "{keep_alives}");
    stop(run, &mut seen).await;
}

#[tokio::test(start_paused = true)]
async fn a_dropped_link_reconnects_within_two_seconds_of_the_armband_reappearing() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig {
        faults: vec![Fault::Disconnect {
            at_s: 20.0,
            absent_s: 5.0,
        }],
        ..Default::default()
    });
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    until(t0, 40.0).await;
    drain(&mut run, &mut seen);
    assert_eq!(seen.disconnects.len(), 1);
    assert!(
        (seen.disconnects[0] - 20.0).abs() < 0.05,
        "{:?}",
        seen.disconnects
    );
    let back = seen
        .frame_times
        .iter()
        .find(|&&t| t > 20.5)
        .copied()
        .expect("data after the reconnect");
    assert!(back > 25.0, "no data while the armband is away: {back}");
    assert!(back - 25.0 < 2.0, "back at {back:.3} s, reappeared at 25 s");
    assert!(seen.states.contains(&LinkState::Reconnecting));
    let c = fake.counters();
    assert_eq!(c.connections, 2);
    // Streaming and never-sleep were sent again after the reconnect.
    let raw = Command::STREAM_RAW.encode();
    assert_eq!(c.writes.iter().filter(|(_, w)| *w == raw).count(), 2);
    assert!(c
        .writes
        .iter()
        .any(|(t, w)| *t > 25.0 && *w == Command::SetSleepMode(SleepMode::NeverSleep).encode()));
    // The time away is not "loss": the link was down.
    assert_eq!(seen.last_rates.unwrap().lost_frames, 0);
    stop(run, &mut seen).await;
}

#[tokio::test(start_paused = true)]
async fn faults_are_counted_and_the_stream_goes_on() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig {
        faults: vec![
            Fault::Duplicate { every: 7 },
            Fault::WrongLength { every: 11 },
            Fault::Drop {
                from_s: 5.0,
                to_s: 5.5,
            },
            Fault::Stall {
                at_s: 10.0,
                for_s: 2.0,
            },
        ],
        ..Default::default()
    });
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    until(t0, 20.0).await;
    drain(&mut run, &mut seen);
    // Stopped first, so the driver's final report and the fake's counts cover the same stream.
    let mut texts = seen.texts.clone();
    let mut states = seen.states.clone();
    let mut seen2 = Seen::default();
    stop(run, &mut seen2).await;
    seen.frame_times.extend(seen2.frame_times);
    texts.append(&mut seen2.texts);
    states.append(&mut seen2.states);
    let c = fake.counters();
    let r = seen2.last_rates.expect("final rates");
    assert_eq!(
        c.connections, 1,
        "a 2 s stall is ridden out, not a reconnect"
    );
    assert!(r.duplicates > 0 && r.malformed > 0);
    let delivered = seen.frame_times.len() as u64;
    // Every frame put on the air, less the lost, less the cut ones, arrived exactly once.
    assert_eq!(
        delivered,
        2 * (c.emg_notifications - c.emg_lost - r.malformed)
    );
    assert_eq!(r.gaps, 2, "the dropped half second and the stall");
    // Lost from timing alone: the dropped, the cut, and the stall's 2 s of frames.
    let expected = 2 * (c.emg_lost + r.malformed) + 400;
    assert!(
        r.lost_frames.abs_diff(expected) <= 2,
        "{} vs {expected}",
        r.lost_frames
    );
    assert!(states.contains(&LinkState::Stalled), "{texts:?}");
    // After 1 s of silence the driver asked again for streaming.
    let raw = Command::STREAM_RAW.encode();
    assert!(c
        .writes
        .iter()
        .any(|(t, w)| *w == raw && (11.0..11.5).contains(t)));
}

#[tokio::test(start_paused = true)]
async fn a_long_stall_drops_the_link_and_reconnects() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig {
        faults: vec![Fault::Stall {
            at_s: 5.0,
            for_s: 10.0,
        }],
        ..Default::default()
    });
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    until(t0, 20.0).await;
    drain(&mut run, &mut seen);
    // Dropped after 4 s of silence, and again while the stall goes on.
    assert!(!seen.disconnects.is_empty());
    assert!(
        (seen.disconnects[0] - 9.0).abs() < 0.3,
        "{:?}",
        seen.disconnects
    );
    assert!(fake.counters().connections >= 2);
    assert!(seen.texts.iter().any(|t| t.contains("no data for")));
    stop(run, &mut seen).await;
}

fn other(id: &str, name: &str, rssi: i16, myo: bool) -> Advert {
    Advert {
        id: id.into(),
        mac: Some(id.into()),
        name: Some(name.into()),
        rssi: Some(rssi),
        services: if myo { vec![CONTROL_SERVICE] } else { vec![] },
    }
}

#[test]
fn picking_checks_services_and_honours_the_chosen_device() {
    let list = vec![
        other("11:11:11:11:11:11", "HR band", -30, false),
        other("22:22:22:22:22:22", "Myo", -70, true),
        other("33:33:33:33:33:33", "Lab Myo", -50, true),
    ];
    let (best, note) = pick(&list, None).unwrap();
    assert_eq!(
        best.id, "33:33:33:33:33:33",
        "strongest Myo, not the heart-rate band"
    );
    assert!(note.unwrap().contains("--device"));
    let (chosen, note) = pick(&list, Some("22:22:22:22:22:22".to_lowercase().as_str())).unwrap();
    assert_eq!(chosen.id, "22:22:22:22:22:22");
    assert!(note.is_none());
    assert_eq!(
        pick(&list, Some("Lab Myo")).unwrap().0.id,
        "33:33:33:33:33:33"
    );
    let err = pick(&list, Some("44:44:44:44:44:44")).unwrap_err();
    assert!(
        err.contains("not in range") && err.contains("Lab Myo"),
        "{err}"
    );
    assert!(pick(&list[..1], None).unwrap_err().contains("no Myo"));
}

#[tokio::test(start_paused = true)]
async fn the_named_armband_is_used_when_others_are_in_range() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig {
        rssi: -80,
        others: vec![
            other("11:11:11:11:11:11", "HR band", -30, false),
            other("33:33:33:33:33:33", "Other Myo", -40, true),
        ],
        ..Default::default()
    });
    let config = DriverConfig {
        device: Some("d2:3b:85:94:32:8e".into()),
        ..Default::default()
    };
    let mut run = start(&fake, config);
    let mut seen = Seen::default();
    until(t0, 5.0).await;
    drain(&mut run, &mut seen);
    assert_eq!(seen.connected, 1);
    assert!(!seen.frame_times.is_empty());
    stop(run, &mut seen).await;
}

#[tokio::test(start_paused = true)]
async fn stopping_releases_the_armband_as_it_was_found() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig::default());
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    until(t0, 3.0).await;
    drain(&mut run, &mut seen);
    stop(run, &mut seen).await;
    let c = fake.counters();
    assert!(!c.connected && !c.streaming && !c.never_sleep, "{c:?}");
    let tail: Vec<Vec<u8>> = c
        .writes
        .iter()
        .rev()
        .take(2)
        .rev()
        .map(|(_, w)| w.clone())
        .collect();
    assert_eq!(
        tail,
        vec![
            Command::STREAM_OFF.encode(),
            Command::SetSleepMode(SleepMode::Normal).encode()
        ]
    );
    assert_eq!(seen.states.last(), Some(&LinkState::Stopped));
}

#[tokio::test(start_paused = true)]
async fn no_adapter_is_one_clear_event_and_the_driver_ends() {
    let fake = FakeArmband::new(FakeConfig {
        fail_with: Some(TransportError::NoAdapter),
        ..Default::default()
    });
    let mut run = start(&fake, DriverConfig::default());
    let _ = (&mut run.task).await;
    let mut seen = Seen::default();
    drain(&mut run, &mut seen);
    let e = seen.failed.expect("failed");
    let msg = e.to_string();
    assert!(msg.contains("no adapter") && !msg.contains('\n'), "{msg}");
    for e in [
        TransportError::PoweredOff,
        TransportError::PermissionDenied,
        TransportError::ServiceUnavailable("org.freedesktop.DBus".into()),
    ] {
        assert!(e.is_fatal());
        assert!(!e.to_string().contains('\n'));
    }
}

#[tokio::test(start_paused = true)]
async fn an_armband_out_of_range_is_waited_for() {
    let t0 = Instant::now();
    let fake = FakeArmband::new(FakeConfig {
        faults: vec![Fault::Disconnect {
            at_s: 0.0,
            absent_s: 6.0,
        }],
        ..Default::default()
    });
    let mut run = start(&fake, DriverConfig::default());
    let mut seen = Seen::default();
    until(t0, 12.0).await;
    drain(&mut run, &mut seen);
    assert!(seen
        .texts
        .iter()
        .any(|t| t.contains("no Myo armband in range")));
    assert_eq!(seen.connected, 1);
    let first = seen.frame_times.first().copied().expect("data");
    assert!(first > 6.0 && first < 9.0, "{first}");
    stop(run, &mut seen).await;
}

#[tokio::test(start_paused = true)]
async fn record_writes_a_session_that_reads_back() {
    let scratch = tempfile::tempdir().expect("temp dir");
    // A folder that does not exist yet: recording creates it.
    let dir = scratch.path().join("record");
    let out = dir.join("fake.jsonl");
    let fake = FakeArmband::new(FakeConfig::default());
    let mut reports = 0;
    let s = record(
        fake.clone(),
        DriverConfig::default(),
        &out,
        Some("tester".into()),
        Some(10.0),
        std::future::pending::<()>(),
        |_| reports += 1,
    )
    .await
    .expect("recorded");
    assert!(reports >= 9);
    assert!(s.emg_frames.abs_diff(2000) <= 4, "{}", s.emg_frames);
    assert!(s.imu_samples.abs_diff(500) <= 2, "{}", s.imu_samples);
    let session = myopilot::session::read_session(&out).expect("reads back");
    assert_eq!(session.frames().len() as u64, s.emg_frames);
    assert_eq!(
        session.header.device.mac.as_deref(),
        Some("D2:3B:85:94:32:8E")
    );
    assert_eq!(
        session.header.device.firmware.as_deref(),
        Some("1.5.1970 REV-D")
    );
    assert_eq!(session.header.user.as_deref(), Some("tester"));
    assert_eq!(session.imu_samples().len() as u64, s.imu_samples);
    let kinds: Vec<&str> = session.records.iter().map(|r| r.kind()).collect();
    assert!(kinds.contains(&"rates") && kinds.contains(&"note") && kinds.contains(&"battery"));
    // The frames are at 200 Hz on the file's clock.
    let f = session.frames();
    let rate = (f.len() - 1) as f64 / (f.last().unwrap().t - f[0].t);
    assert!((rate - 200.0).abs() < 1.0, "{rate}");
    // A second recording to the same file is refused, and the first file is untouched.
    let before = std::fs::read(&out).unwrap();
    let again = record(
        fake.clone(),
        DriverConfig::default(),
        &out,
        None,
        Some(1.0),
        std::future::pending::<()>(),
        |_| {},
    )
    .await;
    assert!(matches!(again, Err(RecordError::Exists(_))));
    assert_eq!(std::fs::read(&out).unwrap(), before);
    // Bluetooth missing: an error, and no file.
    let none = dir.join("none.jsonl");
    let broken = FakeArmband::new(FakeConfig {
        fail_with: Some(TransportError::NoAdapter),
        ..Default::default()
    });
    let r = record(
        broken,
        DriverConfig::default(),
        &none,
        None,
        Some(1.0),
        std::future::pending::<()>(),
        |_| {},
    )
    .await;
    assert!(matches!(
        r,
        Err(RecordError::Bluetooth(TransportError::NoAdapter))
    ));
    assert!(!none.exists());
}

#[tokio::test(start_paused = true)]
async fn the_survey_lists_myos_only_with_battery_and_firmware() {
    let fake = FakeArmband::new(FakeConfig {
        others: vec![other("11:11:11:11:11:11", "HR band", -30, false)],
        ..Default::default()
    });
    let found = survey(&fake, Duration::from_secs(2), Duration::from_secs(3))
        .await
        .unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].battery, Some(87));
    assert_eq!(
        found[0].firmware.map(|f| f.to_string()).as_deref(),
        Some("1.5.1970 REV-D")
    );
    assert!(!fake.counters().connected, "the survey disconnects");
    sleep(Duration::from_millis(1)).await;
}
