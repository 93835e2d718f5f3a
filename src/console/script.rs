//! Scripted runs of the console: a small text format run headless against ratatui's
//! `TestBackend` on simulated time, so the same script gives the same screens byte for byte.
//!
//! ```text
//! # a comment
//! source synthetic     # before the first step: demo (default), synthetic, replay FILE, or
//!                      # replay-copy FILE (a copy in the sessions folder, to annotate safely)
//! platform ur5-sim     # before the first step: heli-sim (default), ur5-sim, or any platform
//!                      # of the registry that needs no radio
//! size 120 40          # terminal size (before the first step; default 120×40)
//! key space            # one key, keymap syntax (q, ctrl-c, enter, left, f2, …)
//! type anna            # each character as a key press; any text: to the end of the line
//! type "two words"     # or quoted
//! wait 2.5             # let 2.5 s of simulated time pass (10 ms steps)
//! snapshot start       # record the screen under this name (each name once)
//! expect ARMED         # the screen must contain this text
//! resize 100 30        # change the terminal size
//! ```
//! `myopilot script FILE [--update]` runs one and prints the rows of a snapshot that changed;
//! `cargo test` runs every `tests/scripts/*.script` and compares each snapshot with its stored
//! copy (insta). The live network's figures (Q-values, their bars, the confidence) are masked in
//! scripted runs: their last digits depend on the CPU's float path.

use super::app::App;
use super::draw::draw;
use super::keymap::Key;
use super::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use crate::control::script::at_line;
use ratatui::backend::TestBackend;
use ratatui::Terminal;

/// Simulated time per step of `wait`, seconds.
pub const STEP_S: f64 = 0.01;

/// A script line that cannot run, or an `expect` that failed.
#[derive(Debug, thiserror::Error)]
#[error("{name}{}: {message}", at_line(*.line))]
pub struct ScriptError {
    /// The script's name.
    pub name: String,
    /// 1-based line; 0 when no line applies (the console could not be built from the command
    /// line's options), and none is shown.
    pub line: usize,
    /// What went wrong.
    pub message: String,
}

/// One recorded screen.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Its name.
    pub name: String,
    /// The script's line (1-based) that took it.
    pub line: usize,
    /// The screen, one line per row, trailing spaces removed.
    pub text: String,
}

/// The rows of `new` that differ from `old` (two screens, one line per row), each as
/// `row N` with the old and the new line, insta-style (`-` old, `+` new); empty when they are
/// the same. Rows only one of them has count as changed.
pub fn screen_diff(old: &str, new: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let mut out = String::new();
    for row in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(row).copied(), b.get(row).copied());
        if x.map(str::trim_end) != y.map(str::trim_end) {
            out.push_str(&format!(
                "  row {}
",
                row + 1
            ));
            if let Some(x) = x {
                out.push_str(&format!(
                    "  - {x}
"
                ));
            }
            if let Some(y) = y {
                out.push_str(&format!(
                    "  + {y}
"
                ));
            }
        }
    }
    out
}

/// The screen of a terminal as text.
pub fn screen_text(terminal: &Terminal<TestBackend>) -> String {
    let buf = terminal.backend().buffer();
    let area = buf.area;
    let mut out = String::new();
    for y in 0..area.height {
        let mut row = String::new();
        for x in 0..area.width {
            row.push_str(buf[(x, y)].symbol());
        }
        out.push_str(row.trim_end());
        out.push('\n');
    }
    out
}

/// Build the console a script runs on: `base` with the script's `source` line applied and
/// [`ConsoleOptions::scripted`].
pub fn prepare(text: &str, name: &str, base: ConsoleOptions) -> Result<App, ScriptError> {
    let mut options = base.scripted();
    let mut source_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("size ") {
            continue;
        }
        if let Some(arg) = line.strip_prefix("platform ") {
            // A scripted run has no radio: only the platforms that need none.
            let platforms = options.platforms;
            options.platform = match platforms.find(arg.trim()).filter(|k| !k.radio) {
                Some(kind) => PlatformSpec::of(kind),
                None => {
                    return Err(ScriptError {
                        name: name.to_string(),
                        line: i + 1,
                        message: format!(
                            "`{}`: platform {}",
                            arg.trim(),
                            platforms.names(|e| !e.radio)
                        ),
                    })
                }
            };
            continue;
        }
        let Some(arg) = line.strip_prefix("source ") else {
            break;
        };
        let words: Vec<&str> = arg.split_whitespace().collect();
        source_line = i + 1;
        options.source = match words[..] {
            ["demo"] => SourceSpec::Demo,
            ["synthetic"] => SourceSpec::Synthetic { seed: 1 },
            ["replay", file] => SourceSpec::Replay {
                path: file.into(),
                speed: 1.0,
            },
            ["replay-copy", file] => {
                let from = std::path::Path::new(file);
                let copy = copy_session(from, &options.sessions_dir).map_err(|m| ScriptError {
                    name: name.to_string(),
                    line: i + 1,
                    message: m,
                })?;
                SourceSpec::Replay {
                    path: copy,
                    speed: 1.0,
                }
            }
            _ => {
                return Err(ScriptError {
                    name: name.to_string(),
                    line: i + 1,
                    message: format!(
                        "`{arg}`: source demo | synthetic | replay FILE | replay-copy FILE"
                    ),
                })
            }
        };
    }
    build(&options).map_err(|e| {
        let message = e.to_string();
        // A session the script's `source` line names is that line's error; anything else
        // (the profile, the keymap) comes from the command line and has no line.
        let from_source = match &options.source {
            SourceSpec::Replay { path, .. } => message.contains(&path.display().to_string()),
            _ => false,
        };
        ScriptError {
            name: name.to_string(),
            line: if from_source { source_line } else { 0 },
            message,
        }
    })
}

