//! The streaming recognizer: window labels in, gesture events out, for the live console.
//!
//! Offline, EPN's post-processing labels a whole sample with the mode of its non-noGesture
//! windows. Live, the recognizer cannot wait for the sample to end, so it works on the current
//! *run*: the windows since the last noGesture window (a noGesture window inside a run is
//! tolerated once, as an isolated dropout). It emits one event per run, as soon as one gesture
//! holds `min_windows` of the run's windows with a vote share of at least `confidence_floor`;
//! the event's gesture is the mode of the run so far (ties to the lowest gesture index, as
//! offline), its confidence that gesture's share of the run. On a replayed sample with one
//! gesture the event's gesture is the offline class whenever the run's mode is settled by the
//! time it fires (tested on synthetic runs, measured on real data by `myopilot eval`).
//!
//! A long gesture that breaks into two runs (two noGesture windows in the middle of one
//! performance, seen on the real demo session) would fire twice: the *same* gesture fires again
//! only after `rearm_rest_windows` consecutive noGesture windows since its last event (3 = 0.6 s
//! of rest at stride 40). A different gesture fires at once.

use crate::gesture::{Gesture, GESTURE_COUNT};
use serde::{Deserialize, Serialize};

/// Settings of the recognizer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RecognizerConfig {
    /// Windows the leading gesture needs in the current run before an event fires.
    pub min_windows: usize,
    /// Smallest vote share (0..1) of the leading gesture for an event; below it nothing fires.
    pub confidence_floor: f32,
    /// After an event, the same gesture fires again only after this many consecutive
    /// noGesture windows.
    #[serde(default = "default_rearm")]
    pub rearm_rest_windows: usize,
}

fn default_rearm() -> usize {
    3
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        RecognizerConfig {
            min_windows: 3,
            confidence_floor: 0.6,
            rearm_rest_windows: default_rearm(),
        }
    }
}

/// A recognised gesture.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GestureEvent {
    /// What was recognised.
    pub gesture: Gesture,
    /// Vote share of that gesture in the run when it fired, 0..1.
    pub confidence: f32,
    /// Index (0-based) of the window at which it fired.
    pub window: u64,
    /// Index of the run's first window (where the gesture started, as seen by the agent).
    pub run_start: u64,
    /// Fired by the onset decider at the movement's onset ([`crate::hgr::decider`]), not by
    /// this recognizer from the network's windows.
    pub at_onset: bool,
    /// Replaces the onset decider's event for the same movement, which named another gesture
    /// ([`crate::hgr::decider::NetworkEvent::Corrects`]): the platform undoes that one first.
    pub corrects: bool,
}

/// The recognizer's state between windows.
#[derive(Debug, Clone)]
pub struct Recognizer {
    config: RecognizerConfig,
    votes: [usize; GESTURE_COUNT],
    run_start: Option<u64>,
    run_len: usize,
    fired: bool,
    rest_streak: usize,
    windows: u64,
    last_event: Option<Gesture>,
}

impl Recognizer {
    /// A recognizer with no run in progress.
    pub fn new(config: RecognizerConfig) -> Recognizer {
        Recognizer {
            config,
            votes: [0; GESTURE_COUNT],
            run_start: None,
            run_len: 0,
            fired: false,
            rest_streak: 0,
            windows: 0,
            last_event: None,
        }
    }

    /// Forgets the current run (after a gap in the stream, say).
    pub fn reset(&mut self) {
        *self = Recognizer::new(self.config);
    }

    /// Whether a gesture run is in progress (the agent sees a gesture now).
    pub fn in_gesture(&self) -> bool {
        self.run_start.is_some()
    }

