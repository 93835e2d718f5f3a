//! Building a console from command-line choices: the source, the profile, the platform, the
//! keymap. The bundled demo session and demo profile (compiled in, [`super::bundled`]) make the
//! bare `myopilot` work from anywhere with no files, no armband, no radio and no network.

use super::app::{App, ConsoleConfig};
pub use super::bundled::{
    demo_player, load_profile, SetupError, DEMO_EXCERPT, DEMO_LABELS, DEMO_MODEL,
    DEMO_PROFILE_TOML, DEMO_SESSION,
};
use super::keymap::Keymap;
use crate::hgr::Hyper;
use crate::platform::link::LinkConfig;
use crate::platform::{registry, PlatformKind, Registry};
use crate::runtime::source::{Player, SyntheticArmband};
use crate::session::{labels_path, read_labels, read_session};
use std::path::PathBuf;

/// Where frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// The bundled demo session, looping.
    Demo,
    /// A session file at a speed.
    Replay {
        /// The session file.
        path: PathBuf,
        /// Speed, 0.25..8.
        speed: f64,
    },
    /// The synthetic practice armband (responds to calibration cues).
    Synthetic {
        /// Seed.
        seed: u64,
    },
    /// The Myo armband over Bluetooth LE.
    Myo {
        /// MAC or name to pick.
        device: Option<String>,
    },
}

/// What gestures drive: a platform kind of the registry, and the radio's settings (a radio
/// platform needs them; any other keeps them for when the operator switches to one).
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformSpec {
    /// The kind to start on.
    pub kind: PlatformKind,
    /// The radio's settings (None: no port given).
    pub link: Option<LinkConfig>,
}

impl PlatformSpec {
    /// `kind`, with no radio.
    pub fn of(kind: PlatformKind) -> PlatformSpec {
        PlatformSpec { kind, link: None }
    }

    /// `kind` over the radio `link`.
    pub fn over(kind: PlatformKind, link: LinkConfig) -> PlatformSpec {
        PlatformSpec {
            kind,
            link: Some(link),
        }
    }
}

/// Everything the console is started with.
#[derive(Debug, Clone)]
pub struct ConsoleOptions {
    /// Source.
    pub source: SourceSpec,
    /// Profile name (a folder under `profiles_dir`) or a folder path; None: the bundled demo.
    pub profile: Option<String>,
    /// Platform.
    pub platform: PlatformSpec,
    /// The platform kinds there are: [`registry::SHIPPED`] (tests add their own).
    pub platforms: Registry,
    /// User keymap file.
    pub keymap: Option<PathBuf>,
    /// Record from the start to this file.
    pub record: Option<PathBuf>,
    /// Folder of profiles.
    pub profiles_dir: PathBuf,
    /// Folder for new recordings.
    pub sessions_dir: PathBuf,
    /// Colours (NO_COLOR unset).
    pub color: bool,
    /// Reproducible screens (scripts).
    pub deterministic: bool,
    /// Training settings for calibration.
    pub calibration_hyper: Hyper,
    /// The armband to pick (MAC or name) when the live source is switched on in the console.
    pub device: Option<String>,
    /// Vibrate the armband briefly on every applied gesture.
    pub vibrate_on_gesture: bool,
}

/// Threads a calibration's training splits each minibatch over: the machine's cores, at most
/// 4 (the minibatch of 32 in parts of 8 or more; measured on 2 cores: 1.6 times as fast as one
/// thread, docs/results.md). The user waits for it with nothing else to do; the console's loop
/// and the armband's reader use little of a core.
pub fn calibration_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(4))
}

impl ConsoleOptions {
    /// The bare `myopilot`: demo replay, demo profile, simulated helicopter.
    pub fn demo() -> ConsoleOptions {
        ConsoleOptions {
            source: SourceSpec::Demo,
            profile: None,
            platform: PlatformSpec::of(registry::SHIPPED.default_kind()),
            platforms: registry::SHIPPED,
            keymap: None,
            record: None,
            profiles_dir: "profiles".into(),
            sessions_dir: "sessions".into(),
            color: std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()),
            deterministic: false,
            calibration_hyper: Hyper {
                threads: calibration_threads(),
                ..Hyper::preset("supervised").unwrap_or_else(Hyper::paper)
            },
            device: None,
            vibrate_on_gesture: false,
        }
    }
}

impl ConsoleOptions {
    /// These options as scripts and tests run them: reproducible screens (no wall-clock
    /// figures, calibration trained in place), no colour, a tiny calibration model (F = 4,
    /// 8 epochs) so a scripted calibration trains in a few seconds and still flies the practice
    /// round (4 epochs did on one random stream and not on the next).
    pub fn scripted(mut self) -> ConsoleOptions {
        self.deterministic = true;
        self.color = false;
        self.calibration_hyper.filters = 4;
        self.calibration_hyper.epochs = 8;
        // One thread: the same bits on every machine, whatever its cores.
        self.calibration_hyper.threads = 1;
        self
    }
}

