//! Training the Q-network: the paper's DQN agent, and a supervised baseline on the same network.
//!
//! **DQN** (paper, Table 2 = [`Hyper::paper`]): one sample is one episode, its windows the steps,
//! the action a gesture. Reward +1 for the window's true label, −1 otherwise; at the episode's end
//! +10 more when the episode's actions, post-processed, recognise the sample (right class and
//! overlap > 0.7). TD target r + γ·max_a Q_target(o′, a), terminal at the last window. Experience
//! replay from a ring buffer, sampled with replacement; a target network soft-updated
//! θ⁻ ← τθ + (1 − τ)θ⁻ every step; ε-greedy with ε ← ε·(1 − decay) per step, floored at 0.01;
//! Adam with β1 = the paper's gradient decay factor, and classic L2 regularisation (λ/2·Σθ²
//! added to the loss, not AdamW's decoupled decay).
//!
//! **Speed.** The paper takes one minibatch update per window. `train_every = k` takes one every k
//! windows instead (the target update then uses τ_k = 1 − (1 − τ)^k, the same decay per window);
//! actions within an episode are chosen from one batched forward pass at the episode's start.
//! Both are reported in the README with what they cost.
//!
//! **Supervised**: the same network trained with cross-entropy on the window labels.

use super::episode::Episode;
use super::eval::{equivalent_vector, is_valid, overlap_factor, post_process, TimePoint};
use super::net::{NetConfig, QNetwork};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::rng::Rng;
use candle_core::{Device, Tensor, D};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};
use rand::seq::SliceRandom;
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// How to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's Deep Q-Network agent.
    Dqn,
    /// Cross-entropy on the window labels (baseline).
    Supervised,
}

/// Every training setting; the profile's `[training]` table and the command line set them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Hyper {
    /// DQN or supervised.
    pub method: Method,
    /// Filters per inception branch (F).
    pub filters: usize,
    /// The network's head (Fig. 3's dense one, or averaged over time frames first).
    pub head: super::net::Head,
    /// Passes over the training samples.
    pub epochs: usize,
    /// Adam learning rate α.
    pub learning_rate: f64,
    /// Adam β1 (the paper's "gradient decay factor").
    pub beta1: f64,
    /// Adam β2 ("squared gradient decay factor").
    pub beta2: f64,
    /// L2 regularisation factor λ (λ/2·Σθ² added to the loss).
    pub l2: f64,
    /// Minibatch size.
    pub batch: usize,
    /// DQN: target smooth factor τ per window step.
    pub tau: f64,
    /// DQN: experience buffer length (transitions).
    pub buffer: usize,
    /// DQN: initial ε.
    pub epsilon: f64,
    /// DQN: multiplicative ε decay per step.
    pub epsilon_decay: f64,
    /// DQN: ε floor.
    pub epsilon_min: f64,
    /// DQN: discount factor γ.
    pub gamma: f64,
    /// DQN: episode-end reward when the sample is recognised.
    pub recognition_reward: f64,
    /// DQN: overlap above which the episode counts as recognised for that reward.
    pub recognition_overlap: f64,
    /// DQN: one minibatch update every this many window steps (paper: 1).
    pub train_every: usize,
    /// Rotation augmentation: during training each window's 8 EMG channels are circularly
    /// shifted by a random whole number of pods in [−k, k], as if the armband sat rotated
    /// (0 = off, as in the paper).
    pub augment_shift: usize,
    /// Gain augmentation: during training each window's EMG channels are scaled by independent
    /// random gains e^(σ·z), z standard normal (their powers by the square), as if the pods'
    /// skin contact differed between sessions; this is σ (0 = off, as in the paper).
    pub augment_gain: f64,
    /// Supervised: the model kept is the average of the weights at the end of each of the
    /// last k epochs (stochastic weight averaging; 0 or 1 = the last epoch's weights, as the
    /// paper). The late epochs' weights wander around a minimum; their mean sits nearer its
    /// centre (measured over five seeds, README → Recognition: the last two a little better on
    /// a new session and after a sync take, so the `supervised` preset averages them; the last
    /// four better frozen, but worse to recalibrate from). Never more than half the epochs (the
    /// early ones are far from the minimum): `--epochs 2` with the preset keeps the last
    /// epoch's weights. DQN training refuses it.
    pub average_last: usize,
    /// Seed for initial weights, shuffling, exploration and replay sampling.
    pub seed: u64,
    /// Training labels at a gesture's onset: a window that ends inside `groundTruth` with at
    /// least this many points (200 Hz frames) of it inside is labelled the gesture
    /// ([`super::episode::onset_window_label`]), so the network learns to see a gesture before
    /// half a window holds it (0 = the half-window rule alone, as the paper's code).
    #[serde(skip_serializing_if = "is_zero")]
    pub onset_label_points: usize,
    /// DQN: how the target network follows the online one: 0 = softly after every update by
    /// `tau` (Table 2's target smooth factor); N = copied whole every N updates (the paper's
    /// text: "updated regularly every τ steps"), `tau` then unused.
    #[serde(skip_serializing_if = "is_zero")]
    pub target_copy_every: usize,
    /// DQN: Double DQN targets: the online network picks the next observation's action and
    /// the target network values it (MATLAB's `rlDQNAgent` default; the paper does not say).
    #[serde(skip_serializing_if = "is_false")]
    pub double_dqn: bool,
    /// DQN: how minibatches are drawn from the experience buffer.
    #[serde(skip_serializing_if = "Replay::is_uniform")]
    pub replay: Replay,
    /// DQN: each pass takes the episodes gesture by gesture in turn (a shuffled round of the
    /// six, each gesture's episodes shuffled) instead of one shuffle of all, so a short buffer
    /// never holds one gesture alone.
    #[serde(skip_serializing_if = "is_false")]
    pub interleave_gestures: bool,
    /// DQN: when the recognition reward is paid.
    #[serde(skip_serializing_if = "RewardTiming::is_at_end")]
    pub recognition_timing: RewardTiming,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

fn is_false(v: &bool) -> bool {
    !*v
}

