//! Nothing slow runs in the console's loop: a session or profile picked in a picker loads on a
//! worker thread and the armband is released on one, each reporting back through the App's
//! one channel of results (`App::jobs`), which `advance` polls. The pick disarms at once (the
//! interlock); the old source or profile stays, disarmed, until the result arrives; a failed
//! load says why on one line and leaves everything as it was. Scripted runs (deterministic) do
//! the same work inline, so their screens read as before.
//!
//! No wall-clock asserts: each test checks the structure (what `update` leaves behind, what
//! `advance` applies once the result has arrived), waiting for results with a generous bound.

mod common;

use myopilot::console::app::PickItem;
use myopilot::console::jobs::{JobKind, JobResult};
use myopilot::console::setup::{build, ConsoleOptions, SourceSpec};
use myopilot::console::terminal::{LoopStats, LOOP_BUDGET};
use myopilot::console::{Action, App};
use myopilot::myo::fake::FakeArmband;
use myopilot::myo::{DriverConfig, LiveArmband};
use std::path::Path;
use std::time::Duration;

/// A console as the terminal runs it (`deterministic` false: jobs on threads), colours off,
/// its sessions and profiles in a scratch folder; the bundled demo session copied there.
fn console(source: SourceSpec, name: &str, deterministic: bool) -> (App, common::Scratch) {
    let scratch = common::tmpdir(&format!("jobs-{name}"));
    let mut options = ConsoleOptions::demo();
    options.deterministic = deterministic;
    options.color = false;
    options.source = source;
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    std::fs::create_dir_all(&options.sessions_dir).expect("sessions folder");
    std::fs::create_dir_all(&options.profiles_dir).expect("profiles folder");
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo-12345.jsonl");
    std::fs::copy(&demo, options.sessions_dir.join("copy.jsonl")).expect("copy the demo");
    (build(&options).expect("console"), scratch)
}

fn message(app: &App) -> String {
    app.message
        .as_ref()
        .map(|m| m.1.clone())
        .unwrap_or_default()
}

/// Opens the picker of `action` and accepts the entry labelled `label`.
fn pick(app: &mut App, action: Action, label: &str) {
    app.update(action);
    let picker = app.picker.as_mut().expect("picker open");
    picker.selected = picker
        .items
        .iter()
        .position(|(l, _)| l == label)
        .unwrap_or_else(|| panic!("no `{label}` in {:?}", picker.items));
    app.update(Action::Accept);
}

/// Armed (the simulated helicopter starts armed; else the arm key).
fn arm(app: &mut App) {
    if !app.armed() {
        app.update(Action::ToggleArm);
    }
    assert!(app.armed(), "cannot arm: {}", message(app));
}

/// Ticks of console time until no job is in flight (10 ms each, a short sleep between so the
/// worker runs); at most about 60 s of wall clock. Returns the ticks it took.
fn advance_until_done(app: &mut App) -> u32 {
    for i in 1..=12_000u32 {
        std::thread::sleep(Duration::from_millis(5));
        app.advance(0.01);
        if !app.jobs.busy() {
            return i;
        }
    }
    panic!("jobs still running: {:?}", app.jobs.running());
}

