//! Learning from the operator's feedback while operating (the console's Adapt): the labels a
//! feedback implies, the bounded [`FeedbackLearner`], and the window accuracy and confusion the
//! calibration and recalibration reports read. The offline runs that measure it on EPN
//! (`eval --online-feedback`) are in [`crate::study::day`].

use super::agent::score;
use super::episode::Episode;
use super::eval::{is_valid, overlap_factor, Response, TimePoint, RECOGNITION_THRESHOLD};
use super::net::QNetwork;
use super::train::{continue_training, copy_vars, Hyper, TrainError};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::rng::Rng;
use crate::signal::Observation;
use candle_nn::VarMap;
use rand::RngCore;
use serde::Serialize;

/// A copy of a network and its weights (adaptation never touches the base model).
pub fn clone_model(net: &QNetwork, varmap: &VarMap) -> Result<(QNetwork, VarMap), TrainError> {
    let (n, v) = QNetwork::fresh(net.config())?;
    copy_vars(varmap, &v, 1.0)?;
    Ok((n, v))
}

/// A window belongs to the gesture the operator's feedback names when its EMG power is at least
/// this fraction of the take's most powerful window's: the take's core, where the forearm
/// surely worked. (A fifth agrees better with groundTruth's windows on the training sessions,
/// mean Dice 0.94 against 0.81, `cargo run --release --example feedback_labels`, but learning
/// from it gained less over three seeds and still left a participant a take below the frozen
/// model: README → Adaptation.)
pub const IMPLIED_POWER_FRACTION: f32 = 0.5;

/// The window labels an operator's feedback on one sample implies. The operator says what the
/// gesture was, not where: a named (or confirmed) gesture takes the windows whose EMG power is at
/// least [`IMPLIED_POWER_FRACTION`] of the most powerful window's (where the forearm was
/// working, as calibration finds a take's span from its energy); a rejected event (nothing was
/// meant) makes every window noGesture. The model's own windows do not place the gesture: they
/// are exactly what is in doubt.
pub fn implied_labels(observations: &[Observation], truth: Gesture) -> Vec<Gesture> {
    if truth == Gesture::NoGesture {
        return vec![Gesture::NoGesture; observations.len()];
    }
    working_windows(observations, IMPLIED_POWER_FRACTION)
        .into_iter()
        .map(|working| if working { truth } else { Gesture::NoGesture })
        .collect()
}

/// Which windows of a take have an EMG power (the sum of the EMG channels' spectrogram powers)
/// of at least `fraction` of the take's most powerful window's: where the forearm was working.
/// Every window false when the take has no power at all.
pub fn working_windows(observations: &[Observation], fraction: f32) -> Vec<bool> {
    let emg = crate::signal::EMG_CHANNELS;
    let power: Vec<f32> = observations
        .iter()
        .map(|o| {
            let plane = o.bins * o.frames;
            o.data[..emg.min(o.channels) * plane].iter().sum()
        })
        .collect();
    let peak = power.iter().copied().fold(0.0f32, f32::max);
    power
        .iter()
        .map(|&p| peak > 0.0 && p >= fraction * peak)
        .collect()
}

/// Bounds on learning from feedback while operating.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FeedbackLimits {
    /// Largest learning rate an update may use.
    pub learning_rate_cap: f64,
    /// An update that leaves classification accuracy on the calibration check set more than
    /// this (fraction) below where it stood before any feedback is reverted.
    pub max_drop: f64,
    /// Feedback episodes an update trains on: the newest ones (each is revisited by the
    /// updates that follow it, as a recalibration's passes revisit its takes).
    pub window: usize,
    /// Calibration episodes replayed per feedback episode trained on.
    pub replay_ratio: f64,
    /// The prequential check: over the newest this many feedback episodes (each scored when it
    /// arrived, before it was learned), the learned model must get at least as many right
    /// ([`feedback_right`]) as the model as loaded, or it goes back to the model as loaded.
    pub record: usize,
    /// The learned model is used for recognition only while, over those `record` episodes, it
    /// got at least this many more right than the model as loaded (at least 1). Why 2: a lead
    /// of one take is what chance gives a model no better than the loaded one, and switching on
    /// it cost a participant a take of the session in every seed measured (README).
    pub lead: usize,
}

impl Default for FeedbackLimits {
    fn default() -> Self {
        FeedbackLimits {
            learning_rate_cap: 3e-4,
            max_drop: 0.05,
            window: 8,
            replay_ratio: 0.34,
            record: 6,
            lead: 2,
        }
    }
}

