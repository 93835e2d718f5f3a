//! The onset decider: a short-window classifier (Hudgins' time-domain features and the pods'
//! covariance, a shrinkage LDA) that names the gesture a fixed time after the movement's onset
//! ([`crate::hgr::onset::movement_onset`]'s envelope, against the user's [`RestLevel`]), trained
//! in milliseconds from the calibration takes. [`OnsetFirst`] puts it before the network's
//! recognizer: the decider's event at the onset, the network's a second later only where it
//! corrects. The console, `eval` and the study's figures (`crate::study::onset`) run this code.

use super::onset::{labelled_onset, movement_onset, Envelope, RestLevel, RUN_POINTS};
use crate::gesture::Gesture;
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

/// Which features the decider's classifier reads of a window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureSet {
    /// [`td_features`] of the window.
    Td,
    /// And the pods' covariance in its tangent space ([`covariance_features`]): chosen on the
    /// first eight participants (`docs/experiments.md`, 2026-12-25).
    #[default]
    TdCov,
    /// And [`td_features`] of the window's first and second halves (how it moves).
    TdHalves,
    /// Both.
    TdCovHalves,
}

impl FeatureSet {
    /// The length of the vector [`FeatureSet::of`] gives.
    pub fn dims(self) -> usize {
        match self {
            FeatureSet::Td => FEATURES,
            FeatureSet::TdCov => FEATURES + PAIRS,
            FeatureSet::TdHalves => 3 * FEATURES,
            FeatureSet::TdCovHalves => 3 * FEATURES + PAIRS,
        }
    }

    /// Every set, for sweeps.
    pub const ALL: [FeatureSet; 4] = [
        FeatureSet::Td,
        FeatureSet::TdCov,
        FeatureSet::TdHalves,
        FeatureSet::TdCovHalves,
    ];

    /// The features of `window` (points × pods).
    pub fn of(self, window: &[[f32; EMG_CHANNELS]]) -> Vec<f64> {
        let mut out: Vec<f64> = td_features(window).to_vec();
        if matches!(self, FeatureSet::TdCov | FeatureSet::TdCovHalves) {
            out.extend(covariance_features(window));
        }
        if matches!(self, FeatureSet::TdHalves | FeatureSet::TdCovHalves) {
            let h = window.len() / 2;
            out.extend(td_features(&window[..h]));
            out.extend(td_features(&window[h..]));
        }
        out
    }
}

/// Pairs of pods in the covariance's upper triangle.
const PAIRS: usize = EMG_CHANNELS * (EMG_CHANNELS + 1) / 2;

/// The pods' covariance (8 × 8) over `window`, divided by its trace (the strength is in
/// [`td_features`]' log MAV) and taken to the tangent space at the identity (the matrix
/// logarithm's upper triangle, off-diagonal terms × √2): which pods move together, as a
/// vector a linear classifier can read.
pub fn covariance_features(window: &[[f32; EMG_CHANNELS]]) -> [f64; PAIRS] {
    use nalgebra::SMatrix;
    let mut c = SMatrix::<f64, EMG_CHANNELS, EMG_CHANNELS>::zeros();
    for f in window {
        for i in 0..EMG_CHANNELS {
            for j in i..EMG_CHANNELS {
                c[(i, j)] += f64::from(f[i]) * f64::from(f[j]);
            }
        }
    }
    for i in 0..EMG_CHANNELS {
        for j in 0..i {
            c[(i, j)] = c[(j, i)];
        }
    }
    let trace = c.trace().max(1e-12);
    c /= trace;
    // Regularised: a pod that never moved in the window would give log 0.
    c += SMatrix::<f64, EMG_CHANNELS, EMG_CHANNELS>::identity() * 1e-4;
    let eig = c.symmetric_eigen();
    let logs = eig.eigenvalues.map(|v| v.max(1e-12).ln());
    let l = eig.eigenvectors
        * SMatrix::<f64, EMG_CHANNELS, EMG_CHANNELS>::from_diagonal(&logs)
        * eig.eigenvectors.transpose();
    let mut out = [0.0; PAIRS];
    let mut k = 0;
    for i in 0..EMG_CHANNELS {
        for j in i..EMG_CHANNELS {
            out[k] = if i == j {
                l[(i, j)]
            } else {
                l[(i, j)] * std::f64::consts::SQRT_2
            };
            k += 1;
        }
    }
    out
}

