//! The onset decider under study: a short-window classifier (Hudgins' time-domain features,
//! a shrinkage LDA) that names the gesture a fixed time after the movement's onset
//! ([`crate::hgr::onset::movement_onset`], against the user's [`RestLevel`]), and the figures
//! `tools/onset_sweep.rs` reports of it. The live recognizer does not use it.

use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::onset::{labelled_onset, movement_onset, Envelope, RestLevel, RUN_POINTS};
use crate::session::EpnSample;
use crate::signal::EMG_CHANNELS;
use serde::{Deserialize, Serialize};

/// Features per pod (MAV, WL, ZC, SSC, log MAV, the pod's share of the MAV over the pods).
pub const FEATURES_PER_POD: usize = 6;
/// The feature vector's length.
pub const FEATURES: usize = FEATURES_PER_POD * EMG_CHANNELS;

/// A zero crossing or slope sign change counts only beyond this amplitude (raw/128 units):
/// the Myo's quantisation noise would count otherwise.
const TD_THRESHOLD: f32 = 1.5 / 128.0;

/// Hudgins' time-domain features of `window` (points × pods): per pod the mean absolute value,
/// the waveform length per point, and the zero crossings and slope sign changes per point
/// (beyond a small amplitude), pod-major.
pub fn td_features(window: &[[f32; EMG_CHANNELS]]) -> [f64; FEATURES] {
    let mut out = [0.0; FEATURES];
    let n = window.len().max(1) as f64;
    for c in 0..EMG_CHANNELS {
        let (mut mav, mut wl, mut zc, mut ssc) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (i, f) in window.iter().enumerate() {
            let x = f[c];
            mav += f64::from(x.abs());
            if i >= 1 {
                let p = window[i - 1][c];
                wl += f64::from((x - p).abs());
                if x * p < 0.0 && (x - p).abs() >= TD_THRESHOLD {
                    zc += 1.0;
                }
            }
            if i >= 1 && i + 1 < window.len() {
                let (p, q) = (window[i - 1][c], window[i + 1][c]);
                let slope_change = (x - p) * (x - q) > 0.0;
                if slope_change && ((x - p).abs() >= TD_THRESHOLD || (x - q).abs() >= TD_THRESHOLD)
                {
                    ssc += 1.0;
                }
            }
        }
        let k = c * FEATURES_PER_POD;
        out[k] = mav / n;
        out[k + 1] = wl / n;
        out[k + 2] = zc / n;
        out[k + 3] = ssc / n;
        out[k + 4] = (mav / n + 1e-4).ln();
    }
    // Which pods carry the movement, whatever its strength (a gesture's first 100 ms is weaker
    // than its hold, with the same pods).
    let total: f64 = (0..EMG_CHANNELS)
        .map(|c| out[c * FEATURES_PER_POD])
        .sum::<f64>()
        + 1e-9;
    for c in 0..EMG_CHANNELS {
        out[c * FEATURES_PER_POD + 5] = out[c * FEATURES_PER_POD] / total;
    }
    out
}

/// A linear discriminant over [`FEATURES`]: the classes' means, one pooled within-class
/// covariance shrunk towards its mean variance, equal priors. Stored as the discriminant
/// functions g_k(x) = w_k·x + b_k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lda {
    /// The classes, in the order of `weights` and `bias`.
    pub classes: Vec<Gesture>,
    /// w_k = Σ⁻¹ μ_k, one row per class.
    pub weights: Vec<Vec<f64>>,
    /// b_k = −½ μ_kᵀ Σ⁻¹ μ_k.
    pub bias: Vec<f64>,
    /// Feature means and standard deviations the rows were standardised with.
    pub scale: Vec<(f64, f64)>,
}