#[test]
fn a_session_picked_loads_in_the_background_and_the_pick_disarms_at_once() {
    common::portable_kernels();
    let (mut app, scratch) = console(SourceSpec::Synthetic { seed: 3 }, "session", false);
    arm(&mut app);
    pick(&mut app, Action::PickSession, "copy.jsonl");
    // `update` came back before the session was read: the old source still plays, the new one
    // is not there yet, and the platform is disarmed from the pick on.
    assert!(app.picker.is_none());
    assert!(
        app.player().is_none(),
        "the session was read inside `update`"
    );
    assert!(
        app.flight.synthetic().is_some(),
        "the old source is kept until the new one is read"
    );
    assert!(
        !app.armed() && app.stopped(),
        "the pick must disarm at once"
    );
    // The picker disarmed as it opened (it hides the platform), and said so then.
    assert!(app.flight.interlocked(), "{:?}", app.flight.arm_state());
    assert!(
        message(&app).contains("loading copy.jsonl"),
        "{}",
        message(&app)
    );
    let job = app.jobs.get(JobKind::Session).expect("a session job runs");
    assert_eq!(job.what, "loading copy.jsonl");
    // A second pick of a session while one loads is refused, and the picker stays open.
    pick(&mut app, Action::PickSession, "demo-12345 (bundled)");
    assert!(
        message(&app).contains("still loading copy.jsonl"),
        "{}",
        message(&app)
    );
    assert!(app.picker.is_some(), "the picker stays for a later pick");
    app.update(Action::Back);
    // The loop goes on meanwhile: console time passes and the old source's frames flow.
    let clock = app.clock_s;
    let ticks = advance_until_done(&mut app);
    assert!(app.clock_s > clock);
    assert!(ticks >= 1);
    let player = app.player().expect("the session replays once it is read");
    assert_eq!(player.name, "copy.jsonl");
    assert!(app.flight.synthetic().is_none());
    assert_eq!(
        app.config.session_path.as_deref(),
        Some(scratch.join("sessions/copy.jsonl").as_path())
    );
    assert!(!app.armed(), "the new source arrives disarmed");
    assert!(
        message(&app).starts_with("replaying copy.jsonl"),
        "{}",
        message(&app)
    );
    // Re-arming is the operator's act.
    arm(&mut app);
}

#[test]
fn armed_while_a_session_loads_is_disarmed_when_it_arrives() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Synthetic { seed: 4 }, "rearm", false);
    arm(&mut app);
    pick(&mut app, Action::PickSession, "copy.jsonl");
    assert!(!app.armed());
    // The operator tries to arm on the old source while the new one loads: refused…
    app.update(Action::ToggleArm);
    assert!(!app.armed(), "arming refused while a session loads");
    assert!(message(&app).contains("not armed"), "{}", message(&app));
    advance_until_done(&mut app);
    // …and the new source takes over disarmed all the same.
    assert!(app.player().is_some());
    assert!(!app.armed(), "{}", message(&app));
    // The picker disarmed as it opened (it hides the platform), and said so then.
    assert!(app.flight.interlocked(), "{:?}", app.flight.arm_state());
}

#[test]
fn a_profile_picked_loads_in_the_background() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "profile", false);
    arm(&mut app);
    pick(&mut app, Action::PickProfile, "demo (bundled)");
    assert!(
        app.jobs.get(JobKind::Profile).is_some(),
        "the profile was loaded inside `update`"
    );
    assert!(
        app.pipeline().is_some(),
        "the old profile keeps recognising meanwhile"
    );
    assert!(!app.armed(), "the pick must disarm at once");
    // The picker disarmed as it opened (it hides the platform), and said so then.
    assert!(app.flight.interlocked(), "{:?}", app.flight.arm_state());
    assert!(app.jobs.get(JobKind::Profile).is_some());
    advance_until_done(&mut app);
    assert_eq!(app.profile_name(), "demo");
    assert!(
        message(&app).starts_with("profile demo (bundled) in use"),
        "{}",
        message(&app)
    );
    assert!(!app.armed());
}

