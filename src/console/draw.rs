//! Drawing: a pure function of the [`App`] (no clock, no I/O), so the same state gives the same
//! screen byte for byte — what the snapshot scripts rely on.

use super::action::Action;
use super::app::{App, Screen};
use super::keymap::Scope;
use super::theme::Theme;
use crate::control::SafetyState;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};
use ratatui::Frame;

pub use super::app::MIN_SIZE;

/// How long the message line shows a message, seconds of console time.
pub const MESSAGE_S: f64 = 10.0;

/// Draw the whole console.
pub fn draw(app: &App, frame: &mut Frame) {
    let area = frame.area();
    let theme = Theme {
        color: app.config.color,
    };
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        // The arm state and the stop stay in sight whatever the size. Out of sight, the
        // platform is never armed (the flight loop disarmed it when the screen shrank).
        let state = if app.armed() {
            "ARMED (space stops)"
        } else if app.stopped() {
            "DISARMED, safe command sent"
        } else {
            "disarmed"
        };
        let mut msg = format!(
            "{state} → {}: the platform is out of sight. Terminal too small: {}×{}; myopilot needs at least {}×{}. Enlarge the window to fly again (q quits).",
            app.platform_name(),
            area.width,
            area.height,
            MIN_SIZE.0,
            MIN_SIZE.1
        );
        // A quit question asked here must be seen to be answered.
        if let (Some(_), Some((_, m))) = (app.quit_asked, &app.message) {
            msg = format!("{msg}\n{m}");
        }
        frame.render_widget(Paragraph::new(msg).wrap(Wrap { trim: true }), area);
        return;
    }
    // The status message is shown whole: it wraps onto up to three rows when it is wider than
    // the screen (a fix at the end of a long message must not be cut off).
    // A message is news: after MESSAGE_S it goes (a mode it named may have changed since;
    // the status line keeps the arm state and its reason). A question stays until answered.
    let msg = app
        .message
        .as_ref()
        .filter(|(at, _)| app.quit_asked.is_some() || app.clock_s - at < MESSAGE_S)
        .map(|(_, m)| m.as_str())
        .unwrap_or("");
    let msg_width = Line::from(msg).width() as u16;
    let msg_rows = if msg_width > area.width {
        (msg_width.div_ceil(area.width.max(1)) + 1).min(3)
    } else {
        1
    };
    let hint_rows = hint_lines(app, area.width, &theme);
    let [status, body, message, hints] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(10),
        Constraint::Length(msg_rows),
        Constraint::Length((hint_rows.len() as u16).clamp(1, 3)),
    ])
    .areas(area);
    draw_status(app, frame, status, &theme);
    match app.screen {
        Screen::Operate => super::operate::view(app, frame, body, &theme),
        Screen::Replay => super::replay::view::draw(
            &app.replay,
            app.player(),
            match (app.flight.live(), app.flight.synthetic()) {
                (Some(_), _) => Some("live armband"),
                (None, Some(_)) => Some("practice armband"),
                _ => None,
            },
            app.last_output.map(|o| o.gesture),
            &theme,
            frame,
            body,
        ),
        Screen::Calibrate => {
            use super::calibrate::view;
            let ctx = view::ViewCtx {
                source_line: view::source_line(
                    app.flight.live().is_some(),
                    app.flight.synthetic().is_some(),
                    app.player().is_some(),
                ),
                envelope: &app.envelope,
                attitude: app.attitude,
                clock_s: app.clock_s,
                deterministic: app.config.deterministic,
                keymap: &app.config.keymap,
            };
            view::draw(&app.calibration, &ctx, frame, body)
        }
    }
    frame.render_widget(
        Paragraph::new(msg.to_string()).wrap(Wrap { trim: true }),
        message,
    );
    frame.render_widget(Paragraph::new(hint_rows), hints);
    if app.help.open {
        super::help::view(
            &app.help,
            &app.config.keymap,
            app.screen.scope(),
            &gesture_commands(app),
            frame,
            body,
        );
    }
    if let Some(p) = &app.picker {
        super::pickers::view::draw(p, frame, body);
    }
}

