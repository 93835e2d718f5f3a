//! The console on the command line: the bare `myopilot` (and its options) and `myopilot script`.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use myopilot::console::script::run_script;
use myopilot::console::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::platform::link::{LinkConfig, TxFrame};
use myopilot::platform::xbee::ApiMode;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Platform choices.
#[derive(Clone, Copy, ValueEnum)]
pub enum PlatformArg {
    /// The built-in simulated helicopter.
    HeliSim,
    /// A helicopter over an XBee radio (needs --port).
    HeliXbee,
    /// The simulated UR5 painting arm.
    Ur5Sim,
}

/// Options of the console (the bare `myopilot`).
#[derive(Args, Clone)]
pub struct ConsoleArgs {
    /// Source: `demo` (bundled, default), `replay FILE`, `myo`, or `synthetic` (a practice
    /// armband that follows calibration cues).
    #[arg(long, num_args = 1..=2, value_names = ["KIND", "FILE"])]
    source: Vec<String>,
    /// Replay speed, 0.25 to 8.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Armband to pick by MAC or name (--source myo).
    #[arg(long)]
    device: Option<String>,
    /// Profile: a name under profiles/ or a folder (default: the bundled demo profile).
    #[arg(long)]
    profile: Option<String>,
    /// What the gestures drive.
    #[arg(long, value_enum, default_value = "heli-sim")]
    platform: PlatformArg,
    /// Serial port of the XBee radio (heli-xbee).
    #[arg(long)]
    port: Option<String>,
    /// Baud rate of the radio.
    #[arg(long, default_value_t = 9600)]
    baud: u32,
    /// The radio's AP mode: 0 transparent, 1 API, 2 escaped API.
    #[arg(long, default_value_t = 0)]
    api: u8,
    /// Use legacy 0x00 TX64 frames (802.15.4 modules) instead of 0x10.
    #[arg(long)]
    tx64: bool,
    /// Destination radio's 64-bit address, hex (API modes).
    #[arg(long, default_value = "0")]
    dest: String,
    /// A keymap file laid over keymaps/default.toml.
    #[arg(long)]
    keymap: Option<PathBuf>,
    /// Record the session to this file from the start.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Vibrate the armband briefly on every gesture that is applied (--source myo).
    #[arg(long)]
    vibrate: bool,
}

fn options(args: &ConsoleArgs) -> Result<ConsoleOptions> {
    let mut o = ConsoleOptions::demo();
    o.source = match args.source.first().map(String::as_str) {
        None | Some("demo") => SourceSpec::Demo,
        Some("replay") => {
            let Some(file) = args.source.get(1) else {
                bail!("--source replay needs a session FILE");
            };
            SourceSpec::Replay {
                path: file.into(),
                speed: args.speed,
            }
        }
        Some("myo") => SourceSpec::Myo {
            device: args.device.clone(),
        },
        Some("synthetic") => SourceSpec::Synthetic { seed: 1 },
        Some(other) => bail!("--source {other}: demo, replay FILE, myo or synthetic"),
    };
    o.profile = args.profile.clone();
    o.keymap = args.keymap.clone();
    o.record = args.record.clone();
    o.device = args.device.clone();
    o.vibrate_on_gesture = args.vibrate;
    o.platform = match args.platform {
        PlatformArg::HeliSim => PlatformSpec::HeliSim,
        PlatformArg::Ur5Sim => PlatformSpec::Ur5Sim,
        PlatformArg::HeliXbee => {
            let Some(port) = &args.port else {
                bail!("--platform heli-xbee needs --port PATH (the XBee radio's serial port)");
            };
            let mut l = LinkConfig::new(port);
            l.baud = args.baud;
            l.mode = ApiMode::from_ap(args.api).context("--api: 0, 1 or 2")?;
            l.frame = if args.tx64 {
                TxFrame::Tx64
            } else {
                TxFrame::Transmit
            };
            l.dest64 = u64::from_str_radix(args.dest.trim_start_matches("0x"), 16)
                .with_context(|| format!("--dest {}: a hex 64-bit address", args.dest))?;
            PlatformSpec::HeliXbee(l)
        }
    };
    // A heli-xbee console can still switch to the simulation and back.
    Ok(o)
}

fn log_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_STATE_HOME")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))
        .unwrap_or_else(std::env::temp_dir);
    let dir = base.join("myopilot");
    std::fs::create_dir_all(&dir).ok()?;
    Some(dir.join("myopilot.log"))
}

/// The console in this terminal (or, with no terminal, the pipeline summary).
pub fn console(
    out: &mut impl Write,
    args: &ConsoleArgs,
    fallback: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let opts = options(args)?;
    if !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
        eprintln!("myopilot: not a terminal, so no console: the pipeline summary of the bundled recording follows (run `myopilot` in a terminal for the console)");
        return fallback(out);
    }
    if let Some(path) = log_file() {
        if let Ok(file) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
        {
            let _ = tracing_subscriber::fmt()
                .with_writer(std::sync::Mutex::new(file))
                .with_ansi(false)
                .try_init();
        }
    }
    tracing::info!("console starting");
    let app = build(&opts)?;
    myopilot::console::terminal::run(app).context("terminal")?;
    Ok(())
}

/// `myopilot script FILE [--update]`.
#[derive(Args)]
pub struct ScriptArgs {
    /// The script file.
    file: PathBuf,
    /// Write the snapshots to FILE.snapshots/ instead of comparing with them.
    #[arg(long)]
    update: bool,
    #[command(flatten)]
    console: ConsoleArgs,
}

/// Run a script; compare or write its snapshots.
pub fn script(out: &mut impl Write, args: &ScriptArgs) -> Result<()> {
    let text =
        std::fs::read_to_string(&args.file).with_context(|| format!("{}", args.file.display()))?;
    let mut opts = options(&args.console)?;
    let dir = args.file.with_extension("snapshots");
    let scratch = std::env::temp_dir().join(format!("myopilot-script-{}", std::process::id()));
    opts.sessions_dir = scratch.join("sessions");
    opts.profiles_dir = scratch.join("profiles");
    let name = args.file.display().to_string();
    let mut app = myopilot::console::script::prepare(&text, &name, opts)?;
    let snaps = run_script(&mut app, &text, &args.file.display().to_string())?;
    let mut differs = 0;
    for s in &snaps {
        let path = dir.join(format!("{}.txt", s.name));
        if args.update {
            std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
            myopilot::session::write_atomically(&path, s.text.as_bytes())?;
            writeln!(out, "snapshot {}: written to {}", s.name, path.display())?;
        } else {
            match std::fs::read_to_string(&path) {
                Ok(old) if old == s.text => writeln!(out, "snapshot {}: same", s.name)?,
                Ok(_) => {
                    differs += 1;
                    writeln!(
                        out,
                        "snapshot {}: DIFFERS from {}; now:\n{}",
                        s.name,
                        path.display(),
                        s.text
                    )?;
                }
                Err(_) => writeln!(
                    out,
                    "snapshot {} (no stored copy; --update stores it):\n{}",
                    s.name, s.text
                )?,
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    if differs > 0 {
        bail!("{differs} snapshot(s) differ from {}", dir.display());
    }
    writeln!(
        out,
        "{}: {} snapshot(s), every expect held",
        args.file.display(),
        snaps.len()
    )?;
    Ok(())
}
