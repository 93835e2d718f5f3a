//! Drawing: a pure function of the [`App`] (no clock, no I/O), so the same state gives the same
//! screen byte for byte — what the snapshot scripts rely on.

use super::action::Action;
use super::app::{App, Screen};
use super::keymap::Scope;
use crate::control::SafetyState;
use crate::gesture::Gesture;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Wrap};
use ratatui::Frame;

/// Smallest terminal the console lays out in.
pub const MIN_SIZE: (u16, u16) = (80, 24);

pub(super) struct Theme {
    pub(super) color: bool,
}

impl Theme {
    pub(super) fn fg(&self, rgb: (u8, u8, u8)) -> Style {
        if self.color {
            Style::new().fg(Color::Rgb(rgb.0, rgb.1, rgb.2))
        } else {
            Style::new()
        }
    }
    pub(super) fn gesture(&self, g: Gesture) -> Style {
        self.fg(g.rgb())
    }
    pub(super) fn alert(&self) -> Style {
        if self.color {
            Style::new()
                .fg(Color::White)
                .bg(Color::Red)
                .add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
        }
    }
    pub(super) fn good(&self) -> Style {
        if self.color {
            Style::new()
                .fg(Color::Black)
                .bg(Color::Green)
                .add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::BOLD)
        }
    }
    pub(super) fn dim(&self) -> Style {
        if self.color {
            Style::new().fg(Color::DarkGray)
        } else {
            Style::new()
        }
    }
    pub(super) fn level(&self, v: f32) -> Style {
        if !self.color {
            return Style::new();
        }
        let c = if v > 0.6 {
            Color::Red
        } else if v > 0.3 {
            Color::Yellow
        } else {
            Color::Green
        };
        Style::new().fg(c)
    }
}

pub(super) fn bar(value: f64, width: usize) -> String {
    let v = if value.is_finite() {
        value.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let eighths = (v * width as f64 * 8.0).round() as usize;
    let full = eighths / 8;
    let part = eighths % 8;
    let mut s = "█".repeat(full.min(width));
    if full < width {
        const P: [&str; 8] = [" ", "▏", "▎", "▍", "▌", "▋", "▊", "▉"];
        s.push_str(P[part]);
        s.push_str(&" ".repeat(width - full - 1));
    }
    s
}

/// Draw the whole console.
pub fn draw(app: &App, frame: &mut Frame) {
    let area = frame.area();
    let theme = Theme {
        color: app.config.color,
    };
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        let msg = format!(
            "terminal too small: {}×{}; myopilot needs at least {}×{}. Enlarge the window (q quits).",
            area.width, area.height, MIN_SIZE.0, MIN_SIZE.1
        );
        frame.render_widget(Paragraph::new(msg).wrap(Wrap { trim: true }), area);
        return;
    }
    // The status message is shown whole: it wraps onto up to three rows when it is wider than
    // the screen (a fix at the end of a long message must not be cut off).
    let msg = app.message.as_ref().map(|(_, m)| m.as_str()).unwrap_or("");
    let msg_width = Line::from(msg).width() as u16;
    let msg_rows = if msg_width > area.width {
        (msg_width.div_ceil(area.width.max(1)) + 1).min(3)
    } else {
        1
    };
    let [status, body, message, hints] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(10),
        Constraint::Length(msg_rows),
        Constraint::Length(1),
    ])
    .areas(area);
    draw_status(app, frame, status, &theme);
    match app.screen {
        Screen::Operate => super::operate::view(app, frame, body, &theme),
        Screen::Replay => draw_replay(app, frame, body, &theme),
        Screen::Calibrate => super::calibrate::draw(app, frame, body),
    }
    frame.render_widget(
        Paragraph::new(msg.to_string()).wrap(Wrap { trim: true }),
        message,
    );
    draw_hints(app, frame, hints, &theme);
    if app.help {
        draw_help(app, frame, body);
    }
    if let Some(p) = &app.picker {
        draw_picker(p, frame, body);
    }
}

fn draw_picker(p: &super::app::Picker, frame: &mut Frame, body: Rect) {
    use super::app::PickerKind;
    let w = body.width.min(60);
    let h = body.height.min(p.items.len() as u16 + 4).max(5);
    let area = Rect::new(
        body.x + (body.width - w) / 2,
        body.y + (body.height - h) / 2,
        w,
        h,
    );
    frame.render_widget(Clear, area);
    let title = match p.kind {
        PickerKind::Profile => " pick a profile ",
        PickerKind::Session => " pick a session to replay ",
        PickerKind::Port => " pick the radio's serial port ",
        PickerKind::Gesture => " what was the last gesture really? ",
        PickerKind::Armband => " pick the armband ",
    };
    let rows = h.saturating_sub(4) as usize;
    let first = p.selected.saturating_sub(rows.saturating_sub(1));
    let mut lines: Vec<Line> = p
        .items
        .iter()
        .enumerate()
        .skip(first)
        .take(rows.max(1))
        .map(|(i, (label, _))| {
            let style = if i == p.selected {
                Style::new().add_modifier(Modifier::REVERSED)
            } else {
                Style::new()
            };
            Line::styled(format!(" {label} "), style)
        })
        .collect();
    lines.push(Line::from(""));
    lines.push(Line::from("up/down choose · enter use · esc close"));
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(title)),
        area,
    );
}

