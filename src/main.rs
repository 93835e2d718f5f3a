//! The `myopilot` command line: parsing and dispatch only.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use myopilot::hgr::{self, Hyper, Method, TimePoint};
use myopilot::session::{
    export_epn, import_epn, read_epn, read_epn_bytes, read_session, EpnUser, ImuKind, SessionInfo,
};
use myopilot::signal::{ChannelSet, Featurizer, FeaturizerConfig, Frame, Observation, Padding};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod commands;
use commands::platform::{HeliSimArgs, LinkCommand, SimCommand, Ur5Command};

/// The bundled real recording (myo-readings-dataset, MIT, © 2021 Aljaž Frančič), compiled into
/// the library once: the bare command works with nothing else.
const BUNDLED_EPN: &[u8] = myopilot::console::setup::DEMO_EXCERPT;
const BUNDLED_NAME: &str = "tests/data/myo-readings/user-12345-excerpt.json (bundled)";

#[derive(Parser)]
#[command(
    name = "myopilot",
    version,
    about = "Fly a robot with your forearm: Myo EMG/IMU → DQN gesture recognition → platform setpoints",
    long_about = "Fly a robot with your forearm. With no command, myopilot opens the console: it \
                  replays the bundled real recording through the demo profile into the simulated \
                  helicopter (no armband, radio or network needed). Space is the stop, q quits, ? helps."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    console: commands::console::ConsoleArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Run the signal pipeline over the bundled real recording and show each sample's activity.
    Demo,
    /// Run a console script headless (simulated time) and check or store its screens.
    Script(commands::console::ScriptArgs),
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
    /// Train a user's gesture model (supervised by default, the paper's DQN with --method dqn)
    /// into a profile. The
    /// network: 6 inception blocks + 2 residual additions + a linear head; with F = 8 filters per
    /// branch it has 78,758 parameters on 12 channels (78,630 on 8) with Fig. 3's dense head,
    /// 21,350 (21,222) with the time-pooled head of the supervised preset.
    Train(TrainArgs),
    /// Score a profile on a user's testing samples, or run the paper's user-specific protocol
    /// over many users (--train-each).
    Eval(Box<EvalArgs>),
    /// Run a platform simulation from a script.
    #[command(subcommand)]
    Sim(SimCommand),
    /// Play the helicopter's side of the radio link on a serial port (its dynamics and
    /// embedded controller behind the MP1 protocol), so the console can fly it for real.
    HeliSim(HeliSimArgs),
    /// XBee radio tools: the bytes of a frame; decoded traffic on a port.
    #[command(subcommand)]
    Link(LinkCommand),
    /// UR5 tools: forward kinematics and Jacobian.
    #[command(subcommand)]
    Ur5(Ur5Command),
    /// The Myo armbands in range over Bluetooth LE: name, MAC, signal, battery, firmware.
    Devices(commands::myo::DevicesArgs),
    /// Record the armband (raw EMG 200 Hz + IMU 50 Hz) into a session file, headless, with a
    /// live rate line.
    Record(commands::myo::RecordArgs),
    /// Myo protocol tools: decode captured bytes.
    #[command(subcommand)]
    Myo(commands::myo::MyoCommand),
    /// Profile tools.
    #[command(subcommand)]
    Profile(ProfileCommand),
}

