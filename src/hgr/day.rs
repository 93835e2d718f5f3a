//! The cross-session experiments of adaptation: a model trained on a user's earlier sessions
//! meets a new session (the armband taken off and put back) and adapts to it — by rotation
//! correction from K sync takes, by recalibration from K takes of each gesture, or online from
//! the operator's feedback. Each compares with the frozen model on exactly the samples it scores.

use super::adapt::{
    check_with_model, estimate_rotation, recalibrate, reference_from, take_pattern, Recalibration,
    Rotation, RotationEstimate, SyncError, SyncReference,
};
use super::agent::{score, Answer};
use super::episode::Episode;
use super::eval::{
    is_valid, overlap_factor, Response, TimePoint, UserScore, RECOGNITION_THRESHOLD,
};
use super::experiment::{channels_for, episodes};
use super::net::QNetwork;
use super::train::{continue_training, copy_vars, Hyper, TrainError};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::rng::Rng;
use crate::session::{EpnSample, EpnUser, Split};
use crate::signal::{ChannelSet, Featurizer, FeaturizerConfig, Observation};
use candle_nn::VarMap;
use rand::RngCore;
use serde::Serialize;
use std::time::Instant;

/// What a user's new session is adapted with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Adaptation {
    /// Rotation correction from the first K waveOut takes of the new session.
    Sync(usize),
    /// Recalibration from the first K takes of each gesture (the rotation their waveOut takes
    /// show applied first when it is clear, as the console does).
    Recalibrate(usize),
    /// The session replayed in order with simulated operator feedback on a fraction of events.
    OnlineFeedback(f64),
    /// A given base model (a general one) fine-tuned on the user's own trainingSamples (their
    /// earlier sessions, turned to it by their waveOut takes), then scored frozen on the new
    /// session as a per-user model is: no take of the new session used.
    OwnSessions,
}

/// Passes of the [`Adaptation::OwnSessions`] fine-tune over the user's own sessions (one fixed
/// setting, not tuned: fewer than training from scratch, the weights start close).
pub const OWN_SESSIONS_EPOCHS: usize = 3;

/// Its Adam learning rate: the recalibration's, a third of training from scratch's.
pub const OWN_SESSIONS_LEARNING_RATE: f64 = 3e-4;

/// One user's result.
#[derive(Debug, Clone, Serialize)]
pub struct DayOutcome {
    /// The user.
    pub user: String,
    /// The adaptation.
    pub adaptation: Adaptation,
    /// The rotation found (sync and recalibration).
    pub rotation: Option<RotationEstimate>,
    /// The frozen model on the scored samples.
    pub frozen: UserScore,
    /// The adapted model on the same samples.
    pub adapted: UserScore,
    /// Seconds spent adapting (rotation estimate, training).
    pub adapt_s: f64,
    /// Online feedback: running classification accuracy after each sample, frozen and adapted.
    pub running: Option<(Vec<f64>, Vec<f64>)>,
    /// Online feedback: updates kept, updates reverted by the calibration guard, and resets to
    /// the model as loaded by the prequential check.
    pub updates: Option<(usize, usize, usize)>,
    /// The adapted model's answer on each scored sample, in file order: exactly the samples of
    /// `adapted` (the takes used to adapt are not among them), for EPN's evaluator
    /// (`eval --responses`), so anyone can check the figures. Online feedback: the answer of
    /// the model in use when the sample came, before its feedback. Left out of the JSON report
    /// (the responses file holds them).
    #[serde(skip)]
    pub answers: Vec<Answer>,
}

impl DayOutcome {
    fn scored(
        user: &EpnUser,
        adaptation: Adaptation,
        rotation: Option<RotationEstimate>,
        frozen: UserScore,
        (adapted, answers): (UserScore, Vec<Answer>),
        adapt_s: f64,
    ) -> DayOutcome {
        DayOutcome {
            user: user.name.clone(),
            adaptation,
            rotation,
            frozen,
            adapted,
            adapt_s,
            running: None,
            updates: None,
            answers,
        }
    }
}

fn featurizer_for(user: &EpnUser) -> Result<Featurizer, TrainError> {
    Featurizer::new(FeaturizerConfig {
        channels: channels_for(user),
        ..FeaturizerConfig::default()
    })
    .map_err(|e| TrainError::Setting(e.to_string()))
}