fn draw_status(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    // What matters for safety comes first, so a narrow terminal never cuts it: the arm state,
    // the watchdog, recording; then the screen, source, profile and platform.
    let mut spans = vec![Span::styled(" myopilot ", t.good())];
    let sep = || Span::styled(" │ ", t.dim());
    if app.armed {
        spans.push(Span::styled(" ARMED ", t.alert()));
    } else if app.stopped && app.interlocked {
        spans.push(Span::styled(" DISARMED ", t.alert()));
    } else if app.stopped {
        spans.push(Span::styled(" STOPPED ", t.alert()));
    } else {
        spans.push(Span::styled(" disarmed ", t.dim()));
    }
    let wd = app.safety;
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
    spans.push(sep());
    spans.push(Span::raw(screen.to_string()));
    spans.push(sep());
    match app.source() {
        Some(s) => spans.push(Span::raw(s.describe())),
        None => spans.push(Span::raw("no source".to_string())),
    }
    // The live armband's line carries the driver's own measured rates.
    if app.live.is_none() {
        spans.push(Span::raw(format!(" EMG {:.0} Hz", app.emg_rate_hz)));
        if app.imu_rate_hz > 0.0 {
            spans.push(Span::raw(format!(" IMU {:.0} Hz", app.imu_rate_hz)));
        }
    }
    spans.push(sep());
    spans.push(Span::raw(format!(
        "{} → {}",
        app.profile_name,
        app.platform_name()
    )));
    if let Some(s) = app.platform.status().link {
        spans.push(Span::raw(format!(" link {}", s.state.label())));
    }
    if let Some(e) = app.pipeline.as_ref().and_then(|p| p.rotation_estimate) {
        spans.push(Span::raw(format!(
            " rot {} ({:.2})",
            e.rotation.describe(),
            e.confidence()
        )));
    }
    if app.adapt.learning.is_some() {
        spans.push(Span::styled(" learning…", t.dim()));
    } else if app.adapt.kept > 0 {
        spans.push(Span::raw(format!(" +{} learned", app.adapt.kept)));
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
    if !app.config.deterministic {
        if let Some(l) = app.latency_s {
            spans.push(sep());
            spans.push(Span::raw(format!("{:.2} ms/window", l * 1e3)));
        }
    }
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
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
        Scope::Calibrate => &[
            Action::Stop,
            Action::StartTake,
            Action::Accept,
            Action::Redo,
            Action::NudgeEarlier,
            Action::NudgeLater,
            Action::MoreReps,
            Action::Back,
            Action::Help,
        ],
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

fn draw_hints(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    let scope = app.scope();
    let mut spans = Vec::new();
    for a in hint_actions(scope) {
        if let Some(k) = app.config.keymap.key_for(scope, *a) {
            if !spans.is_empty() {
                spans.push(Span::styled(" │ ", t.dim()));
            }
            spans.push(Span::styled(
                k.to_string(),
                Style::new().add_modifier(Modifier::BOLD),
            ));
            spans.push(Span::raw(format!(" {}", short_name(*a))));
        }
    }
    frame.render_widget(Paragraph::new(Line::from(spans)), area);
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

fn draw_help(app: &App, frame: &mut Frame, body: Rect) {
    let mut lines = Vec::new();
    for scope in [app.screen.scope(), Scope::Global] {
        lines.push(Line::styled(
            format!("[{}]", scope.table()),
            Style::new().add_modifier(Modifier::BOLD),
        ));
        for (k, a) in app.config.keymap.bindings(scope) {
            lines.push(Line::from(format!(
                "  {:<10} {}",
                k.to_string(),
                a.describe()
            )));
        }
    }
    lines.push(Line::from(""));
    lines.push(Line::from(
        "Bindings come from keymaps/default.toml plus your --keymap file.",
    ));
    // Two columns when one would not hold every binding and the terminal is wide enough.
    let rows = lines.len() as u16;
    let two = rows + 2 > body.height.min(30) && body.width >= 100;
    let (w, h) = if two {
        (body.width.min(140), body.height.min(rows.div_ceil(2) + 2))
    } else {
        (body.width.min(70), body.height.min(30))
    };
    let area = Rect::new(
        body.x + (body.width - w) / 2,
        body.y + (body.height - h) / 2,
        w,
        h,
    );
    frame.render_widget(Clear, area);
    let block = Block::bordered().title(" help ");
    let inner = block.inner(area);
    frame.render_widget(block, area);
    if two {
        let [a, b] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)])
            .areas(inner);
        let second = lines.split_off(lines.len().div_ceil(2));
        frame.render_widget(Paragraph::new(lines), a);
        frame.render_widget(Paragraph::new(second), b);
    } else {
        frame.render_widget(Paragraph::new(lines), inner);
    }
}

fn fmt_time(s: f64) -> String {
    let m = (s / 60.0).floor();
    format!("{:02.0}:{:05.2}", m, s - 60.0 * m)
}

