//! Adaptation on the committed real excerpt (participant 12345 of the myo-readings dataset):
//! rotation estimates from real waveOut takes, recalibration's refusals, profile versions and
//! revert, the day experiments end to end on a tiny model, and the console's messages for bad
//! adaptation input.

mod common;

use common::all_weights;
use myopilot::console::setup::{build, ConsoleOptions};
use myopilot::console::Action;
use myopilot::gesture::Gesture;
use myopilot::hgr::adapt::{
    check_with_model, estimate_rotation, recalibrate, reference_from, take_pattern, Recalibration,
    Rotation, SyncError, SyncReference,
};
use myopilot::hgr::feedback::{
    clone_model, feedback_right, implied_labels, FeedbackLearner, FeedbackLimits, FeedbackUpdate,
};
use myopilot::hgr::{self, Hyper, Method, NetConfig, TimePoint};
use myopilot::profile::Profile;
use myopilot::session::{read_epn, EpnSample, Split};
use myopilot::signal::{ChannelSet, Featurizer, FeaturizerConfig};
use myopilot::study::day::{adapt_and_score, Adaptation, Base};

fn excerpt() -> myopilot::session::EpnUser {
    read_epn(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(common::EXCERPT)).unwrap()
}

fn tiny() -> Hyper {
    Hyper {
        method: Method::Supervised,
        filters: 2,
        epochs: 1,
        learning_rate: 1e-3,
        beta1: 0.9,
        batch: 16,
        ..Hyper::paper()
    }
}

fn featurizer() -> Featurizer {
    Featurizer::new(FeaturizerConfig {
        channels: ChannelSet::Emg,
        ..FeaturizerConfig::default()
    })
    .unwrap()
}

fn trained(user: &myopilot::session::EpnUser, h: &Hyper) -> hgr::Trained {
    let mut f = featurizer();
    let training = hgr::episodes(user, Split::Training, &mut f);
    let net = NetConfig {
        in_channels: 8,
        filters: h.filters,
        ..NetConfig::default()
    };
    hgr::train(&training, net, h, |_| {}).unwrap()
}

/// One adaptation of `user` from their own model `t` (first time point, no reversed turn).
fn adapt_own(
    user: &myopilot::session::EpnUser,
    t: &hgr::Trained,
    h: &Hyper,
    a: Adaptation,
) -> Result<myopilot::study::day::DayOutcome, hgr::TrainError> {
    adapt_and_score(
        user,
        &t.net,
        &t.varmap,
        h,
        a,
        TimePoint::First,
        false,
        &Base::Own,
    )
}

/// The waveOut reference of the training split and the first waveOut take of the testing one.
fn sync_reference_and_take(user: &myopilot::session::EpnUser) -> (SyncReference, &EpnSample) {
    let training: Vec<&EpnSample> = user.split(Split::Training).collect();
    let reference = reference_from(&training, Gesture::WaveOut).unwrap();
    let take = user
        .split(Split::Testing)
        .find(|s| s.gesture == Some(Gesture::WaveOut))
        .unwrap();
    (reference, take)
}

#[test]
fn a_turned_armband_is_found_from_one_real_waveout_take() {
    common::portable_kernels();
    let user = excerpt();
    let (reference, take) = sync_reference_and_take(&user);
    let pattern = |s: &EpnSample| {
        take_pattern(&s.id, &s.emg, s.ground_truth.as_deref(), Gesture::WaveOut).unwrap()
    };
    let as_recorded = estimate_rotation(&reference, &[pattern(take)], false).unwrap();
    assert!(as_recorded.similarity > 0.8, "{as_recorded:?}");
    for turn in 1..8u8 {
        let r = Rotation {
            shift: turn,
            reversed: false,
        };
        let turned = r.apply_sample(take);
        let est = estimate_rotation(&reference, &[pattern(&turned)], false).unwrap();
        assert_eq!(
            est.rotation.shift,
            (as_recorded.rotation.shift + 8 - turn) % 8,
            "turned by {turn}: {est:?}"
        );
        assert!((est.similarity - as_recorded.similarity).abs() < 1e-4);
    }
}

