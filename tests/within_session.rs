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
