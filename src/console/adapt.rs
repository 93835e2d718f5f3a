//! Adapting the profile in use while operating: the sync take that corrects the armband's
//! rotation, learning from the operator's feedback on recognised gestures, keeping or undoing
//! what was learned, and the profile's saved calibration takes (which feedback learning and
//! [`crate::console::recalibrate`] replay). A component: [`AdaptState`]'s actions read an
//! [`AdaptCtx`] and return [`Effect`]s for the App.
//!
//! Feedback becomes rewards in the paper's scheme through labels (for a DQN profile the trainer
//! turns them into the per-window ±1 and the +10 recognition reward): the operator confirms the
//! last event, rejects it (nothing was meant), or names the right gesture; the last 25 windows
//! (5 s) get the labels that implies ([`crate::hgr::feedback::implied_labels`]), and one bounded
//! update ([`crate::hgr::feedback::FeedbackLearner`]: the newest feedback episodes with calibration
//! takes replayed, a capped learning rate, reverted when classification of the calibration
//! takes falls) runs in the background on the learning model. The learning model recognises
//! only while it classifies the recent feedback better than the model as loaded did (each
//! feedback scored by both before either learns from it); until then, and after a reset when
//! it falls behind, the model as loaded does.

use super::effect::{Change, Effect};
use super::job_result::{JobId, JobKind, JobResult, VersionFor, Worker};
use crate::gesture::Gesture;
use crate::hgr::adapt::{check_with_model, estimate_rotation, take_pattern, SyncError};
use crate::hgr::feedback::{
    clone_model, implied_labels, FeedbackLearner, FeedbackLimits, FeedbackUpdate,
};
use crate::hgr::Episode;
use crate::runtime::flight::ModelUpdate;
use crate::runtime::LivePipeline;
use crate::session::{EpnSample, Split};
use crate::signal::EMG_CHANNELS;
use candle_nn::VarMap;
use std::sync::Arc;

/// Length of a sync take, seconds.
pub const SYNC_TAKE_S: f64 = 4.0;
pub use crate::hgr::adapt::{MIN_SYNC_CONFIDENCE, MIN_SYNC_CORRELATION};
/// Windows kept for feedback (5 s at stride 40).
pub const FEEDBACK_WINDOWS: usize = crate::runtime::RECENT_WINDOWS;

/// What the operator says about the last recognised gesture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feedback {
    /// It was right.
    Right,
    /// It was wrong: nothing was meant.
    Wrong,
    /// It was this gesture.
    Was(Gesture),
}

/// A sync take being recorded.
#[derive(Debug, Clone, Default)]
pub struct SyncTake {
    /// Seconds into it.
    pub elapsed_s: f64,
    /// Raw frames (before any rotation): EMG raw/128 and the quaternion.
    pub frames: Vec<crate::signal::Frame>,
}

pub use super::job_result::LearnResult;

/// What adaptation reads of the console.
pub struct AdaptCtx<'a> {
    /// The recognition pipeline in use (None: no profile), to read: changes to it go to the
    /// flight loop as [`Effect::UseModel`].
    pub pipeline: Option<&'a LivePipeline>,
    /// The bundled demo excerpt when the demo profile is in use (nothing to save; its old
    /// takes).
    pub bundled_takes: Option<&'static [u8]>,
    /// The last recognised gesture (what feedback is about).
    pub last_event: Option<Gesture>,
    /// The frames come from a replayed session (nobody performs: the take is the replay's
    /// next stretch).
    pub replayed: bool,
    /// The platform is armed: a learned model goes into use only at the next disarm.
    pub armed: bool,
}

