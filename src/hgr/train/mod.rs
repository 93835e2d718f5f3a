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

mod batch;
mod dqn;
mod hyper;
mod parallel;
pub(crate) use parallel::minibatch_gradients;

pub use batch::{batch_tensor, batch_tensor_augmented, transform_observation, Augmentation};
pub use dqn::dqn_updates;
use dqn::*;
pub use hyper::{Hyper, Method, Replay, RewardTiming};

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
            let step = parallel::minibatch_gradients(net, varmap, &x, &labels, h.l2, h.threads)?;
            right += step.matching(&labels);
            loss_sum += step.loss;
            opt.step(&step.grads)?;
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
#[path = "tests.rs"]
mod tests;
