//! `train`, and the training settings `train` and `eval` take from the command line (a preset,
//! a profile's `[training]`, then the flags laid over them).

use super::shared::settings_in_words;
use super::shared::{epoch_bar, epoch_message, method_name, outcome_report, progress_bars};
use crate::cli::{HyperArgs, TrainArgs};
use anyhow::{Context, Result};
use myopilot::hgr::{self, Hyper, Method};
use myopilot::session::read_epn;
use std::io::Write;

/// The preset `train` and `eval` use when none is given (and no profile's `[training]` table
/// is the starting point): the best measured on a new session, the cross-session split of
/// docs/results.md → Recognition (seed 1: 70.1 / 65.4 % classification / recognition, against
/// the `fast` DQN preset's 53.5 / 31.2 %).
const DEFAULT_PRESET: &str = "supervised";

/// The preset `--method dqn` starts from when no `--preset` is given: the DQN with settings
/// made for it (about a minute a user). The default preset's settings with the DQN laid over
/// them would not do: its weight averaging is refused by DQN training.
const DQN_PRESET: &str = "fast";

/// Training settings resolved from the command line, and where they came from.
pub struct Settings {
    /// The settings.
    pub hyper: Hyper,
    /// Where they start from and the flags laid over them, in words, for headers: e.g. "the
    /// supervised preset (the default; the DQN: --method dqn) with --epochs 1".
    pub origin: String,
}

impl Settings {
    /// The origin and the settings in words: what a run's header says runs.
    pub fn describe(&self) -> String {
        format!("{}: {}", self.origin, settings_in_words(&self.hyper))
    }
}

impl HyperArgs {
    /// The starting point with every given value laid over it. The starting point: `--preset`;
    /// else `base` (an existing profile's `[training]`) when `--method` is not given or names
    /// its method; else the preset of `--method` ([`DQN_PRESET`] for dqn), [`DEFAULT_PRESET`]
    /// when no method is given.
    pub fn resolve(&self, base: Option<Hyper>) -> Result<Settings> {
        let method = self.method;
        let preset = |name: &str| {
            Hyper::preset(name).with_context(|| {
                format!("--preset {name:?}: the presets are supervised, fast, paper, dqn")
            })
        };
        let (mut h, origin) = match (&self.preset, base) {
            (Some(name), _) => (preset(name)?, format!("the {name} preset")),
            (None, Some(b)) if method.is_none_or(|m| m == b.method) => {
                (b, "profile.toml's [training]".to_string())
            }
            (None, b) => {
                let name = match method {
                    Some(Method::Dqn) => DQN_PRESET,
                    _ => DEFAULT_PRESET,
                };
                let why = match (method, b) {
                    (None, _) => "the default; the DQN: --method dqn".to_string(),
                    (Some(m), None) => format!("--method {}", method_name(m).to_lowercase()),
                    (Some(m), Some(_)) => format!(
                        "--method {}, not profile.toml's [training] of the other method",
                        method_name(m).to_lowercase()
                    ),
                };
                (preset(name)?, format!("the {name} preset ({why})"))
            }
        };
        let mut changed: Vec<String> = Vec::new();
        if let Some(m) = method {
            if self.preset.is_some() {
                changed.push(format!("--method {}", method_name(m).to_lowercase()));
            }
            h.method = m;
        }
        // The enum-valued flags, said as they were spelled.
        macro_rules! set_enum {
            ($($f:ident),*) => { $( if let Some(v) = self.$f {
                h.$f = v;
                changed.push(format!("--{} {}", stringify!($f).replace('_', "-"), spelled(v)));
            } )* };
        }
        set_enum!(head, replay, recognition_timing);
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = self.$f {
                h.$f = v;
                changed.push(format!("--{} {v}", stringify!($f).replace('_', "-")));
            } )* };
        }
        set!(
            epochs,
            filters,
            learning_rate,
            batch,
            train_every,
            gamma,
            tau,
            buffer,
            epsilon_decay,
            epsilon,
            epsilon_min,
            target_copy_every,
            double_dqn,
            interleave_gestures,
            l2,
            augment_shift,
            augment_gain,
            average_last,
            seed,
            onset_label_points,
            threads
        );
        h.validate()
            .map_err(|m| anyhow::anyhow!("bad training setting: {m}"))?;
        let origin = if changed.is_empty() {
            origin
        } else {
            format!("{origin} with {}", changed.join(" "))
        };
        Ok(Settings { hyper: h, origin })
    }
}