/// Window accuracy of the greedy labels on `episodes`.
pub fn window_accuracy(net: &QNetwork, episodes: &[Episode]) -> Result<f64, TrainError> {
    let c = window_confusion(net, episodes)?;
    let right: usize = (0..GESTURE_COUNT).map(|g| c[g][g]).sum();
    let total: usize = c.iter().flatten().sum();
    Ok(right as f64 / total.max(1) as f64)
}

/// Windows of `episodes` by their label (row) and the network's greedy label (column): what
/// the calibration report says of each gesture, and what Operate reads to call a gesture
/// unsure.
pub fn window_confusion(
    net: &QNetwork,
    episodes: &[Episode],
) -> Result<[[usize; GESTURE_COUNT]; GESTURE_COUNT], TrainError> {
    let mut c = [[0usize; GESTURE_COUNT]; GESTURE_COUNT];
    for e in episodes {
        let obs: Vec<&Observation> = e.observations.iter().collect();
        let g = net.greedy(&super::train::batch_tensor(&obs)?)?;
        for (a, l) in g.iter().zip(&e.labels) {
            if let Some(row) = c.get_mut(l.index()) {
                if let Some(cell) = row.get_mut(*a as usize) {
                    *cell += 1;
                }
            }
        }
    }
    Ok(c)
}

/// Learning from the operator's feedback while operating, bounded: each feedback becomes an
/// episode with the labels it implies; an update is one pass, with the profile's method at a
/// capped learning rate, over the newest feedback episodes with calibration takes replayed
/// beside them; an update that drops classification accuracy (EPN's protocol, per take) on the
/// calibration check set more than `max_drop` below its level before any feedback is reverted.
/// (Measured alternatives, README: a per-window accuracy guard reverted nearly every update; a
/// guard on recognition as well kept too few to learn anything.) (Per-window accuracy was tried as the guard first: every update that learned the
/// new session moved some window boundaries on the old takes, and nearly all were reverted.)
///
/// A second, prequential check guards the session itself: each feedback episode is first scored
/// (right or not by [`feedback_right`]) by the learned model and by
/// the model as it was loaded, before either learns from it; when, over the newest
/// `limits.record` of them, the learned model got fewer right, it goes back to the model as
/// loaded and starts learning afresh ([`FeedbackUpdate::Reset`]); it recognises only while it
/// got `limits.lead` more right. So learning that fits the calibration takes but not the day is
/// undone by the day's own feedback, and a lead chance could give is not acted on.
pub struct FeedbackLearner {
    /// The bounds.
    pub limits: FeedbackLimits,
    feedback: Vec<Episode>,
    baseline: Option<f64>,
    /// The model as loaded (at the first feedback).
    loaded: Option<(QNetwork, VarMap)>,
    /// (learned, as loaded) right by the feedback (1) or not (0) on each feedback episode since
    /// the last reset.
    record: Vec<(usize, usize)>,
    /// Updates kept.
    pub kept: usize,
    /// Updates reverted by the guard.
    pub reverted: usize,
    /// Times the learned model went back to the model as loaded.
    pub resets: usize,
}

/// What one feedback did to the learning model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeedbackUpdate {
    /// Learned and kept: use the updated weights.
    Kept,
    /// Learned, but it lowered accuracy on the calibration check set: weights as before.
    Reverted,
    /// The learned model had done worse than the model as loaded on the recent feedback: the
    /// weights are the model as loaded again.
    Reset,
}

/// 1 when `net`'s answer on a feedback `episode` is right by the feedback alone
/// ([`feedback_right`] against the episode's implied labels), else 0.
fn right_by_feedback(net: &QNetwork, episode: &Episode) -> Result<usize, TrainError> {
    if episode.observations.is_empty() {
        return Ok(0);
    }
    let answer = super::answer(net, episode, TimePoint::First)?;
    Ok(usize::from(feedback_right(
        episode.gesture,
        &episode.labels,
        &answer.response,
    )))
}

/// Whether a response is right by the operator's feedback alone, EPN's recognition judged
/// against what the feedback tells: its class is `said` (the gesture the operator confirmed or
/// named; noGesture for a rejected event) and, for a gesture, its post-processed labels are a
/// valid EPN vector whose `said` windows overlap the windows the feedback implies
/// ([`implied_labels`]: where the forearm was working) by a Dice factor ≥
/// [`RECOGNITION_THRESHOLD`]. What the prequential check counts ([`FeedbackLearner`]): a model
/// that names the class in scattered runs, or away from the gesture, is one the operator sees
/// misbehave, and EPN would not recognise it; the class alone let a learned model that
/// classified more but recognised less take over (README).
pub fn feedback_right(said: Gesture, implied: &[Gesture], response: &Response) -> bool {
    if response.class != said {
        return false;
    }
    if said == Gesture::NoGesture {
        return true;
    }
    if !is_valid(&response.labels) {
        return false;
    }
    let marked: Vec<bool> = implied.iter().map(|&g| g == said).collect();
    overlap_factor(&marked, &response.labels, said) >= RECOGNITION_THRESHOLD
}

