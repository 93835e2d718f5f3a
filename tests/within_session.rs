//! `eval --within-session K`, the on-site flow: on the committed real excerpt (one session
//! holding both of its splits, so K = 1 leaves one take of each gesture to score) through the
//! command line with the default preset and with `--method dqn`, and the recording-sessions
//! index of the shared data against its 16 participants (skipped, loudly, without ../shared).

mod common;

use common::{shared_data, tmpdir, EXCERPT};
use myopilot::gesture::Gesture;
use myopilot::session::{read_epn, Split};
use myopilot::study::within::{plan, SessionIndex};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The excerpt as `DIR/myo-readings/user-12345.json` with an index beside the folder that puts
/// all twelve of its takes in session 1 (training takes first, as recorded).
fn excerpt_with_index(dir: &Path) -> PathBuf {
    let data = dir.join("myo-readings");
    std::fs::create_dir_all(&data).unwrap();
    let file = data.join("user-12345.json");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(EXCERPT), &file).unwrap();
    let user = read_epn(&file).unwrap();
    let mut splits = serde_json::Map::new();
    for split in [Split::Training, Split::Testing] {
        let ids: serde_json::Map<String, Value> = user
            .split(split)
            .map(|s| (s.id.clone(), Value::from(1)))
            .collect();
        splits.insert(split.key().into(), Value::Object(ids));
    }
    let index = serde_json::json!({ "12345": splits });
    std::fs::write(
        dir.join("myo-readings.recording-sessions.json"),
        index.to_string(),
    )
    .unwrap();
    file
}

#[test]
fn the_excerpt_calibrates_on_its_first_take_of_each_gesture_and_scores_the_second() {
    let dir = tmpdir("within-plan");
    let file = excerpt_with_index(&dir);
    let user = read_epn(&file).unwrap();
    let (_, index) = SessionIndex::find_for(&file)
        .unwrap()
        .expect("index beside");
    let plans = plan(&user, Some(&index), 1).unwrap();
    assert_eq!(plans.len(), 1);
    assert!(plans[0]
        .calibration
        .iter()
        .all(|s| s.split == Split::Training));
    assert!(plans[0].scored.iter().all(|s| s.split == Split::Testing));
    assert_eq!(plans[0].scored.len(), Gesture::ALL.len());
    // K = 2 uses both takes of each gesture: nothing left to score.
    assert!(plan(&user, Some(&index), 2).is_err());
}

#[test]
fn eval_within_session_writes_only_the_scored_takes_for_both_methods() {
    let dir = tmpdir("within-cli");
    let file = excerpt_with_index(&dir);
    for method in [None, Some("dqn")] {
        let responses = dir.join(format!("r-{}.json", method.unwrap_or("default")));
        let mut args = vec![
            "eval".to_string(),
            "--train-each".into(),
            file.display().to_string(),
            "--within-session".into(),
            "1".into(),
            "--filters".into(),
            "2".into(),
            "--epochs".into(),
            "1".into(),
            "--responses".into(),
            responses.display().to_string(),
        ];
        if let Some(m) = method {
            args.extend(["--method".into(), m.into()]);
        }
        let out = Command::new(env!("CARGO_BIN_EXE_myopilot"))
            .args(&args)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stdout}\n{stderr}");
        assert!(stdout.contains("within-session protocol"), "{stdout}");
        let expected = match method {
            None => "supervised preset",
            Some(_) => "fast preset",
        };
        assert!(stdout.contains(expected), "{stdout}");
        assert!(stdout.contains("mean ± std"), "{stdout}");
        assert!(stderr.contains("1 session(s), 6 scored takes"), "{stderr}");
        let v: Value = serde_json::from_slice(&std::fs::read(&responses).unwrap()).unwrap();
        let user = v["12345"].as_object().unwrap();
        assert_eq!(
            user.keys().collect::<Vec<_>>(),
            ["testing"],
            "the calibration takes (all training) are not answered"
        );
        let mut keys: Vec<&String> = user["testing"].as_object().unwrap().keys().collect();
        keys.sort();
        let want = ["idx_1", "idx_13", "idx_19", "idx_25", "idx_31", "idx_7"];
        assert_eq!(keys, want);
        for r in user["testing"].as_object().unwrap().values() {
            let labels = r["vectorOfLabels"].as_array().unwrap();
            assert_eq!(
                labels.len(),
                r["vectorOfTimePoints"].as_array().unwrap().len()
            );
            assert!(r["class"].is_string());
        }
    }
}

#[test]
fn eval_within_session_refuses_k_zero_and_needs_train_each() {
    let dir = tmpdir("within-refuse");
    let file = excerpt_with_index(&dir);
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_myopilot"))
            .args(args)
            .output()
            .unwrap()
    };
    let f = file.display().to_string();
    let out = run(&["eval", "--train-each", &f, "--within-session", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("K ≥ 1"));
    assert!(!run(&["eval", "--within-session", "1"]).status.success());
}

