//! `features`: one observation (frequency × time × channel) of a recording, in full, to check
//! the pipeline against other tools.

use super::session::looks_like_session;
use crate::cli::FeaturesArgs;
use anyhow::{bail, Context, Result};
use myopilot::session::{read_epn, read_session};
use myopilot::signal::{Featurizer, FeaturizerConfig, Frame, Observation, Padding};
use std::io::Write;

/// A recording to featurize: its frames and a line saying what it is.
struct Recording {
    label: String,
    frames: Vec<Frame>,
}

/// The recording `features` names: a session file, or one sample of an EPN file.
fn load_recording(args: &FeaturesArgs) -> Result<Recording> {
    if looks_like_session(&args.file) {
        if let Some(spec) = &args.sample {
            bail!(
                "{}: a session file is one recording; --sample {spec} picks a sample of an EPN file (leave it out here)",
                args.file.display()
            );
        }
        let session = read_session(&args.file)?;
        let frames: Vec<Frame> = session.frames().into_iter().map(|f| f.frame).collect();
        return Ok(Recording {
            label: format!("session {}", args.file.display()),
            frames,
        });
    }
    let user = read_epn(&args.file)?;
    let Some(spec) = &args.sample else {
        bail!(
            "{}: an EPN file holds many samples: say which with --sample (e.g. --sample {})",
            args.file.display(),
            user.samples[0].id
        );
    };
    let sample = user.find(spec).with_context(|| {
        format!(
            "{}: no sample {spec:?} (keys look like {}; prefix training/, testing/ or sync/ to pick a split)",
            args.file.display(),
            user.samples[0].id
        )
    })?;
    Ok(Recording {
        label: format!(
            "user {} {}/{} ({}{})",
            user.name,
            sample.split.key(),
            sample.id,
            sample.gesture.map(|g| g.name()).unwrap_or("gesture hidden"),
            if sample.has_imu() {
                ""
            } else {
                ", no IMU: quaternion channels zero"
            }
        ),
        frames: sample.frames(),
    })
}

/// `features`: one observation of a recording, as text or JSON.
pub fn features(out: &mut impl Write, args: &FeaturesArgs) -> Result<()> {
    let recording = load_recording(args)?;
    let config = FeaturizerConfig {
        window: args.window_len,
        stride: args.stride,
        channels: args.channels,
        ..FeaturizerConfig::default()
    };
    let mut featurizer = Featurizer::new(config)
        .with_context(|| format!("--window-len {} --stride {}", args.window_len, args.stride))?;
    let padding = if args.pad {
        Padding::Zero
    } else {
        Padding::None
    };
    let total = config.windows_in(recording.frames.len(), padding);
    if args.window >= total {
        bail!(
            "{}: window {} does not exist: {} frames give {total} window(s) (0..{}){}",
            args.file.display(),
            args.window,
            recording.frames.len(),
            total.saturating_sub(1),
            if args.pad {
                ""
            } else {
                "; --pad adds EPN's zero-padded end windows"
            }
        );
    }
    let obs = featurizer
        .featurize_recording(&recording.frames, padding)
        .into_iter()
        .nth(args.window)
        .context("window vanished")?;
    print_observation(out, &recording, args, &obs, total)?;
    Ok(())
}

/// One observation as JSON (`--json`: the array and its axes) or as text tables per channel.
fn print_observation(
    out: &mut impl Write,
    rec: &Recording,
    args: &FeaturesArgs,
    obs: &Observation,
    total: usize,
) -> Result<()> {
    if args.json {
        let data: Vec<Vec<Vec<f32>>> = (0..obs.bins)
            .map(|f| {
                (0..obs.frames)
                    .map(|t| (0..obs.channels).map(|c| obs.at(f, t, c)).collect())
                    .collect()
            })
            .collect();
        let value = serde_json::json!({
            "recording": rec.label,
            "window": args.window,
            "windows": total,
            "start_frame": obs.start_frame,
            "end_frame": obs.end_frame(args.window_len),
            "shape": [obs.bins, obs.frames, obs.channels],
            "axes": ["frequency_hz (0..12)", "time_frame (24-point Hamming, hop 12)", "channel (emg1..8, qw, qx, qy, qz)"],
            "units": "|STFT|^2 of the rectified, 15 Hz low-passed signal (raw/128 units)",
            "data": data,
        });
        writeln!(out, "{}", serde_json::to_string(&value)?)?;
        return Ok(());
    }
    let names = [
        "emg1", "emg2", "emg3", "emg4", "emg5", "emg6", "emg7", "emg8", "qw", "qx", "qy", "qz",
    ];
    writeln!(out, "# {}", rec.label)?;
    writeln!(
        out,
        "# window {} of {total}: frames {}..={} ({:.3}–{:.3} s); observation {} × {} × {} (frequency × time × channel), |STFT|²",
        args.window,
        obs.start_frame,
        obs.end_frame(args.window_len),
        obs.start_frame as f64 / 200.0,
        obs.end_frame(args.window_len) as f64 / 200.0,
        obs.bins,
        obs.frames,
        obs.channels
    )?;
    for (c, name) in names.iter().enumerate().take(obs.channels) {
        writeln!(
            out,
            "## channel {} ({name}): rows 0..12 Hz, columns time frames 0..23",
            c + 1
        )?;
        for f in 0..obs.bins {
            let row: Vec<String> = (0..obs.frames)
                .map(|t| format!("{:.6e}", obs.at(f, t, c)))
                .collect();
            writeln!(out, "{f:>2} Hz {}", row.join(" "))?;
        }
    }
    Ok(())
}