#[test]
fn the_model_check_moves_an_estimate_one_pod_off_to_the_turn() {
    common::portable_kernels();
    let user = excerpt();
    // Small, but trained long enough to know waveOut's pods.
    let t = trained(
        &user,
        &Hyper {
            epochs: 4,
            filters: 4,
            ..tiny()
        },
    );
    let (reference, take) = sync_reference_and_take(&user);
    let mut f = featurizer();
    let turned = Rotation {
        shift: 3,
        reversed: false,
    }
    .apply_sample(take);
    let gt = turned.ground_truth.as_deref();
    let pattern = take_pattern(&turned.id, &turned.emg, gt, Gesture::WaveOut).unwrap();
    let from_pattern = estimate_rotation(&reference, &[pattern], false).unwrap();
    assert_eq!(from_pattern.rotation.shift, 5, "{from_pattern:?}");
    // The pattern's estimate placed `shift` pods round, as if it had been a pod off, with a
    // best fit poor enough for the network to be asked.
    let doubtful = hgr::adapt::RotationEstimate {
        similarity: hgr::adapt::MODEL_CHECK_MAX_SIMILARITY - 0.1,
        ..from_pattern
    };
    let placed_at = |shift: u8| {
        let r = Rotation {
            shift,
            reversed: false,
        };
        hgr::adapt::RotationEstimate {
            rotation: r,
            pattern_rotation: r,
            ..doubtful
        }
    };
    let frames = turned.frames();
    let mut check = |estimate| {
        check_with_model(
            estimate,
            &t.net,
            &mut f,
            &turned.id,
            &frames,
            gt,
            Gesture::WaveOut,
        )
        .unwrap()
    };
    for off in [4u8, 5, 6] {
        let checked = check(placed_at(off));
        assert_eq!(checked.rotation.shift, 5, "from {off}: {checked:?}");
        assert_eq!(checked.pattern_rotation.shift, off);
        assert_eq!(checked.similarity, doubtful.similarity);
        assert!(checked.model_log_prob.is_some_and(|l| l <= 0.0));
        assert_eq!(checked.describe().contains("pattern"), off != 5);
    }
    // The pattern's correlation under each shift is kept, the best one being `similarity`;
    // a neighbour the pattern finds implausible is not tried, however the network likes it.
    assert_eq!(from_pattern.shift_similarity[5], from_pattern.similarity);
    assert!(from_pattern.similarity >= hgr::adapt::MODEL_CHECK_MIN_SIMILARITY);
    let mut ruled_out = placed_at(4);
    ruled_out.shift_similarity[5] = hgr::adapt::MODEL_CHECK_MIN_SIMILARITY - 0.01;
    let kept = check(ruled_out);
    assert_eq!(kept.rotation.shift, 4, "{kept:?}");
    // A pattern that fits the reference well is not second-guessed at all.
    let fits = hgr::adapt::RotationEstimate {
        similarity: hgr::adapt::MODEL_CHECK_MAX_SIMILARITY,
        ..placed_at(4)
    };
    assert_eq!(check(fits), fits);
    // A quiet take is refused; one too short for a window leaves the estimate as it was.
    let quiet: Vec<_> = turned
        .frames()
        .iter()
        .map(|fr| myopilot::signal::Frame {
            emg: [0.001; 8],
            ..*fr
        })
        .collect();
    assert!(matches!(
        check_with_model(
            doubtful,
            &t.net,
            &mut f,
            "quiet",
            &quiet,
            None,
            Gesture::WaveOut
        ),
        Err(SyncError::NoActivity { .. })
    ));
    let onset = gt.and_then(|g| g.iter().position(|&b| b)).unwrap_or(0);
    let short = &turned.frames()[onset..onset + 250];
    let unchanged = check_with_model(
        doubtful,
        &t.net,
        &mut f,
        "short",
        short,
        None,
        Gesture::WaveOut,
    )
    .unwrap();
    assert_eq!(unchanged, doubtful);
}

#[test]
fn recalibration_without_every_gesture_is_refused_and_changes_nothing() {
    common::portable_kernels();
    let user = excerpt();
    let h = tiny();
    let t = trained(&user, &h);
    let mut f = featurizer();
    let new: Vec<hgr::Episode> = hgr::episodes(&user, Split::Testing, &mut f)
        .into_iter()
        .filter(|e| e.gesture != Gesture::Pinch)
        .collect();
    let before = all_weights(&t.varmap);
    let err = recalibrate(
        &t.net,
        &t.varmap,
        &h,
        &new,
        &[],
        &Recalibration::default(),
        |_| {},
    )
    .expect_err("refused")
    .to_string();
    assert!(
        err.contains("pinch") && err.contains("every gesture"),
        "{err}"
    );
    let after = all_weights(&t.varmap);
    assert_eq!(before, after);
}

