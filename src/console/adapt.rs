//! Adapting the profile in use while operating: the sync take that corrects the armband's
//! rotation, learning from the operator's feedback on recognised gestures, keeping or undoing
//! what was learned, and recalibration from a few new takes (driven from the Calibrate screen).
//!
//! Feedback becomes rewards in the paper's scheme through labels (for a DQN profile the trainer
//! turns them into the per-window ±1 and the +10 recognition reward): the operator confirms the
//! last event, rejects it (nothing was meant), or names the right gesture; the last 25 windows
//! (5 s) get the labels that implies ([`crate::hgr::day::implied_labels`]), and one bounded
//! update ([`crate::hgr::day::FeedbackLearner`]: the newest feedback episodes with calibration
//! takes replayed, a capped learning rate, reverted when classification of the calibration
//! takes falls) runs in the background on the learning model. The learning model recognises
//! only while it classifies the recent feedback better than the model as loaded did (each
//! feedback scored by both before either learns from it); until then, and after a reset when
//! it falls behind, the model as loaded does.

use super::app::App;
use crate::gesture::Gesture;
use crate::hgr::adapt::{check_with_model, estimate_rotation, take_pattern, SyncError};
use crate::hgr::day::{
    clone_model, implied_labels, FeedbackLearner, FeedbackLimits, FeedbackUpdate,
};
use crate::hgr::{copy_vars, Episode};
use crate::session::{EpnSample, Split};
use crate::signal::EMG_CHANNELS;
use candle_nn::VarMap;
use std::sync::{mpsc, Arc};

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

/// Result of a background feedback update.
pub struct LearnResult {
    /// What the update did (kept, reverted by the guard, or reset to the model as loaded).
    pub update: FeedbackUpdate,
    /// The learning model after it (its weights: updated when kept, as before when reverted,
    /// the model as loaded when reset).
    pub varmap: VarMap,
    /// The network on those weights.
    pub net: crate::hgr::QNetwork,
    /// The learner (its feedback so far), handed back.
    pub learner: FeedbackLearner,
}

/// Adaptation state of the console.
#[derive(Default)]
pub struct AdaptState {
    /// The sync take in progress.
    pub sync_take: Option<SyncTake>,
    /// An update running in the background.
    pub learning: Option<mpsc::Receiver<Result<LearnResult, String>>>,
    /// Updates kept since the profile was loaded or saved.
    pub kept: usize,
    /// Updates the guard reverted.
    pub reverted: usize,
    /// The weights as loaded, for undoing what feedback taught.
    pub snapshot: Option<VarMap>,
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
}

