//! What the console brings with it: the bundled demo session, its labels, the real excerpt the
//! demo profile was calibrated on, the demo profile and the general model, compiled into the binary; and how a
//! profile or the demo player is made from them. Below the App (which loads profiles and falls
//! back to the demo on its workers) and above nothing of the console's, so the App and
//! [`super::setup`] (which builds an App) never import each other.

use crate::profile::Profile;
use crate::runtime::source::Player;
use crate::session::{read_session_bytes, Label};
use std::path::{Path, PathBuf};

/// The bundled demo session (real held-out recordings, see sessions/README.md).
pub const DEMO_SESSION: &[u8] = include_bytes!("../../sessions/demo-12345.jsonl");
/// Its labels.
pub const DEMO_LABELS: &str = include_str!("../../sessions/demo-12345.labels.jsonl");
/// The bundled real recording: one training and one testing sample of each gesture of
/// participant 12345 (myo-readings-dataset, MIT, © 2021 Aljaž Frančič), in the EPN layout. The
/// `demo` command runs the pipeline over it, and it is the demo profile's calibration data
/// (its user's other sessions) for feedback learning and recalibration.
pub const DEMO_EXCERPT: &[u8] =
    include_bytes!("../../tests/data/myo-readings/user-12345-excerpt.json");
/// The bundled demo profile's settings.
pub const DEMO_PROFILE_TOML: &str = include_str!("../../profiles/demo/profile.toml");
/// The bundled demo profile's weights.
pub const DEMO_MODEL: &[u8] = include_bytes!("../../profiles/demo/model.safetensors");

/// The bundled general model's settings (`profiles/general`: trained with `train --general`
/// on the 16 participants of the myo-readings-dataset, MIT; see profiles/general/README.md).
pub const GENERAL_PROFILE_TOML: &str = include_str!("../../profiles/general/profile.toml");
/// The bundled general model's weights.
pub const GENERAL_MODEL: &[u8] = include_bytes!("../../profiles/general/model.safetensors");

/// The bundled general model, what the quick and none calibrations start a new user from.
pub fn general_profile() -> Result<Profile, SetupError> {
    Profile::from_parts(
        Path::new("profiles/general"),
        GENERAL_PROFILE_TOML,
        GENERAL_MODEL,
    )
    .map_err(|e| SetupError(e.to_string()))
}

/// A console that cannot start: one line saying what and where.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SetupError(pub String);

/// The bundled demo session as a player.
pub fn demo_player() -> Result<Player, SetupError> {
    let name = Path::new("sessions/demo-12345.jsonl (bundled)");
    let session = read_session_bytes(name, DEMO_SESSION).map_err(|e| SetupError(e.to_string()))?;
    let labels: Vec<Label> = DEMO_LABELS
        .lines()
        .filter(|l| !l.trim().is_empty())
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    Ok(Player::new("demo-12345 (bundled)", &session, labels))
}

/// A profile by name or folder under `dir` (None: the bundled demo), with its display name.
pub fn load_profile(spec: &Option<String>, dir: &Path) -> Result<(String, Profile), SetupError> {
    let bundled = || {
        Profile::from_parts(Path::new("profiles/demo"), DEMO_PROFILE_TOML, DEMO_MODEL)
            .map(|p| ("demo".to_string(), p))
            .map_err(|e| SetupError(e.to_string()))
    };
    match spec {
        None => bundled(),
        Some(s) => {
            let as_path = PathBuf::from(s);
            let folder = if as_path.join("profile.toml").is_file() {
                as_path
            } else {
                dir.join(s)
            };
            if !folder.join("profile.toml").is_file() {
                if s == "demo" {
                    return bundled();
                }
                return Err(SetupError(format!(
                    "--profile {s}: no profile.toml in {} (calibrate one, or train with `myopilot train`)",
                    folder.display()
                )));
            }
            let name = folder
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| s.clone());
            Profile::load(&folder)
                .map(|p| (name, p))
                .map_err(|e| SetupError(e.to_string()))
        }
    }
}