/// How a DQN minibatch is drawn from the experience buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Replay {
    /// Each transition drawn uniformly, with replacement (the paper's experience replay).
    #[default]
    Uniform,
    /// Each draw first picks one of the window labels held in the buffer uniformly, then one
    /// of its transitions: rest windows, most of any buffer, no longer fill most minibatches.
    Balanced,
}

impl Replay {
    fn is_uniform(&self) -> bool {
        *self == Replay::Uniform
    }
}

/// When the DQN's recognition reward (+`recognition_reward` for a recognised sample) is paid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardTiming {
    /// On the episode's last step (the paper: "once an episode is over"), a window that is
    /// usually rest after the gesture.
    #[default]
    End,
    /// Shared equally by the episode's steps whose action was right on the sample's gesture
    /// windows (every right step of a rest sample), still in the buffer when the episode ends:
    /// the same total, paid to the actions that earned it.
    Spread,
}

impl RewardTiming {
    fn is_at_end(&self) -> bool {
        *self == RewardTiming::End
    }
}

impl Default for Hyper {
    fn default() -> Self {
        Hyper::paper()
    }
}

impl Hyper {
    /// The paper's Table 2 (ReLU, τ 0.5e-3, buffer 60, α 0.07e-3, ε₀ 0.99, decay 1.5e-4,
    /// γ 0.99, minibatch 64, Adam β1 0.85, L2 3e-4), one update per window.
    pub fn paper() -> Hyper {
        Hyper {
            method: Method::Dqn,
            filters: 8,
            head: super::net::Head::Dense,
            epochs: 10,
            learning_rate: 0.07e-3,
            beta1: 0.85,
            beta2: 0.999,
            l2: 3e-4,
            batch: 64,
            tau: 0.5e-3,
            buffer: 60,
            epsilon: 0.99,
            epsilon_decay: 1.5e-4,
            epsilon_min: 0.01,
            gamma: 0.99,
            recognition_reward: 10.0,
            recognition_overlap: 0.7,
            train_every: 1,
            augment_shift: 0,
            augment_gain: 0.0,
            average_last: 0,
            seed: 1,
            onset_label_points: 0,
            target_copy_every: 0,
            double_dqn: false,
            replay: Replay::Uniform,
            interleave_gestures: false,
            recognition_timing: RewardTiming::End,
        }
    }

    /// A preset named on the command line: `paper` (Table 2, no augmentation), `fast` (the DQN
    /// with one update per 16 windows, a larger buffer, γ 0.5 and ±1-pod rotation augmentation),
    /// `dqn` (Table 2 with the two stated settings that measurably stop it learning in a few
    /// passes changed: learning rate 1e-3 for 0.07e-3 and γ 0 for 0.99, since a window's action
    /// never changes the next window; 4 passes, one update every 8 windows; what the paper
    /// leaves open at the paper's reading, as measured no better: docs/results.md) or
    /// `supervised` (cross-entropy, the time-pooled head, 8 epochs, no augmentation: the
    /// armband's rotation is corrected from a sync take instead, see `study::day`; the weights of
    /// the last 2 epochs averaged).
    pub fn preset(name: &str) -> Option<Hyper> {
        let paper = Hyper::paper();
        match name {
            "paper" => Some(paper),
            "fast" => Some(Hyper {
                epochs: 3,
                learning_rate: 1e-3,
                beta1: 0.9,
                batch: 32,
                tau: 0.05,
                buffer: 2000,
                epsilon: 0.5,
                epsilon_decay: 1e-3,
                gamma: 0.5,
                train_every: 16,
                augment_shift: 1,
                ..paper
            }),
            "dqn" => Some(Hyper {
                epochs: 4,
                learning_rate: 1e-3,
                gamma: 0.0,
                train_every: 8,
                ..paper
            }),
            "supervised" => Some(Hyper {
                method: Method::Supervised,
                head: super::net::Head::TimePooled,
                epochs: 8,
                learning_rate: 1e-3,
                beta1: 0.9,
                batch: 32,
                augment_shift: 0,
                average_last: 2,
                ..paper
            }),
            _ => None,
        }
    }

    /// The network these settings train for observations of `in_channels` channels.
    pub fn net_config(&self, in_channels: usize) -> NetConfig {
        NetConfig {
            in_channels,
            filters: self.filters,
            head: self.head,
            ..NetConfig::default()
        }
    }

    /// Checks values a run cannot work with; the message names the setting.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("learning_rate", self.learning_rate),
            ("tau", self.tau),
            ("gamma", self.gamma + 1e-12),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be a positive number"));
            }
        }
        for (name, v, lo, hi) in [
            ("beta1", self.beta1, 0.0, 1.0),
            ("beta2", self.beta2, 0.0, 1.0),
            ("gamma", self.gamma, 0.0, 1.0),
            ("tau", self.tau, 0.0, 1.0),
            ("epsilon", self.epsilon, 0.0, 1.0),
            ("epsilon_decay", self.epsilon_decay, 0.0, 1.0),
            ("epsilon_min", self.epsilon_min, 0.0, 1.0),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(format!("{name} = {v} must lie in [{lo}, {hi}]"));
            }
        }
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(format!("l2 = {} must be ≥ 0", self.l2));
        }
        if !(self.augment_gain.is_finite() && (0.0..=2.0).contains(&self.augment_gain)) {
            return Err(format!(
                "augment_gain = {} must lie in [0, 2] (σ of the log gain)",
                self.augment_gain
            ));
        }
        for (name, v) in [
            ("filters", self.filters),
            ("epochs", self.epochs),
            ("batch", self.batch),
            ("buffer", self.buffer),
            ("train_every", self.train_every),
        ] {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        if self.average_last > 1 && self.method == Method::Dqn {
            return Err(format!(
                "average_last = {} applies to supervised training only (method = \"dqn\")",
                self.average_last
            ));
        }
        if self.filters > 64 {
            return Err(format!("filters = {} is more than 64", self.filters));
        }
        Ok(())
    }
}

/// The observation transform in front of the network: ln(1 + 100·p) of each power p. Powers span
/// six decades (rest EMG ~1e-3, a strong contraction ~1e2, the quaternion's DC ~1e2); the log
/// keeps them in a range plain SGD handles.
pub fn transform_observation(data: &[f32], out: &mut Vec<f32>) {
    out.extend(data.iter().map(|&p| (1.0 + 100.0 * p.max(0.0)).ln()));
}

