//! The recognition pipeline: a loaded profile running on a stream of frames — Featurizer → Q-network →
//! Recognizer, one window at a time, with the window's Q-values, confidence, data time and the
//! time it took; and, where the profile has an onset model (`[onset]`), the onset decider on
//! every frame before it ([`crate::hgr::decider::OnsetFirst`]: its event at the movement's
//! onset, the network's afterwards only where it corrects). The console, the commands and the
//! tests share it (the same code as offline training and evaluation). It sits above
//! [`crate::profile`] and below the console.

use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::decider::{NetworkEvent, OnsetDecider, OnsetEvent, OnsetFirst};
use crate::hgr::{q_values, GestureEvent, Recognizer, RecognizerConfig};
use crate::profile::Profile;
use crate::signal::{Featurizer, Frame, SignalError};

/// The agent's output for one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowOutput {
    /// The greedy gesture.
    pub gesture: Gesture,
    /// The six Q-values, gesture-index order.
    pub q: [f32; GESTURE_COUNT],
    /// Softmax of the Q-values at the greedy gesture, 0..1: how clearly the network prefers it
    /// (a monotone measure for the watchdog, not a calibrated probability).
    pub confidence: f32,
    /// Wall time of featurizing and inferring this window, seconds.
    pub latency_s: f64,
    /// The window's data time: when its newest frame arrived, seconds on the console's clock
    /// (the `arrived_s` given to [`LivePipeline::push`]). The watchdog judges the window by
    /// it, so a window queued behind a stall is as old as its data, not as new as the tick
    /// that processed it.
    pub arrived_s: f64,
}

/// What one frame gave: the window that fell due on it, and the event fired on it (by the
/// onset decider, or by the window's recognizer where the decider had not already named it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameOutput {
    /// The window that ended at this frame.
    pub window: Option<WindowOutput>,
    /// The gesture event fired at this frame.
    pub event: Option<GestureEvent>,
}

/// A loaded profile running on a stream of frames.
pub struct LivePipeline {
    /// The profile (settings and network).
    pub profile: Profile,
    featurizer: Featurizer,
    recognizer: Recognizer,
    pending_s: f64,
    /// Windows processed.
    pub windows: u64,
    /// The armband's rotation today (from a sync take), applied to every frame before the
    /// Featurizer; until a sync take is made, the profile's `[rotation]` (identity if none).
    pub rotation: crate::hgr::adapt::Rotation,
    /// How the rotation was estimated, for the status line.
    pub rotation_estimate: Option<crate::hgr::adapt::RotationEstimate>,
    recent: std::collections::VecDeque<crate::signal::Observation>,
    /// The onset decider, where the profile has an onset model.
    decider: Option<OnsetDecider>,
    first: OnsetFirst,
    /// Frames pushed since the last reset (the decider's and the network's common clock).
    points: u64,
}

/// How many of the last windows' observations a pipeline keeps (the feedback learner's batch:
/// 25 windows = 5 s at the 0.2 s stride).
pub const RECENT_WINDOWS: usize = 25;

impl std::fmt::Debug for LivePipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LivePipeline")
            .field("profile", &self.profile.dir)
            .field("windows", &self.windows)
            .finish_non_exhaustive()
    }
}

/// Softmax share of the largest value (0 when `q` holds a NaN or no finite value).
pub fn softmax_confidence(q: &[f32]) -> f32 {
    crate::hgr::log_softmax(q, crate::hgr::best_index(q)).exp()
}

impl LivePipeline {
    /// A pipeline for `profile`, from rest.
    pub fn new(profile: Profile) -> Result<LivePipeline, SignalError> {
        let featurizer = Featurizer::new(profile.file.featurizer.featurizer())?;
        // A profile made from a general model carries its user's turn to the model's pods.
        let rotation = profile
            .file
            .rotation
            .unwrap_or(crate::hgr::adapt::Rotation::IDENTITY);
        let decider = profile.file.onset.clone().map(OnsetDecider::new);
        Ok(LivePipeline {
            profile,
            featurizer,
            recognizer: Recognizer::new(RecognizerConfig::default()),
            pending_s: 0.0,
            windows: 0,
            rotation,
            rotation_estimate: None,
            recent: std::collections::VecDeque::new(),
            decider,
            first: OnsetFirst::default(),
            points: 0,
        })
    }

    /// Whether events come from the onset decider first (the profile has `[onset]`), or from
    /// the window recognizer alone (profiles older than it).
    pub fn decides_at_onset(&self) -> bool {
        self.decider.is_some()
    }

