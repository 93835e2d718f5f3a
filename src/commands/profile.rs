//! `profile …`: tools for a trained profile folder.

use crate::cli::ProfileCommand;
use anyhow::Result;
use myopilot::hgr;
use myopilot::session::{read_epn, Split};
use std::io::Write;
use std::path::Path;

/// `myopilot profile …`.
pub fn profile(out: &mut impl Write, command: &ProfileCommand) -> Result<()> {
    match command {
        ProfileCommand::Sync {
            profile,
            data,
            split,
        } => sync(out, profile, data, *split),
    }
}

/// `profile sync`: the sync gesture's reference pattern from an EPN file's waveOut takes of a
/// split, stored in the profile's profile.toml (atomically).
fn sync(out: &mut impl Write, dir: &Path, data: &Path, split: Split) -> Result<()> {
    use myopilot::gesture::Gesture;
    let p = myopilot::profile::Profile::load(dir)?;
    let user = read_epn(data)?;
    // synchronizationGesture takes are waveOut even where the file leaves the name out.
    let samples: Vec<myopilot::session::EpnSample> = user
        .split(split)
        .map(|s| match (split, s.gesture) {
            (Split::Sync, None) => myopilot::session::EpnSample {
                gesture: Some(Gesture::WaveOut),
                ..s.clone()
            },
            _ => s.clone(),
        })
        .collect();
    let reference =
        hgr::adapt::reference_from(&samples.iter().collect::<Vec<_>>(), Gesture::WaveOut)
            .map_err(|e| anyhow::anyhow!("{}: {e}", data.display()))?;
    let mut file = p.file.clone();
    file.sync = Some(reference.clone());
    let text = toml::to_string_pretty(&file)?;
    myopilot::session::write_atomically(&dir.join("profile.toml"), text.as_bytes())?;
    writeln!(
        out,
        "{}: sync reference from {} waveOut take(s) of {} stored",
        dir.join("profile.toml").display(),
        reference.takes,
        data.display()
    )?;
    Ok(())
}