/// Observations → a `[N, C, bins, frames]` tensor (transformed).
pub fn batch_tensor(obs: &[&crate::signal::Observation]) -> candle_core::Result<Tensor> {
    batch_tensor_augmented(obs, &Augmentation::default())
}

/// What a training batch's windows are transformed by: a pod shift and a power gain per EMG
/// channel for each window (missing entries: no shift, gain 1).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Augmentation {
    /// Pod shift of window i (channel c takes pod (c + shift) mod 8).
    pub shifts: Vec<i32>,
    /// Power gain of window i's EMG channel c, after the shift (the amplitude gain squared).
    pub power_gains: Vec<[f32; crate::signal::EMG_CHANNELS]>,
}

impl Augmentation {
    /// Random shifts in [−max_shift, max_shift] and log-normal amplitude gains of σ = `gain_sigma`
    /// for `n` windows (empty parts when off).
    pub fn random(n: usize, max_shift: usize, gain_sigma: f64, rng: &mut Rng) -> Augmentation {
        let shifts = random_shifts(n, max_shift, rng);
        let power_gains = if gain_sigma > 0.0 {
            (0..n)
                .map(|_| std::array::from_fn(|_| (2.0 * gain_sigma * rng.normal()).exp() as f32))
                .collect()
        } else {
            Vec::new()
        };
        Augmentation {
            shifts,
            power_gains,
        }
    }
}

/// Like [`batch_tensor`], with each window shifted and its EMG powers scaled by `aug`.
pub fn batch_tensor_augmented(
    obs: &[&crate::signal::Observation],
    aug: &Augmentation,
) -> candle_core::Result<Tensor> {
    let first = obs
        .first()
        .ok_or_else(|| candle_core::Error::Msg("empty batch".into()))?;
    let (c, b, f) = (first.channels, first.bins, first.frames);
    let plane = b * f;
    let emg = crate::signal::EMG_CHANNELS as i32;
    let mut data = Vec::with_capacity(obs.len() * c * plane);
    let mut scaled = vec![0.0f32; plane];
    for (i, o) in obs.iter().enumerate() {
        let shift = aug.shifts.get(i).copied().unwrap_or(0);
        for ch in 0..c {
            let src = if (ch as i32) < emg {
                (ch as i32 + shift).rem_euclid(emg) as usize
            } else {
                ch
            };
            let powers = &o.data[src * plane..(src + 1) * plane];
            match aug.power_gains.get(i).and_then(|g| g.get(ch)) {
                Some(&gain) => {
                    for (d, &p) in scaled.iter_mut().zip(powers) {
                        *d = p * gain;
                    }
                    transform_observation(&scaled, &mut data);
                }
                None => transform_observation(powers, &mut data),
            }
        }
    }
    Tensor::from_vec(data, (obs.len(), c, b, f), &Device::Cpu)
}

fn random_shifts(n: usize, max: usize, rng: &mut Rng) -> Vec<i32> {
    if max == 0 {
        return Vec::new();
    }
    let max = max as i32;
    (0..n).map(|_| rng.random_range(-max..=max)).collect()
}

/// What the trainer reports as it goes (drives progress bars and training curves).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EpochStats {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean reward per episode (DQN) or mean loss (supervised).
    pub mean_reward: f64,
    /// Fraction of training windows whose action / greedy label was right.
    pub window_accuracy: f64,
    /// ε at the epoch's end (DQN; 0 for supervised).
    pub epsilon: f64,
    /// Mean training loss.
    pub loss: f64,
}

/// A trained network and its weights.
pub struct Trained {
    /// The network.
    pub net: QNetwork,
    /// Its variables (save these).
    pub varmap: VarMap,
    /// Per-epoch statistics.
    pub curve: Vec<EpochStats>,
}

/// Errors of training: bad settings, unusable data, or the tensor library.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A setting is out of range.
    #[error("bad training setting: {0}")]
    Setting(String),
    /// The data cannot train a model.
    #[error("{0}")]
    Data(String),
    /// candle failed.
    #[error("tensor error: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// The variables of `varmap` in name order: a fixed order, so a seed draws the same values and
/// an optimiser steps the same way whatever the order of the map's hash table.
pub(crate) fn vars_by_name(
    varmap: &VarMap,
) -> candle_core::Result<Vec<(String, candle_core::Var)>> {
    let data = varmap
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("varmap poisoned".into()))?;
    let mut vars: Vec<(String, candle_core::Var)> =
        data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(vars)
}

/// Re-initialises every variable from `seed` (He-normal weights, zero biases), so a seed makes
/// a run repeatable (candle's own initialisers draw from an unseeded generator).
pub fn seed_weights(varmap: &VarMap, seed: u64) -> candle_core::Result<()> {
    let mut rng = Rng::new(seed);
    for (name, var) in vars_by_name(varmap)? {
        let dims = var.dims().to_vec();
        let n: usize = dims.iter().product();
        let values: Vec<f32> = if name.ends_with("bias") {
            vec![0.0; n]
        } else {
            let fan_in = dims.get(1).copied().unwrap_or(1).max(1) as f64;
            let std = (2.0 / fan_in).sqrt();
            (0..n).map(|_| (rng.normal() * std) as f32).collect()
        };
        var.set(&Tensor::from_vec(values, dims, &Device::Cpu)?)?;
    }
    Ok(())
}

/// The L2 penalty `l2 / 2 · Σ w²` over every variable (None when `l2` is 0), added to a loss.
pub(crate) fn l2_penalty(varmap: &VarMap, l2: f64) -> candle_core::Result<Option<Tensor>> {
    if l2 == 0.0 {
        return Ok(None);
    }
    let mut total: Option<Tensor> = None;
    for v in varmap.all_vars() {
        let s = v.as_tensor().sqr()?.sum_all()?;
        total = Some(match total {
            Some(t) => (t + s)?,
            None => s,
        });
    }
    total.map(|t| t * (l2 / 2.0)).transpose()
}

