//! The `myopilot` command line: parsing and dispatch only.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use myopilot::session::{
    export_epn, import_epn, read_epn, read_epn_bytes, read_session, EpnUser, SessionInfo,
};
use myopilot::signal::{ChannelSet, Featurizer, FeaturizerConfig, Frame, Observation, Padding};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The bundled real recording (myo-readings-dataset, MIT, © 2021 Aljaž Frančič): one sample of
/// each gesture per split of participant 12345, so the bare command works with nothing else.
const BUNDLED_EPN: &[u8] = include_bytes!("../tests/data/myo-readings/user-12345-excerpt.json");
const BUNDLED_NAME: &str = "tests/data/myo-readings/user-12345-excerpt.json (bundled)";

#[derive(Parser)]
#[command(
    name = "myopilot",
    version,
    about = "Fly a robot with your forearm: Myo EMG/IMU → DQN gesture recognition → platform setpoints",
    long_about = "Fly a robot with your forearm. With no command, myopilot runs the pipeline on the \
                  bundled real recording and shows what it sees."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the signal pipeline over the bundled real recording and show each sample's activity.
    Demo,
    /// Inspect session files.
    #[command(subcommand)]
    Session(SessionCommand),
    /// Import recordings from another format into session files.
    #[command(subcommand)]
    Import(ImportCommand),
    /// Export session files to another format.
    #[command(subcommand)]
    Export(ExportCommand),
    /// Print one observation (13 × 24 × channels) of a recording, to check the pipeline
    /// against other tools.
    Features(FeaturesArgs),
}