fn draw_status(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    // What matters for safety comes first, so a narrow terminal never cuts it: the arm state,
    // the watchdog, recording; then the screen, what drives what (profile → platform, its
    // link), the source; parts that do not fit are left out whole.
    // Under 120 columns the name and the screen's word (its panels say which it is) give
    // their room to the source.
    let narrow = area.width < 120;
    let mut spans = if narrow {
        vec![]
    } else {
        vec![Span::styled(" myopilot ", t.good())]
    };
    let sep = || Span::styled(" │ ", t.dim());
    if app.armed() {
        spans.push(Span::styled(" ARMED ", t.alert()));
    } else if let crate::runtime::flight::ArmState::Interlocked(why) = app.flight.arm_state() {
        // Why, in a word: the message line's sentence may be gone by the time one looks. A
        // platform hidden then but shown again says so, lest the word read as the state now.
        let word = match why {
            crate::runtime::flight::Change::OutOfSight(_)
                if app.flight.sight() == crate::runtime::flight::Sight::Shown =>
            {
                format!("after {}", why.short())
            }
            _ => why.short().to_string(),
        };
        spans.push(Span::styled(format!(" DISARMED: {word} "), t.alert()));
    } else if app.stopped() {
        spans.push(Span::styled(" STOPPED ", t.alert()));
    } else {
        spans.push(Span::styled(
            format!(" disarmed {} ", app.flight.quiet_why()),
            t.dim(),
        ));
    }
    let wd = app.safety();
    let wd_style = if wd == SafetyState::Active {
        Style::new()
    } else {
        t.alert()
    };
    spans.push(Span::raw(" "));
    spans.push(Span::styled(format!("watchdog {}", wd.label()), wd_style));
    if app.recording().is_some() {
        spans.push(Span::styled(" ● REC ", t.alert()));
    }
    let screen = match app.screen {
        Screen::Operate => "Operate",
        Screen::Calibrate => "Calibrate",
        Screen::Replay => "Replay",
    };
    if !narrow {
        spans.push(sep());
        spans.push(Span::raw(screen.to_string()));
    }
    spans.push(sep());
    spans.push(Span::raw(format!(
        "{} → {}",
        app.profile_name(),
        app.platform_name()
    )));
    if let Some(s) = app.flight.platform().status().link {
        spans.push(Span::raw(format!(" link {}", s.state.label())));
    }
    if let Some(e) = app.pipeline().and_then(|p| p.rotation_estimate) {
        spans.push(Span::raw(format!(
            " rot {} ({:.2})",
            e.rotation.describe(),
            e.confidence()
        )));
    }
    if app.adapt.learning.is_some() {
        spans.push(Span::styled(" learning…", t.dim()));
    } else if app.adapt.kept > 0 {
        // Learned and in use (or waiting for the disarm), or learned but not better yet.
        let state = if app.flight.model_waiting() {
            ", at the disarm"
        } else if app.adapt.learned_in_use {
            ""
        } else {
            ", not in use"
        };
        spans.push(Span::raw(format!(" +{} learned{state}", app.adapt.kept)));
    }
    if app.adapt.sync_take.is_some() {
        spans.push(Span::styled(" SYNC TAKE ", t.alert()));
    }
    // Work on the jobs' threads (a load, the armband's release, a scan): a spinner on the
    // console's clock, so the loop is seen running while it waits.
    if let Some(j) = app.jobs.running().first() {
        const SPIN: [char; 10] = ['⠋', '⠙', '⠹', '⠸', '⠼', '⠴', '⠦', '⠧', '⠇', '⠏'];
        let turn = ((app.clock_s - j.started_s).max(0.0) * 10.0) as usize % SPIN.len();
        spans.push(Span::styled(
            format!(" {} {} …", SPIN[turn], j.what),
            t.alert(),
        ));
    }
    spans.push(sep());
    match app.source() {
        Some(s) => spans.push(Span::raw(s.describe())),
        None => spans.push(Span::raw("no source".to_string())),
    }
    // The live armband's line carries the driver's own measured rates.
    if app.flight.live().is_none() {
        spans.push(Span::raw(format!(" EMG {:.0} Hz", app.emg_rate_hz)));
        if app.imu_rate_hz > 0.0 {
            spans.push(Span::raw(format!(" IMU {:.0} Hz", app.imu_rate_hz)));
        }
    }
    // Which recognizer fires the events: the onset decider first (a profile with `[onset]`),
    // or the window recognizer alone (an older profile), a second later. Last: left out
    // whole where the line has no room for it.
    if let Some(p) = app.pipeline() {
        spans.push(sep());
        spans.push(Span::raw(if p.decides_at_onset() {
            "events at onset"
        } else {
            "events by window"
        }));
    }
    if !app.config.deterministic {
        if let Some(l) = app.latency_s {
            spans.push(sep());
            spans.push(Span::raw(format!("{:.2} ms/window", l * 1e3)));
        }
    }
    frame.render_widget(
        Paragraph::new(Line::from(whole_spans(spans, area.width))),
        area,
    );
}

