//! `train --general` and `eval --base` / `eval --general` as a user meets them, on users made
//! from the committed real excerpt by turning its pods by known shifts (one person wearing the
//! armband turned), with tiny models (`--filters 2`, one or two passes).

mod common;

use common::{tmpdir, EXCERPT};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn myopilot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn ok(args: &[&str]) -> (String, String) {
    let out = myopilot(args);
    let (o, e) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(out.status.success(), "{args:?}\nstdout:\n{o}\nstderr:\n{e}");
    (o, e)
}

fn fails(args: &[&str]) -> String {
    let out = myopilot(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The excerpt's user with every sample's pods turned by `shift` (channel c reads pod
/// c + shift), named `name`, written to `dir/NAME.json`.
fn turned_user(dir: &Path, name: &str, shift: usize) -> PathBuf {
    let mut v: Value =
        serde_json::from_slice(&std::fs::read(EXCERPT).expect("excerpt")).expect("JSON");
    v["userInfo"]["name"] = Value::from(name);
    for split in ["trainingSamples", "testingSamples"] {
        for (_, s) in v[split].as_object_mut().unwrap().iter_mut() {
            let emg = s["emg"].clone();
            for c in 0..8 {
                s["emg"][format!("ch{}", c + 1)] =
                    emg[format!("ch{}", (c + shift) % 8 + 1)].clone();
            }
        }
    }
    // A second take of every gesture in the testing session (the first one's copy), so a
    // recalibration from one take each leaves takes to score.
    let testing = v["testingSamples"].as_object().unwrap().clone();
    for (k, s) in testing {
        let n: usize = k.trim_start_matches("idx_").parse().unwrap();
        v["testingSamples"][format!("idx_{}", n + 100)] = s;
    }
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
    path
}

fn users(dir: &Path) -> PathBuf {
    let data = dir.join("users");
    std::fs::create_dir_all(&data).unwrap();
    for (name, shift) in [("a", 0), ("b", 3), ("c", 6)] {
        turned_user(&data, name, shift);
    }
    // Not an EPN file: left out of a folder by its name.
    std::fs::write(data.join("LICENSE"), "MIT").unwrap();
    data
}

const TINY: [&str; 6] = ["--filters", "2", "--epochs", "2", "--mix-users", "2"];

fn train_args<'a>(data: &'a str, profile: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["train", "--general", "--data", data, "--profile", profile];
    v.extend(TINY);
    v.extend(extra);
    v
}

fn weights(profile: &Path) -> Vec<(String, Vec<f32>)> {
    let t = candle_core::safetensors::load(
        profile.join("model.safetensors"),
        &candle_core::Device::Cpu,
    )
    .expect("weights");
    let mut v: Vec<(String, Vec<f32>)> = t
        .into_iter()
        .map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1().unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn a_general_model_is_trained_streamed_and_records_its_canonical_frame() {
    let dir = tmpdir("general-train");
    let data = users(&dir);
    let profile = dir.join("general");
    let (d, p) = (data.to_str().unwrap(), profile.to_str().unwrap());
    let (out, err) = ok(&train_args(d, p, &["--checkpoint-every", "1"]));
    assert!(
        out.contains("training a general model over 3 users (0 skipped)"),
        "{out}"
    );
    assert!(out.contains("2 users shuffled together"), "{out}");
    assert!(out.contains("saved"), "{out}");
    // On a pipe: one line per user with an ETA.
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("pass ")).collect();
    assert_eq!(lines.len(), 6, "3 users × 2 passes: {err}");
    assert!(
        lines[0].contains("user 1/3") && lines[0].contains("eta"),
        "{err}"
    );
    let toml = std::fs::read_to_string(profile.join("profile.toml")).unwrap();
    assert!(toml.contains("[general]"), "{toml}");
    assert!(toml.contains("[sync]"), "{toml}");
    assert!(toml.contains("channels = \"emg\""), "{toml}");
    // The turns found undo the known shifts (b turned by 3, c by 6, relative to a).
    let report: Value =
        serde_json::from_slice(&std::fs::read(profile.join("report.json")).unwrap()).unwrap();
    let rotations: Vec<&str> = report["rotations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    assert_eq!(rotations, ["+0 pods", "-3 pods", "+2 pods"], "{report}");
    assert!(!profile.join("checkpoint").exists(), "removed when done");
    // The profile loads as any profile does.
    let loaded = myopilot::profile::Profile::load(&profile).expect("loads");
    assert_eq!(loaded.file.general.as_ref().map(|g| g.users.len()), Some(3));

    // eval --base: each user's first waveOut turns the general model to them; the take is
    // left out of the responses.
    let r = dir.join("responses.json");
    let (out, _) = ok(&[
        "eval",
        "--base",
        p,
        "--train-each",
        d,
        "--sync",
        "1",
        "--responses",
        r.to_str().unwrap(),
    ]);
    assert!(out.contains("adaptation of a given base model"), "{out}");
    assert!(out.contains("a general model"), "{out}");
    let v: Value = serde_json::from_slice(&std::fs::read(&r).unwrap()).unwrap();
    for user in ["a", "b", "c"] {
        let keys: Vec<&String> = v[user]["testing"].as_object().unwrap().keys().collect();
        assert_eq!(keys.len(), 11, "{user}: {keys:?}");
        assert!(
            !keys.iter().any(|k| *k == "idx_13"),
            "the sync take is not scored"
        );
    }
    // recalibrate K = 1 from the base: every gesture's first take used, none scored.
    let (out, _) = ok(&["eval", "--base", p, "--train-each", d, "--recalibrate", "1"]);
    assert!(out.contains("recalibrate K = 1"), "{out}");
    let row = out
        .lines()
        .find(|l| l.starts_with("b "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        row.contains("-3 pods"),
        "b's rotation back to the frame: {row}"
    );
    let err = fails(&["eval", "--base", p, "--train-each", d]);
    assert!(
        err.contains("--sync 1, --recalibrate K or --within-session K"),
        "{err}"
    );
}

#[test]
fn eval_base_refuses_in_one_line_what_it_cannot_serve() {
    let dir = tmpdir("base-refuse");
    let (base, svg) = (common::demo_profile(), dir.join("p.svg"));
    let (b, svg) = (base.as_str(), svg.to_str().unwrap());
    let models = dir.join("models");
    let m = models.to_str().unwrap();
    let with = |extra: &[&'static str]| -> Vec<String> {
        [
            "eval",
            "--base",
            b,
            "--train-each",
            EXCERPT,
            "--recalibrate",
            "1",
        ]
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect()
    };
    let and = |mut v: Vec<String>, last: &str| {
        v.push(last.to_string());
        v
    };
    let cases: Vec<(Vec<String>, &[&str])> = vec![
        (
            with(&["--online-feedback", "0.5"]),
            &["--base", "--online-feedback"],
        ),
        (with(&["--json"]), &["--base", "--json"]),
        (and(with(&["--plot"]), svg), &["--base", "--plot"]),
        (and(with(&["--curves"]), svg), &["--base", "--curves"]),
        (and(with(&["--models"]), m), &["--base", "--models"]),
        (with(&["--general"]), &["--base", "--general"]),
        // A profile is scored as it is, or adapted to the users of --train-each: not both.
        (
            ["eval", "--base", b, "--profile", b, "--data", EXCERPT]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            &["--base", "--profile"],
        ),
        (
            ["eval", "--base", b, "--data", EXCERPT]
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
    // A fine-tune's settings need a given model to fine-tune, and values it can use.
    common::refused_in_one_line(
        &[
            "eval",
            "--train-each",
            EXCERPT,
            "--recalibrate",
            "1",
            "--fine-tune-epochs",
            "8",
        ],
        &["--fine-tune-epochs", "--base DIR or --general"],
    );
    for (bad, said) in [
        (
            ["--fine-tune-epochs", "0"],
            "--fine-tune-epochs must be at least 1",
        ),
        (
            ["--fine-tune-learning-rate", "0"],
            "--fine-tune-learning-rate a positive number",
        ),
    ] {
        let args = with(&bad);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        common::refused_in_one_line(&args, &[said]);
    }
    assert!(!Path::new(svg).exists() && !models.exists(), "nothing ran");
}

#[test]
fn a_stopped_run_resumed_ends_where_one_uninterrupted_run_does() {
    let dir = tmpdir("general-resume");
    let data = users(&dir);
    let whole = dir.join("whole");
    let parts = dir.join("parts");
    let d = data.to_str().unwrap();
    ok(&train_args(d, whole.to_str().unwrap(), &[]));
    let (out, _) = ok(&train_args(
        d,
        parts.to_str().unwrap(),
        &["--stop-after", "4"],
    ));
    assert!(out.contains("stopped after 4 user(s) at pass 2"), "{out}");
    assert!(parts.join("checkpoint/state.json").is_file());
    assert!(!parts.join("model.safetensors").exists());
    // A resume takes its settings from the checkpoint.
    let (out, _) = ok(&[
        "train",
        "--general",
        "--resume",
        "--data",
        d,
        "--profile",
        parts.to_str().unwrap(),
    ]);
    assert!(out.contains("resuming the general model"), "{out}");
    for ((name, a), (_, b)) in weights(&whole).iter().zip(weights(&parts)) {
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0f32, f32::max);
        assert!(worst < 1e-5, "{name} differs by {worst}");
    }
    let err = fails(&[
        "train",
        "--general",
        "--resume",
        "--data",
        d,
        "--profile",
        whole.to_str().unwrap(),
    ]);
    assert!(err.contains("no checkpoint to resume"), "{err}");
}

#[test]
fn bad_input_is_named_one_bad_user_is_skipped() {
    let dir = tmpdir("general-bad");
    let data = users(&dir);
    std::fs::write(data.join("broken.json"), "{\"userInfo\": ").unwrap();
    let profile = dir.join("g");
    let (out, err) = ok(&train_args(
        data.to_str().unwrap(),
        profile.to_str().unwrap(),
        &[],
    ));
    assert!(out.contains("over 3 users (1 skipped)"), "{out}");
    let line = err
        .lines()
        .find(|l| l.starts_with("skipping "))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(line.contains("broken.json"), "{line}");
    let toml = std::fs::read_to_string(profile.join("profile.toml")).unwrap();
    assert!(toml.contains("broken.json"), "the skip is recorded: {toml}");
    // Again into the same folder: refused, the profile kept.
    let err = fails(&train_args(
        data.to_str().unwrap(),
        profile.to_str().unwrap(),
        &[],
    ));
    assert!(err.contains("holds a profile already"), "{err}");
    assert_eq!(
        std::fs::read_to_string(profile.join("profile.toml")).unwrap(),
        toml
    );
    // A folder with no data: one line naming it.
    let fresh = dir.join("g2");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = fails(&train_args(
        empty.to_str().unwrap(),
        fresh.to_str().unwrap(),
        &[],
    ));
    assert!(
        err.contains("empty") && err.contains("no EPN files"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // Only bad users: refused, naming them.
    let bad = dir.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("x.json"), "[]").unwrap();
    let err = fails(&train_args(
        bad.to_str().unwrap(),
        fresh.to_str().unwrap(),
        &[],
    ));
    assert!(
        err.contains("no usable user") && err.contains("x.json"),
        "{err}"
    );
}

#[test]
fn folds_pretrain_on_the_others_and_score_the_held_out_as_new_people() {
    let dir = tmpdir("general-folds");
    let data = users(&dir);
    let r = dir.join("r.json");
    let (d, m) = (data.to_str().unwrap(), dir.join("models"));
    // Fold 2 of 3 with a tiny network, its model kept in --models.
    let fold2 = [
        "eval",
        "--general",
        "--folds",
        "3",
        "--only-folds",
        "2",
        "--train-each",
        d,
        "--filters",
        "2",
        "--epochs",
        "1",
        "--sync",
        "1",
        "--models",
        m.to_str().unwrap(),
    ];
    let mut first = fold2.to_vec();
    first.extend(["--recalibrate", "1", "--responses", r.to_str().unwrap()]);
    let (out, _) = ok(&first);
    assert!(out.contains("3 folds of 3 users (1 run)"), "{out}");
    // The within-session split beside the cross-session one, from the same fold model.
    assert!(out.contains("within-session split"), "{out}");
    assert_eq!(out.matches("recalibrate K = 1").count(), 4, "{out}");
    assert!(out.contains("fold 2/3: pretrained on 2 users in"), "{out}");
    assert!(out.contains("held out: b"), "{out}");
    assert!(out.contains("all 1 held-out users of 1 fold(s)"), "{out}");
    for title in ["rotation correction from the first 1", "recalibrate K = 1"] {
        assert!(out.contains(title), "{title}: {out}");
    }
    // One responses file per adaptation, the held-out user only.
    let v: Value =
        serde_json::from_slice(&std::fs::read(dir.join("r.sync-1.json")).unwrap()).unwrap();
    assert_eq!(v.as_object().unwrap().keys().collect::<Vec<_>>(), ["b"]);
    // The fold's model was kept: a second run reads it back instead of pretraining.
    assert!(dir
        .join("models/general-fold-2-of-3/profile.toml")
        .is_file());
    let mut again = fold2.to_vec();
    again.push("--own-sessions");
    let (out2, _) = ok(&again);
    assert!(out2.contains("pretrained on 2 users, read from"), "{out2}");
    // The general model fine-tuned on the user's own earlier sessions: cross-session only.
    assert_eq!(
        out2.matches("fine-tuned on the user's own trainingSamples")
            .count(),
        2,
        "{out2}"
    );
    // A user's own model has nothing given to fine-tune.
    let err = fails(&["eval", "--train-each", d, "--own-sessions"]);
    assert!(err.contains("given base model"), "{err}");
    // Other settings than the kept model's are refused, not silently mixed.
    let mut other = fold2.to_vec();
    other[11] = "2";
    let err = fails(&other);
    assert!(err.contains("other users or settings"), "{err}");
    // A fold that does not exist is named, before any pretraining.
    let err = fails(&[
        "eval",
        "--general",
        "--folds",
        "3",
        "--only-folds",
        "1,4",
        "--train-each",
        d,
    ]);
    assert!(
        err.contains("--only-folds 4") && err.contains("1 to 3"),
        "{err}"
    );
}
