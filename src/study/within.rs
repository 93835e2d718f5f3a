//! The on-site flow, measured: a user calibrates on the first K takes of each gesture (and K
//! rest chunks) of one recording session and then operates with the same donning, so each
//! session gets its own model, trained on its first takes and scored on its later ones.
//!
//! Which session a sample was cut from comes from a recording-sessions index
//! (`<data folder>.recording-sessions.json` beside the folder of EPN files); a file the index
//! does not cover is EPN-612 style, within-session by construction: the first K takes of each
//! gesture of its trainingSamples calibrate, its testingSamples are scored.

pub use super::day::ScoredTake;
use super::day::{adapt_and_score, Adaptation, Base, DayOutcome};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::{
    train_and_score_checked, Answer, EventDelays, Hyper, QNetwork, SampleResult, TimePoint,
    TrainError, UserScore,
};
use crate::session::{EpnSample, EpnUser, Split};
use candle_nn::VarMap;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What the index file beside a data folder is named after the folder's own name.
pub const INDEX_SUFFIX: &str = ".recording-sessions.json";

/// Why a within-session run cannot be built or run.
#[derive(Debug, thiserror::Error)]
pub enum WithinError {
    /// The index could not be read or is not `{"<user>": {"training": {"idx_N": n}, …}}`.
    #[error("recording-sessions index {path}: {why}")]
    Index {
        /// The index file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The split cannot be built for this user (a sample the index misses, nothing to score).
    #[error("user {user}: {why}")]
    Split {
        /// The user.
        user: String,
        /// What is missing.
        why: String,
    },
    /// Training or scoring failed.
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// Which recording session each sample of each user was cut from:
/// user → (split, sample key) → session number.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SessionIndex {
    users: BTreeMap<String, BTreeMap<(Split, String), u32>>,
}

impl SessionIndex {
    /// Parses `{"<user>": {"training": {"idx_N": n, …}, "testing": {…}}}`.
    pub fn parse(text: &str) -> Result<SessionIndex, String> {
        let raw: BTreeMap<String, BTreeMap<String, BTreeMap<String, u32>>> =
            serde_json::from_str(text).map_err(|e| e.to_string())?;
        let mut users = BTreeMap::new();
        for (user, splits) in raw {
            let mut map = BTreeMap::new();
            for (split, ids) in splits {
                let s = Split::parse(&split)
                    .filter(|s| *s != Split::Sync)
                    .ok_or_else(|| {
                        format!("user {user}: split {split:?} is not training or testing")
                    })?;
                for (id, session) in ids {
                    map.insert((s, id), session);
                }
            }
            users.insert(user, map);
        }
        Ok(SessionIndex { users })
    }