#[derive(Subcommand)]
enum ProfileCommand {
    /// Store the sync gesture's reference pattern in a profile (for rotation correction on
    /// another day) from recordings of the same day as its training: an EPN file's samples of
    /// the gesture in a split (its synchronizationGesture takes with --split sync).
    Sync {
        /// The profile folder.
        #[arg(long)]
        profile: PathBuf,
        /// The EPN file.
        #[arg(long)]
        data: PathBuf,
        /// training, testing or sync.
        #[arg(long, default_value = "training")]
        split: String,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    /// The paper's Deep Q-Network agent.
    Dqn,
    /// Cross-entropy on the window labels.
    Supervised,
}

#[derive(Clone, Copy, ValueEnum)]
enum HeadArg {
    /// Fig. 3's head: every activation flattened into the linear layer.
    Dense,
    /// The activations averaged over the window's time frames first.
    TimePooled,
}

#[derive(Clone, Copy, ValueEnum)]
enum TimePointArg {
    /// The window's first point (EPN's DQN code).
    First,
    /// The window's last point (causal).
    Last,
}

/// Training settings: a preset, then any value overridden.
#[derive(Args, Clone)]
struct HyperArgs {
    /// supervised (the default: the best measured on a new session), fast (the DQN in about a
    /// minute a user), paper (the DQN of Table 2, one update per window).
    #[arg(long)]
    preset: Option<String>,
    /// dqn or supervised. Without --preset it picks the method's preset: dqn → fast,
    /// supervised → supervised; with --preset it overrides that preset's method.
    #[arg(long, value_enum)]
    method: Option<MethodArg>,
    /// Passes over the training samples.
    #[arg(long)]
    epochs: Option<usize>,
    /// Filters per inception branch.
    #[arg(long)]
    filters: Option<usize>,
    /// The network's head: dense (Fig. 3) or time-pooled (overrides the preset's).
    #[arg(long, value_enum)]
    head: Option<HeadArg>,
    /// Adam learning rate.
    #[arg(long)]
    learning_rate: Option<f64>,
    /// Minibatch size.
    #[arg(long)]
    batch: Option<usize>,
    /// DQN: one update every N window steps.
    #[arg(long)]
    train_every: Option<usize>,
    /// DQN: discount factor γ.
    #[arg(long)]
    gamma: Option<f64>,
    /// DQN: target smooth factor τ.
    #[arg(long)]
    tau: Option<f64>,
    /// DQN: experience buffer length.
    #[arg(long)]
    buffer: Option<usize>,
    /// DQN: ε decay per step.
    #[arg(long)]
    epsilon_decay: Option<f64>,
    /// L2 regularisation factor.
    #[arg(long)]
    l2: Option<f64>,
    /// Rotation augmentation: shift the EMG pods by up to ±N during training.
    #[arg(long)]
    augment_shift: Option<usize>,
    /// Gain augmentation: scale each EMG channel by e^(σ·z) during training (this is σ).
    #[arg(long)]
    augment_gain: Option<f64>,
    /// Supervised: keep the average of the weights of the last K epochs (0 or 1: the last
    /// epoch's weights).
    #[arg(long)]
    average_last: Option<usize>,
    /// Seed: the same seed and data give the same model.
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Args)]
struct TrainArgs {
    /// The user's EPN JSON file (trains on its trainingSamples).
    #[arg(long)]
    data: PathBuf,
    /// The profile folder to write (profile.toml, model.safetensors, report.json). An existing
    /// profile.toml's [training] table is the starting point when no --preset is given (and
    /// --method, if given, names its method); else the supervised preset (--method dqn: fast).
    #[arg(long)]
    profile: PathBuf,
    #[command(flatten)]
    hyper: HyperArgs,
    /// Time point of each window for the report's recognition score.
    #[arg(long, value_enum, default_value = "first")]
    time_point: TimePointArg,
}