#[test]
fn profile_versions_are_kept_and_revert_restores_the_previous_model() {
    common::portable_kernels();
    let user = excerpt();
    let h = tiny();
    let t = trained(&user, &h);
    let dir = common::tmpdir("profile-versions");
    let file = myopilot::profile::ProfileFile::trained(
        "12345",
        "excerpt".into(),
        ChannelSet::Emg,
        t.net.config(),
        h,
        None,
    );
    Profile::save(&dir, &file, &t.varmap, &serde_json::json!({})).unwrap();
    let mut p = Profile::load(&dir).unwrap();
    let weights = |p: &Profile| all_weights(&p.varmap);
    let v1 = weights(&p);
    // Nothing to revert to yet: an error, nothing changed.
    let err = p.revert().expect_err("no earlier version").to_string();
    assert!(err.contains("no earlier version"), "{err}");
    // Recalibrate a copy, save it as v2.
    let (n2, v2) = hgr::feedback::clone_model(&p.net, &p.varmap).unwrap();
    let mut f = featurizer();
    let new = hgr::episodes(&user, Split::Testing, &mut f);
    let old = hgr::episodes(&user, Split::Training, &mut f);
    recalibrate(&n2, &v2, &h, &new, &old, &Recalibration::default(), |_| {}).unwrap();
    // What goes with the new weights (a recalibration refits the onset decider).
    let v1_file = p.file.clone();
    let training: Vec<&EpnSample> = user.split(Split::Training).collect();
    p.file.onset = Some(
        myopilot::hgr::decider::OnsetModel::fit(
            &training,
            myopilot::hgr::decider::OnsetSettings::default(),
        )
        .unwrap(),
    );
    // A note the user wrote in profile.toml.
    let toml_path = dir.join("profile.toml");
    let noted = format!(
        "# my note: the left pod itches\n{}",
        std::fs::read_to_string(&toml_path).unwrap()
    );
    std::fs::write(&toml_path, noted).unwrap();
    assert_eq!(p.save_new_version(&v2, "test").unwrap(), 2);
    let note_kept = || {
        std::fs::read_to_string(&toml_path)
            .unwrap()
            .contains("# my note")
    };
    assert!(note_kept(), "a new version keeps the user's comments");
    assert!(dir.join("history/model-v1.safetensors").is_file());
    assert!(dir.join("history/profile-v1.toml").is_file());
    let reloaded = Profile::load(&dir).unwrap();
    assert_eq!(reloaded.file.model_version, 2);
    assert!(reloaded.file.onset.is_some());
    assert_ne!(weights(&reloaded), v1);
    // The user's command settings changed since: a revert keeps them.
    let mut heli = p.file.heli.unwrap_or_default();
    heli.travel_step_deg = 12.5;
    p.file.heli = Some(heli);
    // Revert: v1 again, on disk and in memory, with what went with it (no decider).
    assert_eq!(p.revert().unwrap(), 1);
    assert_eq!(weights(&p), v1);
    let back = Profile::load(&dir).unwrap();
    assert_eq!(back.file.model_version, 1);
    assert_eq!(weights(&back), v1);
    assert_eq!(back.file.onset, None, "v1's decider: none");
    assert_eq!(back.file.trained_on, v1_file.trained_on);
    assert_eq!(
        back.file.heli,
        Some(heli),
        "the command settings as they are now"
    );
    assert_eq!(p.file, back.file);
    assert!(note_kept(), "and so does a revert");
    assert!(!dir.join("history/profile-v1.toml").exists());
}

#[test]
fn day_experiments_run_end_to_end_on_real_data() {
    common::portable_kernels();
    let user = excerpt();
    let h = tiny();
    let t = trained(&user, &h);
    let sync = adapt_own(&user, &t, &h, Adaptation::Sync(1)).unwrap();
    assert_eq!(sync.adapted.samples, 5, "the sync take is not scored");
    assert_eq!(sync.frozen.samples, 5);
    assert!(sync.rotation.is_some());
    // One testing take per gesture in the excerpt: K = 1 leaves nothing to score.
    let err = adapt_own(&user, &t, &h, Adaptation::Recalibrate(1))
        .expect_err("nothing to score")
        .to_string();
    assert!(err.contains("no testing samples left"), "{err}");
    let online = adapt_own(&user, &t, &h, Adaptation::OnlineFeedback(1.0)).unwrap();
    let (kept, reverted, resets) = online.updates.unwrap();
    assert_eq!(kept + reverted + resets, 6, "feedback on every sample");
    let (frozen, adapted) = online.running.unwrap();
    assert_eq!((frozen.len(), adapted.len()), (6, 6));
    // The first sample is scored before any feedback: both models agree on it.
    assert_eq!(frozen[0], adapted[0]);
}