    /// Reads and parses an index file.
    pub fn read(path: &Path) -> Result<SessionIndex, WithinError> {
        let err = |why: String| WithinError::Index {
            path: path.to_path_buf(),
            why,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        SessionIndex::parse(&text).map_err(err)
    }

    /// Where the index for the EPN file `data_file` is by convention: beside its folder, named
    /// after it (`…/myo-readings/user-1.json` → `…/myo-readings.recording-sessions.json`).
    pub fn path_for(data_file: &Path) -> Option<PathBuf> {
        let folder = data_file.parent()?;
        let name = folder.file_name()?.to_string_lossy().into_owned();
        Some(folder.with_file_name(format!("{name}{INDEX_SUFFIX}")))
    }

    /// The index for `data_file` when one exists where [`SessionIndex::path_for`] says.
    pub fn find_for(data_file: &Path) -> Result<Option<(PathBuf, SessionIndex)>, WithinError> {
        match SessionIndex::path_for(data_file) {
            Some(p) if p.is_file() => Ok(Some((p.clone(), SessionIndex::read(&p)?))),
            _ => Ok(None),
        }
    }

    /// Whether the index covers `user`.
    pub fn has_user(&self, user: &str) -> bool {
        self.users.contains_key(user)
    }

    /// The session `user`'s sample `id` of `split` was cut from.
    pub fn session_of(&self, user: &str, split: Split, id: &str) -> Option<u32> {
        self.users.get(user)?.get(&(split, id.to_string())).copied()
    }
}

/// One session's split: the takes that calibrate and the takes that are scored.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionPlan {
    /// The session's name: its number in the index, or `file` for an EPN-style file.
    pub session: String,
    /// The first K takes of each gesture, in recording order.
    pub calibration: Vec<EpnSample>,
    /// The rest of the session, in recording order; each keeps the split it has in the file.
    pub scored: Vec<EpnSample>,
}

/// The first `k` takes of each gesture of `samples` (in the order given) and the rest;
/// samples without a label are left out of both.
fn first_k(samples: &[&EpnSample], k: usize) -> (Vec<EpnSample>, Vec<EpnSample>) {
    let mut taken = [0usize; GESTURE_COUNT];
    let (mut first, mut rest) = (Vec::new(), Vec::new());
    for s in samples {
        let Some(g) = s.gesture else { continue };
        if taken[g.index()] < k {
            taken[g.index()] += 1;
            first.push((*s).clone());
        } else {
            rest.push((*s).clone());
        }
    }
    (first, rest)
}

/// The within-session split of `user` with `k` calibration takes of each gesture: one plan per
/// recording session of the index (sessions in number order, takes in file order, which is
/// recording order), or, when the index does not cover the user (or there is none), one plan
/// from the file's own splits. Sessions with nothing left to score are left out; none left at
/// all, or a labelled sample the index does not place, is an error.
pub fn plan(
    user: &EpnUser,
    index: Option<&SessionIndex>,
    k: usize,
) -> Result<Vec<SessionPlan>, WithinError> {
    let fail = |why: String| WithinError::Split {
        user: user.name.clone(),
        why,
    };
    if k == 0 {
        return Err(fail(
            "--within-session needs K ≥ 1 calibration takes".into(),
        ));
    }
    let labelled = |s: &&EpnSample| s.gesture.is_some() && s.split != Split::Sync;
    let plans: Vec<SessionPlan> = match index.filter(|i| i.has_user(&user.name)) {
        Some(index) => {
            let mut sessions: BTreeMap<u32, Vec<&EpnSample>> = BTreeMap::new();
            for s in user.samples.iter().filter(labelled) {
                let n = index
                    .session_of(&user.name, s.split, &s.id)
                    .ok_or_else(|| {
                        fail(format!(
                            "the recording-sessions index does not place {}/{}",
                            s.split.key(),
                            s.id
                        ))
                    })?;
                sessions.entry(n).or_default().push(s);
            }
            sessions
                .into_iter()
                .map(|(n, takes)| {
                    let (calibration, scored) = first_k(&takes, k);
                    SessionPlan {
                        session: n.to_string(),
                        calibration,
                        scored,
                    }
                })
                .collect()
        }
        None => {
            let training: Vec<&EpnSample> = user.split(Split::Training).filter(labelled).collect();
            let (calibration, _) = first_k(&training, k);
            let scored = user
                .split(Split::Testing)
                .filter(labelled)
                .cloned()
                .collect();
            vec![SessionPlan {
                session: "file".into(),
                calibration,
                scored,
            }]
        }
    };
    let plans: Vec<SessionPlan> = plans.into_iter().filter(|p| !p.scored.is_empty()).collect();
    if plans.is_empty() {
        return Err(fail(format!(
            "K = {k} calibration takes of each gesture leave no take to score"
        )));
    }
    Ok(plans)
}

/// One session's model and its scores.
#[derive(Debug, Clone)]
pub struct SessionOutcome {
    /// The session's name ([`SessionPlan::session`]).
    pub session: String,
    /// Takes trained on.
    pub calibration: usize,
    /// Wall time of training, seconds.
    pub train_s: f64,
    /// Scores on the session's scored takes.
    pub score: UserScore,
    /// The answers on the scored takes, in recording order.
    pub scored: Vec<ScoredTake>,
    /// Onset → event delays of the streaming recognizer replaying the scored takes, at strides
    /// 40 and 20 (as the cross-session eval reports them).
    pub delays: [EventDelays; 2],
    /// The figures of the console's events on the scored takes (the onset decider first).
    pub console_events: crate::hgr::event_figures::EventFigures,
}

/// One user's within-session result: a model per session, scores pooled over the sessions.
#[derive(Debug, Clone)]
pub struct WithinOutcome {
    /// `userInfo.name`.
    pub user: String,
    /// Per-session results, session order.
    pub sessions: Vec<SessionOutcome>,
    /// Scores over every scored take of every session (the user's row: users weigh equally in
    /// the mean over users, as in the paper, however many sessions they recorded).
    pub score: UserScore,
    /// Training time summed over the sessions, seconds.
    pub train_s: f64,
}

/// Trains one model per session of `user` on its first `k` takes of each gesture with `hyper`
/// and scores the rest of that session ([`plan`] says which takes).
pub fn train_and_score_within(
    user: &EpnUser,
    index: Option<&SessionIndex>,
    k: usize,
    hyper: &Hyper,
    time_point: TimePoint,
) -> Result<WithinOutcome, WithinError> {
    let mut sessions = Vec::new();
    for p in plan(user, index, k)? {
        // The session as a user of its own: calibration takes train, scored takes test.
        fn as_split(takes: &[EpnSample], split: Split) -> impl Iterator<Item = EpnSample> + '_ {
            takes.iter().cloned().map(move |mut s| {
                s.split = split;
                s
            })
        }
        let session_user = EpnUser {
            path: user.path.clone(),
            name: format!("{} session {}", user.name, p.session),
            general_info: user.general_info.clone(),
            user_info: user.user_info.clone(),
            samples: as_split(&p.calibration, Split::Training)
                .chain(as_split(&p.scored, Split::Testing))
                .collect(),
        };
        // A session that never recorded a gesture (69069's first has no `open`) trains on the
        // gestures it has; its scored takes cannot ask for the missing one either.
        let o = train_and_score_checked(&session_user, hyper, time_point, false, |_| {})?;
        if o.answers.len() != p.scored.len() {
            return Err(WithinError::Split {
                user: user.name.clone(),
                why: format!(
                    "session {}: {} answers for {} scored takes",
                    p.session,
                    o.answers.len(),
                    p.scored.len()
                ),
            });
        }
        let scored = p
            .scored
            .iter()
            .zip(o.answers)
            .map(|(s, answer)| ScoredTake {
                split: s.split,
                answer,
            })
            .collect();
        sessions.push(SessionOutcome {
            session: p.session,
            calibration: p.calibration.len(),
            train_s: o.train_s,
            score: o.score,
            scored,
            delays: o.delays,
            console_events: o.console_events,
        });
    }
    let results: Vec<SampleResult> = sessions
        .iter()
        .flat_map(|s| s.scored.iter().map(|t| t.answer.result))
        .collect();
    Ok(WithinOutcome {
        user: user.name.clone(),
        score: UserScore::of(&results),
        train_s: sessions.iter().map(|s| s.train_s).sum(),
        sessions,
    })
}

