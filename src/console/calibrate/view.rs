//! Drawing the Calibrate screen, pure: one panel per phase of the [`Calibration`] (setup, the
//! take's cue, its review with the energy and span, the IMU hold and sweep, training's
//! progress, the held-out report, a recalibration's result, saved or failed).

use super::{named, Calibration, CalibrationMode, Keys, Phase, Take};
use super::{CUE_S, HOLD_S, HOLD_SETTLE_S, LEAD_IN_S, MAX_REPS, SWEEP_S, TAKE_POINTS, TAKE_S};
use crate::console::keymap::{Key, Keymap, Scope};
use crate::console::recalibrate;
use crate::console::Action;
use crate::control::Attitude;
use crate::gesture::{Gesture, GESTURE_COUNT};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{
    Axis, Block, Chart, Dataset, GraphType, LineGauge, Paragraph, Sparkline, Wrap,
};

/// Text panels wrap at the screen's width (80 columns would cut their ends), keeping the
/// leading spaces that align the report's table.
const WRAP: Wrap = Wrap { trim: false };
use ratatui::Frame;

/// A progress bar with its words before it, never over it: a label drawn across the filled
/// part reads as "████702 / 1000 points ███" without colour.
fn progress(ratio: f64, label: String) -> LineGauge<'static> {
    LineGauge::default()
        .ratio(ratio.clamp(0.0, 1.0))
        .label(label)
        .filled_symbol("█")
        .unfilled_symbol("░")
}

/// What the Calibrate screen shows of the console beside the calibration.
pub struct ViewCtx<'a> {
    /// The line naming the source (see [`source_line`]).
    pub source_line: &'static str,
    /// EMG envelope per channel, 0..1 (bars while a take records).
    pub envelope: &'a [f32; 8],
    /// The latest forearm attitude (the IMU step).
    pub attitude: Option<Attitude>,
    /// Console time, seconds (training's time left).
    pub clock_s: f64,
    /// Scripts: no wall-clock figures on screen.
    pub deterministic: bool,
    /// The keymap in use: the keys the screen's sentences name.
    pub keymap: &'a Keymap,
}

/// The line naming the source the takes come from (the live armband first, as the console
/// picks it).
pub fn source_line(live: bool, synthetic: bool, player: bool) -> &'static str {
    match (live, player, synthetic) {
        (true, _, _) => "Source: the live armband.",
        (false, _, true) => {
            "Source: synthetic practice armband (no real EMG: for learning the flow)."
        }
        (false, true, _) => "Source: a replayed session (its EMG does not follow the cues).",
        _ => "Source: none.",
    }
}

fn energy_row(take: &Take, width: usize) -> (Vec<u64>, String) {
    let n = take.energy.len().max(1);
    let bins: Vec<u64> = (0..width)
        .map(|c| {
            let a = c * n / width;
            let b = ((c + 1) * n / width).max(a + 1).min(n);
            let m = take.energy[a.min(n - 1)..b]
                .iter()
                .copied()
                .fold(0.0f32, f32::max);
            (m * 1000.0) as u64
        })
        .collect();
    let mut marks = vec![' '; width];
    if let Some((a, b)) = take.span {
        let ca = a * width / n;
        let cb = (b * width / n).min(width.saturating_sub(1));
        for m in marks.iter_mut().take(cb + 1).skip(ca) {
            *m = '─';
        }
        marks[ca.min(width - 1)] = '[';
        marks[cb] = ']';
    }
    (bins, marks.into_iter().collect())
}

/// The time axis under a take's energy plot of `width` columns over `n` points at 200 Hz: a
/// tick label per whole second at its column ("0 s" at the left), skipped where it would
/// overlap the one before.
pub fn time_axis(n: usize, width: usize) -> String {
    let mut row = vec![' '; width];
    let n = n.max(1);
    let mut free = 0;
    for s in 0..=n / 200 {
        let label: Vec<char> = if s == 0 { "0 s".into() } else { s.to_string() }
            .chars()
            .collect();
        let c = (s * 200 * width / n).min(width.saturating_sub(label.len()));
        if c < free || c + label.len() > width {
            continue;
        }
        row[c..c + label.len()].copy_from_slice(&label);
        free = c + label.len() + 1;
    }
    row.into_iter().collect()
}