/// A linear discriminant over a feature vector: the classes' means, one pooled within-class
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
    pub fn fit(rows: &[Vec<f64>], labels: &[Gesture], shrinkage: f64) -> Result<Lda, String> {
        use nalgebra::{DMatrix, DVector};
        if rows.is_empty() || rows.len() != labels.len() {
            return Err("no training windows".into());
        }
        let dims = rows[0].len();
        if rows.iter().any(|r| r.len() != dims) {
            return Err("training windows of different lengths".into());
        }
        // Standardise each feature (its scale differs by orders of magnitude).
        let n = rows.len() as f64;
        let scale: Vec<(f64, f64)> = (0..dims)
            .map(|j| {
                let m = rows.iter().map(|r| r[j]).sum::<f64>() / n;
                let v = rows.iter().map(|r| (r[j] - m).powi(2)).sum::<f64>() / n;
                (m, v.sqrt().max(1e-9))
            })
            .collect();
        let z = |r: &[f64]| {
            DVector::from_iterator(dims, (0..dims).map(|j| (r[j] - scale[j].0) / scale[j].1))
        };
        let mut classes: Vec<Gesture> = labels.to_vec();
        classes.sort_by_key(|g| g.index());
        classes.dedup();
        let mut means = Vec::new();
        let mut cov = DMatrix::<f64>::zeros(dims, dims);
        for &g in &classes {
            let members: Vec<DVector<f64>> = rows
                .iter()
                .zip(labels)
                .filter(|(_, l)| **l == g)
                .map(|(r, _)| z(r))
                .collect();
            let mut mu = DVector::<f64>::zeros(dims);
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
        let mean_var = cov.trace() / dims as f64;
        let shrunk = cov * (1.0 - s) + DMatrix::<f64>::identity(dims, dims) * (s * mean_var);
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
    pub fn predict(&self, x: &[f64]) -> (Gesture, f32) {
        if x.len() != self.scale.len() {
            return (Gesture::NoGesture, 0.0);
        }
        let z: Vec<f64> = (0..x.len())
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
    /// [`RUN_POINTS`]. By default the measuring rule's own [`crate::hgr::onset::REST_SD`]:
    /// lower levels open on weak gestures too, but fire more at rest and name more of them
    /// wrong, where the network behind the decider answers a take that never opens
    /// (`docs/experiments.md`, 2026-12-25).
    pub open_sd: f64,
    /// From `delta_points` on the classifier is asked every [`RECHECK_POINTS`]; it decides
    /// when its share for the class it names reaches `min_share`, and at the latest
    /// `deadline_points` after the onset (equal to `delta_points`: one fixed decision).
    pub deadline_points: usize,
    /// The share (0..1) a class needs before the deadline.
    pub min_share: f64,
    /// At the deadline, a gesture named with a share (0..1) below this is not fired: the
    /// decider holds until rest and leaves the movement to the network behind it (0.99,
    /// chosen on the first eight participants: `docs/experiments.md`, 2026-12-25).
    #[serde(default)]
    pub abstain_below: f64,
    /// The features the classifier reads.
    #[serde(default)]
    pub features: FeatureSet,
    /// Training windows end from this many points before `delta_points` to as many after
    /// the deadline (0: at the decision points only), so the classifier sees the gesture's
    /// build-up around the decision.
    #[serde(default)]
    pub train_spread_points: usize,
}

/// Points between two looks of the classifier while a decision waits for its share.
pub const RECHECK_POINTS: u64 = 5;

impl Default for OnsetSettings {
    fn default() -> Self {
        OnsetSettings {
            delta_points: 60,
            window_points: 40,
            release_points: 40,
            shrinkage: 0.2,
            open_sd: 6.0,
            deadline_points: 60,
            min_share: 0.0,
            abstain_below: 0.99,
            features: FeatureSet::TdCov,
            train_spread_points: 0,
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
        let (rows, labels) = training_rows(takes, settings, &rest);
        let lda = Lda::fit(&rows, &labels, settings.shrinkage)?;
        Ok(OnsetModel {
            rest,
            settings,
            lda,
        })
    }
}

impl OnsetModel {
    /// Whether a model read from a profile can run: the classifier's shapes agree with its
    /// features, every number is finite, and the settings are in range. Err: what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.settings;
        let dims = s.features.dims();
        let lda = &self.lda;
        if lda.classes.is_empty()
            || lda.weights.len() != lda.classes.len()
            || lda.bias.len() != lda.classes.len()
        {
            return Err(format!(
                "{} classes, {} weight rows and {} biases: one of each per class",
                lda.classes.len(),
                lda.weights.len(),
                lda.bias.len()
            ));
        }
        if lda.scale.len() != dims || lda.weights.iter().any(|w| w.len() != dims) {
            return Err(format!(
                "the {:?} features are {dims} numbers; the classifier's rows are not",
                s.features
            ));
        }
        let finite = lda
            .weights
            .iter()
            .flatten()
            .chain(&lda.bias)
            .all(|v| v.is_finite())
            && lda
                .scale
                .iter()
                .all(|(m, sd)| m.is_finite() && sd.is_finite() && *sd > 0.0);
        let rest_ok = self.rest.mean.is_finite() && self.rest.sd.is_finite() && self.rest.sd >= 0.0;
        if !(finite && rest_ok) {
            return Err("a number that is not finite (or a zero scale)".into());
        }
        if !(2..=400).contains(&s.window_points)
            || s.delta_points > 400
            || s.deadline_points > 800
            || s.release_points > 800
            || !(0.0..=1.0).contains(&s.shrinkage)
            || !(0.0..=1.0).contains(&s.min_share)
            || !(0.0..=1.0).contains(&s.abstain_below)
            || !(s.open_sd.is_finite() && s.open_sd >= 0.0)
        {
            return Err(
                "a setting out of range (points: window 2..400, delta ≤ 400, deadline and release ≤ 800; shares and shrinkage 0..1)"
                    .into(),
            );
        }
        Ok(())
    }
}

/// The classifier's training windows of calibration `takes` (see [`OnsetModel::fit`]), as
/// feature rows with their labels; the movement onsets are judged against `rest`.
pub fn training_rows(
    takes: &[&EpnSample],
    settings: OnsetSettings,
    rest: &RestLevel,
) -> (Vec<Vec<f64>>, Vec<Gesture>) {
    {
        let w = settings.window_points.max(2);
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        let mut push = |emg: &[[f32; EMG_CHANNELS]], end: usize, g: Gesture| {
            if end >= w && end <= emg.len() {
                rows.push(settings.features.of(&emg[end - w..end]));
                labels.push(g);
            }
        };
        for s in takes {
            let Some(g) = s.gesture else { continue };
            match labelled_onset(s) {
                Some(labelled) if g != Gesture::NoGesture => {
                    let onset = movement_onset(&s.emg, labelled, rest);
                    // Windows at every point a decision can fall on, with the spread of the
                    // live onset detection around them.
                    let (first, last) = (
                        settings
                            .delta_points
                            .saturating_sub(settings.train_spread_points),
                        settings.deadline_points.max(settings.delta_points)
                            + settings.train_spread_points,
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
        (rows, labels)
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
        let (gesture, confidence) = self.model.lda.predict(&s.features.of(&window));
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
        let unsure = f64::from(confidence) < s.abstain_below;
        (gesture != Gesture::NoGesture && !unsure).then_some(OnsetEvent {
            gesture,
            confidence,
            point,
            onset_point: onset,
        })
    }
}

/// Points after an event during which the network's event for the same gesture only confirms
/// it (2.5 s: the network's window fires about a second after the onset, later on a long take).
pub const CONFIRM_POINTS: u64 = 500;

/// The two recognizers' events as one stream: every event of the decider passes (it fires
/// once a movement, at its onset); the network's passes only where it corrects, that is names
/// another gesture than the last event, or the same one more than [`CONFIRM_POINTS`] after it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OnsetFirst {
    /// The last event that passed: its gesture, point, and whether the decider fired it.
    last: Option<(Gesture, u64, bool)>,
}

/// What [`OnsetFirst`] makes of the network's event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NetworkEvent {
    /// It names the decider's gesture for the same movement: it confirms, nothing fires.
    Confirms,
    /// It fires, as a new event.
    New,
    /// It fires and replaces the decider's event for the same movement, which named another
    /// gesture: what that event did should be undone first.
    Corrects,
}

impl OnsetFirst {
    /// The decider fired `gesture` at `point`: it passes.
    pub fn decider(&mut self, gesture: Gesture, point: u64) {
        self.last = Some((gesture, point, true));
    }

    /// The network's recognizer fired `gesture` at `point`: whether it passes, and as what.
    pub fn network(&mut self, gesture: Gesture, point: u64) -> NetworkEvent {
        let recent = self
            .last
            .filter(|(_, at, _)| point.saturating_sub(*at) <= CONFIRM_POINTS);
        let verdict = match recent {
            Some((g, _, _)) if g == gesture => NetworkEvent::Confirms,
            Some((_, _, true)) => NetworkEvent::Corrects,
            _ => NetworkEvent::New,
        };
        if verdict != NetworkEvent::Confirms {
            self.last = Some((gesture, point, false));
        }
        verdict
    }

    /// Forgets the last event (a seek, a new source).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// One frame's events, the decider's and the network recognizer's (either may be None),
    /// at `point`: the one that fires. The decider's goes first; the network's at the same
    /// frame is then dropped (one event a frame), elsewhere it passes only as a correction.
    pub fn frame(
        &mut self,
        decider: Option<Gesture>,
        network: Option<Gesture>,
        point: u64,
    ) -> Option<(Gesture, NetworkEvent)> {
        if let Some(g) = decider {
            self.decider(g, point);
            return Some((g, NetworkEvent::New));
        }
        let g = network?;
        match self.network(g, point) {
            NetworkEvent::Confirms => None,
            v => Some((g, v)),
        }
    }
}

/// Replaces each answer's events (the window recognizer's) with the console's when the
/// profile has `model`: [`onset_first_events`] on the sample of the same key in `samples`.
pub fn onset_first_answers<'a, 'b>(
    model: &OnsetModel,
    samples: impl IntoIterator<Item = &'a EpnSample>,
    answers: impl IntoIterator<Item = &'b mut crate::hgr::Answer>,
) {
    let by_id: std::collections::HashMap<&str, &EpnSample> =
        samples.into_iter().map(|s| (s.id.as_str(), s)).collect();
    for a in answers {
        let Some(s) = by_id.get(a.id.as_str()) else {
            continue;
        };
        let network: Vec<(Gesture, usize)> =
            a.events.iter().map(|e| (e.gesture, e.point)).collect();
        a.events = onset_first_events(model, &s.emg, &network)
            .into_iter()
            .map(|(gesture, point)| crate::hgr::SampleEvent { gesture, point })
            .collect();
    }
}

/// The events the console fires on one recording (`emg`, from rest) when its profile has the
/// onset model `model`: the decider on every point, and the window recognizer's events
/// `network` (gesture, 1-based point, as `eval --events` writes them) merged by
/// [`OnsetFirst::frame`], exactly as the live pipeline merges them. Points 1-based.
pub fn onset_first_events(
    model: &OnsetModel,
    emg: &[[f32; EMG_CHANNELS]],
    network: &[(Gesture, usize)],
) -> Vec<(Gesture, usize)> {
    let mut decider = OnsetDecider::new(model.clone());
    let mut first = OnsetFirst::default();
    let mut next = network.iter().peekable();
    let mut out = Vec::new();
    for (i, f) in emg.iter().enumerate() {
        let point = i + 1;
        let d = decider.push(f).map(|e| e.gesture);
        while next.peek().is_some_and(|(_, p)| *p < point) {
            next.next();
        }
        let n = next.peek().filter(|(_, p)| *p == point).map(|(g, _)| *g);
        if let Some((g, _)) = first.frame(d, n, i as u64) {
            out.push((g, point));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_read_from_a_profile_is_checked() {
        let model = |weights: Vec<Vec<f64>>| OnsetModel {
            rest: RestLevel {
                mean: 0.01,
                sd: 0.002,
            },
            settings: OnsetSettings::default(),
            lda: Lda {
                classes: vec![Gesture::NoGesture, Gesture::Fist],
                bias: vec![0.0, 0.0],
                scale: vec![(0.0, 1.0); FeatureSet::TdCov.dims()],
                weights,
            },
        };
        let dims = FeatureSet::TdCov.dims();
        assert_eq!(model(vec![vec![0.1; dims]; 2]).validate(), Ok(()));
        assert!(model(vec![vec![0.1; dims - 1]; 2]).validate().is_err());
        assert!(model(vec![vec![0.1; dims]; 1]).validate().is_err());
        assert!(model(vec![vec![f64::NAN; dims]; 2]).validate().is_err());
        let mut late = model(vec![vec![0.1; dims]; 2]);
        late.settings.window_points = 0;
        assert!(late.validate().is_err());
        assert_eq!(
            FeatureSet::TdCovHalves.of(&[[0.1; EMG_CHANNELS]; 40]).len(),
            FeatureSet::TdCovHalves.dims()
        );
        assert_eq!(
            FeatureSet::TdHalves.of(&[[0.1; EMG_CHANNELS]; 40]).len(),
            FeatureSet::TdHalves.dims()
        );
    }

    #[test]
    fn the_network_confirms_the_deciders_gesture_and_corrects_another() {
        use NetworkEvent::*;
        let mut f = OnsetFirst::default();
        f.decider(Gesture::Fist, 100);
        assert_eq!(
            f.network(Gesture::Fist, 300),
            Confirms,
            "the same gesture confirms"
        );
        assert_eq!(
            f.network(Gesture::Open, 320),
            Corrects,
            "another corrects the decider"
        );
        assert_eq!(f.network(Gesture::Open, 400), Confirms);
        assert_eq!(
            f.network(Gesture::Pinch, 450),
            New,
            "the network's own: not a correction"
        );
        // Long after, the same gesture is a new event.
        assert_eq!(f.network(Gesture::Pinch, 450 + CONFIRM_POINTS + 1), New);
        f.decider(Gesture::Fist, 2000);
        assert_eq!(
            f.network(Gesture::Open, 2000 + CONFIRM_POINTS + 1),
            New,
            "too late to correct"
        );
        f.reset();
        assert_eq!(
            f.network(Gesture::Open, 3000),
            New,
            "nothing to confirm after a reset"
        );
        // One event a frame: the decider's.
        assert_eq!(
            f.frame(Some(Gesture::Fist), Some(Gesture::Open), 4000),
            Some((Gesture::Fist, New))
        );
    }
}
