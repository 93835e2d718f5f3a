//! `train --general`: one network over many users, streamed, with checkpoints and resume; and
//! `eval --general --folds N`: user-disjoint folds, each fold's users met as new people by a
//! general model pretrained on the others.

use super::shared::{expand_inputs, progress_bars, settings_in_words};
use crate::cli::TrainArgs;
use anyhow::{bail, Context, Result};
use myopilot::hgr::{Hyper, TrainError};
use myopilot::profile::{GeneralModel, Profile, ProfileFile};
use myopilot::session::read_epn;
use myopilot::study::general::{
    canonical_frame, user_pattern, Checkpoint, GeneralSettings, GeneralState, GeneralTrainer,
    RunEnd, UserProgress, GENERAL_CHANNELS,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The format line of a checkpoint's `state.json`.
const CHECKPOINT_FORMAT: &str = "myopilot-general-checkpoint";

/// A checkpoint's `state.json`: where the run stands, the users skipped before it began, and
/// the tensors file that goes with it.
#[derive(serde::Serialize, serde::Deserialize)]
struct StateFile {
    format: String,
    state: GeneralState,
    skipped: Vec<String>,
    tensors: String,
}

/// The users a run trains on: the readable ones with a waveOut pattern (file, name), and the
/// ones skipped with why.
pub struct Roster {
    /// Files trained on, in input order.
    pub files: Vec<PathBuf>,
    /// Their users' names.
    pub names: Vec<String>,
    /// Each user's waveOut pattern.
    pub patterns: Vec<[f32; 8]>,
    /// "FILE: why" for each file left out.
    pub skipped: Vec<String>,
}

/// Reads every file once for its user's waveOut pattern (8 numbers kept, the file dropped).
/// A file that cannot be read, or whose user has no usable waveOut take, is skipped with a
/// line on stderr naming it: one bad user among many should not stop a long run. None left
/// is an error.
pub fn roster(files: &[PathBuf]) -> Result<Roster> {
    let mut r = Roster {
        files: Vec::new(),
        names: Vec::new(),
        patterns: Vec::new(),
        skipped: Vec::new(),
    };
    for f in files {
        let got = read_epn(f)
            .map_err(|e| e.to_string())
            .and_then(|u| match user_pattern(&u) {
                Ok(p) => Ok((u.name, p)),
                Err(e) => Err(format!("{}: {e}", f.display())),
            });
        match got {
            Ok((name, p)) => {
                r.files.push(f.clone());
                r.names.push(name);
                r.patterns.push(p);
            }
            Err(why) => {
                let _ = writeln!(std::io::stderr(), "skipping {why}");
                r.skipped.push(why);
            }
        }
    }
    if r.files.is_empty() {
        bail!(
            "no usable user among {} file(s): {}",
            files.len(),
            r.skipped.join("; ")
        );
    }
    Ok(r)
}

fn checkpoint_dir(profile: &Path) -> PathBuf {
    profile.join("checkpoint")
}

/// Saves a checkpoint: the tensors to a new file, then `state.json` naming it (written
/// atomically: the commit point), then older tensor files removed. A crash at any point leaves
/// the previous checkpoint or the new one whole.
fn save_checkpoint(dir: &Path, c: &Checkpoint, skipped: &[String]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    let name = format!("tensors-{}-{}.safetensors", c.state.pass, c.state.steps);
    let path = dir.join(&name);
    candle_core::safetensors::save(&c.tensors, &path)
        .with_context(|| format!("{}: cannot write the checkpoint", path.display()))?;
    let state = StateFile {
        format: CHECKPOINT_FORMAT.into(),
        state: c.state.clone(),
        skipped: skipped.to_vec(),
        tensors: name.clone(),
    };
    myopilot::session::write_atomically(
        &dir.join("state.json"),
        &serde_json::to_vec_pretty(&state)?,
    )?;
    for e in std::fs::read_dir(dir)?.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with("tensors-") && n != name {
            let _ = std::fs::remove_file(e.path());
        }
    }
    Ok(())
}

