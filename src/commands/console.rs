//! The console on the command line: the bare `myopilot` (and its options) and `myopilot script`.

use crate::cli::{ConsoleArgs, ScriptArgs};
use anyhow::{bail, Context, Result};
use clap::{Args, FromArgMatches};
use myopilot::console::script::run_script;
use myopilot::console::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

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
                speed: args.speed.unwrap_or(1.0),
            }
        }
        Some("myo") => SourceSpec::Myo {
            device: args.device.clone(),
        },
        Some("synthetic") => SourceSpec::Synthetic { seed: 1 },
        Some(other) => bail!("--source {other}: demo, replay FILE, myo or synthetic"),
    };
    if args.source.len() > 1 && args.source.first().map(String::as_str) != Some("replay") {
        bail!(
            "--source {}: only replay takes a FILE",
            args.source.join(" ")
        );
    }
    if let Some(speed) = args.speed {
        if !matches!(o.source, SourceSpec::Replay { .. }) {
            bail!("--speed {speed} needs --source replay FILE (it is the replay's speed)");
        }
        if !(speed.is_finite() && (0.25..=8.0).contains(&speed)) {
            bail!("--speed {speed}: the replay's speed is 0.25 to 8");
        }
    }
    o.profile = args.profile.clone();
    o.keymap = args.keymap.clone();
    if let Some(r) = args.record.as_ref().filter(|r| r.exists()) {
        bail!(
            "--record {}: exists already; a recording never overwrites a file (choose another)",
            r.display()
        );
    }
    o.record = args.record.clone();
    o.device = args.device.clone();
    o.vibrate_on_gesture = args.vibrate;
    let kind = args.platform;
    o.platform = match kind.radio {
        false => {
            if let Some(name) = args.radio.given().first() {
                let radios = o.platforms.names(|e| e.radio);
                bail!("--{name} is a setting of the radio: it needs --platform {radios}");
            }
            PlatformSpec::of(kind)
        }
        true => PlatformSpec::over(
            kind,
            args.radio
                .link_config(&format!("--platform {}", kind.name))?,
        ),
    };
    // A heli-xbee console can still switch to the simulation and back.
    Ok(o)
}

fn log_file() -> Option<PathBuf> {
    let dir = myopilot::dirs::state_dir().unwrap_or_else(|| std::env::temp_dir().join("myopilot"));
    std::fs::create_dir_all(&dir).ok()?;
    Some(dir.join("myopilot.log"))
}

/// The ids of the console options given on the command line in `m` (a command's matches
/// whose arguments flatten [`ConsoleArgs`]), in the order [`ConsoleArgs`] declares them.
pub fn given(m: &clap::ArgMatches) -> Vec<String> {
    console_command()
        .get_arguments()
        .map(|a| a.get_id().as_str().to_string())
        .filter(|id| {
            m.try_contains_id(id).unwrap_or(false)
                && m.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
        })
        .collect()
}

/// The console's options alone, as clap sees them.
fn console_command() -> clap::Command {
    ConsoleArgs::augment_args(clap::Command::new("console"))
}

/// `script`'s console options: those given after `script FILE` (in `own`) and those given
/// before the command (in `top`, as in `myopilot --keymap F script FILE`), read by clap as one
/// line, so every option is taken the same way wherever it stands. (Not `global = true`: a
/// global option reaches every command, and `--profile`, `--device`, `--port` … mean other
/// things there.) One option given in both places is refused rather than one dropped.
pub fn script_options(top: &clap::ArgMatches, own: &clap::ArgMatches) -> Result<ConsoleArgs> {
    let (top_given, own_given) = (given(top), given(own));
    let mut line: Vec<OsString> = Vec::new();
    for arg in console_command().get_arguments() {
        let id = arg.get_id().as_str();
        let m = match (
            top_given.iter().any(|g| g == id),
            own_given.iter().any(|g| g == id),
        ) {
            (true, true) => bail!("--{id} is given both before and after `script`: give it once"),
            (true, false) => top,
            (false, true) => own,
            (false, false) => continue,
        };
        let long = format!("--{}", arg.get_long().unwrap_or(id));
        let values: Vec<OsString> = match arg.get_action().takes_values() {
            true => m
                .get_raw(id)
                .into_iter()
                .flatten()
                .map(Into::into)
                .collect(),
            false => Vec::new(),
        };
        if let [one] = values.as_slice() {
            // `--speed=-1`: a value that starts with a dash stays a value.
            let mut joined = OsString::from(format!("{long}="));
            joined.push(one);
            line.push(joined);
        } else {
            line.push(long.into());
            line.extend(values);
        }
    }
    let m = console_command()
        .no_binary_name(true)
        .try_get_matches_from(line)?;
    Ok(ConsoleArgs::from_arg_matches(&m)?)
}

/// Everything [`build`] checks (the keymap, the session and its labels, the profile), without
/// what it would start: no Bluetooth, no radio, no recording file.
fn check(opts: &ConsoleOptions) -> Result<()> {
    let mut dry = opts.clone();
    if matches!(dry.source, SourceSpec::Myo { .. }) {
        dry.source = SourceSpec::Demo;
    }
    if dry.platform.kind.radio {
        dry.platform = PlatformSpec::of(dry.platforms.default_kind());
    }
    dry.record = None;
    drop(build(&dry)?);
    Ok(())
}

