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
    /// The onset decider fitted on the same training takes (None: they hold no rest to take
    /// the rest level from, or too few windows); `answers`' events are the two recognizers'.
    pub onset: Option<super::decider::OnsetModel>,
    /// The figures of `answers`' events (the console's: the decider first where there is an
    /// onset model), from each testing sample's movement onset against the training takes'
    /// rest level.
    pub console_events: super::event_figures::EventFigures,
}

/// Onset-to-event delays measured on replayed samples.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct EventDelays {
    /// Window stride used, frames.
    pub stride: usize,
    /// One delay per sample whose gesture was recognised, seconds.
    pub delays_s: Vec<f64>,
    /// The same delays from the movement's onset ([`super::onset::movement_onset`] against
    /// the user's rest level in their training split), seconds: the system's own delay,
    /// without the person's reaction to the cue.
    #[serde(default)]
    pub from_movement_s: Vec<f64>,
    /// Gesture samples with no event of the right gesture.
    pub missed: usize,
    /// Gesture samples whose first event named another gesture (the right one may follow).
    #[serde(default)]
    pub wrong_first: usize,
    /// Gesture samples whose first event was the right gesture.
    #[serde(default)]
    pub first_right: usize,
    /// noGesture samples replayed.
    #[serde(default)]
    pub rest_samples: usize,
    /// Events fired during noGesture samples (each would move the platform unasked).
    #[serde(default)]
    pub rest_events: usize,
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

/// One test sample replayed through the featurizer and the agent: its greedy window labels.
#[derive(Debug, Clone)]
pub struct ReplayedSample {
    /// The sample's gesture.
    pub gesture: Gesture,
    /// First groundTruth point (frame index) of a gesture sample; `None` for noGesture.
    pub onset: Option<usize>,
    /// The movement's onset in it (frame index, the rule against the user's rest
    /// level); `None` for noGesture, or when the user's training split holds no rest.
    pub movement_onset: Option<usize>,
    /// The agent's greedy label per window, in order.
    pub labels: Vec<Gesture>,
    /// Frame index just past each window's last frame.
    pub ends: Vec<u64>,
}

/// Replays each labelled sample of `split` through the featurizer (at `stride`, no padding,
/// as live) and the agent's greedy labels. Gesture samples without a groundTruth onset are
/// left out.
pub fn replay_labels(
    net: &super::net::QNetwork,
    user: &EpnUser,
    split: Split,
    channels: ChannelSet,
    stride: usize,
) -> Result<Vec<ReplayedSample>, TrainError> {
    let mut featurizer = Featurizer::new(FeaturizerConfig {
        channels,
        stride,
        ..FeaturizerConfig::default()
    })
    .map_err(|e| TrainError::Setting(e.to_string()))?;
    let window = featurizer.config().window;
    // The user's rest level, from the takes they trained on (as the console would have it).
    let rest =
        super::onset::RestLevel::from_takes(&user.split(Split::Training).collect::<Vec<_>>());
    let mut out = Vec::new();
    for sample in user.split(split) {
        let Some(g) = sample.gesture else {
            continue;
        };
        let onset = match g {
            Gesture::NoGesture => None,
            _ => match sample
                .ground_truth
                .as_ref()
                .and_then(|gt| gt.iter().position(|&v| v))
            {
                Some(onset) => Some(onset),
                None => continue,
            },
        };
        let obs = featurizer.featurize_recording(&sample.frames(), crate::signal::Padding::None);
        let refs: Vec<&Observation> = obs.iter().collect();
        if refs.is_empty() {
            continue;
        }
        let q = q_values(net, &refs)?;
        let labels = q
            .iter()
            .map(|row| {
                let best = row
                    .iter()
                    .enumerate()
                    .fold(0, |b, (i, v)| if *v > row[b] { i } else { b });
                Gesture::from_index(best).unwrap_or(Gesture::NoGesture)
            })
            .collect();
        out.push(ReplayedSample {
            gesture: g,
            onset,
            movement_onset: onset
                .zip(rest.as_ref())
                .map(|(o, r)| super::onset::movement_onset(&sample.emg, o, r)),
            labels,
            ends: obs.iter().map(|o| o.end_frame(window)).collect(),
        });
    }
    Ok(out)
}

