//! The signal pipeline of the paper: frames, IMU alignment, rectification, the causal
//! Butterworth low-pass, sliding windows and per-channel spectrograms, joined in a [`Featurizer`].
//!
//! Everything here is pure and synchronous: frames go in, observations come out. Training,
//! evaluation and the live console all use the same [`Featurizer`], so numbers measured offline
//! hold online.

mod featurizer;
mod filter;
mod imu;
mod spectrogram;

pub use featurizer::{ChannelSet, Featurizer, FeaturizerConfig, Observation, Padding};
pub use filter::{butterworth_lowpass_sos, Biquad, FilterSpec, SosBank, SosFilter};
pub use imu::{hold_imu_onto_emg, ImuSample};
pub(crate) use spectrogram::has_avx2_fma;
pub use spectrogram::{force_portable_kernels, portable_kernels_forced, PORTABLE_KERNELS_ENV};
pub use spectrogram::{
    hamming_symmetric, power_spectrogram, power_spectrogram_fft, SpectrogramConfig, SpectrogramPlan,
};

/// EMG sampling rate of the Myo armband, in Hz. Frames are on this clock.
pub const EMG_RATE_HZ: f64 = 200.0;
/// IMU sampling rate of the Myo armband, in Hz, before it is held onto the EMG clock.
pub const IMU_RATE_HZ: f64 = 50.0;
/// EMG pods on the armband.
pub const EMG_CHANNELS: usize = 8;
/// Channels of a full frame: 8 EMG + the orientation quaternion (w, x, y, z).
pub const FRAME_CHANNELS: usize = 12;

/// One 200 Hz instant of the armband: 8 EMG channels and the orientation quaternion.
///
/// EMG is the pod's int8 reading divided by 128 (EPN's scaling), so it lies in [-1, 1).
/// The quaternion (w, x, y, z) is the latest 50 Hz IMU sample held onto this instant
/// (zero-order hold: causal, so live and replay agree; see [`hold_imu_onto_emg`]).
/// `imu_present` is false for recordings without IMU: the quaternion is then all zero, and
/// that absence stays visible rather than being faked.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Frame {
    /// EMG, raw/128, channel 1..8 of the armband in pod order.
    pub emg: [f32; EMG_CHANNELS],
    /// Orientation quaternion (w, x, y, z), unit norm when present, zero when absent.
    pub quat: [f32; 4],
    /// Whether `quat` came from a real IMU sample.
    pub imu_present: bool,
}

impl Frame {
    /// A frame from raw int8 EMG readings (as they come off the armband), with no IMU.
    pub fn from_raw_emg(raw: [i8; EMG_CHANNELS]) -> Frame {
        Frame {
            emg: raw.map(|v| f32::from(v) / 128.0),
            quat: [0.0; 4],
            imu_present: false,
        }
    }

    /// The EMG back as the armband's raw int8 readings (the inverse of [`Frame::from_raw_emg`];
    /// values off the 1/128 grid are rounded, out-of-range ones saturate).
    pub fn raw_emg(&self) -> [i8; EMG_CHANNELS] {
        self.emg.map(raw_of)
    }

    /// The 12 channel values in pipeline order: EMG 1..8, then w, x, y, z.
    pub fn channels(&self) -> [f32; FRAME_CHANNELS] {
        let mut out = [0.0; FRAME_CHANNELS];
        out[..EMG_CHANNELS].copy_from_slice(&self.emg);
        out[EMG_CHANNELS..].copy_from_slice(&self.quat);
        out
    }
}

/// Errors of the signal pipeline: only configuration can be wrong here, data cannot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignalError {
    /// A filter specification that has no stable digital realisation.
    #[error("invalid filter: {0}")]
    InvalidFilter(String),
    /// A window/spectrogram geometry that does not fit together.
    #[error("invalid window configuration: {0}")]
    InvalidWindow(String),
}

/// One EMG value (raw/128) back to the int8 reading, rounded and saturated.
pub fn raw_of(v: f32) -> i8 {
    (v * 128.0).round().clamp(-128.0, 127.0) as i8
}