    /// The profile's file from now on (a new model version, a recalibration, a revert): the
    /// onset decider follows its `[onset]` (rebuilt from rest when it changed, gone when the
    /// file has none), so the events never come from another version's decider.
    pub fn set_file(&mut self, file: crate::profile::ProfileFile) {
        if file.onset != self.profile.file.onset {
            self.decider = file.onset.clone().map(OnsetDecider::new);
            self.first.reset();
        }
        self.profile.file = file;
    }

    /// Start again from rest (after a seek or a gap in the stream).
    pub fn reset(&mut self) {
        self.featurizer.reset();
        self.reset_recognizer();
        self.recent.clear();
        self.points = 0;
    }

    /// Another model took over: the recognizer's runs (the old model's votes) start afresh; the
    /// featurizer's windows do not depend on the model and go on.
    pub fn reset_recognizer(&mut self) {
        self.recognizer.reset();
        self.first.reset();
        if let Some(d) = &mut self.decider {
            d.reset();
        }
    }

    /// The event that fires at frame `point`: without a decider the window recognizer's;
    /// with one, as [`OnsetFirst::frame`] merges them (the decider's first, the network's
    /// only as a correction, and not on a frame where the decider fired).
    fn event(
        &mut self,
        onset: Option<OnsetEvent>,
        network: Option<GestureEvent>,
        point: u64,
    ) -> Option<GestureEvent> {
        if self.decider.is_none() {
            return network;
        }
        let (gesture, verdict) =
            self.first
                .frame(onset.map(|e| e.gesture), network.map(|e| e.gesture), point)?;
        Some(match onset {
            Some(e) => GestureEvent {
                gesture,
                confidence: e.confidence,
                window: self.windows,
                run_start: self.windows,
                at_onset: true,
                corrects: false,
            },
            None => GestureEvent {
                corrects: verdict == NetworkEvent::Corrects,
                ..network?
            },
        })
    }

    /// The last windows' observations (up to [`RECENT_WINDOWS`]), oldest
    /// first: what operator feedback teaches from.
    pub fn recent_windows(&self) -> Vec<crate::signal::Observation> {
        self.recent.iter().cloned().collect()
    }

    /// Push one frame that arrived at `arrived_s` (seconds on the console's clock); returns the
    /// window's output when a window falls due, stamped with that arrival
    /// ([`WindowOutput::arrived_s`]: the window's newest frame is this one). A network error
    /// (never expected on a validated profile) gives a noGesture window with zero confidence,
    /// which the watchdog treats as unsafe.
    pub fn push(&mut self, frame: &Frame, arrived_s: f64) -> FrameOutput {
        let started = std::time::Instant::now();
        let turned;
        let frame = if self.rotation == crate::hgr::adapt::Rotation::IDENTITY {
            frame
        } else {
            turned = self.rotation.apply_frame(frame);
            &turned
        };
        let point = self.points;
        self.points += 1;
        let onset_event = self.decider.as_mut().and_then(|d| d.push(&frame.emg));
        let obs = self.featurizer.push(frame);
        self.pending_s += started.elapsed().as_secs_f64();
        let Some(obs) = obs else {
            return FrameOutput {
                window: None,
                event: self.event(onset_event, None, point),
            };
        };
        let q = q_values(&self.profile.net, &[&obs])
            .ok()
            .and_then(|rows| rows.into_iter().next())
            .filter(|r| r.len() == GESTURE_COUNT);
        let (gesture, q, confidence) = match q {
            Some(row) => {
                let mut best = 0;
                for (i, v) in row.iter().enumerate() {
                    if *v > row[best] {
                        best = i;
                    }
                }
                let mut arr = [0.0; GESTURE_COUNT];
                arr.copy_from_slice(&row);
                (
                    Gesture::from_index(best).unwrap_or(Gesture::NoGesture),
                    arr,
                    softmax_confidence(&row),
                )
            }
            None => (Gesture::NoGesture, [0.0; GESTURE_COUNT], 0.0),
        };
        let network = self.recognizer.push(gesture);
        let event = self.event(onset_event, network, point);
        if self.recent.len() >= RECENT_WINDOWS {
            self.recent.pop_front();
        }
        self.recent.push_back(obs);
        let latency_s = std::mem::take(&mut self.pending_s) + started.elapsed().as_secs_f64();
        self.windows += 1;
        FrameOutput {
            window: Some(WindowOutput {
                gesture,
                q,
                confidence,
                latency_s,
                arrived_s,
            }),
            event,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_confidence_by_hand() {
        assert!((softmax_confidence(&[0.0, 0.0]) - 0.5).abs() < 1e-6);
        let c = softmax_confidence(&[2.0, 0.0, 0.0]);
        assert!((c - 2f32.exp() / (2f32.exp() + 2.0)).abs() < 1e-6);
        assert_eq!(softmax_confidence(&[f32::NAN]), 0.0);
    }
}
