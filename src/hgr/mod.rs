//! Hand gesture recognition: the CNN Q-network, its training (DQN as the paper states it, and a
//! supervised baseline), EPN's post-processing and evaluation, the streaming recognizer, and
//! per-user profiles.

mod episode;
mod eval;
mod net;
mod ops;

pub use net::{parameter_count, NetConfig, QNetwork};
pub use ops::{Im2Col, MaxPool3};
pub use episode::{window_label, Episode, LABEL_OVERLAP};
pub use eval::{
    equivalent_vector, evaluate, is_valid, mean_std, overlap_factor, post_process, runs,
    sample_class, Response, SampleResult, TimePoint, UserScore, RECOGNITION_THRESHOLD,
    STRICT_THRESHOLD,
};