    /// Feeds the agent's label for the next window; returns an event when one fires.
    pub fn push(&mut self, label: Gesture) -> Option<GestureEvent> {
        let w = self.windows;
        self.windows += 1;
        if label == Gesture::NoGesture {
            self.rest_streak += 1;
            if self.rest_streak >= self.config.rearm_rest_windows {
                self.last_event = None;
            }
            // One isolated noGesture window inside a run is a dropout; two end the run.
            if self.rest_streak >= 2 || self.run_start.is_none() {
                self.votes = [0; GESTURE_COUNT];
                self.run_start = None;
                self.run_len = 0;
                self.fired = false;
            }
            return None;
        }
        self.rest_streak = 0;
        if self.run_start.is_none() {
            self.run_start = Some(w);
        }
        self.votes[label.index()] += 1;
        self.run_len += 1;
        if self.fired {
            return None;
        }
        let mut best = Gesture::WaveIn;
        for g in Gesture::ALL.into_iter().skip(1) {
            if self.votes[g.index()] > self.votes[best.index()] {
                best = g;
            }
        }
        let count = self.votes[best.index()];
        let share = count as f32 / self.run_len as f32;
        if count >= self.config.min_windows && share >= self.config.confidence_floor {
            self.fired = true;
            if self.last_event == Some(best) {
                return None;
            }
            self.last_event = Some(best);
            return Some(GestureEvent {
                gesture: best,
                confidence: share,
                window: w,
                run_start: self.run_start.unwrap_or(w),
                at_onset: false,
                corrects: false,
            });
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hgr::eval::post_process;
    use Gesture::*;

    fn run(labels: &[Gesture]) -> Vec<GestureEvent> {
        let mut r = Recognizer::new(RecognizerConfig::default());
        labels.iter().filter_map(|&l| r.push(l)).collect()
    }

    #[test]
    fn one_event_per_gesture_agreeing_with_offline_post_processing() {
        let samples: Vec<Vec<Gesture>> = vec![
            vec![
                NoGesture, NoGesture, Fist, Fist, Fist, Fist, NoGesture, NoGesture,
            ],
            vec![
                NoGesture, Open, Open, NoGesture, Open, Open, Open, NoGesture,
            ],
            vec![NoGesture, Pinch, Fist, Pinch, Pinch, Pinch, NoGesture],
            vec![WaveIn, WaveIn, WaveIn, WaveIn, WaveIn],
        ];
        for s in &samples {
            let events = run(s);
            assert_eq!(events.len(), 1, "{s:?}: {events:?}");
            let (class, _) = post_process(s);
            assert_eq!(events[0].gesture, class, "{s:?}");
        }
    }

    #[test]
    fn a_broken_run_of_the_same_gesture_fires_once_until_a_clear_rest() {
        use Gesture::*;
        let labels = [
            Fist, Fist, Fist, NoGesture, NoGesture, Fist, Fist, Fist, NoGesture, NoGesture, Open,
            Open, Open,
        ];
        let events = run(&labels);
        let gestures: Vec<Gesture> = events.iter().map(|e| e.gesture).collect();
        assert_eq!(gestures, vec![Fist, Open]);
        // After a clear rest, the same gesture fires again.
        let mut long = vec![Fist; 3];
        long.extend(vec![NoGesture; 3]);
        long.extend(vec![Fist; 3]);
        assert_eq!(run(&long).len(), 2);
    }

    #[test]
    fn nothing_below_the_floor_and_runs_reset_on_rest() {
        assert!(run(&[NoGesture, NoGesture, NoGesture]).is_empty());
        assert!(
            run(&[Fist, Open, Pinch, WaveIn, WaveOut, Fist, Open]).is_empty(),
            "no gesture holds 60 %"
        );
        let two = run(&[Fist, Fist, Fist, NoGesture, NoGesture, Open, Open, Open]);
        assert_eq!(
            two.iter().map(|e| e.gesture).collect::<Vec<_>>(),
            vec![Fist, Open]
        );
        assert_eq!(two[1].run_start, 5);
        assert_eq!(two[0].window, 2);
        assert!((two[0].confidence - 1.0).abs() < 1e-6);
    }
}
