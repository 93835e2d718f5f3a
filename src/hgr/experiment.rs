//! The paper's user-specific protocol over EPN files: train on each user's trainingSamples,
//! score their testingSamples.

use super::agent::{score, Answer};
use super::episode::Episode;
use super::eval::{TimePoint, UserScore};
use super::net::NetConfig;
use super::train::{train, EpochStats, Hyper, TrainError, Trained};
use crate::session::{EpnUser, Split};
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
    let net = NetConfig {
        in_channels: channels.count(),
        filters: hyper.filters,
        ..NetConfig::default()
    };
    let started = std::time::Instant::now();
    let trained = train(&training, net, hyper, progress).map_err(|e| match e {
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
    Ok(UserOutcome {
        user: user.name.clone(),
        train_s,
        score,
        answers,
        trained,
        per_window_s,
    })
}