fn draw_replay(app: &App, frame: &mut Frame, body: Rect, t: &Theme) {
    let Some(p) = &app.player else {
        frame.render_widget(
            Paragraph::new("no session is being replayed (start with --source replay FILE)"),
            body,
        );
        return;
    };
    let [head, bar_area, list] = Layout::vertical([
        Constraint::Length(3),
        Constraint::Length(6),
        Constraint::Min(4),
    ])
    .areas(body);
    let r = &app.replay;
    let head_lines = vec![
        Line::from(format!(
            "{}  {} / {}  speed {}×  {}",
            p.name,
            fmt_time(p.position_s),
            fmt_time(p.duration_s),
            p.speed,
            if p.paused { "PAUSED" } else { "playing" }
        )),
        Line::from(vec![
            Span::raw("new labels: "),
            Span::styled(r.gesture.name(), t.gesture(r.gesture)),
            Span::raw(match r.mark_start {
                Some(s) => format!("   marking from {s:.2} s"),
                None => String::new(),
            }),
            Span::raw(if r.dirty { "   (unsaved changes)" } else { "" }),
        ]),
    ];
    frame.render_widget(
        Paragraph::new(head_lines).block(Block::bordered().title(" replay ")),
        Rect::new(head.x, head.y, head.width, head.height),
    );
    // Whole-session timeline.
    let block = Block::bordered().title(" session: labels / recorded predictions / playhead ");
    let inner = block.inner(bar_area);
    frame.render_widget(block, bar_area);
    let w = inner.width as usize;
    let dur = p.duration_s.max(1e-3);
    let col_t = |c: usize| (c as f64 + 0.5) * dur / w as f64;
    let mut label_row = Vec::new();
    for c in 0..w {
        match p.label_at(col_t(c)) {
            Some(l) => label_row.push(Span::styled(
                if l.gesture == Gesture::NoGesture {
                    "·"
                } else {
                    "█"
                },
                t.gesture(l.gesture),
            )),
            None => label_row.push(Span::raw(" ")),
        }
    }
    let mut pred_row = vec![' '; w];
    for e in &p.recorded_events {
        let c = ((e.t / dur) * w as f64) as usize;
        if c < w {
            pred_row[c] = e.gesture.label().chars().next().unwrap_or('?');
        }
    }
    let mut cursor = vec![' '; w];
    let pc = ((p.position_s / dur) * w as f64) as usize;
    if let Some(ms) = r.mark_start {
        let mc = ((ms / dur) * w as f64) as usize;
        if mc < w {
            cursor[mc] = '[';
        }
    }
    if pc < w {
        cursor[pc] = '▲';
    }
    let truth_now = p
        .label_at(p.position_s)
        .map(|l| l.gesture.label())
        .unwrap_or("—");
    let predicted_now = app.last_output.map(|o| o.gesture.label()).unwrap_or("—");
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(label_row),
            Line::from(pred_row.into_iter().collect::<String>()),
            Line::from(cursor.into_iter().collect::<String>()),
            Line::from(format!(
                "now: predicted {predicted_now}   label {truth_now}"
            )),
        ]),
        inner,
    );
    // Labels, under a header row naming the columns.
    let mut lines = vec![Line::styled(
        format!(
            "{:>3} {:>8} {:>8}  {:<10} note",
            "#", "start s", "end s", "gesture"
        ),
        t.dim(),
    )];
    let rows = list.height.saturating_sub(3) as usize;
    let sel = r.selected.unwrap_or(0);
    let first = sel.saturating_sub(rows.saturating_sub(1));
    for (i, l) in p.labels.iter().enumerate().skip(first).take(rows.max(1)) {
        let selected = r.selected == Some(i);
        let note = if selected {
            match &r.note_input {
                Some(n) => format!("{n}▏ (Enter keeps, Esc cancels)"),
                None => l.note.clone(),
            }
        } else {
            l.note.clone()
        };
        let style = if selected {
            Style::new().add_modifier(Modifier::REVERSED)
        } else {
            Style::new()
        };
        lines.push(Line::from(vec![
            Span::styled(
                format!("{:>3} {:>8.2} {:>8.2}  ", i + 1, l.start_s, l.end_s),
                style,
            ),
            Span::styled(format!("{:<10}", l.gesture.name()), t.gesture(l.gesture)),
            Span::styled(format!(" {note}"), style),
        ]));
    }
    if p.labels.is_empty() {
        lines.push(Line::styled(
            "no labels yet: m marks a span's start and end",
            t.dim(),
        ));
    }
    frame.render_widget(
        Paragraph::new(lines)
            .block(Block::bordered().title(format!(" labels ({}) ", p.labels.len()))),
        list,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_fill_by_eighths_and_clamp() {
        assert_eq!(bar(0.0, 4), "    ");
        assert_eq!(bar(1.0, 4), "████");
        assert_eq!(bar(0.5, 4), "██  ");
        assert_eq!(bar(f64::NAN, 3), "   ");
        assert_eq!(bar(9.0, 2), "██");
        assert_eq!(bar(0.0625, 2).chars().count(), 2);
    }
}
