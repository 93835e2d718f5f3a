//! `eval`: scoring a profile, or the user-specific protocol over many users, with its score
//! tables, confusion matrix, figures and EPN evaluator responses.

use super::shared::{
    epoch_bar, epoch_message, expand_inputs, for_each_file, outcome_report, progress_bars,
    settings_in_words,
};
use crate::cli::EvalArgs;
use anyhow::{bail, Context, Result};
use myopilot::hgr;
use myopilot::session::read_epn;
use myopilot::signal::Featurizer;
use myopilot::study;
use std::io::Write;
use std::path::{Path, PathBuf};

/// EPN files, folders expanded to their `*.json` files.
fn epn_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    expand_inputs(inputs, |n| n.ends_with(".json"), "EPN files (*.json)")
}

/// What a per-sample file holds: the EPN evaluator's responses, or the events the console
/// would fire (`--events`), in the same nesting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PerSample {
    /// `--responses`.
    Responses,
    /// `--events`: `[{"gesture": NAME, "point": P}, …]` per sample.
    Events,
}

impl PerSample {
    /// The answer's value for this file.
    pub fn of(self, a: &hgr::Answer) -> serde_json::Value {
        match self {
            PerSample::Responses => serde_json::to_value(&a.response).unwrap_or_default(),
            PerSample::Events => serde_json::to_value(&a.events).unwrap_or_default(),
        }
    }

    /// Its word in the run's lines.
    pub fn word(self) -> &'static str {
        match self {
            PerSample::Responses => "responses",
            PerSample::Events => "events",
        }
    }
}

/// One user's answers in the EPN evaluator's layout: (user, {"testing": {"idx_N": …}}).
fn answers_json(
    user: &str,
    answers: &[hgr::Answer],
    what: PerSample,
) -> (String, serde_json::Value) {
    let mut testing = serde_json::Map::new();
    for a in answers {
        testing.insert(a.id.clone(), what.of(a));
    }
    (user.to_string(), serde_json::json!({ "testing": testing }))
}

/// The files a run writes per sample: `--responses` and `--events`, each where given.
pub fn per_sample_files(args: &EvalArgs) -> Vec<(PerSample, &Path)> {
    [
        (PerSample::Responses, args.responses.as_deref()),
        (PerSample::Events, args.events.as_deref()),
    ]
    .into_iter()
    .filter_map(|(w, p)| p.map(|p| (w, p)))
    .collect()
}

/// Writes the responses of an adaptation run (`eval --train-each … --sync K | --recalibrate
/// K,… | --online-feedback P --responses FILE`, `--within-session K --base DIR`): for each
/// adaptation, the adapted model's answers on exactly the samples that adaptation scored (the
/// takes used to adapt left out; online feedback scores every sample, before its feedback),
/// each under the split it has in the user's file (`testing`, but for within-session takes).
/// One adaptation: FILE; several: one file each, named by [`adaptation_responses_path`].
/// `per_user`: one list per user, one outcome per adaptation in `adaptations` order.
pub fn write_day_responses(
    out: &mut impl Write,
    path: &Path,
    what: PerSample,
    adaptations: &[study::day::Adaptation],
    per_user: &[Vec<study::day::DayOutcome>],
) -> Result<()> {
    for (k, &a) in adaptations.iter().enumerate() {
        let mut responses = serde_json::Map::new();
        let mut samples = 0;
        for o in per_user.iter().filter_map(|v| v.get(k)) {
            samples += o.answers.len();
            let v = study::within::takes_json(&o.answers, |a| what.of(a));
            responses.insert(o.user.clone(), v);
        }
        let file = if adaptations.len() == 1 {
            path.to_path_buf()
        } else {
            adaptation_responses_path(path, a)
        };
        write_json_atomically(&file, &serde_json::Value::Object(responses))?;
        writeln!(
            out,
            "{} of {} ({samples} scored sample(s)) written to {}",
            what.word(),
            super::adapt::short_name(a),
            file.display()
        )?;
    }
    Ok(())
}

