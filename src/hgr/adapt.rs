//! Adapting a user's model to the day: the armband's rotation from one sync gesture, and
//! recalibration from a few new takes.
//!
//! **Rotation.** The armband's eight pods sit around the forearm; put back on, it is turned by
//! some whole number of pods (and may be worn the other way round). A sync gesture (waveOut, as
//! EPN uses) activates the same muscles every day, so its per-pod activity pattern, compared with
//! the one stored at calibration, gives the turn: the circular shift (and reversal) of the new
//! pattern that best matches the reference (cosine similarity). Frames are then re-ordered before
//! the Featurizer, so the model sees the pods where it learned them. The pattern of a take is the
//! mean absolute EMG of each pod over its active part (groundTruth when known, else the most
//! active second), scaled to unit length. For a sync take (no retraining follows) the user's
//! network then checks the pattern's best against its two neighbours ([`check_with_model`]):
//! eight mean amplitudes find the turn to within a pod, the network knows each pod's spectrum.
//!
//! **Recalibration.** K new takes of each gesture train the existing network further, as they
//! were recorded (the network learns the new placement itself; rotating them first was measured
//! to help no user and to hurt one, see the README), with old training episodes replayed beside
//! them (one old per three new, drawn afresh each pass), with the profile's own method
//! (supervised or DQN), up to three passes at a lower learning rate within a budget of 24
//! episodes: seconds, not a new calibration.

use super::agent::{log_softmax, q_values};
use super::episode::{window_label, Episode};
use super::net::QNetwork;
use super::train::{continue_training, EpochStats, Hyper, TrainError};
use crate::gesture::Gesture;
use crate::rng::Rng;
use crate::session::EpnSample;
use crate::signal::{Featurizer, Frame, Observation, Padding, EMG_CHANNELS};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

/// A re-ordering of the eight pods: corrected channel `c` takes raw pod `(shift + c) mod 8`, or
/// `(shift − c) mod 8` when the armband is reversed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Rotation {
    /// Pods turned, 0..8.
    pub shift: u8,
    /// Worn the other way round (pod order reversed).
    pub reversed: bool,
}

impl Rotation {
    /// No change.
    pub const IDENTITY: Rotation = Rotation {
        shift: 0,
        reversed: false,
    };

    /// The raw pod that corrected channel `c` takes.
    pub fn source(self, c: usize) -> usize {
        let n = EMG_CHANNELS as i64;
        let s = i64::from(self.shift);
        let c = c as i64;
        (if self.reversed { s - c } else { s + c }).rem_euclid(n) as usize
    }

    /// Eight pod values re-ordered.
    pub fn apply(self, emg: &[f32; EMG_CHANNELS]) -> [f32; EMG_CHANNELS] {
        std::array::from_fn(|c| emg[self.source(c)])
    }

    /// A frame with its pods re-ordered (the IMU is unchanged).
    pub fn apply_frame(self, frame: &Frame) -> Frame {
        Frame {
            emg: self.apply(&frame.emg),
            ..*frame
        }
    }

    /// A sample with its pods re-ordered.
    pub fn apply_sample(self, sample: &EpnSample) -> EpnSample {
        EpnSample {
            emg: sample.emg.iter().map(|e| self.apply(e)).collect(),
            ..sample.clone()
        }
    }

    /// An observation with its EMG channels re-ordered (the same as re-ordering the frames
    /// before the Featurizer, which treats each channel on its own).
    pub fn apply_observation(self, o: &Observation) -> Observation {
        let plane = o.bins * o.frames;
        let mut data = o.data.clone();
        for c in 0..EMG_CHANNELS.min(o.channels) {
            let s = self.source(c);
            data[c * plane..(c + 1) * plane].copy_from_slice(&o.data[s * plane..(s + 1) * plane]);
        }
        Observation { data, ..o.clone() }
    }