/// Build the console.
pub fn build(options: &ConsoleOptions) -> Result<App, SetupError> {
    // Refused before anything starts: a console that flew without the recording asked for.
    if let Some(path) = options.record.as_ref().filter(|p| p.exists()) {
        return Err(SetupError(format!(
            "--record {}: exists already; a recording never overwrites a file (choose another)",
            path.display()
        )));
    }
    let keymap = match &options.keymap {
        Some(path) => Keymap::load_with_user(path).map_err(|e| SetupError(e.to_string()))?,
        None => {
            let user = crate::dirs::config_dir().map(|d| d.join("keymap.toml"));
            match user.filter(|p| p.is_file()) {
                Some(p) => Keymap::load_with_user(&p).map_err(|e| SetupError(e.to_string()))?,
                None => Keymap::default_keymap(),
            }
        }
    };
    // A user keymap that left an action without a key says so at start.
    let lost = keymap.unbound_by(&Keymap::default_keymap());
    let keymap_note = (!lost.is_empty()).then(|| {
        let names: Vec<String> = lost.iter().map(|a| a.name()).collect();
        format!(
            "keymap: no key does {} now (the overlay bound their keys to something else)",
            names.join(", ")
        )
    });
    let mut note = None;
    let mut session_path = None;
    let (player, synthetic) = match &options.source {
        SourceSpec::Demo => (Some(demo_player()?), None),
        SourceSpec::Replay { path, speed } => {
            let session = read_session(path).map_err(|e| SetupError(e.to_string()))?;
            let lp = labels_path(path);
            let labels = if lp.is_file() {
                read_labels(&lp).map_err(|e| SetupError(e.to_string()))?
            } else {
                Vec::new()
            };
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| path.display().to_string());
            let p = Player::new(&name, &session, labels);
            if !(speed.is_finite() && (0.25..=8.0).contains(speed)) {
                return Err(SetupError(format!("--speed {speed}: 0.25 to 8")));
            }
            let p = p.with_speed(*speed);
            if !session.warnings.is_empty() {
                note = Some(format!(
                    "{}: {}",
                    path.display(),
                    session.warnings.join("; ")
                ));
            }
            session_path = Some(path.clone());
            (Some(p), None)
        }
        SourceSpec::Synthetic { seed } => (None, Some(SyntheticArmband::new(*seed))),
        SourceSpec::Myo { .. } => (None, None),
    };
    // The live armband, unless a script or test is running (they never touch Bluetooth).
    let live = match &options.source {
        SourceSpec::Myo { device } if !options.deterministic => Some(
            crate::myo::LiveArmband::start_ble(crate::myo::DriverConfig {
                device: device.clone(),
                ..Default::default()
            }),
        ),
        SourceSpec::Myo { .. } => {
            note =
                Some("armband: not available in scripted runs; replaying the bundled demo".into());
            None
        }
        _ => None,
    };
    let (player, synthetic) = match (&options.source, &live) {
        (SourceSpec::Myo { .. }, None) => (Some(demo_player()?), None),
        _ => (player, synthetic),
    };
    let profile = load_profile(&options.profile, &options.profiles_dir)?;
    let config = ConsoleConfig {
        keymap,
        sessions_dir: options.sessions_dir.clone(),
        record: options.record.clone(),
        session_path,
        link: options.platform.link.clone(),
        platform: options.platform.kind,
        platforms: options.platforms,
        profiles_dir: options.profiles_dir.clone(),
        calibration_hyper: options.calibration_hyper,
        deterministic: options.deterministic,
        color: options.color,
        startup_note: match (note, keymap_note) {
            (Some(n), Some(k)) => Some(format!("{n} — {k}")),
            (n, k) => n.or(k),
        },
        device: match &options.source {
            SourceSpec::Myo { device: Some(d) } => Some(d.clone()),
            _ => options.device.clone(),
        },
        vibrate_on_gesture: options.vibrate_on_gesture,
    };
    let mut app = App::new(config, player, synthetic, Some(profile));
    if let Some(live) = live {
        app.use_live(live);
    }
    Ok(app)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::Profile;
    use std::path::Path;

    #[test]
    fn the_bundled_demo_profile_carries_command_settings_and_a_bad_table_is_refused() {
        let p = Profile::from_parts(Path::new("profiles/demo"), DEMO_PROFILE_TOML, DEMO_MODEL)
            .expect("demo profile");
        assert_eq!(p.file.heli.map(|h| h.travel_step_deg), Some(30.0));
        assert_eq!(p.file.ur5.map(|u| u.speeds_mps), Some([0.01, 0.02]));
        let bad = DEMO_PROFILE_TOML.replace("travel_step_deg = 30.0", "travel_step_deg = 500.0");
        let err = Profile::from_parts(Path::new("profiles/demo"), &bad, DEMO_MODEL)
            .err()
            .expect("refused")
            .to_string();
        assert!(
            err.contains("profile.toml") && err.contains("[heli] travel_step_deg = 500"),
            "{err}"
        );
    }
}