fn check_data(episodes: &[Episode], net: NetConfig) -> Result<(), TrainError> {
    if episodes.is_empty() {
        return Err(TrainError::Data("no training samples".into()));
    }
    let mut seen = [false; GESTURE_COUNT];
    for e in episodes {
        seen[e.gesture.index()] = true;
        for o in &e.observations {
            if o.channels != net.in_channels {
                return Err(TrainError::Data(format!(
                    "sample {} has {} channels, the network takes {}",
                    e.id, o.channels, net.in_channels
                )));
            }
            if o.data.iter().any(|v| !v.is_finite()) {
                return Err(TrainError::Data(format!(
                    "sample {} has non-finite values",
                    e.id
                )));
            }
        }
    }
    let missing: Vec<&str> = Gesture::ALL
        .iter()
        .filter(|g| !seen[g.index()])
        .map(|g| g.name())
        .collect();
    if !missing.is_empty() {
        return Err(TrainError::Data(format!(
            "the training data has no samples of {}: every gesture needs at least one",
            missing.join(", ")
        )));
    }
    Ok(())
}

fn optimizer(varmap: &VarMap, h: &Hyper) -> candle_core::Result<AdamW> {
    AdamW::new(
        varmap.all_vars(),
        ParamsAdamW {
            lr: h.learning_rate,
            beta1: h.beta1,
            beta2: h.beta2,
            eps: 1e-8,
            weight_decay: 0.0, // plain Adam; L2 is in the loss
        },
    )
}

/// Trains a network on `episodes` with `hyper`, calling `progress` after each epoch. Every
/// gesture must have a sample: a model that never saw one cannot be asked for it.
pub fn train(
    episodes: &[Episode],
    net_config: NetConfig,
    hyper: &Hyper,
    progress: impl FnMut(&EpochStats),
) -> Result<Trained, TrainError> {
    train_checked(episodes, net_config, hyper, true, progress)
}

/// [`train`] that also accepts data missing some gestures (`every_gesture` false): for a
/// recording session that never recorded one (participant 69069's first session has no
/// `open`), whose scored takes then never ask for it either.
pub fn train_checked(
    episodes: &[Episode],
    net_config: NetConfig,
    hyper: &Hyper,
    every_gesture: bool,
    mut progress: impl FnMut(&EpochStats),
) -> Result<Trained, TrainError> {
    hyper.validate().map_err(TrainError::Setting)?;
    match check_data(episodes, net_config) {
        Err(TrainError::Data(m)) if !every_gesture && m.contains("every gesture needs") => {}
        other => other?,
    }
    let (net, varmap) = QNetwork::fresh(net_config)?;
    seed_weights(&varmap, hyper.seed)?;
    let curve = match hyper.method {
        Method::Supervised => train_supervised(&net, &varmap, episodes, hyper, &mut progress)?,
        Method::Dqn => train_dqn(&net, &varmap, net_config, episodes, hyper, &mut progress)?,
    };
    Ok(Trained { net, varmap, curve })
}

/// Goes on training an existing network (recalibration, operator feedback): the same trainer
/// as [`train`], the weights as they are, `hyper` for the pass (usually fewer epochs and a
/// smaller learning rate). `every_gesture` demands a sample of each gesture, as a
/// recalibration set must have; a feedback update carries one or two.
pub fn continue_training(
    net: &QNetwork,
    varmap: &VarMap,
    episodes: &[Episode],
    hyper: &Hyper,
    every_gesture: bool,
    mut progress: impl FnMut(&EpochStats),
) -> Result<Vec<EpochStats>, TrainError> {
    hyper.validate().map_err(TrainError::Setting)?;
    match check_data(episodes, net.config()) {
        Err(TrainError::Data(m)) if !every_gesture && m.contains("every gesture needs") => {}
        other => other?,
    }
    match hyper.method {
        Method::Supervised => train_supervised(net, varmap, episodes, hyper, &mut progress),
        Method::Dqn => train_dqn(net, varmap, net.config(), episodes, hyper, &mut progress),
    }
}

fn train_supervised(
    net: &QNetwork,
    varmap: &VarMap,
    episodes: &[Episode],
    h: &Hyper,
    progress: &mut impl FnMut(&EpochStats),
) -> Result<Vec<EpochStats>, TrainError> {
    let labels: Vec<_> = episodes
        .iter()
        .map(|e| e.training_labels(h.onset_label_points))
        .collect();
    let windows: Vec<(&crate::signal::Observation, Gesture)> = episodes
        .iter()
        .zip(&labels)
        .flat_map(|(e, l)| e.observations.iter().zip(l.iter().copied()))
        .collect();
    let mut opt = optimizer(varmap, h)?;
    let mut rng = Rng::new(h.seed ^ 0x5EED);
    let mut order: Vec<usize> = (0..windows.len()).collect();
    let mut curve = Vec::new();
    let averaged = h.average_last.min(h.epochs / 2);
    let mut average = if averaged > 1 {
        Some(WeightAverage::new(net.config())?)
    } else {
        None
    };
    for epoch in 1..=h.epochs {
        order.shuffle(&mut rng);
        let (mut loss_sum, mut batches, mut right) = (0.0, 0usize, 0usize);
        for chunk in order.chunks(h.batch) {
            let obs: Vec<&crate::signal::Observation> =
                chunk.iter().map(|&i| windows[i].0).collect();
            let labels: Vec<u32> = chunk.iter().map(|&i| windows[i].1.index() as u32).collect();
            let aug = Augmentation::random(obs.len(), h.augment_shift, h.augment_gain, &mut rng);
            let x = batch_tensor_augmented(&obs, &aug)?;
            let y = Tensor::from_vec(labels.clone(), labels.len(), &Device::Cpu)?;
            let logits = net.forward(&x)?;
            let pred = logits.argmax(D::Minus1)?.to_vec1::<u32>()?;
            right += pred.iter().zip(&labels).filter(|(a, b)| a == b).count();
            let mut loss = candle_nn::loss::cross_entropy(&logits, &y)?;
            loss_sum += f64::from(loss.to_scalar::<f32>()?);
            if let Some(p) = l2_penalty(varmap, h.l2)? {
                loss = (loss + p)?;
            }
            opt.backward_step(&loss)?;
            batches += 1;
        }
        let stats = EpochStats {
            epoch,
            mean_reward: 0.0,
            window_accuracy: right as f64 / windows.len() as f64,
            epsilon: 0.0,
            loss: loss_sum / batches.max(1) as f64,
        };
        progress(&stats);
        curve.push(stats);
        if let Some(avg) = &mut average {
            if epoch + averaged > h.epochs {
                avg.add(varmap)?;
            }
        }
    }
    if let Some(avg) = &average {
        avg.write_to(varmap)?;
    }
    Ok(curve)
}