/// One user's within-session adaptation of a given base model (a general one): per recording
/// session, the adaptation's takes come from the start of that session, as a new user's
/// calibration would — recalibrate K: the first K takes of each gesture, the takes
/// [`train_and_score_within`] trains on; sync K: the first K waveOut takes among them — and
/// the rest of the session ([`plan`]'s scored takes at K) is scored, so the figures sit beside
/// per-user training from scratch on the same takes. The sessions' scores are pooled; the
/// rotation is the first session's; each answer keeps the split its take has in the user's
/// file. A session missing a gesture is left out of recalibration (it takes every gesture).
/// Online feedback and own sessions are refused (only the session's own takes are there).
/// `allow_reversed`: the rotation may also reverse the pod order, as in [`adapt_and_score`].
#[allow(clippy::too_many_arguments)]
pub fn adapt_within(
    user: &EpnUser,
    index: Option<&SessionIndex>,
    adaptation: Adaptation,
    net: &QNetwork,
    varmap: &VarMap,
    hyper: &Hyper,
    time_point: TimePoint,
    allow_reversed: bool,
    base: &Base<'_>,
) -> Result<DayOutcome, WithinError> {
    let k = match adaptation {
        Adaptation::Sync(k) | Adaptation::Recalibrate(k) => k,
        Adaptation::OnlineFeedback(_) | Adaptation::OwnSessions => {
            return Err(WithinError::Split {
                user: user.name.clone(),
                why: "within one session there are only its own takes to adapt from: sync or recalibrate".into(),
            })
        }
    };
    let mut parts: Vec<DayOutcome> = Vec::new();
    for p in plan(user, index, k)? {
        // A recalibration takes every gesture: a session that never recorded one (69069's
        // first has no `open`) is left out of it, where training from scratch uses the rest.
        let lacks_a_gesture = Gesture::ALL
            .iter()
            .any(|g| !p.calibration.iter().any(|s| s.gesture == Some(*g)));
        if matches!(adaptation, Adaptation::Recalibrate(_)) && lacks_a_gesture {
            continue;
        }
        let takes: Vec<EpnSample> = match adaptation {
            Adaptation::Sync(k) => p
                .calibration
                .iter()
                .filter(|s| s.gesture == Some(Gesture::WaveOut))
                .take(k)
                .cloned()
                .collect(),
            _ => p.calibration.clone(),
        };
        // The session as a new session of its own: the adaptation takes its first takes of
        // each gesture from the testing split, which here begins with exactly these.
        let session_user = EpnUser {
            path: user.path.clone(),
            name: user.name.clone(),
            general_info: user.general_info.clone(),
            user_info: user.user_info.clone(),
            samples: takes
                .into_iter()
                .chain(p.scored.iter().cloned())
                .map(|mut s| {
                    s.split = Split::Testing;
                    s
                })
                .collect(),
        };
        let mut o = adapt_and_score(
            &session_user,
            net,
            varmap,
            hyper,
            adaptation,
            time_point,
            allow_reversed,
            base,
        )?;
        let answered_in_order = o.answers.len() == p.scored.len()
            && o.answers
                .iter()
                .zip(&p.scored)
                .all(|(t, s)| t.answer.id == s.id);
        if o.adapted.samples != p.scored.len() || !answered_in_order {
            return Err(WithinError::Split {
                user: user.name.clone(),
                why: format!(
                    "session {}: {} scored for {} takes after the calibration",
                    p.session,
                    o.adapted.samples,
                    p.scored.len()
                ),
            });
        }
        // Each take back under the split it has in the file (the session was all testing).
        for (t, s) in o.answers.iter_mut().zip(&p.scored) {
            t.split = s.split;
        }
        parts.push(o);
    }
    if parts.is_empty() {
        return Err(WithinError::Split {
            user: user.name.clone(),
            why: "no recording session has a take of every gesture to recalibrate on".into(),
        });
    }
    let pool = |f: &dyn Fn(&DayOutcome) -> &UserScore| {
        UserScore::pooled(&parts.iter().map(f).collect::<Vec<_>>())
    };
    Ok(DayOutcome {
        user: user.name.clone(),
        adaptation,
        rotation: parts.first().and_then(|o| o.rotation),
        frozen: pool(&|o| &o.frozen),
        adapted: pool(&|o| &o.adapted),
        adapt_s: parts.iter().map(|o| o.adapt_s).sum(),
        running: None,
        updates: None,
        console_events: parts.iter().fold(Default::default(), |mut all, o| {
            all.merge(&o.console_events);
            all
        }),
        answers: parts.into_iter().flat_map(|o| o.answers).collect(),
    })
}

