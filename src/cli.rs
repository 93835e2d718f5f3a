//! The `myopilot` command line as clap sees it: every command, its arguments and their help.
//! Nothing here runs anything; `commands::*` holds the bodies.

use clap::{Args, Parser, Subcommand};
use myopilot::hgr::{Head, Method, Replay, RewardTiming, TimePoint};
use myopilot::myo::protocol::CharKind;
use myopilot::platform::link::TxFrame;
use myopilot::platform::registry::{PlatformKind, SHIPPED};
use myopilot::platform::xbee::ApiMode;
use myopilot::session::Split;
use myopilot::signal::ChannelSet;
use std::path::PathBuf;

/// The whole command line: a command, or none for the console with its options.
#[derive(Parser)]
#[command(
    name = "myopilot",
    version,
    about = "Fly a robot with your forearm: Myo EMG/IMU → DQN gesture recognition → platform setpoints",
    long_about = "Fly a robot with your forearm. With no command, myopilot opens the console: it \
                  replays the bundled real recording through the demo profile into the simulated \
                  helicopter (no armband, radio or network needed). Space is the stop, q quits, ? helps."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub console: ConsoleArgs,
}

/// The commands.
#[derive(Subcommand)]
pub enum Command {
    /// Run the signal pipeline over the bundled real recording and show each sample's activity.
    Demo,
    /// Run a console script headless (simulated time) and check or store its screens.
    Script(ScriptArgs),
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
    Devices(DevicesArgs),
    /// Record the armband (raw EMG 200 Hz + IMU 50 Hz) into a session file, headless, with a
    /// live rate line.
    Record(RecordArgs),
    /// Myo protocol tools: decode captured bytes.
    #[command(subcommand)]
    Myo(MyoCommand),
    /// Profile tools.
    #[command(subcommand)]
    Profile(ProfileCommand),
}

/// `myopilot profile …`
#[derive(Subcommand)]
pub enum ProfileCommand {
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
        #[arg(long, value_enum, ignore_case = true, default_value = "training")]
        split: Split,
    },
    /// Fit the onset decider (`[onset]`: the user's rest level and a short-window classifier,
    /// so the console fires a gesture's event at its onset) and store it in a profile: from
    /// the profile's own calibration takes (`calibration/`), or from an EPN file's split
    /// (--data). A profile made before the decider gets it so.
    Onset {
        /// The profile folder.
        #[arg(long)]
        profile: PathBuf,
        /// An EPN file of the profile's user (default: the profile's `calibration/` takes).
        #[arg(long)]
        data: Option<PathBuf>,
        /// With --data: the split whose takes it is fitted on (training, testing or sync).
        #[arg(long, value_enum, ignore_case = true, default_value = "training")]
        split: Split,
    },
}