/// Runs the program; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn eval_within_session_with_a_base_adapts_it_per_session_and_scores_the_same_takes() {
    let dir = tmpdir("within-base");
    let file = excerpt_with_index(&dir);
    let (f, base) = (file.display().to_string(), common::demo_profile());
    let (r, e) = (dir.join("r.json"), dir.join("e.json"));
    let (code, stdout, stderr) = run(&[
        "eval",
        "--train-each",
        &f,
        "--within-session",
        "1",
        "--base",
        &base,
        "--sync",
        "1",
        "--responses",
        r.to_str().unwrap(),
        "--events",
        e.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("within-session adaptation of a given base model")
            && stdout.contains("profiles/demo"),
        "{stdout}"
    );
    assert!(stdout.contains("within-session split"), "{stdout}");
    assert!(
        stdout.contains("recalibrate K = 1: fine-tuning the given model"),
        "{stdout}"
    );
    assert!(
        stdout.contains("rotation correction from the first 1"),
        "{stdout}"
    );
    // A row per adaptation for the one participant: the six takes training from scratch at
    // K = 1 scores (the testing split: the index's one session begins with the training takes).
    let rows: Vec<&str> = stdout.lines().filter(|l| l.starts_with("12345 ")).collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    for row in &rows {
        assert_eq!(row.split_whitespace().nth(1), Some("6"), "{row}");
    }
    assert!(
        stderr.contains("user 1/1 12345: within-session, adapted"),
        "{stderr}"
    );
    // One file per adaptation, each holding exactly the scored takes under their split.
    let want = ["idx_1", "idx_13", "idx_19", "idx_25", "idx_31", "idx_7"];
    for (file, per_sample) in [("r.recalibrate-1.json", "class"), ("e.sync-1.json", "")] {
        let v: Value = serde_json::from_slice(&std::fs::read(dir.join(file)).unwrap()).unwrap();
        let user = v["12345"].as_object().unwrap();
        assert_eq!(user.keys().collect::<Vec<_>>(), ["testing"], "{file}");
        let mut keys: Vec<&String> = user["testing"].as_object().unwrap().keys().collect();
        keys.sort();
        assert_eq!(keys, want, "{file}");
        if !per_sample.is_empty() {
            assert!(user["testing"]["idx_1"][per_sample].is_string(), "{file}");
        } else {
            assert!(user["testing"]["idx_1"].is_array(), "{file}: events");
        }
    }
    assert!(
        stdout.contains("(6 scored sample(s)) written to"),
        "{stdout}"
    );
}

#[test]
fn eval_within_session_refuses_in_one_line_what_a_base_cannot_serve() {
    let dir = tmpdir("within-base-refuse");
    let file = excerpt_with_index(&dir);
    let (f, base) = (file.display().to_string(), common::demo_profile());
    let within = ["--train-each", f.as_str(), "--within-session", "1"];
    let with_base = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> = ["eval"]
            .iter()
            .chain(&within)
            .map(|s| s.to_string())
            .collect();
        v.extend(["--base".to_string(), base.clone()]);
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            with_base(&["--online-feedback", "0.5"]),
            &["--base", "--online-feedback"],
        ),
        (
            with_base(&["--recalibrate", "1"]),
            &["--within-session 1", "--base", "--recalibrate"],
        ),
        (
            with_base(&["--own-sessions"]),
            &["--within-session 1", "--base", "--own-sessions"],
        ),
        // What --within-session alone serves, and --base does not (the rest: tests/cli_general.rs).
        (with_base(&["--json"]), &["--base", "--json"]),
        (with_base(&["--general"]), &["--base", "--general"]),
        // Without a base, an adaptation is still refused: each session is trained anew.
        (
            ["eval"]
                .iter()
                .chain(&within)
                .chain(&["--sync", "1"])
                .map(|s| s.to_string())
                .collect(),
            &[
                "--within-session trains each session anew: it takes no adaptation",
                "--base",
            ],
        ),
        // A base needs users to adapt it to.
        (
            ["eval", "--within-session", "1", "--base", &base]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            &["--train-each"],
        ),
    ];
    for (args, named) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        common::refused_in_one_line(&args, named);
    }
}

#[test]
fn the_shared_index_places_every_take_of_the_16_participants() {
    let Some(data) = shared_data("the_shared_index_places_every_take_of_the_16_participants")
    else {
        return;
    };
    let folder = data.join("myo-readings");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 16);
    for file in &files {
        let user = read_epn(file).unwrap();
        let (path, index) = SessionIndex::find_for(file)
            .unwrap()
            .expect("the shared index");
        assert!(path.ends_with("myo-readings.recording-sessions.json"));
        assert!(index.has_user(&user.name), "{}", user.name);
        let labelled = user.samples.iter().filter(|s| s.gesture.is_some()).count();
        for k in 1..=4 {
            let plans = plan(&user, Some(&index), k).unwrap();
            assert!(plans.len() >= 3, "{}: {} sessions", user.name, plans.len());
            let total: usize = plans
                .iter()
                .map(|p| p.calibration.len() + p.scored.len())
                .sum();
            assert_eq!(total, labelled, "{}: every take in one session", user.name);
            for p in &plans {
                for g in Gesture::ALL {
                    let n = p
                        .calibration
                        .iter()
                        .filter(|s| s.gesture == Some(g))
                        .count();
                    // A session can lack a gesture altogether (69069's first has no `open`):
                    // then it has nothing of it to calibrate on or to score.
                    let recorded = p
                        .calibration
                        .iter()
                        .chain(&p.scored)
                        .any(|s| s.gesture == Some(g));
                    let want = if recorded { k } else { 0 };
                    assert_eq!(n, want, "{} session {}: {g:?}", user.name, p.session);
                }
                // A session never spans the file's splits (the test session is its own).
                let split = p.scored[0].split;
                assert!(p
                    .calibration
                    .iter()
                    .chain(&p.scored)
                    .all(|s| s.split == split));
            }
        }
    }
}
