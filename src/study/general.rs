//! A general model: one network trained over many users' training samples, each user first
//! turned to one canonical pod order by their own waveOut pattern, so a new user is brought into
//! that frame by one sync take.
//!
//! **The canonical frame** ([`canonical_frame`]): a Procrustes-style mean of the users' sync
//! patterns. Start from the first user's pattern; turn every user onto it with
//! [`estimate_rotation`]; average the turned patterns into the new reference; repeat until no
//! user's turn changes (at most [`CANONICAL_ROUNDS`] rounds). The mean is stored in the general
//! profile as its `[sync]` reference.
//!
//! **Streaming** ([`GeneralTrainer`]): the users never sit in memory together. Each pass takes
//! the users in an order shuffled from the seed and the pass, in blocks of
//! [`GeneralSettings::mix_users`]: a block's users are loaded one at a time, turned to the
//! canonical frame, featurized and their windows put into the block's buffer; the buffer is
//! shuffled (windows of a few users mixed in every minibatch), trained on (cross-entropy, the
//! supervised method) and dropped. So memory holds one block's windows. A checkpoint (the
//! weights, the optimiser's moments, the running weight average and [`GeneralState`]) can be
//! taken at any block boundary; everything random is drawn from the seed, the pass and the
//! block, so a run resumed from a checkpoint continues exactly as the uninterrupted run would.
//! The optimiser is plain Adam written out here (candle's keeps its moments private, and a
//! resumed run needs them).

use crate::gesture::Gesture;
use crate::hgr::adapt::{estimate_rotation, reference_from, Rotation, SyncError, SyncReference};
use crate::hgr::{
    batch_tensor_augmented, minibatch_gradients, seed_weights, vars_by_name, Augmentation, Episode,
    Hyper, Method, NetConfig, QNetwork, TrainError,
};
use crate::rng::Rng;
use crate::session::{EpnUser, Split};
use crate::signal::{ChannelSet, Featurizer, FeaturizerConfig, Observation, EMG_CHANNELS};
use candle_core::Tensor;
use candle_nn::VarMap;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Most rounds of the canonical mean (each: turn every user onto the mean, average again). Two
/// or three settle it: after the first the mean changes only where a user's turn changed.
pub const CANONICAL_ROUNDS: usize = 3;

/// The channels a general model is trained on: the eight EMG pods only. The quaternion is not
/// turned with the pods (a turned armband turns the IMU's frame too, and each user holds the
/// forearm their own way), so it would carry each user's own frame into the shared network.
pub const GENERAL_CHANNELS: ChannelSet = ChannelSet::Emg;

/// The canonical pod order of a set of users.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CanonicalFrame {
    /// The canonical waveOut reference (unit length; `takes` = the users averaged into it).
    pub reference: SyncReference,
    /// Each user's turn onto the reference, in input order.
    pub rotations: Vec<Rotation>,
    /// Rounds run until no turn changed (or [`CANONICAL_ROUNDS`]).
    pub rounds: usize,
}

fn unit(v: [f32; EMG_CHANNELS]) -> [f32; EMG_CHANNELS] {
    let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.map(|x| x / norm)
}

/// The canonical frame of users given by their unit waveOut patterns (one per user, e.g.
/// [`user_pattern`]): the Procrustes-style mean described in the module docs. `allow_reversed`
/// also lets a user's pod order be reversed. Errors when no pattern is given.
pub fn canonical_frame(
    patterns: &[[f32; EMG_CHANNELS]],
    allow_reversed: bool,
) -> Result<CanonicalFrame, SyncError> {
    let first = patterns
        .first()
        .ok_or(SyncError::NoTake(Gesture::WaveOut.name()))?;
    let mut reference = SyncReference {
        gesture: Gesture::WaveOut,
        pattern: unit(*first),
        takes: 1,
    };
    let mut rotations: Vec<Rotation> = Vec::new();
    let mut rounds = 0;
    for _ in 0..CANONICAL_ROUNDS {
        rounds += 1;
        let turns = patterns
            .iter()
            .map(|p| estimate_rotation(&reference, &[*p], allow_reversed).map(|e| e.rotation))
            .collect::<Result<Vec<_>, _>>()?;
        let mut mean = [0f32; EMG_CHANNELS];
        for (p, r) in patterns.iter().zip(&turns) {
            for (m, v) in mean.iter_mut().zip(r.apply(p)) {
                *m += v;
            }
        }
        reference = SyncReference {
            gesture: Gesture::WaveOut,
            pattern: unit(mean),
            takes: patterns.len(),
        };
        let settled = turns == rotations;
        rotations = turns;
        if settled {
            break;
        }
    }
    Ok(CanonicalFrame {
        reference,
        rotations,
        rounds,
    })
}

