//! The cross-session experiments of adaptation: a model trained on a user's earlier sessions
//! meets a new session (the armband taken off and put back) and adapts to it — by rotation
//! correction from K sync takes, by recalibration from K takes of each gesture, or online from
//! the operator's feedback. Each compares with the frozen model on exactly the samples it scores.

use crate::gesture::Gesture;
use crate::hgr::adapt::{
    check_with_model, estimate_rotation, recalibrate, reference_from, take_pattern, Recalibration,
    Rotation, RotationEstimate, SyncError, SyncReference,
};
use crate::hgr::decider::{onset_first_answers, OnsetModel, OnsetSettings};
use crate::hgr::event_figures::EventFigures;
use crate::hgr::feedback::{clone_model, implied_labels, FeedbackLearner, FeedbackLimits};
use crate::hgr::onset::RestLevel;
use crate::hgr::{
    answer, channels_for, continue_training, episodes, score, Answer, Episode, Hyper, QNetwork,
    TimePoint, TrainError, UserScore,
};
use crate::rng::Rng;
use crate::session::{EpnSample, EpnUser, Split};
use crate::signal::{ChannelSet, Featurizer, FeaturizerConfig};
use candle_nn::VarMap;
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
    /// The adapted model's answer on each scored sample, in file order, with the split the
    /// sample has in the user's file (testing, but for a within-session run's takes): exactly
    /// the samples of `adapted` (the takes used to adapt are not among them), for EPN's
    /// evaluator (`eval --responses`), so anyone can check the figures. Online feedback: the
    /// answer of the model in use when the sample came, before its feedback. Left out of the
    /// JSON report (the responses file holds them).
    #[serde(skip)]
    pub answers: Vec<ScoredTake>,
    /// The figures of the console's events on the scored takes (the adapted model's, with the
    /// onset decider first where the adaptation gives one: [`DayOutcome::fired_as_console`]).
    #[serde(skip)]
    pub console_events: EventFigures,
}

/// One scored take: the answer, and the split the take has in the user's file (its key is
/// only unique within that split).
#[derive(Debug, Clone)]
pub struct ScoredTake {
    /// The take's split in the file.
    pub split: Split,
    /// The model's answer and its verdict.
    pub answer: Answer,
}

