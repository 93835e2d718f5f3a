//! From a labelled sample to an episode: its windows' observations and true labels.
//!
//! **Window label rule.** Window k covers points [40k, 40k + 300) of the sample (zero-padded past
//! the end). It is labelled with the sample's gesture when at least half of its 300 points lie
//! inside `groundTruth`, otherwise noGesture; every window of a noGesture sample is noGesture.
//! Half a window is 1.5 s of a gesture: long enough that the spectrogram is dominated by it,
//! and the rule is symmetric at onset and offset.

use crate::gesture::Gesture;
use crate::session::EpnSample;
use crate::signal::{Featurizer, Observation, Padding};

/// Fraction of a window's points that must be inside `groundTruth` for the gesture label.
pub const LABEL_OVERLAP: f64 = 0.5;

/// The true label of the window starting at `start` (0-based) of length `len`.
pub fn window_label(
    gesture: Gesture,
    ground_truth: Option<&[bool]>,
    start: usize,
    len: usize,
) -> Gesture {
    if gesture == Gesture::NoGesture {
        return Gesture::NoGesture;
    }
    let Some(gt) = ground_truth else {
        return gesture;
    };
    let inside = (start..start + len)
        .filter(|&i| gt.get(i).copied().unwrap_or(false))
        .count();
    if inside as f64 >= LABEL_OVERLAP * len as f64 {
        gesture
    } else {
        Gesture::NoGesture
    }
}

/// The training label of a window under the onset rule: [`window_label`]'s half-window rule, or
/// the gesture when the window's last point is inside `groundTruth` and at least
/// `onset_points` of its points are (0 = the half-window rule alone). Only the onset side moves:
/// a window that ends inside the gesture is where a live recognizer must already see it, while
/// a window whose end has left the gesture keeps the half rule.
pub fn onset_window_label(
    gesture: Gesture,
    ground_truth: Option<&[bool]>,
    start: usize,
    len: usize,
    onset_points: usize,
) -> Gesture {
    let half = window_label(gesture, ground_truth, start, len);
    if half != Gesture::NoGesture || onset_points == 0 || len == 0 {
        return half;
    }
    let Some(gt) = ground_truth else {
        return half;
    };
    let end_inside = gt.get(start + len - 1).copied().unwrap_or(false);
    let inside = (start..start + len)
        .filter(|&i| gt.get(i).copied().unwrap_or(false))
        .count();
    if end_inside && inside >= onset_points {
        gesture
    } else {
        Gesture::NoGesture
    }
}

/// One sample as the agent sees it: one observation and one true label per window.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The sample's key (e.g. `idx_12`).
    pub id: String,
    /// The sample's gesture.
    pub gesture: Gesture,
    /// `groundTruth` per point, when the sample has one.
    pub ground_truth: Option<Vec<bool>>,
    /// Points in the sample.
    pub points: usize,
    /// Observations, one per window, in order.
    pub observations: Vec<Observation>,
    /// True label per window, by [`window_label`].
    pub labels: Vec<Gesture>,
    /// Window length in points (300).
    pub window: usize,
    /// Stride between windows in points (40).
    pub stride: usize,
}

impl Episode {
    /// The labels training uses: [`Episode::labels`] when `onset_points` is 0, else each
    /// window relabelled by [`onset_window_label`].
    pub fn training_labels(&self, onset_points: usize) -> std::borrow::Cow<'_, [Gesture]> {
        if onset_points == 0 {
            return std::borrow::Cow::Borrowed(&self.labels);
        }
        std::borrow::Cow::Owned(
            self.observations
                .iter()
                .map(|o| {
                    onset_window_label(
                        self.gesture,
                        self.ground_truth.as_deref(),
                        o.start_frame as usize,
                        self.window,
                        onset_points,
                    )
                })
                .collect(),
        )
    }

    /// Featurizes a labelled sample (EPN's zero padding: ⌈N/stride⌉ windows). `None` when the
    /// sample's gesture is hidden.
    pub fn from_sample(sample: &EpnSample, featurizer: &mut Featurizer) -> Option<Episode> {
        let gesture = sample.gesture?;
        let observations = featurizer.featurize_recording(&sample.frames(), Padding::Zero);
        let len = featurizer.config().window;
        let labels = observations
            .iter()
            .map(|o| {
                window_label(
                    gesture,
                    sample.ground_truth.as_deref(),
                    o.start_frame as usize,
                    len,
                )
            })
            .collect();
        Some(Episode {
            id: sample.id.clone(),
            gesture,
            ground_truth: sample.ground_truth.clone(),
            points: sample.emg.len(),
            observations,
            labels,
            window: len,
            stride: featurizer.config().stride,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_a_window_inside_ground_truth_makes_the_label() {
        let mut gt = vec![false; 1000];
        gt[200..600].iter_mut().for_each(|v| *v = true);
        let g = Gesture::Fist;
        assert_eq!(window_label(g, Some(&gt), 0, 300), Gesture::NoGesture); // 100 of 300 inside
        assert_eq!(window_label(g, Some(&gt), 50, 300), Gesture::Fist); // 150 of 300: exactly half
        assert_eq!(window_label(g, Some(&gt), 40, 300), Gesture::NoGesture); // 140 of 300
        assert_eq!(window_label(g, Some(&gt), 400, 300), Gesture::Fist); // 200 of 300
        assert_eq!(window_label(g, Some(&gt), 450, 300), Gesture::Fist); // 150 of 300
        assert_eq!(window_label(g, Some(&gt), 460, 300), Gesture::NoGesture); // 140 of 300
        assert_eq!(
            window_label(Gesture::NoGesture, Some(&gt), 300, 300),
            Gesture::NoGesture
        );
        assert_eq!(window_label(g, None, 0, 300), Gesture::Fist);
        // Past the end counts as outside.
        let all = vec![true; 1000];
        assert_eq!(window_label(g, Some(&all), 860, 300), Gesture::NoGesture);
        assert_eq!(window_label(g, Some(&all), 850, 300), Gesture::Fist);
    }

    #[test]
    fn the_onset_rule_labels_a_window_ending_inside_the_gesture_once_enough_is_inside() {
        let mut gt = vec![false; 1000];
        gt[200..600].iter_mut().for_each(|v| *v = true);
        let g = Gesture::Fist;
        // Window [0, 300): its last 100 points inside, the end inside.
        assert_eq!(onset_window_label(g, Some(&gt), 0, 300, 100), g);
        assert_eq!(
            onset_window_label(g, Some(&gt), 0, 300, 101),
            Gesture::NoGesture
        );
        assert_eq!(
            onset_window_label(g, Some(&gt), 0, 300, 0),
            Gesture::NoGesture
        );
        // Window [460, 760): 140 inside at its start, its end outside: the half rule says no.
        assert_eq!(
            onset_window_label(g, Some(&gt), 460, 300, 60),
            Gesture::NoGesture
        );
        // The half rule still labels, whatever onset_points says.
        assert_eq!(onset_window_label(g, Some(&gt), 50, 300, 200), g);
        assert_eq!(
            onset_window_label(Gesture::NoGesture, Some(&gt), 0, 300, 60),
            Gesture::NoGesture
        );
    }
}
