//! The command line as a user meets it: the commands work, bad input is one line on stderr
//! naming the file and the problem, with a non-zero exit code, and never a panic.

mod common;

use common::{tmpdir, EXCERPT};
use std::process::{Command, Output};

fn myopilot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .args(args)
        .output()
        .expect("binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn bare_command_without_a_terminal_explains_and_runs_the_pipeline_on_bundled_data() {
    // Under `cargo test` stdout is a pipe: no console, a one-line notice, the pipeline summary.
    let out = myopilot(&[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("not a terminal"),
        "{}",
        text(&out.stderr)
    );
    let s = text(&out.stdout);
    assert!(s.contains("participant 12345"));
    assert_eq!(s.matches(" 18  |").count(), 12, "{s}");
}

#[test]
fn features_prints_the_13_by_24_by_12_observation() {
    let out = myopilot(&[
        "features", EXCERPT, "--sample", "idx_19", "--window", "5", "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["shape"], serde_json::json!([13, 24, 12]));
    assert_eq!(v["start_frame"], 200);
    let data = v["data"].as_array().unwrap();
    assert_eq!(data.len(), 13);
    assert_eq!(data[0].as_array().unwrap().len(), 24);
    assert_eq!(data[0][0].as_array().unwrap().len(), 12);
    // No IMU in this data: the quaternion channels are zero, EMG channels are not.
    assert_eq!(data[0][0][8], 0.0);
    assert!(data[0][0][0].as_f64().unwrap() > 0.0);
    let out = myopilot(&[
        "features",
        EXCERPT,
        "--sample",
        "testing/idx_7",
        "--window",
        "0",
    ]);
    assert!(out.status.success());
    let s = text(&out.stdout);
    assert!(s.contains("testingSamples/idx_7 (waveIn"));
    assert_eq!(s.lines().filter(|l| l.contains(" Hz ")).count(), 13 * 12);
}

#[test]
fn import_info_export_from_the_command_line() {
    let dir = tmpdir("cli-import");
    let sessions = dir.join("sessions");
    let out = myopilot(&[
        "import",
        "epn",
        EXCERPT,
        "--out",
        sessions.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("imported 12 sample(s)"));
    let one = sessions.join("12345-training-idx_19.jsonl");
    let out = myopilot(&["session", "info", one.to_str().unwrap()]);
    assert!(out.status.success());
    let s = text(&out.stdout);
    assert!(s.contains("1000 frames, 200.0/s measured"), "{s}");
    assert!(s.contains("gaps      none"));
    let out = myopilot(&["features", one.to_str().unwrap(), "--window", "17"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let back = dir.join("back.json");
    let out = myopilot(&[
        "export",
        "epn",
        sessions.to_str().unwrap(),
        "--out",
        back.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("exported 12 sample(s) from 12 session(s)"));
}

#[test]
fn export_epn_writes_a_sample_per_label_and_refuses_an_unlabelled_session() {
    let dir = tmpdir("cli-export");
    let back = dir.join("demo.epn.json");
    let out = myopilot(&[
        "export",
        "epn",
        "sessions/demo-12345.jsonl",
        "--out",
        back.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("exported 18 sample(s) from 1 session(s)"),
        "{}",
        text(&out.stdout)
    );
    // The same recording without its labels: one line naming it, and no file written.
    let bare = dir.join("bare.jsonl");
    std::fs::copy("sessions/demo-12345.jsonl", &bare).unwrap();
    let none = dir.join("bare.epn.json");
    let out = myopilot(&[
        "export",
        "epn",
        bare.to_str().unwrap(),
        "--out",
        none.to_str().unwrap(),
    ]);
    let err = text(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("bare.jsonl: has no labels"), "{err}");
    assert!(!none.exists());
}

#[test]
fn bad_input_is_one_line_naming_what_and_where() {
    let dir = tmpdir("cli-bad");
    let garbage = dir.join("garbage.json");
    std::fs::write(&garbage, [0u8, 159, 146, 150, 1, 2, 3]).unwrap();
    let empty = dir.join("empty.jsonl");
    std::fs::write(&empty, "").unwrap();
    let none = dir.join("none");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "features",
                garbage.to_str().unwrap(),
                "--sample",
                "idx_1",
                "--window",
                "0",
            ],
            "garbage.json",
        ),
        (
            vec!["features", EXCERPT, "--sample", "idx_2", "--window", "0"],
            "no sample \"idx_2\"",
        ),
        (vec!["features", EXCERPT, "--window", "0"], "--sample"),
        (
            vec!["features", EXCERPT, "--sample", "idx_7", "--window", "18"],
            "window 18 does not exist",
        ),
        (
            vec![
                "features", EXCERPT, "--sample", "idx_7", "--window", "0", "--stride", "0",
            ],
            "stride",
        ),
        (
            vec!["session", "info", empty.to_str().unwrap()],
            "empty.jsonl: empty",
        ),
        (
            vec!["session", "info", "/nonexistent/x.jsonl"],
            "/nonexistent/x.jsonl",
        ),
        (
            vec![
                "import",
                "epn",
                garbage.to_str().unwrap(),
                "--out",
                dir.to_str().unwrap(),
            ],
            "garbage.json",
        ),
        (
            vec![
                "export",
                "epn",
                none.to_str().unwrap(),
                "--out",
                "/tmp/x.json",
            ],
            "none",
        ),
    ];
    for (args, expect) in cases {
        let out = myopilot(&args);
        let err = text(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
    }
}

#[test]
fn platform_commands_work_and_refuse_bad_input_in_one_line() {
    // The radio frame of Digi's classic example, escaped (API mode 2).
    let out = myopilot(&[
        "link",
        "frame",
        "--mode",
        "api2",
        "--type",
        "tx",
        "--dest",
        "0013A200400A0127",
        "--payload",
        "TxData0A",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(
        text(&out.stdout).trim(),
        "7E 00 16 10 01 00 7D 33 A2 00 40 0A 01 27 FF FE 00 00 54 78 44 61 74 61 30 41 7D 33"
    );
    // The same frame in today's spelling; without --api a frame is built in mode 1.
    let out = myopilot(&[
        "link",
        "frame",
        "--api",
        "2",
        "--dest",
        "0013A200400A0127",
        "--payload",
        "TxData0A",
    ]);
    assert_eq!(
        text(&out.stdout).trim(),
        "7E 00 16 10 01 00 7D 33 A2 00 40 0A 01 27 FF FE 00 00 54 78 44 61 74 61 30 41 7D 33"
    );
    let out = myopilot(&["link", "frame", "--payload", "hi"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).starts_with("7E 00 10 10 01"),
        "{}",
        text(&out.stdout)
    );
    // UR5 forward kinematics as JSON.
    let out = myopilot(&["ur5", "fk", "--q", "0,0,0,0,0,0", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!((v["T"][0][3].as_f64().unwrap() + 0.81725).abs() < 1e-9);
    // A scripted helicopter flight.
    let dir = tmpdir("cli-sim");
    let script = dir.join("step.flight");
    std::fs::write(&script, "1 waveOut\n12 end\n").unwrap();
    let svg = dir.join("heli.svg");
    let out = myopilot(&[
        "sim",
        "heli",
        "--script",
        script.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("travel        0.0°    30.0°"),
        "{}",
        text(&out.stdout)
    );
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    // Bad input: one line naming what and where, non-zero exit.
    let good = dir.join("good.flight");
    std::fs::write(&good, "1 waveOut\n2 end\n").unwrap();
    std::fs::write(&script, "1 waveOut\n2 wave\n").unwrap();
    let bad_rig = dir.join("rig.toml");
    std::fs::write(&bad_rig, "[model]\nmass_body_kg = -1.0\n").unwrap();
    for (args, needle) in [
        (
            vec!["sim", "heli", "--script", script.to_str().unwrap()],
            "step.flight:2: unknown step `wave`",
        ),
        (
            vec![
                "sim",
                "heli",
                "--script",
                good.to_str().unwrap(),
                "--rig",
                bad_rig.to_str().unwrap(),
            ],
            "mass_body_kg = -1",
        ),
        (vec!["ur5", "fk", "--q", "0,1"], "the UR5 has 6 joints"),
        (vec!["ur5", "fk", "--q", "0,0,0,0,0,nan"], "outside ±2π"),
        (
            vec![
                "link",
                "frame",
                "--mode",
                "api1",
                "--type",
                "tx",
                "--dest",
                "XYZ",
                "--payload",
                "a",
            ],
            "--dest XYZ",
        ),
        (
            vec!["heli-sim", "--port", "/dev/myopilot-none"],
            "/dev/myopilot-none",
        ),
        (vec!["--platform", "heli-xbee"], "needs --port"),
        (
            vec!["link", "frame", "--api", "0", "--payload", "a"],
            "--api 0: a frame is built in API mode 1 or 2",
        ),
        (
            vec!["--platform", "ur5-sim", "--port", "/dev/x"],
            "needs --platform heli-xbee",
        ),
    ] {
        let out = myopilot(&args);
        let err = text(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn myo_commands_decode_captures_and_explain_a_missing_bluetooth_in_one_line() {
    let o = myopilot(&[
        "myo",
        "decode",
        "--kind",
        "imu",
        "3e2eab2be5f824004e01bd0757000300f5fffcff",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_str(text(&o.stdout).trim()).unwrap();
    assert_eq!(v["imu"]["quat"][0], 0.7225341796875);
    let o = myopilot(&[
        "myo",
        "decode",
        "--kind",
        "firmware",
        "01 00 05 00 b2 07 02 00",
    ]);
    assert!(text(&o.stdout).contains("1.5.1970 REV-D"));
    let o = myopilot(&["myo", "decode", "--kind", "emg", "0102"]);
    assert!(!o.status.success());
    assert_eq!(
        text(&o.stderr).trim(),
        "myopilot: error: emg: 2 bytes, expected 16"
    );
    // Without Bluetooth (as on CI): one line saying what is missing; with it, a list. Never a
    // panic, and a failed recording leaves no file.
    let scratch = tempfile::tempdir().expect("temp dir");
    let out = scratch.path().join("rec.jsonl");
    for args in [
        vec!["devices", "--seconds", "0.5"],
        vec!["record", "--out", out.to_str().unwrap(), "--seconds", "0.5"],
    ] {
        let o = myopilot(&args);
        let err = text(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        if !o.status.success() {
            assert_eq!(err.trim().lines().count(), 1, "{err}");
            assert!(err.contains("Bluetooth"), "{err}");
            assert!(!out.exists());
        }
    }
    let _ = std::fs::remove_file(&out);
}

/// One line on stderr, a non-zero exit, no panic; the line, for more checks.
fn refused(args: &[&str]) -> String {
    let out = myopilot(args);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    err
}

#[test]
fn speed_needs_a_replay_and_its_range() {
    for speed in ["4", "100"] {
        let err = refused(&["--speed", speed]);
        assert!(
            err.contains(&format!("--speed {speed} needs --source replay FILE")),
            "{err}"
        );
    }
    let session = "sessions/demo-12345.jsonl";
    for speed in ["100", "0.1", "NaN"] {
        let err = refused(&["--source", "replay", session, "--speed", speed]);
        assert!(err.contains("0.25 to 8"), "{speed}: {err}");
    }
    // The radio's settings need the radio.
    let err = refused(&["--baud", "57600"]);
    assert!(err.contains("--baud") && err.contains("heli-xbee"), "{err}");
}

#[test]
fn console_options_are_checked_without_a_terminal_too() {
    // Under `cargo test` there is no terminal: a bad option is the same one-line error as in
    // one, and a good one is refused (nothing can honour it) rather than ignored.
    let err = refused(&["--source", "replay", "/nope.jsonl"]);
    assert!(err.contains("/nope.jsonl: No such file"), "{err}");
    let err = refused(&["--profile", "nosuch"]);
    assert!(err.contains("--profile nosuch: no profile.toml"), "{err}");
    let dir = tmpdir("cli-console-checked");
    let keymap = dir.join("bad.toml");
    std::fs::write(&keymap, "[operate]\nx = \"fly_away\"\n").unwrap();
    let err = refused(&["--keymap", keymap.to_str().unwrap()]);
    assert!(
        err.contains("bad.toml:2: unknown action `fly_away`"),
        "{err}"
    );
    let err = refused(&["--source", "replay", "sessions/demo-12345.jsonl"]);
    assert!(err.contains("needs a terminal"), "{err}");
    assert!(err.contains("--source"), "{err}");
    // Console options before another command are refused, not dropped.
    let err = refused(&["--speed", "4", "demo"]);
    assert!(err.contains("--speed") && err.contains("`demo`"), "{err}");
}

#[test]
fn options_before_script_are_honoured() {
    let dir = tmpdir("cli-script-keymap");
    let script = dir.join("tiny.script");
    std::fs::write(&script, "wait 0.2\nkey z\nexpect [operate]\n").unwrap();
    let keymap = dir.join("keys.toml");
    std::fs::write(&keymap, "[operate]\nz = \"help\"\n").unwrap();
    let (s, k) = (script.to_str().unwrap(), keymap.to_str().unwrap());
    // z opens the help (its `[operate]` table) with the keymap, before or after the file...
    for args in [
        vec!["--keymap", k, "script", s],
        vec!["script", s, "--keymap", k],
    ] {
        let out = myopilot(&args);
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        assert!(text(&out.stdout).contains("every expect held"));
    }
    // ...and without it z does nothing (a failed expect shows the screen below its line).
    let out = myopilot(&["script", s]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    let first = err.lines().next().unwrap_or_default();
    assert!(
        first.contains("tiny.script:3: expected `[operate]`"),
        "{err}"
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[operate]\nz = \"fly_away\"\n").unwrap();
    let err = refused(&["--keymap", bad.to_str().unwrap(), "script", s]);
    assert!(err.contains("bad.toml:2: unknown action"), "{err}");
    let err = refused(&["--keymap", k, "script", s, "--keymap", k]);
    assert!(err.contains("both before and after"), "{err}");
}

#[test]
fn an_os_error_is_said_once() {
    for args in [
        vec!["features", "/nonexistent.json", "--window", "0"],
        vec!["session", "info", "/nonexistent.json"],
        vec!["export", "epn", "/nonexistent.json", "--out", "/tmp/x.json"],
    ] {
        let err = refused(&args);
        assert!(err.contains("/nonexistent.json"), "{args:?}: {err}");
        assert_eq!(
            err.matches("No such file or directory").count(),
            1,
            "{args:?}: {err}"
        );
    }
}

#[test]
fn errors_without_a_line_show_none_and_unknown_steps_list_every_step() {
    let dir = tmpdir("cli-no-line");
    let err = refused(&["sim", "heli", "--script", "/nope.flight"]);
    assert!(err.contains("/nope.flight: "), "{err}");
    assert!(!err.contains(":0:"), "{err}");
    let tiny = dir.join("tiny.script");
    std::fs::write(&tiny, "wait 0.1\nsnapshot start\n").unwrap();
    let err = refused(&["script", tiny.to_str().unwrap(), "--profile", "nosuch"]);
    assert!(err.contains("tiny.script: --profile nosuch"), "{err}");
    assert!(!err.contains(":0:"), "{err}");
    // A missing session named by the script's `source` line is that line's error.
    std::fs::write(&tiny, "# replay\nsource replay /nope.jsonl\nwait 0.1\n").unwrap();
    let err = refused(&["script", tiny.to_str().unwrap()]);
    assert!(err.contains("tiny.script:2: /nope.jsonl"), "{err}");
    std::fs::write(&tiny, "wait 0.1\nsauce demo\n").unwrap();
    let err = refused(&["script", tiny.to_str().unwrap()]);
    assert!(err.contains("tiny.script:2: unknown step `sauce`"), "{err}");
    assert!(err.contains("source, platform,"), "{err}");
}

#[test]
fn session_info_names_the_imu_and_rounds_its_json() {
    let out = myopilot(&["session", "info", "sessions/demo-12345.jsonl"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    let imu = s.lines().find(|l| l.starts_with("imu")).unwrap_or_default();
    assert!(imu.contains("none"), "{s}");
    assert!(!imu.contains("None") && !imu.contains("nominal"), "{s}");
    let out = myopilot(&["session", "info", "sessions/demo-12345.jsonl", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let raw = text(&out.stdout);
    assert!(!raw.contains("9999999"), "{raw}");
    assert!(!raw.contains("0000000"), "{raw}");
    let v: serde_json::Value = serde_json::from_str(&raw).unwrap();
    assert_eq!(v["emg_rate_hz"], 200.0, "{raw}");
    assert_eq!(v["duration_s"], 89.99, "{raw}");
    assert_eq!(v["imu"], "none", "{raw}");
}

#[test]
fn features_refuses_sample_on_a_session_file() {
    let err = refused(&[
        "features",
        "sessions/demo-12345.jsonl",
        "--sample",
        "idx_1",
        "--window",
        "0",
    ]);
    assert!(
        err.contains("sessions/demo-12345.jsonl: a session file is one recording; --sample idx_1"),
        "{err}"
    );
}

#[test]
fn the_script_command_and_cargo_test_share_the_stored_snapshots() {
    // The committed script: compared with insta's files in tests/scripts/snapshots/.
    let out = myopilot(&["script", "tests/scripts/default-start.script"]);
    let s = text(&out.stdout);
    assert!(out.status.success(), "{s}{}", text(&out.stderr));
    assert!(!s.contains("no stored copy"), "{s}");
    for name in ["operate", "help", "too-small"] {
        assert!(
            s.contains(&format!(
                "snapshot {name}: same as tests/scripts/snapshots/default-start-{name}.snap"
            )),
            "{s}"
        );
    }
    // --update writes exactly what insta writes (header and screen), so `cargo test` passes.
    let scratch = tmpdir("cli-script-update");
    let dir = scratch.join("tests/scripts");
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("default-start.script");
    std::fs::copy("tests/scripts/default-start.script", &copy).unwrap();
    let out = myopilot(&["script", copy.to_str().unwrap(), "--update"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    for name in ["operate", "help", "too-small"] {
        let file = format!("snapshots/default-start-{name}.snap");
        assert_eq!(
            std::fs::read_to_string(dir.join(&file)).unwrap(),
            std::fs::read_to_string(format!("tests/scripts/{file}")).unwrap(),
            "{file}"
        );
    }
    // A changed screen is a difference, and a failure.
    let help = dir.join("snapshots/default-start-help.snap");
    let stored = std::fs::read_to_string(&help).unwrap();
    std::fs::write(&help, stored.replace("[operate]", "[elsewhere]")).unwrap();
    let out = myopilot(&["script", copy.to_str().unwrap()]);
    assert!(!out.status.success());
    let s = text(&out.stdout);
    assert!(s.contains("snapshot help (line "), "{s}");
    assert!(s.contains("): DIFFERS from"), "{s}");
    // Only the changed row, old and new (not the whole screen).
    let row = |mark: &str, text: &str| {
        s.lines()
            .any(|l| l.starts_with(&format!("  {mark} ")) && l.contains(text))
    };
    assert!(row("-", "[elsewhere]") && row("+", "[operate]"), "{s}");
    assert!(
        !s.contains("EMG envelope"),
        "the unchanged rows are left out: {s}"
    );
    assert!(s.contains("snapshot operate: same as"), "{s}");
    assert!(text(&out.stderr).contains("1 snapshot(s) differ"));
    // Two snapshots of one name: refused, naming both lines.
    let twice = dir.join("twice.script");
    std::fs::write(
        &twice,
        "wait 0.1\nsnapshot start\nwait 0.1\nsnapshot start\n",
    )
    .unwrap();
    let out = myopilot(&["script", twice.to_str().unwrap(), "--update"]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("twice.script:4:") && err.contains("line 2 took that name already"),
        "{err}"
    );
    // A script elsewhere keeps its snapshots beside it, in the same format.
    let other = tmpdir("cli-script-elsewhere");
    let tiny = other.join("tiny.script");
    std::fs::write(&tiny, "wait 0.1\nsnapshot start\n").unwrap();
    let out = myopilot(&["script", tiny.to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("no stored copy at"));
    assert!(myopilot(&["script", tiny.to_str().unwrap(), "--update"])
        .status
        .success());
    let snap = std::fs::read_to_string(other.join("snapshots/tiny-start.snap")).unwrap();
    assert!(
        snap.starts_with("---\nsource: myopilot script\ndescription: \""),
        "{snap}"
    );
    let out = myopilot(&["script", tiny.to_str().unwrap()]);
    assert!(text(&out.stdout).contains("snapshot start: same as"));
}

#[test]
fn export_epn_refuses_an_existing_file_unless_forced_and_never_leaves_half_a_file() {
    let dir = tmpdir("cli-export-force");
    let file = dir.join("user.json");
    std::fs::write(&file, "old").unwrap();
    let f = file.to_str().unwrap();
    let session = "sessions/demo-12345.jsonl";
    // Refused in one line naming the file and the way out; the file is untouched.
    let err = refused(&["export", "epn", session, "--out", f]);
    assert!(err.contains("user.json: exists already"), "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "old");
    // A missing input is still its own error, before the output is looked at.
    let err = refused(&["export", "epn", "/nonexistent.jsonl", "--out", f]);
    assert!(err.contains("/nonexistent.jsonl: No such file"), "{err}");
    // A failed export with --force leaves the old file whole, and no temporary file beside it.
    let bare = dir.join("bare.jsonl");
    std::fs::copy(session, &bare).unwrap();
    let err = refused(&[
        "export",
        "epn",
        bare.to_str().unwrap(),
        "--out",
        f,
        "--force",
    ]);
    assert!(err.contains("has no labels"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "old");
    let names = |d: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&dir), ["bare.jsonl", "user.json"]);
    // --force replaces it.
    let out = myopilot(&["export", "epn", session, "--out", f, "--force"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert!(v.get("trainingSamples").is_some(), "{v}");
    assert_eq!(names(&dir), ["bare.jsonl", "user.json"]);
}

#[test]
fn session_info_on_an_epn_file_says_what_it_is_and_what_reads_it() {
    let err = refused(&["session", "info", EXCERPT]);
    assert!(
        err.contains("user-12345-excerpt.json: an EPN user file (JSON), not a session file"),
        "{err}"
    );
    assert!(
        err.contains("myopilot features FILE --sample ID") && err.contains("import epn"),
        "{err}"
    );
    // Anything else that is not a session keeps the session reader's own error.
    let dir = tmpdir("cli-info-not-epn");
    let junk = dir.join("junk.json");
    std::fs::write(&junk, "{\"hello\": 1}\n").unwrap();
    let err = refused(&["session", "info", junk.to_str().unwrap()]);
    assert!(err.contains("junk.json: "), "{err}");
    assert!(!err.contains("EPN user file"), "{err}");
}

#[test]
fn options_that_cannot_be_honoured_are_refused_before_anything_starts() {
    let dir = tmpdir("cli-refused");
    // --record on a file that exists: refused (it used to fly, armed, with no recording).
    let taken = dir.join("taken.jsonl");
    std::fs::write(&taken, "kept").unwrap();
    let out = myopilot(&["--record", taken.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains("exists already") && err.contains("taken.jsonl"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read_to_string(&taken).unwrap(), "kept");
    // A flight with no steps.
    let empty = dir.join("empty.flight");
    std::fs::write(&empty, "# nothing\n").unwrap();
    let err = text(&myopilot(&["sim", "heli", "--script", empty.to_str().unwrap()]).stderr);
    assert!(
        err.contains("empty.flight") && err.contains("no steps"),
        "{err}"
    );
    // --per-gesture 0 is the option's fault, not the file's.
    let err = text(
        &myopilot(&[
            "import",
            "epn",
            "tests/data/myo-readings/user-12345-excerpt.json",
            "--join",
            dir.join("j.jsonl").to_str().unwrap(),
            "--per-gesture",
            "0",
        ])
        .stderr,
    );
    assert!(
        err.contains("--per-gesture") && !err.contains("no labelled"),
        "{err}"
    );
    // export epn --out a folder: says so.
    let err = text(
        &myopilot(&[
            "export",
            "epn",
            "sessions/demo-12345.jsonl",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stderr,
    );
    assert!(err.contains("is a folder"), "{err}");
}

#[test]
fn a_refused_command_line_is_one_line_and_help_is_not_an_error() {
    for (args, needle) in [
        (
            vec!["--platform", "foo"],
            "possible values: heli-sim, heli-xbee, ur5-sim",
        ),
        (
            vec!["link", "frame", "--api", "3", "--payload", "a"],
            "'3' for '--api",
        ),
        (vec!["train", "--bogus"], "unexpected argument '--bogus'"),
    ] {
        let out = myopilot(&args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("myopilot: error: ") && err.contains(needle),
            "{err}"
        );
    }
    let out = myopilot(&["--help"]);
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("--platform"));
}

#[test]
fn profile_onset_gives_an_old_profile_the_decider_and_refuses_a_split_without_takes() {
    let scratch = tmpdir("profile-onset");
    let dir = common::old_profile(&scratch.join("old"));
    let d = dir.display().to_string();
    // A profile without calibration takes, and none given: one line naming the folder.
    let err = refused(&["profile", "onset", "--profile", &d]);
    assert!(
        err.contains("calibration") && err.contains("--data"),
        "{err}"
    );
    std::fs::create_dir_all(dir.join("calibration")).expect("an empty calibration/");
    let err = refused(&["profile", "onset", "--profile", &d]);
    assert!(err.contains("no calibration takes"), "{err}");
    let before = std::fs::read(dir.join("profile.toml")).expect("profile.toml");
    // An EPN file whose split holds no take: refused, the profile as it was.
    let no_rest = scratch.join("no-takes.json");
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(EXCERPT).expect("excerpt")).expect("JSON");
    v["trainingSamples"] = serde_json::json!({});
    std::fs::write(&no_rest, serde_json::to_vec(&v).expect("JSON")).expect("write");
    let err = refused(&[
        "profile",
        "onset",
        "--profile",
        &d,
        "--data",
        &no_rest.display().to_string(),
    ]);
    assert!(
        err.contains("no-takes.json") && err.contains("no onset decider"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("profile.toml")).expect("profile.toml"),
        before
    );
    // The excerpt's trainingSamples: stored, and the profile loads with it.
    let out = myopilot(&["profile", "onset", "--profile", &d, "--data", EXCERPT]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("at the onset"),
        "{}",
        text(&out.stdout)
    );
    let p = myopilot::profile::Profile::load(&dir).expect("loads");
    assert!(p.file.onset.is_some());
}
