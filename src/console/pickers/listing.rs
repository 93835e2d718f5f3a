//! The pickers' entries, read from the machine: the profiles and sessions folders (sorted by
//! name) and the serial ports. Quick reads, done when a picker opens; the armband scan, which
//! takes seconds, runs as a job instead.

use super::PickItem;
use crate::console::files::{file_label, is_the_bundled_demo};
use std::path::{Path, PathBuf};

/// The entries of `dir` that `keep` accepts, sorted (an unreadable folder lists nothing).
fn sorted_entries(dir: &Path, keep: impl Fn(&Path) -> bool) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.flatten().map(|e| e.path()).filter(|p| keep(p)).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// The bundled demo profile, then every profile folder in `dir` (one with a `profile.toml`).
/// The repository's `profiles/demo` is the bundled one (its `profile.toml` is
/// `bundled_toml`): listed once.
pub fn profiles(dir: &Path, bundled_toml: &str) -> Vec<(String, PickItem)> {
    let mut items = vec![("demo (bundled)".to_string(), PickItem::BundledProfile)];
    for d in sorted_entries(dir, |p| {
        p.join("profile.toml").is_file()
            && !(file_label(p) == "demo"
                && std::fs::read_to_string(p.join("profile.toml")).is_ok_and(|t| t == bundled_toml))
    }) {
        items.push((file_label(&d), PickItem::ProfileDir(d)));
    }
    items
}

/// The source picker's entry for the practice armband.
pub const PRACTICE_ARMBAND: &str = "practice armband (synthetic, follows the cues)";

/// The bundled demo session, then every session file in `dir` (`*.jsonl`, not labels files,
/// not the repository's copy of the bundled demo), then the practice armband (so a source
/// picked before can always give way to it again).
pub fn sessions(dir: &Path) -> Vec<(String, PickItem)> {
    let mut items = vec![("demo-12345 (bundled)".to_string(), PickItem::BundledSession)];
    let is_session = |p: &Path| {
        p.extension().is_some_and(|e| e == "jsonl")
            && !p.to_string_lossy().ends_with(".labels.jsonl")
            && !is_the_bundled_demo(p)
    };
    for f in sorted_entries(dir, is_session) {
        items.push((file_label(&f), PickItem::SessionFile(f)));
    }
    items.push((PRACTICE_ARMBAND.to_string(), PickItem::PracticeArmband));
    items
}

/// The serial ports the system lists.
pub fn ports() -> Result<Vec<(String, PickItem)>, serialport::Error> {
    Ok(serialport::available_ports()?
        .into_iter()
        .map(|p| (p.port_name.clone(), PickItem::Port(p.port_name)))
        .collect())
}