/// Adaptation state of the console: a component (its actions return [`Effect`]s for the App).
#[derive(Default)]
pub struct AdaptState {
    /// The sync take in progress.
    pub sync_take: Option<SyncTake>,
    /// The feedback update running in the background (its job: only its result is taken).
    pub learning: Option<JobId>,
    /// Updates kept since the profile was loaded or saved.
    pub kept: usize,
    /// Updates the guard reverted.
    pub reverted: usize,
    /// The model as loaded (handles on its weights, which nothing writes to), for undoing what
    /// feedback taught.
    pub snapshot: Option<(crate::hgr::QNetwork, VarMap)>,
    /// The profile's calibration takes as episodes (the replay and the guard's check set),
    /// loaded on the first feedback.
    pub calibration: Option<Arc<Vec<Episode>>>,
    /// The feedback learner (absent while an update runs, or before the first feedback).
    pub learner: Option<FeedbackLearner>,
    /// The model feedback trains (absent before the first feedback). It recognises only while
    /// it is ahead of the model as loaded on the recent feedback
    /// ([`FeedbackLearner::learned_is_ahead`]); until then the model as loaded does.
    pub learning_model: Option<(crate::hgr::QNetwork, VarMap)>,
    /// Whether the learning model is the one in use.
    pub learned_in_use: bool,
    /// A profile write or revert running on a worker (its job).
    pub saving: Option<JobId>,
}

/// The calibration takes saved with a profile (`calibration/*.jsonl` and their labels), as EPN
/// samples; the bundled demo profile (`bundled`: its excerpt) uses the excerpt's training
/// samples.
pub fn calibration_samples(
    dir: &std::path::Path,
    bundled: Option<&[u8]>,
) -> Result<Vec<EpnSample>, String> {
    if let Some(excerpt) = bundled {
        let user = crate::session::read_epn_bytes(
            std::path::Path::new("user-12345-excerpt.json (bundled)"),
            excerpt,
        )
        .map_err(|e| e.to_string())?;
        return Ok(user.split(Split::Training).cloned().collect());
    }
    let folder = dir.join("calibration");
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&folder)
        .map_err(|e| format!("{}: {e}", folder.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "jsonl")
                && !p.to_string_lossy().ends_with(".labels.jsonl")
        })
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let s = crate::session::read_session(&f).map_err(|e| e.to_string())?;
        let gesture = s
            .header
            .source
            .as_ref()
            .and_then(|v| v.get("gesture"))
            .and_then(|g| g.as_str())
            .and_then(|name| Gesture::ALL.into_iter().find(|g| g.name() == name));
        let Some(gesture) = gesture else { continue };
        let labels = crate::session::read_labels(&crate::session::labels_path(&f))
            .map_err(|e| e.to_string())?;
        let frames = s.frames();
        let ground_truth = labels.first().map(|l| {
            frames
                .iter()
                .map(|fr| fr.t >= l.start_s && fr.t < l.end_s)
                .collect::<Vec<bool>>()
        });
        out.push(EpnSample {
            id: f
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            split: Split::Training,
            gesture: Some(gesture),
            emg: frames.iter().map(|fr| fr.frame.emg).collect(),
            imu: Vec::new(),
            ground_truth: if gesture == Gesture::NoGesture {
                None
            } else {
                ground_truth
            },
            ground_truth_index: None,
            start_point: None,
        });
    }
    Ok(out)
}

impl AdaptState {
    /// Start a sync take (the operator performs the sync gesture once).
    pub fn start_sync_take(&mut self, ctx: AdaptCtx<'_>) -> Vec<Effect> {
        let Some(pl) = ctx.pipeline else {
            return vec![Effect::Say("no profile in use: nothing to correct".into())];
        };
        let Some(reference) = &pl.profile.file.sync else {
            return vec![Effect::Say(
                SyncError::NoReference(Gesture::WaveOut.name()).to_string(),
            )];
        };
        let g = reference.gesture;
        self.sync_take = Some(SyncTake::default());
        vec![
            // The take's gesture is for the rotation estimate, not for the platform.
            Effect::Interlock(Change::CalibrationTake),
            Effect::Cue(Some(g)),
            Effect::Say(if ctx.replayed {
                format!(
                    "sync take from the replay: its next stretch is taken as the {} (nobody performs on a replay)",
                    g.name()
                )
            } else {
                format!("sync take: perform {} now, firmly, for a second", g.name())
            }),
        ]
    }

