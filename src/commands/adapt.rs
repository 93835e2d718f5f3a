//! `eval --train-each … --sync K | --recalibrate K… | --online-feedback P`: the adaptation
//! experiments on real cross-session data, one table per adaptation.

use super::shared::{for_each_file, progress_bars};
use crate::cli::DayArgs;
use anyhow::{Context, Result};
use myopilot::hgr::{self, Hyper, TimePoint};
use myopilot::profile::Profile;
use myopilot::session::{read_epn, EpnUser, Split};
use myopilot::signal::{Featurizer, FeaturizerConfig};
use myopilot::study;
use myopilot::study::day::{adapt_and_score, Adaptation, Base, DayOutcome};
use std::io::Write;
use std::path::{Path, PathBuf};

impl DayArgs {
    /// The adaptations asked for, in order.
    pub fn adaptations(&self) -> Result<Vec<Adaptation>> {
        let mut v = Vec::new();
        if let Some(k) = self.sync {
            anyhow::ensure!(k >= 1, "--sync {k}: at least one take");
            v.push(Adaptation::Sync(k));
        }
        for &k in &self.recalibrate {
            anyhow::ensure!(k <= 10, "--recalibrate {k}: at most 10 takes per gesture");
            v.push(Adaptation::Recalibrate(k));
        }
        if let Some(p) = self.online_feedback {
            anyhow::ensure!(
                p.is_finite() && (0.0..=1.0).contains(&p),
                "--online-feedback {p}: a fraction in [0, 1]"
            );
            v.push(Adaptation::OnlineFeedback(p));
        }
        if self.own_sessions {
            v.push(Adaptation::OwnSessions);
        }
        Ok(v)
    }
}

/// The user's base model: from `models/<user>` when there, else trained (and stored there).
fn base_model(user: &EpnUser, h: &Hyper, models: Option<&Path>) -> Result<(Profile, f64, bool)> {
    let dir = models.map(|m| m.join(&user.name));
    if let Some(d) = dir.as_ref().filter(|d| d.join("profile.toml").is_file()) {
        let p = Profile::load(d)?;
        anyhow::ensure!(
            p.file.training == *h,
            "{}: trained with other settings than this run's; remove it or use another --models",
            d.display()
        );
        return Ok((p, 0.0, true));
    }
    let channels = hgr::channels_for(user);
    let mut f = Featurizer::new(FeaturizerConfig {
        channels,
        ..FeaturizerConfig::default()
    })?;
    let training = hgr::episodes(user, Split::Training, &mut f);
    let net = h.net_config(channels.count());
    let started = std::time::Instant::now();
    let trained =
        hgr::train(&training, net, h, |_| {}).with_context(|| format!("user {}", user.name))?;
    let train_s = started.elapsed().as_secs_f64();
    let file = myopilot::profile::ProfileFile::trained(
        &user.name,
        format!("{} (trainingSamples)", user.path.display()),
        channels,
        trained.net.config(),
        *h,
        hgr::adapt::reference_from(
            &user.split(Split::Training).collect::<Vec<_>>(),
            myopilot::gesture::Gesture::WaveOut,
        )
        .ok(),
    );
    let d = dir.unwrap_or_else(|| std::env::temp_dir().join("myopilot-day").join(&user.name));
    if models.is_some() {
        Profile::save(
            &d,
            &file,
            &trained.varmap,
            &serde_json::json!({"train_s": train_s}),
        )?;
    }
    Ok((
        Profile {
            dir: d,
            file,
            net: trained.net,
            varmap: trained.varmap,
        },
        train_s,
        false,
    ))
}

