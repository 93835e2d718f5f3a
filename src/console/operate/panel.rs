//! The platform's panel on the Operate screen: the helicopter's angles, setpoints and charts,
//! the UR5's wall, or the readings of a platform the console has no view of its own for.

use super::*;

/// The panel of a platform the console has no view of its own for: its readings.
pub(super) fn draw_readings(
    app: &App,
    readings: &[crate::platform::Reading],
    frame: &mut Frame,
    area: Rect,
) {
    let block = Block::bordered().title(format!(" {} ", app.platform_name()));
    let lines: Vec<Line> = readings
        .iter()
        .map(|r| Line::from(format!("{}: {}", r.label, r.value)))
        .collect();
    frame.render_widget(Paragraph::new(lines).block(block), area);
}

pub(super) fn draw_heli(
    app: &App,
    heli: crate::platform::HeliView<'_>,
    frame: &mut Frame,
    area: Rect,
    t: &Theme,
) {
    let block = Block::bordered().title(format!(" {} ", app.platform_name()));
    let inner = block.inner(area);
    frame.render_widget(block, area);
    // Under 36 cells the long form would cut the setpoints off: a compact one keeps them.
    let narrow = inner.width < 36;
    let mut lines = Vec::new();
    // The setpoint in force: armed, the Commander's; disarmed, the platform's hold, which the
    // Commander follows (and arming starts from).
    let sp = Some(heli.commander.mapping.current());
    let fmt_sp = |v: Option<f64>| {
        v.map(|v| format!("{v:+6.1}°"))
            .unwrap_or_else(|| "   —  ".into())
    };
    let status = app.flight.platform().status();
    match app.telemetry() {
        Some(tm) => {
            let a = tm.angles;
            // The compact form: short labels, "sp" for setpoint; the same rows either way.
            let (label_w, deg_w, sp_word) = if narrow {
                (6, 6, "sp")
            } else {
                (9, 7, "setpoint")
            };
            let row = |long: &str, short: &str, deg: f64, tail: String| {
                let label = if narrow { short } else { long };
                Line::from(format!("{label:<label_w$} {deg:+deg_w$.1}°  {tail}"))
            };
            lines.push(row(
                "travel",
                "travel",
                a.travel_deg,
                format!("{sp_word} {}", fmt_sp(sp.map(|s| s.travel_deg))),
            ));
            lines.push(row(
                "elevation",
                "elev",
                a.elevation_deg,
                format!("{sp_word} {}", fmt_sp(sp.map(|s| s.elevation_deg))),
            ));
            let motors = if narrow {
                format!("{:.2}/{:.2} N", tm.front_n, tm.back_n)
            } else {
                format!("motors {:.2} / {:.2} N", tm.front_n, tm.back_n)
            };
            lines.push(row("pitch", "pitch", a.pitch_deg, motors));
            if tm.safe_hold {
                lines.push(Line::styled(
                    "board: SAFE HOLD (no fresh setpoint)",
                    t.alert(),
                ));
            }
        }
        None => lines.push(Line::styled("no telemetry", t.dim())),
    }
    let link_down =
        matches!(status.link, Some(s) if s.state == crate::platform::link::LinkState::Down);
    match &app.last_command() {
        // Stopped or interlocked, what left is the safe command (the platform's rest), not
        // the operator's setpoint: no mode, no pitch setpoint of its own to show.
        Some((at, _)) if app.stopped() && !link_down => lines.push(Line::from(format!(
            "safe command sent {:.1} s ago",
            (app.clock_s - at).max(0.0)
        ))),
        // Travel and elevation setpoints are in the column above: here the age and mode, and
        // the pitch setpoint where the panel has room (80 columns would cut it).
        Some((at, c)) => lines.push(Line::from(format!(
            "{} {:.1} s ago ({}){}",
            if link_down {
                "link down, handed over"
            } else {
                "sent"
            },
            (app.clock_s - at).max(0.0),
            c.mode.label(),
            if narrow {
                String::new()
            } else {
                format!("  pitch setpoint {:+.1}°", c.pitch_deg)
            }
        ))),
        None => lines.push(Line::styled("nothing sent yet (disarmed)", t.dim())),
    }
    if status.radio() {
        if let Some(s) = status.link {
            lines.push(Line::from(format!(
                "link {}: sent {} recv {}",
                s.state.label(),
                s.sent,
                s.received,
            )));
            // The port's error on its own lines, wrapped: at 80 columns it was cut to "/no".
            if let Some(err) = &s.error {
                lines.push(Line::styled(err.clone(), t.alert()));
            }
        }
    }
    // The text takes the rows its lines wrap to, no more: the chart gets the rest (at 80×24 a
    // fixed block left it two rows).
    let text_rows: u16 = lines
        .iter()
        .map(|l| (l.width() as u16).div_ceil(inner.width.max(1)).max(1))
        .sum();
    let [text, legend, chart] = Layout::vertical([
        Constraint::Length(text_rows),
        Constraint::Length(1),
        Constraint::Min(4),
    ])
    .areas(inner);
    frame.render_widget(
        Paragraph::new(lines).wrap(ratatui::widgets::Wrap { trim: true }),
        text,
    );
    // Angles against setpoints over the last seconds.
    let t0 = app.clock_s - crate::console::app::HISTORY_S;
    let series =
        |f: &dyn Fn(&crate::console::app::HistoryPoint) -> Option<f64>| -> Vec<(f64, f64)> {
            app.history
                .iter()
                .filter_map(|p| f(p).map(|v| (p.t - t0, v)))
                .collect()
        };
    let travel = series(&|p| p.angles.map(|a| a[0]));
    let elev = series(&|p| p.angles.map(|a| a[1]));
    let pitch = series(&|p| p.angles.map(|a| a[2]));
    let travel_sp = series(&|p| {
        p.setpoint
            .filter(|s| s.mode == HeliMode::Gesture)
            .map(|s| s.travel_deg)
    });
    let elev_sp = series(&|p| p.setpoint.map(|s| s.elevation_deg));
    let all = [&travel, &elev, &pitch, &travel_sp, &elev_sp];
    let (lo, hi) = all
        .iter()
        .flat_map(|s| s.iter().map(|p| p.1))
        .fold((-10.0f64, 10.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.1 * (hi - lo);
    let (lo, hi) = ((lo - pad).floor(), (hi + pad).ceil());
    // Without colour each series needs its own marker to be told apart; the names go in a
    // row of their own above the plot (ratatui's legend covers the plot and cuts names).
    let (colors, markers) = if t.color {
        (
            [
                Color::Cyan,
                Color::Yellow,
                Color::Magenta,
                Color::Gray,
                Color::Gray,
            ],
            [
                Marker::Braille,
                Marker::Braille,
                Marker::Braille,
                Marker::Dot,
                Marker::Dot,
            ],
        )
    } else {
        (
            [Color::Reset; 5],
            [
                Marker::Braille,
                Marker::Dot,
                Marker::Quadrant,
                Marker::Block,
                Marker::Bar,
            ],
        )
    };
    // travel, elevation, pitch, travel setpoint, elevation setpoint.
    let names = ["travel", "elev", "pitch", "travel sp", "elev sp"];
    let glyph = |m: Marker| match m {
        Marker::Braille => "⣿",
        Marker::Dot => "•",
        Marker::Quadrant => "▚",
        Marker::Block => "█",
        _ => "▄",
    };
    frame.render_widget(
        Paragraph::new(chart_key(
            &names,
            &markers.map(glyph),
            &colors,
            legend.width,
        )),
        legend,
    );
    let data = [&travel, &elev, &pitch, &travel_sp, &elev_sp];
    let kinds = [
        GraphType::Line,
        GraphType::Line,
        GraphType::Line,
        GraphType::Scatter,
        GraphType::Scatter,
    ];
    // Setpoints first so the measured angles draw over them.
    let datasets: Vec<Dataset> = [3, 4, 0, 1, 2]
        .into_iter()
        .map(|i| {
            Dataset::default()
                .name(names[i])
                .marker(markers[i])
                .graph_type(kinds[i])
                .style(Style::new().fg(colors[i]))
                .data(data[i])
        })
        .collect();
    let chart_widget = Chart::new(datasets)
        .legend_position(None)
        .x_axis(
            Axis::default()
                .bounds([0.0, crate::console::app::HISTORY_S])
                .labels([
                    format!("-{:.0} s", crate::console::app::HISTORY_S),
                    "now".to_string(),
                ]),
        )
        .y_axis(
            Axis::default()
                .bounds([lo, hi])
                .labels([format!("{lo:.0}°"), format!("{hi:.0}°")]),
        );
    frame.render_widget(chart_widget, chart);
}

/// The chart's key on one row of `width` cells: each series' glyph and name, spaced as
/// widely as fits; where no spacing fits, the measured angles by a short name and the two
/// setpoints' glyphs together ("█▄ sp"), so no name is ever cut.
pub(super) fn chart_key(
    names: &[&str; 5],
    glyphs: &[&'static str; 5],
    colors: &[Color; 5],
    width: u16,
) -> Line<'static> {
    let styled = |i: usize| Span::styled(glyphs[i], Style::new().fg(colors[i]));
    for gap in ["  ", " "] {
        let mut key: Vec<Span> = Vec::new();
        for (i, name) in names.iter().enumerate() {
            if i > 0 {
                key.push(Span::raw(gap));
            }
            key.push(styled(i));
            key.push(Span::raw(format!(" {name}")));
        }
        let line = Line::from(key);
        if line.width() <= width as usize {
            return line;
        }
    }
    let short = ["trav", "elev", "pitch"];
    let mut key: Vec<Span> = Vec::new();
    for (i, name) in short.iter().enumerate() {
        key.push(styled(i));
        key.push(Span::raw(format!("{name} ")));
    }
    key.push(styled(3));
    key.push(styled(4));
    key.push(Span::raw(" sp"));
    Line::from(key)
}

pub(super) fn draw_ur5(
    u: &crate::platform::ur5::station::Ur5Station,
    hint: Option<String>,
    frame: &mut Frame,
    area: Rect,
    t: &Theme,
) {
    use crate::platform::ur5::kinematics::{forward, position};
    use crate::platform::ur5::scene::WALL_X;
    // The title fits the panel whole (80 columns give it 28 cells).
    let block = Block::bordered().title(if area.width >= 40 {
        " ur5-sim · paint on the wall (Y–Z) "
    } else {
        " ur5-sim · wall (Y–Z) "
    });
    let inner = block.inner(area);
    frame.render_widget(block, area);
    // A narrow panel wraps the figures rather than cutting them.
    let narrow = inner.width < 48;
    let text_rows = if narrow { 9 } else { 6 };
    let [text, chart] =
        Layout::vertical([Constraint::Length(text_rows), Constraint::Min(4)]).areas(inner);
    let tool = forward(&u.sim.controller.q);
    let p = position(&tool);
    let q = u.sim.controller.q;
    let to_wall_mm = (p.x - WALL_X).abs() * 1000.0;
    let q_deg = q.map(|v| format!("{:+.0}", v.to_degrees())).join(" ");
    // Narrow, each figure on a line that holds it whole (80 columns give the panel 28).
    let mut lines = if narrow {
        vec![
            Line::from(format!("x {:+.3} y {:+.3} z {:+.3} m", p.x, p.y, p.z)),
            Line::from(format!("tool {to_wall_mm:.0} mm from the wall")),
            Line::from(format!(
                "errors {:.1} mm, {:.1}°",
                u.e_p_m * 1000.0,
                u.angle_deg
            )),
            Line::from(format!("q° {q_deg}")),
        ]
    } else {
        vec![
            Line::from(format!(
                "tool x {:+.3} y {:+.3} z {:+.3} m, {to_wall_mm:.0} mm to wall",
                p.x, p.y, p.z
            )),
            Line::from(format!(
                "errors: position {:.1} mm, orientation {:.1}°",
                u.e_p_m * 1000.0,
                u.angle_deg
            )),
            Line::from(format!("q [deg] {q_deg}")),
        ]
    };
    if let Some(s) = u.sim.stopped_by {
        lines.push(Line::styled(
            format!("STOPPED: a link touched the {s}"),
            t.alert(),
        ));
    } else if u.last.is_some_and(|c| c.hold) {
        lines.push(Line::styled("holding (zero joint speed, gun off)", t.dim()));
    } else if let Some(h) = hint {
        lines.push(Line::from(h));
    }
    // The chart's legend above it, not over the plot.
    lines.push(Line::styled("⣿ paint  █ tool", t.dim()));
    frame.render_widget(
        Paragraph::new(lines).wrap(ratatui::widgets::Wrap { trim: true }),
        text,
    );
    let paint: Vec<(f64, f64)> = u
        .sim
        .scene
        .paint
        .iter()
        .filter(|p| (p[0] - WALL_X).abs() < 1e-3)
        .map(|p| (p[1], p[2]))
        .collect();
    let tool_pt = [(p.y, p.z)];
    let color = |c: Color| if t.color { c } else { Color::Reset };
    let datasets = vec![
        Dataset::default()
            .name("paint")
            .marker(Marker::Braille)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(color(Color::Cyan)))
            .data(&paint),
        Dataset::default()
            .name("tool")
            .marker(Marker::Block)
            .graph_type(GraphType::Scatter)
            .style(Style::new().fg(color(Color::Yellow)))
            .data(&tool_pt),
    ];
    frame.render_widget(
        Chart::new(datasets)
            .legend_position(None)
            .x_axis(
                Axis::default()
                    .bounds([-0.5, 0.5])
                    .labels(["y −0.5 m".to_string(), "+0.5 m".to_string()]),
            )
            .y_axis(
                Axis::default()
                    .bounds([0.0, 0.8])
                    .labels(["z 0".to_string(), "0.8 m".to_string()]),
            ),
        chart,
    );
}