    /// Shown to the operator, e.g. "+3 pods" or "−1 pod, reversed".
    pub fn describe(self) -> String {
        let s = i32::from(self.shift);
        let signed = if s > 4 { s - 8 } else { s };
        let pods = if signed.abs() == 1 { "pod" } else { "pods" };
        let rev = if self.reversed { ", reversed" } else { "" };
        format!("{signed:+} {pods}{rev}")
    }
}

/// Why a sync take cannot give a rotation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SyncError {
    /// The take is too quiet to show a pattern.
    #[error("sync take {take}: no activity (peak {peak:.3} is under {floor:.3} of full scale) — perform the sync gesture ({gesture}) firmly for a second")]
    NoActivity {
        /// The take.
        take: String,
        /// Its most active second's mean absolute EMG.
        peak: f32,
        /// The floor.
        floor: f32,
        /// The sync gesture.
        gesture: &'static str,
    },
    /// Nothing to compare with.
    #[error("the profile has no reference pattern of the sync gesture: recalibrate it, or calibrate again, with at least one {0} take")]
    NoReference(&'static str),
    /// No take given.
    #[error("no sync take of {0} to estimate the rotation from")]
    NoTake(&'static str),
    /// The network could not be run on the take.
    #[error("checking the rotation with the model failed: {0}")]
    Model(String),
}

/// Mean absolute EMG of a most-active second below which a take is called empty (full scale 1;
/// a relaxed forearm reads about 0.01, a firm waveOut 0.1 and more).
pub const SYNC_ACTIVITY_FLOOR: f32 = 0.03;

/// The stored activity pattern of the sync gesture (`[sync]` in profile.toml).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SyncReference {
    /// The sync gesture (waveOut by default).
    pub gesture: Gesture,
    /// Unit-length mean activity per pod, in the orientation the model was trained in.
    pub pattern: [f32; EMG_CHANNELS],
    /// Takes averaged into it.
    pub takes: usize,
}

/// What the rotation estimate found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RotationEstimate {
    /// The best re-ordering.
    pub rotation: Rotation,
    /// Correlation (Pearson) of the corrected pattern with the reference (1 = the same shape).
    pub similarity: f32,
    /// How far ahead of the runner-up it is (0: a tie, nothing learned).
    pub margin: f32,
    /// The pattern's own best re-ordering (`rotation` differs when the network's check,
    /// [`check_with_model`], preferred a neighbour).
    pub pattern_rotation: Rotation,
    /// The network's mean log-probability of the sync gesture over the take's gesture
    /// windows under `rotation` (natural log, ≤ 0; 0 = certain); `None` when not checked.
    pub model_log_prob: Option<f32>,
    /// The pattern's correlation with the reference under each shift 0..8 in the direction of
    /// wear of `pattern_rotation` (`similarity` is the best of them): what
    /// [`check_with_model`] asks of a neighbour before the network may choose it. (Eight, one
    /// per pod, written as a literal: rustc 1.95 panics compiling a closure in another crate
    /// that captures an array sized by a path constant.)
    pub shift_similarity: [f32; 8],
}

// `RotationEstimate::shift_similarity` has one entry per EMG pod.
const _: () = assert!(EMG_CHANNELS == 8);

/// A sync take's rotation is applied only at this confidence or more (a clear winner); below
/// it the operator is asked to repeat the take, and the rotation stays as it was.
pub const MIN_SYNC_CONFIDENCE: f32 = 0.25;
/// ... and only when the corrected take correlates this well with the reference pattern (a
/// take that is not the sync gesture matches no rotation well).
pub const MIN_SYNC_CORRELATION: f32 = 0.7;

impl RotationEstimate {
    /// Whether the estimate is clear enough to apply: confidence ≥ [`MIN_SYNC_CONFIDENCE`] and
    /// correlation ≥ [`MIN_SYNC_CORRELATION`].
    pub fn is_clear(&self) -> bool {
        self.confidence() >= MIN_SYNC_CONFIDENCE && self.similarity >= MIN_SYNC_CORRELATION
    }