impl ScoredTake {
    /// Answers on samples of the testing split (a cross-session run scores only those).
    fn testing(answers: Vec<Answer>) -> Vec<ScoredTake> {
        answers
            .into_iter()
            .map(|answer| ScoredTake {
                split: Split::Testing,
                answer,
            })
            .collect()
    }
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
            answers: ScoredTake::testing(answers),
            console_events: EventFigures::default(),
        }
    }

    /// The answers' events made the console's, as its profile after this adaptation fires
    /// them: with `onset` (the adapted profile's `[onset]`), the decider first on each scored
    /// take as the model saw it (`scored`, turned where the adaptation turns), the network's
    /// events correcting ([`onset_first_answers`]); without, the network's alone. Their
    /// figures against `rest`, the measuring rule's rest level (none: no figures).
    fn fired_as_console(
        mut self,
        onset: Option<&OnsetModel>,
        scored: &[EpnSample],
        rest: Option<&RestLevel>,
    ) -> DayOutcome {
        if let Some(model) = onset {
            onset_first_answers(
                model,
                scored,
                self.answers.iter_mut().map(|t| &mut t.answer),
            );
        }
        if let Some(rest) = rest {
            self.console_events =
                EventFigures::of_answers(scored, self.answers.iter().map(|t| &t.answer), rest);
        }
        self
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
        /// How a recalibration fine-tunes it.
        fine_tune: Recalibration,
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
    // The `[onset]` of the user's own profile (trained on their training split, as `train`
    // fits it); a given base (a general model) has none.
    let base_onset = || match base {
        Base::Own => onset_of(user.split(Split::Training)),
        Base::Given { .. } => None,
    };
    match adaptation {
        Adaptation::Sync(k) => {
            let (takes, scored) = split_first(user, k, &[Gesture::WaveOut]);
            let started = Instant::now();
            let est = rotation_from(user, &takes, allow_reversed, Some((net, &mut f)), base)
                .map_err(data)?;
            let adapt_s = started.elapsed().as_secs_f64();
            let frozen = score(net, &episodes_of(&scored, &mut f), time_point)?.0;
            let r = est.map_or(Rotation::IDENTITY, |e| e.rotation);
            let turned = rotate_all(&scored, r);
            let adapted = score(net, &episodes_of(&turned, &mut f), time_point)?;
            // A turn alone leaves the profile's decider as it was, on turned frames.
            Ok(
                DayOutcome::scored(user, adaptation, est, frozen, adapted, adapt_s)
                    .fired_as_console(
                        base_onset().as_ref(),
                        &turned,
                        measuring_rest(user, &takes).as_ref(),
                    ),
            )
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
            let rest = measuring_rest(user, &takes);
            let (adapted, adapt_s, onset, seen) = if k == 0 {
                ((frozen.clone(), frozen_answers), 0.0, base_onset(), scored)
            } else {
                let turned_takes = rotate_all(&takes, turn);
                let new = episodes_of(&turned_takes, &mut f);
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
                    &match base {
                        Base::Given { fine_tune, .. } => *fine_tune,
                        Base::Own => Recalibration::default(),
                    },
                    |_| {},
                )?;
                let s = started.elapsed().as_secs_f64();
                let (adapted, seen) = if turn == Rotation::IDENTITY {
                    (score(&n2, &scored_eps, time_point)?, scored)
                } else {
                    let turned = rotate_all(&scored, turn);
                    (
                        score(&n2, &episodes_of(&turned, &mut f), time_point)?,
                        turned,
                    )
                };
                // The console's recalibration refits the decider on the profile's own takes
                // (a given base has none) and the new ones, turned as the frames are.
                let earlier = user.split(Split::Training).filter(|_| !given);
                let onset = onset_of(earlier.chain(&turned_takes)).or_else(base_onset);
                (adapted, s, onset, seen)
            };
            Ok(
                DayOutcome::scored(user, adaptation, est, frozen, adapted, adapt_s)
                    .fired_as_console(onset.as_ref(), &seen, rest.as_ref()),
            )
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
            let turned_takes = rotate_all(&takes, turn);
            let new = episodes_of(&turned_takes, &mut f);
            continue_training(&n2, &v2, &new, &fine, false, |_| {})?;
            let adapt_s = started.elapsed().as_secs_f64();
            let adapted = score(&n2, &scored_eps, time_point)?;
            Ok(
                DayOutcome::scored(user, adaptation, est, frozen, adapted, adapt_s)
                    .fired_as_console(
                        onset_of(&turned_takes).as_ref(),
                        &rotate_all(&scored, turn),
                        measuring_rest(user, &takes).as_ref(),
                    ),
            )
        }
        Adaptation::OnlineFeedback(_) if given => Err(TrainError::Setting(
            "online feedback adapts the user's own model (its calibration takes are its check): not with a given base".into(),
        )),
        Adaptation::OnlineFeedback(p) => online_feedback(user, net, varmap, hyper, p, time_point),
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
        let a_frozen = answer(net, e, time_point)?;
        // The operator lives with the model in use: the learned one once it is ahead.
        let a_live = if learner.learned_is_ahead() {
            answer(&n2, e, time_point)?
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
        answers: ScoredTake::testing(answers),
        console_events: EventFigures::default(),
    }
    .fired_as_console(
        onset_of(user.split(Split::Training)).as_ref(),
        &user.split(Split::Testing).cloned().collect::<Vec<_>>(),
        measuring_rest(user, &[]).as_ref(),
    ))
}

/// The `[onset]` a profile trained on `takes` carries, fitted as calibration fits it (none
/// where they give too few windows).
fn onset_of<'a>(takes: impl IntoIterator<Item = &'a EpnSample>) -> Option<OnsetModel> {
    OnsetModel::fit(
        &takes.into_iter().collect::<Vec<_>>(),
        OnsetSettings::default(),
    )
    .ok()
}

/// The measuring rule's rest level (the movement onsets of the event figures): the user's
/// training rest takes, as the other modes measure; else the adaptation's `takes` (a
/// within-session run's sessions have no training split).
fn measuring_rest(user: &EpnUser, takes: &[EpnSample]) -> Option<RestLevel> {
    RestLevel::from_takes(&user.split(Split::Training).collect::<Vec<_>>())
        .or_else(|| RestLevel::from_takes(&takes.iter().collect::<Vec<_>>()))
}