/// The spans that fit `width` whole, in order: a part that does not fit is left out rather
/// than cut mid-word (and a separator left hanging at the end goes too).
fn whole_spans(spans: Vec<Span<'static>>, width: u16) -> Vec<Span<'static>> {
    let mut used = 0usize;
    let mut kept = Vec::new();
    for s in spans {
        let w = s.width();
        if used + w > width as usize {
            break;
        }
        used += w;
        kept.push(s);
    }
    if kept.last().is_some_and(|s| s.content == " │ ") {
        kept.pop();
    }
    kept
}

fn hint_actions(scope: Scope) -> &'static [Action] {
    match scope {
        Scope::Operate => &[
            Action::Stop,
            Action::ToggleArm,
            Action::ToggleMode,
            Action::SyncTake,
            Action::FeedbackRight,
            Action::ToggleRecording,
            Action::NextPlatform,
            Action::ShowReplay,
            Action::ShowCalibrate,
            Action::Help,
            Action::Quit,
        ],
        Scope::Replay => &[
            Action::Stop,
            Action::PlayPause,
            Action::SeekBack,
            Action::SeekForward,
            Action::SpeedDown,
            Action::SpeedUp,
            Action::NextEvent,
            Action::MarkSpan,
            Action::CycleGesture,
            Action::EditNote,
            Action::UndoLabel,
            Action::SaveLabels,
            Action::ExportLabels,
            Action::Help,
        ],
        // Calibrate's follow its phase: `Calibration::hints`.
        Scope::Calibrate => &[],
        Scope::Picker => &[
            Action::Stop,
            Action::PickerUp,
            Action::PickerDown,
            Action::Accept,
            Action::Back,
        ],
        Scope::Help | Scope::Global => &[Action::Back, Action::Stop, Action::Quit],
    }
}