fn load_checkpoint(dir: &Path) -> Result<(Checkpoint, Vec<String>)> {
    let state_path = dir.join("state.json");
    let text = std::fs::read(&state_path).with_context(|| {
        format!(
            "{}: no checkpoint to resume (run without --resume to start)",
            state_path.display()
        )
    })?;
    let s: StateFile = serde_json::from_slice(&text)
        .map_err(|e| anyhow::anyhow!("{}: not a checkpoint: {e}", state_path.display()))?;
    if s.format != CHECKPOINT_FORMAT {
        bail!(
            "{}: format is {:?}, not {CHECKPOINT_FORMAT:?}",
            state_path.display(),
            s.format
        );
    }
    let tensors_path = dir.join(&s.tensors);
    let tensors = candle_core::safetensors::load(&tensors_path, &candle_core::Device::Cpu)
        .map_err(|e| anyhow::anyhow!("{}: {e}", tensors_path.display()))?;
    Ok((
        Checkpoint {
            state: s.state,
            tensors,
        },
        s.skipped,
    ))
}

/// Progress of a general run: a bar over all user-passes on a terminal (when `bars`), else a
/// line per user on stderr, after `label`, with the elapsed time and an ETA from this run's pace.
struct Progress {
    bar: indicatif::ProgressBar,
    live: bool,
    label: String,
    started: Instant,
    at_start: usize,
}

