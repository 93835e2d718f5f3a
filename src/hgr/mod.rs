//! Hand gesture recognition: the CNN Q-network, its training (DQN as the paper states it, and a
//! supervised baseline), EPN's post-processing and evaluation, the streaming recognizer, the
//! onset decider that answers before it, and what the console adapts with (rotation,
//! recalibration, feedback learning). The offline experiments on EPN (cross-session
//! adaptation, the on-site split, the general model, the onset decider's figures) are a floor
//! above, in [`crate::study`].
//! Profiles (a trained model joined with the user's command settings) live a floor above, in
//! [`crate::profile`]; figures in [`crate::plot`].

pub mod adapt;
mod agent;
mod block;
pub mod check;
pub mod decider;
mod episode;
mod eval;
pub mod event_figures;
mod experiment;
pub mod feedback;
mod net;
pub mod onset;
mod ops;
mod recognizer;
mod roofline;
mod train;

pub use agent::{
    answer, best_index, log_softmax, q_values, sample_events, score, Answer, SampleEvent,
};
pub use episode::{window_label, Episode, LABEL_OVERLAP};
pub use eval::{
    equivalent_vector, evaluate, is_valid, mean_std, overlap_factor, post_process, runs,
    sample_class, Response, SampleResult, TimePoint, UserScore, RECOGNITION_THRESHOLD,
    STRICT_THRESHOLD,
};
pub use experiment::{
    channels_for, delays_of, episodes, event_delays, median_p90, replay_labels, train_and_score,
    train_and_score_checked, EventDelays, ReplayedSample, UserOutcome,
};
pub use net::{parameter_count, Head, NetConfig, QNetwork};
pub use ops::{
    force_portable_kernels, portable_kernels_forced, BiasRelu, ConvNhwc, Im2Col, MaxPool3,
    PORTABLE_KERNELS_ENV,
};
pub use recognizer::{GestureEvent, Recognizer, RecognizerConfig};
pub use roofline::{fma_kernels, fma_peak, training_flops, NetFlops, FMA_PEAK_OPS};
pub use train::{
    batch_tensor, batch_tensor_augmented, continue_training, copy_vars, dqn_updates, seed_weights,
    train, transform_observation, Augmentation, EpochStats, Hyper, Method, Replay, RewardTiming,
    TrainError, Trained, WeightAverage,
};
pub(crate) use train::{minibatch_gradients, vars_by_name};