/// A user's waveOut pattern from their training samples (the mean of their waveOut takes'
/// patterns, as a per-user profile stores it).
pub fn user_pattern(user: &EpnUser) -> Result<[f32; EMG_CHANNELS], SyncError> {
    let training: Vec<_> = user.split(Split::Training).collect();
    Ok(reference_from(&training, Gesture::WaveOut)?.pattern)
}

/// How a general model streams its users.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeneralSettings {
    /// Users whose windows are shuffled together (the shuffle buffer holds this many users).
    pub mix_users: usize,
    /// A checkpoint is offered at the first block boundary after this many users since the
    /// last one (and at the end of every pass).
    pub checkpoint_every: usize,
    /// Stop (with a checkpoint) after this many users in this run: a long run split over
    /// sittings, continued with a resume.
    pub stop_after: Option<usize>,
}

impl Default for GeneralSettings {
    fn default() -> Self {
        GeneralSettings {
            mix_users: 3,
            checkpoint_every: 4,
            stop_after: None,
        }
    }
}

/// Where a general training run stands: what a checkpoint's `state.json` holds beside the
/// tensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneralState {
    /// Completed passes (0-based pass in progress).
    pub pass: usize,
    /// Users done in the pass in progress (a block boundary).
    pub position: usize,
    /// The run's seed (the training settings' seed).
    pub seed: u64,
    /// Optimiser steps taken.
    pub steps: u64,
    /// Users trained on, by the name the caller gave (file paths), in input order.
    pub users: Vec<String>,
    /// The canonical frame (its rotations in `users` order).
    pub frame: CanonicalFrame,
    /// The training settings.
    pub hyper: Hyper,
    /// The streaming settings the blocks were cut by (a resume must cut them the same).
    pub mix_users: usize,
    /// Passes whose end weights are in the running average.
    pub averaged: usize,
    /// Per finished pass: mean loss and window accuracy.
    pub passes: Vec<PassStats>,
    /// The pass in progress's sums so far.
    pub running: PassSums,
}

/// Sums over the blocks of a pass so far.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PassSums {
    /// Summed minibatch losses.
    pub loss: f64,
    /// Minibatches.
    pub batches: usize,
    /// Windows labelled right.
    pub right: usize,
    /// Windows.
    pub windows: usize,
}

/// One pass's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PassStats {
    /// 1-based pass.
    pub pass: usize,
    /// Mean cross-entropy over the pass's minibatches.
    pub loss: f64,
    /// Fraction of the pass's training windows the network labelled right (as it trained).
    pub window_accuracy: f64,
    /// Windows trained on.
    pub windows: usize,
}