/// The calibration takes saved with a profile (`calibration/*.jsonl` and their labels), as EPN
/// samples; the bundled demo profile uses the bundled excerpt's training samples.
pub fn calibration_samples(dir: &std::path::Path, bundled: bool) -> Result<Vec<EpnSample>, String> {
    if bundled {
        let user = crate::session::read_epn_bytes(
            std::path::Path::new("user-12345-excerpt.json (bundled)"),
            super::setup::DEMO_EXCERPT,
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
            id: crate::console::app::file_label(&f),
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

impl App {
    /// True while the bundled demo profile is in use (it lives in the binary: nothing to save).
    pub(crate) fn profile_is_bundled(&self) -> bool {
        self.profile_name == "demo"
    }

    /// Start a sync take (the operator performs the sync gesture once).
    pub(crate) fn start_sync_take(&mut self) {
        let Some(pl) = &self.pipeline else {
            self.say("no profile in use: nothing to correct");
            return;
        };
        let Some(reference) = &pl.profile.file.sync else {
            self.say(SyncError::NoReference(Gesture::WaveOut.name()).to_string());
            return;
        };
        let g = reference.gesture;
        // The take's gesture is for the rotation estimate, not for the platform.
        self.interlock(super::interlock::Change::CalibrationTake);
        self.adapt.sync_take = Some(SyncTake::default());
        if let Some(s) = &mut self.synthetic {
            s.cue(Some(g));
        }
        self.say(format!(
            "sync take: perform {} now, firmly, for a second",
            g.name()
        ));
    }

    /// Frames for the sync take (raw, before rotation), called by `advance`.
    pub(crate) fn sync_frames(&mut self, frames: &[crate::session::TimedFrame], dt_s: f64) {
        let Some(take) = &mut self.adapt.sync_take else {
            return;
        };
        take.elapsed_s += dt_s;
        take.frames.extend(frames.iter().map(|f| f.frame));
        if take.elapsed_s < SYNC_TAKE_S {
            return;
        }
        let Some(take) = self.adapt.sync_take.take() else {
            return;
        };
        if let Some(s) = &mut self.synthetic {
            s.cue(None);
        }
        let Some(pl) = &mut self.pipeline else { return };
        let Some(reference) = pl.profile.file.sync.clone() else {
            return;
        };
        let emg: Vec<[f32; EMG_CHANNELS]> = take.frames.iter().map(|f| f.emg).collect();
        let mut featurizer =
            match crate::signal::Featurizer::new(pl.profile.file.featurizer.featurizer()) {
                Ok(f) => f,
                Err(e) => {
                    self.say(format!("sync take: {e}; rotation unchanged"));
                    return;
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
                self.say(format!(
                    "rotation unclear ({} at confidence {:.2}, correlation {:.2}): not applied — repeat the sync take with a firm {}",
                    est.describe(),
                    est.confidence(),
                    est.similarity,
                    reference.gesture.name()
                ));
            }
            Ok(est) => {
                pl.rotation = est.rotation;
                pl.rotation_estimate = Some(est);
                pl.reset();
                let text = format!(
                    "armband rotation {} (confidence {:.2}, correlation {:.2}) from the sync take: applied",
                    est.describe(),
                    est.confidence(),
                    est.similarity
                );
                self.record_note(&text);
                self.say(text);
            }
            Err(e) => self.say(format!("{e}; rotation unchanged")),
        }
    }

    fn calibration_episodes(&mut self) -> Result<Arc<Vec<Episode>>, String> {
        if let Some(c) = &self.adapt.calibration {
            return Ok(c.clone());
        }
        let bundled = self.profile_is_bundled();
        let Some(pl) = &self.pipeline else {
            return Err("no profile in use".into());
        };
        let samples = calibration_samples(&pl.profile.dir, bundled)?;
        let mut f = crate::signal::Featurizer::new(pl.profile.file.featurizer.featurizer())
            .map_err(|e| e.to_string())?;
        let eps: Vec<Episode> = samples
            .iter()
            .filter_map(|s| Episode::from_sample(s, &mut f))
            .collect();
        if eps.is_empty() {
            return Err("the profile has no calibration takes to check learning against (calibrate this user in the console first)".into());
        }
        let eps = Arc::new(eps);
        self.adapt.calibration = Some(eps.clone());
        Ok(eps)
    }

    /// The operator's feedback on the last recognised gesture: one bounded update in the
    /// background.
    pub(crate) fn give_feedback(&mut self, feedback: Feedback) {
        if self.adapt.learning.is_some() {
            self.say("still learning from the last feedback: a moment");
            return;
        }
        let Some(last) = self.events.back().map(|e| e.gesture) else {
            self.say("no gesture recognised yet: nothing to give feedback on");
            return;
        };
        let truth = match feedback {
            Feedback::Right => last,
            Feedback::Wrong => Gesture::NoGesture,
            Feedback::Was(g) => g,
        };
        let calibration = match self.calibration_episodes() {
            Ok(c) => c,
            Err(e) => {
                self.say(format!("feedback not learned: {e}"));
                return;
            }
        };
        let Some(pl) = &self.pipeline else { return };
        let recent = pl.recent_windows();
        if recent.is_empty() {
            self.say("no windows to learn from yet");
            return;
        }
        let observations = recent;
        let implied = implied_labels(&observations, truth);
        let episode = Episode {
            id: format!("feedback {}", self.adapt.kept + self.adapt.reverted + 1),
            gesture: truth,
            ground_truth: None,
            points: 300 + 40 * (observations.len().saturating_sub(1)),
            labels: implied,
            observations,
            window: 300,
            stride: 40,
        };
        // Learning continues on the learning model (which may not be the one in use).
        let (from_net, from_vars) = match &self.adapt.learning_model {
            Some((n, v)) => (n, v),
            None => (&pl.profile.net, &pl.profile.varmap),
        };
        let (net, varmap) = match clone_model(from_net, from_vars) {
            Ok(m) => m,
            Err(e) => {
                self.say(format!("feedback not learned: {e}"));
                return;
            }
        };
        if self.adapt.snapshot.is_none() {
            self.adapt.snapshot = clone_model(&pl.profile.net, &pl.profile.varmap)
                .ok()
                .map(|(_, v)| v);
        }
        let hyper = pl.profile.file.training;
        let seed = self.adapt.kept as u64 * 7919 + self.adapt.reverted as u64;
        let (tx, rx) = mpsc::channel();
        let mut learner = self
            .adapt
            .learner
            .take()
            .unwrap_or_else(|| FeedbackLearner::new(FeedbackLimits::default()));
        let job = move || {
            let check: Vec<Episode> = calibration.iter().step_by(3).cloned().collect();
            let mut rng = crate::synth::Rng::new(seed);
            let r = learner
                .learn(
                    &net,
                    &varmap,
                    &hyper,
                    episode,
                    &calibration,
                    &check,
                    &mut rng,
                )
                .map(|update| LearnResult {
                    update,
                    varmap,
                    net,
                    learner,
                })
                .map_err(|e| e.to_string());
            let _ = tx.send(r);
        };
        self.adapt.learning = Some(rx);
        if self.config.deterministic {
            job();
        } else {
            std::thread::spawn(job);
        }
        self.say(format!(
            "learning from your feedback: {}",
            describe(feedback, last)
        ));
        self.poll_learning();
    }

    /// Forgets what feedback learning knew of the model in use (the learner with its model as
    /// loaded, the learning model, the undo snapshot, the cached calibration takes, an update
    /// still running): called whenever the model in use is replaced — another profile, a
    /// recalibration accepted, an earlier version restored — so nothing learned on one model
    /// is ever copied onto another.
    pub(crate) fn forget_feedback_learning(&mut self) {
        self.adapt.learning = None;
        self.adapt.learner = None;
        self.adapt.learning_model = None;
        self.adapt.learned_in_use = false;
        self.adapt.kept = 0;
        self.adapt.reverted = 0;
        self.adapt.snapshot = None;
        self.adapt.calibration = None;
    }

    /// Picks up a finished background update (called by `advance`).
    pub(crate) fn poll_learning(&mut self) {
        let Some(rx) = &self.adapt.learning else {
            return;
        };
        let Ok(result) = rx.try_recv() else {
            return;
        };
        self.adapt.learning = None;
        let result = result.map(|mut r| {
            self.adapt.learner = Some(std::mem::replace(
                &mut r.learner,
                FeedbackLearner::new(FeedbackLimits::default()),
            ));
            r
        });
        let r = match result {
            Ok(r) => r,
            Err(e) => {
                self.say(format!("feedback not learned: {e}"));
                return;
            }
        };
        let ahead = self
            .adapt
            .learner
            .as_ref()
            .is_some_and(FeedbackLearner::learned_is_ahead);
        // The weights in use: the learning model once it is ahead, else the model as loaded.
        let in_use = if ahead {
            Some(&r.varmap)
        } else {
            self.adapt
                .learner
                .as_ref()
                .and_then(|l| l.loaded())
                .map(|(_, v)| v)
        };
        if let (Some(v), Some(pl)) = (in_use, &self.pipeline) {
            if let Err(e) = copy_vars(v, &pl.profile.varmap, 1.0) {
                self.say(format!("feedback update not applied: {e}"));
                return;
            }
        }
        self.adapt.learned_in_use = ahead;
        let update = r.update;
        self.adapt.learning_model = Some((r.net, r.varmap));
        let in_use_text = if ahead {
            "in use (u undoes, W keeps it in the profile)"
        } else {
            "in use once it beats the model as loaded on your feedback"
        };
        match update {
            FeedbackUpdate::Kept => {
                self.adapt.kept += 1;
                let text = format!(
                    "learned from feedback ({} kept, {} reverted): {in_use_text}",
                    self.adapt.kept, self.adapt.reverted
                );
                self.record_note(&text);
                self.say(text);
            }
            FeedbackUpdate::Reverted => {
                self.adapt.reverted += 1;
                self.say(format!(
                    "feedback update reverted: it lowered accuracy on the calibration takes; {in_use_text}"
                ));
            }
            FeedbackUpdate::Reset => {
                self.adapt.kept = 0;
                let text = "feedback learning reset: the model as loaded classified your recent feedback better than what was learned; back to it".to_string();
                self.record_note(&text);
                self.say(text);
            }
        }
    }

    /// Undo: first what feedback taught since loading; else the profile's previous saved
    /// version.
    pub(crate) fn revert_model(&mut self) {
        if let Some(snapshot) = self.adapt.snapshot.take() {
            if let Some(pl) = &self.pipeline {
                if let Err(e) = copy_vars(&snapshot, &pl.profile.varmap, 1.0) {
                    self.say(format!("not reverted: {e}"));
                    return;
                }
            }
            self.interlock(super::interlock::Change::Profile);
            let n = std::mem::take(&mut self.adapt.kept);
            self.adapt.learner = None;
            self.adapt.learning_model = None;
            self.adapt.learned_in_use = false;
            self.say(format!("undid {n} feedback update(s): the model as loaded"));
            return;
        }
        if self.profile_is_bundled() {
            self.say("the bundled demo profile has no earlier version");
            return;
        }
        let Some(pl) = &mut self.pipeline else {
            self.say("no profile in use");
            return;
        };
        match pl.profile.revert() {
            Ok(v) => {
                pl.reset();
                self.interlock(super::interlock::Change::Profile);
                self.forget_feedback_learning();
                self.say(format!("profile reverted to model v{v}"));
            }
            Err(e) => self.say(format!("not reverted: {e}")),
        }
    }

    /// Keep what feedback taught: save it as the profile's next model version.
    pub(crate) fn save_model(&mut self) {
        if self.adapt.kept == 0 {
            self.say("nothing learned to keep");
            return;
        }
        if !self.adapt.learned_in_use {
            self.say("the learned model is not in use yet (it has not classified your recent feedback better than the model as loaded): nothing to keep");
            return;
        }
        if self.profile_is_bundled() {
            self.say(
                "the bundled demo profile cannot be changed: calibrate a user of your own (2)",
            );
            return;
        }
        let Some(pl) = &mut self.pipeline else { return };
        let note = format!("{} feedback update(s) in the console", self.adapt.kept);
        let varmap = pl.profile.varmap.clone();
        match pl.profile.save_new_version(&varmap, &note) {
            Ok(v) => {
                self.adapt.kept = 0;
                self.adapt.snapshot = None;
                // The saved model is the new "as loaded": learning starts afresh from it.
                self.adapt.learner = None;
                self.adapt.learning_model = None;
                self.adapt.learned_in_use = false;
                self.say(format!("saved as model v{v} (u goes back)"));
            }
            Err(e) => self.say(format!("not saved: {e}")),
        }
    }

    pub(crate) fn record_note(&mut self, text: &str) {
        self.record_event(crate::session::Record::Note {
            t: 0.0,
            text: text.to_string(),
        });
    }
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
        let pl = app.pipeline.as_ref().unwrap();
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
