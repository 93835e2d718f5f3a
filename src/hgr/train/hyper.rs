//! The training settings: [`Method`], [`Hyper`] with its presets, how the DQN replays and rewards.

use super::*;

/// How to train (also `--method`, spelled as in profile.toml).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The paper's Deep Q-Network agent.
    Dqn,
    /// Cross-entropy on the window labels (baseline).
    #[value(help = "Cross-entropy on the window labels")]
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
    pub head: super::super::net::Head,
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
    /// ([`super::super::episode::onset_window_label`]), so the network learns to see a gesture before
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
    /// Threads each minibatch (a supervised step, a DQN update) is split over, each computing
    /// the forward and backward passes of its share of the windows, their gradients summed in
    /// order (1: one thread, as before). The sum is the minibatch's gradient up to float rounding, so the model is the
    /// same one but its bits depend on this number: it is kept with the other settings.
    #[serde(skip_serializing_if = "is_one")]
    pub threads: usize,
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

fn is_false(v: &bool) -> bool {
    !*v
}

/// How a DQN minibatch is drawn from the experience buffer (also `--replay`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Replay {
    /// Each transition drawn uniformly, with replacement (the paper's experience replay).
    #[default]
    #[value(help = "Uniformly, with replacement (the paper)")]
    Uniform,
    /// Each draw first picks one of the window labels held in the buffer uniformly, then one
    /// of its transitions: rest windows, most of any buffer, no longer fill most minibatches.
    #[value(help = "Each draw picks a window label the buffer holds, then one of its transitions")]
    Balanced,
}

impl Replay {
    fn is_uniform(&self) -> bool {
        *self == Replay::Uniform
    }
}

/// When the DQN's recognition reward (+`recognition_reward` for a recognised sample) is paid
/// (also `--recognition-timing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RewardTiming {
    /// On the episode's last step (the paper: "once an episode is over"), a window that is
    /// usually rest after the gesture.
    #[default]
    #[value(help = "On the episode's last step (the paper)")]
    End,
    /// Shared equally by the episode's steps whose action was right on the sample's gesture
    /// windows (every right step of a rest sample), still in the buffer when the episode ends:
    /// the same total, paid to the actions that earned it.
    #[value(help = "Shared by the steps that were right on the gesture's windows")]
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
            head: super::super::net::Head::Dense,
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
            threads: 1,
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
                head: super::super::net::Head::TimePooled,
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
            ("threads", self.threads),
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