#[derive(Args)]
struct EvalArgs {
    /// A trained profile folder to score (with --data).
    #[arg(long, conflicts_with = "train_each")]
    profile: Option<PathBuf>,
    /// The user's EPN JSON file whose testingSamples are scored (with --profile).
    #[arg(long)]
    data: Option<PathBuf>,
    /// EPN files or folders of them: train on each user's trainingSamples, score their
    /// testingSamples, and print the per-user table with mean ± std.
    #[arg(long, num_args = 1..)]
    train_each: Vec<PathBuf>,
    #[command(flatten)]
    hyper: HyperArgs,
    /// Write EPN evaluator responses: {"<user>": {"testing": {"idx_N": {...}}}}, one per
    /// scored sample. With --sync, --recalibrate or --online-feedback: the adapted model's
    /// answers on exactly the samples it scored (the takes used to adapt left out); with more
    /// than one adaptation, one file each, named FILE's stem + .sync-K / .recalibrate-K /
    /// .online-feedback-P + its extension.
    #[arg(long)]
    responses: Option<PathBuf>,
    /// Time point of each window in the responses and the recognition score.
    #[arg(long, value_enum, default_value = "first")]
    time_point: TimePointArg,
    /// Print the results as JSON.
    #[arg(long)]
    json: bool,
    /// Draw the confusion matrix (all users) to this SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Draw the training curves (--train-each) to this SVG file.
    #[arg(long)]
    curves: Option<PathBuf>,
    /// Users trained at once with --train-each (default: one per core). Each trains on one
    /// thread; results do not depend on this.
    #[arg(long)]
    jobs: Option<usize>,
    #[command(flatten)]
    day: commands::adapt::DayArgs,
    /// With --train-each: the on-site flow. For each recording session, train on its first K
    /// takes of each gesture (and K rest chunks) and score the rest of that session; sessions
    /// come from FOLDER.recording-sessions.json beside the files' folder, else the file's own
    /// splits are the session (the first K of trainingSamples, all testingSamples scored).
    /// --responses then holds only the scored takes, each under its split and key in the file.
    #[arg(long, value_name = "K", requires = "train_each")]
    within_session: Option<usize>,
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
        #[arg(long, required_unless_present = "join")]
        out: Option<PathBuf>,
        /// Instead: join samples into this one session file (labels from groundTruth).
        #[arg(long, conflicts_with = "out")]
        join: Option<PathBuf>,
        /// With --join: the split to take samples from (training or testing).
        #[arg(long, default_value = "testing")]
        split: String,
        /// With --join: samples of each gesture.
        #[arg(long, default_value_t = 3)]
        per_gesture: usize,
        /// With --join: a note for the header (e.g. the data's licence line).
        #[arg(long)]
        note: Option<String>,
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
    let matches = <Cli as clap::CommandFactory>::command().get_matches();
    let cli = match <Cli as clap::FromArgMatches>::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    // The console options given on the command line: before any command, and after `script`.
    let given = Given {
        top: commands::console::given(&matches),
        script: matches
            .subcommand_matches("script")
            .map(commands::console::given)
            .unwrap_or_default(),
        command: matches.subcommand_name().map(str::to_string),
    };
    myopilot::alloc::keep_freed_memory();
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // candle's CPU kernels gain nothing from a second thread on this network's small
        // matrices (measured: the same epoch time, one core spinning); one thread per job
        // lets `eval --train-each` train users side by side instead. Set before candle starts
        // its pool; nothing else runs yet.
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    match run(cli, &given) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: what went wrong and where, with its causes.
            eprintln!("myopilot: error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// Which console options the command line gave, and where.
struct Given {
    /// Before any command (`myopilot --keymap F script FILE`).
    top: Vec<String>,
    /// After `script FILE`.
    script: Vec<String>,
    /// The command's name, if any.
    command: Option<String>,
}

/// An error and its causes on one line, each cause once: an error whose message already
/// carries its source's (`path: No such file or directory (os error 2)`, with that io error as
/// its `source()`) does not get the source's text appended a second time.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if text.is_empty() || line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// A reader that went away (`myopilot ... | head`) is not an error worth a message.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli, given: &Given) -> Result<()> {
    let mut out = std::io::stdout().lock();
    let Some(command) = cli.command else {
        return commands::console::console(&mut out, &cli.console, &given.top, |o| demo(o));
    };
    if let (Some(first), false) = (given.top.first(), matches!(command, Command::Script(_))) {
        bail!(
            "--{first} is an option of the console (the bare `myopilot`) and of `myopilot script`, not of `{}`",
            given.command.as_deref().unwrap_or("this command")
        );
    }
    match command {
        Command::Demo => demo(&mut out),
        Command::Script(mut args) => {
            // `myopilot --keymap F script FILE` runs the script with that keymap, as
            // `myopilot script FILE --keymap F` does.
            args.console
                .take_given(&cli.console, &given.top, &given.script)?;
            commands::console::script(&mut out, &args)
        }
        Command::Session(SessionCommand::Info { file, json }) => {
            session_info(&mut out, &file, json)
        }
        Command::Import(ImportCommand::Epn {
            file,
            join: Some(joined),
            split,
            per_gesture,
            note,
            ..
        }) => {
            let split = myopilot::session::Split::parse(&split)
                .with_context(|| format!("--split {split}: training or testing"))?;
            let n =
                myopilot::session::join_epn(&file, split, per_gesture, &joined, note.as_deref())?;
            writeln!(
                out,
                "joined {n} sample(s) of {} into {}",
                file.display(),
                joined.display()
            )?;
            Ok(())
        }
        Command::Import(ImportCommand::Epn { file, out: dir, .. }) => {
            let dir = dir.context("--out FOLDER or --join FILE is needed")?;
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
            writeln!(
                out,
                "exported {n} sample(s) from {} session(s) to {}",
                files.len(),
                file.display()
            )?;
            Ok(())
        }
        Command::Features(args) => features(&mut out, &args),
        Command::Train(args) => train_command(&mut out, &args),
        Command::Eval(args) => eval_command(&mut out, &args),
        Command::Sim(SimCommand::Heli(args)) => commands::platform::sim_heli(&mut out, &args),
        Command::Sim(SimCommand::Ur5(args)) => commands::platform::sim_ur5(&mut out, &args),
        Command::HeliSim(args) => commands::platform::heli_sim(&mut out, &args),
        Command::Ur5(Ur5Command::Fk(args)) => commands::platform::ur5_fk(&mut out, &args),
        Command::Link(LinkCommand::Frame(args)) => commands::platform::link_frame(&mut out, &args),
        Command::Link(LinkCommand::Monitor(args)) => {
            commands::platform::link_monitor(&mut out, &args)
        }
        Command::Profile(ProfileCommand::Sync {
            profile,
            data,
            split,
        }) => profile_sync(&mut out, &profile, &data, &split),
        Command::Devices(args) => commands::myo::devices(&mut out, &args),
        Command::Record(args) => commands::myo::record_command(&mut out, &args),
        Command::Myo(commands::myo::MyoCommand::Decode(args)) => {
            commands::myo::decode(&mut out, &args)
        }
    }
}

fn profile_sync(out: &mut impl Write, dir: &Path, data: &Path, split: &str) -> Result<()> {
    use myopilot::gesture::Gesture;
    use myopilot::session::Split;
    let split = Split::parse(split)
        .with_context(|| format!("--split {split}: training, testing or sync"))?;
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

/// Files as given, folders expanded to the files in them that `wanted` accepts (sorted);
/// `what` names them in errors ("session files (*.jsonl)").
fn expand_inputs(inputs: &[PathBuf], wanted: fn(&str) -> bool, what: &str) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.file_name().is_some_and(|n| wanted(&n.to_string_lossy())))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no {what} in this folder", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        bail!("no {what} given");
    }
    Ok(out)
}