    /// Shown to the operator: "+2 pods", or "+2 pods (pattern +3 pods)" when the network's check
    /// moved the pattern's estimate.
    pub fn describe(&self) -> String {
        if self.rotation == self.pattern_rotation {
            self.rotation.describe()
        } else {
            format!(
                "{} (pattern {})",
                self.rotation.describe(),
                self.pattern_rotation.describe()
            )
        }
    }

    /// Confidence in [0, 1] for the operator: the margin over the runner-up, scaled so a margin
    /// of 0.2 or more (a clear winner among the 8 or 16 candidates) reads as 1.
    pub fn confidence(&self) -> f32 {
        (self.margin / 0.2).clamp(0.0, 1.0)
    }
}

/// The points of a take where the gesture is: its groundTruth when that marks any, else its
/// most active second (the sliding second with the highest mean |EMG| over the pods). Errors
/// on a take with no activity.
pub fn active_points(
    id: &str,
    emg: &[[f32; EMG_CHANNELS]],
    ground_truth: Option<&[bool]>,
    gesture: Gesture,
) -> Result<Vec<bool>, SyncError> {
    let second = 200usize.min(emg.len().max(1));
    // The most active second (sliding sum of mean |x| over the pods).
    let level: Vec<f32> = emg
        .iter()
        .map(|e| e.iter().map(|v| v.abs()).sum::<f32>() / EMG_CHANNELS as f32)
        .collect();
    let mut best = (0usize, f32::MIN);
    let mut sum: f32 = level.iter().take(second).sum();
    for start in 0..=level.len().saturating_sub(second) {
        if start > 0 {
            sum += level[start + second - 1] - level[start - 1];
        }
        if sum > best.1 {
            best = (start, sum);
        }
    }
    let peak = best.1.max(0.0) / second as f32;
    if emg.is_empty() || peak < SYNC_ACTIVITY_FLOOR {
        return Err(SyncError::NoActivity {
            take: id.to_string(),
            peak,
            floor: SYNC_ACTIVITY_FLOOR,
            gesture: gesture.name(),
        });
    }
    Ok((0..emg.len())
        .map(|i| match ground_truth {
            Some(gt) if gt.iter().any(|&b| b) => gt.get(i).copied().unwrap_or(false),
            _ => i >= best.0 && i < best.0 + second,
        })
        .collect())
}

/// The unit-length activity pattern of a take: mean |EMG| per pod over its
/// [`active_points`]. Errors on a take with no activity.
pub fn take_pattern(
    id: &str,
    emg: &[[f32; EMG_CHANNELS]],
    ground_truth: Option<&[bool]>,
    gesture: Gesture,
) -> Result<[f32; EMG_CHANNELS], SyncError> {
    let inside = active_points(id, emg, ground_truth, gesture)?;
    let mut acc = [0f32; EMG_CHANNELS];
    let mut n = 0usize;
    for (e, _) in emg.iter().zip(&inside).filter(|(_, &a)| a) {
        for (a, v) in acc.iter_mut().zip(e) {
            *a += v.abs();
        }
        n += 1;
    }
    Ok(unit(acc.map(|a| a / n.max(1) as f32)))
}

fn unit(v: [f32; EMG_CHANNELS]) -> [f32; EMG_CHANNELS] {
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.map(|x| x / norm)
}

/// The reference pattern of `gesture` from calibration takes (each take's pattern, averaged).
/// Takes with no activity are skipped; none left is an error.
pub fn reference_from(
    samples: &[&EpnSample],
    gesture: Gesture,
) -> Result<SyncReference, SyncError> {
    let mut acc = [0f32; EMG_CHANNELS];
    let mut takes = 0;
    for s in samples.iter().filter(|s| s.gesture == Some(gesture)) {
        if let Ok(p) = take_pattern(&s.id, &s.emg, s.ground_truth.as_deref(), gesture) {
            for (a, v) in acc.iter_mut().zip(p) {
                *a += v;
            }
            takes += 1;
        }
    }
    if takes == 0 {
        return Err(SyncError::NoTake(gesture.name()));
    }
    Ok(SyncReference {
        gesture,
        pattern: unit(acc),
        takes,
    })
}