/// FILE with the adaptation before its extension, for one responses file per adaptation:
/// `r.json` → `r.sync-1.json`, `r.recalibrate-2.json`, `r.online-feedback-0.5.json`.
fn adaptation_responses_path(path: &Path, a: study::day::Adaptation) -> PathBuf {
    use study::day::Adaptation;
    let tag = match a {
        Adaptation::Sync(k) => format!("sync-{k}"),
        Adaptation::Recalibrate(k) => format!("recalibrate-{k}"),
        Adaptation::OnlineFeedback(p) => format!("online-feedback-{p}"),
        Adaptation::OwnSessions => "own-sessions".to_string(),
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "responses".into());
    let name = match path.extension() {
        Some(e) => format!("{stem}.{tag}.{}", e.to_string_lossy()),
        None => format!("{stem}.{tag}"),
    };
    path.with_file_name(name)
}

/// JSON to a file through a temporary file and a rename: never half a file.
fn write_json_atomically(path: &Path, value: &serde_json::Value) -> Result<()> {
    Ok(myopilot::session::write_atomically(
        path,
        &serde_json::to_vec(value)?,
    )?)
}

/// The per-user score table with its mean ± std row.
fn print_score_table(out: &mut impl Write, rows: &[(String, f64, hgr::UserScore)]) -> Result<()> {
    writeln!(
        out,
        "{:<10} {:>8} {:>8} {:>16} {:>14} {:>10}",
        "user", "samples", "train s", "classification %", "recognition %", "overlap≥0.7 %"
    )?;
    for (user, secs, s) in rows {
        writeln!(
            out,
            "{:<10} {:>8} {:>8.1} {:>16.1} {:>14.1} {:>10.1}",
            user,
            s.samples,
            secs,
            100.0 * s.classification,
            100.0 * s.recognition,
            100.0 * s.recognition_strict
        )?;
    }
    let col = |f: &dyn Fn(&hgr::UserScore) -> f64| -> (f64, f64) {
        hgr::mean_std(
            &rows
                .iter()
                .map(|(_, _, s)| 100.0 * f(s))
                .collect::<Vec<_>>(),
        )
    };
    let (cm, cs) = col(&|s| s.classification);
    let (rm, rs) = col(&|s| s.recognition);
    let (sm, ss) = col(&|s| s.recognition_strict);
    let (tm, _) = hgr::mean_std(&rows.iter().map(|r| r.1).collect::<Vec<_>>());
    writeln!(
        out,
        "{:<10} {:>8} {:>8.1} {:>9.1} ± {:<4.1} {:>7.1} ± {:<4.1} {:>5.1} ± {:.1}",
        "mean ± std", "", tm, cm, cs, rm, rs, sm, ss
    )?;
    Ok(())
}

/// The confusion matrices of every user, added up.
fn total_confusion(rows: &[(String, f64, hgr::UserScore)]) -> [[usize; 6]; 6] {
    let mut total = [[0usize; 6]; 6];
    for (_, _, s) in rows {
        for (row, add) in total.iter_mut().zip(&s.confusion) {
            for (t, a) in row.iter_mut().zip(add) {
                *t += a;
            }
        }
    }
    total
}

/// The confusion matrix of all users, as a text table.
fn print_confusion(out: &mut impl Write, rows: &[(String, f64, hgr::UserScore)]) -> Result<()> {
    let total = total_confusion(rows);
    writeln!(
        out,
        "confusion (rows: true, columns: predicted), all users:"
    )?;
    let names: Vec<&str> = myopilot::gesture::Gesture::ALL
        .iter()
        .map(|g| g.name())
        .collect();
    writeln!(
        out,
        "{:>10} {}",
        "",
        names.iter().map(|n| format!("{n:>9}")).collect::<String>()
    )?;
    for (i, row) in total.iter().enumerate() {
        writeln!(
            out,
            "{:>10} {}",
            names[i],
            row.iter().map(|v| format!("{v:>9}")).collect::<String>()
        )?;
    }
    Ok(())
}