/// Session files, folders expanded to their `*.jsonl` sessions (labels sidecars excluded).
fn expand_sessions(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    expand_inputs(
        inputs,
        |n| n.ends_with(".jsonl") && !n.ends_with(".labels.jsonl"),
        "session files (*.jsonl)",
    )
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
fn demo(out: &mut (impl Write + ?Sized)) -> Result<()> {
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

/// The preset `train` and `eval` use when none is given (and no profile's `[training]` table
/// is the starting point): the best measured on a new session, the cross-session split of
/// docs/results.md → Recognition (seed 1: 70.1 / 65.4 % classification / recognition, against
/// the `fast` DQN preset's 53.5 / 31.2 %).
const DEFAULT_PRESET: &str = "supervised";

/// The preset `--method dqn` starts from when no `--preset` is given: the DQN with settings
/// made for it (about a minute a user). The default preset's settings with the DQN laid over
/// them would not do: its weight averaging is refused by DQN training.
const DQN_PRESET: &str = "fast";

/// Training settings resolved from the command line, and where they came from.
struct Settings {
    /// The settings.
    hyper: Hyper,
    /// Where they start from and the flags laid over them, in words, for headers: e.g. "the
    /// supervised preset (the default; the DQN: --method dqn) with --epochs 1".
    origin: String,
}

impl Settings {
    /// The origin and the settings in words: what a run's header says runs.
    fn describe(&self) -> String {
        format!("{}: {}", self.origin, settings_in_words(&self.hyper))
    }
}

/// Training settings in words (method, head, filters, epochs, optimiser, the method's own
/// settings, augmentation, seed), for the headers of `train` and `eval`.
fn settings_in_words(h: &Hyper) -> String {
    let mut parts: Vec<String> = vec![
        match h.method {
            Method::Dqn => "DQN (the paper's agent)",
            Method::Supervised => "supervised (cross-entropy on the window labels)",
        }
        .into(),
        match h.head {
            hgr::Head::Dense => "dense head (Fig. 3)",
            hgr::Head::TimePooled => "time-pooled head",
        }
        .into(),
        format!("F = {} filters per branch", h.filters),
        if h.epochs == 1 {
            "1 epoch".into()
        } else {
            format!("{} epochs", h.epochs)
        },
        format!("minibatch {}", h.batch),
        format!("learning rate {}", h.learning_rate),
        format!("L2 {}", h.l2),
    ];
    match h.method {
        Method::Dqn => {
            parts.push(format!(
                "γ {}, τ {}, buffer {}, ε {} × (1 − {}) a step down to {}",
                h.gamma, h.tau, h.buffer, h.epsilon, h.epsilon_decay, h.epsilon_min
            ));
            parts.push(if h.train_every == 1 {
                "one update per window".into()
            } else {
                format!("one update every {} windows", h.train_every)
            });
        }
        Method::Supervised => parts.push(if h.average_last > 1 {
            format!("the weights of the last {} epochs averaged", h.average_last)
        } else {
            "the last epoch's weights".into()
        }),
    }
    let mut augment = Vec::new();
    if h.augment_shift > 0 {
        augment.push(format!("rotation augmentation ±{} pod(s)", h.augment_shift));
    }
    if h.augment_gain > 0.0 {
        augment.push(format!("gain augmentation σ {}", h.augment_gain));
    }
    if augment.is_empty() {
        augment.push("no augmentation".into());
    }
    parts.extend(augment);
    parts.push(format!("seed {}", h.seed));
    parts.join(", ")
}

/// The name of a method in words.
fn method_name(m: Method) -> &'static str {
    match m {
        Method::Dqn => "DQN",
        Method::Supervised => "supervised",
    }
}

/// Whether long runs draw live progress bars: only when stdout and stderr are both terminals.
/// On a pipe (CI, `| tee`) a bar is drawn nowhere, so `train` prints one line per epoch and
/// `eval --train-each` one line per user on stderr instead (stdout keeps the results).
fn progress_bars() -> bool {
    use std::io::IsTerminal;
    std::io::stdout().is_terminal() && std::io::stderr().is_terminal()
}

impl HyperArgs {
    /// The starting point with every given value laid over it. The starting point: `--preset`;
    /// else `base` (an existing profile's `[training]`) when `--method` is not given or names
    /// its method; else the preset of `--method` ([`DQN_PRESET`] for dqn), [`DEFAULT_PRESET`]
    /// when no method is given.
    fn resolve(&self, base: Option<Hyper>) -> Result<Settings> {
        let method = self.method.map(|m| match m {
            MethodArg::Dqn => Method::Dqn,
            MethodArg::Supervised => Method::Supervised,
        });
        let preset = |name: &str| {
            Hyper::preset(name).with_context(|| {
                format!("--preset {name:?}: the presets are supervised, fast, paper")
            })
        };
        let (mut h, origin) = match (&self.preset, base) {
            (Some(name), _) => (preset(name)?, format!("the {name} preset")),
            (None, Some(b)) if method.is_none_or(|m| m == b.method) => {
                (b, "profile.toml's [training]".to_string())
            }
            (None, b) => {
                let name = match method {
                    Some(Method::Dqn) => DQN_PRESET,
                    _ => DEFAULT_PRESET,
                };
                let why = match (method, b) {
                    (None, _) => "the default; the DQN: --method dqn".to_string(),
                    (Some(m), None) => format!("--method {}", method_name(m).to_lowercase()),
                    (Some(m), Some(_)) => format!(
                        "--method {}, not profile.toml's [training] of the other method",
                        method_name(m).to_lowercase()
                    ),
                };
                (preset(name)?, format!("the {name} preset ({why})"))
            }
        };
        let mut changed: Vec<String> = Vec::new();
        if let Some(m) = method {
            if self.preset.is_some() {
                changed.push(format!("--method {}", method_name(m).to_lowercase()));
            }
            h.method = m;
        }
        if let Some(head) = self.head {
            let (head, name) = match head {
                HeadArg::Dense => (hgr::Head::Dense, "dense"),
                HeadArg::TimePooled => (hgr::Head::TimePooled, "time-pooled"),
            };
            h.head = head;
            changed.push(format!("--head {name}"));
        }
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = self.$f {
                h.$f = v;
                changed.push(format!("--{} {v}", stringify!($f).replace('_', "-")));
            } )* };
        }
        set!(
            epochs,
            filters,
            learning_rate,
            batch,
            train_every,
            gamma,
            tau,
            buffer,
            epsilon_decay,
            l2,
            augment_shift,
            augment_gain,
            average_last,
            seed
        );
        h.validate()
            .map_err(|m| anyhow::anyhow!("bad training setting: {m}"))?;
        let origin = if changed.is_empty() {
            origin
        } else {
            format!("{origin} with {}", changed.join(" "))
        };
        Ok(Settings { hyper: h, origin })
    }
}