/// Training settings: a preset, then any value overridden.
#[derive(Args, Clone)]
pub struct HyperArgs {
    /// supervised (the default: the best measured on a new session), fast (the DQN in about a
    /// minute a user), paper (the DQN of Table 2, one update per window), dqn (Table 2 with
    /// what the paper leaves open chosen by measurement).
    #[arg(long)]
    pub preset: Option<String>,
    /// dqn or supervised. Without --preset it picks the method's preset: dqn → fast,
    /// supervised → supervised; with --preset it overrides that preset's method.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Passes over the training samples.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Filters per inception branch.
    #[arg(long)]
    pub filters: Option<usize>,
    /// The network's head: dense (Fig. 3) or time-pooled (overrides the preset's).
    #[arg(long, value_enum)]
    pub head: Option<Head>,
    /// Adam learning rate.
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Minibatch size.
    #[arg(long)]
    pub batch: Option<usize>,
    /// DQN: one update every N window steps.
    #[arg(long)]
    pub train_every: Option<usize>,
    /// DQN: discount factor γ.
    #[arg(long)]
    pub gamma: Option<f64>,
    /// DQN: target smooth factor τ.
    #[arg(long)]
    pub tau: Option<f64>,
    /// DQN: experience buffer length.
    #[arg(long)]
    pub buffer: Option<usize>,
    /// DQN: ε decay per step.
    #[arg(long)]
    pub epsilon_decay: Option<f64>,
    /// DQN: initial ε.
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// DQN: ε floor.
    #[arg(long)]
    pub epsilon_min: Option<f64>,
    /// DQN: copy the online network into the target network whole every N updates (0: the
    /// soft update by τ after each one).
    #[arg(long)]
    pub target_copy_every: Option<usize>,
    /// DQN: Double DQN targets (true or false).
    #[arg(long)]
    pub double_dqn: Option<bool>,
    /// DQN: how minibatches are drawn from the buffer.
    #[arg(long, value_enum)]
    pub replay: Option<Replay>,
    /// DQN: take each pass's episodes gesture by gesture in turn (true or false).
    #[arg(long)]
    pub interleave_gestures: Option<bool>,
    /// DQN: when the recognition reward is paid.
    #[arg(long, value_enum)]
    pub recognition_timing: Option<RewardTiming>,
    /// L2 regularisation factor.
    #[arg(long)]
    pub l2: Option<f64>,
    /// Rotation augmentation: shift the EMG pods by up to ±N during training.
    #[arg(long)]
    pub augment_shift: Option<usize>,
    /// Gain augmentation: scale each EMG channel by e^(σ·z) during training (this is σ).
    #[arg(long)]
    pub augment_gain: Option<f64>,
    /// Supervised: keep the average of the weights of the last K epochs (0 or 1: the last
    /// epoch's weights).
    #[arg(long)]
    pub average_last: Option<usize>,
    /// Seed: the same seed and data give the same model.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Label a window the gesture once it ends inside the gesture's groundTruth with at least
    /// this many points (200 Hz) of it inside, besides the half-window rule (0: half only).
    #[arg(long)]
    pub onset_label_points: Option<usize>,
    /// Split each minibatch (a supervised step, a DQN update) over N threads, their gradients
    /// summed (1: one thread; the model is the same up to float rounding, its bits depend on N).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Arguments of `train`.
#[derive(Args)]
pub struct TrainArgs {
    /// The user's EPN JSON file (trains on its trainingSamples); with --general, many users'
    /// files or folders of them.
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// One general model over every user in --data (supervised, EMG pods only), each user
    /// first turned to a canonical pod order by their own waveOut pattern; users are streamed
    /// (never all in memory) and a checkpoint is kept in PROFILE/checkpoint/.
    #[arg(long)]
    pub general: bool,
    /// With --general: continue the run whose checkpoint is in PROFILE/checkpoint/ (the same
    /// --data; its training settings are the checkpoint's).
    #[arg(long, requires = "general")]
    pub resume: bool,
    /// With --general: users whose windows are shuffled together in each block (default 3).
    #[arg(long, requires = "general")]
    pub mix_users: Option<usize>,
    /// With --general: take a checkpoint every N users (default 4) and at each pass's end.
    #[arg(long, requires = "general")]
    pub checkpoint_every: Option<usize>,
    /// With --general: stop after N users in this run, with a checkpoint (go on with --resume).
    #[arg(long, requires = "general")]
    pub stop_after: Option<usize>,
    /// With --general: let a user's pod order also be reversed when turning them to the
    /// canonical frame.
    #[arg(long, requires = "general")]
    pub allow_reversed: bool,
    /// The profile folder to write (profile.toml, model.safetensors, report.json). An existing
    /// profile.toml's [training] table is the starting point when no --preset is given (and
    /// --method, if given, names its method); else the supervised preset (--method dqn: fast).
    #[arg(long)]
    pub profile: PathBuf,
    /// The --profile folder holds a profile already: keep it (its model, profile.toml and
    /// report.json go to history/ as version N) and save the new model as version N + 1.
    /// Without it an existing profile is refused, never overwritten.
    #[arg(long)]
    pub new_version: bool,
    #[command(flatten)]
    pub hyper: HyperArgs,
    /// Time point of each window for the report's recognition score.
    #[arg(long, value_enum, default_value = "first")]
    pub time_point: TimePoint,
}

/// Arguments of `eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// A trained profile folder to score (with --data).
    #[arg(long, conflicts_with = "train_each")]
    pub profile: Option<PathBuf>,
    /// With --train-each and --sync / --recalibrate / --own-sessions, or --within-session K:
    /// adapt this profile (e.g. a general model) to each user instead of training a model per
    /// user; the rotation is found against its [sync] reference, recalibration replays none
    /// of the user's old takes. Refused with what it cannot serve (--online-feedback, --json,
    /// --plot, --curves, --models).
    #[arg(long, requires = "train_each", conflicts_with_all = ["general", "profile"])]
    pub base: Option<PathBuf>,
    /// With --train-each: user-disjoint folds (--folds): per fold a general model pretrained
    /// on the other users, the fold's users scored as new people (sync only; recalibrate
    /// K = 1, 2, 4).
    #[arg(long, requires = "train_each")]
    pub general: bool,
    /// Folds of --general (default 4).
    #[arg(long, requires = "general")]
    pub folds: Option<usize>,
    /// With --general: score only these folds, numbered from 1 (e.g. `--only-folds 3,4`; each
    /// still pretrained on all the others), so folds can run in separate processes.
    #[arg(long, requires = "general", value_delimiter = ',')]
    pub only_folds: Vec<usize>,
    /// The user's EPN JSON file whose testingSamples are scored (with --profile).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// EPN files or folders of them: train on each user's trainingSamples, score their
    /// testingSamples, and print the per-user table with mean ± std.
    #[arg(long, num_args = 1..)]
    pub train_each: Vec<PathBuf>,
    #[command(flatten)]
    pub hyper: HyperArgs,
    /// Write EPN evaluator responses: {"<user>": {"testing": {"idx_N": {...}}}}, one per
    /// scored sample. With --sync, --recalibrate or --online-feedback: the adapted model's
    /// answers on exactly the samples it scored (the takes used to adapt left out); with more
    /// than one adaptation, one file each, named FILE's stem + .sync-K / .recalibrate-K /
    /// .online-feedback-P + its extension.
    #[arg(long)]
    pub responses: Option<PathBuf>,
    /// Write the events the console's recognizer fires on each scored sample, replayed alone:
    /// {"<user>": {"<split>": {"idx_N": [{"gesture": "waveIn", "point": P}, ...]}}}, P the
    /// 1-based point at which it fired (decided from points up to P), in --responses' nesting
    /// and with the same files per adaptation. Where the profile (or the adapted one: a
    /// recalibration refits it on its takes) has an onset model, its decider fires first and
    /// the window recognizer corrects, as in the console.
    #[arg(long)]
    pub events: Option<PathBuf>,
    /// Time point of each window in the responses and the recognition score.
    #[arg(long, value_enum, default_value = "first")]
    pub time_point: TimePoint,
    /// Print the results as JSON.
    #[arg(long)]
    pub json: bool,
    /// Draw the confusion matrix (all users) to this SVG file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Draw the training curves (--train-each) to this SVG file.
    #[arg(long)]
    pub curves: Option<PathBuf>,
    /// Users trained at once with --train-each (default: one per core). Each trains on one
    /// thread; results do not depend on this.
    #[arg(long)]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub day: DayArgs,
    /// With --train-each: the on-site flow. For each recording session, train on its first K
    /// takes of each gesture (and K rest chunks) and score the rest of that session; sessions
    /// come from FOLDER.recording-sessions.json beside the files' folder, else the file's own
    /// splits are the session (the first K of trainingSamples, all testingSamples scored).
    /// --responses then holds only the scored takes, each under its split and key in the file.
    /// With --base DIR: per session the base is recalibrated on those K takes instead (and,
    /// with --sync N, only turned by the first N waveOut takes), the same takes scored.
    #[arg(long, value_name = "K", requires = "train_each")]
    pub within_session: Option<usize>,
}