/// A table's title in words; `given`: adapting a given base model (no old takes to replay,
/// its rotation applied clear or not, as `adapt_and_score` does with `Base::Given`).
fn title(a: Adaptation, given: bool) -> String {
    match a {
        Adaptation::Recalibrate(k) if given && k > 0 => format!(
            "recalibrate K = {k}: fine-tuning the given model on the first {k} take(s) of each gesture alone (left out of scoring), after the rotation their waveOut take(s) show against its reference"
        ),
        Adaptation::Sync(k) => format!(
            "rotation correction from the first {k} waveOut take(s) of the new session (left out of scoring; the pattern's estimate checked by the model within ±{} pod), no retraining",
            hgr::adapt::MODEL_CHECK_PODS
        ),
        Adaptation::Recalibrate(0) => {
            "recalibrate K = 0: the frozen model (no new takes)".to_string()
        }
        Adaptation::Recalibrate(k) => format!(
            "recalibrate K = {k}: fine-tuning on the first {k} take(s) of each gesture with old takes replayed (left out of scoring), after the rotation their waveOut take(s) show when it is clear (confidence ≥ {}, correlation ≥ {}), as the console does",
            hgr::adapt::MIN_SYNC_CONFIDENCE,
            hgr::adapt::MIN_SYNC_CORRELATION
        ),
        Adaptation::OnlineFeedback(p) => format!(
            "online feedback on {:.0} % of samples, the session in order, each sample scored before its feedback",
            100.0 * p
        ),
        Adaptation::OwnSessions => format!(
            "fine-tuned on the user's own trainingSamples ({} passes, learning rate {}), turned to the model by their waveOut takes; scored frozen on the new session (none of its takes used)",
            study::day::OWN_SESSIONS_EPOCHS,
            study::day::OWN_SESSIONS_LEARNING_RATE
        ),
    }
}

/// One adaptation's table: a row per user (scored takes, rotation, frozen and adapted scores,
/// adaptation time), then mean ± std; `given` as [`title`] takes it.
pub fn print_table(
    out: &mut impl Write,
    a: Adaptation,
    given: bool,
    rows: &[&DayOutcome],
) -> Result<()> {
    writeln!(out, "\n{}", title(a, given))?;
    writeln!(
        out,
        "{:<8} {:>7} {:>28} {:>18} {:>18} {:>9}",
        "user", "scored", "rotation (conf)", "frozen cls/rec %", "adapted cls/rec %", "adapt s"
    )?;
    let pct = |s: &hgr::UserScore| {
        format!(
            "{:.1} / {:.1}",
            100.0 * s.classification,
            100.0 * s.recognition
        )
    };
    for r in rows {
        let rot = r
            .rotation
            .map(|e| format!("{} ({:.2})", e.describe(), e.confidence()))
            .unwrap_or_else(|| "—".into());
        let extra = match r.updates {
            Some((kept, rev, resets)) => {
                format!("  {kept} updates kept, {rev} reverted, {resets} resets")
            }
            None => String::new(),
        };
        writeln!(
            out,
            "{:<8} {:>7} {:>28} {:>18} {:>18} {:>9.2}{extra}",
            r.user,
            r.adapted.samples,
            rot,
            pct(&r.frozen),
            pct(&r.adapted),
            r.adapt_s
        )?;
    }
    let ms = |f: &dyn Fn(&DayOutcome) -> Option<f64>| -> String {
        let v: Vec<f64> = rows
            .iter()
            .filter_map(|r| f(r))
            .map(|x| 100.0 * x)
            .collect();
        if v.is_empty() {
            return "—".into();
        }
        let (m, s) = hgr::mean_std(&v);
        format!("{m:.1} ± {s:.1}")
    };
    writeln!(
        out,
        "mean ± std: frozen {} / {}; adapted {} / {} (classification / recognition %); adapt {:.2} s per user (max {:.2} s)",
        ms(&|r| Some(r.frozen.classification)),
        ms(&|r| Some(r.frozen.recognition)),
        ms(&|r| Some(r.adapted.classification)),
        ms(&|r| Some(r.adapted.recognition)),
        rows.iter().map(|r| r.adapt_s).sum::<f64>() / rows.len().max(1) as f64,
        rows.iter().map(|r| r.adapt_s).fold(0.0, f64::max),
    )?;
    let mut events = hgr::event_figures::EventFigures::default();
    for r in rows {
        events.merge(&r.console_events);
    }
    if events.takes > 0 {
        writeln!(
            out,
            "the console's events after the adaptation (onset decider first, where the adapted profile has one): {}",
            events.line()
        )?;
    }
    Ok(())
}

