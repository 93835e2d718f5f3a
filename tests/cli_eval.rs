//! `myopilot train` and `myopilot eval` as a user meets them: the default preset is the best
//! measured (supervised), `--method dqn` alone is the DQN with its own preset, a run's header
//! says in words what runs, a pipe gets one progress line per user, and `--responses FILE`
//! works for every eval mode with exactly the scored samples, in the layout EPN's evaluator
//! reads. All on the committed real excerpt with tiny models (`--filters 2 --epochs 1`).

mod common;

use common::{tmpdir, EXCERPT};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};

/// Small and quick: seconds a run.
const TINY: [&str; 4] = ["--filters", "2", "--epochs", "1"];

fn myopilot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs and asserts success; returns (stdout, stderr).
fn ok(args: &[&str]) -> (String, String) {
    let out = myopilot(args);
    let (o, e) = (text(&out.stdout), text(&out.stderr));
    assert!(out.status.success(), "{args:?}\nstdout:\n{o}\nstderr:\n{e}");
    (o, e)
}

fn with_tiny<'a>(args: &[&'a str]) -> Vec<&'a str> {
    args.iter().copied().chain(TINY).collect()
}

/// The true gesture of each testing sample of an EPN file, by key.
fn truths(file: &Path) -> Vec<(String, String)> {
    let v: Value = serde_json::from_slice(&std::fs::read(file).unwrap()).unwrap();
    v["testingSamples"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, s)| (k.clone(), s["gestureName"].as_str().unwrap().to_string()))
        .collect()
}

/// Reads a responses file and checks its layout: `{"12345": {"testing": {"idx_N": {class,
/// vectorOfLabels, vectorOfTimePoints, vectorOfProcessingTimes}}}}` with one label, time point
/// and processing time per window, gesture names, increasing 1-based time points. Returns the
/// responses by sample key.
fn responses(file: &Path) -> serde_json::Map<String, Value> {
    assert!(file.is_file(), "{} not written", file.display());
    let v: Value = serde_json::from_slice(&std::fs::read(file).unwrap())
        .unwrap_or_else(|e| panic!("{}: not JSON: {e}", file.display()));
    let users = v.as_object().expect("an object of users");
    assert_eq!(
        users.keys().collect::<Vec<_>>(),
        ["12345"],
        "one user, by name"
    );
    let user = users["12345"].as_object().unwrap();
    assert_eq!(user.keys().collect::<Vec<_>>(), ["testing"]);
    let testing = user["testing"].as_object().unwrap().clone();
    let names = ["noGesture", "fist", "waveIn", "waveOut", "open", "pinch"];
    for (key, r) in &testing {
        let r = r.as_object().unwrap();
        let mut fields: Vec<&str> = r.keys().map(String::as_str).collect();
        fields.sort();
        assert_eq!(
            fields,
            [
                "class",
                "vectorOfLabels",
                "vectorOfProcessingTimes",
                "vectorOfTimePoints"
            ],
            "{key}"
        );
        assert!(names.contains(&r["class"].as_str().unwrap()), "{key}");
        let labels = r["vectorOfLabels"].as_array().unwrap();
        let points = r["vectorOfTimePoints"].as_array().unwrap();
        let times = r["vectorOfProcessingTimes"].as_array().unwrap();
        assert!(!labels.is_empty(), "{key}");
        assert_eq!(labels.len(), points.len(), "{key}");
        assert_eq!(labels.len(), times.len(), "{key}");
        assert!(labels.iter().all(|l| names.contains(&l.as_str().unwrap())));
        let p: Vec<u64> = points.iter().map(|p| p.as_u64().unwrap()).collect();
        assert!(
            p[0] >= 1 && p.windows(2).all(|w| w[0] < w[1]),
            "{key}: {p:?}"
        );
        assert!(times.iter().all(|t| t.as_f64().unwrap() >= 0.0), "{key}");
    }
    testing
}

/// The adapted classification % the table prints for user 12345, and its scored count.
fn adapted_row(stdout: &str, title: &str) -> (usize, f64) {
    let table = &stdout[stdout
        .find(title)
        .unwrap_or_else(|| panic!("no {title:?} in\n{stdout}"))..];
    let row = table
        .lines()
        .find(|l| l.starts_with("12345"))
        .unwrap_or_else(|| panic!("no row in\n{table}"));
    // user, scored, rotation…, frozen "c / r", adapted "c / r", adapt s, notes
    let cols: Vec<&str> = row.split_whitespace().collect();
    let scored = cols[1].parse().unwrap();
    let slashes: Vec<usize> = (0..cols.len()).filter(|&i| cols[i] == "/").collect();
    assert!(slashes.len() >= 2, "{row}");
    let adapted_cls = cols[slashes[1] - 1].parse().unwrap();
    (scored, adapted_cls)
}

/// The responses' classification %, judged against the file's gestureName.
fn classification(testing: &serde_json::Map<String, Value>, data: &Path) -> f64 {
    let truth: std::collections::BTreeMap<String, String> = truths(data).into_iter().collect();
    let right = testing
        .iter()
        .filter(|(k, r)| r["class"].as_str() == truth.get(*k).map(String::as_str))
        .count();
    100.0 * right as f64 / testing.len() as f64
}