/// EPN evaluator responses for within-session runs: `{"<user>": {"training": {"idx_N":
/// response}, "testing": {…}}}`, each scored take under the split and key it has in the user's
/// file (so its truth can be looked up there), calibration takes left out; a split with no
/// scored take is left out ([`takes_json`] per user).
pub fn responses(
    outcomes: &[WithinOutcome],
    pick: impl Fn(&Answer) -> serde_json::Value,
) -> serde_json::Value {
    let all: serde_json::Map<String, serde_json::Value> = outcomes
        .iter()
        .map(|o| {
            let takes = o.sessions.iter().flat_map(|s| &s.scored);
            (o.user.clone(), takes_json(takes, &pick))
        })
        .collect();
    serde_json::Value::Object(all)
}

/// One user's scored takes in the EPN evaluator's layout, `{"training": {"idx_N": …},
/// "testing": {…}}`: each take's `pick` under the split and key it has in the user's file; a
/// split with no scored take left out.
pub fn takes_json<'a>(
    takes: impl IntoIterator<Item = &'a ScoredTake>,
    pick: impl Fn(&Answer) -> serde_json::Value,
) -> serde_json::Value {
    let mut splits: BTreeMap<&str, serde_json::Map<String, serde_json::Value>> = BTreeMap::new();
    for t in takes {
        splits
            .entry(t.split.short())
            .or_default()
            .insert(t.answer.id.clone(), pick(&t.answer));
    }
    serde_json::Value::Object(
        splits
            .into_iter()
            .map(|(k, v)| (k.to_string(), serde_json::Value::Object(v)))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gesture::Gesture;
    use crate::synth::{synthetic_user, SynthConfig};

    /// A synthetic user whose 3 takes of each gesture per split are two sessions: training =
    /// session 1, testing = session 2.
    fn user_and_index() -> (EpnUser, SessionIndex) {
        let user = synthetic_user(SynthConfig {
            per_gesture: 3,
            points: 600,
            imu: false,
            ..SynthConfig::default()
        });
        let mut text = serde_json::Map::new();
        for (split, n) in [(Split::Training, 1), (Split::Testing, 2)] {
            let ids: serde_json::Map<String, serde_json::Value> = user
                .split(split)
                .map(|s| (s.id.clone(), serde_json::json!(n)))
                .collect();
            text.insert(split.key().into(), serde_json::Value::Object(ids));
        }
        let index =
            SessionIndex::parse(&serde_json::json!({ user.name.clone(): text }).to_string())
                .unwrap();
        (user, index)
    }

    /// A tiny supervised network, one pass: seconds to train.
    fn tiny() -> Hyper {
        Hyper {
            method: crate::hgr::Method::Supervised,
            filters: 2,
            epochs: 1,
            batch: 16,
            ..Hyper::paper()
        }
    }

    fn count(takes: &[EpnSample], g: Gesture) -> usize {
        takes.iter().filter(|s| s.gesture == Some(g)).count()
    }

    #[test]
    fn each_session_calibrates_on_its_first_k_takes_of_each_gesture() {
        let (user, index) = user_and_index();
        let plans = plan(&user, Some(&index), 2).unwrap();
        assert_eq!(plans.len(), 2);
        for (p, split) in plans.iter().zip([Split::Training, Split::Testing]) {
            for g in Gesture::ALL {
                assert_eq!(count(&p.calibration, g), 2, "{g:?}, rest chunks too");
                assert_eq!(count(&p.scored, g), 1);
            }
            assert!(p
                .calibration
                .iter()
                .chain(&p.scored)
                .all(|s| s.split == split));
            // The first takes, in recording order: the scored take of each gesture comes
            // after both of its calibration takes.
            let key = |s: &EpnSample| s.id[4..].parse::<usize>().unwrap();
            for s in &p.scored {
                for c in p.calibration.iter().filter(|c| c.gesture == s.gesture) {
                    assert!(key(c) < key(s));
                }
            }
        }
        assert_eq!(plans[0].session, "1");
    }

    #[test]
    fn sessions_left_with_nothing_to_score_are_dropped_and_none_at_all_is_an_error() {
        let (mut user, index) = user_and_index();
        // Session 2 loses one take of each gesture: K = 2 leaves it nothing.
        let mut seen = [false; GESTURE_COUNT];
        user.samples.retain(|s| {
            let g = s.gesture.unwrap().index();
            s.split == Split::Training || !std::mem::replace(&mut seen[g], true)
        });
        let plans = plan(&user, Some(&index), 2).unwrap();
        assert_eq!(plans.len(), 1);
        assert_eq!(plans[0].session, "1");
        let e = plan(&user, Some(&index), 3).unwrap_err().to_string();
        assert!(e.contains("leave no take to score"), "{e}");
        assert!(plan(&user, Some(&index), 0).is_err());
    }

    #[test]
    fn a_file_the_index_does_not_cover_uses_its_own_splits() {
        let (user, _) = user_and_index();
        for index in [None, Some(SessionIndex::default())] {
            let plans = plan(&user, index.as_ref(), 1).unwrap();
            assert_eq!(plans.len(), 1);
            assert_eq!(plans[0].session, "file");
            assert_eq!(plans[0].calibration.len(), 6);
            assert!(plans[0]
                .calibration
                .iter()
                .all(|s| s.split == Split::Training));
            assert_eq!(plans[0].scored.len(), 18, "every testing take is scored");
        }
    }

    #[test]
    fn a_sample_the_index_does_not_place_is_an_error() {
        let (mut user, index) = user_and_index();
        user.samples[0].id = "idx_999".into();
        let e = plan(&user, Some(&index), 1).unwrap_err().to_string();
        assert!(e.contains("trainingSamples/idx_999"), "{e}");
        assert!(SessionIndex::parse(r#"{"u": {"sync": {"idx_1": 1}}}"#).is_err());
        assert!(SessionIndex::parse(r#"{"u": {"training": {"idx_1": "one"}}}"#).is_err());
    }

    #[test]
    fn the_index_is_found_beside_the_data_folder() {
        let p = SessionIndex::path_for(Path::new("/d/myo-readings/user-1.json")).unwrap();
        assert_eq!(p, Path::new("/d/myo-readings.recording-sessions.json"));
    }

    #[test]
    fn a_session_that_never_recorded_a_gesture_trains_on_the_ones_it_has() {
        let (mut user, index) = user_and_index();
        // Session 2 (the testing split) loses every `open` take.
        user.samples
            .retain(|s| !(s.split == Split::Testing && s.gesture == Some(Gesture::Open)));
        let hyper = tiny();
        let o = train_and_score_within(&user, Some(&index), 2, &hyper, TimePoint::First).unwrap();
        assert_eq!(o.sessions.len(), 2);
        assert_eq!(o.sessions[1].calibration, 10);
        assert_eq!(o.sessions[1].scored.len(), 5);
    }

    #[test]
    fn a_within_session_adaptation_answers_each_scored_take_under_its_own_split() {
        let (user, index) = user_and_index();
        let hyper = tiny();
        let channels = crate::hgr::channels_for(&user);
        let mut f = crate::signal::Featurizer::new(crate::signal::FeaturizerConfig {
            channels,
            ..crate::signal::FeaturizerConfig::default()
        })
        .unwrap();
        let training = crate::hgr::episodes(&user, Split::Training, &mut f);
        let t = crate::hgr::train(
            &training,
            hyper.net_config(channels.count()),
            &hyper,
            |_| {},
        )
        .unwrap();
        let reference = crate::hgr::adapt::reference_from(
            &user.split(Split::Training).collect::<Vec<_>>(),
            Gesture::WaveOut,
        )
        .unwrap();
        let base = Base::Given {
            reference: &reference,
            channels,
            fine_tune: Default::default(),
        };
        // Session 1 is the file's training split, session 2 its testing split: each scores
        // the two takes of each gesture after its first, under the split they have in the file.
        let mut want: Vec<(Split, String)> = plan(&user, Some(&index), 1)
            .unwrap()
            .iter()
            .flat_map(|p| p.scored.iter().map(|s| (s.split, s.id.clone())))
            .collect();
        want.sort();
        for a in [Adaptation::Sync(1), Adaptation::Recalibrate(1)] {
            let o = adapt_within(
                &user,
                Some(&index),
                a,
                &t.net,
                &t.varmap,
                &hyper,
                TimePoint::First,
                false,
                &base,
            )
            .unwrap();
            assert_eq!(o.adapted.samples, 24, "{a:?}");
            let mut got: Vec<(Split, String)> = o
                .answers
                .iter()
                .map(|t| (t.split, t.answer.id.clone()))
                .collect();
            got.sort();
            assert_eq!(got, want, "{a:?}");
            let r = takes_json(&o.answers, |a| serde_json::json!(a.result.classified));
            for split in [Split::Training, Split::Testing] {
                assert_eq!(r[split.short()].as_object().unwrap().len(), 12, "{r}");
            }
        }
    }

    #[test]
    fn trains_a_model_per_session_and_answers_only_the_scored_takes() {
        let (user, index) = user_and_index();
        let hyper = Hyper {
            method: crate::hgr::Method::Supervised,
            filters: 2,
            epochs: 2,
            learning_rate: 1e-3,
            beta1: 0.9,
            batch: 16,
            ..Hyper::paper()
        };
        let o = train_and_score_within(&user, Some(&index), 2, &hyper, TimePoint::First).unwrap();
        assert_eq!(o.sessions.len(), 2);
        assert_eq!(o.score.samples, 12);
        assert!(o.sessions.iter().all(|s| s.calibration == 12));
        let r = responses(std::slice::from_ref(&o), |a| {
            serde_json::to_value(&a.response).unwrap_or_default()
        });
        let u = &r[&user.name];
        let scored_ids = |split: Split| -> Vec<String> {
            let mut v: Vec<String> = o
                .sessions
                .iter()
                .flat_map(|s| &s.scored)
                .filter(|t| t.split == split)
                .map(|t| t.answer.id.clone())
                .collect();
            v.sort();
            v
        };
        for split in [Split::Training, Split::Testing] {
            let mut keys: Vec<String> = u[split.short()]
                .as_object()
                .unwrap()
                .keys()
                .cloned()
                .collect();
            keys.sort();
            assert_eq!(keys.len(), 6);
            assert_eq!(keys, scored_ids(split));
        }
        // The last take of each gesture of each session is scored, never a calibration take.
        assert!(u["training"].get("idx_1").is_none());
        let first_scored = scored_ids(Split::Testing)[0].clone();
        let first = &u["testing"][first_scored.as_str()];
        assert!(
            first["class"].is_string() && first["vectorOfLabels"].is_array(),
            "{first}"
        );
    }
}