#[test]
fn feedback_learning_goes_back_to_the_model_as_loaded_when_the_day_disagrees() {
    common::portable_kernels();
    let user = excerpt();
    let h = Hyper {
        epochs: 2,
        ..tiny()
    };
    let t = trained(&user, &h);
    let mut f = featurizer();
    let calibration = hgr::episodes(&user, Split::Training, &mut f);
    let testing = hgr::episodes(&user, Split::Testing, &mut f);
    let new_learner = || {
        FeedbackLearner::new(FeedbackLimits {
            record: 1,
            lead: 1,
            ..FeedbackLimits::default()
        })
    };
    let mut rng = myopilot::synth::Rng::new(3);
    let mut learn = |learner: &mut FeedbackLearner,
                     (net, varmap): &(hgr::QNetwork, candle_nn::VarMap),
                     feedback: &hgr::Episode| {
        learner
            .learn(
                net,
                varmap,
                &h,
                feedback.clone(),
                &calibration,
                &calibration,
                &mut rng,
            )
            .unwrap()
    };
    let spoil = |varmap: &candle_nn::VarMap| {
        for var in varmap.all_vars() {
            var.set(&var.zeros_like().unwrap()).unwrap();
        }
    };
    let model = clone_model(&t.net, &t.varmap).unwrap();
    let mut learner = new_learner();
    // The first feedback: the learning model is the one as loaded, so there is nothing to go
    // back to.
    assert_ne!(
        learn(&mut learner, &model, &testing[0]),
        FeedbackUpdate::Reset
    );
    // Spoil the learning model (every weight 0: equal Q-values, noGesture everywhere), then
    // give feedback the loaded model gets right: the operator confirms a gesture it named in
    // one run (the feedback's labels where it named it; a tiny model names the wrong gesture
    // often, which does not matter here). The loaded model is ahead on the record, so learning
    // goes back to it.
    let feedback = testing
        .iter()
        .chain(&calibration)
        .find_map(|e| {
            let said = hgr::answer(&t.net, e, TimePoint::First).unwrap().response;
            let confirmed = hgr::Episode {
                gesture: said.class,
                labels: said.labels.clone(),
                ..e.clone()
            };
            (said.class != Gesture::NoGesture
                && feedback_right(said.class, &confirmed.labels, &said))
            .then_some(confirmed)
        })
        .expect("a take the model names a gesture on in one run");
    spoil(&model.1);
    assert!(!learner.learned_is_ahead());
    assert_eq!(
        learn(&mut learner, &model, &feedback),
        FeedbackUpdate::Reset
    );
    assert_eq!(learner.resets, 1);
    assert!(!learner.learned_is_ahead());
    assert_eq!(
        all_weights(&model.1),
        all_weights(&t.varmap),
        "the model as loaded"
    );

    // The other way round: loaded spoiled, then the learning model is the trained one and
    // classifies the feedback right where the loaded one does not: it is ahead, in use.
    let model = clone_model(&t.net, &t.varmap).unwrap();
    spoil(&model.1);
    let mut learner = new_learner();
    learn(&mut learner, &model, &feedback);
    hgr::copy_vars(&t.varmap, &model.1, 1.0).unwrap();
    learn(&mut learner, &model, &feedback);
    assert!(learner.learned_is_ahead());
    assert_eq!(learner.resets, 0);

    // With the shipped limits one take of lead is not enough to recognise with the learned
    // model: it needs `lead` = 2 over the newest six.
    assert_eq!(FeedbackLimits::default().lead, 2);
    let model = clone_model(&t.net, &t.varmap).unwrap();
    spoil(&model.1);
    let mut learner = FeedbackLearner::new(FeedbackLimits::default());
    learn(&mut learner, &model, &feedback);
    hgr::copy_vars(&t.varmap, &model.1, 1.0).unwrap();
    learn(&mut learner, &model, &feedback);
    assert!(!learner.learned_is_ahead(), "a lead of one take");
    hgr::copy_vars(&t.varmap, &model.1, 1.0).unwrap();
    learn(&mut learner, &model, &feedback);
    assert!(learner.learned_is_ahead(), "a lead of two takes");
    assert_eq!(learner.resets, 0);
}