fn keys(testing: &serde_json::Map<String, Value>) -> BTreeSet<String> {
    testing.keys().cloned().collect()
}

fn set(keys: &[&str]) -> BTreeSet<String> {
    keys.iter().map(|k| k.to_string()).collect()
}

#[test]
fn eval_defaults_to_the_supervised_preset_and_says_so_in_words() {
    let dir = tmpdir("eval-default");
    let file = dir.join("responses.json");
    let f = file.to_str().unwrap();
    let (out, err) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--responses",
        f,
    ]));
    assert!(
        out.contains("the supervised preset (the default; the DQN: --method dqn) with --epochs 1 --filters 2"),
        "{out}"
    );
    assert!(out.contains("supervised (cross-entropy"), "{out}");
    assert!(out.contains("time-pooled head"), "{out}");
    assert!(out.contains("F = 2 filters per branch, 1 epoch,"), "{out}");
    assert!(out.contains("seed 1"), "{out}");
    assert!(!out.contains("Hyper {"), "no Debug dump: {out}");
    // Under `cargo test` stdout and stderr are pipes: one progress line per user.
    let line = err
        .lines()
        .find(|l| l.starts_with("user 1/1 12345: "))
        .unwrap_or_else(|| panic!("no progress line in {err:?}"));
    assert!(line.contains(" % in ") && line.contains(" s"), "{line}");
    // Plain eval: every testing sample.
    let testing = responses(&file);
    assert_eq!(
        keys(&testing),
        set(&["idx_1", "idx_7", "idx_13", "idx_19", "idx_25", "idx_31"])
    );
    // --json: stdout is the JSON alone (the header and notes on stderr).
    std::fs::remove_file(&file).unwrap();
    let (out, err) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--json",
        "--responses",
        f,
    ]));
    let reports: Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(reports[0]["user"], "12345", "{out}");
    assert_eq!(reports[0]["method"], "supervised", "{out}");
    assert!(err.contains("the supervised preset (the default"), "{err}");
    let testing = responses(&file);
    assert_eq!(
        keys(&testing),
        set(&["idx_1", "idx_7", "idx_13", "idx_19", "idx_25", "idx_31"])
    );
}

#[test]
fn method_dqn_alone_is_the_dqn_with_the_fast_presets_settings() {
    let (out, _) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--method",
        "dqn",
    ]));
    assert!(
        out.contains("the fast preset (--method dqn) with --epochs 1 --filters 2"),
        "{out}"
    );
    assert!(
        out.contains("DQN (the paper's agent), dense head (Fig. 3)"),
        "{out}"
    );
    assert!(out.contains("one update every 16 windows"), "{out}");
    assert!(out.contains("rotation augmentation ±1 pod(s)"), "{out}");
    // And the paper's DQN is one flag away.
    let (out, _) = ok(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--preset",
        "paper",
        "--filters",
        "2",
        "--epochs",
        "1",
        "--batch",
        "8",
        "--train-every",
        "25",
    ]);
    assert!(
        out.contains("the paper preset with --epochs 1 --filters 2 --batch 8 --train-every 25"),
        "{out}"
    );
}

#[test]
fn train_defaults_to_supervised_and_keeps_an_existing_profiles_training_table() {
    let dir = tmpdir("train-default");
    let profile = dir.join("p");
    let p = profile.to_str().unwrap();
    let (out, err) = ok(&with_tiny(&["train", "--data", EXCERPT, "--profile", p]));
    assert!(out.contains("the supervised preset (the default"), "{out}");
    assert!(out.contains("(supervised, "), "{out}");
    assert!(
        err.lines().any(|l| l.starts_with("12345 epoch 1/1: ")),
        "one line per epoch on a pipe: {err:?}"
    );
    let toml = std::fs::read_to_string(profile.join("profile.toml")).unwrap();
    assert!(toml.contains("method = \"supervised\""), "{toml}");
    assert!(toml.contains("filters = 2"), "{toml}");
    // Again into the same folder: refused (a calibrated profile is never overwritten) …
    let refused = myopilot(&["train", "--data", EXCERPT, "--profile", p, "--seed", "2"]);
    let err = text(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        err.contains(
            "holds a profile already (user 12345, model v1); not overwritten: --new-version"
        ),
        "{err}"
    );
    let before = std::fs::read(profile.join("model.safetensors")).unwrap();
    // … unless asked: the old one is kept in history/ as v1, the new one is v2. With no
    // settings the profile's [training] is the starting point.
    let (out, _) = ok(&[
        "train",
        "--data",
        EXCERPT,
        "--profile",
        p,
        "--seed",
        "2",
        "--new-version",
    ]);
    assert!(out.contains("as model v2"), "{out}");
    assert_eq!(
        std::fs::read(profile.join("history/model-v1.safetensors")).unwrap(),
        before,
        "the old model is kept"
    );
    assert!(profile.join("history/profile-v1.toml").is_file());
    assert!(profile.join("history/report-v1.json").is_file());
    assert!(std::fs::read_to_string(profile.join("profile.toml"))
        .unwrap()
        .contains("model_version = 2"));
    assert!(
        out.contains("profile.toml's [training] with --seed 2"),
        "{out}"
    );
    assert!(out.contains("F = 2 filters per branch, 1 epoch,"), "{out}");
    let toml = std::fs::read_to_string(profile.join("profile.toml")).unwrap();
    assert!(
        toml.contains("filters = 2") && toml.contains("seed = 2"),
        "{toml}"
    );
    // --method naming the other method starts from that method's preset instead.
    let (out, _) = ok(&with_tiny(&[
        "train",
        "--data",
        EXCERPT,
        "--profile",
        p,
        "--method",
        "dqn",
        "--new-version",
    ]));
    assert!(
        out.contains("the fast preset (--method dqn, not profile.toml's [training]"),
        "{out}"
    );
    // Scoring the profile says what its model is.
    let (out, _) = ok(&["eval", "--profile", p, "--data", EXCERPT]);
    assert!(out.contains("its model: DQN (the paper's agent)"), "{out}");
}

