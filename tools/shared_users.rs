//! The participants a diagnostic in `tools/` reads: every `*.json` EPN user file of a folder
//! (default `../shared/data/myo-readings`), sorted by name. Shared by the Rust examples there
//! (`mod shared_users;`).

use anyhow::{Context, Result};
use myopilot::session::{read_epn, EpnUser};
use std::path::{Path, PathBuf};

/// The folder the diagnostics read when none is given.
pub const DEFAULT_DIR: &str = "../shared/data/myo-readings";

/// Reads every `*.json` file of `dir` as an EPN user, in file-name order; an unreadable folder,
/// a folder without such files, or a bad file is an error naming it.
pub fn read_users(dir: &Path) -> Result<Vec<EpnUser>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the data folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{}: no .json data files", dir.display());
    files
        .iter()
        .map(|p| read_epn(p).with_context(|| p.display().to_string()))
        .collect()
}