/// The rotation that best maps the new takes' pattern onto the reference. `allow_reversed`
/// also tries the pod order reversed (16 candidates instead of 8).
pub fn estimate_rotation(
    reference: &SyncReference,
    takes: &[[f32; EMG_CHANNELS]],
    allow_reversed: bool,
) -> Result<RotationEstimate, SyncError> {
    if takes.is_empty() {
        return Err(SyncError::NoTake(reference.gesture.name()));
    }
    let mut mean = [0f32; EMG_CHANNELS];
    for t in takes {
        for (m, v) in mean.iter_mut().zip(t) {
            *m += v;
        }
    }
    let mean = unit(mean);
    // Pearson correlation: both patterns centred first, so what is compared is which pods are
    // above and below the take's own average, not the overall level every pod shares.
    let centred = |v: &[f32; EMG_CHANNELS]| {
        let m = v.iter().sum::<f32>() / EMG_CHANNELS as f32;
        unit(v.map(|x| x - m))
    };
    let reference_c = centred(&reference.pattern);
    let mut scored: Vec<(Rotation, f32)> = Vec::new();
    for reversed in [false, true] {
        if reversed && !allow_reversed {
            continue;
        }
        for shift in 0..EMG_CHANNELS as u8 {
            let r = Rotation { shift, reversed };
            let corrected = centred(&r.apply(&mean));
            let cos: f32 = corrected.iter().zip(&reference_c).map(|(a, b)| a * b).sum();
            scored.push((r, cos));
        }
    }
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    let (rotation, similarity) = scored[0];
    let margin = similarity - scored.get(1).map_or(0.0, |s| s.1);
    let mut shift_similarity = [0f32; 8];
    for (r, cos) in &scored {
        if r.reversed == rotation.reversed {
            shift_similarity[usize::from(r.shift)] = *cos;
        }
    }
    Ok(RotationEstimate {
        rotation,
        similarity,
        margin,
        pattern_rotation: rotation,
        model_log_prob: None,
        shift_similarity,
    })
}

/// Pods either side of the pattern's best rotation that [`check_with_model`] also tries.
pub const MODEL_CHECK_PODS: i32 = 1;

/// How much higher (natural log) the network's mean log-probability of the sync gesture must
/// be under a neighbour for [`check_with_model`] to prefer it to the pattern's best: 1 nat,
/// e ≈ 2.7 times as probable. Below that the two are a toss-up to the network, and the
/// pattern, which judges the whole take's amplitudes, decides (on the shared data a 0.4-nat
/// preference moved one participant a pod the wrong way).
pub const MODEL_CHECK_MARGIN: f32 = 1.0;

/// The least correlation the pattern must have with the reference under a neighbour for
/// [`check_with_model`] to let the network choose it: the network may settle which of two
/// turns the pattern finds plausible, not pick one the pattern rules out. On the shared data
/// (README → Adaptation; chosen there, so a figure for this data, not a law) the neighbour the
/// network rightly prefers (64917, +2 pods) correlates 0.32, while the ones it wrongly
/// preferred by more than 1 nat for a participant it knows poorly (45678) correlate 0.17 and
/// 0.05.
pub const MODEL_CHECK_MIN_SIMILARITY: f32 = 0.25;

/// The pattern's best fit at which [`check_with_model`] leaves its estimate alone: a whole-pod
/// turn that correlates this well with the reference realigns the pods (the armband turned by
/// whole pods, or not at all), and nothing is left for a neighbour to explain. A poorer best
/// fit says the armband sits between two whole turns, and which of the two the network finds
/// more like the user's waveOut is worth asking. On the shared data (README → Adaptation;
/// chosen there, so a figure for this data, not a law) the participant whose armband sits
/// between turns (64917) fits 0.72 at best, the seven others 0.89–1.00, and one of those
/// (56912, 0.96) was sent a pod the wrong way by a base model that preferred a neighbour by
/// 1.0 nat.
pub const MODEL_CHECK_MAX_SIMILARITY: f32 = 0.85;