/// The running mean of a network's weights over the epochs it is given (stochastic weight
/// averaging): a second set of variables of the same names and shapes.
pub struct WeightAverage {
    mean: VarMap,
    count: usize,
}

impl WeightAverage {
    /// An empty average for weights shaped like `config`'s network.
    pub fn new(config: super::net::NetConfig) -> candle_core::Result<WeightAverage> {
        Ok(WeightAverage {
            mean: super::net::QNetwork::fresh(config)?.1,
            count: 0,
        })
    }

    /// Takes the weights of `varmap` into the mean (the n-th gets weight 1/n).
    pub fn add(&mut self, varmap: &VarMap) -> candle_core::Result<()> {
        self.count += 1;
        copy_vars(varmap, &self.mean, 1.0 / self.count as f64)
    }

    /// Epochs averaged so far.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Writes the mean into `varmap` (nothing when nothing was added).
    pub fn write_to(&self, varmap: &VarMap) -> candle_core::Result<()> {
        if self.count == 0 {
            return Ok(());
        }
        copy_vars(&self.mean, varmap, 1.0)
    }
}

/// One stored transition; observations are referenced by (episode, window).
#[derive(Clone, Copy)]
struct Transition {
    episode: usize,
    window: usize,
    action: usize,
    reward: f32,
    /// Whether `window` is the episode's last (no next observation).
    done: bool,
    /// The window's training label (what balanced replay draws by).
    label: Gesture,
}

/// One pass's episode order: one shuffle of all, or with `interleave` the gestures in turn
/// (each round a shuffled order of the gestures that still have episodes, each gesture's
/// episodes shuffled).
fn pass_order(episodes: &[Episode], interleave: bool, rng: &mut Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..episodes.len()).collect();
    order.shuffle(rng);
    if !interleave {
        return order;
    }
    let mut by_gesture: Vec<Vec<usize>> = vec![Vec::new(); GESTURE_COUNT];
    for i in order {
        by_gesture[episodes[i].gesture.index()].push(i);
    }
    let mut out = Vec::with_capacity(episodes.len());
    let mut round: Vec<usize> = (0..GESTURE_COUNT).collect();
    let mut next = [0usize; GESTURE_COUNT];
    while out.len() < episodes.len() {
        round.shuffle(rng);
        for &g in &round {
            if let Some(&i) = by_gesture[g].get(next[g]) {
                out.push(i);
                next[g] += 1;
            }
        }
    }
    out
}

/// Draws a minibatch's buffer slots: uniformly with replacement, or balanced over the window
/// labels the buffer holds.
fn draw_slots(buffer: &[Transition], n: usize, replay: Replay, rng: &mut Rng) -> Vec<usize> {
    match replay {
        Replay::Uniform => (0..n).map(|_| rng.random_range(0..buffer.len())).collect(),
        Replay::Balanced => {
            let mut by_label: Vec<Vec<usize>> = vec![Vec::new(); GESTURE_COUNT];
            for (slot, t) in buffer.iter().enumerate() {
                by_label[t.label.index()].push(slot);
            }
            by_label.retain(|v| !v.is_empty());
            (0..n)
                .map(|_| {
                    let group = &by_label[rng.random_range(0..by_label.len())];
                    group[rng.random_range(0..group.len())]
                })
                .collect()
        }
    }
}

/// Whether an episode's actions, post-processed, recognise the sample at `overlap`.
fn episode_recognised(e: &Episode, actions: &[Gesture], overlap: f64) -> bool {
    let (class, labels) = post_process(actions);
    if class != e.gesture || !is_valid(&labels) {
        return false;
    }
    if e.gesture == Gesture::NoGesture {
        return true;
    }
    let Some(gt) = &e.ground_truth else {
        return false;
    };
    let tp: Vec<usize> = (0..labels.len())
        .map(|k| TimePoint::First.of(k * e.stride, e.window))
        .collect();
    let eq = equivalent_vector(&labels, &tp, e.points);
    overlap_factor(gt, &eq, class) > overlap
}