/// Draw the Calibrate screen: `cal` as it is, with what `ctx` shows of the console.
pub fn draw(cal: &Calibration, ctx: &ViewCtx<'_>, frame: &mut Frame, area: Rect) {
    let block = Block::bordered().title(if cal.recalibrate {
        " recalibrate the profile in use "
    } else {
        " calibrate a new user "
    });
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let keys = Keys(ctx.keymap);
    let (accept, redo) = (keys.of(Action::Accept), keys.of(Action::Redo));
    let nudge = keys.pair(Action::NudgeEarlier, Action::NudgeLater);
    let start = keys.of(Action::StartTake);
    let recal = keys.of(Action::Recalibrate);
    match &cal.phase {
        Phase::Setup if cal.recalibrate => {
            let lines = vec![
                Line::from(""),
                Line::styled(format!("Recalibrate {} (the profile in use)", cal.name), bold),
                reps_line("Takes per gesture", 1, cal, &keys),
                Line::from(""),
                Line::from("For the day the armband sits differently: the network is trained a little further"),
                Line::from("on the new takes, old takes replayed (seconds)."),
                Line::from(format!(
                    "The model before is kept: {} in Operate goes back to it.",
                    named(
                        ctx.keymap.key_for(Scope::Operate, Action::RevertModel),
                        Key::prose
                    )
                )),
                Line::from(""),
                Line::styled(format!("{start} to start · {recal} back to a new user"), bold),
                Line::from(ctx.source_line),
            ];
            frame.render_widget(Paragraph::new(lines).wrap(WRAP), inner);
        }
        Phase::Setup => {
            let modes: Vec<String> = [
                super::CalibrationMode::Full,
                super::CalibrationMode::Quick,
                super::CalibrationMode::SyncOnly,
            ]
            .iter()
            .map(|m| {
                if *m == cal.mode {
                    format!("[{}]", m.name())
                } else {
                    format!(" {} ", m.name())
                }
            })
            .collect();
            let mut lines = vec![
                Line::from(""),
                Line::from(format!("User name: {}▏", cal.name)),
                Line::from(format!("Calibration: {}   ({nudge})", modes.join(" "))),
                Line::from(cal.mode.describe()),
            ];
            match cal.mode {
                super::CalibrationMode::Full => lines.extend([
                    reps_line("Repetitions per gesture", 2, cal, &keys),
                    Line::from(""),
                    Line::from("Each take: relax 1 s, then do the gesture shown for about 3 s, then relax."),
                    Line::from("After each take, check the gesture span drawn on it, nudge it if needed, accept or redo."),
                    Line::from("The last repetition of each gesture is held out to report the accuracy."),
                ]),
                super::CalibrationMode::Quick => lines.extend([
                    Line::from(format!("{} takes of 5 s, one of each gesture.", cal.total())),
                    Line::from(""),
                    Line::from("Each take: relax 1 s, then do the gesture shown for about 3 s, then relax."),
                    Line::from(format!("No take is held out (one of each): try the profile in Operate, recalibrate ({recal}) or run full.")),
                ]),
                super::CalibrationMode::SyncOnly => lines.extend([
                    Line::from("1 take of 5 s: wave out (the hand bent outwards) for about 3 s."),
                    Line::from(""),
                    Line::from("It finds how the armband sits on you against the general model's pod order."),
                ]),
            }
            if !cal.takes.is_empty() {
                lines.push(Line::styled(
                    format!(
                        "{} of {} takes kept: {start} goes on from the next one",
                        cal.takes.len(),
                        cal.total()
                    ),
                    bold,
                ));
            }
            lines.extend([
                Line::from(""),
                Line::styled(format!("Type the name, choose the mode ({nudge}), then {start} starts · {recal} recalibrates the profile in use instead"), bold),
                Line::from(ctx.source_line),
            ]);
            frame.render_widget(Paragraph::new(lines).wrap(WRAP), inner);
        }
        Phase::Recording {
            gesture,
            rep,
            elapsed_s,
            emg,
        } => {
            let [cue, gauge, bars] = Layout::vertical([
                Constraint::Length(5),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            let in_cue = *elapsed_s >= LEAD_IN_S && *elapsed_s < LEAD_IN_S + CUE_S;
            let (text, left) = if *elapsed_s < LEAD_IN_S {
                (format!("relax… {} next", gesture.label()), LEAD_IN_S - elapsed_s)
            } else if in_cue {
                (format!("{} — NOW", gesture.label().to_uppercase()), LEAD_IN_S + CUE_S - elapsed_s)
            } else {
                ("relax".to_string(), (TAKE_S - elapsed_s).max(0.0))
            };
            let done = cal.takes.len();
            frame.render_widget(
                Paragraph::new(vec![
                    Line::from(format!(
                        "take {} of {} — {} repetition {} of {}",
                        done + 1,
                        cal.total(),
                        gesture.label(),
                        rep + 1,
                        cal.reps
                    )),
                    Line::from(""),
                    Line::styled(format!("   {text}   "), bold.add_modifier(Modifier::REVERSED)),
                    Line::from(format!("{left:.1} s")),
                ]),
                cue,
            );
            frame.render_widget(
                progress(
                    elapsed_s / TAKE_S,
                    format!("{} / {TAKE_POINTS} points", emg.len()),
                ),
                gauge,
            );
            let lines: Vec<Line> = ctx
                .envelope
                .iter()
                .enumerate()
                .map(|(i, e)| {
                    let w = (inner.width as usize).saturating_sub(12).max(4);
                    let n = ((e * 4.0).min(1.0) * w as f32) as usize;
                    Line::from(format!("ch{} {}", i + 1, "█".repeat(n)))
                })
                .collect();
            frame.render_widget(Paragraph::new(lines), bars);
        }
        Phase::Review(take) => {
            let w = inner.width.saturating_sub(2) as usize;
            let (bins, marks) = energy_row(take, w.max(10));
            let [head, spark, mark, axis, advice] = Layout::vertical([
                Constraint::Length(2),
                Constraint::Length(4),
                Constraint::Length(1),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            let span_text = match take.span {
                Some((a, b)) => format!("gesture span {:.2}–{:.2} s", a as f64 / 200.0, b as f64 / 200.0),
                None if take.gesture == Gesture::NoGesture => "relax take: no span".into(),
                None => "no gesture span found: [ ] { } draw one".into(),
            };
            frame.render_widget(
                Paragraph::new(vec![
                    Line::from(format!(
                        "take {} of {}: {} repetition {} — {span_text}",
                        cal.takes.len() + 1,
                        cal.total(),
                        take.gesture.label(),
                        take.rep + 1
                    )),
                    Line::from("energy of the take (the span is marked below it):"),
                ]),
                head,
            );
            // A fixed floor for the scale, so a quiet relax take looks quiet.
            let top = bins.iter().copied().max().unwrap_or(0).max(100);
            frame.render_widget(Sparkline::default().max(top).data(&bins), spark);
            frame.render_widget(Paragraph::new(marks), mark);
            frame.render_widget(Paragraph::new(time_axis(take.energy.len(), w.max(10))), axis);
            let mut lines: Vec<Line> = take.advice.iter().map(|a| Line::from(format!("! {a}"))).collect();
            if lines.is_empty() {
                lines.push(Line::from("quality: fine"));
            }
            lines.push(Line::from(""));
            let [s0, s1, e0, e1] = [
                Action::SpanStartEarlier,
                Action::SpanStartLater,
                Action::SpanEndEarlier,
                Action::SpanEndLater,
            ]
            .map(|a| keys.of(a));
            lines.push(Line::styled(
                match take.span {
                    Some(_) => format!("{accept} accept · {redo} redo · {nudge} move the span 0.1 s · {s0} {s1} its start · {e0} {e1} its end"),
                    None if take.gesture == Gesture::NoGesture => format!("{accept} accept · {redo} redo"),
                    None => format!("{redo} redo · {s0} {s1} {e0} {e1} or {nudge} draw a span over the cue window, then move it"),
                },
                bold,
            ));
            frame.render_widget(Paragraph::new(lines).wrap(WRAP), advice);
        }
        Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } => draw_pose(ctx, frame, inner, *sweeping, *elapsed_s, hold.len() + sweep.len()),
        Phase::PoseReview(result) => {
            let mut lines = vec![Line::styled("IMU neutral pose and range", bold), Line::from("")];
            match result {
                Ok((c, advice)) => {
                    let n = c.neutral;
                    lines.push(Line::from(format!(
                        "neutral: roll {:+.1}°  pitch {:+.1}°  yaw {:+.1}°",
                        n.roll_deg, n.pitch_deg, n.yaw_deg
                    )));
                    for (axis, [lo, hi], maps) in [
                        ("pitch", c.pitch_range_deg, "spans the helicopter's elevation range (IMU mode)"),
                        ("roll", c.roll_range_deg, "spans the helicopter's pitch range (IMU mode)"),
                        ("yaw", c.yaw_range_deg, "the UR5 measures from the neutral"),
                    ] {
                        lines.push(Line::from(format!(
                            "{axis:<5} reach {lo:+6.1}° … {hi:+6.1}° from neutral → {maps}"
                        )));
                    }
                    lines.push(Line::from(""));
                    if advice.is_empty() {
                        lines.push(Line::from("quality: fine"));
                    }
                    lines.extend(advice.iter().map(|a| Line::from(format!("! {a}"))));
                    lines.push(Line::from(""));
                    lines.push(Line::styled(format!("{accept} accept · {redo} redo the hold and the sweep"), bold));
                }
                Err(e) => {
                    lines.push(Line::from(format!("! {e}")));
                    lines.push(Line::from(""));
                    lines.push(Line::styled(
                        format!("{accept} go on without IMU calibration (the IMU modes take the first attitude as neutral) · {redo} redo"),
                        bold,
                    ));
                }
            }
            frame.render_widget(Paragraph::new(lines).wrap(WRAP), inner);
        }
        Phase::Training {
            done,
            curve,
            started_s,
            ..
        } => {
            let total = cal.hyper.epochs.max(1);
            let what = if cal.mode == CalibrationMode::Full {
                format!(
                    "training {}'s model on {} takes ({:?}, {} epochs)…",
                    cal.name,
                    cal.takes.len(),
                    cal.hyper.method,
                    total
                )
            } else {
                // The quick fine-tune runs on the worker in one go (`from_general`'s passes).
                format!(
                    "fine-tuning the general model to {}'s {} takes ({} passes)…",
                    cal.name,
                    cal.takes.len(),
                    crate::hgr::adapt::Recalibration::from_general().epochs
                )
            };
            let mut lines = vec![Line::from(what)];
            if !ctx.deterministic && *done > 0 {
                let per = (ctx.clock_s - started_s) / *done as f64;
                lines.push(Line::from(format!(
                    "about {:.0} s left",
                    per * (total - done) as f64
                )));
            }
            let [text, gauge, spark] = Layout::vertical([
                Constraint::Length(3),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            frame.render_widget(Paragraph::new(lines), text);
            frame.render_widget(
                progress(
                    *done as f64 / total as f64,
                    format!("epoch {done} / {total}"),
                ),
                gauge,
            );
            training_charts(curve, total, frame, spark);
        }
        Phase::Report {
            outcome,
            selected,
            confirm_all,
        } => {
            let s = &outcome.score;
            let mut lines = vec![
                Line::from(format!(
                    "held-out takes: {}   classification {:.1} % (the take's gesture named)   recognition {:.1} % (and when it was made)   (trained in {:.1} s)",
                    s.samples,
                    100.0 * s.classification,
                    100.0 * s.recognition,
                    if ctx.deterministic { 0.0 } else { outcome.train_s }
                )),
                Line::from(""),
                Line::styled("true \\ predicted  relax  wIn   wOut  fist  open  pinch   accuracy", bold),
            ];
            for g in Gesture::ALL {
                let row = s.confusion[g.index()];
                let n: usize = row.iter().sum();
                let acc = if n > 0 {
                    format!("{:5.1} %", 100.0 * row[g.index()] as f64 / n as f64)
                } else {
                    "   —".into()
                };
                let cells: String = row.iter().map(|c| format!("{c:>6}")).collect();
                let marker = if *selected == g.index() { "▶" } else { " " };
                lines.push(Line::from(format!("{marker}{:<16}{cells}   {acc}", g.label())));
            }
            lines.push(Line::from(format!(
                "{}all gestures",
                if *selected == GESTURE_COUNT { "▶" } else { " " }
            )));
            // The profile's check: what Operate will mark as unsure.
            let check = crate::hgr::check::TakeCheck::new(
                crate::hgr::check::CheckUnit::Takes,
                true,
                &s.confusion,
            );
            let unsure: Vec<&str> = check.not_sure().into_iter().map(|g| g.label()).collect();
            lines.push(Line::from(if unsure.is_empty() {
                "Operate marks no gesture unsure.".to_string()
            } else {
                format!(
                    "Operate marks as unsure: {} (under {:.0} % right either way on the held-out takes).",
                    unsure.join(", "),
                    100.0 * crate::hgr::check::SURE_SHARE
                )
            }));
            lines.push(Line::from(""));
            lines.push(if *confirm_all {
                Line::styled(
                    format!("Redo all {} takes? {accept} redo them all · {redo} keep them", cal.takes.len()),
                    bold.add_modifier(Modifier::REVERSED),
                )
            } else {
                Line::styled(
                    format!(
                        "{accept} accept and save the profile · {redo} redo the gesture marked ▶ ({}/{} choose)",
                        keys.spelled(Action::NudgeEarlier),
                        keys.spelled(Action::NudgeLater)
                    ),
                    bold,
                )
            });
            frame.render_widget(Paragraph::new(lines).wrap(WRAP), inner);
        }
        Phase::Recalibrated(r) if !cal.recalibrate => frame.render_widget(
            Paragraph::new(recalibrate::general_result_lines(
                r,
                &cal.name,
                cal.mode,
                ctx.deterministic,
            ))
            .wrap(WRAP),
            inner,
        ),
        Phase::Recalibrated(r) => frame.render_widget(
            Paragraph::new(recalibrate::result_lines(r, &cal.name, ctx.deterministic)).wrap(WRAP),
            inner,
        ),
        Phase::Saving { name, .. } => frame.render_widget(
            Paragraph::new(vec![Line::from(format!(
                "saving {name}'s new model version …"
            ))])
            .wrap(WRAP),
            inner,
        ),
        Phase::Saved(dir, said) => frame.render_widget(
            Paragraph::new(vec![
                // A new version (or the bundled demo's, kept for this session) says what it did.
                Line::from(match said {
                    Some(said) => format!("{said}; it is the model in use now."),
                    None => format!("saved profile {dir} (profiles/{dir}/ with its calibration recordings); it is now the profile in use."),
                }),
                Line::from(format!(
                    "{start} starts another calibration; {} goes to Operate.",
                    named(
                        ctx.keymap.command_key_for(Scope::Calibrate, Action::ShowOperate),
                        Key::prose
                    )
                )),
            ])
            .wrap(WRAP),
            inner,
        ),
        Phase::Failed(m) => frame.render_widget(
            Paragraph::new(vec![
                Line::from(m.clone()),
                Line::from(format!("{start} starts again.")),
            ]),
            inner,
        ),
    }
}

/// Training's progress as two charts side by side over the whole height: the training windows'
/// accuracy (0–100 %) and the mean loss, each per epoch on an axis of all `total` epochs (so
/// the lines grow as epochs finish and any number of epochs fits the width).
fn training_charts(curve: &[(f64, f64)], total: usize, frame: &mut Frame, area: Rect) {
    let [left, right] = Layout::horizontal([Constraint::Fill(1), Constraint::Fill(1)]).areas(area);
    let total_f = total.max(1) as f64;
    let acc: Vec<(f64, f64)> = curve
        .iter()
        .enumerate()
        .map(|(i, (a, _))| ((i + 1) as f64, 100.0 * a))
        .collect();
    let loss: Vec<(f64, f64)> = curve
        .iter()
        .enumerate()
        .filter(|(_, (_, l))| l.is_finite())
        .map(|(i, (_, l))| ((i + 1) as f64, *l))
        .collect();
    let top = loss.iter().map(|p| p.1).fold(0.0f64, f64::max);
    let top = if top > 0.0 { top * 1.1 } else { 1.0 };
    let epoch_axis = || {
        Axis::default()
            .title("epoch")
            .bounds([0.0, total_f])
            .labels([
                "0".to_string(),
                format!("{}", total.div_ceil(2)),
                format!("{total}"),
            ])
    };
    fn chart<'a>(title: &'a str, data: &'a [(f64, f64)], x: Axis<'a>, y: Axis<'a>) -> Chart<'a> {
        Chart::new(vec![Dataset::default()
            .marker(Marker::Braille)
            .graph_type(GraphType::Line)
            .data(data)])
        .block(Block::bordered().title(title))
        .legend_position(None)
        .x_axis(x)
        .y_axis(y)
    }
    frame.render_widget(
        chart(
            " training windows' accuracy ",
            &acc,
            epoch_axis(),
            Axis::default()
                .bounds([0.0, 100.0])
                .labels(["0 %", "50 %", "100 %"]),
        ),
        left,
    );
    frame.render_widget(
        chart(
            " training loss ",
            &loss,
            epoch_axis(),
            Axis::default().bounds([0.0, top]).labels([
                "0".to_string(),
                format!("{:.2}", top / 2.0),
                format!("{top:.2}"),
            ]),
        ),
        right,
    );
}

fn draw_pose(
    ctx: &ViewCtx<'_>,
    frame: &mut Frame,
    area: Rect,
    sweeping: bool,
    elapsed_s: f64,
    samples: usize,
) {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let (text, left, total) = if !sweeping && elapsed_s < HOLD_SETTLE_S {
        (
            "get ready: forearm as you will fly (level, relaxed)".to_string(),
            HOLD_SETTLE_S + HOLD_S - elapsed_s,
            HOLD_SETTLE_S + HOLD_S,
        )
    } else if !sweeping {
        (
            "HOLD STILL — this is your neutral pose".to_string(),
            HOLD_SETTLE_S + HOLD_S - elapsed_s,
            HOLD_SETTLE_S + HOLD_S,
        )
    } else {
        (
            "SWEEP — raise, lower, roll the wrist both ways, as far as is comfortable".to_string(),
            SWEEP_S - elapsed_s,
            SWEEP_S,
        )
    };
    let [cue, gauge, now] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(1),
        Constraint::Min(2),
    ])
    .areas(area);
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(format!(
                "IMU step {} of 2 — {} (for the IMU modes)",
                if sweeping { 2 } else { 1 },
                if sweeping { "range" } else { "neutral pose" }
            )),
            Line::from(""),
            Line::styled(
                format!("   {text}   "),
                bold.add_modifier(Modifier::REVERSED),
            ),
            Line::from(format!("{:.1} s", left.max(0.0))),
        ])
        .wrap(WRAP),
        cue,
    );
    frame.render_widget(
        progress(elapsed_s / total, format!("{samples} IMU samples")),
        gauge,
    );
    let attitude = match ctx.attitude {
        Some(a) => format!(
            "forearm now: roll {:+.1}°  pitch {:+.1}°  yaw {:+.1}°",
            a.roll_deg, a.pitch_deg, a.yaw_deg
        ),
        None => "forearm now: no IMU data yet".into(),
    };
    frame.render_widget(Paragraph::new(attitude), now);
}