/// Checks a pattern estimate with the user's own network: of the estimate's rotation and its
/// neighbours within [`MODEL_CHECK_PODS`] (same direction of wear), the one under which the
/// network gives the sync gesture the highest mean log-probability (log-softmax of its
/// outputs) over the take's windows labelled with the gesture ([`window_label`] on the take's
/// [`active_points`]; whole windows only, as live), when that is at least
/// [`MODEL_CHECK_MARGIN`] above the pattern's best and the pattern itself correlates at least
/// [`MODEL_CHECK_MIN_SIMILARITY`] with the reference there.
///
/// Why: the mean-amplitude pattern finds the turn to within a pod, but it compares eight
/// numbers, while the network knows every pod's spectrum in every gesture of this user. On the
/// shared data the check moves one participant's estimate by a pod in every seed and lifts
/// the sync-take figure by 3.3 points (README → Adaptation). The candidates stay next to the
/// pattern's best because a network can be confident about a take for the wrong reason when
/// nothing constrains it. Recalibration does not use the check: its fine-tune learns a
/// residual pod itself, and with the check it measured 1.5 points lower.
///
/// The estimate's similarity and margin (what [`RotationEstimate::is_clear`] judges) stay the
/// pattern's. An estimate whose pattern fits the reference at [`MODEL_CHECK_MAX_SIMILARITY`]
/// or better, and a take too short for a gesture window, are returned unchanged.
pub fn check_with_model(
    estimate: RotationEstimate,
    net: &QNetwork,
    featurizer: &mut Featurizer,
    take: &str,
    frames: &[Frame],
    ground_truth: Option<&[bool]>,
    gesture: Gesture,
) -> Result<RotationEstimate, SyncError> {
    if estimate.similarity >= MODEL_CHECK_MAX_SIMILARITY {
        return Ok(estimate);
    }
    let emg: Vec<[f32; EMG_CHANNELS]> = frames.iter().map(|f| f.emg).collect();
    let active = active_points(take, &emg, ground_truth, gesture)?;
    let window = featurizer.config().window;
    let windows: Vec<Observation> = featurizer
        .featurize_recording(frames, Padding::None)
        .into_iter()
        .filter(|o| window_label(gesture, Some(&active), o.start_frame as usize, window) == gesture)
        .collect();
    if windows.is_empty() {
        return Ok(estimate);
    }
    let idx = gesture.index();
    let log_prob = |r: Rotation| -> Result<f32, SyncError> {
        let turned: Vec<Observation> = windows.iter().map(|o| r.apply_observation(o)).collect();
        let refs: Vec<&Observation> = turned.iter().collect();
        let q = q_values(net, &refs).map_err(|e| SyncError::Model(e.to_string()))?;
        let total: f32 = q.iter().map(|row| log_softmax(row, idx)).sum();
        Ok(total / q.len().max(1) as f32)
    };
    let base = estimate.pattern_rotation;
    let pattern = log_prob(base)?;
    let mut best = (base, pattern);
    for d in (1..=MODEL_CHECK_PODS).flat_map(|d| [-d, d]) {
        let r = Rotation {
            shift: (i32::from(base.shift) + d).rem_euclid(EMG_CHANNELS as i32) as u8,
            reversed: base.reversed,
        };
        if estimate.shift_similarity[usize::from(r.shift)] < MODEL_CHECK_MIN_SIMILARITY {
            continue;
        }
        let lp = log_prob(r)?;
        if lp > best.1 && lp - pattern >= MODEL_CHECK_MARGIN {
            best = (r, lp);
        }
    }
    Ok(RotationEstimate {
        rotation: best.0,
        model_log_prob: Some(best.1),
        ..estimate
    })
}