#[test]
fn feedback_counts_a_right_class_in_scattered_runs_or_away_from_the_gesture_as_wrong() {
    common::portable_kernels();
    let g = Gesture::Fist;
    let n = Gesture::NoGesture;
    let response = |labels: Vec<Gesture>| hgr::Response {
        class: hgr::sample_class(&labels),
        time_points: (1..=labels.len()).collect(),
        processing_s: vec![0.0; labels.len()],
        labels,
    };
    // The operator's feedback implies the gesture over windows 2..=5 of 10.
    let implied = [n, g, g, g, g, n, n, n, n, n];
    let right = |labels: Vec<Gesture>| feedback_right(g, &implied, &response(labels));
    assert!(right(vec![n, g, g, g, n, n, n, n, n, n]));
    assert!(
        !right(vec![n, g, n, g, n, n, n, n, n, n]),
        "two gesture runs: EPN's vector is invalid"
    );
    assert!(
        !right(vec![n, n, n, n, n, n, n, g, g, n]),
        "one run, but where the forearm rested: Dice 0"
    );
    // Dice 2·1 / (1 + 4) = 0.4 and 2·1 / (4 + 4) = 0.25 reach the threshold; 2·1 / (5 + 4)
    // does not.
    assert!(right(vec![n, g, n, n, n, n, n, n, n, n]));
    assert!(right(vec![n, n, n, n, g, g, g, g, n, n]));
    assert!(!right(vec![n, n, n, n, g, g, g, g, g, n]));
    assert!(!feedback_right(
        Gesture::Open,
        &implied,
        &response(vec![n, g, g, n, n, n, n, n, n, n])
    ));
    // A rejected event: right when the model said nothing.
    assert!(feedback_right(n, &[n; 3], &response(vec![n, n, n])));
    assert!(!feedback_right(n, &[n; 3], &response(vec![n, g, n])));
}

#[test]
fn feedback_labels_follow_the_operator() {
    common::portable_kernels();
    let obs: Vec<myopilot::signal::Observation> = (0..6)
        .map(|k| myopilot::signal::Observation {
            data: vec![k as f32; 8 * 13 * 24],
            bins: 13,
            frames: 24,
            channels: 8,
            start_frame: 40 * k,
        })
        .collect();
    let ng = Gesture::NoGesture;
    let fist = Gesture::Fist;
    // Power 0..5 by window: a named gesture takes the windows at half the peak or more.
    assert_eq!(myopilot::hgr::feedback::IMPLIED_POWER_FRACTION, 0.5);
    let open = Gesture::Open;
    assert_eq!(
        implied_labels(&obs, open),
        vec![ng, ng, ng, open, open, open]
    );
    assert_eq!(
        implied_labels(&obs, fist),
        vec![ng, ng, ng, fist, fist, fist]
    );
    // Rejected (nothing meant): every window is noGesture.
    assert_eq!(implied_labels(&obs, ng), vec![ng; 6]);
}

#[test]
fn the_console_explains_bad_adaptation_input_and_changes_nothing() {
    common::portable_kernels();
    let mut app = build(&ConsoleOptions::demo().scripted()).unwrap();
    app.update(Action::FeedbackRight);
    let msg = app.message.clone().unwrap().1;
    assert!(msg.contains("no gesture recognised yet"), "{msg}");
    app.update(Action::RevertModel);
    let msg = app.message.clone().unwrap().1;
    assert!(msg.contains("no earlier version"), "{msg}");
    app.update(Action::SaveModel);
    assert!(app.message.clone().unwrap().1.contains("nothing learned"));
    // The demo profile without its sync reference, in use (as a profile calibrated before
    // sync references existed would be).
    let (name, mut profile) =
        myopilot::console::bundled::load_profile(&None, std::path::Path::new("profiles"))
            .expect("the bundled demo profile");
    profile.file.sync = None;
    if app.armed() {
        app.update(Action::ToggleArm);
    }
    app.flight.use_profile(
        name,
        myopilot::runtime::LivePipeline::new(profile).expect("pipeline"),
    );
    app.update(Action::SyncTake);
    let msg = app.message.clone().unwrap().1;
    assert!(msg.contains("no reference pattern"), "{msg}");
    assert!(app.adapt.sync_take.is_none());
}