/// Copy a session (and its labels) into `dir`, replacing an earlier copy; returns the copy.
fn copy_session(
    from: &std::path::Path,
    dir: &std::path::Path,
) -> Result<std::path::PathBuf, String> {
    let file = from
        .file_name()
        .ok_or_else(|| format!("{}: not a file", from.display()))?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let to = dir.join(file);
    std::fs::copy(from, &to).map_err(|e| format!("{}: {e}", from.display()))?;
    let labels = crate::session::labels_path(from);
    let to_labels = crate::session::labels_path(&to);
    if labels.is_file() {
        std::fs::copy(&labels, &to_labels).map_err(|e| format!("{}: {e}", labels.display()))?;
    } else {
        let _ = std::fs::remove_file(&to_labels);
    }
    Ok(to)
}

/// Run `text` (named `name` in errors) on `app`; returns the snapshots in order.
pub fn run_script(app: &mut App, text: &str, name: &str) -> Result<Vec<Snapshot>, ScriptError> {
    let err = |line: usize, message: String| ScriptError {
        name: name.to_string(),
        line,
        message,
    };
    let mut size = (120u16, 40u16);
    let mut terminal: Option<Terminal<TestBackend>> = None;
    let mut snapshots = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (cmd, arg) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let arg = arg.trim();
        let parse_size = |arg: &str| -> Result<(u16, u16), ScriptError> {
            let v: Vec<u16> = arg
                .split_whitespace()
                .map(|w| w.parse::<u16>())
                .collect::<Result<_, _>>()
                .map_err(|_| err(line_no, format!("`{arg}`: a size is two numbers, W H")))?;
            match v[..] {
                [w, h] if (10..=500).contains(&w) && (5..=300).contains(&h) => Ok((w, h)),
                _ => Err(err(
                    line_no,
                    format!("`{arg}`: a size is W H, 10..500 × 5..300"),
                )),
            }
        };
        if cmd == "source" || cmd == "platform" {
            if terminal.is_some() {
                return Err(err(
                    line_no,
                    format!("`{cmd}` must come before the first step"),
                ));
            }
            continue;
        }
        if cmd == "size" {
            if terminal.is_some() {
                return Err(err(
                    line_no,
                    "`size` must come before the first step (use resize)".into(),
                ));
            }
            size = parse_size(arg)?;
            continue;
        }
        let term = match &mut terminal {
            Some(t) => t,
            None => {
                let t = Terminal::new(TestBackend::new(size.0, size.1))
                    .map_err(|e| err(line_no, e.to_string()))?;
                app.resize(size.0, size.1);
                terminal.insert(t)
            }
        };
        match cmd {
            "key" => {
                let key = Key::parse(arg).map_err(|m| err(line_no, m))?;
                app.handle_key(key.to_event());
            }
            "type" => {
                // Any text: quoted ("two words", spaces kept at the ends) or to the end of
                // the line. Each character is one key press, as a terminal delivers it.
                let text = match arg.strip_prefix('"').and_then(|a| a.strip_suffix('"')) {
                    Some(inner) => inner,
                    None => arg,
                };
                for c in text.chars() {
                    app.handle_key(crossterm::event::KeyEvent::new(
                        crossterm::event::KeyCode::Char(c),
                        crossterm::event::KeyModifiers::NONE,
                    ));
                }
            }
            "wait" => {
                let s = arg.trim_end_matches('s');
                let secs: f64 = match s.parse::<f64>() {
                    Ok(v) if v.is_finite() && (0.0..=3600.0).contains(&v) => v,
                    _ => {
                        return Err(err(
                            line_no,
                            format!("`{arg}`: wait takes seconds, 0..3600"),
                        ))
                    }
                };
                let steps = (secs / STEP_S).round() as u64;
                for _ in 0..steps {
                    app.advance(STEP_S);
                }
            }
            "resize" => {
                let (w, h) = parse_size(arg)?;
                term.backend_mut().resize(w, h);
                term.resize(ratatui::layout::Rect::new(0, 0, w, h))
                    .map_err(|e| err(line_no, e.to_string()))?;
                app.resize(w, h);
            }
            "snapshot" => {
                if arg.is_empty()
                    || !arg
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
                {
                    return Err(err(
                        line_no,
                        format!("`{arg}`: a snapshot name is letters, digits, - or _"),
                    ));
                }
                if let Some(taken) = snapshots.iter().find(|s: &&Snapshot| s.name == arg) {
                    return Err(err(
                        line_no,
                        format!(
                            "`snapshot {arg}`: line {} took that name already (each snapshot needs its own)",
                            taken.line
                        ),
                    ));
                }
                term.draw(|f| draw(app, f))
                    .map_err(|e| err(line_no, e.to_string()))?;
                snapshots.push(Snapshot {
                    name: arg.to_string(),
                    line: line_no,
                    text: screen_text(term),
                });
            }
            "expect" => {
                term.draw(|f| draw(app, f))
                    .map_err(|e| err(line_no, e.to_string()))?;
                let screen = screen_text(term);
                if !screen.contains(arg) {
                    return Err(err(
                        line_no,
                        format!("expected `{arg}` on the screen; it shows:\n{screen}"),
                    ));
                }
            }
            other => {
                return Err(err(
                    line_no,
                    format!(
                        "unknown step `{other}` (source, platform, size, key, type, wait, resize, snapshot, expect)"
                    ),
                ))
            }
        }
        if app.quit {
            break;
        }
    }
    Ok(snapshots)
}