/// A line about an `eval` run (what runs, where a file went): on stdout, or on stderr under
/// `--json`, whose stdout is the JSON alone.
fn say(out: &mut impl Write, json: bool, line: &str) -> Result<()> {
    if json {
        let _ = writeln!(std::io::stderr(), "{line}");
    } else {
        writeln!(out, "{line}")?;
    }
    Ok(())
}

/// The console's events (the onset decider first, the window recognizer correcting), pooled
/// over `sets`: movement onset → first right event, first events right, takes with none,
/// events per minute of rest (the rest takes and the lead-in before each gesture's onset).
fn print_console_events(
    out: &mut impl Write,
    json: bool,
    sets: &[&hgr::event_figures::EventFigures],
) -> Result<()> {
    let mut all = hgr::event_figures::EventFigures::default();
    for s in sets {
        all.merge(s);
    }
    if all.takes > 0 {
        say(
            out,
            json,
            &format!(
                "the console's events (onset decider first, where the model has one): {}",
                all.line()
            ),
        )?;
    }
    Ok(())
}

/// The streaming recognizer's onset → event delays pooled over every replayed sample of
/// `sets` (one per model), a line per stride (40, then 20 frames): median, 90th percentile,
/// events, and gesture samples that never got the right event.
fn print_delays(out: &mut impl Write, json: bool, sets: &[[hgr::EventDelays; 2]]) -> Result<()> {
    for (k, stride) in [(0usize, 40usize), (1, 20)] {
        let all: Vec<f64> = sets
            .iter()
            .flat_map(|d| d[k].delays_s.iter().copied())
            .collect();
        let missed: usize = sets.iter().map(|d| d[k].missed).sum();
        if let Some((med, p90)) = hgr::median_p90(&all) {
            let line = format!("streaming recognizer, stride {stride}: onset → event median {med:.2} s, 90th percentile {p90:.2} s ({} events, {missed} gesture samples without the right event)", all.len());
            say(out, json, &line)?;
        }
        let moved: Vec<f64> = sets
            .iter()
            .flat_map(|d| d[k].from_movement_s.iter().copied())
            .collect();
        let first_right: usize = sets.iter().map(|d| d[k].first_right).sum();
        let gestures = all.len() + missed;
        let (rest, rest_events): (usize, usize) = sets
            .iter()
            .map(|d| (d[k].rest_samples, d[k].rest_events))
            .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        if let Some((med, p90)) = hgr::median_p90(&moved) {
            let line = format!("streaming recognizer, stride {stride}: movement onset → right event median {med:.2} s, 90th percentile {p90:.2} s; first event right in {:.1} % of {gestures} gesture samples; {rest_events} events in {rest} rest samples", 100.0 * first_right as f64 / gestures.max(1) as f64);
            say(out, json, &line)?;
        }
    }
    Ok(())
}

/// `eval --train-each FILES --within-session K`: per recording session, train on its first K
/// takes of each gesture and score the rest of the session; a progress line per user on
/// stderr, then the score table and confusion matrix (or JSON), and the scored takes'
/// responses with `--responses`.
fn within_session_eval(
    out: &mut impl Write,
    args: &EvalArgs,
    k: usize,
    files: &[PathBuf],
    jobs: usize,
    settings: &super::train::Settings,
) -> Result<()> {
    let h = settings.hyper;
    let time_point = args.time_point;
    say(
        out,
        args.json,
        &format!(
            "within-session protocol: per recording session, train on the first {k} takes of each gesture (and {k} rest chunks), score the rest of the session; {}",
            settings.describe()
        ),
    )?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes = for_each_file(files, jobs, |path| {
        let user = read_epn(path)?;
        let index = study::within::SessionIndex::find_for(path)?;
        let index = index.as_ref().map(|(_, i)| i);
        let o = study::within::train_and_score_within(&user, index, k, &h, time_point)
            .with_context(|| format!("{}", path.display()))?;
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let _ = writeln!(
            std::io::stderr(),
            "user {n}/{} {}: {:.1} / {:.1} % over {} session(s), {} scored takes, in {:.1} s (classification / recognition, train time)",
            files.len(),
            o.user,
            100.0 * o.score.classification,
            100.0 * o.score.recognition,
            o.sessions.len(),
            o.score.samples,
            o.train_s
        );
        Ok(o)
    })?;
    let rows: Vec<_> = outcomes
        .iter()
        .map(|o| (o.user.clone(), o.train_s, o.score.clone()))
        .collect();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&rows)?)?;
    } else {
        print_score_table(out, &rows)?;
        print_confusion(out, &rows)?;
    }
    let delay_sets: Vec<[hgr::EventDelays; 2]> = outcomes
        .iter()
        .flat_map(|o| o.sessions.iter().map(|s| s.delays.clone()))
        .collect();
    print_delays(out, args.json, &delay_sets)?;
    let figures: Vec<_> = outcomes
        .iter()
        .flat_map(|o| o.sessions.iter().map(|s| &s.console_events))
        .collect();
    print_console_events(out, args.json, &figures)?;
    for (what, path) in per_sample_files(args) {
        let pick = |a: &hgr::Answer| what.of(a);
        write_json_atomically(path, &study::within::responses(&outcomes, pick))?;
        say(
            out,
            args.json,
            &format!(
                "{} of the scored takes written to {}",
                what.word(),
                path.display()
            ),
        )?;
    }
    Ok(())
}