#[test]
fn a_broken_profile_says_why_and_leaves_the_old_one_disarmed() {
    common::portable_kernels();
    let (mut app, scratch) = console(SourceSpec::Demo, "badprofile", false);
    let bad = scratch.join("profiles/broken");
    std::fs::create_dir_all(&bad).expect("folder");
    std::fs::write(bad.join("profile.toml"), "not = [a profile").expect("write");
    arm(&mut app);
    pick(&mut app, Action::PickProfile, "broken");
    assert!(!app.armed());
    advance_until_done(&mut app);
    assert_eq!(app.profile_name(), "demo", "the old profile stays");
    assert!(app.pipeline().is_some());
    assert!(!app.armed(), "still disarmed: re-arming is the operator's");
    let msg = message(&app);
    assert!(msg.starts_with("profile not changed:"), "{msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    arm(&mut app);
}

/// The fault row "a 2 GB session picked from the picker": a sparse file (no disk used) over
/// `MAX_SESSION_BYTES`.
#[test]
fn a_2_gb_session_picked_says_why_on_one_line_and_nothing_is_lost() {
    common::portable_kernels();
    let (mut app, scratch) = console(SourceSpec::Synthetic { seed: 5 }, "huge", false);
    let huge = scratch.join("sessions/huge.jsonl");
    let size = 2 * myopilot::session::MAX_SESSION_BYTES + 12_345;
    std::fs::File::create(&huge)
        .and_then(|f| f.set_len(size))
        .expect("sparse file");
    arm(&mut app);
    pick(&mut app, Action::PickSession, "huge.jsonl");
    assert!(app.jobs.get(JobKind::Session).is_some(), "read on a worker");
    assert!(!app.armed());
    advance_until_done(&mut app);
    let msg = message(&app);
    assert!(msg.starts_with("session not opened:"), "{msg}");
    assert!(msg.contains("huge.jsonl") && msg.contains("GB"), "{msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    // Nothing lost: the old source still plays, nothing was replaced, the file is untouched.
    assert!(app.flight.synthetic().is_some() && app.player().is_none());
    assert!(app.config.session_path.is_none());
    assert_eq!(std::fs::metadata(&huge).map(|m| m.len()).ok(), Some(size));
    let clock = app.clock_s;
    app.advance(0.01);
    assert!(app.clock_s > clock);
    assert!(!app.armed(), "still disarmed: re-arming is the operator's");
    arm(&mut app);
}

#[test]
fn scripted_runs_load_inline_as_before() {
    common::portable_kernels();
    let (mut app, scratch) = console(SourceSpec::Synthetic { seed: 6 }, "inline", true);
    arm(&mut app);
    pick(&mut app, Action::PickSession, "copy.jsonl");
    assert!(!app.jobs.busy(), "no job left running in a scripted run");
    assert_eq!(app.player().map(|p| p.name.as_str()), Some("copy.jsonl"));
    let msg = message(&app);
    assert!(msg.starts_with("replaying copy.jsonl"), "{msg}");
    // The fault row, scripted: the same line at once.
    let huge = scratch.join("sessions/huge.jsonl");
    std::fs::File::create(&huge)
        .and_then(|f| f.set_len(2 * myopilot::session::MAX_SESSION_BYTES))
        .expect("sparse file");
    pick(&mut app, Action::PickSession, "huge.jsonl");
    assert!(
        message(&app).starts_with("session not opened:"),
        "{}",
        message(&app)
    );
    assert_eq!(app.player().map(|p| p.name.as_str()), Some("copy.jsonl"));
}

#[test]
fn the_armband_is_released_on_a_worker() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Synthetic { seed: 7 }, "release", false);
    let fake = FakeArmband::new(Default::default());
    app.use_live(LiveArmband::start_thread(
        DriverConfig::default(),
        move || async move { Ok(fake) },
    ));
    arm(&mut app);
    app.update(Action::ToggleArmband);
    // The armband is no longer the source from the key on; its driver lets go on a worker.
    assert!(app.flight.live().is_none());
    assert!(!app.armed());
    assert!(message(&app).contains("DISARMED"), "{}", message(&app));
    assert!(app.jobs.get(JobKind::ArmbandStop).is_some());
    // The key again while it lets go: no second armband meanwhile.
    app.update(Action::ToggleArmband);
    assert!(app.flight.live().is_none());
    assert!(
        message(&app).contains("still releasing"),
        "{}",
        message(&app)
    );
    advance_until_done(&mut app);
    assert!(
        message(&app).starts_with("armband released"),
        "{}",
        message(&app)
    );
    // The practice armband was still there: it is the source again (no fall-back replay).
    assert!(app.flight.synthetic().is_some());
    assert!(app.player().is_none());
    assert!(!app.armed());
}

