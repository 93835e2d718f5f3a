//! The movement's onset, found on the EMG envelope against the user's rest level: what event
//! delays are measured from (calibration's report, `eval`), one rule for everyone.
//!
//! - **Envelope**: the 50 ms trailing mean (10 points) of |EMG| averaged over the 8 pods.
//! - **Rest level**: mean + 6 SD of that envelope over the user's rest takes ([`RestLevel`]).
//! - **Movement onset** ([`movement_onset`]): the first point of a run of at least 100 ms
//!   (20 points) in which the envelope stays above the rest level, searched from 0.5 s before
//!   the labelled onset; the labelled onset where there is no such run.
//!
//! The decider that names the gesture at the onset is under study, in [`crate::study::onset`].

use crate::gesture::Gesture;
use crate::session::EpnSample;
use crate::signal::EMG_CHANNELS;
use serde::{Deserialize, Serialize};

/// Points of the envelope's trailing mean (50 ms at 200 Hz).
pub const ENVELOPE_POINTS: usize = 10;
/// Points the envelope must stay above the rest level to be a movement (100 ms).
pub const RUN_POINTS: usize = 20;
/// The rest level is the rest envelope's mean plus this many standard deviations.
pub const REST_SD: f64 = 6.0;
/// The movement onset is searched from this many points before the labelled onset (0.5 s).
pub const SEARCH_BEFORE_POINTS: usize = 100;
/// The 50 ms trailing mean of |EMG| over the pods, causal (a shorter mean over the first
/// points), one value per point.
pub fn envelope(emg: &[[f32; EMG_CHANNELS]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(emg.len());
    let mut e = Envelope::default();
    for f in emg {
        out.push(e.push(f));
    }
    out
}

/// The streaming form of [`envelope`].
#[derive(Debug, Clone, Default)]
pub struct Envelope {
    recent: std::collections::VecDeque<f64>,
    sum: f64,
}

impl Envelope {
    /// One point in, the envelope at it out.
    pub fn push(&mut self, frame: &[f32; EMG_CHANNELS]) -> f64 {
        let level = frame.iter().map(|x| f64::from(x.abs())).sum::<f64>() / EMG_CHANNELS as f64;
        self.recent.push_back(level);
        self.sum += level;
        if self.recent.len() > ENVELOPE_POINTS {
            self.sum -= self.recent.pop_front().unwrap_or(0.0);
        }
        self.sum / self.recent.len() as f64
    }
}

/// A user's rest level: the envelope's mean and standard deviation over their rest takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RestLevel {
    /// Mean of the rest envelope (raw/128 units).
    pub mean: f64,
    /// Its standard deviation.
    pub sd: f64,
}

impl RestLevel {
    /// From rest recordings (each a run of EMG points); None when they hold no point.
    pub fn from_rest(rest: &[&[[f32; EMG_CHANNELS]]]) -> Option<RestLevel> {
        let values: Vec<f64> = rest.iter().flat_map(|r| envelope(r)).collect();
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        Some(RestLevel {
            mean,
            sd: var.sqrt(),
        })
    }

    /// The user's rest level from their takes: the noGesture takes, else the first second of
    /// each gesture take (its relax lead-in).
    pub fn from_takes(takes: &[&EpnSample]) -> Option<RestLevel> {
        let rest: Vec<&[[f32; EMG_CHANNELS]]> = takes
            .iter()
            .filter(|s| s.gesture == Some(Gesture::NoGesture))
            .map(|s| s.emg.as_slice())
            .collect();
        if !rest.is_empty() {
            return RestLevel::from_rest(&rest);
        }
        let lead: Vec<&[[f32; EMG_CHANNELS]]> = takes
            .iter()
            .map(|s| &s.emg[..s.emg.len().min(200)])
            .collect();
        RestLevel::from_rest(&lead)
    }

    /// The level the envelope must stay above: mean + [`REST_SD`] SD.
    pub fn threshold(&self) -> f64 {
        self.mean + REST_SD * self.sd
    }
}

/// The movement's onset in a take (a 0-based point): the first point of a run of at least
/// [`RUN_POINTS`] in which the envelope stays above `rest`'s threshold, searched from
/// [`SEARCH_BEFORE_POINTS`] before `labelled_onset`; `labelled_onset` where there is none.
pub fn movement_onset(
    emg: &[[f32; EMG_CHANNELS]],
    labelled_onset: usize,
    rest: &RestLevel,
) -> usize {
    let env = envelope(emg);
    let level = rest.threshold();
    let mut run = 0;
    for (i, v) in env
        .iter()
        .enumerate()
        .skip(labelled_onset.saturating_sub(SEARCH_BEFORE_POINTS))
    {
        if *v > level {
            run += 1;
            if run >= RUN_POINTS {
                return i + 1 - RUN_POINTS;
            }
        } else {
            run = 0;
        }
    }
    labelled_onset
}

/// A take's labelled onset: its groundTruth's first point (None: no gesture in it).
pub fn labelled_onset(sample: &EpnSample) -> Option<usize> {
    sample.ground_truth.as_ref()?.iter().position(|&g| g)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `n` points of quiet EMG: a rest take (the onset decider's tests share it).
    pub(crate) fn rest(n: usize) -> Vec<[f32; EMG_CHANNELS]> {
        (0..n)
            .map(|i| [0.004 * ((i % 3) as f32 - 1.0); EMG_CHANNELS])
            .collect()
    }

    #[test]
    fn the_onset_is_the_first_point_of_a_100_ms_run_above_the_rest_level() {
        let mut emg = rest(400);
        // A 5-point blip (too short), then the movement from point 250 on.
        for f in &mut emg[150..155] {
            *f = [0.5; EMG_CHANNELS];
        }
        for (i, f) in emg.iter_mut().enumerate().skip(250) {
            *f = [if i % 2 == 0 { 0.3 } else { -0.3 }; EMG_CHANNELS];
        }
        let level = RestLevel::from_rest(&[&rest(400)]).expect("rest");
        // The envelope's 50 ms mean rises from the movement's first point.
        let onset = movement_onset(&emg, 300, &level);
        assert_eq!(onset, 250);
        // Searched from 0.5 s before the label only; none found: the label.
        assert_eq!(movement_onset(&rest(400), 300, &level), 300);
    }
}