/// What the trainer reports after each user it loads.
#[derive(Debug, Clone, PartialEq)]
pub struct UserProgress {
    /// 0-based pass.
    pub pass: usize,
    /// Passes in all.
    pub passes: usize,
    /// Users done in this pass (this one included).
    pub done: usize,
    /// Users in a pass.
    pub users: usize,
    /// The user just loaded (the caller's name for it).
    pub user: String,
    /// Mean loss of the block finished with this user, when it finished one.
    pub block_loss: Option<f64>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd {
    /// Every pass done: the weights are the model.
    Finished,
    /// Stopped by [`GeneralSettings::stop_after`], a checkpoint taken.
    Stopped,
}

/// A checkpoint: the state and the tensors (weights `w.*`, Adam moments `m.*` / `v.*`, the
/// running average `a.*`).
pub struct Checkpoint {
    /// Where the run stands.
    pub state: GeneralState,
    /// Every tensor the run needs to go on, by name.
    pub tensors: HashMap<String, Tensor>,
}

/// Plain Adam (β1, β2, ε = 1e-8, no decoupled decay: the L2 is in the loss), as candle's
/// `AdamW` with weight decay 0 computes it, with its moments in the open for checkpoints.
struct Adam {
    lr: f64,
    beta1: f64,
    beta2: f64,
    step: u64,
    m: HashMap<String, Tensor>,
    v: HashMap<String, Tensor>,
}

impl Adam {
    fn step(
        &mut self,
        varmap: &VarMap,
        grads: &candle_core::backprop::GradStore,
    ) -> candle_core::Result<()> {
        self.step += 1;
        let t = self.step as i32;
        let scale_m = 1.0 / (1.0 - self.beta1.powi(t));
        let scale_v = 1.0 / (1.0 - self.beta2.powi(t));
        for (name, var) in vars_by_name(varmap)? {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let m = match self.m.get(&name) {
                Some(m) => ((m * self.beta1)? + (g * (1.0 - self.beta1))?)?,
                None => (g * (1.0 - self.beta1))?,
            };
            let v = match self.v.get(&name) {
                Some(v) => ((v * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?,
                None => (g.sqr()? * (1.0 - self.beta2))?,
            };
            let adjusted = ((&m * scale_m)? / ((&v * scale_v)?.sqrt()? + 1e-8)?)?;
            var.set(&(var.as_tensor() - (adjusted * self.lr)?)?)?;
            self.m.insert(name.clone(), m);
            self.v.insert(name.clone(), v);
        }
        Ok(())
    }
}

/// The window stream's generator for one block of one pass: a fixed function of the seed, the
/// pass and the block, so a resumed run draws what the uninterrupted one drew.
fn block_rng(seed: u64, pass: usize, block: usize) -> Rng {
    Rng::new(
        seed ^ 0x6E4E_7A11
            ^ (pass as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (block as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    )
}

/// The users' order in a pass.
pub fn pass_order(seed: u64, pass: usize, users: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..users).collect();
    order.shuffle(&mut Rng::new(
        seed ^ 0x0DE7 ^ (pass as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    ));
    order
}

/// One general network in training.
pub struct GeneralTrainer {
    /// The network.
    pub net: QNetwork,
    /// Its weights.
    pub varmap: VarMap,
    /// Where the run stands.
    pub state: GeneralState,
    adam: Adam,
    average: HashMap<String, Tensor>,
    featurizer: Featurizer,
}

/// The featurizer of a general model (the paper's windows on [`GENERAL_CHANNELS`]).
pub fn general_featurizer() -> Result<Featurizer, TrainError> {
    Featurizer::new(FeaturizerConfig {
        channels: GENERAL_CHANNELS,
        ..FeaturizerConfig::default()
    })
    .map_err(|e| TrainError::Setting(e.to_string()))
}

impl GeneralTrainer {
    /// A fresh run over `users` (their names, in input order) in `frame`, weights seeded from
    /// `hyper.seed`. Only the supervised method streams (a DQN's replay buffer refers to whole
    /// episodes it would have to keep).
    pub fn new(
        hyper: Hyper,
        users: Vec<String>,
        frame: CanonicalFrame,
        mix_users: usize,
    ) -> Result<GeneralTrainer, TrainError> {
        hyper.validate().map_err(TrainError::Setting)?;
        if hyper.method != Method::Supervised {
            return Err(TrainError::Setting(
                "a general model trains with the supervised method only (--method supervised)"
                    .into(),
            ));
        }
        if users.len() != frame.rotations.len() || users.is_empty() {
            return Err(TrainError::Data(format!(
                "{} users but {} rotations in the canonical frame",
                users.len(),
                frame.rotations.len()
            )));
        }
        let config = Self::net_config(&hyper);
        let (net, varmap) = QNetwork::fresh(config)?;
        seed_weights(&varmap, hyper.seed)?;
        let state = GeneralState {
            pass: 0,
            position: 0,
            seed: hyper.seed,
            steps: 0,
            users,
            frame,
            hyper,
            mix_users: mix_users.max(1),
            averaged: 0,
            passes: Vec::new(),
            running: PassSums::default(),
        };
        Ok(GeneralTrainer {
            net,
            varmap,
            adam: Self::adam(&hyper, 0),
            average: HashMap::new(),
            featurizer: general_featurizer()?,
            state,
        })
    }

    fn net_config(h: &Hyper) -> NetConfig {
        h.net_config(GENERAL_CHANNELS.count())
    }

    fn adam(h: &Hyper, step: u64) -> Adam {
        Adam {
            lr: h.learning_rate,
            beta1: h.beta1,
            beta2: h.beta2,
            step,
            m: HashMap::new(),
            v: HashMap::new(),
        }
    }

    /// The run as it stands, to save and resume from.
    pub fn checkpoint(&self) -> Result<Checkpoint, TrainError> {
        let mut tensors = HashMap::new();
        {
            for (name, var) in vars_by_name(&self.varmap)? {
                tensors.insert(format!("w.{name}"), var.as_tensor().copy()?);
            }
        }
        for (prefix, map) in [
            ("m", &self.adam.m),
            ("v", &self.adam.v),
            ("a", &self.average),
        ] {
            for (name, t) in map {
                tensors.insert(format!("{prefix}.{name}"), t.clone());
            }
        }
        Ok(Checkpoint {
            state: self.state.clone(),
            tensors,
        })
    }

    /// A run continued from a checkpoint. Errors when its tensors do not fit the network its
    /// settings describe.
    pub fn resume(c: Checkpoint) -> Result<GeneralTrainer, TrainError> {
        let h = c.state.hyper;
        let config = Self::net_config(&h);
        let (net, varmap) = QNetwork::fresh(config)?;
        let mut adam = Self::adam(&h, c.state.steps);
        let mut average = HashMap::new();
        {
            let data = varmap
                .data()
                .lock()
                .map_err(|_| TrainError::Data("varmap poisoned".into()))?;
            for (name, var) in data.iter() {
                let t = c.tensors.get(&format!("w.{name}")).ok_or_else(|| {
                    TrainError::Data(format!("the checkpoint has no weights {name}"))
                })?;
                if t.dims() != var.dims() {
                    return Err(TrainError::Data(format!(
                        "the checkpoint's {name} is {:?}, the network's {:?}",
                        t.dims(),
                        var.dims()
                    )));
                }
                var.set(t)?;
            }
            for (key, t) in &c.tensors {
                let Some((prefix, name)) = key.split_once('.') else {
                    continue;
                };
                if !data.contains_key(name) {
                    continue;
                }
                match prefix {
                    "m" => adam.m.insert(name.to_string(), t.clone()),
                    "v" => adam.v.insert(name.to_string(), t.clone()),
                    "a" => average.insert(name.to_string(), t.clone()),
                    _ => None,
                };
            }
        }
        Ok(GeneralTrainer {
            net,
            varmap,
            adam,
            average,
            featurizer: general_featurizer()?,
            state: c.state,
        })
    }

    /// Passes whose end weights are averaged into the model (the settings' `average_last`,
    /// never more than half the passes, as per-user training).
    fn averaged_passes(&self) -> usize {
        let h = &self.state.hyper;
        let k = h.average_last.min(h.epochs / 2);
        if k > 1 {
            k
        } else {
            0
        }
    }

    /// Whether every pass is done.
    pub fn finished(&self) -> bool {
        self.state.pass >= self.state.hyper.epochs
    }

    /// Trains on until every pass is done or `settings.stop_after` users were loaded. `load`
    /// gives user `i` (input order); `progress` hears of every user; `save` is handed a
    /// checkpoint every `settings.checkpoint_every` users (at block boundaries), at every
    /// pass's end and on a stop. At the end the model's weights are in `varmap` (the average
    /// of the last passes when the settings ask for one).
    pub fn run(
        &mut self,
        settings: &GeneralSettings,
        mut load: impl FnMut(usize) -> Result<EpnUser, TrainError>,
        mut progress: impl FnMut(&UserProgress),
        mut save: impl FnMut(&Checkpoint) -> Result<(), TrainError>,
    ) -> Result<RunEnd, TrainError> {
        let n = self.state.users.len();
        let mix = self.state.mix_users;
        let mut loaded = 0usize;
        let mut since_checkpoint = 0usize;
        while !self.finished() {
            let pass = self.state.pass;
            let order = pass_order(self.state.seed, pass, n);
            while self.state.position < n {
                let block = self.state.position / mix;
                let members = &order[self.state.position..(self.state.position + mix).min(n)];
                let mut windows: Vec<(Observation, Gesture)> = Vec::new();
                let mut names = Vec::new();
                for &u in members {
                    let user = load(u)?;
                    let r = self.state.frame.rotations[u];
                    for s in user.split(Split::Training) {
                        if let Some(e) =
                            Episode::from_sample(&r.apply_sample(s), &mut self.featurizer)
                        {
                            windows.extend(e.observations.into_iter().zip(e.labels));
                        }
                    }
                    names.push(self.state.users[u].clone());
                }
                let mut rng = block_rng(self.state.seed, pass, block);
                windows.shuffle(&mut rng);
                let (loss, batches, right) = self.train_block(&windows, &mut rng)?;
                let sums = &mut self.state.running;
                sums.loss += loss;
                sums.batches += batches;
                sums.right += right;
                sums.windows += windows.len();
                drop(windows);
                self.state.position += members.len();
                loaded += members.len();
                since_checkpoint += members.len();
                let block_loss = Some(loss / batches.max(1) as f64);
                let last = names.len();
                for (k, user) in names.into_iter().enumerate() {
                    progress(&UserProgress {
                        pass,
                        passes: self.state.hyper.epochs,
                        done: self.state.position - last + k + 1,
                        users: n,
                        user,
                        block_loss: if k + 1 == last { block_loss } else { None },
                    });
                }
                let stop = settings.stop_after.is_some_and(|s| loaded >= s);
                if self.state.position >= n {
                    self.end_pass()?;
                }
                if stop || self.state.position == 0 || since_checkpoint >= settings.checkpoint_every
                {
                    save(&self.checkpoint()?)?;
                    since_checkpoint = 0;
                }
                if stop && !self.finished() {
                    return Ok(RunEnd::Stopped);
                }
                if self.state.position == 0 {
                    break;
                }
            }
        }
        if !self.average.is_empty() {
            for (name, var) in vars_by_name(&self.varmap)? {
                if let Some(a) = self.average.get(&name) {
                    var.set(a)?;
                }
            }
        }
        Ok(RunEnd::Finished)
    }

    fn end_pass(&mut self) -> Result<(), TrainError> {
        let sums = std::mem::take(&mut self.state.running);
        self.state.passes.push(PassStats {
            pass: self.state.pass + 1,
            loss: sums.loss / sums.batches.max(1) as f64,
            window_accuracy: sums.right as f64 / sums.windows.max(1) as f64,
            windows: sums.windows,
        });
        let k = self.averaged_passes();
        if k > 0 && self.state.pass + k >= self.state.hyper.epochs {
            // Running mean: the n-th pass's weights enter with weight 1/n.
            self.state.averaged += 1;
            let w = 1.0 / self.state.averaged as f64;
            for (name, var) in vars_by_name(&self.varmap)? {
                let now = var.as_tensor();
                let next = match self.average.get(&name) {
                    Some(a) => ((a * (1.0 - w))? + (now * w)?)?,
                    None => now.copy()?,
                };
                self.average.insert(name, next);
            }
        }
        self.state.pass += 1;
        self.state.position = 0;
        Ok(())
    }

    /// Minibatches over one block's shuffled windows: (summed loss, batches, right labels).
    fn train_block(
        &mut self,
        windows: &[(Observation, Gesture)],
        rng: &mut Rng,
    ) -> Result<(f64, usize, usize), TrainError> {
        let h = self.state.hyper;
        let (mut loss_sum, mut batches, mut right) = (0.0, 0usize, 0usize);
        for chunk in windows.chunks(h.batch) {
            let obs: Vec<&Observation> = chunk.iter().map(|(o, _)| o).collect();
            let labels: Vec<u32> = chunk.iter().map(|(_, g)| g.index() as u32).collect();
            let aug = Augmentation::random(obs.len(), h.augment_shift, h.augment_gain, rng);
            let x = batch_tensor_augmented(&obs, &aug)?;
            let step = minibatch_gradients(&self.net, &self.varmap, &x, &labels, h.l2, h.threads)?;
            right += step.matching(&labels);
            loss_sum += step.loss;
            self.adam.step(&self.varmap, &step.grads)?;
            self.state.steps = self.adam.step;
            batches += 1;
        }
        Ok((loss_sum, batches, right))
    }
}

#[cfg(test)]
#[path = "general_tests.rs"]
mod tests;
