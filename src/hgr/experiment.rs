//! The paper's user-specific protocol over EPN files: train on each user's trainingSamples,
//! score their testingSamples.

use super::agent::{q_values, score, Answer};
use super::episode::Episode;
use super::eval::{TimePoint, UserScore};
use super::recognizer::{Recognizer, RecognizerConfig};
use super::train::{train_checked, EpochStats, Hyper, TrainError, Trained};
use crate::gesture::Gesture;
use crate::session::{EpnUser, Split};
use crate::signal::Observation;
use crate::signal::{ChannelSet, Featurizer, FeaturizerConfig};

/// The outcome for one user.
pub struct UserOutcome {
    /// `userInfo.name`.
    pub user: String,
    /// Wall time of training, seconds.
    pub train_s: f64,
    /// Scores on the testing samples.
    pub score: UserScore,
    /// Per-sample answers on the testing samples.
    pub answers: Vec<Answer>,
    /// The trained network.
    pub trained: Trained,
    /// Mean processing time per window (forward pass), seconds.
    pub per_window_s: f64,
    /// Delay from each gesture sample's onset (first groundTruth point) to the streaming
    /// recognizer's first event of the right gesture, at stride 40 and at stride 20, seconds;
    /// samples with no right event are counted in `missed`.
    pub delays: [EventDelays; 2],
}

/// Onset-to-event delays measured on replayed samples.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct EventDelays {
    /// Window stride used, frames.
    pub stride: usize,
    /// One delay per sample whose gesture was recognised, seconds.
    pub delays_s: Vec<f64>,
    /// Gesture samples with no event of the right gesture.
    pub missed: usize,
}

/// Median and 90th percentile of a set of values (nearest rank), `None` when empty.
pub fn median_p90(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    Some((rank(0.5), rank(0.9)))
}

/// Replays each labelled gesture sample through the featurizer (at `stride`), the agent
/// (greedy labels) and the streaming recognizer, and measures the delay from the sample's
/// groundTruth onset to the end of the window at which the right event fired.
pub fn event_delays(
    net: &super::net::QNetwork,
    user: &EpnUser,
    split: Split,
    channels: ChannelSet,
    stride: usize,
    recognizer: RecognizerConfig,
) -> Result<EventDelays, TrainError> {
    let mut featurizer = Featurizer::new(FeaturizerConfig {
        channels,
        stride,
        ..FeaturizerConfig::default()
    })
    .map_err(|e| TrainError::Setting(e.to_string()))?;
    let mut out = EventDelays {
        stride,
        ..EventDelays::default()
    };
    for sample in user.split(split) {
        let (Some(g), Some(gt)) = (sample.gesture, sample.ground_truth.as_ref()) else {
            continue;
        };
        if g == Gesture::NoGesture {
            continue;
        }
        let Some(onset) = gt.iter().position(|&v| v) else {
            continue;
        };
        let obs = featurizer.featurize_recording(&sample.frames(), crate::signal::Padding::None);
        let refs: Vec<&Observation> = obs.iter().collect();
        if refs.is_empty() {
            continue;
        }
        let q = q_values(net, &refs)?;
        let mut rec = Recognizer::new(recognizer);
        let mut found = None;
        for (o, row) in obs.iter().zip(&q) {
            let best = row
                .iter()
                .enumerate()
                .fold(0, |b, (i, v)| if *v > row[b] { i } else { b });
            let label = Gesture::from_index(best).unwrap_or(Gesture::NoGesture);
            if let Some(ev) = rec.push(label) {
                if ev.gesture == g {
                    found = Some(o.end_frame(featurizer.config().window));
                    break;
                }
            }
        }
        match found {
            Some(end) => out.delays_s.push((end as f64 - onset as f64) / 200.0),
            None => out.missed += 1,
        }
    }
    Ok(out)
}

/// The channel set a user's data supports: 12 channels when every sample has IMU, else 8.
pub fn channels_for(user: &EpnUser) -> ChannelSet {
    if user.samples.iter().all(|s| s.has_imu()) {
        ChannelSet::EmgImu
    } else {
        ChannelSet::Emg
    }
}

/// The episodes of one split (samples with hidden labels are left out).
pub fn episodes(user: &EpnUser, split: Split, featurizer: &mut Featurizer) -> Vec<Episode> {
    user.split(split)
        .filter_map(|s| Episode::from_sample(s, featurizer))
        .collect()
}

/// Trains on `user`'s training split and scores the testing split.
pub fn train_and_score(
    user: &EpnUser,
    hyper: &Hyper,
    time_point: TimePoint,
    progress: impl FnMut(&EpochStats),
) -> Result<UserOutcome, TrainError> {
    train_and_score_checked(user, hyper, time_point, true, progress)
}

/// [`train_and_score`] that, with `every_gesture` false, also trains on data missing some
/// gestures ([`super::train::train_checked`]).
pub fn train_and_score_checked(
    user: &EpnUser,
    hyper: &Hyper,
    time_point: TimePoint,
    every_gesture: bool,
    progress: impl FnMut(&EpochStats),
) -> Result<UserOutcome, TrainError> {
    let channels = channels_for(user);
    let mut featurizer = Featurizer::new(FeaturizerConfig {
        channels,
        ..FeaturizerConfig::default()
    })
    .map_err(|e| TrainError::Setting(e.to_string()))?;
    let training = episodes(user, Split::Training, &mut featurizer);
    let testing = episodes(user, Split::Testing, &mut featurizer);
    if testing.is_empty() {
        return Err(TrainError::Data(format!(
            "user {}: no labelled testingSamples to score",
            user.name
        )));
    }
    let net = hyper.net_config(channels.count());
    let started = std::time::Instant::now();
    let trained =
        train_checked(&training, net, hyper, every_gesture, progress).map_err(|e| match e {
            TrainError::Data(m) => TrainError::Data(format!("user {}: {m}", user.name)),
            other => other,
        })?;
    let train_s = started.elapsed().as_secs_f64();
    let (score, answers) = score(&trained.net, &testing, time_point)?;
    let windows: usize = answers.iter().map(|a| a.response.processing_s.len()).sum();
    let per_window_s = answers
        .iter()
        .flat_map(|a| a.response.processing_s.iter())
        .sum::<f64>()
        / windows.max(1) as f64;
    let delays = [
        event_delays(
            &trained.net,
            user,
            Split::Testing,
            channels,
            40,
            RecognizerConfig::default(),
        )?,
        event_delays(
            &trained.net,
            user,
            Split::Testing,
            channels,
            20,
            RecognizerConfig::default(),
        )?,
    ];
    Ok(UserOutcome {
        delays,
        user: user.name.clone(),
        train_s,
        score,
        answers,
        trained,
        per_window_s,
    })
}