impl TimePointArg {
    fn get(self) -> TimePoint {
        match self {
            TimePointArg::First => TimePoint::First,
            TimePointArg::Last => TimePoint::Last,
        }
    }
}

fn epoch_bar(user: &str, epochs: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(epochs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>8} [{bar:24}] epoch {pos}/{len} {msg} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(user.to_string());
    bar
}

fn epoch_message(s: &hgr::EpochStats, method: Method) -> String {
    match method {
        Method::Dqn => format!(
            "ε {:.3} reward {:+.1} window acc {:.1}%",
            s.epsilon,
            s.mean_reward,
            100.0 * s.window_accuracy
        ),
        Method::Supervised => format!(
            "loss {:.3} window acc {:.1}%",
            s.loss,
            100.0 * s.window_accuracy
        ),
    }
}

fn outcome_report(o: &hgr::UserOutcome, h: &Hyper, time_point: TimePoint) -> serde_json::Value {
    serde_json::json!({
        "user": o.user,
        "method": h.method,
        "time_point": time_point,
        "train_seconds": o.train_s,
        "testing": o.score,
        "processing_seconds_per_window": o.per_window_s,
        "curve": o.trained.curve,
        "event_delays": o.delays,
        "parameters": hgr::parameter_count(&o.trained.varmap),
    })
}