/// Recalibration settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recalibration {
    /// Most passes over the new takes.
    pub epochs: usize,
    /// Episodes trained on in all (new and replayed, over all passes): the time budget. 24
    /// episodes take about 7 s on one core with F = 8; with more new takes, fewer passes and
    /// fewer replayed ones (never fewer than one pass over every new take).
    pub budget_episodes: usize,
    /// Learning rate (lower than training's, so the old model is refined, not replaced).
    pub learning_rate: f64,
    /// Old episodes replayed per new episode in each pass.
    pub replay_ratio: f64,
    /// Seed for the replay draw and the trainer.
    pub seed: u64,
}

impl Recalibration {
    /// How a general model (or any given base a new user has no old takes for) is fine-tuned
    /// to a user's takes: 4 passes over them at the learning rate of training from scratch
    /// (1e-3), not the short refinement of a user's own model (at most 3 passes within 24
    /// episodes at 3e-4). Chosen on user-disjoint folds 1–2 of the 16 over that, 8 passes at
    /// 1e-3 (what training from scratch gets) and 8 at 3e-4, and reported on folds 3–4
    /// (docs/results.md, "User-disjoint folds").
    pub fn from_general() -> Recalibration {
        Recalibration {
            epochs: 4,
            budget_episodes: usize::MAX / 2,
            learning_rate: 1e-3,
            ..Recalibration::default()
        }
    }
}

impl Default for Recalibration {
    fn default() -> Self {
        Recalibration {
            epochs: 3,
            budget_episodes: 24,
            learning_rate: 3e-4,
            replay_ratio: 0.34,
            seed: 7,
        }
    }
}