/// `myopilot session …`
#[derive(Subcommand)]
pub enum SessionCommand {
    /// Duration, rates measured from timestamps, gaps and record counts of a session file.
    Info {
        /// The session file (.jsonl).
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// `myopilot import …`
#[derive(Subcommand)]
pub enum ImportCommand {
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
        #[arg(long, value_enum, ignore_case = true, default_value = "testing")]
        split: Split,
        /// With --join: samples of each gesture (at least 1).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
        per_gesture: u64,
        /// With --join: a note for the header (e.g. the data's licence line).
        #[arg(long)]
        note: Option<String>,
    },
}

/// `myopilot export …`
#[derive(Subcommand)]
pub enum ExportCommand {
    /// Session files (or folders of them) → one EPN per-user JSON file.
    Epn {
        /// Session files, or folders whose *.jsonl sessions are all exported.
        inputs: Vec<PathBuf>,
        /// The EPN JSON file to write (atomically: a failure leaves no file, or the old one);
        /// an existing one needs --force.
        #[arg(long)]
        out: PathBuf,
        /// userInfo.name to write (default: the sessions' user).
        #[arg(long)]
        user: Option<String>,
        /// Replace --out FILE if it exists.
        #[arg(long)]
        force: bool,
    },
}

/// Arguments of `features`.
#[derive(Args)]
pub struct FeaturesArgs {
    /// An EPN user JSON file or a session file (.jsonl).
    pub file: PathBuf,
    /// For EPN files: the sample key (idx_N or sampleN), optionally SPLIT/KEY with SPLIT one of
    /// training, testing, sync; a plain key is looked up in that order.
    #[arg(long)]
    pub sample: Option<String>,
    /// Which window, 0-based: window K covers frames 40K .. 40K+299 (with the default stride).
    #[arg(long)]
    pub window: usize,
    /// Pad the end with zero frames to ceil(N/stride) windows, as EPN's DQN code does.
    #[arg(long)]
    pub pad: bool,
    /// Channels in the observation.
    #[arg(long, value_enum, default_value = "emg-imu")]
    pub channels: ChannelSet,
    /// Window length in frames.
    #[arg(long, default_value_t = 300)]
    pub window_len: usize,
    /// Stride between windows in frames.
    #[arg(long, default_value_t = 40)]
    pub stride: usize,
    /// Print JSON (shape, layout, data nested frequency → time → channel) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `--platform NAME`: the names of the platform registry, each with what it is as its help.
fn platform_parser() -> impl clap::builder::TypedValueParser<Value = PlatformKind> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    let values = SHIPPED.entries().iter().map(|e| {
        let about = if e.radio {
            format!("{} (needs --port)", e.about)
        } else {
            e.about.to_string()
        };
        PossibleValue::new(e.name).help(about)
    });
    PossibleValuesParser::new(values).try_map(|name| {
        SHIPPED
            .find(&name)
            .ok_or_else(|| format!("`{name}`: not a platform ({})", SHIPPED.names(|_| true)))
    })
}

/// Options of the console (the bare `myopilot`).
#[derive(Args, Clone)]
pub struct ConsoleArgs {
    /// Source: `demo` (bundled, default), `replay FILE`, `myo`, or `synthetic` (a practice
    /// armband that follows calibration cues).
    #[arg(long, num_args = 1..=2, value_names = ["KIND", "FILE"])]
    pub source: Vec<String>,
    /// Replay speed, 0.25 to 8 (--source replay; default 1).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Armband to pick by MAC or name (--source myo).
    #[arg(long)]
    pub device: Option<String>,
    /// Profile: a name under profiles/ or a folder (default: the bundled demo profile).
    #[arg(long)]
    pub profile: Option<String>,
    /// What the gestures drive.
    #[arg(long, default_value = "heli-sim", value_parser = platform_parser())]
    pub platform: PlatformKind,
    /// The XBee radio (heli-xbee).
    #[command(flatten)]
    pub radio: RadioArgs,
    /// A keymap file laid over keymaps/default.toml.
    #[arg(long)]
    pub keymap: Option<PathBuf>,
    /// Record the session to this file from the start.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Vibrate the armband briefly on every gesture that is applied (--source myo).
    #[arg(long)]
    pub vibrate: bool,
}

/// `myopilot script FILE [--update]`.
#[derive(Args)]
pub struct ScriptArgs {
    /// The script file.
    pub file: PathBuf,
    /// Store the screens as the snapshots instead of comparing with them: insta's files beside
    /// the script, snapshots/STEM-NAME.snap, the ones `cargo test` compares.
    #[arg(long)]
    pub update: bool,
    #[command(flatten)]
    pub console: ConsoleArgs,
}

/// Arguments of `devices`.
#[derive(Args)]
pub struct DevicesArgs {
    /// How long to scan, seconds.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
}

/// Arguments of `record`.
#[derive(Args)]
pub struct RecordArgs {
    /// The new session file (never overwritten), e.g. sessions/alice-2026-12-13.jsonl.
    #[arg(long)]
    pub out: PathBuf,
    /// The armband to use, by MAC or name (when several are in range).
    #[arg(long)]
    pub device: Option<String>,
    /// Stop after this many seconds of data (default: at Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The user (profile name) written in the session header.
    #[arg(long)]
    pub user: Option<String>,
}

/// `myopilot myo …`
#[derive(Subcommand)]
pub enum MyoCommand {
    /// Decode captured bytes of one characteristic (hex), e.g. from another tool's capture.
    Decode(DecodeArgs),
}

/// Arguments of `myo decode`.
#[derive(Args)]
pub struct DecodeArgs {
    /// Characteristic: emg (16 bytes, two frames), imu (20), battery (1), firmware (8), info
    /// (20), classifier (3 or 6), motion (3).
    #[arg(long, value_enum)]
    pub kind: CharKind,
    /// The bytes, hex (spaces and colons allowed).
    pub hex: Vec<String>,
}

/// `myopilot sim …`
#[derive(Subcommand)]
pub enum SimCommand {
    /// Fly the simulated helicopter from a control script; print each setpoint step's settling
    /// time and overshoot and the MSE of the error norm (paper eq. 17).
    Heli(SimHeliArgs),
    /// Run the simulated UR5: the paper's square-path painting task on the wall; print the
    /// position-error MSE, the orientation settling time and overshoot after the preset change.
    Ur5(SimUr5Args),
}

/// Arguments of `sim ur5`.
#[derive(Args)]
pub struct SimUr5Args {
    /// The task (square: the paper's square path on the Y–Z wall).
    #[arg(long, default_value = "square")]
    pub task: String,
    /// A control script instead of the built-in square task's stream.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Draw the errors over time and the painted Y–Z path to this SVG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `sim heli`.
#[derive(Args)]
pub struct SimHeliArgs {
    /// Control script (timed gestures / IMU; format in docs/ARCHITECTURE.md).
    #[arg(long)]
    pub script: PathBuf,
    /// Rig file ([model] and [controller] tables; default: docs/heli-rig.toml's values).
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Keep the travel integral on everywhere (no PD-PID band), for comparison.
    #[arg(long)]
    pub plain_pid: bool,
    /// Draw angles against setpoints and the error norm to this SVG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `heli-sim`.
#[derive(Args)]
pub struct HeliSimArgs {
    /// The radio (or pseudo-terminal) it serves; --tx64: the request type the console sends
    /// (decides the receive frames sent back).
    #[command(flatten)]
    pub radio: RadioArgs,
    /// Rig file.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
}

/// The XBee radio's settings, spelled the same by every command that opens a radio (the
/// console with heli-xbee, `heli-sim`, `link monitor`); `commands::platform` turns them into
/// a [`myopilot::platform::link::LinkConfig`] in one place.
#[derive(Args, Clone, Default)]
pub struct RadioArgs {
    /// Serial device: the XBee radio's port, or one end of a pseudo-terminal pair / null-modem
    /// cable.
    #[arg(long)]
    pub port: Option<String>,
    /// Baud rate of the radio (default 9600).
    #[arg(long)]
    pub baud: Option<u32>,
    /// AP mode, frame type and destination.
    #[command(flatten)]
    pub framing: FramingArgs,
}

/// How the radio frames what it sends: the part of [`RadioArgs`] that `link frame` takes
/// without a port.
#[derive(Args, Clone, Default)]
pub struct FramingArgs {
    /// The radio's AP mode: 0 transparent, 1 API, 2 escaped API (default 0; `link frame`: 1,
    /// since a frame is built in an API mode).
    // `--mode api1|api2`: `link frame`'s old spelling, still taken (ApiMode's value aliases).
    #[arg(long, value_enum, alias = "mode")]
    pub api: Option<ApiMode>,
    /// Use legacy 0x00 TX64 frames (802.15.4 modules) instead of 0x10.
    #[arg(long)]
    pub tx64: bool,
    /// The old spellings `--frame tx|tx64` (heli-sim) and `--type tx|tx64` (link frame).
    #[arg(long, value_enum, alias = "type", hide = true, conflicts_with = "tx64")]
    pub frame: Option<TxFrame>,
    /// Destination radio's 64-bit address, hex (API modes; default 0; FFFF = broadcast).
    #[arg(long)]
    pub dest: Option<String>,
}

/// `myopilot ur5 …`
#[derive(Subcommand)]
pub enum Ur5Command {
    /// Forward kinematics and the geometric Jacobian of a joint vector (UR's DH table), for
    /// checking against other tools.
    Fk(FkArgs),
}

/// Arguments of `ur5 fk`.
#[derive(Args)]
pub struct FkArgs {
    /// Six joint angles in radians, comma-separated (e.g. 0,-1.57,0,0,0,0).
    #[arg(long, allow_hyphen_values = true)]
    pub q: String,
    /// Print JSON (pose 4×4 and Jacobian 6×6, row-major).
    #[arg(long)]
    pub json: bool,
}

/// `myopilot link …`
#[derive(Subcommand)]
pub enum LinkCommand {
    /// Print the exact bytes of one XBee transmit frame (for setting up and checking radios).
    Frame(FrameArgs),
    /// Open a serial port and print the decoded traffic (frames, protocol lines, errors).
    Monitor(MonitorArgs),
}

/// Arguments of `link frame`.
#[derive(Args)]
pub struct FrameArgs {
    /// The frame's API mode (1 or 2), type and destination.
    #[command(flatten)]
    pub framing: FramingArgs,
    /// Frame id (0: no status frame).
    #[arg(long, default_value_t = 1)]
    pub frame_id: u8,
    /// RF payload text (use \n for a newline).
    #[arg(long)]
    pub payload: String,
}

/// Arguments of `link monitor`.
#[derive(Args)]
pub struct MonitorArgs {
    /// The port and how to read it (--tx64 and --dest are refused: it reads every frame type).
    #[command(flatten)]
    pub radio: RadioArgs,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
}

/// Adaptation options of `eval --train-each`.
#[derive(Args, Clone, Default)]
pub struct DayArgs {
    /// Rotation correction from the first K waveOut takes of each user's testing session
    /// (those takes are left out of scoring).
    #[arg(long)]
    pub sync: Option<usize>,
    /// Recalibration from the first K testing takes of each gesture (left out of scoring);
    /// several values give one table each, e.g. `--recalibrate 0,1,2,3`.
    #[arg(long, value_delimiter = ',')]
    pub recalibrate: Vec<usize>,
    /// Replay each testing session in order with the operator's feedback simulated from
    /// groundTruth on this fraction of samples (0..1); compare with the frozen model.
    #[arg(long)]
    pub online_feedback: Option<f64>,
    /// With --base or --general: fine-tune the given model on each user's own trainingSamples
    /// (their earlier sessions, turned to it by their waveOut takes) and score it frozen on the
    /// testingSamples, as a per-user model is scored: no take of the new session used.
    #[arg(long)]
    pub own_sessions: bool,
    /// Also try the armband worn reversed when estimating the rotation.
    #[arg(long)]
    pub allow_reversed: bool,
    /// Keep each user's base model (trained on trainingSamples) in DIR/<user>/ and reuse it on
    /// later runs: adaptation runs then take seconds.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Draw the running accuracy of --online-feedback (frozen vs adapted, all users) here.
    #[arg(long)]
    pub plot_online: Option<PathBuf>,
    /// With --base or --general: a recalibration fine-tunes the given model for N passes
    /// over the takes (default 4, as the console's quick calibration).
    #[arg(long)]
    pub fine_tune_epochs: Option<usize>,
    /// With --base or --general: the fine-tune's Adam learning rate (default 1e-3, as the
    /// console's quick calibration).
    #[arg(long)]
    pub fine_tune_learning_rate: Option<f64>,
}

impl DayArgs {
    /// How a recalibration fine-tunes a given base: as the console's quick calibration
    /// fine-tunes the general model (`Recalibration::from_general`), with these flags' values.
    pub fn fine_tune(&self) -> myopilot::hgr::adapt::Recalibration {
        let default = myopilot::hgr::adapt::Recalibration::from_general();
        myopilot::hgr::adapt::Recalibration {
            epochs: self.fine_tune_epochs.unwrap_or(default.epochs),
            learning_rate: self
                .fine_tune_learning_rate
                .unwrap_or(default.learning_rate),
            ..default
        }
    }
}

#[cfg(test)]
mod tests;