fn train_command(out: &mut impl Write, args: &TrainArgs) -> Result<()> {
    let existing = std::fs::read_to_string(args.profile.join("profile.toml"))
        .ok()
        .and_then(|t| toml::from_str::<myopilot::profile::ProfileFile>(&t).ok())
        .map(|p| p.training);
    let settings = args.hyper.resolve(existing)?;
    let h = settings.hyper;
    let user = read_epn(&args.data)?;
    let time_point = args.time_point.get();
    writeln!(
        out,
        "training {} on the trainingSamples of {}; {}",
        user.name,
        args.data.display(),
        settings.describe()
    )?;
    let live = progress_bars();
    let bar = if live {
        epoch_bar(&user.name, h.epochs)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let started = std::time::Instant::now();
    let outcome = hgr::train_and_score(&user, &h, time_point, |s| {
        if live {
            bar.set_message(epoch_message(s, h.method));
            bar.inc(1);
        } else {
            // On a pipe: one line per epoch, so a log shows the run moving.
            let _ = writeln!(
                std::io::stderr(),
                "{} epoch {}/{}: {} ({:.1} s)",
                user.name,
                s.epoch,
                h.epochs,
                epoch_message(s, h.method),
                started.elapsed().as_secs_f64()
            );
        }
    })
    .with_context(|| format!("{}", args.data.display()))?;
    bar.finish_and_clear();
    let channels = hgr::channels_for(&user);
    let file = myopilot::profile::ProfileFile {
        heli: Some(myopilot::control::HeliMapping::default()),
        ur5: Some(myopilot::control::ur5::Ur5Mapping::default()),
        ..myopilot::profile::ProfileFile::trained(
            &user.name,
            args.data.display().to_string(),
            channels,
            outcome.trained.net.config(),
            h,
            hgr::adapt::reference_from(
                &user
                    .split(myopilot::session::Split::Training)
                    .collect::<Vec<_>>(),
                myopilot::gesture::Gesture::WaveOut,
            )
            .ok(),
        )
    };
    myopilot::profile::Profile::save(
        &args.profile,
        &file,
        &outcome.trained.varmap,
        &outcome_report(&outcome, &h, time_point),
    )?;
    writeln!(
        out,
        "trained {} ({}, {} parameters) in {:.1} s; testingSamples: classification {:.1} %, recognition {:.1} % (overlap ≥ 0.7: {:.1} %); saved {}",
        user.name,
        method_name(h.method),
        hgr::parameter_count(&outcome.trained.varmap),
        outcome.train_s,
        100.0 * outcome.score.classification,
        100.0 * outcome.score.recognition,
        100.0 * outcome.score.recognition_strict,
        args.profile.display()
    )?;
    Ok(())
}

fn epn_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    expand_inputs(inputs, |n| n.ends_with(".json"), "EPN files (*.json)")
}

fn responses_json(user: &str, answers: &[hgr::Answer]) -> (String, serde_json::Value) {
    let mut testing = serde_json::Map::new();
    for a in answers {
        testing.insert(
            a.id.clone(),
            serde_json::to_value(&a.response).unwrap_or_default(),
        );
    }
    (user.to_string(), serde_json::json!({ "testing": testing }))
}

/// Writes the responses of an adaptation run (`eval --train-each … --sync K | --recalibrate
/// K,… | --online-feedback P --responses FILE`): for each adaptation, the adapted model's
/// answers on exactly the samples that adaptation scored (the takes used to adapt left out;
/// online feedback scores every sample, before its feedback), in [`responses_json`]'s layout.
/// One adaptation: FILE; several: one file each, named by [`adaptation_responses_path`].
/// `per_user`: one list per user, one outcome per adaptation in `adaptations` order.
fn write_day_responses(
    out: &mut impl Write,
    path: &Path,
    adaptations: &[hgr::day::Adaptation],
    per_user: &[Vec<hgr::day::DayOutcome>],
) -> Result<()> {
    for (k, &a) in adaptations.iter().enumerate() {
        let mut responses = serde_json::Map::new();
        let mut samples = 0;
        for o in per_user.iter().filter_map(|v| v.get(k)) {
            let (user, v) = responses_json(&o.user, &o.answers);
            samples += o.answers.len();
            responses.insert(user, v);
        }
        let file = if adaptations.len() == 1 {
            path.to_path_buf()
        } else {
            adaptation_responses_path(path, a)
        };
        write_json_atomically(&file, &serde_json::Value::Object(responses))?;
        writeln!(
            out,
            "responses of {} ({samples} scored sample(s)) written to {}",
            commands::adapt::short_name(a),
            file.display()
        )?;
    }
    Ok(())
}

/// FILE with the adaptation before its extension, for one responses file per adaptation:
/// `r.json` → `r.sync-1.json`, `r.recalibrate-2.json`, `r.online-feedback-0.5.json`.
fn adaptation_responses_path(path: &Path, a: hgr::day::Adaptation) -> PathBuf {
    use hgr::day::Adaptation;
    let tag = match a {
        Adaptation::Sync(k) => format!("sync-{k}"),
        Adaptation::Recalibrate(k) => format!("recalibrate-{k}"),
        Adaptation::OnlineFeedback(p) => format!("online-feedback-{p}"),
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "responses".into());
    let name = match path.extension() {
        Some(e) => format!("{stem}.{tag}.{}", e.to_string_lossy()),
        None => format!("{stem}.{tag}"),
    };
    path.with_file_name(name)
}

fn write_json_atomically(path: &Path, value: &serde_json::Value) -> Result<()> {
    Ok(myopilot::session::write_atomically(
        path,
        &serde_json::to_vec(value)?,
    )?)
}