impl FeedbackLearner {
    /// A learner with no feedback yet.
    pub fn new(limits: FeedbackLimits) -> FeedbackLearner {
        FeedbackLearner {
            limits,
            feedback: Vec::new(),
            baseline: None,
            loaded: None,
            record: Vec::new(),
            kept: 0,
            reverted: 0,
            resets: 0,
        }
    }

    /// Whether the learned model has earned its place: over the newest `limits.record`
    /// feedback episodes (scored as they arrived), it got at least `limits.lead` more of them
    /// right than the model as loaded. Until then the console (and `eval --online-feedback`)
    /// recognise with the model as loaded and the learned one only learns.
    pub fn learned_is_ahead(&self) -> bool {
        let (learned, as_loaded) = self.recent_record();
        learned >= as_loaded + self.limits.lead.max(1)
    }

    /// Feedback episodes right by the feedback over the newest `limits.record`: (learned, as
    /// loaded).
    fn recent_record(&self) -> (usize, usize) {
        let recent = &self.record[self.record.len().saturating_sub(self.limits.record)..];
        recent
            .iter()
            .fold((0, 0), |(l, a), &(rl, ra)| (l + rl, a + ra))
    }

    /// The model as loaded (known from the first feedback on).
    pub fn loaded(&self) -> Option<&(QNetwork, VarMap)> {
        self.loaded.as_ref()
    }

    /// Feedback episodes received.
    pub fn received(&self) -> usize {
        self.feedback.len()
    }

    /// Take one feedback episode and run one update of `net` (in place), or go back to the
    /// model as loaded when the prequential check says so.
    #[allow(clippy::too_many_arguments)]
    pub fn learn(
        &mut self,
        net: &QNetwork,
        varmap: &VarMap,
        hyper: &Hyper,
        feedback: Episode,
        calibration: &[Episode],
        check: &[Episode],
        rng: &mut Rng,
    ) -> Result<FeedbackUpdate, TrainError> {
        let guard = |net: &QNetwork| -> Result<f64, TrainError> {
            Ok(score(net, check, TimePoint::First)?.0.classification)
        };
        let baseline = match self.baseline {
            Some(b) => b,
            None => {
                let b = guard(net)?;
                self.baseline = Some(b);
                b
            }
        };
        if self.loaded.is_none() {
            self.loaded = Some(clone_model(net, varmap)?);
        }
        if let Some((loaded_net, loaded_vars)) = &self.loaded {
            self.record.push((
                right_by_feedback(net, &feedback)?,
                right_by_feedback(loaded_net, &feedback)?,
            ));
            let (learned, as_loaded) = self.recent_record();
            if learned < as_loaded {
                copy_vars(loaded_vars, varmap, 1.0)?;
                self.feedback.clear();
                self.record.clear();
                self.resets += 1;
                return Ok(FeedbackUpdate::Reset);
            }
        }
        self.feedback.push(feedback);
        let (_, snapshot) = clone_model(net, varmap)?;
        let from = self
            .feedback
            .len()
            .saturating_sub(self.limits.window.max(1));
        let mut set: Vec<Episode> = self.feedback[from..].to_vec();
        let replay = if calibration.is_empty() {
            0
        } else {
            ((set.len() as f64 * self.limits.replay_ratio).round() as usize).max(1)
        };
        for _ in 0..replay {
            set.push(calibration[rng.range(0, calibration.len())].clone());
        }
        let h = Hyper {
            epochs: 1,
            learning_rate: hyper.learning_rate.min(self.limits.learning_rate_cap),
            augment_shift: 0,
            augment_gain: 0.0,
            epsilon: hyper.epsilon.min(0.1),
            seed: rng.next_u64(),
            ..*hyper
        };
        continue_training(net, varmap, &set, &h, false, |_| {})?;
        if guard(net)? + self.limits.max_drop < baseline {
            copy_vars(&snapshot, varmap, 1.0)?;
            self.reverted += 1;
            return Ok(FeedbackUpdate::Reverted);
        }
        self.kept += 1;
        Ok(FeedbackUpdate::Kept)
    }
}