#[test]
fn results_come_through_one_channel() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "channel", false);
    // A scan report handed in on the jobs' channel opens the picker (or says why not).
    let tx = app.jobs.sender();
    tx.send(JobResult::ArmbandScan(Ok(Vec::new())))
        .expect("send");
    app.advance(0.01);
    assert!(
        message(&app).contains("no Myo armband in range"),
        "{}",
        message(&app)
    );
    tx.send(JobResult::ArmbandScan(Err(
        myopilot::myo::TransportError::NoAdapter,
    )))
    .expect("send");
    app.advance(0.01);
    assert!(message(&app).contains("no adapter"), "{}", message(&app));
    assert!(app.picker.is_none());
    // Armbands found: the picker lists them.
    let advert = myopilot::myo::Advert {
        id: "D2:3B:85:94:32:8E".into(),
        mac: Some("D2:3B:85:94:32:8E".into()),
        name: Some("Myo".into()),
        rssi: Some(-60),
        services: vec![myopilot::myo::protocol::CONTROL_SERVICE],
    };
    tx.send(JobResult::ArmbandScan(Ok(vec![
        myopilot::myo::DeviceReport {
            advert,
            battery: Some(80),
            firmware: None,
            note: None,
        },
    ])))
    .expect("send");
    app.advance(0.01);
    let picker = app.picker.as_ref().expect("picker open");
    assert_eq!(
        picker.items[0].1,
        PickItem::Armband("D2:3B:85:94:32:8E".into())
    );
}

#[test]
fn the_status_line_shows_a_job_in_flight() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "spinner", false);
    pick(&mut app, Action::PickSession, "copy.jsonl");
    let mut terminal =
        ratatui::Terminal::new(ratatui::backend::TestBackend::new(220, 40)).expect("terminal");
    terminal
        .draw(|f| myopilot::console::draw::draw(&app, f))
        .expect("draw");
    let screen = myopilot::console::script::screen_text(&terminal);
    let first = screen.lines().next().unwrap_or_default();
    assert!(first.contains("loading copy.jsonl …"), "{first}");
    advance_until_done(&mut app);
    terminal
        .draw(|f| myopilot::console::draw::draw(&app, f))
        .expect("draw");
    let screen = myopilot::console::script::screen_text(&terminal);
    assert!(!screen
        .lines()
        .next()
        .unwrap_or_default()
        .contains("loading"));
}

#[test]
fn loop_stats_keep_the_longest_iteration() {
    common::portable_kernels();
    let mut s = LoopStats::default();
    s.record("advance", Duration::from_millis(2));
    s.record("draw", Duration::from_millis(5));
    s.record("key", LOOP_BUDGET + Duration::from_millis(1));
    s.record("advance", Duration::from_millis(1));
    assert_eq!(s.iterations, 4);
    assert_eq!(s.longest, LOOP_BUDGET + Duration::from_millis(1));
    assert_eq!(s.longest_branch, "key");
    assert_eq!(s.over_budget, 1);
    assert!(s.summary().contains("21.00 ms (key)"), "{}", s.summary());
}

#[test]
fn the_pickers_in_a_script_apply_at_once() {
    common::portable_kernels();
    let scratch = common::tmpdir("jobs-script");
    let mut base = ConsoleOptions::demo();
    base.sessions_dir = scratch.join("sessions");
    base.profiles_dir = scratch.join("profiles");
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo-12345.jsonl");
    let text = format!(
        "source replay-copy {}\nkey O\nkey down\nkey enter\nexpect replaying demo-12345.jsonl\n\
         key o\nkey enter\nexpect profile demo (bundled) in use\nsnapshot after\n",
        demo.display()
    );
    let mut app =
        myopilot::console::script::prepare(&text, "pickers.script", base).expect("prepare");
    let shots =
        myopilot::console::script::run_script(&mut app, &text, "pickers.script").expect("runs");
    assert!(!app.jobs.busy());
    assert!(!shots[0].text.contains('⠋') && !shots[0].text.contains("loading"));
}

