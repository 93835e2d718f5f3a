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
        ProfileCommand::Onset {
            profile,
            data,
            split,
        } => onset(out, profile, data.as_deref(), *split),
    }
}

/// `profile onset`: the onset decider fitted on the takes (an EPN file's split, or the
/// profile's `calibration/` takes), turned by the profile's `[rotation]` as the console's
/// pipeline turns the frames it sees, stored in its profile.toml (atomically).
fn onset(out: &mut impl Write, dir: &Path, data: Option<&Path>, split: Split) -> Result<()> {
    use myopilot::hgr::decider::{OnsetModel, OnsetSettings};
    let p = myopilot::profile::Profile::load(dir)?;
    let (takes, from) = match data {
        Some(d) => (
            read_epn(d)?.split(split).cloned().collect::<Vec<_>>(),
            format!("{} ({})", d.display(), split.short()),
        ),
        None => {
            let folder = dir.join("calibration");
            let none = || {
                anyhow::anyhow!(
                    "{}: no calibration takes to fit the onset decider on; give an EPN file of the user with --data",
                    folder.display()
                )
            };
            if !folder.is_dir() {
                return Err(none());
            }
            let takes = myopilot::console::adapt::calibration_samples(dir, None)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            if takes.is_empty() {
                return Err(none());
            }
            (takes, folder.display().to_string())
        }
    };
    let turned: Vec<_> = match p.file.rotation {
        Some(r) => takes.iter().map(|s| r.apply_sample(s)).collect(),
        None => takes,
    };
    let model = OnsetModel::fit(&turned.iter().collect::<Vec<_>>(), OnsetSettings::default())
        .map_err(|e| anyhow::anyhow!("{from}: no onset decider fitted: {e}"))?;
    model
        .validate()
        .map_err(|e| anyhow::anyhow!("{from}: the fitted decider is unusable: {e}"))?;
    let mut file = p.file.clone();
    file.onset = Some(model.clone());
    store_table(dir, "onset", &model, &file)?;
    writeln!(
        out,
        "{}: onset decider fitted on {} take(s) of {from} stored; the console fires this profile's events at the onset",
        dir.join("profile.toml").display(),
        turned.len(),
    )?;
    Ok(())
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
    store_table(dir, "sync", &reference, &file)?;
    writeln!(
        out,
        "{}: sync reference from {} waveOut take(s) of {} stored",
        dir.join("profile.toml").display(),
        reference.takes,
        data.display()
    )?;
    Ok(())
}

/// Replaces the `[name]` table of `dir`'s profile.toml by `value` (the rest of the file as the
/// user wrote it, comments included: [`myopilot::profile::with_table`]), atomically; `file` is
/// what the profile must read as afterwards.
fn store_table<T: serde::Serialize>(
    dir: &Path,
    name: &str,
    value: &T,
    file: &myopilot::profile::ProfileFile,
) -> Result<()> {
    let path = dir.join("profile.toml");
    let text =
        std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let out = myopilot::profile::with_table(&path, &text, name, value, file)?;
    myopilot::session::write_atomically(&path, out.as_bytes())?;
    Ok(())
}