fn episodes_of(samples: &[EpnSample], f: &mut Featurizer) -> Vec<Episode> {
    samples
        .iter()
        .filter_map(|s| Episode::from_sample(s, f))
        .collect()
}

/// A copy of a network and its weights (adaptation never touches the base model).
pub fn clone_model(net: &QNetwork, varmap: &VarMap) -> Result<(QNetwork, VarMap), TrainError> {
    let (n, v) = QNetwork::fresh(net.config())?;
    copy_vars(varmap, &v, 1.0)?;
    Ok((n, v))
}

/// The first `k` testing samples of `gesture`, in file order, and the rest of the testing split.
fn split_first(user: &EpnUser, k: usize, gestures: &[Gesture]) -> (Vec<EpnSample>, Vec<EpnSample>) {
    let mut taken = [0usize; crate::gesture::GESTURE_COUNT];
    let (mut first, mut rest) = (Vec::new(), Vec::new());
    for s in user.split(Split::Testing) {
        match s.gesture {
            Some(g) if gestures.contains(&g) && taken[g.index()] < k => {
                taken[g.index()] += 1;
                first.push(s.clone());
            }
            Some(_) => rest.push(s.clone()),
            None => {}
        }
    }
    (first, rest)
}

fn rotation_from(
    user: &EpnUser,
    takes: &[EpnSample],
    allow_reversed: bool,
    check: Option<(&QNetwork, &mut Featurizer)>,
    base: &Base<'_>,
) -> Result<Option<RotationEstimate>, SyncError> {
    let sync: Vec<&EpnSample> = takes
        .iter()
        .filter(|s| s.gesture == Some(Gesture::WaveOut))
        .collect();
    if sync.is_empty() {
        return Ok(None);
    }
    let reference = match base {
        Base::Own => {
            let training: Vec<&EpnSample> = user.split(Split::Training).collect();
            reference_from(&training, Gesture::WaveOut)?
        }
        Base::Given { reference, .. } => (*reference).clone(),
    };
    let patterns = sync
        .iter()
        .map(|s| take_pattern(&s.id, &s.emg, s.ground_truth.as_deref(), Gesture::WaveOut))
        .collect::<Result<Vec<_>, _>>()?;
    let estimate = estimate_rotation(&reference, &patterns, allow_reversed)?;
    match check {
        // The first take is the one the network checks (one sync take is the day's routine).
        Some((net, f)) => check_with_model(
            estimate,
            net,
            f,
            &sync[0].id,
            &sync[0].frames(),
            sync[0].ground_truth.as_deref(),
            Gesture::WaveOut,
        )
        .map(Some),
        None => Ok(Some(estimate)),
    }
}

fn rotate_all(samples: &[EpnSample], r: Rotation) -> Vec<EpnSample> {
    samples.iter().map(|s| r.apply_sample(s)).collect()
}

/// The model a user's new session is adapted from.
#[derive(Debug, Clone, Copy)]
pub enum Base<'a> {
    /// The user's own, trained on their training split: the rotation is found against their
    /// training waveOut takes, and recalibration replays their training takes.
    Own,
    /// A given model (e.g. a general one, `eval --base`): the rotation is found against its
    /// reference, recalibration replays nothing (a new user has no old takes), and the
    /// windows have its channels.
    Given {
        /// The model's sync reference (a general model's canonical one).
        reference: &'a SyncReference,
        /// The channels its network takes.
        channels: ChannelSet,
    },
}