/// [`print_table`] for each adaptation: `per_user` holds one outcome per adaptation per user.
pub fn print_tables(
    out: &mut impl Write,
    adaptations: &[Adaptation],
    given: bool,
    per_user: &[Vec<DayOutcome>],
) -> Result<()> {
    for (k, &a) in adaptations.iter().enumerate() {
        let rows: Vec<&DayOutcome> = per_user.iter().filter_map(|v| v.get(k)).collect();
        print_table(out, a, given, &rows)?;
    }
    Ok(())
}

/// A short name of an adaptation, as its flag says it (`sync 1`, `recalibrate 2`,
/// `online feedback 0.5`): for progress lines.
pub fn short_name(a: Adaptation) -> String {
    match a {
        Adaptation::Sync(k) => format!("sync {k}"),
        Adaptation::Recalibrate(k) => format!("recalibrate {k}"),
        Adaptation::OnlineFeedback(p) => format!("online feedback {p}"),
        Adaptation::OwnSessions => "own sessions".to_string(),
    }
}

/// A base profile read for `eval --base DIR`: the profile and its sync reference (the frame
/// users are turned to), and what it is in words.
pub struct LoadedBase {
    profile: Profile,
    reference: hgr::adapt::SyncReference,
    what: String,
}

impl LoadedBase {
    /// Reads the profile in `dir`; one without a `[sync]` reference is refused.
    pub fn load(dir: &Path) -> Result<LoadedBase> {
        let p = Profile::load(dir)?;
        let Some(reference) = p.file.sync.clone() else {
            anyhow::bail!(
                "{}: the profile has no [sync] reference to turn users to (train it with waveOut takes, or train --general)",
                dir.join("profile.toml").display()
            );
        };
        let what = format!(
            "{} ({}{})",
            dir.display(),
            if p.file.general.is_some() {
                "a general model, "
            } else {
                ""
            },
            p.file.trained_on
        );
        Ok(LoadedBase {
            profile: p,
            reference,
            what,
        })
    }

    /// The base as the adaptations take it, fine-tuned by `fine_tune` in a recalibration, on
    /// `threads` threads (this run's `--threads`, not the ones it was trained on).
    pub fn given(
        &self,
        fine_tune: myopilot::hgr::adapt::Recalibration,
        threads: usize,
    ) -> GivenBase<'_> {
        let p = &self.profile;
        GivenBase {
            net: &p.net,
            varmap: &p.varmap,
            reference: &self.reference,
            channels: p.file.featurizer.channels,
            hyper: Hyper {
                threads,
                ..p.file.training
            },
            fine_tune,
            what: self.what.clone(),
        }
    }
}

/// A given base model that every user is adapted from (`eval --base`, a fold's general
/// model) instead of a model trained per user.
pub struct GivenBase<'a> {
    /// The network.
    pub net: &'a myopilot::hgr::QNetwork,
    /// Its weights.
    pub varmap: &'a candle_nn::VarMap,
    /// Its sync reference (a general model's canonical one).
    pub reference: &'a myopilot::hgr::adapt::SyncReference,
    /// The channels it takes.
    pub channels: myopilot::signal::ChannelSet,
    /// The settings it was trained with (recalibration continues with its method), but the
    /// threads: this run's.
    pub hyper: Hyper,
    /// How a recalibration fine-tunes it (`--fine-tune-epochs`, `--fine-tune-learning-rate`).
    pub fine_tune: myopilot::hgr::adapt::Recalibration,
    /// What it is, in words, for the header.
    pub what: String,
}