/// The setup's line of repetitions: how many per gesture (and the keys' range from `min`),
/// and the takes that makes.
fn reps_line(label: &str, min: usize, cal: &Calibration, keys: &Keys<'_>) -> Line<'static> {
    Line::from(format!(
        "{label}: {} ({}/{}, {min}..{MAX_REPS})   → {} takes of 5 s",
        cal.reps,
        keys.spelled(Action::MoreReps),
        keys.spelled(Action::FewerReps),
        cal.total()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn training_screen(w: u16, h: u16, epochs: usize) -> String {
        let mut cal = Calibration::new(crate::hgr::Hyper::default());
        cal.name = "bo".into();
        cal.hyper.epochs = epochs;
        let curve: Vec<(f64, f64)> = (0..epochs)
            .map(|i| (0.3 + 0.6 * i as f64 / epochs as f64, 1.8 / (1.0 + i as f64)))
            .collect();
        cal.phase = Phase::Training {
            done: epochs,
            curve,
            started_s: 0.0,
            job: crate::console::job_result::JobId::next(),
        };
        screen(&cal, &Keymap::default_keymap(), w, h)
    }

    fn screen(cal: &Calibration, keymap: &Keymap, w: u16, h: u16) -> String {
        let envelope = [0.0f32; 8];
        let ctx = ViewCtx {
            source_line: "",
            envelope: &envelope,
            attitude: None,
            clock_s: 0.0,
            deterministic: true,
            keymap,
        };
        let mut t =
            ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).expect("terminal");
        t.draw(|f| draw(cal, &ctx, f, f.area())).expect("draw");
        crate::console::script::screen_text(&t)
    }

    #[test]
    fn the_sentences_name_the_keys_of_the_keymap_in_use() {
        let mut cal = Calibration::new(crate::hgr::Hyper::default());
        cal.phase = Phase::Failed("no armband".into());
        let default = Keymap::default_keymap();
        assert!(screen(&cal, &default, 80, 8).contains("Enter starts again."));
        let mut remapped = Keymap::default_keymap();
        remapped
            .overlay(
                "[calibrate]\nenter = \"none\"\ns = \"start_take\"\nleft = \"none\"\nright = \"none\"\nh = \"nudge_earlier\"\nl = \"nudge_later\"\ntab = \"none\"\nctrl-r = \"recalibrate\"\n",
                "test",
            )
            .expect("keymap");
        let failed = screen(&cal, &remapped, 80, 8);
        assert!(failed.contains("s starts again."), "{failed}");
        cal.phase = Phase::Setup;
        let setup = screen(&cal, &remapped, 160, 24);
        for want in ["(h/l)", "then s starts", "ctrl-r recalibrates"] {
            assert!(setup.contains(want), "{want}:\n{setup}");
        }
        let setup = screen(&cal, &default, 160, 24);
        assert!(
            setup.contains("(←/→), then Enter starts · Tab recalibrates"),
            "{setup}"
        );
    }

    #[test]
    fn the_training_line_names_what_each_mode_trains() {
        let mut cal = Calibration::new(crate::hgr::Hyper::default());
        cal.name = "bo".into();
        cal.phase = Phase::Training {
            done: 0,
            curve: Vec::new(),
            started_s: 0.0,
            job: crate::console::job_result::JobId::next(),
        };
        cal.mode = CalibrationMode::Full;
        let full = screen(&cal, &Keymap::default_keymap(), 100, 12);
        assert!(full.contains("training bo's model on 0 takes"), "{full}");
        cal.mode = CalibrationMode::Quick;
        let quick = screen(&cal, &Keymap::default_keymap(), 100, 12);
        assert!(
            quick.contains("fine-tuning the general model to bo's 0 takes (4 passes)"),
            "{quick}"
        );
    }

    #[test]
    fn the_training_charts_have_axes_and_use_the_height() {
        let s = training_screen(80, 20, 8);
        for want in ["epoch", "100 %", "0 %", "training loss", "accuracy"] {
            assert!(s.contains(want), "{want}:\n{s}");
        }
        // At 160×48 (the body of 160×50) the charts fill the screen: few empty rows.
        let s = training_screen(160, 48, 8);
        let empty = s
            .lines()
            .filter(|l| l.trim_matches([' ', '│']).is_empty())
            .count();
        assert!(empty < 10, "{empty} empty rows:\n{s}");
        // Many epochs fit the width (a line, not a bar per epoch).
        let s = training_screen(80, 20, 200);
        assert!(s.contains("200"), "{s}");
    }

    #[test]
    fn time_axis_labels_each_second_at_its_column() {
        let a = time_axis(1000, 50);
        assert_eq!(a.chars().count(), 50);
        assert!(a.starts_with("0 s"), "{a:?}");
        for s in 1..5 {
            assert_eq!(
                a.chars().nth(s * 10),
                char::from_digit(s as u32, 10),
                "{a:?}"
            );
        }
        // The last label is pulled in to fit.
        assert!(a.ends_with('5'), "{a:?}");
        // Too narrow for every label: none overlaps.
        assert!(time_axis(1000, 10).starts_with("0 s"));
    }
}