/// The streaming recognizer on replayed samples: the delay from each gesture sample's onset to
/// the end of the window at which the right event fired, the samples without one, those whose
/// first event was wrong, and the events fired during noGesture samples.
pub fn delays_of(
    replayed: &[ReplayedSample],
    stride: usize,
    recognizer: RecognizerConfig,
) -> EventDelays {
    let mut out = EventDelays {
        stride,
        ..EventDelays::default()
    };
    for s in replayed {
        let mut rec = Recognizer::new(recognizer);
        let mut found = None;
        let mut first = None;
        let mut events = 0;
        for (&label, &end) in s.labels.iter().zip(&s.ends) {
            if let Some(ev) = rec.push(label) {
                events += 1;
                first.get_or_insert(ev.gesture);
                if ev.gesture == s.gesture && s.onset.is_some() {
                    found = Some(end);
                    break;
                }
            }
        }
        let Some(onset) = s.onset else {
            out.rest_samples += 1;
            out.rest_events += events;
            continue;
        };
        match first {
            Some(f) if f != s.gesture => out.wrong_first += 1,
            Some(_) => out.first_right += 1,
            None => {}
        }
        match found {
            Some(end) => {
                out.delays_s.push((end as f64 - onset as f64) / 200.0);
                if let Some(m) = s.movement_onset {
                    out.from_movement_s.push((end as f64 - m as f64) / 200.0);
                }
            }
            None => out.missed += 1,
        }
    }
    out
}

/// Replays each labelled sample through the featurizer (at `stride`), the agent (greedy
/// labels) and the streaming recognizer ([`replay_labels`], then [`delays_of`]).
pub fn event_delays(
    net: &super::net::QNetwork,
    user: &EpnUser,
    split: Split,
    channels: ChannelSet,
    stride: usize,
    recognizer: RecognizerConfig,
) -> Result<EventDelays, TrainError> {
    Ok(delays_of(
        &replay_labels(net, user, split, channels, stride)?,
        stride,
        recognizer,
    ))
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
    let onset = super::decider::OnsetModel::fit(
        &user.split(Split::Training).collect::<Vec<_>>(),
        super::decider::OnsetSettings::default(),
    )
    .ok();
    let train_s = started.elapsed().as_secs_f64();
    let (score, mut answers) = score(&trained.net, &testing, time_point)?;
    if let Some(model) = &onset {
        super::decider::onset_first_answers(model, user.split(Split::Testing), &mut answers);
    }
    let console_events = console_event_figures(user, &answers);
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
        onset,
        console_events,
    })
}

/// The figures of the answers' events on `user`'s testing samples, from each one's movement
/// onset against the rest level of the training takes (none: no figures).
fn console_event_figures(user: &EpnUser, answers: &[Answer]) -> super::event_figures::EventFigures {
    match super::onset::RestLevel::from_takes(&user.split(Split::Training).collect::<Vec<_>>()) {
        Some(rest) => super::event_figures::EventFigures::of_answers(
            user.split(Split::Testing),
            answers,
            &rest,
        ),
        None => Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Gesture::*;

    fn sample(gesture: Gesture, onset: Option<usize>, labels: &[Gesture]) -> ReplayedSample {
        ReplayedSample {
            gesture,
            onset,
            // The movement starts 40 points (0.2 s) after the label.
            movement_onset: onset.map(|o| o + 40),
            labels: labels.to_vec(),
            ends: (0..labels.len() as u64).map(|k| 300 + 40 * k).collect(),
        }
    }

    #[test]
    fn delays_count_from_onset_to_the_right_events_window_end() {
        let replayed = [
            // Fires Fist at window 3 (end frame 420): 420 − 300 = 120 frames = 0.6 s.
            sample(Fist, Some(300), &[NoGesture, Fist, Fist, Fist, Fist]),
            // Open first (wrong), then Pinch after a clear rest: counted wrong first, delay kept.
            sample(
                Pinch,
                Some(340),
                &[Open, Open, Open, NoGesture, NoGesture, Pinch, Pinch, Pinch],
            ),
            // Never the right event.
            sample(WaveIn, Some(300), &[NoGesture; 6]),
            // A rest sample that fires once.
            sample(NoGesture, None, &[WaveOut, WaveOut, WaveOut, NoGesture]),
        ];
        let fast = RecognizerConfig {
            min_windows: 3,
            ..RecognizerConfig::default()
        };
        let d = delays_of(&replayed, 40, fast);
        assert_eq!(d.delays_s.len(), 2);
        assert!((d.delays_s[0] - 0.6).abs() < 1e-12, "{:?}", d.delays_s);
        // Pinch fires at window 7: end 580, onset 340 → 1.2 s.
        assert!((d.delays_s[1] - 1.2).abs() < 1e-12, "{:?}", d.delays_s);
        assert_eq!((d.missed, d.wrong_first, d.first_right), (1, 1, 1));
        assert_eq!((d.rest_samples, d.rest_events), (1, 1));
        // From the movement's onset, 0.2 s less each.
        assert_eq!(d.from_movement_s.len(), 2);
        assert!((d.from_movement_s[0] - 0.4).abs() < 1e-12);
        assert!((d.from_movement_s[1] - 1.0).abs() < 1e-12);
        // One window fires at once: Fist at window 1 (end 340) → 0.2 s.
        let one = delays_of(
            &replayed[..1],
            40,
            RecognizerConfig {
                min_windows: 1,
                ..RecognizerConfig::default()
            },
        );
        assert!((one.delays_s[0] - 0.2).abs() < 1e-12, "{:?}", one.delays_s);
    }
}
