//! The Operate screen's view: what the operator flies by (signals, the recognised gesture, the
//! platform's panel and charts, the timeline), drawn from the [`App`] as a pure function.

use super::app::App;
use super::theme::{bar, Theme};
use crate::control::{HeliMode, Mapping};
use crate::gesture::Gesture;
use crate::hgr::check::Sureness;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph};
use ratatui::Frame;

mod panel;
use panel::{draw_heli, draw_readings, draw_ur5};

/// The Operate screen in `body`: EMG envelope and attitude, the gesture panel, the platform's
/// panel (the helicopter's angles and charts, or the UR5's wall) and the timeline. Pure: reads
/// the App, draws, changes nothing.
pub(super) fn view(app: &App, frame: &mut Frame, body: Rect, t: &Theme) {
    let [top, timeline] =
        Layout::vertical([Constraint::Min(12), Constraint::Length(5)]).areas(body);
    let [lw, mw, _] = columns(top.width);
    let [left, middle, right] = Layout::horizontal([
        Constraint::Length(lw),
        Constraint::Length(mw),
        Constraint::Fill(1),
    ])
    .areas(top);
    draw_signals(app, frame, left, t);
    draw_gesture(app, frame, middle, t);
    let status = app.flight.platform().status();
    match (status.ur5, status.heli) {
        (Some(u), _) => {
            // Armed and the reference still: say why (gestures set the gun, the preset and
            // the speed; only the forearm's angles move the tool).
            let still = app.armed()
                && u.last
                    .is_some_and(|c| !c.hold && c.v_ref.iter().all(|v| *v == 0.0));
            let hint = still.then(|| {
                if app.source().is_some_and(|s| s.has_imu()) {
                    format!(
                        "tool still: turn the forearm past ±{:.0}° to move it",
                        u.commander.mapping.mapping.angle_limit_deg
                    )
                } else {
                    "tool still: no IMU here, only forearm angles move it".to_string()
                }
            });
            draw_ur5(u, hint, frame, right, t)
        }
        (None, Some(heli)) => draw_heli(app, heli, frame, right, t),
        (None, None) => draw_readings(app, status.readings, frame, right),
    }
    draw_timeline(app, frame, timeline, t);
}

/// The widths of the signals, gesture and platform columns for a body `width` cells wide:
/// shares of about 22 %, 30 % and the rest, the first two held within readable bounds so the
/// platform's panel (setpoints, chart) keeps about 30 cells at 80 columns and no column
/// stretches past what its text needs on a wide terminal.
fn columns(width: u16) -> [u16; 3] {
    let share = |pct: u32, lo: u16, hi: u16| ((u32::from(width) * pct / 100) as u16).clamp(lo, hi);
    let left = share(22, 22, 34);
    let middle = share(30, 28, 44);
    [left, middle, width.saturating_sub(left + middle)]
}

/// The strip's letter for a gesture: one each, none shared (`·` for relax); the Replay
/// timeline uses the same.
pub(super) fn letter(g: Gesture) -> char {
    match g {
        Gesture::NoGesture => '·',
        Gesture::WaveIn => 'i',
        Gesture::WaveOut => 'o',
        Gesture::Fist => 'f',
        Gesture::Open => 'h',
        Gesture::Pinch => 'p',
    }
}

fn draw_signals(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    let mut lines = Vec::new();
    let width = (area.width as usize).saturating_sub(14).max(4);
    for (i, e) in app.envelope.iter().enumerate() {
        // Envelope of |raw|/128; ×4 so a firm contraction fills the bar.
        let v = (e * 4.0).min(1.0);
        lines.push(Line::from(vec![
            Span::raw(format!("ch{} ", i + 1)),
            Span::styled(bar(v as f64, width), t.level(v)),
            Span::raw(format!(" {:4.2}", e)),
        ]));
    }
    lines.push(Line::from(""));
    match (&app.attitude, app.source().is_some_and(|s| s.has_imu())) {
        (Some(a), true) => {
            lines.push(Line::from(format!("roll  {:+7.1}°", a.roll_deg)));
            lines.push(Line::from(format!("pitch {:+7.1}°", a.pitch_deg)));
            lines.push(Line::from(format!("yaw   {:+7.1}°", a.yaw_deg)));
            if app.source().is_some_and(|s| s.imu_is_synthetic()) {
                lines.push(Line::styled("(synthetic IMU)", t.dim()));
            }
        }
        _ => lines.push(Line::styled("IMU: none", t.dim())),
    }
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" EMG envelope ")),
        area,
    );
}