impl Lda {
    /// Fits on `rows` with their `labels`; `shrinkage` (0..1) pulls the covariance towards a
    /// multiple of the identity (few takes, many features). Err when a class has no row.
    pub fn fit(
        rows: &[[f64; FEATURES]],
        labels: &[Gesture],
        shrinkage: f64,
    ) -> Result<Lda, String> {
        use nalgebra::{DMatrix, DVector};
        if rows.is_empty() || rows.len() != labels.len() {
            return Err("no training windows".into());
        }
        // Standardise each feature (its scale differs by orders of magnitude).
        let n = rows.len() as f64;
        let scale: Vec<(f64, f64)> = (0..FEATURES)
            .map(|j| {
                let m = rows.iter().map(|r| r[j]).sum::<f64>() / n;
                let v = rows.iter().map(|r| (r[j] - m).powi(2)).sum::<f64>() / n;
                (m, v.sqrt().max(1e-9))
            })
            .collect();
        let z = |r: &[f64; FEATURES]| {
            DVector::from_iterator(
                FEATURES,
                (0..FEATURES).map(|j| (r[j] - scale[j].0) / scale[j].1),
            )
        };
        let mut classes: Vec<Gesture> = labels.to_vec();
        classes.sort_by_key(|g| g.index());
        classes.dedup();
        let mut means = Vec::new();
        let mut cov = DMatrix::<f64>::zeros(FEATURES, FEATURES);
        for &g in &classes {
            let members: Vec<DVector<f64>> = rows
                .iter()
                .zip(labels)
                .filter(|(_, l)| **l == g)
                .map(|(r, _)| z(r))
                .collect();
            let mut mu = DVector::<f64>::zeros(FEATURES);
            for m in &members {
                mu += m;
            }
            mu /= members.len() as f64;
            for m in &members {
                let d = m - &mu;
                cov += &d * d.transpose();
            }
            means.push(mu);
        }
        cov /= (rows.len().saturating_sub(classes.len())).max(1) as f64;
        let s = shrinkage.clamp(0.0, 1.0);
        let mean_var = cov.trace() / FEATURES as f64;
        let shrunk =
            cov * (1.0 - s) + DMatrix::<f64>::identity(FEATURES, FEATURES) * (s * mean_var);
        let inv = shrunk
            .cholesky()
            .ok_or("the features' covariance is singular")?
            .inverse();
        let mut weights = Vec::new();
        let mut bias = Vec::new();
        for mu in &means {
            let w = &inv * mu;
            bias.push(-0.5 * mu.dot(&w));
            weights.push(w.iter().copied().collect());
        }
        Ok(Lda {
            classes,
            weights,
            bias,
            scale,
        })
    }

    /// The class of `x` and its softmax share over the discriminants (0..1).
    pub fn predict(&self, x: &[f64; FEATURES]) -> (Gesture, f32) {
        let z: Vec<f64> = (0..FEATURES)
            .map(|j| {
                let (m, s) = self.scale.get(j).copied().unwrap_or((0.0, 1.0));
                (x[j] - m) / s
            })
            .collect();
        let g: Vec<f64> = self
            .weights
            .iter()
            .zip(&self.bias)
            .map(|(w, b)| w.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>() + b)
            .collect();
        let Some((best, top)) = g
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1))
        else {
            return (Gesture::NoGesture, 0.0);
        };
        let share = 1.0 / g.iter().map(|v| (v - top).exp()).sum::<f64>();
        (
            self.classes
                .get(best)
                .copied()
                .unwrap_or(Gesture::NoGesture),
            share as f32,
        )
    }
}

/// When the decision is made and on what, in points at 200 Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnsetSettings {
    /// Points after the movement's onset at which the gesture is named.
    pub delta_points: usize,
    /// Points of EMG (ending at the decision) the features are taken from.
    pub window_points: usize,
    /// Points the envelope must stay at rest before a new decision can open.
    pub release_points: usize,
    /// The LDA's covariance shrinkage (0..1).
    pub shrinkage: f64,
    /// The decider opens when the envelope stays above the rest mean plus this many SD for
    /// [`RUN_POINTS`] (lower than the measuring rule's [`crate::hgr::onset::REST_SD`]: a weak gesture still opens
    /// a decision, and the classifier's rest class answers a false opening).
    pub open_sd: f64,
    /// From `delta_points` on the classifier is asked every [`RECHECK_POINTS`]; it decides
    /// when its share for the class it names reaches `min_share`, and at the latest
    /// `deadline_points` after the onset (equal to `delta_points`: one fixed decision).
    pub deadline_points: usize,
    /// The share (0..1) a class needs before the deadline.
    pub min_share: f64,
}

/// Points between two looks of the classifier while a decision waits for its share.
pub const RECHECK_POINTS: u64 = 5;

impl Default for OnsetSettings {
    fn default() -> Self {
        OnsetSettings {
            delta_points: 30,
            window_points: 40,
            release_points: 40,
            shrinkage: 0.2,
            open_sd: 3.0,
            deadline_points: 60,
            min_share: 0.0,
        }
    }
}

/// A user's onset model: their rest level, the settings and the short-window classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OnsetModel {
    /// The rest level the envelope is judged against.
    pub rest: RestLevel,
    /// When and on what the gesture is named.
    pub settings: OnsetSettings,
    /// The classifier.
    pub lda: Lda,
}

/// Offsets (points) around the decision point at which training windows end, so the classifier
/// has seen the spread the live onset detection gives.
const JITTER: [isize; 5] = [-10, -5, 0, 5, 10];