/// Runs the adaptations over every user file, prints one table per adaptation and returns the
/// outcomes: one list per user (in `files` order), one outcome per adaptation (in
/// [`DayArgs::adaptations`] order), each with the adapted model's answers on exactly its scored
/// samples (for `--responses`). `settings` says in words what the base model is (the header).
/// Progress: a spinner per user on a terminal (stdout and stderr both), else one line per user
/// on stderr as each finishes (CI logs, `| tee`), since a bar drawn nowhere tells nothing.
#[allow(clippy::too_many_arguments)]
pub fn day_eval(
    out: &mut impl Write,
    files: &[PathBuf],
    h: &Hyper,
    settings: &str,
    args: &DayArgs,
    time_point: TimePoint,
    jobs: usize,
    given: Option<&GivenBase<'_>>,
) -> Result<Vec<Vec<DayOutcome>>> {
    let adaptations = args.adaptations()?;
    let live = progress_bars();
    let bars = indicatif::MultiProgress::new();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = for_each_file(files, jobs, |path| {
        let user = read_epn(path)?;
        let bar = if live {
            bars.add(indicatif::ProgressBar::new_spinner())
        } else {
            indicatif::ProgressBar::hidden()
        };
        bar.set_message(format!("{}: base model", user.name));
        let own = match given {
            Some(_) => None,
            None => Some(
                base_model(&user, h, args.models.as_deref())
                    .with_context(|| format!("{}", path.display()))?,
            ),
        };
        let (train_s, cached) = own.as_ref().map_or((0.0, true), |o| (o.1, o.2));
        let mut v: Vec<DayOutcome> = Vec::new();
        for &a in &adaptations {
            bar.set_message(format!("{}: {}", user.name, short_name(a)));
            let (net, varmap, hyper, base) = match (given, &own) {
                (Some(g), _) => (
                    g.net,
                    g.varmap,
                    &g.hyper,
                    Base::Given {
                        reference: g.reference,
                        channels: g.channels,
                        fine_tune: g.fine_tune,
                    },
                ),
                (None, Some((own, _, _))) => (&own.net, &own.varmap, h, Base::Own),
                (None, None) => unreachable!("a base model per user is trained when none is given"),
            };
            let outcome = adapt_and_score(
                &user,
                net,
                varmap,
                hyper,
                a,
                time_point,
                args.allow_reversed,
                &base,
            );
            v.push(outcome.with_context(|| format!("{}", path.display()))?);
        }
        bar.finish_and_clear();
        if !live {
            let k = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            let base_s = if let Some(g) = given {
                g.what.clone()
            } else if cached {
                "base model from --models".to_string()
            } else {
                format!("base model trained in {train_s:.1} s")
            };
            let _ = writeln!(
                std::io::stderr(),
                "user {k}/{} {}: {base_s}; adapted (classification / recognition): {}",
                files.len(),
                user.name,
                adapted_in_words(&v)
            );
        }
        Ok((train_s, cached, v))
    })?;
    let mut per_user = Vec::new();
    let mut trained = Vec::new();
    for (t, cached, v) in results {
        if !cached {
            trained.push(t);
        }
        per_user.push(v);
    }
    match given {
        Some(g) => writeln!(
            out,
            "adaptation of a given base model to each user: {}; testingSamples are the new session, the user's trainingSamples unused",
            g.what
        )?,
        None => writeln!(
            out,
            "cross-session adaptation: base model per user trained on trainingSamples ({settings}){}; testingSamples are the new session",
            if trained.is_empty() {
                " — reused from --models".to_string()
            } else {
                format!(", {:.1} s per user", trained.iter().sum::<f64>() / trained.len() as f64)
            }
        )?,
    }
    for (k, &a) in adaptations.iter().enumerate() {
        let rows: Vec<&DayOutcome> = per_user.iter().filter_map(|v| v.get(k)).collect();
        print_table(out, a, given.is_some(), &rows)?;
        if let (Adaptation::OnlineFeedback(_), Some(path)) = (a, &args.plot_online) {
            plot_online(path, &rows)?;
            writeln!(out, "running accuracy drawn to {}", path.display())?;
        }
    }
    Ok(per_user)
}