    /// Frames for the sync take (raw, before rotation), every tick.
    pub fn sync_frames(
        &mut self,
        frames: &[crate::session::TimedFrame],
        dt_s: f64,
        ctx: AdaptCtx<'_>,
    ) -> Vec<Effect> {
        let Some(take) = &mut self.sync_take else {
            return Vec::new();
        };
        take.elapsed_s += dt_s;
        take.frames.extend(frames.iter().map(|f| f.frame));
        if take.elapsed_s < SYNC_TAKE_S {
            return Vec::new();
        }
        let Some(take) = self.sync_take.take() else {
            return Vec::new();
        };
        let mut fx = vec![Effect::Cue(None)];
        let Some(pl) = ctx.pipeline else { return fx };
        let Some(reference) = pl.profile.file.sync.clone() else {
            return fx;
        };
        let emg: Vec<[f32; EMG_CHANNELS]> = take.frames.iter().map(|f| f.emg).collect();
        let mut featurizer =
            match crate::signal::Featurizer::new(pl.profile.file.featurizer.featurizer()) {
                Ok(f) => f,
                Err(e) => {
                    fx.push(Effect::Say(format!("sync take: {e}; rotation unchanged")));
                    return fx;
                }
            };
        let result = take_pattern("sync take", &emg, None, reference.gesture)
            .and_then(|p| estimate_rotation(&reference, &[p], false))
            .and_then(|e| {
                if !e.is_clear() {
                    return Ok(e); // not applied: nothing to check
                }
                check_with_model(
                    e,
                    &pl.profile.net,
                    &mut featurizer,
                    "sync take",
                    &take.frames,
                    None,
                    reference.gesture,
                )
            });
        match result {
            Ok(est) if !est.is_clear() => {
                fx.push(Effect::Say(format!(
                    "rotation unclear ({} at confidence {:.2}, correlation {:.2}): not applied — repeat the sync take with a firm {}",
                    est.describe(),
                    est.confidence(),
                    est.similarity,
                    reference.gesture.name()
                )));
            }
            Ok(est) => {
                fx.push(Effect::UseModel(Box::new(ModelUpdate {
                    model: None,
                    file: None,
                    rotation: Some((est.rotation, Some(est))),
                    why: Change::Rotation,
                    learned: false,
                })));
                let text = format!(
                    "armband rotation {} (confidence {:.2}, correlation {:.2}) from the sync take: applied",
                    est.describe(),
                    est.confidence(),
                    est.similarity
                );
                fx.push(Effect::RecordNote(text.clone()));
                fx.push(Effect::Say(text));
            }
            Err(e) => fx.push(Effect::Say(format!("{e}; rotation unchanged"))),
        }
        fx
    }

    /// The operator's feedback on the last recognised gesture: one bounded update in the
    /// background (the model copied, the calibration takes read and the update run on the
    /// worker: nothing of it on the loop).
    pub fn give_feedback(&mut self, feedback: Feedback, ctx: AdaptCtx<'_>) -> Vec<Effect> {
        let say = |m: String| vec![Effect::Say(m)];
        if self.learning.is_some() {
            return say("still learning from the last feedback: a moment".into());
        }
        let Some(last) = ctx.last_event else {
            return say("no gesture recognised yet: nothing to give feedback on".into());
        };
        let truth = match feedback {
            Feedback::Right => last,
            Feedback::Wrong => Gesture::NoGesture,
            Feedback::Was(g) => g,
        };
        let Some(pl) = ctx.pipeline else {
            return say("feedback not learned: no profile in use".into());
        };
        let observations = pl.recent_windows();
        if observations.is_empty() {
            return say("no windows to learn from yet".into());
        }
        let implied = implied_labels(&observations, truth);
        let episode = Episode {
            id: format!("feedback {}", self.kept + self.reverted + 1),
            gesture: truth,
            ground_truth: None,
            points: 300 + 40 * (observations.len().saturating_sub(1)),
            labels: implied,
            observations,
            window: 300,
            stride: 40,
        };
        // Learning continues on the learning model (which may not be the one in use); handles
        // only here, the copy is the worker's.
        let (from_net, from_vars) = match &self.learning_model {
            Some((n, v)) => (n.clone(), v.clone()),
            None => (pl.profile.net.clone(), pl.profile.varmap.clone()),
        };
        if self.snapshot.is_none() {
            self.snapshot = Some((pl.profile.net.clone(), pl.profile.varmap.clone()));
        }
        let hyper = pl.profile.file.training;
        let seed = self.kept as u64 * 7919 + self.reverted as u64;
        let job_id = JobId::next();
        let mut learner = self
            .learner
            .take()
            .unwrap_or_else(|| FeedbackLearner::new(FeedbackLimits::default()));
        let cached = self.calibration.clone();
        let dir = pl.profile.dir.clone();
        let bundled = ctx.bundled_takes;
        let featurizer = pl.profile.file.featurizer.featurizer();
        let work = move |_: &std::sync::mpsc::Sender<JobResult>| {
            let r = (|| {
                let calibration = match cached {
                    Some(c) => c,
                    None => calibration_episodes(&dir, bundled, featurizer)?,
                };
                let (net, varmap) =
                    clone_model(&from_net, &from_vars).map_err(|e| e.to_string())?;
                let check: Vec<Episode> = calibration.iter().step_by(3).cloned().collect();
                let mut rng = crate::synth::Rng::new(seed);
                let update = learner
                    .learn(
                        &net,
                        &varmap,
                        &hyper,
                        episode,
                        &calibration,
                        &check,
                        &mut rng,
                    )
                    .map_err(|e| e.to_string())?;
                Ok(Box::new(LearnResult {
                    update,
                    varmap,
                    net,
                    learner,
                    calibration,
                }))
            })();
            JobResult::FeedbackLearned {
                job: job_id,
                result: r,
            }
        };
        self.learning = Some(job_id);
        let mut fx = say(format!(
            "learning from your feedback: {}",
            describe(feedback, last)
        ));
        fx.push(Effect::Start(Box::new(Worker {
            kind: JobKind::FeedbackLearning,
            work: Box::new(work),
            failed: JobResult::FeedbackLearned {
                job: job_id,
                result: Err("the learning worker stopped (a bug: see the log)".into()),
            },
        })));
        fx
    }