/// `eval --train-each FILES --within-session K --base DIR [--sync N]`: per recording session,
/// the base recalibrated on its first K takes of each gesture (and, with `--sync N`, only
/// turned by its first N waveOut takes), the rest of the session scored: the takes
/// [`within_session_eval`] scores at K (at N for the sync), so the figures sit beside training
/// from scratch. The within-session tables as `eval --general` prints them, and the scored
/// takes' responses and events with `--responses` / `--events` (one file per adaptation).
fn within_session_base_eval(
    out: &mut impl Write,
    args: &EvalArgs,
    k: usize,
    files: &[PathBuf],
    jobs: usize,
    base: &super::adapt::LoadedBase,
    threads: usize,
) -> Result<()> {
    use study::day::Adaptation;
    // `--sync N` when given (checked as any run checks it), then the recalibration at K.
    let mut adaptations = args.day.adaptations()?;
    adaptations.push(Adaptation::Recalibrate(k));
    let given = base.given(args.day.fine_tune(), threads);
    writeln!(
        out,
        "within-session adaptation of a given base model: {}; per recording session, recalibrated on its first {k} take(s) of each gesture, the rest of the session scored (the takes eval --within-session {k} scores){}",
        given.what,
        match args.day.sync {
            Some(n) => format!("; --sync {n}: only turned by its first {n} waveOut take(s), the rest after {n} take(s) of each gesture scored"),
            None => String::new(),
        }
    )?;
    let per_user = super::adapt::within_eval(
        out,
        files,
        &given,
        &adaptations,
        args.time_point,
        args.day.allow_reversed,
        jobs,
    )?;
    for (what, path) in per_sample_files(args) {
        write_day_responses(out, path, what, &adaptations, &per_user)?;
    }
    Ok(())
}

/// Refuses, before anything runs, what `--base DIR` cannot serve: one line naming the options.
/// The base is adapted (`--sync`, `--recalibrate`, `--own-sessions`, `--within-session K`),
/// never trained here and never the user's own.
fn refuse_with_base(args: &EvalArgs, dir: &Path) -> Result<()> {
    let d = dir.display();
    let day = &args.day;
    if day.online_feedback.is_some() {
        bail!("--base {d} --online-feedback: online feedback adapts each user's own model (its calibration takes are its check), not a given one");
    }
    if let Some(k) = args.within_session {
        if !day.recalibrate.is_empty() {
            bail!("--within-session {k} --base {d} --recalibrate: with --within-session the base is recalibrated on K = {k} takes of each gesture; leave --recalibrate out (--sync N adds the rotation alone)");
        }
        if day.own_sessions {
            bail!("--within-session {k} --base {d} --own-sessions: within one session there are no earlier sessions to fine-tune on");
        }
    }
    let unserved = [
        (args.json, "--json", "the adaptation tables are text only"),
        (
            args.plot.is_some(),
            "--plot",
            "an adaptation run draws no confusion matrix",
        ),
        (
            args.curves.is_some(),
            "--curves",
            "the base is adapted, not trained: no training curves",
        ),
        (
            day.models.is_some(),
            "--models",
            "every user starts from the given base: no per-user base model to keep",
        ),
    ];
    if let Some((_, flag, why)) = unserved.iter().find(|(given, _, _)| *given) {
        bail!("--base {d} {flag}: {why}");
    }
    Ok(())
}