/// Trains `net` further on `new` (every gesture must be there) with old episodes replayed
/// (within [`Recalibration::budget_episodes`]),
/// with the profile's method from `base` (its other settings kept, rotation augmentation off:
/// the takes were rotated already). The weights change in place: keep a copy to revert.
pub fn recalibrate(
    net: &QNetwork,
    varmap: &VarMap,
    base: &Hyper,
    new: &[Episode],
    old: &[Episode],
    settings: &Recalibration,
    mut progress: impl FnMut(&EpochStats),
) -> Result<Vec<EpochStats>, TrainError> {
    let missing: Vec<&str> = Gesture::ALL
        .iter()
        .filter(|g| !new.iter().any(|e| e.gesture == **g))
        .map(|g| g.name())
        .collect();
    if !missing.is_empty() {
        return Err(TrainError::Data(format!(
            "the recalibration takes have no {}: take every gesture at least once",
            missing.join(", ")
        )));
    }
    let mut rng = Rng::new(settings.seed);
    let mut curve = Vec::new();
    let n = new.len().max(1);
    let wanted = (n as f64 * settings.replay_ratio.max(0.0)).round() as usize;
    let per_pass = n + wanted;
    let epochs = ((settings.budget_episodes as f64 / per_pass as f64).round() as usize)
        .clamp(1, settings.epochs.max(1));
    let replay = if old.is_empty() {
        0
    } else {
        wanted.min((settings.budget_episodes / epochs).saturating_sub(n))
    };
    for epoch in 0..epochs {
        let mut set: Vec<Episode> = new.to_vec();
        for _ in 0..replay {
            set.push(old[rng.range(0, old.len())].clone());
        }
        let h = Hyper {
            epochs: 1,
            learning_rate: settings.learning_rate,
            augment_shift: 0,
            augment_gain: 0.0,
            // A DQN continues from a mostly greedy policy.
            epsilon: base.epsilon.min(0.1),
            seed: settings.seed.wrapping_add(epoch as u64),
            ..*base
        };
        let mut stats = continue_training(net, varmap, &set, &h, true, &mut progress)?;
        for s in &mut stats {
            s.epoch = epoch + 1;
        }
        curve.extend(stats);
    }
    Ok(curve)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pattern(peak: usize) -> [f32; 8] {
        crate::synth::ring_pattern(peak, [1.0, 0.5, 0.15, 0.05, 0.02])
    }

    #[test]
    fn rotations_permute_pods_and_invert() {
        let x: [f32; 8] = std::array::from_fn(|c| c as f32);
        let r = Rotation {
            shift: 3,
            reversed: false,
        };
        assert_eq!(r.apply(&x), [3.0, 4.0, 5.0, 6.0, 7.0, 0.0, 1.0, 2.0]);
        let rev = Rotation {
            shift: 2,
            reversed: true,
        };
        assert_eq!(rev.apply(&x), [2.0, 1.0, 0.0, 7.0, 6.0, 5.0, 4.0, 3.0]);
        assert_eq!(Rotation::IDENTITY.apply(&x), x);
        assert_eq!(r.describe(), "+3 pods");
        assert_eq!(
            Rotation {
                shift: 7,
                reversed: true
            }
            .describe(),
            "-1 pod, reversed"
        );
    }

    #[test]
    fn a_turned_armband_is_found_from_one_take() {
        let reference = SyncReference {
            gesture: Gesture::WaveOut,
            pattern: unit(pattern(2)),
            takes: 5,
        };
        // Put back turned: the active pod now reads on channel 5.
        let today = unit(pattern(5));
        let est = estimate_rotation(&reference, &[today], false).unwrap();
        assert!(est.similarity > 0.999, "{est:?}");
        let corrected = est.rotation.apply(&today);
        let best = (0..8)
            .max_by(|&a, &b| corrected[a].total_cmp(&corrected[b]))
            .unwrap();
        assert_eq!(best, 2);
        assert!(est.confidence() > 0.5);
        // An asymmetric pattern worn reversed is found only when reversal is allowed.
        let asym = unit([1.0, 0.6, 0.1, 0.0, 0.0, 0.0, 0.05, 0.3]);
        let r = SyncReference {
            pattern: asym,
            ..reference.clone()
        };
        let mut flipped = [0f32; 8];
        for c in 0..8 {
            flipped[(8 - c) % 8] = asym[c];
        }
        let e = estimate_rotation(&r, &[flipped], true).unwrap();
        assert!(e.rotation.reversed && e.similarity > 0.999, "{e:?}");
    }

    #[test]
    fn a_quiet_take_is_refused_with_advice() {
        let quiet = vec![[0.005f32; 8]; 1000];
        let err = take_pattern("sample1", &quiet, None, Gesture::WaveOut).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("no activity") && msg.contains("waveOut"),
            "{msg}"
        );
        let mut loud = quiet.clone();
        for f in loud.iter_mut().skip(300).take(400) {
            f[4] = 0.4;
            f[5] = 0.2;
        }
        let p = take_pattern("sample2", &loud, None, Gesture::WaveOut).unwrap();
        assert!(p[4] > p[5] && p[5] > p[0]);
        assert!(estimate_rotation(
            &SyncReference {
                gesture: Gesture::WaveOut,
                pattern: p,
                takes: 1
            },
            &[],
            false
        )
        .is_err());
    }

    #[test]
    fn observation_rotation_equals_frame_rotation() {
        use crate::signal::{Featurizer, FeaturizerConfig, Padding};
        let mut rng = Rng::new(3);
        let frames: Vec<Frame> = (0..400)
            .map(|i| {
                let emg: [i8; 8] = std::array::from_fn(|c| {
                    ((rng.normal() * (5.0 + 3.0 * c as f64)) * if i > 100 { 3.0 } else { 1.0 })
                        .clamp(-127.0, 127.0) as i8
                });
                Frame::from_raw_emg(emg)
            })
            .collect();
        let r = Rotation {
            shift: 5,
            reversed: true,
        };
        let cfg = FeaturizerConfig {
            channels: crate::signal::ChannelSet::Emg,
            ..FeaturizerConfig::default()
        };
        let a = Featurizer::new(cfg).unwrap().featurize_recording(
            &frames.iter().map(|f| r.apply_frame(f)).collect::<Vec<_>>(),
            Padding::None,
        );
        let b: Vec<Observation> = Featurizer::new(cfg)
            .unwrap()
            .featurize_recording(&frames, Padding::None)
            .iter()
            .map(|o| r.apply_observation(o))
            .collect();
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.data, y.data);
        }
    }
}