impl OnsetModel {
    /// Trains on calibration takes (gesture takes with their groundTruth, and rest takes): each
    /// gesture take's movement onset by the rule, windows ending `delta_points` after it (±
    /// [`JITTER`]) labelled its gesture, rest windows from the rest takes and from before each
    /// gesture's onset.
    pub fn fit(takes: &[&EpnSample], settings: OnsetSettings) -> Result<OnsetModel, String> {
        let rest = RestLevel::from_takes(takes).ok_or("no rest to take the rest level from")?;
        let w = settings.window_points.max(2);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        let mut push = |emg: &[[f32; EMG_CHANNELS]], end: usize, g: Gesture| {
            if end >= w && end <= emg.len() {
                rows.push(td_features(&emg[end - w..end]));
                labels.push(g);
            }
        };
        for s in takes {
            let Some(g) = s.gesture else { continue };
            match labelled_onset(s) {
                Some(labelled) if g != Gesture::NoGesture => {
                    let onset = movement_onset(&s.emg, labelled, &rest);
                    // Windows at every point a decision can fall on, with the spread of the
                    // live onset detection around them.
                    let (first, last) = (
                        settings.delta_points,
                        settings.deadline_points.max(settings.delta_points),
                    );
                    let mut at = first;
                    while at <= last {
                        for j in JITTER {
                            push(&s.emg, (onset + at).saturating_add_signed(j), g);
                        }
                        at += 10;
                    }
                    // The relax before it.
                    let mut end = w;
                    while end + 20 <= onset {
                        push(&s.emg, end, Gesture::NoGesture);
                        end += 20;
                    }
                }
                _ => {
                    let mut end = w;
                    while end <= s.emg.len() {
                        push(&s.emg, end, Gesture::NoGesture);
                        end += 20;
                    }
                }
            }
        }
        let lda = Lda::fit(&rows, &labels, settings.shrinkage)?;
        Ok(OnsetModel {
            rest,
            settings,
            lda,
        })
    }
}

/// An event the decider fired.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetEvent {
    /// The gesture named.
    pub gesture: Gesture,
    /// The classifier's share for it (0..1).
    pub confidence: f32,
    /// The 0-based point (of the stream pushed) at which it fired.
    pub point: u64,
    /// The point the movement's onset was found at.
    pub onset_point: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Waiting for a run above the rest level (its length so far).
    Rest { run: usize },
    /// A movement opened at `onset`: the decision falls due `delta_points` after it.
    Opened { onset: u64 },
    /// Decided: waiting for the envelope to stay at rest (points at rest so far).
    Held { quiet: usize },
}

/// The streaming decider: one EMG point at a time, an event a fixed time after a movement's
/// onset (see the module's doc).
#[derive(Debug, Clone)]
pub struct OnsetDecider {
    model: OnsetModel,
    envelope: Envelope,
    recent: std::collections::VecDeque<[f32; EMG_CHANNELS]>,
    state: State,
    point: u64,
    decisions: u64,
}

impl OnsetDecider {
    /// A decider at rest.
    pub fn new(model: OnsetModel) -> OnsetDecider {
        OnsetDecider {
            model,
            envelope: Envelope::default(),
            recent: std::collections::VecDeque::new(),
            state: State::Rest { run: 0 },
            point: 0,
            decisions: 0,
        }
    }

    /// Decisions made so far (rest named included).
    pub fn decisions(&self) -> u64 {
        self.decisions
    }

    /// Its model.
    pub fn model(&self) -> &OnsetModel {
        &self.model
    }

    /// From rest again (a seek, a new source).
    pub fn reset(&mut self) {
        self.envelope = Envelope::default();
        self.recent.clear();
        self.state = State::Rest { run: 0 };
    }

    /// One EMG point (raw/128); an event when a decision falls due on it and names a gesture.
    pub fn push(&mut self, emg: &[f32; EMG_CHANNELS]) -> Option<OnsetEvent> {
        let s = self.model.settings;
        let keep = s.window_points.max(RUN_POINTS) + 1;
        self.recent.push_back(*emg);
        while self.recent.len() > keep {
            self.recent.pop_front();
        }
        let env = self.envelope.push(emg);
        let rest = self.model.rest;
        let above = env > rest.mean + s.open_sd * rest.sd;
        let point = self.point;
        self.point += 1;
        match self.state {
            State::Rest { run } => {
                let run = if above { run + 1 } else { 0 };
                self.state = if run >= RUN_POINTS {
                    State::Opened {
                        onset: point + 1 - RUN_POINTS as u64,
                    }
                } else {
                    State::Rest { run }
                };
                // A decision due at the run's end (delta shorter than the run) is made now.
                self.decide(point)
            }
            State::Opened { .. } => self.decide(point),
            State::Held { quiet } => {
                let quiet = if above { 0 } else { quiet + 1 };
                self.state = if quiet >= s.release_points {
                    State::Rest { run: 0 }
                } else {
                    State::Held { quiet }
                };
                None
            }
        }
    }