fn train_dqn(
    net: &QNetwork,
    varmap: &VarMap,
    net_config: NetConfig,
    episodes: &[Episode],
    h: &Hyper,
    progress: &mut impl FnMut(&EpochStats),
) -> Result<Vec<EpochStats>, TrainError> {
    let (target, target_vars) = QNetwork::fresh(net_config)?;
    copy_vars(varmap, &target_vars, 1.0)?;
    let mut opt = optimizer(varmap, h)?;
    let mut rng = Rng::new(h.seed ^ 0xD9A);
    let mut buffer: Vec<Transition> = Vec::with_capacity(h.buffer);
    let mut next_slot = 0usize;
    let mut epsilon = h.epsilon;
    let tau_k = 1.0 - (1.0 - h.tau).powi(h.train_every as i32);
    let mut steps = 0usize;
    let mut total_updates = 0usize;
    let mut curve = Vec::new();
    for epoch in 1..=h.epochs {
        let order = pass_order(episodes, h.interleave_gestures, &mut rng);
        let (mut reward_sum, mut right, mut total, mut loss_sum, mut updates) =
            (0.0, 0usize, 0usize, 0.0, 0usize);
        for &ei in &order {
            let e = &episodes[ei];
            let labels = e.training_labels(h.onset_label_points);
            let all: Vec<&crate::signal::Observation> = e.observations.iter().collect();
            let greedy = net.greedy(&batch_tensor(&all)?)?;
            let mut actions = Vec::with_capacity(all.len());
            let mut slots = Vec::with_capacity(all.len());
            for (t, &g) in greedy.iter().enumerate() {
                let a = if rng.uniform() < epsilon {
                    rng.random_range(0..GESTURE_COUNT)
                } else {
                    g as usize
                };
                let gesture = Gesture::from_index(a).unwrap_or(Gesture::NoGesture);
                actions.push(gesture);
                let mut reward = if gesture == labels[t] { 1.0 } else { -1.0 };
                let done = t + 1 == all.len();
                if done
                    && h.recognition_timing == RewardTiming::End
                    && episode_recognised(e, &actions, h.recognition_overlap)
                {
                    reward += h.recognition_reward;
                }
                reward_sum += reward;
                right += usize::from(gesture == labels[t]);
                total += 1;
                let tr = Transition {
                    episode: ei,
                    window: t,
                    action: a,
                    reward: reward as f32,
                    done,
                    label: labels[t],
                };
                if buffer.len() < h.buffer {
                    buffer.push(tr);
                } else {
                    buffer[next_slot] = tr;
                }
                slots.push(next_slot);
                next_slot = (next_slot + 1) % h.buffer;
                steps += 1;
                epsilon = (epsilon * (1.0 - h.epsilon_decay)).max(h.epsilon_min);
                if steps.is_multiple_of(h.train_every) {
                    loss_sum += dqn_update(
                        net, &target, varmap, &mut opt, episodes, &buffer, h, &mut rng,
                    )?;
                    updates += 1;
                    total_updates += 1;
                    // With γ = 0 no target is ever read, so it is not kept up to date.
                    match h.target_copy_every {
                        _ if h.gamma == 0.0 => {}
                        0 => copy_vars(varmap, &target_vars, tau_k)?,
                        n if total_updates.is_multiple_of(n) => {
                            copy_vars(varmap, &target_vars, 1.0)?
                        }
                        _ => {}
                    }
                }
            }
            if h.recognition_timing == RewardTiming::Spread
                && episode_recognised(e, &actions, h.recognition_overlap)
            {
                reward_sum += pay_spread(&mut buffer, &slots, ei, e, &labels, &actions, h);
            }
        }
        let stats = EpochStats {
            epoch,
            mean_reward: reward_sum / episodes.len() as f64,
            window_accuracy: right as f64 / total.max(1) as f64,
            epsilon,
            loss: loss_sum / updates.max(1) as f64,
        };
        progress(&stats);
        curve.push(stats);
    }
    Ok(curve)
}

/// Pays a recognised episode's reward shared equally by its steps whose action was right on
/// the gesture's windows (on every window of a rest sample) that the buffer still holds;
/// returns what was paid.
fn pay_spread(
    buffer: &mut [Transition],
    slots: &[usize],
    ei: usize,
    e: &Episode,
    labels: &[Gesture],
    actions: &[Gesture],
    h: &Hyper,
) -> f64 {
    let earned: Vec<usize> = (0..actions.len())
        .filter(|&t| {
            actions[t] == labels[t]
                && (labels[t] != Gesture::NoGesture || e.gesture == Gesture::NoGesture)
        })
        .filter(|&t| {
            buffer
                .get(slots[t])
                .is_some_and(|tr| tr.episode == ei && tr.window == t)
        })
        .collect();
    if earned.is_empty() {
        return 0.0;
    }
    let share = h.recognition_reward / earned.len() as f64;
    for &t in &earned {
        buffer[slots[t]].reward += share as f32;
    }
    h.recognition_reward
}

#[allow(clippy::too_many_arguments)]
fn dqn_update(
    net: &QNetwork,
    target: &QNetwork,
    varmap: &VarMap,
    opt: &mut AdamW,
    episodes: &[Episode],
    buffer: &[Transition],
    h: &Hyper,
    rng: &mut Rng,
) -> Result<f64, TrainError> {
    let batch: Vec<Transition> = draw_slots(buffer, h.batch, h.replay, rng)
        .into_iter()
        .map(|slot| buffer[slot])
        .collect();
    let obs: Vec<&crate::signal::Observation> = batch
        .iter()
        .map(|t| &episodes[t.episode].observations[t.window])
        .collect();
    // The next observation of a terminal step is never used (its target is r alone); the
    // step's own observation stands in so the batch keeps its shape.
    let next: Vec<&crate::signal::Observation> = batch
        .iter()
        .map(|t| {
            let o = &episodes[t.episode].observations;
            if t.done {
                &o[t.window]
            } else {
                &o[t.window + 1]
            }
        })
        .collect();
    // The same transform for a step's observation and its successor (one armband placement).
    let aug = Augmentation::random(batch.len(), h.augment_shift, h.augment_gain, rng);
    // With γ = 0 the target is the reward alone: the next observations are not evaluated.
    let q_next = if h.gamma == 0.0 {
        vec![0.0f32; batch.len()]
    } else {
        let next_x = batch_tensor_augmented(&next, &aug)?;
        let q_target = target.forward(&next_x)?;
        if h.double_dqn {
            let picked = net.forward(&next_x)?.argmax_keepdim(D::Minus1)?;
            q_target.gather(&picked, 1)?.squeeze(1)?
        } else {
            q_target.max(D::Minus1)?
        }
        .to_vec1::<f32>()?
    };
    let y: Vec<f32> = batch
        .iter()
        .zip(&q_next)
        .map(|(t, &qn)| t.reward + if t.done { 0.0 } else { h.gamma as f32 * qn })
        .collect();
    let actions: Vec<u32> = batch.iter().map(|t| t.action as u32).collect();
    let q = net.forward(&batch_tensor_augmented(&obs, &aug)?)?;
    let idx = Tensor::from_vec(actions, (h.batch, 1), &Device::Cpu)?;
    let q_taken = q.gather(&idx, 1)?.squeeze(1)?;
    let y = Tensor::from_vec(y, h.batch, &Device::Cpu)?;
    let mut loss = (q_taken - y)?.sqr()?.mean_all()?;
    let value = f64::from(loss.to_scalar::<f32>()?);
    if let Some(p) = l2_penalty(varmap, h.l2)? {
        loss = (loss + p)?;
    }
    opt.backward_step(&loss)?;
    Ok(value)
}