/// `eval`: a profile scored on a user's testingSamples, or the user-specific protocol over
/// many users (`--train-each`, with its adaptation runs in [`super::adapt`]); the score table
/// and confusion matrix, or JSON.
pub fn eval(out: &mut impl Write, args: &EvalArgs) -> Result<()> {
    let time_point = args.time_point;
    let mut rows = Vec::new();
    // Each user's answers, for the --responses and --events files.
    let mut answered: Vec<(String, Vec<hgr::Answer>)> = Vec::new();
    let mut reports = Vec::new();
    let mut delay_sets: Vec<[hgr::EventDelays; 2]> = Vec::new();
    let mut curves: Vec<(String, Vec<hgr::EpochStats>)> = Vec::new();
    if !args.train_each.is_empty() {
        let settings = args.hyper.resolve(None)?;
        let h = settings.hyper;
        let files = epn_files(&args.train_each)?;
        let jobs = args
            .jobs
            .unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            })
            .clamp(1, files.len().max(1));
        let adaptations = args.day.adaptations()?;
        let fine_tune_flags =
            args.day.fine_tune_epochs.is_some() || args.day.fine_tune_learning_rate.is_some();
        if fine_tune_flags && args.base.is_none() && !args.general {
            bail!("--fine-tune-epochs and --fine-tune-learning-rate set how a given model is fine-tuned: they need --base DIR or --general");
        }
        if args.day.fine_tune_epochs == Some(0)
            || args
                .day
                .fine_tune_learning_rate
                .is_some_and(|r| !(r.is_finite() && r > 0.0))
        {
            bail!("--fine-tune-epochs must be at least 1 and --fine-tune-learning-rate a positive number");
        }
        if let Some(dir) = &args.base {
            refuse_with_base(args, dir)?;
            if adaptations.is_empty() && args.within_session.is_none() {
                bail!(
                    "--base {}: say how each user adapts it: --sync 1, --recalibrate K or --within-session K",
                    dir.display()
                );
            }
        }
        let base = args
            .base
            .as_deref()
            .map(super::adapt::LoadedBase::load)
            .transpose()?;
        if let Some(k) = args.within_session {
            return match &base {
                Some(base) => within_session_base_eval(out, args, k, &files, jobs, base, h.threads),
                None if !adaptations.is_empty() => bail!(
                    "--within-session trains each session anew: it takes no adaptation (--base DIR adapts a given model instead)"
                ),
                None => within_session_eval(out, args, k, &files, jobs, &settings),
            };
        }
        if args.general {
            return super::general::fold_eval(out, args, &files, &settings, jobs);
        }
        if args.day.own_sessions && args.base.is_none() {
            bail!("--own-sessions fine-tunes a given base model: with --base PROFILE or --general");
        }
        let given = base
            .as_ref()
            .map(|b| b.given(args.day.fine_tune(), h.threads));
        if !adaptations.is_empty() {
            let per_user = super::adapt::day_eval(
                out,
                &files,
                &h,
                &settings.describe(),
                &args.day,
                time_point,
                jobs,
                given.as_ref(),
            )?;
            for (what, path) in per_sample_files(args) {
                write_day_responses(out, path, what, &adaptations, &per_user)?;
            }
            return Ok(());
        }
        // What runs, before the run.
        say(
            out,
            args.json,
            &format!(
                "user-specific protocol: train on trainingSamples, score testingSamples; {}",
                settings.describe()
            ),
        )?;
        let live = progress_bars();
        let bars = indicatif::MultiProgress::new();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let outcomes = for_each_file(&files, jobs, |path| {
            let user = read_epn(path)?;
            let bar = if live {
                bars.add(epoch_bar(&user.name, h.epochs))
            } else {
                indicatif::ProgressBar::hidden()
            };
            let o = hgr::train_and_score(&user, &h, time_point, |s| {
                bar.set_message(epoch_message(s, h.method));
                bar.inc(1);
            })
            .with_context(|| format!("{}", path.display()))?;
            bar.finish_and_clear();
            if !live {
                // On a pipe: one line per user as each finishes.
                let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                let _ = writeln!(
                    std::io::stderr(),
                    "user {k}/{} {}: {:.1} / {:.1} % in {:.1} s (classification / recognition, train time)",
                    files.len(),
                    o.user,
                    100.0 * o.score.classification,
                    100.0 * o.score.recognition,
                    o.train_s
                );
            }
            Ok(o)
        })?;
        for o in &outcomes {
            answered.push((o.user.clone(), o.answers.clone()));
            reports.push(outcome_report(o, &h, time_point));
            rows.push((o.user.clone(), o.train_s, o.score.clone()));
            delay_sets.push(o.delays.clone());
            curves.push((o.user.clone(), o.trained.curve.clone()));
        }
        print_delays(out, args.json, &delay_sets)?;
        let figures: Vec<_> = outcomes.iter().map(|o| &o.console_events).collect();
        print_console_events(out, args.json, &figures)?;
    } else {
        let (Some(profile), Some(data)) = (&args.profile, &args.data) else {
            bail!("say what to evaluate: --profile DIR --data USER.json, or --train-each FILES...");
        };
        let p = myopilot::profile::Profile::load(profile)?;
        let user = read_epn(data)?;
        say(
            out,
            args.json,
            &format!(
                "scoring {} on the testingSamples of {}; its model: {}",
                profile.display(),
                data.display(),
                settings_in_words(&p.file.training)
            ),
        )?;
        let mut featurizer = Featurizer::new(p.file.featurizer.featurizer())?;
        let testing = hgr::episodes(&user, myopilot::session::Split::Testing, &mut featurizer);
        if testing.is_empty() {
            bail!("{}: no labelled testingSamples to score", data.display());
        }
        if let Some(o) = testing.first().and_then(|e| e.observations.first()) {
            if o.channels != p.file.network.in_channels {
                bail!(
                    "{}: the profile takes {} channels, this data gives {}",
                    profile.display(),
                    p.file.network.in_channels,
                    o.channels
                );
            }
        }
        let (score, mut answers) = hgr::score(&p.net, &testing, time_point)?;
        // A profile with an onset model fires as the console does: the decider first.
        if let Some(model) = &p.file.onset {
            hgr::decider::onset_first_answers(
                model,
                user.split(myopilot::session::Split::Testing),
                &mut answers,
            );
        }
        answered.push((user.name.clone(), answers));
        rows.push((user.name.clone(), 0.0, score));
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&reports)?)?;
    } else {
        print_score_table(out, &rows)?;
        print_confusion(out, &rows)?;
    }
    if let Some(path) = &args.plot {
        myopilot::plot::confusion_svg(
            path,
            "confusion (rows: true, columns: predicted)",
            &total_confusion(&rows),
        )?;
        say(
            out,
            args.json,
            &format!("confusion matrix drawn to {}", path.display()),
        )?;
    }
    if let Some(path) = &args.curves {
        myopilot::plot::curves_svg(path, "training curves", &curves)?;
        say(
            out,
            args.json,
            &format!("training curves drawn to {}", path.display()),
        )?;
    }
    for (what, path) in per_sample_files(args) {
        let all: serde_json::Map<String, serde_json::Value> = answered
            .iter()
            .map(|(user, answers)| answers_json(user, answers, what))
            .collect();
        write_json_atomically(path, &serde_json::Value::Object(all))?;
        say(
            out,
            args.json,
            &format!("{} written to {}", what.word(), path.display()),
        )?;
    }
    Ok(())
}