fn print_score_table(out: &mut impl Write, rows: &[(String, f64, hgr::UserScore)]) -> Result<()> {
    writeln!(
        out,
        "{:<10} {:>8} {:>8} {:>16} {:>14} {:>10}",
        "user", "samples", "train s", "classification %", "recognition %", "overlap≥0.7 %"
    )?;
    for (user, secs, s) in rows {
        writeln!(
            out,
            "{:<10} {:>8} {:>8.1} {:>16.1} {:>14.1} {:>10.1}",
            user,
            s.samples,
            secs,
            100.0 * s.classification,
            100.0 * s.recognition,
            100.0 * s.recognition_strict
        )?;
    }
    let col = |f: &dyn Fn(&hgr::UserScore) -> f64| -> (f64, f64) {
        hgr::mean_std(
            &rows
                .iter()
                .map(|(_, _, s)| 100.0 * f(s))
                .collect::<Vec<_>>(),
        )
    };
    let (cm, cs) = col(&|s| s.classification);
    let (rm, rs) = col(&|s| s.recognition);
    let (sm, ss) = col(&|s| s.recognition_strict);
    let (tm, _) = hgr::mean_std(&rows.iter().map(|r| r.1).collect::<Vec<_>>());
    writeln!(
        out,
        "{:<10} {:>8} {:>8.1} {:>9.1} ± {:<4.1} {:>7.1} ± {:<4.1} {:>5.1} ± {:.1}",
        "mean ± std", "", tm, cm, cs, rm, rs, sm, ss
    )?;
    Ok(())
}

fn total_confusion(rows: &[(String, f64, hgr::UserScore)]) -> [[usize; 6]; 6] {
    let mut total = [[0usize; 6]; 6];
    for (_, _, s) in rows {
        for (row, add) in total.iter_mut().zip(&s.confusion) {
            for (t, a) in row.iter_mut().zip(add) {
                *t += a;
            }
        }
    }
    total
}

fn print_confusion(out: &mut impl Write, rows: &[(String, f64, hgr::UserScore)]) -> Result<()> {
    let total = total_confusion(rows);
    writeln!(
        out,
        "confusion (rows: true, columns: predicted), all users:"
    )?;
    let names: Vec<&str> = myopilot::gesture::Gesture::ALL
        .iter()
        .map(|g| g.name())
        .collect();
    writeln!(
        out,
        "{:>10} {}",
        "",
        names.iter().map(|n| format!("{n:>9}")).collect::<String>()
    )?;
    for (i, row) in total.iter().enumerate() {
        writeln!(
            out,
            "{:>10} {}",
            names[i],
            row.iter().map(|v| format!("{v:>9}")).collect::<String>()
        )?;
    }
    Ok(())
}

/// A line about an `eval` run (what runs, where a file went): on stdout, or on stderr under
/// `--json`, whose stdout is the JSON alone.
fn say(out: &mut impl Write, json: bool, line: &str) -> Result<()> {
    if json {
        let _ = writeln!(std::io::stderr(), "{line}");
    } else {
        writeln!(out, "{line}")?;
    }
    Ok(())
}