/// Runs `updates` DQN updates of `h` on a replay buffer holding every window of `episodes`
/// (each with its label as the action and reward +1), as [`train`] runs one after a step: the
/// minibatch draw, the target's forward when γ > 0, the online forward, backward and Adam step.
/// Returns the last update's loss. What the training benchmark (`benches/training.rs`) times, so
/// the figure is the trainer's own update, not a copy of it.
pub fn dqn_updates(
    net: &QNetwork,
    varmap: &VarMap,
    episodes: &[Episode],
    h: &Hyper,
    updates: usize,
) -> Result<f64, TrainError> {
    let (target, target_vars) = QNetwork::fresh(net.config())?;
    copy_vars(varmap, &target_vars, 1.0)?;
    let buffer: Vec<Transition> = episodes
        .iter()
        .enumerate()
        .flat_map(|(ei, e)| {
            let n = e.observations.len();
            e.labels
                .iter()
                .enumerate()
                .map(move |(t, &label)| Transition {
                    episode: ei,
                    window: t,
                    action: label.index(),
                    reward: 1.0,
                    done: t + 1 == n,
                    label,
                })
        })
        .collect();
    if buffer.is_empty() {
        return Err(TrainError::Data("no windows to replay".into()));
    }
    let mut opt = optimizer(varmap, h)?;
    let mut rng = Rng::new(h.seed);
    let mut loss = 0.0;
    for _ in 0..updates {
        loss = dqn_update(
            net, &target, varmap, &mut opt, episodes, &buffer, h, &mut rng,
        )?;
    }
    Ok(loss)
}