    /// Forgets what feedback learning knew of the model in use (the learner with its model as
    /// loaded, the learning model, the undo snapshot, the cached calibration takes, an update
    /// still running): whenever the model in use is replaced — another profile, a
    /// recalibration accepted, an earlier version restored — so nothing learned on one model
    /// is ever copied onto another.
    pub fn forget(&mut self) {
        self.learning = None;
        self.learner = None;
        self.learning_model = None;
        self.learned_in_use = false;
        self.kept = 0;
        self.reverted = 0;
        self.snapshot = None;
        self.calibration = None;
        self.saving = None;
    }

    /// A background update's result (from the App's jobs channel): taken only when it is the
    /// update in flight (`job`; one forgotten since, or superseded, is ignored). Its weights go
    /// into `pipeline`'s model when the learning model is ahead (the model as loaded's when it
    /// is not).
    pub fn on_learned(
        &mut self,
        job: JobId,
        result: Result<Box<LearnResult>, String>,
        armed: bool,
    ) -> Vec<Effect> {
        let mut fx = Vec::new();
        if self.learning != Some(job) {
            return fx;
        }
        self.learning = None;
        let mut r = match result {
            Ok(r) => r,
            Err(e) => {
                fx.push(Effect::Say(format!("feedback not learned: {e}")));
                return fx;
            }
        };
        self.calibration = Some(r.calibration.clone());
        let learner = std::mem::replace(
            &mut r.learner,
            FeedbackLearner::new(FeedbackLimits::default()),
        );
        let ahead = learner.learned_is_ahead();
        // The model in use: the learning model once it is ahead, else the model as loaded
        // (handles: a swap in the flight loop, never a copy into weights in use).
        let in_use = if ahead {
            Some((r.net.clone(), r.varmap.clone()))
        } else if self.learned_in_use {
            // Fallen behind: back to the model as loaded.
            learner.loaded().map(|(n, v)| (n.clone(), v.clone()))
        } else {
            // The model as loaded is in use already.
            None
        };
        self.learner = Some(learner);
        if let Some(model) = in_use {
            fx.push(Effect::UseModel(Box::new(ModelUpdate {
                model: Some(model),
                file: None,
                rotation: None,
                why: Change::Model,
                learned: true,
            })));
        }
        self.learned_in_use = ahead;
        let update = r.update;
        self.learning_model = Some((r.net, r.varmap));
        let in_use_text = if ahead && armed {
            "in use from the next disarm (the model never changes while armed; then u undoes, W keeps it)"
        } else if ahead {
            "in use (u undoes, W keeps it in the profile)"
        } else {
            "in use once it beats the model as loaded on your feedback"
        };
        match update {
            FeedbackUpdate::Kept => {
                self.kept += 1;
                let text = format!(
                    "learned from feedback ({} kept, {} reverted): {in_use_text}",
                    self.kept, self.reverted
                );
                fx.push(Effect::RecordNote(text.clone()));
                fx.push(Effect::Say(text));
            }
            FeedbackUpdate::Reverted => {
                self.reverted += 1;
                fx.push(Effect::Say(format!(
                    "feedback update reverted: it lowered accuracy on the calibration takes; {in_use_text}"
                )));
            }
            FeedbackUpdate::Reset => {
                self.kept = 0;
                let text = "feedback learning reset: the model as loaded classified your recent feedback better than what was learned; back to it".to_string();
                fx.push(Effect::RecordNote(text.clone()));
                fx.push(Effect::Say(text));
            }
        }
        fx
    }

