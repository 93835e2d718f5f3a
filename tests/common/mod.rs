//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::io::Write;
use std::path::PathBuf;

/// `../shared/data` beside the checkout (or `$MYOPILOT_SHARED_DATA`), when present.
///
/// When it is absent (a user's clone), says so on the terminal — written straight to stderr,
/// past the test harness's capture, so the skip is never silent — and returns `None`.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("MYOPILOT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED {test}: {} not found (it is beside the checkout in CI; set MYOPILOT_SHARED_DATA to run it)",
            dir.display()
        );
        None
    }
}

/// Forces the portable kernels in this test process, so trained models' digits (and the
/// figures and snapshots that show them) are the same on any x86-64 or aarch64 CPU.
pub fn portable_kernels() {
    myopilot::hgr::force_portable_kernels(true);
}

/// A test's scratch folder: unique (parallel tests and runs never collide) and removed with
/// everything in it when dropped. Reads as the folder's `Path`.
#[derive(Debug)]
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        self.0.path()
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        self.0.path()
    }
}

/// A fresh scratch folder for one test, named after `name` (for a reader of the temp folder).
pub fn tmpdir(name: &str) -> Scratch {
    let d = tempfile::Builder::new()
        .prefix(&format!("myopilot-it-{name}-"))
        .tempdir()
        .expect("temporary folder");
    Scratch(d)
}

/// A console and the scratch folder that holds its sessions and profiles (removed after the
/// console is dropped). Reads as the `App`.
pub struct ScratchConsole {
    /// The console.
    pub app: myopilot::console::App,
    /// Its folders; dropped after `app` (field order).
    pub scratch: Scratch,
}

impl std::ops::Deref for ScratchConsole {
    type Target = myopilot::console::App;
    fn deref(&self) -> &myopilot::console::App {
        &self.app
    }
}

impl std::ops::DerefMut for ScratchConsole {
    fn deref_mut(&mut self) -> &mut myopilot::console::App {
        &mut self.app
    }
}

/// The committed real excerpt (myo-readings, MIT).
pub const EXCERPT: &str = "tests/data/myo-readings/user-12345-excerpt.json";

/// Every weight, by variable name (a VarMap's own order is a hash map's).
pub fn all_weights(v: &candle_nn::VarMap) -> Vec<(String, Vec<f32>)> {
    let data = v.data().lock().unwrap();
    let mut out: Vec<(String, Vec<f32>)> = data
        .iter()
        .map(|(k, t)| {
            (
                k.clone(),
                t.as_tensor()
                    .flatten_all()
                    .unwrap()
                    .to_vec1::<f32>()
                    .unwrap(),
            )
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// A scripted console (deterministic, no colour) on `source` and `platform`, with its sessions
/// and profiles folders in a fresh scratch folder named after `name`.
pub fn console(
    source: myopilot::console::setup::SourceSpec,
    platform: myopilot::console::setup::PlatformSpec,
    name: &str,
) -> ScratchConsole {
    portable_kernels();
    let scratch = tmpdir(name);
    let mut options = myopilot::console::setup::ConsoleOptions::demo().scripted();
    options.source = source;
    options.platform = platform;
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    let app = myopilot::console::setup::build(&options).expect("console");
    ScratchConsole { app, scratch }
}

/// One key press, in keymap syntax (`a`, `space`, `ctrl-c`, …).
pub fn key(app: &mut myopilot::console::App, k: &str) {
    app.handle_key(myopilot::console::Key::parse(k).expect("key").to_event());
}

/// The status line's message now.
pub fn message(app: &myopilot::console::App) -> String {
    app.message
        .as_ref()
        .map(|m| m.1.clone())
        .unwrap_or_default()
}

/// The bundled demo recording's raw EMG frames, for the fake armband to play.
pub fn demo_emg() -> Vec<[i8; 8]> {
    let player = myopilot::console::setup::demo_player().expect("bundled demo");
    player
        .frames_between(0.0, player.duration_s)
        .iter()
        .map(|f| f.frame.raw_emg())
        .collect()
}

/// The helicopter's mapper in the console's flight loop (panics when the platform is not a
/// helicopter: the test expects one).
pub fn heli_mapper(app: &myopilot::console::App) -> &myopilot::control::HeliMapper {
    &app.flight
        .heli_commander()
        .expect("a helicopter")
        .mapping
        .mapper
}

/// A profile folder `dir` made of the bundled demo profile without its onset model: a profile
/// from before the decider, whose events the window recognizer fires alone.
#[allow(dead_code)]
pub fn old_profile(dir: &std::path::Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).expect("profile folder");
    std::fs::copy(
        "profiles/demo/model.safetensors",
        dir.join("model.safetensors"),
    )
    .expect("copy");
    let mut file = myopilot::profile::Profile::load(std::path::Path::new("profiles/demo"))
        .expect("the demo profile")
        .file;
    file.onset = None;
    std::fs::write(
        dir.join("profile.toml"),
        toml::to_string(&file).expect("TOML"),
    )
    .expect("profile.toml");
    dir.to_path_buf()
}

/// A profile folder `dir` made of the bundled demo profile with an onset model (`[onset]`)
/// fitted on the excerpt's trainingSamples: the console then fires the decider's events first.
#[allow(dead_code)]
pub fn onset_profile(dir: &std::path::Path) -> std::path::PathBuf {
    use myopilot::hgr::decider::{OnsetModel, OnsetSettings};
    std::fs::create_dir_all(dir).expect("profile folder");
    for f in ["profile.toml", "model.safetensors"] {
        std::fs::copy(std::path::Path::new("profiles/demo").join(f), dir.join(f)).expect("copy");
    }
    let user = myopilot::session::read_epn(std::path::Path::new(EXCERPT)).expect("excerpt");
    let training: Vec<_> = user.split(myopilot::session::Split::Training).collect();
    let model = OnsetModel::fit(&training, OnsetSettings::default()).expect("an onset model");
    let mut profile = myopilot::profile::Profile::load(dir).expect("copied profile");
    profile.file.onset = Some(model);
    std::fs::write(
        dir.join("profile.toml"),
        toml::to_string(&profile.file).expect("TOML"),
    )
    .expect("profile.toml");
    dir.to_path_buf()
}

/// Runs the program on `args` (from the checkout, portable kernels) and asserts that it refused
/// them before running anything: a failure exit, nothing on stdout, and one line on stderr that
/// names each of `named`.
pub fn refused_in_one_line(args: &[&str], named: &[&str]) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_myopilot"))
        .env(myopilot::hgr::PORTABLE_KERNELS_ENV, "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("binary runs");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(!out.status.success(), "{args:?} should fail\n{stdout}");
    assert!(stdout.is_empty(), "{args:?}: nothing runs\n{stdout}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{args:?}: one line\n{stderr}");
    for n in named {
        assert!(lines[0].contains(n), "{args:?}: names {n}: {stderr}");
    }
}

/// The bundled demo profile (the excerpt's participant; its model has a `[sync]` reference),
/// by its full path: the base the `eval --base` tests adapt or are refused with.
pub fn demo_profile() -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("profiles/demo")
        .display()
        .to_string()
}