/// θ⁻ ← τθ + (1 − τ)θ⁻ for every variable (τ = 1 copies). Also how a model is snapshot
/// before an adaptation and restored on revert.
pub fn copy_vars(from: &VarMap, to: &VarMap, tau: f64) -> candle_core::Result<()> {
    // The same map (clones of one VarMap share it): nothing to copy, and locking it twice
    // would wait for ever.
    if std::ptr::eq(from.data(), to.data()) {
        return Ok(());
    }
    let src = from
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("varmap poisoned".into()))?;
    let dst = to
        .data()
        .lock()
        .map_err(|_| candle_core::Error::Msg("varmap poisoned".into()))?;
    for (name, v) in src.iter() {
        let Some(t) = dst.get(name) else {
            return Err(candle_core::Error::Msg(format!(
                "target network has no {name}"
            )));
        };
        if tau >= 1.0 {
            t.set(v.as_tensor())?;
        } else {
            let mixed = ((v.as_tensor() * tau)? + (t.as_tensor() * (1.0 - tau))?)?;
            t.set(&mixed)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copying_a_map_onto_itself_returns_at_once() {
        // Clones of a VarMap share its variables: copying one onto its clone locked the same
        // mutex twice and waited for ever (the console froze keeping a learned model).
        let (_, v) = QNetwork::fresh(NetConfig {
            filters: 2,
            ..NetConfig::default()
        })
        .expect("a network");
        copy_vars(&v, &v.clone(), 1.0).expect("nothing to copy");
        copy_vars(&v, &v, 0.5).expect("nothing to mix");
    }
    use crate::signal::Observation;

    /// A 12-channel observation whose every value is its channel's index.
    fn channel_index_observation() -> Observation {
        let plane = 13 * 24;
        Observation {
            data: (0..12).flat_map(|c| vec![c as f32; plane]).collect(),
            bins: 13,
            frames: 24,
            channels: 12,
            start_frame: 0,
        }
    }

    fn episode_of(gesture: Gesture, labels: Vec<Gesture>) -> Episode {
        let n = labels.len();
        Episode {
            id: format!("{gesture:?}"),
            gesture,
            ground_truth: None,
            points: 40 * n,
            observations: vec![channel_index_observation(); n],
            labels,
            window: 300,
            stride: 40,
        }
    }

    fn transition(label: Gesture) -> Transition {
        Transition {
            episode: 0,
            window: 0,
            action: 0,
            reward: 0.0,
            done: false,
            label,
        }
    }

    #[test]
    fn the_dqn_preset_keeps_table_2_but_the_learning_rate_and_the_discount() {
        let paper = Hyper::paper();
        let dqn = Hyper::preset("dqn").unwrap();
        // Table 2, as stated, but for the two settings the measurements single out.
        assert_eq!((dqn.learning_rate, dqn.gamma), (1e-3, 0.0));
        assert_eq!(
            (dqn.beta1, dqn.l2, dqn.batch),
            (paper.beta1, paper.l2, paper.batch)
        );
        assert_eq!(
            (dqn.tau, dqn.epsilon_decay),
            (paper.tau, paper.epsilon_decay)
        );
        assert_eq!((dqn.buffer, dqn.epsilon), (paper.buffer, paper.epsilon));
        assert_eq!((dqn.head, dqn.filters), (paper.head, paper.filters));
        assert_eq!(
            (paper.learning_rate, paper.gamma, paper.train_every),
            (0.07e-3, 0.99, 1)
        );
        assert_eq!(
            (dqn.recognition_reward, dqn.method, dqn.augment_shift),
            (paper.recognition_reward, Method::Dqn, 0)
        );
        // The paper preset keeps the paper's reading of what it leaves open.
        assert_eq!(paper.replay, Replay::Uniform);
        assert_eq!(paper.recognition_timing, RewardTiming::End);
        assert!(!paper.double_dqn && !paper.interleave_gestures);
        assert_eq!(paper.target_copy_every, 0);
        assert!(dqn.validate().is_ok());
    }

    #[test]
    fn interleaved_passes_take_the_gestures_in_turn() {
        let mut episodes = Vec::new();
        for g in Gesture::ALL {
            for _ in 0..3 {
                episodes.push(episode_of(g, vec![g; 2]));
            }
        }
        let mut rng = Rng::new(3);
        let order = pass_order(&episodes, true, &mut rng);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..episodes.len()).collect::<Vec<_>>(), "each once");
        for round in order.chunks(GESTURE_COUNT) {
            let mut seen: Vec<usize> = round.iter().map(|&i| episodes[i].gesture.index()).collect();
            seen.sort_unstable();
            assert_eq!(seen, (0..GESTURE_COUNT).collect::<Vec<_>>(), "{order:?}");
        }
        // Without interleaving, one shuffle: some round repeats a gesture.
        let plain = pass_order(&episodes, false, &mut rng);
        assert!(plain.chunks(GESTURE_COUNT).any(|round| {
            let mut g: Vec<usize> = round.iter().map(|&i| episodes[i].gesture.index()).collect();
            g.sort_unstable();
            g.dedup();
            g.len() < GESTURE_COUNT
        }));
    }

    #[test]
    fn balanced_replay_draws_the_buffers_labels_equally() {
        let mut buffer = vec![transition(Gesture::NoGesture); 50];
        buffer.extend(vec![transition(Gesture::Fist); 10]);
        let mut rng = Rng::new(4);
        let share = |replay| {
            let slots = draw_slots(&buffer, 6000, replay, &mut Rng::new(5));
            slots
                .iter()
                .filter(|&&s| buffer[s].label == Gesture::Fist)
                .count() as f64
                / 6000.0
        };
        let (balanced, uniform) = (share(Replay::Balanced), share(Replay::Uniform));
        assert!((balanced - 0.5).abs() < 0.03, "{balanced}");
        assert!((uniform - 10.0 / 60.0).abs() < 0.03, "{uniform}");
        assert!(draw_slots(&buffer, 3, Replay::Balanced, &mut rng)
            .iter()
            .all(|&s| s < buffer.len()));
    }

    #[test]
    fn a_spread_recognition_reward_pays_the_right_gesture_steps_still_held() {
        use Gesture::{Fist, NoGesture as R};
        let labels = vec![R, Fist, Fist, Fist, R];
        let e = episode_of(Fist, labels.clone());
        let actions = vec![R, Fist, Fist, Gesture::Open, R];
        let mut buffer: Vec<Transition> = (0..5)
            .map(|t| Transition {
                window: t,
                label: labels[t],
                ..transition(labels[t])
            })
            .collect();
        // Window 2's slot was overwritten by another episode: it is not paid.
        buffer[2].episode = 7;
        let slots = [0, 1, 2, 3, 4];
        let h = Hyper::paper();
        let paid = pay_spread(&mut buffer, &slots, 0, &e, &labels, &actions, &h);
        assert_eq!(paid, h.recognition_reward);
        let rewards: Vec<f32> = buffer.iter().map(|t| t.reward).collect();
        // Only window 1 (right on the gesture, still held) earns; rest windows and the wrong
        // action do not.
        assert_eq!(rewards, vec![0.0, 10.0, 0.0, 0.0, 0.0]);
        // A rest sample pays each of its right steps.
        let rest = episode_of(R, vec![R; 4]);
        let mut b: Vec<Transition> = (0..4)
            .map(|t| Transition {
                window: t,
                ..transition(R)
            })
            .collect();
        pay_spread(
            &mut b,
            &[0, 1, 2, 3],
            0,
            &rest,
            &[R; 4],
            &[R, R, Fist, R],
            &h,
        );
        let r: Vec<f32> = b.iter().map(|t| t.reward).collect();
        let third = 10.0f32 / 3.0;
        assert_eq!(r, vec![third, third, 0.0, third]);
    }

    #[test]
    fn rotation_shifts_emg_pods_and_leaves_imu() {
        let plane = 13 * 24;
        let o = channel_index_observation();
        let shifts = Augmentation {
            shifts: vec![1, -1],
            power_gains: Vec::new(),
        };
        let t = batch_tensor_augmented(&[&o, &o], &shifts).unwrap();
        let v = t.to_vec3::<f32>().ok();
        assert!(v.is_none(), "4-D tensor");
        let flat = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let at = |n: usize, c: usize| flat[(n * 12 + c) * plane];
        let f = |p: f32| (1.0 + 100.0 * p).ln();
        assert_eq!(at(0, 0), f(1.0)); // channel 0 takes pod 1
        assert_eq!(at(0, 7), f(0.0)); // channel 7 takes pod 0 (wraps)
        assert_eq!(at(1, 0), f(7.0)); // shift −1: channel 0 takes pod 7
        assert_eq!(at(0, 9), f(9.0)); // quaternion channels unshifted
        let mut rng = Rng::new(1);
        let s = random_shifts(1000, 1, &mut rng);
        assert!(s.iter().all(|v| (-1..=1).contains(v)) && s.contains(&-1) && s.contains(&1));
        assert!(random_shifts(10, 0, &mut rng).is_empty());
    }

    #[test]
    fn gain_augmentation_scales_emg_powers_after_the_shift() {
        let plane = 13 * 24;
        let o = channel_index_observation();
        let mut gains = [1.0f32; 8];
        gains[0] = 4.0;
        let aug = Augmentation {
            shifts: vec![1],
            power_gains: vec![gains],
        };
        let flat = batch_tensor_augmented(&[&o], &aug)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let f = |p: f32| (1.0 + 100.0 * p).ln();
        assert_eq!(flat[0], f(4.0 * 1.0)); // channel 0 takes pod 1, then gain 4
        assert_eq!(flat[plane], f(2.0)); // channel 1: pod 2, gain 1
        assert_eq!(flat[9 * plane], f(9.0)); // quaternion channels untouched
                                             // Log-normal gains of the asked σ (the power's log is twice the amplitude's).
        let mut rng = Rng::new(2);
        let a = Augmentation::random(2000, 0, 0.25, &mut rng);
        assert!(a.shifts.is_empty());
        let logs: Vec<f64> = a
            .power_gains
            .iter()
            .flatten()
            .map(|&g| f64::from(g).ln() / 2.0)
            .collect();
        let mean = logs.iter().sum::<f64>() / logs.len() as f64;
        let sd = (logs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
        assert!(mean.abs() < 0.01 && (sd - 0.25).abs() < 0.01, "{mean} {sd}");
        assert!(Augmentation::random(5, 0, 0.0, &mut rng)
            .power_gains
            .is_empty());
        assert!(Hyper {
            augment_gain: -0.1,
            ..Hyper::paper()
        }
        .validate()
        .is_err());
    }
}