    /// Undo: first what feedback taught since loading (the model as loaded back in use); else
    /// the profile's previous saved version (read on a worker). Either changes the model:
    /// disarmed first.
    pub fn revert_model(&mut self, ctx: AdaptCtx<'_>) -> Vec<Effect> {
        let say = |m: String| Effect::Say(m);
        if let Some(snapshot) = self.snapshot.take() {
            let n = std::mem::take(&mut self.kept);
            self.learner = None;
            self.learning_model = None;
            self.learned_in_use = false;
            // An update still running was learned on what is undone now.
            self.learning = None;
            return vec![
                Effect::Interlock(Change::Model),
                Effect::UseModel(Box::new(ModelUpdate {
                    model: Some(snapshot),
                    file: None,
                    rotation: None,
                    why: Change::Model,
                    learned: false,
                })),
                say(format!("undid {n} feedback update(s): the model as loaded")),
            ];
        }
        if ctx.bundled_takes.is_some() {
            return vec![say("the bundled demo profile has no earlier version".into())];
        }
        let Some(pl) = ctx.pipeline else {
            return vec![say("no profile in use".into())];
        };
        let (dir, file) = (pl.profile.dir.clone(), pl.profile.file.clone());
        self.forget();
        let mut fx = vec![Effect::Interlock(Change::Profile)];
        fx.push(self.version_job(move || {
            let (file, net, varmap) = crate::profile::revert_version(&dir, &file)
                .map_err(|e| format!("not reverted: {e}"))?;
            let v = file.model_version;
            let update = ModelUpdate::version(net, varmap, file, Change::Profile);
            Ok((Box::new(update), format!("profile reverted to model v{v}")))
        }));
        fx
    }

    /// Keep what feedback taught: the model in use written as the profile's next model version
    /// (on a worker); disarmed first (a version kept).
    pub fn save_model(&mut self, ctx: AdaptCtx<'_>) -> Vec<Effect> {
        let say = |m: &str| vec![Effect::Say(m.to_string())];
        if self.kept == 0 {
            return say("nothing learned to keep");
        }
        if !self.learned_in_use {
            return say("the learned model is not in use yet (it has not classified your recent feedback better than the model as loaded): nothing to keep");
        }
        if ctx.bundled_takes.is_some() {
            return say(
                "the bundled demo profile cannot be changed: calibrate a user of your own (2)",
            );
        }
        if self.saving.is_some() {
            return say("still saving the model: a moment");
        }
        let Some((net, varmap)) = self.learning_model.clone() else {
            return say("nothing learned to keep");
        };
        let Some(pl) = ctx.pipeline else {
            return Vec::new();
        };
        let note = format!("{} feedback update(s) in the console", self.kept);
        let (dir, file) = (pl.profile.dir.clone(), pl.profile.file.clone());
        let mut fx = vec![Effect::Interlock(Change::Model)];
        fx.push(self.version_job(move || {
            let file = crate::profile::write_new_version(&dir, &file, &varmap, &note)
                .map_err(|e| format!("not saved: {e}"))?;
            let v = file.model_version;
            let update = ModelUpdate::version(net, varmap, file, Change::Model);
            Ok((
                Box::new(update),
                format!("saved as model v{v} (u goes back)"),
            ))
        }));
        fx
    }