/// What feedback taught one model is never carried onto another: picking a profile forgets
/// the learner, its learning model and the undo snapshot.
#[test]
fn picking_a_profile_forgets_feedback_learning() {
    common::portable_kernels();
    let mut app = build(&ConsoleOptions::demo().scripted()).unwrap();
    for _ in 0..(12.0 / 0.05) as usize {
        app.advance(0.05);
    }
    app.update(Action::FeedbackRight);
    for _ in 0..20 {
        app.advance(0.05);
    }
    assert!(app.adapt.learner.is_some(), "{:?}", app.message);
    assert!(app.adapt.learning_model.is_some());
    assert!(app.adapt.snapshot.is_some());
    app.update(Action::PickProfile);
    app.update(Action::Accept);
    let msg = app.message.clone().unwrap().1;
    assert!(msg.starts_with("profile "), "{msg}");
    assert!(app.adapt.learner.is_none());
    assert!(app.adapt.learning_model.is_none());
    assert!(app.adapt.snapshot.is_none());
    assert_eq!(app.adapt.kept, 0);
}

#[test]
fn a_session_without_a_gesture_is_left_out_of_a_within_session_recalibration() {
    common::portable_kernels();
    let mut user = excerpt();
    let h = tiny();
    let t = trained(&user, &h);
    // The excerpt is one EPN-style session: its training takes calibrate; without any `open`
    // there a recalibration (every gesture) has no session left, and says so.
    user.samples
        .retain(|s| !(s.split == Split::Training && s.gesture == Some(Gesture::Open)));
    let within = |a: Adaptation| {
        myopilot::study::within::adapt_within(
            &user,
            None,
            a,
            &t.net,
            &t.varmap,
            &h,
            TimePoint::First,
            false,
            &Base::Own,
        )
    };
    let err = within(Adaptation::Recalibrate(1)).expect_err("no session to recalibrate");
    assert!(
        err.to_string().contains("no recording session has"),
        "{err}"
    );
}

#[test]
fn a_recalibration_fires_the_decider_refitted_with_its_takes_first() {
    use myopilot::hgr::decider::{OnsetDecider, OnsetModel, OnsetSettings};
    common::portable_kernels();
    let user = excerpt();
    let h = tiny();
    let t = trained(&user, &h);
    // A new session that starts with copies of the training takes, then the testing ones, so
    // the recalibration takes the first take of each gesture and scores the rest (the
    // training split stays: the rotation's reference and the measuring rule's rest).
    let mut session = user.clone();
    let copies = user.split(Split::Training).cloned().map(|mut s| {
        s.split = Split::Testing;
        s.id = format!("copy_{}", s.id);
        s
    });
    session.samples = user
        .split(Split::Training)
        .cloned()
        .chain(copies)
        .chain(user.split(Split::Testing).cloned())
        .collect();
    let o = adapt_own(&session, &t, &h, Adaptation::Recalibrate(1)).unwrap();
    let turn = o
        .rotation
        .filter(|e| e.is_clear())
        .map_or(myopilot::hgr::adapt::Rotation::IDENTITY, |e| e.rotation);
    // The profile's own takes (the training split) and the ones it recalibrated on (the first
    // of each gesture, turned as the frames are).
    let mut seen = std::collections::HashSet::new();
    let takes: Vec<EpnSample> = session
        .split(Split::Training)
        .cloned()
        .chain(
            session
                .split(Split::Testing)
                .filter(|s| s.gesture.is_some_and(|g| seen.insert(g)))
                .map(|s| turn.apply_sample(s)),
        )
        .collect();
    let model = OnsetModel::fit(&takes.iter().collect::<Vec<_>>(), OnsetSettings::default())
        .expect("the takes fit a decider");
    let by_id: std::collections::HashMap<&str, &EpnSample> = session
        .split(Split::Testing)
        .map(|s| (s.id.as_str(), s))
        .collect();
    let mut decided = 0;
    for scored in &o.answers {
        let sample = turn.apply_sample(by_id[scored.answer.id.as_str()]);
        let mut decider = OnsetDecider::new(model.clone());
        for (i, frame) in sample.emg.iter().enumerate() {
            if let Some(e) = decider.push(frame) {
                decided += 1;
                assert!(
                    scored
                        .answer
                        .events
                        .iter()
                        .any(|f| f.gesture == e.gesture && f.point == i + 1),
                    "{}: the decider's {:?} at {} is not among the events {:?}",
                    scored.answer.id,
                    e.gesture,
                    i + 1,
                    scored.answer.events
                );
            }
        }
    }
    assert!(decided > 0, "the decider fired on none of the scored takes");
    assert!(
        o.console_events.takes > 0,
        "the figures count the scored gesture takes"
    );
}