    fn decide(&mut self, point: u64) -> Option<OnsetEvent> {
        let State::Opened { onset } = self.state else {
            return None;
        };
        let s = self.model.settings;
        let due = onset + s.delta_points as u64;
        let deadline = onset + s.deadline_points.max(s.delta_points) as u64;
        if point < due || (point < deadline && !(point - due).is_multiple_of(RECHECK_POINTS)) {
            return None;
        }
        let w = s.window_points.min(self.recent.len());
        let window: Vec<[f32; EMG_CHANNELS]> = self
            .recent
            .iter()
            .skip(self.recent.len() - w)
            .copied()
            .collect();
        let (gesture, confidence) = self.model.lda.predict(&td_features(&window));
        if point < deadline && f64::from(confidence) < s.min_share {
            return None;
        }
        self.decisions += 1;
        // Rest named: no gesture after all, the next run may open again; a gesture holds the
        // decider until the envelope rests.
        self.state = if gesture == Gesture::NoGesture {
            State::Rest { run: 0 }
        } else {
            State::Held { quiet: 0 }
        };
        (gesture != Gesture::NoGesture).then_some(OnsetEvent {
            gesture,
            confidence,
            point,
            onset_point: onset,
        })
    }
}

/// What a take's replay through a decider gave, against its movement onset.
#[derive(Debug, Clone, PartialEq)]
pub struct TakeEvents {
    /// The take's gesture.
    pub gesture: Gesture,
    /// Its movement onset (None: a rest take).
    pub onset: Option<usize>,
    /// Its labelled onset (None: a rest take).
    pub labelled: Option<usize>,
    /// Points in it at rest (a rest take whole, else before the movement onset).
    pub rest_points: usize,
    /// Every event, in order.
    pub events: Vec<OnsetEvent>,
    /// Decisions made (rest named included).
    pub decisions: u64,
}

/// Replays `sample` from rest through a decider on `model`; `rest` is the level its movement
/// onset is measured against (the user's, from their calibration takes).
pub fn replay(model: &OnsetModel, sample: &EpnSample, rest: &RestLevel) -> TakeEvents {
    let mut d = OnsetDecider::new(model.clone());
    let events: Vec<OnsetEvent> = sample.emg.iter().filter_map(|f| d.push(f)).collect();
    let decisions = d.decisions();
    let gesture = sample.gesture.unwrap_or(Gesture::NoGesture);
    let labelled = labelled_onset(sample).filter(|_| gesture != Gesture::NoGesture);
    let onset = labelled.map(|l| movement_onset(&sample.emg, l, rest));
    TakeEvents {
        gesture,
        onset,
        labelled,
        rest_points: onset.unwrap_or(sample.emg.len()),
        events,
        decisions,
    }
}

/// The figures of many replayed takes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventFigures {
    /// Gesture takes.
    pub takes: usize,
    /// Of them, those whose first event at or after the movement onset is the right gesture.
    pub first_right: usize,
    /// Those with no right event at or after the onset.
    pub no_right: usize,
    /// Movement onset → first right event, seconds, one per take that has one.
    pub delays_s: Vec<f64>,
    /// The same from the labelled onset.
    pub delays_from_label_s: Vec<f64>,
    /// Events fired at rest (rest takes, and before each gesture's movement onset).
    pub rest_events: usize,
    /// Seconds at rest those came from.
    pub rest_s: f64,
}

impl EventFigures {
    /// Adds one take's replay.
    pub fn add(&mut self, t: &TakeEvents) {
        let rest_events = t
            .events
            .iter()
            .filter(|e| (e.point as usize) < t.rest_points)
            .count();
        self.rest_events += rest_events;
        self.rest_s += t.rest_points as f64 / 200.0;
        let (Some(onset), Some(labelled)) = (t.onset, t.labelled) else {
            return;
        };
        self.takes += 1;
        let after: Vec<&OnsetEvent> = t
            .events
            .iter()
            .filter(|e| e.point as usize >= onset)
            .collect();
        if after.first().is_some_and(|e| e.gesture == t.gesture) {
            self.first_right += 1;
        }
        match after.iter().find(|e| e.gesture == t.gesture) {
            Some(e) => {
                self.delays_s.push((e.point as f64 - onset as f64) / 200.0);
                self.delays_from_label_s
                    .push((e.point as f64 - labelled as f64) / 200.0);
            }
            None => self.no_right += 1,
        }
    }

