//! The Replay screen's drawing: a pure function of the replay state and the replayed session.

use super::Replay;
use crate::console::theme::Theme;
use crate::gesture::Gesture;
use crate::runtime::source::Player;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};
use ratatui::Frame;

/// `mm:ss.ss` for session seconds.
fn fmt_time(s: f64) -> String {
    let m = (s / 60.0).floor();
    format!("{:02.0}:{:05.2}", m, s - 60.0 * m)
}

/// Draw the Replay screen into `body`: the session's head line, its whole timeline (labels,
/// recorded predictions, playhead) and the labels list with the note being typed.
/// `predicted_now` is the pipeline's latest window's gesture; `other_source` names the armband
/// the frames come from instead of the replay, when one does (the replay rests meanwhile).
pub(crate) fn draw(
    r: &Replay,
    player: Option<&Player>,
    other_source: Option<&str>,
    predicted_now: Option<Gesture>,
    t: &Theme,
    frame: &mut Frame,
    body: Rect,
) {
    let Some(p) = player else {
        frame.render_widget(
            Paragraph::new("no session is being replayed: O picks one (sessions/, the bundled demo), or start with --source replay FILE"),
            body,
        );
        return;
    };
    // Two lines of head (the playhead, then what `m` marks and whether anything is unsaved),
    // each wrapping rather than cut at 80 columns.
    let [head, bar_area, list] = Layout::vertical([
        Constraint::Length(if body.width < 100 { 5 } else { 4 }),
        Constraint::Length(6),
        Constraint::Min(4),
    ])
    .areas(body);
    let head_lines = vec![
        Line::from(format!(
            "{}  {} / {}  speed {}×  {}",
            p.name,
            fmt_time(p.position_s()),
            fmt_time(p.duration_s),
            p.speed(),
            match other_source {
                Some(s) => format!("resting: the {s} is the source"),
                None if p.paused() => "PAUSED".into(),
                None => "playing".into(),
            }
        )),
        Line::from(vec![
            Span::raw("new labels: "),
            Span::styled(r.gesture.label(), t.gesture(r.gesture)),
            Span::raw(match r.mark_start {
                Some(s) => format!("   marking from {s:.2} s"),
                None => String::new(),
            }),
            Span::raw(if r.dirty { "   (unsaved changes)" } else { "" }),
        ]),
    ];
    frame.render_widget(
        Paragraph::new(head_lines)
            .wrap(ratatui::widgets::Wrap { trim: true })
            .block(Block::bordered().title(" replay ")),
        Rect::new(head.x, head.y, head.width, head.height),
    );
    // Whole-session timeline.
    // The gestures by their letters (Operate's), named below.
    let block = Block::bordered()
        .title(" session: labels / recorded predictions / playhead ")
        .title_bottom(if bar_area.width >= 84 {
            " · relax  i wave in  o wave out  f fist  h open  p pinch "
        } else {
            " ·relax i wave in o wave out f fist h open p pinch "
        });
    let inner = block.inner(bar_area);
    frame.render_widget(block, bar_area);
    let w = inner.width as usize;
    let dur = p.duration_s.max(1e-3);
    let col_t = |c: usize| (c as f64 + 0.5) * dur / w as f64;
    let mut label_row = Vec::new();
    for c in 0..w {
        match p.label_at(col_t(c)) {
            Some(l) => label_row.push(Span::styled(
                // Operate's letters, coloured where colour is on: the legend below names them.
                crate::console::operate::letter(l.gesture).to_string(),
                t.gesture(l.gesture),
            )),
            None => label_row.push(Span::raw(" ")),
        }
    }
    let mut pred_row = vec![' '; w];
    for e in &p.recorded_events {
        let c = ((e.t / dur) * w as f64) as usize;
        if c < w {
            pred_row[c] = crate::console::operate::letter(e.gesture);
        }
    }
    if p.recorded_events.is_empty() {
        // Say why the row is empty (a recording made without the console has none).
        let why: Vec<char> = "  (no predictions recorded in this session)"
            .chars()
            .collect();
        for (c, ch) in pred_row.iter_mut().zip(why) {
            *c = ch;
        }
    }
    let mut cursor = vec![' '; w];
    let pc = ((p.position_s() / dur) * w as f64) as usize;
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
        .label_at(p.position_s())
        .map(|l| l.gesture.label())
        .unwrap_or("—");
    let predicted_now = predicted_now.map(|g| g.label()).unwrap_or("—");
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
    // The note column: what is left of the row after number, times and gesture (33 cells).
    let note_cells = (list.width as usize).saturating_sub(2 + 33 + 1).max(8);
    for (i, l) in p.labels.iter().enumerate().skip(first).take(rows.max(1)) {
        let selected = r.selected == Some(i);
        // Being typed, the note shows its end and the cursor (the hint line holds the keys);
        // otherwise a note too long for its column ends in "…", never cut silently.
        let note = match (&r.note_input, selected) {
            (Some(n), true) => {
                let typed: Vec<char> = n.chars().collect();
                let keep = note_cells.saturating_sub(2);
                let tail: String = typed[typed.len().saturating_sub(keep)..].iter().collect();
                let lead = if typed.len() > keep { "…" } else { "" };
                format!("{lead}{tail}▏")
            }
            _ if l.note.chars().count() > note_cells => {
                let head: String = l.note.chars().take(note_cells.saturating_sub(1)).collect();
                format!("{head}…")
            }
            _ => l.note.clone(),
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
            Span::styled(format!("{:<10}", l.gesture.label()), t.gesture(l.gesture)),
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