/// How the command line spells `v` (its clap value name).
fn spelled(v: impl clap::ValueEnum) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// `train`: a user's model from their trainingSamples, scored on their testingSamples, saved
/// as a profile.
pub fn train(out: &mut impl Write, args: &TrainArgs) -> Result<()> {
    if args.general {
        return super::general::train_general(out, args);
    }
    let data = match args.data.as_slice() {
        [one] => one.clone(),
        _ => anyhow::bail!(
            "--data: one user's file (many users' files train a general model: add --general)"
        ),
    };
    let toml_path = args.profile.join("profile.toml");
    let previous = std::fs::read_to_string(&toml_path)
        .ok()
        .and_then(|t| toml::from_str::<myopilot::profile::ProfileFile>(&t).ok());
    // A calibrated profile is somebody's work: never replaced without being asked, and then
    // kept in its history.
    if toml_path.exists() && !args.new_version {
        let who = previous
            .as_ref()
            .map(|p| format!(" (user {}, model v{})", p.user, p.model_version))
            .unwrap_or_default();
        anyhow::bail!(
            "{}: holds a profile already{who}; not overwritten: --new-version keeps it in history/ and saves the new model as the next version, or choose another --profile",
            args.profile.display()
        );
    }
    if args.new_version && toml_path.exists() && previous.is_none() {
        anyhow::bail!(
            "{}: not a readable profile, so it cannot be kept as a version: fix or move it first",
            toml_path.display()
        );
    }
    let existing = previous.as_ref().map(|p| p.training);
    let settings = args.hyper.resolve(existing)?;
    let h = settings.hyper;
    let user = read_epn(&data)?;
    let time_point = args.time_point;
    writeln!(
        out,
        "training {} on the trainingSamples of {}; {}",
        user.name,
        data.display(),
        settings.describe()
    )?;
    let live = progress_bars();
    let bar = if live {
        epoch_bar(&user.name, h.epochs)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let started = std::time::Instant::now();
    let outcome = hgr::train_and_score(&user, &h, time_point, |s| {
        if live {
            bar.set_message(epoch_message(s, h.method));
            bar.inc(1);
        } else {
            // On a pipe: one line per epoch, so a log shows the run moving.
            let _ = writeln!(
                std::io::stderr(),
                "{} epoch {}/{}: {} ({:.1} s)",
                user.name,
                s.epoch,
                h.epochs,
                epoch_message(s, h.method),
                started.elapsed().as_secs_f64()
            );
        }
    })
    .with_context(|| format!("{}", data.display()))?;
    bar.finish_and_clear();
    let channels = hgr::channels_for(&user);
    let file = myopilot::profile::ProfileFile {
        heli: Some(myopilot::control::HeliMapping::default()),
        ur5: Some(myopilot::control::ur5::Ur5Mapping::default()),
        // The held-out takes as EPN classified them: Operate marks an unsure gesture.
        check: Some(hgr::check::TakeCheck::new(
            hgr::check::CheckUnit::Takes,
            true,
            &outcome.score.confusion,
        )),
        onset: outcome.onset.clone(),
        ..myopilot::profile::ProfileFile::trained(
            &user.name,
            data.display().to_string(),
            channels,
            outcome.trained.net.config(),
            h,
            hgr::adapt::reference_from(
                &user
                    .split(myopilot::session::Split::Training)
                    .collect::<Vec<_>>(),
                myopilot::gesture::Gesture::WaveOut,
            )
            .ok(),
        )
    };
    let report = outcome_report(&outcome, &h, time_point);
    let saved_as = match &previous {
        Some(old) => myopilot::profile::Profile::save_as_next_version(
            &args.profile,
            old,
            file,
            &outcome.trained.varmap,
            &report,
        )?,
        None => {
            myopilot::profile::Profile::save(
                &args.profile,
                &file,
                &outcome.trained.varmap,
                &report,
            )?;
            file.model_version
        }
    };
    writeln!(
        out,
        "trained {} ({}, {} parameters) in {:.1} s; testingSamples: classification {:.1} %, recognition {:.1} % (overlap ≥ 0.7: {:.1} %); saved {} as model v{saved_as}",
        user.name,
        method_name(h.method),
        hgr::parameter_count(&outcome.trained.varmap),
        outcome.train_s,
        100.0 * outcome.score.classification,
        100.0 * outcome.score.recognition,
        100.0 * outcome.score.recognition_strict,
        args.profile.display()
    )?;
    Ok(())
}