    /// Pools another set.
    pub fn merge(&mut self, o: &EventFigures) {
        self.takes += o.takes;
        self.first_right += o.first_right;
        self.no_right += o.no_right;
        self.delays_s.extend(&o.delays_s);
        self.delays_from_label_s.extend(&o.delays_from_label_s);
        self.rest_events += o.rest_events;
        self.rest_s += o.rest_s;
    }

    /// Events per minute of rest.
    pub fn rest_per_minute(&self) -> f64 {
        if self.rest_s > 0.0 {
            self.rest_events as f64 / (self.rest_s / 60.0)
        } else {
            0.0
        }
    }

    /// One line: median and p90 delay, the first-right share, no-right takes, rest events.
    pub fn line(&self) -> String {
        let q = crate::hgr::median_p90(&self.delays_s);
        let ql = crate::hgr::median_p90(&self.delays_from_label_s);
        let pct = |a: usize| 100.0 * a as f64 / self.takes.max(1) as f64;
        format!(
            "{} takes: onset → first right event median {} / p90 {} (from the label {} / {}); first event right {:.1} %; no right event {} ({:.1} %); {:.2} events per minute of rest ({} in {:.1} min)",
            self.takes,
            q.map_or("—".into(), |q| format!("{:.3} s", q.0)),
            q.map_or("—".into(), |q| format!("{:.3} s", q.1)),
            ql.map_or("—".into(), |q| format!("{:.3} s", q.0)),
            ql.map_or("—".into(), |q| format!("{:.3} s", q.1)),
            pct(self.first_right),
            self.no_right,
            pct(self.no_right),
            self.rest_per_minute(),
            self.rest_events,
            self.rest_s / 60.0
        )
    }
}

/// Gesture classes the decider can name (the six, rest included).
pub const CLASSES: usize = GESTURE_COUNT;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hgr::onset::tests::rest;

    #[test]
    fn the_decider_fires_once_a_fixed_time_after_the_onset_and_rests_after() {
        let quiet = rest(300);
        let moving = |a: f32| -> Vec<[f32; EMG_CHANNELS]> {
            (0..200)
                .map(|i| {
                    let mut f = [0.01f32; EMG_CHANNELS];
                    f[0] = if i % 2 == 0 { a } else { -a };
                    f
                })
                .collect()
        };
        let sample = |g: Gesture, emg: Vec<[f32; EMG_CHANNELS]>, onset: Option<usize>| EpnSample {
            id: "t".into(),
            split: crate::session::Split::Training,
            gesture: Some(g),
            ground_truth: onset.map(|o| (0..emg.len()).map(|i| i >= o).collect()),
            emg,
            imu: Vec::new(),
            ground_truth_index: None,
            start_point: None,
        };
        let take = |a: f32| {
            let mut e = quiet.clone();
            e.extend(moving(a));
            e
        };
        let takes = [
            sample(Gesture::NoGesture, rest(500), None),
            sample(Gesture::Fist, take(0.4), Some(300)),
            sample(Gesture::Fist, take(0.45), Some(300)),
            sample(Gesture::Open, take(0.15), Some(300)),
            sample(Gesture::Open, take(0.17), Some(300)),
        ];
        let refs: Vec<&EpnSample> = takes.iter().collect();
        let model = OnsetModel::fit(&refs, OnsetSettings::default()).expect("fits");
        let level = model.rest;
        let t = replay(
            &model,
            &sample(Gesture::Fist, take(0.42), Some(300)),
            &level,
        );
        assert_eq!(t.events.len(), 1, "{t:?}");
        let e = t.events[0];
        assert_eq!(e.gesture, Gesture::Fist);
        assert_eq!(e.onset_point, 300);
        assert_eq!(e.point, 300 + OnsetSettings::default().delta_points as u64);
        let mut figures = EventFigures::default();
        figures.add(&t);
        assert_eq!(
            (figures.takes, figures.first_right, figures.no_right),
            (1, 1, 0)
        );
        assert!((figures.delays_s[0] - 0.15).abs() < 1e-12);
        let r = replay(
            &model,
            &sample(Gesture::NoGesture, rest(1000), None),
            &level,
        );
        assert!(r.events.is_empty(), "rest fires nothing: {r:?}");
    }
}
