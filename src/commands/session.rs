//! `session info`, `import epn`, `export epn`: session files and the EPN format.

use super::shared::expand_inputs;
use crate::cli::{ExportCommand, ImportCommand, SessionCommand};
use anyhow::{bail, Context, Result};
use myopilot::session::{export_epn, import_epn, read_epn, read_session, ImuKind, SessionInfo};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `myopilot session …`.
pub fn session(out: &mut impl Write, command: &SessionCommand) -> Result<()> {
    match command {
        SessionCommand::Info { file, json } => info(out, file, *json),
    }
}

/// `myopilot import …`: EPN samples into session files (`--out`) or one joined session
/// (`--join`).
pub fn import(out: &mut impl Write, command: &ImportCommand) -> Result<()> {
    match command {
        ImportCommand::Epn {
            file,
            join: Some(joined),
            split,
            per_gesture,
            note,
            ..
        } => {
            let n = myopilot::session::join_epn(
                file,
                *split,
                *per_gesture as usize,
                joined,
                note.as_deref(),
            )?;
            writeln!(
                out,
                "joined {n} sample(s) of {} into {}",
                file.display(),
                joined.display()
            )?;
            Ok(())
        }
        ImportCommand::Epn { file, out: dir, .. } => {
            let dir = dir
                .as_ref()
                .context("--out FOLDER or --join FILE is needed")?;
            let written = import_epn(file, dir)?;
            writeln!(
                out,
                "imported {} sample(s) from {} into {}",
                written.len(),
                file.display(),
                dir.display()
            )?;
            Ok(())
        }
    }
}

/// `myopilot export …`: session files into one EPN user file. The inputs are checked first
/// (a missing one is its own error), then an existing FILE is refused unless `--force`; the
/// library writes it through a temporary file and a rename.
pub fn export(out: &mut impl Write, command: &ExportCommand) -> Result<()> {
    match command {
        ExportCommand::Epn {
            inputs,
            out: file,
            user,
            force,
        } => {
            let files = expand_sessions(inputs)?;
            for f in &files {
                std::fs::File::open(f).with_context(|| format!("{}", f.display()))?;
            }
            if file.is_dir() {
                bail!(
                    "{}: is a folder; --out names the EPN file to write (e.g. {}/user.json)",
                    file.display(),
                    file.display()
                );
            }
            if !force && std::fs::symlink_metadata(file).is_ok() {
                bail!(
                    "{}: exists already; export epn never overwrites a file (--force replaces it)",
                    file.display()
                );
            }
            let n = export_epn(&files, file, user.as_deref())?;
            writeln!(
                out,
                "exported {n} sample(s) from {} session(s) to {}",
                files.len(),
                file.display()
            )?;
            Ok(())
        }
    }
}

/// Session files, folders expanded to their `*.jsonl` sessions (labels sidecars excluded).
pub fn expand_sessions(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    expand_inputs(
        inputs,
        |n| n.ends_with(".jsonl") && !n.ends_with(".labels.jsonl"),
        "session files (*.jsonl)",
    )
}

/// `session info`: duration, measured rates, gaps and record counts, as text or JSON.
fn info(out: &mut impl Write, file: &Path, json: bool) -> Result<()> {
    let session = match read_session(file) {
        Ok(s) => s,
        // An EPN user file is JSON too, and a common mix-up: say what it is and what reads it.
        Err(_) if !looks_like_session(file) && read_epn(file).is_ok() => bail!(
            "{}: an EPN user file (JSON), not a session file (.jsonl): `myopilot features FILE --sample ID` reads its samples, `myopilot import epn FILE --out DIR` makes session files of them",
            file.display()
        ),
        Err(e) => return Err(e.into()),
    };
    let info = SessionInfo::of(&session);
    if json {
        writeln!(out, "{}", serde_json::to_string_pretty(&info)?)?;
        return Ok(());
    }
    let h = &session.header;
    writeln!(out, "session   {}", file.display())?;
    writeln!(
        out,
        "device    {}{}{}",
        h.device.name,
        h.device
            .mac
            .as_deref()
            .map(|m| format!(" {m}"))
            .unwrap_or_default(),
        h.device
            .firmware
            .as_deref()
            .map(|f| format!(", firmware {f}"))
            .unwrap_or_default()
    )?;
    writeln!(out, "user      {}", h.user.as_deref().unwrap_or("-"))?;
    writeln!(out, "started   {}", h.start_time)?;
    writeln!(out, "duration  {:.3} s", info.duration_s)?;
    let rate = |r: Option<f64>| r.map(|v| format!("{v:.1}/s")).unwrap_or_else(|| "-".into());
    writeln!(
        out,
        "emg       {} frames, {} measured (nominal {} Hz)",
        info.emg_frames,
        rate(info.emg_rate_hz),
        h.emg_rate_hz
    )?;
    let kind = match h.imu {
        ImuKind::Real => "measured by the armband",
        ImuKind::None => "not recorded",
        ImuKind::Synthetic => "synthetic: made up, not measured",
    };
    if h.imu == ImuKind::None && info.imu_samples == 0 {
        writeln!(
            out,
            "imu       none ({kind}; the quaternion channels are zero)"
        )?;
    } else {
        writeln!(
            out,
            "imu       {} samples, {} measured (nominal {} Hz, {kind})",
            info.imu_samples,
            rate(info.imu_rate_hz),
            h.imu_rate_hz,
        )?;
    }
    let counts: Vec<String> = info
        .counts
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    writeln!(out, "records   {}", counts.join(", "))?;
    if info.gaps.is_empty() {
        writeln!(out, "gaps      none")?;
    } else {
        let longest = info.gaps.iter().map(|g| g.length_s).fold(0.0, f64::max);
        writeln!(
            out,
            "gaps      {} (longest {:.3} s, first after {:.3} s)",
            info.gaps.len(),
            longest,
            info.gaps[0].after_s
        )?;
    }
    for w in &info.warnings {
        writeln!(out, "warning   {w}")?;
    }
    Ok(())
}

/// Whether a file is a session (its first line is a session header) rather than EPN JSON.
pub fn looks_like_session(path: &Path) -> bool {
    use std::io::{BufRead, Read};
    let Ok(f) = std::fs::File::open(path) else {
        return false;
    };
    let mut first = Vec::new();
    let mut r = std::io::BufReader::new(f).take(1 << 16);
    if r.read_until(b'\n', &mut first).is_err() {
        return false;
    }
    let text = String::from_utf8_lossy(&first);
    text.trim_start().starts_with('{') && text.contains("\"myopilot-session\"")
}