fn draw_gesture(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    let mut lines = Vec::new();
    // The practice wearer's round (synthetic source on Operate): what it makes now or next.
    let practice = app
        .flight
        .synthetic()
        .filter(|_| app.flight.live().is_none())
        .and_then(|s| s.practice_cue());
    match &app.last_output {
        Some(out) => {
            let g = out.gesture;
            let big = format!("  {}  ", g.label().to_uppercase());
            let style = if t.color {
                let (r, gg, b) = g.rgb();
                Style::new()
                    .fg(Color::Black)
                    .bg(Color::Rgb(r, gg, b))
                    .add_modifier(Modifier::BOLD)
            } else {
                Style::new().add_modifier(Modifier::BOLD | Modifier::REVERSED)
            };
            // Rows are few at 80×24: a line is only drawn when it says something.
            match practice {
                Some(c) if c.active => lines.push(Line::styled(
                    format!("practice: {} NOW", c.gesture.label()),
                    t.alert(),
                )),
                Some(c) => lines.push(Line::styled(
                    format!(
                        "practice: {} next, in {:.0} s",
                        c.gesture.label(),
                        c.starts_in_s.ceil()
                    ),
                    t.dim(),
                )),
                None => {}
            }
            // How far the profile's check (its calibration takes) trusts this answer: an
            // unsure gesture is marked as such beside it, so the operator doubts it.
            let mut big_line = vec![Span::styled(big, style)];
            match app
                .pipeline()
                .and_then(|p| p.profile.file.check.as_ref())
                .map(|c| c.sureness(g))
            {
                Some(Sureness::Unsure { .. }) => big_line.push(Span::styled(" unsure", t.alert())),
                Some(Sureness::Unchecked) => big_line.push(Span::styled(" no take", t.dim())),
                _ => {}
            }
            lines.push(Line::from(big_line));
            // The confidence against the watchdog's floor, in words: a mark beside it would
            // read as "right" even when the prediction is wrong.
            let floor = app.steering().confidence_floor();
            let word = if area.width >= 32 {
                "confidence"
            } else {
                "conf."
            };
            let side = if out.confidence >= floor {
                "above"
            } else {
                "below"
            };
            // Scripted runs show no figure of the live network: its last digits (and which side
            // of the floor a near value falls) depend on the float path (AVX2, FMA, AVX-512,
            // portable), and a snapshot must hold on any CPU.
            let masked = app.config.deterministic;
            lines.push(Line::from(match (masked, area.width >= 32) {
                (true, true) => format!("{word} ·  floor {floor:.2}"),
                (true, false) => format!("{word} ·"),
                (false, true) => format!("{word} {:.2} {side} floor {floor:.2}", out.confidence),
                (false, false) => format!("{word} {:.2} {side} floor", out.confidence),
            }));
            // Right or wrong only against the replay's label for this window.
            let label = app.timeline.back().and_then(|p| p.truth);
            match label {
                Some(l) if l == g => {
                    lines.push(Line::from(format!("✓ matches label {}", l.label())))
                }
                Some(l) => lines.push(Line::styled(format!("✗ label: {}", l.label()), t.alert())),
                // A labelled source keeps the row between its labels, so nothing below jumps.
                None if app.timeline.iter().any(|p| p.truth.is_some()) => {
                    lines.push(Line::from(""))
                }
                None => {}
            }
            let qmin = out.q.iter().copied().fold(f32::INFINITY, f32::min);
            let qmax = out.q.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let width = (area.width as usize).saturating_sub(22).max(4);
            for gi in Gesture::ALL {
                let q = out.q[gi.index()];
                let v = if qmax > qmin {
                    ((q - qmin) / (qmax - qmin)) as f64
                } else {
                    0.0
                };
                lines.push(if masked {
                    Line::from(vec![
                        Span::raw(format!("{:<9}", gi.label())),
                        Span::styled(format!("{:width$}", "·"), t.dim()),
                        Span::raw(format!(" {:>7}", "·")),
                    ])
                } else {
                    Line::from(vec![
                        Span::raw(format!("{:<9}", gi.label())),
                        Span::styled(bar(v, width), t.gesture(gi)),
                        Span::raw(format!(" {:+7.2}", q)),
                    ])
                });
            }
        }
        None => lines.push(Line::styled("waiting for a window…", t.dim())),
    }
    // The last event's delay after its label's onset: only a labelled source knows the onset.
    let median = crate::hgr::median_p90(&app.session_delays.1).map(|(m, _)| m);
    lines.push(match app.last_event_delay {
        Some(super::app::EventDelay {
            delay_s: Some(d), ..
        }) => Line::from(match median {
            // With the session's running median: one late event is not the whole story.
            Some(m) if area.width >= 42 => format!(
                "event delay {d:.2} s (median {m:.2} s of {})",
                app.session_delays.1.len()
            ),
            Some(m) => format!("delay {d:.2} s, median {m:.2}"),
            None => format!("event delay {d:.2} s"),
        }),
        Some(_) => Line::from("event delay —"),
        // No delay to show yet: which recognizer fires the events (the status line's last
        // part, often left out for room).
        None => match app.pipeline() {
            Some(p) if p.decides_at_onset() => Line::styled("events at the onset", t.dim()),
            Some(_) => Line::styled("events by window", t.dim()),
            None => Line::from(""),
        },
    });
    let status = app.flight.platform().status();
    match (status.ur5, status.heli) {
        (Some(u), _) => {
            use crate::control::ur5::PRESET_NAMES;
            let c = u.commander.mapping.current();
            lines.push(Line::from(format!(
                "gun {}  speed {:.2} m/s",
                if c.gun_on { "ON" } else { "off" },
                c.speed_mps
            )));
            // The preset is the tool's orientation; the panel beside always draws the wall.
            lines.push(Line::from(format!(
                "tool faces {}",
                PRESET_NAMES[c.preset_active]
            )));
            if c.preset_selected != c.preset_active {
                lines.push(Line::from(format!(
                    "next {} (pinch)",
                    PRESET_NAMES[c.preset_selected]
                )));
            }
        }
        (None, Some(heli)) => {
            let sp = heli.commander.mapping.current();
            let mode = match sp.mode {
                HeliMode::Gesture => "GESTURE",
                HeliMode::Imu => "IMU",
            };
            // "(fist)" alone read as nothing: the narrow form keeps the verb.
            lines.push(Line::from(if area.width >= 32 {
                format!("mode: {mode}  (fist toggles)")
            } else {
                format!("mode {mode}, fist toggles")
            }));
        }
        (None, None) => {}
    }
    let (stale, timeout_s) = (app.steering().stale(), app.steering().timeout_s());
    if stale.total() > 0 {
        lines.push(Line::styled(
            format!("stale (>{:.0} ms), dropped:", timeout_s * 1000.0),
            t.alert(),
        ));
        let parts: Vec<String> = [
            (stale.windows, "windows"),
            (stale.gestures, "gestures"),
            (stale.attitudes, "IMU"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{what} {n}"))
        .collect();
        lines.push(Line::from(parts.join(", ")));
    }
    // Where the panel has the room, what each gesture commands (as the help opens with), so
    // the screen alone says it; a smaller terminal keeps it in the help.
    let (rows, cols) = (
        area.height.saturating_sub(2) as usize,
        area.width.saturating_sub(2) as usize,
    );
    let commands: Vec<String> = super::draw::gesture_commands(app)
        .iter()
        .flat_map(|c| hang_wrap(c, cols))
        .collect();
    if cols >= 30 && lines.len() + 1 + commands.len() <= rows {
        lines.push(Line::from(""));
        for (i, c) in commands.into_iter().enumerate() {
            lines.push(if i == 0 {
                Line::styled(c, t.dim())
            } else {
                Line::from(c)
            });
        }
    }
    frame.render_widget(
        Paragraph::new(lines)
            .wrap(ratatui::widgets::Wrap { trim: false })
            .block(Block::bordered().title(" gesture ")),
        area,
    );
}

/// `text` word-wrapped at `width` cells, each further row indented under the first row's
/// description (after its key and the run of spaces: "  wave out   travel …").
fn hang_wrap(text: &str, width: usize) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    let lead = chars.iter().take_while(|c| **c == ' ').count();
    let run = (lead..chars.len().saturating_sub(1))
        .find(|&i| chars[i] == ' ' && chars[i + 1] == ' ')
        .map(|i| i + chars[i..].iter().take_while(|c| **c == ' ').count());
    let (prefix_len, indent) = match run {
        Some(end) => (end, end),
        None if lead > 0 => (lead, lead),
        None => (0, 2),
    };
    let indent = if indent * 2 > width { 2 } else { indent };
    let mut rows = Vec::new();
    let mut row: String = chars[..prefix_len].iter().collect();
    let mut bare = true;
    let rest: String = chars[prefix_len..].iter().collect();
    for word in rest.split(' ').filter(|w| !w.is_empty()) {
        let (used, w) = (row.chars().count(), word.chars().count());
        if !bare && used + 1 + w > width {
            rows.push(std::mem::replace(&mut row, " ".repeat(indent)));
            bare = true;
        }
        if !bare {
            row.push(' ');
        }
        row.push_str(word);
        bare = false;
    }
    rows.push(row);
    rows
}

fn draw_timeline(app: &App, frame: &mut Frame, area: Rect, t: &Theme) {
    let legend = if area.width >= 100 {
        " · relax  i wave in  o wave out  f fist  h open  p pinch  ▲ applied  △ not applied  ▼ correction "
    } else if area.width >= 84 {
        " · relax  i wave in  o wave out  f fist  h open  p pinch  ▲ applied  △ not applied "
    } else {
        " ·relax i wave in o wave out f fist h open p pinch ▲ applied △ not applied "
    };
    let block = Block::bordered()
        .title(" last windows: predicted / true / events ")
        .title_bottom(legend);
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let w = inner.width as usize;
    let cells = |pick: &dyn Fn(&super::app::TimelinePoint) -> Option<Gesture>| -> Line<'static> {
        let pts: Vec<_> = app.timeline.iter().rev().take(w).collect();
        let mut spans: Vec<Span<'static>> = Vec::new();
        for _ in pts.len()..w {
            spans.push(Span::raw(" "));
        }
        for p in pts.iter().rev() {
            match pick(p) {
                Some(g) => spans.push(Span::styled(letter(g).to_string(), t.gesture(g))),
                None => spans.push(Span::raw(" ")),
            }
        }
        Line::from(spans)
    };
    let predicted = cells(&|p| Some(p.predicted));
    let truth = cells(&|p| p.truth);
    // Events at their window's column.
    let pts: Vec<_> = app.timeline.iter().rev().take(w).collect();
    let mut marks = vec![' '; w];
    for e in &app.events {
        if let Some(pos) = pts.iter().position(|p| p.t <= e.t + 1e-9) {
            let col = w - 1 - pos;
            // A correction (the network replacing the onset decider's gesture) points down.
            marks[col] = match (e.corrects, e.applied) {
                (false, true) => '▲',
                (false, false) => '△',
                (true, true) => '▼',
                (true, false) => '▽',
            };
        }
    }
    let events = Line::from(marks.into_iter().collect::<String>());
    frame.render_widget(Paragraph::new(vec![predicted, truth, events]), inner);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_platform_column_keeps_room_at_80_and_no_column_stretches_at_160() {
        let [l, m, r] = columns(80);
        assert_eq!(l + m + r, 80);
        assert!(r >= 30, "{l} {m} {r}");
        let [l, m, r] = columns(160);
        assert!(l <= 34 && m <= 44 && r > m, "{l} {m} {r}");
    }

    #[test]
    fn a_command_wraps_under_its_description() {
        let rows = hang_wrap("  fist       IMU mode: forearm pitch → elevation,", 40);
        assert_eq!(
            rows,
            [
                "  fist       IMU mode: forearm pitch →",
                "             elevation,"
            ]
        );
        assert_eq!(
            hang_wrap("  relax      nothing", 40),
            ["  relax      nothing"]
        );
        let head = hang_wrap("[gestures → heli-sim, gesture mode] (when armed)", 40);
        assert_eq!(
            head,
            ["[gestures → heli-sim, gesture mode]", "  (when armed)"]
        );
    }

    #[test]
    fn every_gesture_has_its_own_letter() {
        let mut seen: Vec<char> = Gesture::ALL.iter().map(|g| letter(*g)).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), Gesture::ALL.len());
    }
}