/// The console in this terminal. With no terminal the options are still checked (a bad one is
/// the same one-line error either way); with none given, the pipeline summary of the bundled
/// recording follows, and with some given, a one-line refusal (they cannot be honoured).
pub fn console(
    out: &mut impl Write,
    args: &ConsoleArgs,
    given: &[String],
    fallback: impl FnOnce(&mut dyn Write) -> Result<()>,
) -> Result<()> {
    let opts = options(args)?;
    if !(std::io::stdout().is_terminal() && std::io::stdin().is_terminal()) {
        check(&opts)?;
        if !given.is_empty() {
            let named: Vec<String> = given.iter().map(|id| format!("--{id}")).collect();
            bail!(
                "the console needs a terminal (stdin and stdout are not one here); {} checked and nothing started",
                named.join(" ")
            );
        }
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

/// Where a script's snapshot `name` is stored: insta's file, as tests/console_scripts.rs
/// names it (`tests/scripts/snapshots/default-start-help.snap` for `snapshot help` in
/// `tests/scripts/default-start.script`).
pub fn snapshot_path(script: &Path, name: &str) -> PathBuf {
    let stem = script
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    script
        .parent()
        .unwrap_or(Path::new(""))
        .join("snapshots")
        .join(format!("{stem}-{name}.snap"))
}

/// A stored snapshot's screen: the file after insta's `---` … `---` header.
fn snapshot_body(stored: &str) -> &str {
    let mut rest = stored;
    if let Some(after) = rest.strip_prefix("---\n") {
        rest = after;
        loop {
            let (line, next) = rest.split_once('\n').unwrap_or((rest, ""));
            rest = next;
            if line.trim_end() == "---" || next.is_empty() {
                break;
            }
        }
    }
    rest
}

/// The header insta writes for a snapshot of `script` (its `source:` and `description:`), as
/// tests/console_scripts.rs would for a script under tests/scripts/.
fn snapshot_header(script: &Path, name: &str) -> String {
    let in_tests = script
        .canonicalize()
        .ok()
        .and_then(|p| p.parent().map(|d| d.ends_with("tests/scripts")))
        .unwrap_or(false);
    let (source, shown) = match script.file_name() {
        Some(f) if in_tests => (
            "tests/console_scripts.rs".to_string(),
            format!("tests/scripts/{}", f.to_string_lossy()),
        ),
        _ => ("myopilot script".to_string(), script.display().to_string()),
    };
    let description =
        serde_json::to_string(&format!("{shown}: snapshot {name}")).unwrap_or_default();
    format!("---\nsource: {source}\ndescription: {description}\n---\n")
}

/// Run a script; compare its snapshots with the stored ones, or store them (`--update`).
pub fn script(out: &mut impl Write, args: &ScriptArgs) -> Result<()> {
    let text =
        std::fs::read_to_string(&args.file).with_context(|| format!("{}", args.file.display()))?;
    let mut opts = options(&args.console)?;
    let scratch = std::env::temp_dir().join(format!("myopilot-script-{}", std::process::id()));
    opts.sessions_dir = scratch.join("sessions");
    opts.profiles_dir = scratch.join("profiles");
    let name = args.file.display().to_string();
    let prepared = myopilot::console::script::prepare(&text, &name, opts);
    let snaps = prepared.and_then(|mut app| run_script(&mut app, &text, &name));
    let _ = std::fs::remove_dir_all(&scratch);
    let snaps = snaps?;
    let (mut differs, mut missing) = (0, 0);
    for s in &snaps {
        let path = snapshot_path(&args.file, &s.name);
        // insta compares without trailing whitespace, and writes one newline after.
        let screen = s.text.trim_end();
        let stored = std::fs::read_to_string(&path);
        if args.update {
            let header = match &stored {
                Ok(old) if old.starts_with("---\n") => {
                    old[..old.len() - snapshot_body(old).len()].to_string()
                }
                _ => snapshot_header(&args.file, &s.name),
            };
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
            }
            myopilot::session::write_atomically(&path, format!("{header}{screen}\n").as_bytes())?;
            // A pending review of this snapshot (cargo insta) is answered by this one.
            let _ = std::fs::remove_file(path.with_extension("snap.new"));
            writeln!(out, "snapshot {}: stored in {}", s.name, path.display())?;
            continue;
        }
        match stored {
            Ok(old) if snapshot_body(&old).trim_end().replace("\r\n", "\n") == screen => {
                writeln!(out, "snapshot {}: same as {}", s.name, path.display())?
            }
            Ok(old) => {
                differs += 1;
                writeln!(
                    out,
                    "snapshot {} (line {}): DIFFERS from {} (- stored, + now):\n{}",
                    s.name,
                    s.line,
                    path.display(),
                    myopilot::console::script::screen_diff(
                        snapshot_body(&old).replace("\r\n", "\n").trim_end(),
                        screen
                    )
                    .trim_end()
                )?;
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                missing += 1;
                writeln!(
                    out,
                    "snapshot {}: no stored copy at {} (--update stores it); now:\n{}",
                    s.name,
                    path.display(),
                    s.text
                )?
            }
            Err(e) => bail!("{}: {e}", path.display()),
        }
    }
    if differs > 0 {
        bail!(
            "{}: {differs} snapshot(s) differ from the stored ones (--update stores these)",
            args.file.display()
        );
    }
    writeln!(
        out,
        "{}: {} snapshot(s){}, every expect held",
        args.file.display(),
        snaps.len(),
        match (args.update, missing) {
            (true, _) => " stored".to_string(),
            (false, 0) => " same as stored".to_string(),
            (false, n) => format!(", {n} not stored yet"),
        }
    )?;
    Ok(())
}