#[test]
fn leaving_waits_for_the_armband_to_let_go() {
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "leave", false);
    let fake = FakeArmband::new(Default::default());
    app.use_live(LiveArmband::start_thread(
        DriverConfig::default(),
        move || async move { Ok(fake) },
    ));
    app.update(Action::ToggleArmband);
    assert!(app.jobs.get(JobKind::ArmbandStop).is_some());
    assert!(app
        .jobs
        .wait_for(JobKind::ArmbandStop, Duration::from_secs(30)));
    assert!(!app.jobs.busy());
}

#[test]
fn a_calibration_takes_only_the_results_of_the_job_it_waits_for() {
    use myopilot::console::calibrate::Phase;
    use myopilot::console::job_result::JobId;
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "training-ids", false);
    let tx = app.jobs.sender();
    let (waiting, stale) = (JobId::next(), JobId::next());
    app.calibration.phase = Phase::Training {
        done: 0,
        curve: Vec::new(),
        started_s: 0.0,
        job: waiting,
    };
    let epoch = |n| myopilot::hgr::EpochStats {
        epoch: n,
        mean_reward: 0.0,
        window_accuracy: 0.5,
        epsilon: 0.0,
        loss: 0.0,
    };
    // Another job's progress and end (one superseded or abandoned) leave the phase alone.
    tx.send(JobResult::TrainingProgress {
        job: stale,
        epoch: epoch(7),
    })
    .expect("send");
    tx.send(JobResult::TrainingDone {
        job: stale,
        outcome: Err("stale".into()),
    })
    .expect("send");
    tx.send(JobResult::RecalibrationDone {
        job: stale,
        result: Err("stale".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert!(
        matches!(&app.calibration.phase, Phase::Training { done: 0, curve, .. } if curve.is_empty())
    );
    // Its own progress, then its end, are taken.
    tx.send(JobResult::TrainingProgress {
        job: waiting,
        epoch: epoch(1),
    })
    .expect("send");
    app.advance(0.01);
    assert!(matches!(
        &app.calibration.phase,
        Phase::Training { done: 1, curve, .. } if curve == &vec![(0.5, 0.0)]
    ));
    tx.send(JobResult::TrainingDone {
        job: waiting,
        outcome: Err("no takes".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert!(matches!(&app.calibration.phase, Phase::Failed(m) if m == "training failed: no takes"));
    // Once the phase has moved on, even its own job's late result is ignored.
    tx.send(JobResult::RecalibrationDone {
        job: waiting,
        result: Err("late".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert!(matches!(&app.calibration.phase, Phase::Failed(m) if m == "training failed: no takes"));
}

#[test]
fn a_forgotten_or_superseded_feedback_update_is_ignored() {
    use myopilot::console::job_result::JobId;
    common::portable_kernels();
    let (mut app, _scratch) = console(SourceSpec::Demo, "learning-ids", false);
    let tx = app.jobs.sender();
    let (in_flight, superseded) = (JobId::next(), JobId::next());
    app.adapt.learning = Some(in_flight);
    tx.send(JobResult::FeedbackLearned {
        job: superseded,
        result: Err("superseded".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert_eq!(app.adapt.learning, Some(in_flight));
    assert!(!message(&app).contains("superseded"), "{}", message(&app));
    // The model in use was replaced: the update in flight is forgotten, its result ignored.
    app.adapt.forget();
    tx.send(JobResult::FeedbackLearned {
        job: in_flight,
        result: Err("forgotten".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert!(!message(&app).contains("forgotten"), "{}", message(&app));
    // The update in flight reports: taken, and learning is free again.
    let next = JobId::next();
    app.adapt.learning = Some(next);
    tx.send(JobResult::FeedbackLearned {
        job: next,
        result: Err("no calibration takes".into()),
    })
    .expect("send");
    app.advance(0.01);
    assert_eq!(app.adapt.learning, None);
    assert!(
        message(&app).contains("feedback not learned: no calibration takes"),
        "{}",
        message(&app)
    );
}