impl Progress {
    fn new(total: usize, at: usize, label: &str, bars: bool) -> Progress {
        let live = bars && progress_bars();
        let bar = if live {
            let b = indicatif::ProgressBar::new(total as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "general [{bar:24}] {pos}/{len} user-passes {msg} eta {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b.set_position(at as u64);
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        Progress {
            bar,
            live,
            label: label.to_string(),
            started: Instant::now(),
            at_start: at,
        }
    }

    fn user(&self, p: &UserProgress) {
        let at = p.pass * p.users + p.done;
        let total = p.passes * p.users;
        let loss = p
            .block_loss
            .map(|l| format!("; block loss {l:.3}"))
            .unwrap_or_default();
        if self.live {
            self.bar.set_position(at as u64);
            self.bar
                .set_message(format!("pass {}/{} {}{loss}", p.pass + 1, p.passes, p.user));
        } else {
            let elapsed = self.started.elapsed().as_secs_f64();
            let done = at.saturating_sub(self.at_start).max(1);
            let eta = elapsed / done as f64 * total.saturating_sub(at) as f64;
            let _ = writeln!(
                std::io::stderr(),
                "{}pass {}/{}, user {}/{} {}{loss}; {:.0} s elapsed, eta {:.0} s",
                self.label,
                p.pass + 1,
                p.passes,
                p.done,
                p.users,
                p.user,
                elapsed,
                eta
            );
        }
    }
}

/// The `profile.toml` of a general model just trained over the users `names` (in input order),
/// `skipped` naming those left out: its canonical frame as the `[sync]` reference, default
/// command mappings.
fn general_file(names: Vec<String>, skipped: Vec<String>, t: &GeneralTrainer) -> ProfileFile {
    let st = &t.state;
    let n = names.len();
    ProfileFile {
        general: Some(GeneralModel {
            users: names,
            skipped,
            canonical_rounds: st.frame.rounds,
        }),
        heli: Some(myopilot::control::HeliMapping::default()),
        ur5: Some(myopilot::control::ur5::Ur5Mapping::default()),
        ..ProfileFile::trained(
            "general",
            format!("{n} users' trainingSamples (train --general)"),
            GENERAL_CHANNELS,
            t.net.config(),
            st.hyper,
            Some(st.frame.reference.clone()),
        )
    }
}

/// A fold's general model: pretrained here, or read back from `--models DIR/general-fold-K-of-N`
/// where an earlier run with the same users and settings left it.
struct FoldModel {
    net: myopilot::hgr::QNetwork,
    varmap: candle_nn::VarMap,
    reference: myopilot::hgr::adapt::SyncReference,
    hyper: Hyper,
    /// Seconds pretraining took; `None` when it was read from the cache.
    pretrain_s: Option<f64>,
}

fn fold_model(
    others: &[PathBuf],
    h: &Hyper,
    label: &str,
    cache: Option<&Path>,
) -> Result<FoldModel> {
    let names = stems(others);
    if let Some(dir) = cache.filter(|d| d.join("profile.toml").is_file()) {
        let p = Profile::load(dir)?;
        let users = p.file.general.as_ref().map(|g| g.users.clone());
        if users.as_ref() != Some(&names) || p.file.training != *h {
            bail!(
                "{}: pretrained on other users or settings than this run's; remove it to pretrain again",
                dir.display()
            );
        }
        let Some(reference) = p.file.sync.clone() else {
            bail!(
                "{}: no [sync] reference",
                dir.join("profile.toml").display()
            );
        };
        return Ok(FoldModel {
            net: p.net,
            varmap: p.varmap,
            reference,
            hyper: p.file.training,
            pretrain_s: None,
        });
    }
    let started = Instant::now();
    let t = pretrain(others, h, &GeneralSettings::default(), label)?;
    let secs = started.elapsed().as_secs_f64();
    if let Some(dir) = cache {
        let report = serde_json::json!({ "fold": label, "pretrain_seconds": secs });
        Profile::save(
            dir,
            &general_file(names, Vec::new(), &t),
            &t.varmap,
            &report,
        )?;
    }
    Ok(FoldModel {
        hyper: t.state.hyper,
        net: t.net,
        varmap: t.varmap,
        reference: t.state.frame.reference.clone(),
        pretrain_s: Some(secs),
    })
}

/// The files' stems (`user-10000.json` → `user-10000`).
fn stems(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|f| {
            f.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect()
}

/// Trains a general model over `files` (a fresh run) in memory, no checkpoints: what
/// `eval --general` pretrains each fold with; a line per user on stderr, prefixed by `label`.
/// Returns the trainer: its weights are the model, its state holds the canonical frame.
pub fn pretrain(
    files: &[PathBuf],
    h: &Hyper,
    settings: &GeneralSettings,
    label: &str,
) -> Result<GeneralTrainer> {
    let r = roster(files)?;
    let frame = canonical_frame(&r.patterns, false)?;
    let mut t = GeneralTrainer::new(
        *h,
        r.files.iter().map(|f| f.display().to_string()).collect(),
        frame,
        settings.mix_users,
    )?;
    let n = r.files.len();
    let files = r.files.clone();
    // Folds run beside other output on stdout: lines on stderr, never a bar.
    let progress = Progress::new(h.epochs * n, 0, &format!("{label}: pretraining "), false);
    t.run(
        settings,
        |i| load_user(&files[i]),
        |p| progress.user(p),
        |_| Ok(()),
    )?;
    Ok(t)
}

fn load_user(f: &Path) -> Result<myopilot::session::EpnUser, TrainError> {
    // It read once already (the roster): failing now means it changed under the run.
    read_epn(f).map_err(|e| TrainError::Data(format!("{e} (it read when the run began)")))
}

/// `train --general --data FILES_OR_DIRS... --profile DIR [--resume]`.
pub fn train_general(out: &mut impl Write, args: &TrainArgs) -> Result<()> {
    // An existing profile is kept: refused unless --new-version (then kept in history/), or
    // --resume (the run that is writing it goes on).
    let toml_path = args.profile.join("profile.toml");
    let previous = std::fs::read_to_string(&toml_path)
        .ok()
        .and_then(|t| toml::from_str::<myopilot::profile::ProfileFile>(&t).ok());
    if toml_path.exists() && !args.new_version && !args.resume {
        anyhow::bail!(
            "{}: holds a profile already; not overwritten: --new-version keeps it in history/ and saves the new model as the next version, or choose another --profile",
            args.profile.display()
        );
    }
    let files = expand_inputs(&args.data, |n| n.ends_with(".json"), "EPN files (*.json)")?;
    let ckdir = checkpoint_dir(&args.profile);
    let settings = GeneralSettings {
        mix_users: args.mix_users.unwrap_or(3).max(1),
        checkpoint_every: args.checkpoint_every.unwrap_or(4).max(1),
        stop_after: args.stop_after,
    };
    let started = Instant::now();
    let (mut trainer, skipped, roster_files) = if args.resume {
        let (c, skipped) = load_checkpoint(&ckdir)?;
        let given: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        if let Some(missing) = c.state.users.iter().find(|u| !given.contains(u)) {
            bail!("--resume: {missing} is in the checkpoint's run but not in --data: give the same --data");
        }
        let fs: Vec<PathBuf> = c.state.users.iter().map(PathBuf::from).collect();
        writeln!(
            out,
            "resuming the general model in {} at pass {}, user {} of {}; {}",
            args.profile.display(),
            c.state.pass + 1,
            c.state.position,
            c.state.users.len(),
            settings_in_words(&c.state.hyper)
        )?;
        (GeneralTrainer::resume(c)?, skipped, fs)
    } else {
        let s = args.hyper.resolve(None)?;
        let r = roster(&files)?;
        let frame = canonical_frame(&r.patterns, args.allow_reversed)?;
        writeln!(
            out,
            "training a general model over {} users ({} skipped), each turned to the canonical pod order ({} round(s) of the mean); {} users shuffled together; {}",
            r.files.len(),
            r.skipped.len(),
            frame.rounds,
            settings.mix_users,
            s.describe()
        )?;
        let names: Vec<String> = r.files.iter().map(|f| f.display().to_string()).collect();
        let t = GeneralTrainer::new(s.hyper, names, frame, settings.mix_users)?;
        (t, r.skipped, r.files)
    };
    let n = roster_files.len();
    let progress = Progress::new(
        trainer.state.hyper.epochs * n,
        trainer.state.pass * n + trainer.state.position,
        "",
        true,
    );
    let end = trainer.run(
        &settings,
        |i| load_user(&roster_files[i]),
        |p| progress.user(p),
        |c| save_checkpoint(&ckdir, c, &skipped).map_err(|e| TrainError::Data(format!("{e:#}"))),
    )?;
    progress.bar.finish_and_clear();
    let secs = started.elapsed().as_secs_f64();
    if end == RunEnd::Stopped {
        writeln!(
            out,
            "stopped after {} user(s) at pass {}, user {} of {} ({secs:.1} s); checkpoint in {}: go on with --resume",
            settings.stop_after.unwrap_or(0),
            trainer.state.pass + 1,
            trainer.state.position,
            n,
            ckdir.display()
        )?;
        return Ok(());
    }
    let st = &trainer.state;
    let names = stems(&roster_files);
    let file = general_file(names, skipped.clone(), &trainer);
    let report = serde_json::json!({
        "general": true,
        "users": st.users,
        "skipped": skipped,
        "rotations": st.frame.rotations.iter().map(|r| r.describe()).collect::<Vec<_>>(),
        "passes": st.passes,
        "steps": st.steps,
        "train_seconds_this_run": secs,
        "seconds_per_user_pass_this_run": secs / (trainer.state.hyper.epochs * n).max(1) as f64,
        "parameters": myopilot::hgr::parameter_count(&trainer.varmap),
    });
    match previous.filter(|_| args.new_version) {
        Some(old) => {
            Profile::save_as_next_version(&args.profile, &old, file, &trainer.varmap, &report)?;
        }
        None => Profile::save(&args.profile, &file, &trainer.varmap, &report)?,
    }
    let _ = std::fs::remove_dir_all(&ckdir);
    let last = st.passes.last();
    writeln!(
        out,
        "trained the general model over {n} users in {secs:.1} s this run ({:.2} s per user-pass); last pass: loss {:.3}, window accuracy {:.1} %; saved {}",
        secs / (st.hyper.epochs * n).max(1) as f64,
        last.map_or(f64::NAN, |p| p.loss),
        100.0 * last.map_or(f64::NAN, |p| p.window_accuracy),
        args.profile.display()
    )?;
    Ok(())
}

/// `eval --general --folds N --train-each FILES…`: the users cut into N user-disjoint folds
/// (contiguous in file order); per fold a general model is pretrained on the other folds'
/// users (in memory, no checkpoint) and each of the fold's users is adapted from it as a new
/// person (`--sync` / `--recalibrate` / `--own-sessions` as given; by default sync 1 and
/// recalibrate 1, 2, 4).
/// Prints each fold's tables, then every user of the folds run, per adaptation, with mean ±
/// std, and the time of each step.
pub fn fold_eval(
    out: &mut impl Write,
    args: &crate::cli::EvalArgs,
    files: &[PathBuf],
    settings: &super::train::Settings,
    jobs: usize,
) -> Result<()> {
    let folds = args.folds.unwrap_or(4);
    if folds < 2 || folds > files.len() {
        bail!(
            "--folds {folds}: between 2 and the number of users ({})",
            files.len()
        );
    }
    let mut day = args.day.clone();
    if day.sync.is_none() && day.recalibrate.is_empty() && !day.own_sessions {
        day.sync = Some(1);
        day.recalibrate = vec![1, 2, 4];
    }
    if day.online_feedback.is_some() {
        bail!("--general: online feedback adapts a user's own model, not a general one");
    }
    let adaptations = day.adaptations()?;
    // Within one session there are no earlier sessions to fine-tune on.
    let within_adaptations: Vec<myopilot::study::day::Adaptation> = adaptations
        .iter()
        .copied()
        .filter(|a| *a != myopilot::study::day::Adaptation::OwnSessions)
        .collect();
    let mut chosen: Vec<usize> = if args.only_folds.is_empty() {
        (1..=folds).collect()
    } else {
        args.only_folds.clone()
    };
    chosen.sort_unstable();
    chosen.dedup();
    if let Some(bad) = chosen.iter().find(|&&f| f == 0 || f > folds) {
        bail!("--only-folds {bad}: folds are numbered 1 to {folds}");
    }
    let run_folds = chosen.len();
    writeln!(
        out,
        "user-disjoint folds: {folds} folds of {} users ({run_folds} run); per fold a general model pretrained on the other folds' users ({}), the fold's users adapted from it as new people",
        files.len(),
        settings.describe()
    )?;
    let mut all: Vec<Vec<myopilot::study::day::DayOutcome>> = Vec::new();
    let mut all_within: Vec<Vec<myopilot::study::day::DayOutcome>> = Vec::new();
    for k in chosen.iter().map(|f| f - 1) {
        let (lo, hi) = (k * files.len() / folds, (k + 1) * files.len() / folds);
        let held: Vec<PathBuf> = files[lo..hi].to_vec();
        let others: Vec<PathBuf> = files[..lo].iter().chain(&files[hi..]).cloned().collect();
        let cache = day
            .models
            .as_ref()
            .map(|d| d.join(format!("general-fold-{}-of-{folds}", k + 1)));
        let m = fold_model(
            &others,
            &settings.hyper,
            &format!("fold {}", k + 1),
            cache.as_deref(),
        )?;
        let how = match m.pretrain_s {
            Some(s) => format!(
                "pretrained on {} users in {s:.1} s ({:.2} s per user-pass)",
                others.len(),
                s / (settings.hyper.epochs * others.len()).max(1) as f64
            ),
            None => format!(
                "pretrained on {} users, read from {}",
                others.len(),
                cache.as_deref().unwrap_or(Path::new("")).display()
            ),
        };
        writeln!(
            out,
            "\nfold {}/{folds}: {how}; held out: {}",
            k + 1,
            stems(&held)
                .iter()
                .map(|s| s.trim_start_matches("user-"))
                .collect::<Vec<_>>()
                .join(", ")
        )?;
        let given = super::adapt::GivenBase {
            net: &m.net,
            varmap: &m.varmap,
            reference: &m.reference,
            channels: GENERAL_CHANNELS,
            hyper: Hyper {
                threads: settings.hyper.threads,
                ..m.hyper
            },
            fine_tune: day.fine_tune(),
            what: format!("fold {}'s general model", k + 1),
        };
        let per_user = super::adapt::day_eval(
            out,
            &held,
            &settings.hyper,
            &settings.describe(),
            &day,
            args.time_point,
            jobs,
            Some(&given),
        )?;
        all.extend(per_user);
        if within_adaptations.is_empty() {
            continue;
        }
        all_within.extend(super::adapt::within_eval(
            out,
            &held,
            &given,
            &within_adaptations,
            args.time_point,
            day.allow_reversed,
            jobs,
        )?);
    }
    writeln!(
        out,
        "\nall {} held-out users of {run_folds} fold(s):",
        all.len()
    )?;
    super::adapt::print_tables(out, &adaptations, true, &all)?;
    if !within_adaptations.is_empty() {
        writeln!(
            out,
            "\n{}, all {} held-out users:",
            super::adapt::WITHIN_TITLE,
            all_within.len()
        )?;
        super::adapt::print_tables(out, &within_adaptations, true, &all_within)?;
    }
    for (what, path) in super::eval::per_sample_files(args) {
        super::eval::write_day_responses(out, path, what, &adaptations, &all)?;
    }
    Ok(())
}
