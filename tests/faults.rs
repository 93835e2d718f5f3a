//! Faults of the machine the console runs on, each in a child process so the fault is real:
//! the recorder killed with SIGKILL loses at most its flush interval of data; a disk that
//! fills while recording stops the recording with a message and the flight goes on. The child
//! is this test binary run again on one `#[ignore]`d test, told its part by an environment
//! variable.

mod common;

use myopilot::console::setup::{build, ConsoleOptions, SourceSpec};
use myopilot::console::Key;
use myopilot::session::{read_session, Record, SessionHeader, SessionWriter, FLUSH_INTERVAL_MS};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ROLE: &str = "MYOPILOT_FAULT_CHILD";
const PATH: &str = "MYOPILOT_FAULT_PATH";

fn child(test: &str, role: &str, path: &std::path::Path) -> Command {
    let mut c = Command::new(std::env::current_exe().expect("test binary"));
    c.args([
        "--exact",
        test,
        "--include-ignored",
        "--nocapture",
        "--test-threads=1",
    ])
    .env(ROLE, role)
    .env(PATH, path)
    .stdout(Stdio::piped())
    .stderr(Stdio::null());
    c
}

/// The child: records 200 Hz EMG in real time for up to 5 s, as the console's recorder does
/// (one record of two frames every 10 ms, `tick` in between); says "started" when the header
/// is on disk. Its `t` is seconds since that line.
#[test]
#[ignore = "run by kill_9_while_recording_loses_at_most_the_flush_interval"]
fn recording_child() {
    if std::env::var(ROLE).as_deref() != Ok("record") {
        return;
    }
    let path = std::path::PathBuf::from(std::env::var_os(PATH).expect("path"));
    let header = SessionHeader::new_myo(None, myopilot::session::ImuKind::None);
    let mut w = SessionWriter::create(&path, &header).expect("create");
    println!("started");
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(5) {
        let t = t0.elapsed().as_secs_f64();
        w.append(&Record::Emg {
            t,
            frames: vec![[1; 8], [2; 8]],
        })
        .expect("append");
        w.tick().expect("tick");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn kill_9_while_recording_loses_at_most_the_flush_interval() {
    if std::env::var_os(ROLE).is_some() {
        return;
    }
    let dir = common::tmpdir("fault-kill9");
    let path = dir.join("killed.jsonl");
    let mut c = child("recording_child", "record", &path)
        .spawn()
        .expect("spawn");
    let mut out = BufReader::new(c.stdout.take().expect("stdout"));
    let mut line = String::new();
    out.read_line(&mut line).expect("read");
    // The test harness may print its own lines first.
    while !line.contains("started") {
        line.clear();
        if out.read_line(&mut line).expect("read") == 0 {
            panic!("the child ended before recording");
        }
    }
    let started = Instant::now();
    std::thread::sleep(Duration::from_millis(1500));
    let killed_at = started.elapsed().as_secs_f64();
    c.kill().expect("SIGKILL");
    let _ = c.wait();
    let session = read_session(&path).expect("a killed recording still reads");
    let last = session.frames().last().map_or(0.0, |f| f.t);
    let lost_s = killed_at - last;
    eprintln!(
        "kill -9 at {killed_at:.3} s: last frame on disk at {last:.3} s, {:.0} ms lost (flush interval {FLUSH_INTERVAL_MS} ms)",
        lost_s * 1e3
    );
    // The flush interval, plus the 10 ms between records and scheduling slack of a busy
    // 2-core test machine.
    assert!(
        lost_s <= FLUSH_INTERVAL_MS as f64 / 1e3 + 0.06,
        "lost {lost_s:.3} s of recording"
    );
}

/// The child: the console on the practice armband, armed, recording, 30 s of simulated
/// flight under a file-size limit that the recording outgrows; prints what it ended with.
#[test]
#[ignore = "run by a_full_disk_stops_the_recording_and_the_flight_goes_on"]
fn disk_full_child() {
    if std::env::var(ROLE).as_deref() != Ok("disk-full") {
        return;
    }
    let dir = std::path::PathBuf::from(std::env::var_os(PATH).expect("path"));
    let mut options = ConsoleOptions::demo().scripted();
    options.source = SourceSpec::Synthetic { seed: 3 };
    options.sessions_dir = dir.join("sessions");
    options.profiles_dir = dir.join("profiles");
    let mut app = build(&options).expect("console");
    app.handle_key(Key::parse("r").expect("key").to_event());
    assert!(app.recording().is_some(), "recording started");
    let mut stopped_at = None;
    let mut message = String::new();
    let mut commands_after = 0u32;
    for step in 0..3000u32 {
        app.advance(0.01);
        if stopped_at.is_none() && app.recording().is_none() {
            stopped_at = Some(f64::from(step) * 0.01);
            message = app.message.clone().map(|m| m.1).unwrap_or_default();
        }
        if stopped_at.is_some()
            && app
                .last_command()
                .is_some_and(|c| c.0 >= app.clock_s - 0.011)
        {
            commands_after += 1;
        }
    }
    println!(
        "RESULT {}",
        serde_json::json!({
            "stopped_at_s": stopped_at,
            "message": message,
            "armed": app.armed(),
            "commands_after": commands_after,
        })
    );
}

#[test]
fn a_full_disk_stops_the_recording_and_the_flight_goes_on() {
    if std::env::var_os(ROLE).is_some() {
        return;
    }
    let dir = common::tmpdir("fault-disk-full");
    // A 64 KiB file-size limit stands in for a full disk: writes past it fail (EFBIG) as they
    // would with ENOSPC. SIGXFSZ is ignored (an ignored signal stays ignored across exec), so
    // the write fails instead of the process dying.
    let exe = std::env::current_exe().expect("test binary");
    let out = Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 128; exec \"$0\" --exact disk_full_child --include-ignored --nocapture --test-threads=1")
        .arg(&exe)
        .env(ROLE, "disk-full")
        .env(PATH, dir.as_os_str())
        .stderr(Stdio::null())
        .output()
        .expect("sh");
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find_map(|l| l.split_once("RESULT ").map(|(_, r)| r))
        .unwrap_or_else(|| panic!("no result from the child: {text}"));
    let v: serde_json::Value = serde_json::from_str(line).expect("json");
    eprintln!("disk full: {v}");
    let stopped = v["stopped_at_s"].as_f64().expect("the recording stopped");
    assert!(stopped > 0.0);
    let message = v["message"].as_str().unwrap_or_default();
    assert!(message.contains("recording stopped"), "{message}");
    assert_eq!(v["armed"], true, "the flight goes on");
    assert!(
        v["commands_after"].as_u64().unwrap_or(0) > 100,
        "setpoints kept flowing after the recording stopped: {v}"
    );
}