fn eval_command(out: &mut impl Write, args: &EvalArgs) -> Result<()> {
    let time_point = args.time_point.get();
    let mut rows = Vec::new();
    let mut responses = serde_json::Map::new();
    let mut reports = Vec::new();
    let mut delay_sets: Vec<[hgr::EventDelays; 2]> = Vec::new();
    let mut curves: Vec<(String, Vec<hgr::EpochStats>)> = Vec::new();
    if !args.train_each.is_empty() {
        let settings = args.hyper.resolve(None)?;
        let h = settings.hyper;
        let files = epn_files(&args.train_each)?;
        let jobs = args
            .jobs
            .unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            })
            .clamp(1, files.len().max(1));
        let adaptations = args.day.adaptations()?;
        if let Some(k) = args.within_session {
            if !adaptations.is_empty() {
                bail!("--within-session trains each session anew: it takes no adaptation");
            }
            say(out, args.json, &format!("within-session protocol: per recording session, train on the first {k} takes of each gesture (and {k} rest chunks), score the rest of the session; {}", settings.describe()))?;
            let done = std::sync::atomic::AtomicUsize::new(0);
            let outcomes = commands::for_each_file(&files, jobs, |path| {
                let user = read_epn(path)?;
                let index = hgr::within::SessionIndex::find_for(path)?;
                let index = index.as_ref().map(|(_, i)| i);
                let o = hgr::within::train_and_score_within(&user, index, k, &h, time_point)
                    .with_context(|| format!("{}", path.display()))?;
                let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                let _ = writeln!(
                    std::io::stderr(),
                    "user {n}/{} {}: {:.1} / {:.1} % over {} session(s), {} scored takes, in {:.1} s (classification / recognition, train time)",
                    files.len(), o.user, 100.0 * o.score.classification, 100.0 * o.score.recognition,
                    o.sessions.len(), o.score.samples, o.train_s
                );
                Ok(o)
            })?;
            let rows: Vec<_> = outcomes
                .iter()
                .map(|o| (o.user.clone(), o.train_s, o.score.clone()))
                .collect();
            if args.json {
                writeln!(out, "{}", serde_json::to_string_pretty(&rows)?)?;
            } else {
                print_score_table(out, &rows)?;
                print_confusion(out, &rows)?;
            }
            if let Some(path) = &args.responses {
                write_json_atomically(path, &hgr::within::responses(&outcomes))?;
                say(
                    out,
                    args.json,
                    &format!(
                        "responses of the scored takes written to {}",
                        path.display()
                    ),
                )?;
            }
            return Ok(());
        }
        if !adaptations.is_empty() {
            let per_user = commands::adapt::day_eval(
                out,
                &files,
                &h,
                &settings.describe(),
                &args.day,
                time_point,
                jobs,
            )?;
            if let Some(path) = &args.responses {
                write_day_responses(out, path, &adaptations, &per_user)?;
            }
            return Ok(());
        }
        // What runs, before the run.
        say(
            out,
            args.json,
            &format!(
                "user-specific protocol: train on trainingSamples, score testingSamples; {}",
                settings.describe()
            ),
        )?;
        let live = progress_bars();
        let bars = indicatif::MultiProgress::new();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let outcomes = commands::for_each_file(&files, jobs, |path| {
            let user = read_epn(path)?;
            let bar = if live {
                bars.add(epoch_bar(&user.name, h.epochs))
            } else {
                indicatif::ProgressBar::hidden()
            };
            let o = hgr::train_and_score(&user, &h, time_point, |s| {
                bar.set_message(epoch_message(s, h.method));
                bar.inc(1);
            })
            .with_context(|| format!("{}", path.display()))?;
            bar.finish_and_clear();
            if !live {
                // On a pipe: one line per user as each finishes.
                let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                let _ = writeln!(
                    std::io::stderr(),
                    "user {k}/{} {}: {:.1} / {:.1} % in {:.1} s (classification / recognition, train time)",
                    files.len(),
                    o.user,
                    100.0 * o.score.classification,
                    100.0 * o.score.recognition,
                    o.train_s
                );
            }
            Ok(o)
        })?;
        for o in outcomes {
            let (k, v) = responses_json(&o.user, &o.answers);
            responses.insert(k, v);
            reports.push(outcome_report(&o, &h, time_point));
            rows.push((o.user.clone(), o.train_s, o.score.clone()));
            delay_sets.push(o.delays.clone());
            curves.push((o.user.clone(), o.trained.curve.clone()));
        }
        for (k, stride) in [(0usize, 40usize), (1, 20)] {
            let all: Vec<f64> = delay_sets
                .iter()
                .flat_map(|d| d[k].delays_s.iter().copied())
                .collect();
            let missed: usize = delay_sets.iter().map(|d| d[k].missed).sum();
            if let Some((med, p90)) = hgr::median_p90(&all) {
                let line = format!("streaming recognizer, stride {stride}: onset → event median {med:.2} s, 90th percentile {p90:.2} s ({} events, {missed} gesture samples without the right event)", all.len());
                say(out, args.json, &line)?;
            }
        }
    } else {
        let (Some(profile), Some(data)) = (&args.profile, &args.data) else {
            bail!("say what to evaluate: --profile DIR --data USER.json, or --train-each FILES...");
        };
        let p = myopilot::profile::Profile::load(profile)?;
        let user = read_epn(data)?;
        say(
            out,
            args.json,
            &format!(
                "scoring {} on the testingSamples of {}; its model: {}",
                profile.display(),
                data.display(),
                settings_in_words(&p.file.training)
            ),
        )?;
        let mut featurizer = Featurizer::new(p.file.featurizer.featurizer())?;
        let testing = hgr::episodes(&user, myopilot::session::Split::Testing, &mut featurizer);
        if testing.is_empty() {
            bail!("{}: no labelled testingSamples to score", data.display());
        }
        if let Some(o) = testing.first().and_then(|e| e.observations.first()) {
            if o.channels != p.file.network.in_channels {
                bail!(
                    "{}: the profile takes {} channels, this data gives {}",
                    profile.display(),
                    p.file.network.in_channels,
                    o.channels
                );
            }
        }
        let (score, answers) = hgr::score(&p.net, &testing, time_point)?;
        let (k, v) = responses_json(&user.name, &answers);
        responses.insert(k, v);
        rows.push((user.name.clone(), 0.0, score));
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&reports)?)?;
    } else {
        print_score_table(out, &rows)?;
        print_confusion(out, &rows)?;
    }
    if let Some(path) = &args.plot {
        myopilot::plot::confusion_svg(
            path,
            "confusion (rows: true, columns: predicted)",
            &total_confusion(&rows),
        )?;
        say(
            out,
            args.json,
            &format!("confusion matrix drawn to {}", path.display()),
        )?;
    }
    if let Some(path) = &args.curves {
        myopilot::plot::curves_svg(path, "training curves", &curves)?;
        say(
            out,
            args.json,
            &format!("training curves drawn to {}", path.display()),
        )?;
    }
    if let Some(path) = &args.responses {
        write_json_atomically(path, &serde_json::Value::Object(responses))?;
        say(
            out,
            args.json,
            &format!("responses written to {}", path.display()),
        )?;
    }
    Ok(())
}