#[test]
fn responses_of_sync_hold_every_sample_but_the_sync_take() {
    let dir = tmpdir("responses-sync");
    let file = dir.join("sync.json");
    let (out, err) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--sync",
        "1",
        "--responses",
        file.to_str().unwrap(),
    ]));
    let testing = responses(&file);
    // The excerpt's one waveOut testing take (idx_13) adapts; the other five are scored.
    assert_eq!(
        keys(&testing),
        set(&["idx_1", "idx_7", "idx_19", "idx_25", "idx_31"])
    );
    let (scored, cls) = adapted_row(&out, "rotation correction");
    assert_eq!(scored, testing.len(), "{out}");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join(EXCERPT);
    assert!(
        (classification(&testing, &data) - cls).abs() < 0.051,
        "the responses are the adapted model's: {out}"
    );
    assert!(out.contains("5 scored sample(s)) written to"), "{out}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("user 1/1 12345: base model trained in")),
        "{err:?}"
    );
}

/// The excerpt with its six training samples added to its testing samples as idx_37..idx_42,
/// so that recalibration from one take of each gesture (idx_1..idx_31) leaves six to score.
fn excerpt_with_more_testing(dir: &Path) -> std::path::PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(EXCERPT);
    let mut v: Value = serde_json::from_slice(&std::fs::read(src).unwrap()).unwrap();
    let training = v["trainingSamples"].as_object().unwrap().clone();
    let testing = v["testingSamples"].as_object_mut().unwrap();
    for (i, (_, s)) in training.into_iter().enumerate() {
        testing.insert(format!("idx_{}", 37 + i), s);
    }
    let path = dir.join("user-12345-more.json");
    std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
    path
}

#[test]
fn responses_of_recalibration_leave_out_the_takes_it_learned_from() {
    let dir = tmpdir("responses-recalibrate");
    let data = excerpt_with_more_testing(&dir);
    let file = dir.join("r.json");
    let (out, _) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        data.to_str().unwrap(),
        "--recalibrate",
        "0,1",
        "--responses",
        file.to_str().unwrap(),
    ]));
    // Two adaptations: one file each beside FILE.
    assert!(
        !file.exists(),
        "FILE itself is not written with two adaptations"
    );
    let frozen = responses(&dir.join("r.recalibrate-0.json"));
    let all: BTreeSet<String> = truths(&data).into_iter().map(|(k, _)| k).collect();
    assert_eq!(all.len(), 12);
    assert_eq!(keys(&frozen), all, "K = 0 scores every sample");
    let (scored, cls) = adapted_row(&out, "recalibrate K = 0");
    assert_eq!(scored, 12);
    assert!(
        (classification(&frozen, &data) - cls).abs() < 0.051,
        "{out}"
    );
    let recal = responses(&dir.join("r.recalibrate-1.json"));
    assert_eq!(
        keys(&recal),
        set(&["idx_37", "idx_38", "idx_39", "idx_40", "idx_41", "idx_42"]),
        "the first take of each gesture (idx_1..idx_31) recalibrates and is not scored"
    );
    let (scored, cls) = adapted_row(&out, "recalibrate K = 1");
    assert_eq!(scored, 6);
    assert!((classification(&recal, &data) - cls).abs() < 0.051, "{out}");
}

#[test]
fn responses_of_online_feedback_hold_each_sample_as_scored_before_its_feedback() {
    let dir = tmpdir("responses-online");
    let file = dir.join("online.json");
    let (out, _) = ok(&with_tiny(&[
        "eval",
        "--train-each",
        EXCERPT,
        "--online-feedback",
        "0.5",
        "--responses",
        file.to_str().unwrap(),
    ]));
    let testing = responses(&file);
    assert_eq!(
        keys(&testing),
        set(&["idx_1", "idx_7", "idx_13", "idx_19", "idx_25", "idx_31"])
    );
    let (scored, cls) = adapted_row(&out, "online feedback on 50 %");
    assert_eq!(scored, 6);
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join(EXCERPT);
    assert!(
        (classification(&testing, &data) - cls).abs() < 0.051,
        "{out}"
    );
}
