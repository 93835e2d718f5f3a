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
}