/// The hint line's keys laid out in rows of `width`: a key and its word never split, and a
/// row that would overflow starts the next (so no hint is cut at 80 columns).
fn hint_lines(app: &App, width: u16, t: &Theme) -> Vec<Line<'static>> {
    // A question or a text field owns the keys: the hints are its, not the screen's.
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let stop = app
        .config
        .keymap
        .key_for(Scope::Global, Action::Stop)
        .map(|k| k.to_string())
        .unwrap_or_default();
    if app.quit_asked.is_some() {
        return vec![Line::from(vec![
            Span::styled("y", bold),
            Span::raw(" / "),
            Span::styled("n", bold),
            Span::raw(" / "),
            Span::styled("esc", bold),
            Span::raw(" answer the question above"),
            Span::styled(" │ ", t.dim()),
            Span::styled(stop, bold),
            Span::raw(" STOP"),
        ])];
    }
    if app.replay.note_input.is_some() {
        return vec![Line::from(vec![
            Span::raw("typing a note (every key is text, space too)"),
            Span::styled(" │ ", t.dim()),
            Span::styled("enter", bold),
            Span::raw(" keep it"),
            Span::styled(" │ ", t.dim()),
            Span::styled("esc", bold),
            Span::raw(" cancel"),
        ])];
    }
    let scope = app.scope();
    let hints: Vec<(Action, &str)> = if scope == Scope::Calibrate {
        app.calibration.hints()
    } else {
        let acts = hint_actions(scope);
        let modes = app.flight.platform().mode().is_ok();
        acts.iter()
            // The mode key means nothing on a platform without modes (the UR5).
            .filter(|a| modes || **a != Action::ToggleMode)
            .map(|a| match a {
                // The arm key's word says what it does now.
                Action::ToggleArm if app.armed() => (*a, "disarm"),
                _ => (*a, short_name(*a)),
            })
            .collect()
    };
    // One group per hint: its key(s) and word ("left/right span" is one group).
    let mut groups: Vec<Vec<Span<'static>>> = Vec::new();
    let mut joined = false;
    let keymap = &app.config.keymap;
    for (a, word) in hints {
        // On an overlay only its own keys act (and the stop, and ctrl-c to quit).
        let key = match scope {
            Scope::Help | Scope::Picker => keymap.overlay_key_for(scope, a),
            _ => keymap.key_for(scope, a),
        };
        if let Some(k) = key {
            let key = Span::styled(k.to_string(), Style::new().add_modifier(Modifier::BOLD));
            match groups.last_mut() {
                Some(g) if joined => {
                    g.push(Span::raw("/"));
                    g.push(key);
                }
                _ => groups.push(vec![key]),
            }
            joined = word.is_empty();
            if !joined {
                if let Some(g) = groups.last_mut() {
                    g.push(Span::raw(format!(" {word}")));
                }
            }
        }
    }
    let width = width as usize;
    let mut lines: Vec<Vec<Span<'static>>> = vec![Vec::new()];
    let mut used = 0usize;
    for g in groups {
        let w: usize = g.iter().map(|s| s.width()).sum();
        if used > 0 && used + 3 + w > width {
            lines.push(Vec::new());
            used = 0;
        }
        let row = lines.last_mut().expect("a row");
        if used > 0 {
            row.push(Span::styled(" │ ", t.dim()));
            used += 3;
        }
        row.extend(g);
        used += w;
    }
    lines.into_iter().map(Line::from).collect()
}

fn short_name(a: Action) -> &'static str {
    match a {
        Action::Stop => "STOP",
        Action::ToggleArm => "arm",
        Action::ToggleMode => "mode",
        Action::ToggleRecording => "rec",
        Action::NextPlatform => "platform",
        Action::ShowReplay => "replay",
        Action::ShowCalibrate => "calibrate",
        Action::ShowOperate => "operate",
        Action::Help => "help",
        Action::Quit => "quit",
        Action::PlayPause => "play/pause",
        Action::SeekBack => "−5 s",
        Action::SeekForward => "+5 s",
        Action::SpeedUp => "faster",
        Action::SpeedDown => "slower",
        Action::PickerUp => "previous",
        Action::PickerDown => "next",
        Action::NextEvent => "next event",
        Action::MarkSpan => "mark",
        Action::CycleGesture => "gesture",
        Action::EditNote => "note",
        Action::UndoLabel => "undo",
        Action::SaveLabels => "save",
        Action::ExportLabels => "export",
        Action::StartTake => "take",
        Action::Accept => "accept",
        Action::Redo => "redo",
        Action::NudgeEarlier => "earlier",
        Action::NudgeLater => "later",
        Action::MoreReps => "reps+",
        Action::Back => "back",
        other => other.describe(),
    }
}

/// What each gesture commands on the platform in use, from the profile's mapping, as the help
/// shows it: a heading line, then one line a gesture (while armed; disarmed they change nothing).
pub fn gesture_commands(app: &App) -> Vec<String> {
    let mut lines = app.flight.platform().gesture_help();
    lines.push("  relax      nothing: the setpoint holds".into());
    lines.push(String::new());
    lines
}