/// A user's adapted scores, one per adaptation, for a progress line: `sync 1 80.0 / 75.0 %,
/// recalibrate 2 …`.
fn adapted_in_words(v: &[DayOutcome]) -> String {
    v.iter()
        .map(|o| {
            format!(
                "{} {:.1} / {:.1} %",
                short_name(o.adaptation),
                100.0 * o.adapted.classification,
                100.0 * o.adapted.recognition
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The heading of the within-session tables.
pub const WITHIN_TITLE: &str = "within-session split (per recording session: the adaptation's takes from its start, the rest of the session scored, as eval --within-session K scores it)";

/// Each user of `files` adapted from `given` per recording session
/// ([`myopilot::study::within::adapt_within`]; `allow_reversed` as there) for each of
/// `adaptations`: a line per user on stderr as each finishes, then the [`WITHIN_TITLE`] and
/// one table per adaptation. Returns one list per user (in `files` order), one outcome per
/// adaptation, each with its answers on exactly its scored takes.
pub fn within_eval(
    out: &mut impl Write,
    files: &[PathBuf],
    given: &GivenBase<'_>,
    adaptations: &[Adaptation],
    time_point: TimePoint,
    allow_reversed: bool,
    jobs: usize,
) -> Result<Vec<Vec<DayOutcome>>> {
    use myopilot::study::within::{adapt_within, SessionIndex};
    let base = Base::Given {
        reference: given.reference,
        channels: given.channels,
        fine_tune: given.fine_tune,
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let per_user = for_each_file(files, jobs, |path| {
        let user = read_epn(path)?;
        let index = SessionIndex::find_for(path)?;
        let index = index.as_ref().map(|(_, i)| i);
        let v = adaptations
            .iter()
            .map(|&a| {
                adapt_within(
                    &user,
                    index,
                    a,
                    given.net,
                    given.varmap,
                    &given.hyper,
                    time_point,
                    allow_reversed,
                    &base,
                )
                .with_context(|| format!("{}", path.display()))
            })
            .collect::<Result<Vec<_>>>()?;
        let n = done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let _ = writeln!(
            std::io::stderr(),
            "user {n}/{} {}: within-session, adapted (classification / recognition): {}",
            files.len(),
            user.name,
            adapted_in_words(&v)
        );
        Ok(v)
    })?;
    writeln!(out, "\n{WITHIN_TITLE}:")?;
    print_tables(out, adaptations, true, &per_user)?;
    Ok(per_user)
}

fn plot_online(path: &Path, rows: &[&DayOutcome]) -> Result<()> {
    use myopilot::plot::{panels_svg, Panel, Series};
    let palette = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
    ];
    let mut panels = Vec::new();
    for (which, name) in [(0usize, "frozen"), (1, "with feedback")] {
        let series = rows
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let (f, a) = r.running.as_ref()?;
                let c = if which == 0 { f } else { a };
                Some(Series {
                    label: r.user.clone(),
                    rgb: palette[i % palette.len()],
                    points: c
                        .iter()
                        .enumerate()
                        .map(|(k, v)| ((k + 1) as f64, 100.0 * v))
                        .collect(),
                })
            })
            .collect();
        panels.push(Panel {
            y_desc: format!("{name}: running classification %"),
            series,
        });
    }
    panels_svg(
        path,
        "online feedback: accuracy over the session",
        "samples of the new session, in order",
        &panels,
        false,
    )?;
    Ok(())
}