/// Runs one adaptation on one user from a base model (`net`, `varmap`: left unchanged):
/// [`Base::Own`], the model trained on their own training split; with [`Base::Given`], recalibration applies the
/// sync rotation found against the base's reference whenever the takes' waveOut gives one
/// (clear or not: a general model knows only its canonical frame, so an unturned user is
/// further from it than a doubtful turn), and online feedback is refused (it checks against
/// the user's own calibration takes).
#[allow(clippy::too_many_arguments)]
pub fn adapt_and_score(
    user: &EpnUser,
    net: &QNetwork,
    varmap: &VarMap,
    hyper: &Hyper,
    adaptation: Adaptation,
    time_point: TimePoint,
    allow_reversed: bool,
    base: &Base<'_>,
) -> Result<DayOutcome, TrainError> {
    let mut f = match base {
        Base::Own => featurizer_for(user)?,
        Base::Given { channels, .. } => Featurizer::new(FeaturizerConfig {
            channels: *channels,
            ..FeaturizerConfig::default()
        })
        .map_err(|e| TrainError::Setting(e.to_string()))?,
    };
    let given = matches!(base, Base::Given { .. });
    let data = |e: SyncError| TrainError::Data(format!("user {}: {e}", user.name));
    match adaptation {
        Adaptation::Sync(k) => {
            let (takes, scored) = split_first(user, k, &[Gesture::WaveOut]);
            let started = Instant::now();
            let est = rotation_from(user, &takes, allow_reversed, Some((net, &mut f)), base)
                .map_err(data)?;
            let adapt_s = started.elapsed().as_secs_f64();
            let frozen = score(net, &episodes_of(&scored, &mut f), time_point)?.0;
            let r = est.map_or(Rotation::IDENTITY, |e| e.rotation);
            let adapted = score(
                net,
                &episodes_of(&rotate_all(&scored, r), &mut f),
                time_point,
            )?;
            Ok(DayOutcome::scored(
                user, adaptation, est, frozen, adapted, adapt_s,
            ))
        }
        Adaptation::Recalibrate(k) => {
            // A clear rotation from the takes' waveOut is applied to the takes and to what
            // follows before the fine-tune, so the network stays in its calibration's frame of
            // pods and only learns what the turn does not explain.
            // The pattern's estimate alone: the fine-tune learns a residual pod itself (the
            // model's check here measured lower, README → Adaptation).
            let (takes, scored) = split_first(user, k, &Gesture::ALL);
            let est = rotation_from(user, &takes, allow_reversed, None, base).map_err(data)?;
            let turn = est
                .filter(|e| given || e.is_clear())
                .map_or(Rotation::IDENTITY, |e| e.rotation);
            let scored_eps = episodes_of(&scored, &mut f);
            if scored_eps.is_empty() {
                return Err(TrainError::Data(format!(
                    "user {}: no testing samples left to score after taking {k} of each gesture",
                    user.name
                )));
            }
            let (frozen, frozen_answers) = score(net, &scored_eps, time_point)?;
            let started = Instant::now();
            let (adapted, adapt_s) = if k == 0 {
                ((frozen.clone(), frozen_answers), 0.0)
            } else {
                let new = episodes_of(&rotate_all(&takes, turn), &mut f);
                let old = if given {
                    Vec::new()
                } else {
                    episodes(user, Split::Training, &mut f)
                };
                let (n2, v2) = clone_model(net, varmap)?;
                recalibrate(
                    &n2,
                    &v2,
                    hyper,
                    &new,
                    &old,
                    &Recalibration::default(),
                    |_| {},
                )?;
                let s = started.elapsed().as_secs_f64();
                let adapted = if turn == Rotation::IDENTITY {
                    score(&n2, &scored_eps, time_point)?
                } else {
                    score(
                        &n2,
                        &episodes_of(&rotate_all(&scored, turn), &mut f),
                        time_point,
                    )?
                };
                (adapted, s)
            };
            Ok(DayOutcome::scored(
                user, adaptation, est, frozen, adapted, adapt_s,
            ))
        }
        Adaptation::OwnSessions if !given => Err(TrainError::Setting(
            "fine-tuning on the user's own sessions starts from a given base model (--base or --general)".into(),
        )),
        Adaptation::OwnSessions => {
            let labelled = |split| {
                user.split(split)
                    .filter(|s| s.gesture.is_some())
                    .cloned()
                    .collect::<Vec<EpnSample>>()
            };
            let (takes, scored) = (labelled(Split::Training), labelled(Split::Testing));
            // The turn from the earlier sessions' waveOut takes (clear or not, as for any
            // given base): nothing of the new session is looked at before scoring it.
            let est = rotation_from(user, &takes, allow_reversed, None, base).map_err(data)?;
            let turn = est.map_or(Rotation::IDENTITY, |e| e.rotation);
            let scored_eps = episodes_of(&rotate_all(&scored, turn), &mut f);
            if scored_eps.is_empty() {
                return Err(TrainError::Data(format!(
                    "user {}: no labelled testing samples to score",
                    user.name
                )));
            }
            let frozen = score(net, &scored_eps, time_point)?.0;
            let started = Instant::now();
            let (n2, v2) = clone_model(net, varmap)?;
            let fine = Hyper {
                epochs: OWN_SESSIONS_EPOCHS,
                learning_rate: OWN_SESSIONS_LEARNING_RATE,
                ..*hyper
            };
            let new = episodes_of(&rotate_all(&takes, turn), &mut f);
            continue_training(&n2, &v2, &new, &fine, false, |_| {})?;
            let adapt_s = started.elapsed().as_secs_f64();
            let adapted = score(&n2, &scored_eps, time_point)?;
            Ok(DayOutcome::scored(
                user, adaptation, est, frozen, adapted, adapt_s,
            ))
        }
        Adaptation::OnlineFeedback(_) if given => Err(TrainError::Setting(
            "online feedback adapts the user's own model (its calibration takes are its check): not with a given base".into(),
        )),
        Adaptation::OnlineFeedback(p) => online_feedback(user, net, varmap, hyper, p, time_point),
    }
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
    let answer = super::agent::answer(net, episode, TimePoint::First)?;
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

fn online_feedback(
    user: &EpnUser,
    net: &QNetwork,
    varmap: &VarMap,
    hyper: &Hyper,
    fraction: f64,
    time_point: TimePoint,
) -> Result<DayOutcome, TrainError> {
    let mut f = featurizer_for(user)?;
    let testing = episodes(user, Split::Testing, &mut f);
    let calibration = episodes(user, Split::Training, &mut f);
    // The check set: every third calibration take (fixed), so the guard is cheap.
    let check: Vec<Episode> = calibration.iter().step_by(3).cloned().collect();
    let (n2, v2) = clone_model(net, varmap)?;
    let mut rng = Rng::new(0xFEED ^ user.name.len() as u64);
    let mut learner = FeedbackLearner::new(FeedbackLimits::default());
    let (mut frozen_right, mut adapted_right) = (0usize, 0usize);
    let (mut frozen_curve, mut adapted_curve) = (Vec::new(), Vec::new());
    let (mut frozen_results, mut live_results) = (Vec::new(), Vec::new());
    let mut answers = Vec::with_capacity(testing.len());
    let started = Instant::now();
    for (i, e) in testing.iter().enumerate() {
        let a_frozen = super::agent::answer(net, e, time_point)?;
        // The operator lives with the model in use: the learned one once it is ahead.
        let a_live = if learner.learned_is_ahead() {
            super::agent::answer(&n2, e, time_point)?
        } else {
            a_frozen.clone()
        };
        frozen_results.push(a_frozen.result);
        live_results.push(a_live.result);
        frozen_right += usize::from(a_frozen.result.classified);
        adapted_right += usize::from(a_live.result.classified);
        answers.push(a_live);
        frozen_curve.push(frozen_right as f64 / (i + 1) as f64);
        adapted_curve.push(adapted_right as f64 / (i + 1) as f64);
        if rng.uniform() < fraction {
            // The operator confirms a right event or names the right gesture.
            let implied = implied_labels(&e.observations, e.gesture);
            let fb = Episode {
                labels: implied,
                ..e.clone()
            };
            learner.learn(&n2, &v2, hyper, fb, &calibration, &check, &mut rng)?;
        }
    }
    let adapt_s = started.elapsed().as_secs_f64();
    // Each sample scored as it came, before any feedback on it (prequential): what the
    // operator lived through, not the final model on data it learned from.
    let frozen = UserScore::of(&frozen_results);
    let adapted = UserScore::of(&live_results);
    Ok(DayOutcome {
        user: user.name.clone(),
        adaptation: Adaptation::OnlineFeedback(fraction),
        rotation: None,
        frozen,
        adapted,
        adapt_s,
        running: Some((frozen_curve, adapted_curve)),
        updates: Some((learner.kept, learner.reverted, learner.resets)),
        answers,
    })
}