    /// A profile write (or revert) as a worker whose result comes back to
    /// [`AdaptState::on_version`].
    fn version_job(
        &mut self,
        work: impl FnOnce() -> Result<(Box<ModelUpdate>, String), String> + Send + 'static,
    ) -> Effect {
        let job = JobId::next();
        self.saving = Some(job);
        Effect::Start(Box::new(Worker {
            kind: JobKind::ModelVersion,
            work: Box::new(move |_| JobResult::ModelVersion {
                job,
                from: VersionFor::Adapt,
                outcome: work(),
            }),
            failed: JobResult::ModelVersion {
                job,
                from: VersionFor::Adapt,
                outcome: Err("the saving worker stopped (a bug: see the log)".into()),
            },
        }))
    }

    /// A profile write or revert finished (from the jobs channel): the model goes to the
    /// flight loop, or the status line says why not. A saved learned model is the new "as
    /// loaded": learning starts afresh from it.
    pub fn on_version(
        &mut self,
        job: JobId,
        outcome: Result<(Box<ModelUpdate>, String), String>,
    ) -> Vec<Effect> {
        if self.saving != Some(job) {
            return Vec::new();
        }
        self.saving = None;
        match outcome {
            Ok((update, message)) => {
                self.forget();
                vec![Effect::UseModel(update), Effect::Say(message)]
            }
            Err(e) => vec![Effect::Say(e)],
        }
    }
}

/// The profile's calibration takes as episodes (the replay and the guard's check set): read
/// from its folder (`bundled`: the demo's excerpt) on the feedback worker.
fn calibration_episodes(
    dir: &std::path::Path,
    bundled: Option<&[u8]>,
    featurizer: crate::signal::FeaturizerConfig,
) -> Result<Arc<Vec<Episode>>, String> {
    let samples = calibration_samples(dir, bundled)?;
    let mut f = crate::signal::Featurizer::new(featurizer).map_err(|e| e.to_string())?;
    let eps: Vec<Episode> = samples
        .iter()
        .filter_map(|s| Episode::from_sample(s, &mut f))
        .collect();
    if eps.is_empty() {
        return Err("the profile has no calibration takes to check learning against (calibrate this user in the console first)".into());
    }
    Ok(Arc::new(eps))
}

fn describe(f: Feedback, last: Gesture) -> String {
    match f {
        Feedback::Right => format!("{} was right", last.name()),
        Feedback::Wrong => format!("{} was wrong (nothing meant)", last.name()),
        Feedback::Was(g) => format!("{} was {}", last.name(), g.name()),
    }
}

#[cfg(test)]
mod tests {
    use crate::console::setup::{build, ConsoleOptions};
    use crate::gesture::Gesture;
    use crate::hgr::adapt::Rotation;
    use crate::session::{read_epn, Split, TimedFrame};

    /// A real waveOut take of the demo profile's participant, with the armband turned by three
    /// pods, goes through the console's sync take: the pattern (a whole-pod turn that fits, so
    /// the network is not asked) and the rotation applied to the live frames.
    #[test]
    fn a_clear_sync_take_turns_the_live_frames() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/myo-readings/user-12345-excerpt.json");
        let user = read_epn(&path).unwrap();
        let take = user
            .split(Split::Testing)
            .find(|s| s.gesture == Some(Gesture::WaveOut))
            .unwrap();
        let turned = Rotation {
            shift: 3,
            reversed: false,
        }
        .apply_sample(take);
        let frames: Vec<TimedFrame> = turned
            .frames()
            .into_iter()
            .enumerate()
            .map(|(i, frame)| TimedFrame {
                t: i as f64 / 200.0,
                frame,
            })
            .collect();
        let mut app = build(&ConsoleOptions::demo().scripted()).unwrap();
        app.start_sync_take();
        assert!(app.adapt.sync_take.is_some());
        app.sync_frames(&frames, frames.len() as f64 / 200.0);
        assert!(app.adapt.sync_take.is_none());
        let msg = app.message.clone().unwrap().1;
        assert!(msg.contains("applied") && msg.contains("-3 pods"), "{msg}");
        let pl = app.pipeline().unwrap();
        assert_eq!(
            pl.rotation,
            Rotation {
                shift: 5,
                reversed: false
            }
        );
        let est = pl.rotation_estimate.unwrap();
        assert!(
            est.similarity >= crate::hgr::adapt::MODEL_CHECK_MAX_SIMILARITY,
            "{est:?}"
        );
        assert!(est.model_log_prob.is_none(), "{est:?}");
        assert_eq!(est.pattern_rotation, est.rotation);
    }
}