#[derive(Subcommand)]
enum SessionCommand {
    /// Duration, rates measured from timestamps, gaps and record counts of a session file.
    Info {
        /// The session file (.jsonl).
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum ImportCommand {
    /// EPN per-user JSON → one session file per sample (plus a labels sidecar from groundTruth).
    Epn {
        /// The EPN user file (e.g. user-12345.json).
        file: PathBuf,
        /// Folder to write the sessions into (created; existing sessions are never overwritten).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum ExportCommand {
    /// Session files (or folders of them) → one EPN per-user JSON file.
    Epn {
        /// Session files, or folders whose *.jsonl sessions are all exported.
        inputs: Vec<PathBuf>,
        /// The EPN JSON file to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// userInfo.name to write (default: the sessions' user).
        #[arg(long)]
        user: Option<String>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Channels {
    /// 8 EMG + 4 quaternion channels (the paper).
    EmgImu,
    /// 8 EMG channels only.
    Emg,
}

#[derive(Args)]
struct FeaturesArgs {
    /// An EPN user JSON file or a session file (.jsonl).
    file: PathBuf,
    /// For EPN files: the sample key (idx_N or sampleN), optionally SPLIT/KEY with SPLIT one of
    /// training, testing, sync; a plain key is looked up in that order.
    #[arg(long)]
    sample: Option<String>,
    /// Which window, 0-based: window K covers frames 40K .. 40K+299 (with the default stride).
    #[arg(long)]
    window: usize,
    /// Pad the end with zero frames to ceil(N/stride) windows, as EPN's DQN code does.
    #[arg(long)]
    pad: bool,
    /// Channels in the observation.
    #[arg(long, value_enum, default_value = "emg-imu")]
    channels: Channels,
    /// Window length in frames.
    #[arg(long, default_value_t = 300)]
    window_len: usize,
    /// Stride between windows in frames.
    #[arg(long, default_value_t = 40)]
    stride: usize,
    /// Print JSON (shape, layout, data nested frequency → time → channel) instead of text.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: what went wrong and where, with its causes.
            eprintln!("myopilot: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// A reader that went away (`myopilot ... | head`) is not an error worth a message.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match cli.command.unwrap_or(Command::Demo) {
        Command::Demo => demo(&mut out),
        Command::Session(SessionCommand::Info { file, json }) => {
            session_info(&mut out, &file, json)
        }
        Command::Import(ImportCommand::Epn { file, out: dir }) => {
            let written = import_epn(&file, &dir)?;
            writeln!(
                out,
                "imported {} sample(s) from {} into {}",
                written.len(),
                file.display(),
                dir.display()
            )?;
            Ok(())
        }
        Command::Export(ExportCommand::Epn {
            inputs,
            out: file,
            user,
        }) => {
            let files = expand_sessions(&inputs)?;
            let n = export_epn(&files, &file, user.as_deref())?;
            writeln!(out, "exported {n} session(s) to {}", file.display())?;
            Ok(())
        }
        Command::Features(args) => features(&mut out, &args),
    }
}

/// Files as given, folders expanded to their `*.jsonl` sessions (labels sidecars excluded).
fn expand_sessions(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
                    name.is_some_and(|n| n.ends_with(".jsonl") && !n.ends_with(".labels.jsonl"))
                })
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no session files (*.jsonl) in this folder", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        bail!("no session files given");
    }
    Ok(out)
}

fn session_info(out: &mut impl Write, file: &Path, json: bool) -> Result<()> {
    let session = read_session(file)?;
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
    writeln!(
        out,
        "imu       {} samples, {} measured (nominal {} Hz, {:?})",
        info.imu_samples,
        rate(info.imu_rate_hz),
        h.imu_rate_hz,
        h.imu
    )?;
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
fn looks_like_session(path: &Path) -> bool {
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

struct Recording {
    label: String,
    frames: Vec<Frame>,
}

fn load_recording(args: &FeaturesArgs) -> Result<Recording> {
    if looks_like_session(&args.file) {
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

fn features(out: &mut impl Write, args: &FeaturesArgs) -> Result<()> {
    let recording = load_recording(args)?;
    let config = FeaturizerConfig {
        window: args.window_len,
        stride: args.stride,
        channels: match args.channels {
            Channels::EmgImu => ChannelSet::EmgImu,
            Channels::Emg => ChannelSet::Emg,
        },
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
    if args.json {
        print_observation_json(out, &recording, args, &obs, total)?;
    } else {
        print_observation_text(out, &recording, args, &obs, total)?;
    }
    Ok(())
}

fn print_observation_json(
    out: &mut impl Write,
    rec: &Recording,
    args: &FeaturesArgs,
    obs: &Observation,
    total: usize,
) -> Result<()> {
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
    Ok(())
}

fn print_observation_text(
    out: &mut impl Write,
    rec: &Recording,
    args: &FeaturesArgs,
    obs: &Observation,
    total: usize,
) -> Result<()> {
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

/// The bare command: the pipeline over the bundled recording, one line per sample with each
/// channel's mean low-passed envelope as a bar, so a newcomer sees the data and the pipeline.
fn demo(out: &mut impl Write) -> Result<()> {
    let user: EpnUser = read_epn_bytes(Path::new(BUNDLED_NAME), BUNDLED_EPN)?;
    writeln!(out,
        "myopilot — bundled real recording: participant {} (myo-readings-dataset, MIT, © 2021 Aljaž Frančič)",
        user.name
    )?;
    writeln!(out,
        "pipeline: |x| → Butterworth 4th order 15 Hz → windows 300/40 → |STFT|² 24/12, 0..12 Hz → 13 × 24 × 12"
    )?;
    writeln!(
        out,
        "energy per EMG pod while the gesture is held (mean DC power of its windows):"
    )?;
    writeln!(out, "{:<28} {:>7}  pods 1 ........ 8", "sample", "windows")?;
    let bars = [' ', '▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let mut featurizer = Featurizer::new(FeaturizerConfig::default())?;
    for sample in &user.samples {
        let obs = featurizer.featurize_recording(&sample.frames(), Padding::None);
        // Windows whose last frame lies inside the gesture (all windows for noGesture).
        let active: Vec<&Observation> = obs
            .iter()
            .filter(|o| match &sample.ground_truth {
                Some(gt) => gt.get(o.end_frame(300) as usize).copied().unwrap_or(false),
                None => true,
            })
            .collect();
        let mut energy = [0.0f64; 8];
        for o in &active {
            for (c, e) in energy.iter_mut().enumerate() {
                *e += f64::from(o.at(0, 12, c)) / active.len() as f64;
            }
        }
        let line: String = energy
            .iter()
            .map(|&e| {
                // Log scale: 1e-3 (rest) .. 1e2 (strong contraction) over the 8 bar heights.
                let level = ((e.max(1e-12).log10() + 3.0) / 5.0 * 8.0).round();
                bars[level.clamp(0.0, 8.0) as usize]
            })
            .collect();
        writeln!(
            out,
            "{:<28} {:>7}  |{line}|",
            format!(
                "{}/{} {}",
                sample.split.short(),
                sample.id,
                sample.gesture.map(|g| g.name()).unwrap_or("?")
            ),
            obs.len()
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "next: `myopilot features FILE --sample ID --window K` prints an observation in full;"
    )?;
    writeln!(
        out,
        "      `myopilot import epn FILE --out DIR` turns EPN samples into session files."
    )?;
    Ok(())
}
