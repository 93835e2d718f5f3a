//! The Featurizer: frames in, observations out.
//!
//! Per channel: rectify (|x|), the causal Butterworth low-pass (state carried across pushes),
//! then every `stride` frames, once `window` frames have been seen, the power spectrogram of the
//! last `window` filtered points. The same struct serves training, evaluation and the live
//! console.

use super::filter::{butterworth_lowpass_sos, FilterSpec, SosBank};
use super::spectrogram::{SpectrogramConfig, SpectrogramPlan};
use super::{Frame, SignalError, EMG_CHANNELS, FRAME_CHANNELS};
use serde::{Deserialize, Serialize};

/// Which channels of a frame feed the observation (also `features --channels`, spelled as in
/// profile.toml).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ChannelSet {
    /// 8 EMG + 4 quaternion channels, as the paper (12 channels).
    #[default]
    #[value(help = "8 EMG + 4 quaternion channels (the paper)")]
    EmgImu,
    /// The 8 EMG channels only, for profiles trained on data without IMU.
    #[value(help = "8 EMG channels only")]
    Emg,
}

impl ChannelSet {
    /// Number of channels in the observation: 12 or 8.
    pub fn count(self) -> usize {
        match self {
            ChannelSet::EmgImu => FRAME_CHANNELS,
            ChannelSet::Emg => EMG_CHANNELS,
        }
    }
}

/// What to do at the end of a finite recording (offline use only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Padding {
    /// Only windows fully inside the recording: `floor((N − W)/stride) + 1` of them. Live use
    /// behaves like this.
    #[default]
    None,
    /// EPN's DQN code: `ceil(N / stride)` windows, the stream continued with zero frames past
    /// the end (the filter rings down through the padding as it would on a real stream).
    Zero,
}

/// Every setting of the pipeline, with the paper's values as the default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeaturizerConfig {
    /// Window length W in frames (paper: 300).
    pub window: usize,
    /// Stride between windows in frames (paper: 40).
    pub stride: usize,
    /// The low-pass applied after rectification (paper: 4th order, 15 Hz, fs 200 Hz).
    pub filter: FilterSpec,
    /// Spectrogram geometry (paper: 24-point Hamming, hop 12, bins 0..=12 Hz).
    pub spectrogram: SpectrogramConfig,
    /// Channels used (paper: all 12).
    pub channels: ChannelSet,
}

impl Default for FeaturizerConfig {
    fn default() -> Self {
        FeaturizerConfig {
            window: 300,
            stride: 40,
            filter: FilterSpec::PAPER,
            spectrogram: SpectrogramConfig::default(),
            channels: ChannelSet::EmgImu,
        }
    }
}

impl FeaturizerConfig {
    /// Shape of an observation as (frequency bins, time frames, channels): (13, 24, 12) by default.
    pub fn observation_shape(&self) -> (usize, usize, usize) {
        (
            self.spectrogram.bins,
            self.spectrogram.frames(self.window),
            self.channels.count(),
        )
    }

    /// Windows a recording of `len` frames yields under `padding`.
    pub fn windows_in(&self, len: usize, padding: Padding) -> usize {
        if self.stride == 0 {
            return 0; // not a valid configuration; Featurizer::new refuses it
        }
        match padding {
            Padding::None if len >= self.window => (len - self.window) / self.stride + 1,
            Padding::None => 0,
            Padding::Zero => len.div_ceil(self.stride),
        }
    }
}

/// The tensor made from one window: the power spectrogram of every channel.
///
/// Logical shape 13 × 24 × C (frequency × time × channel). Memory layout is channel-major,
/// `data[(c · bins + f) · frames + t]`, i.e. C × 13 × 24 in row-major order, which is the
/// NCHW layout candle's convolutions take with the channels as input planes.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Powers in channel-major order (see the type's docs).
    pub data: Vec<f32>,
    /// Frequency bins (13).
    pub bins: usize,
    /// Time frames (24).
    pub frames: usize,
    /// Channels (12 or 8).
    pub channels: usize,
    /// Index (0-based, in frames since the stream began) of the window's first frame.
    pub start_frame: u64,
}

impl Observation {
    /// The power at frequency bin `f`, time frame `t`, channel `c`.
    pub fn at(&self, f: usize, t: usize, c: usize) -> f32 {
        self.data[(c * self.bins + f) * self.frames + t]
    }

    /// Index (0-based) of the window's last frame.
    pub fn end_frame(&self, window: usize) -> u64 {
        self.start_frame + window as u64 - 1
    }
}

/// Streaming featurizer: push frames, get an [`Observation`] every `stride` frames once the
/// first `window` frames have arrived.
#[derive(Debug, Clone)]
pub struct Featurizer {
    config: FeaturizerConfig,
    plan: SpectrogramPlan,
    filters: SosBank,
    /// Scratch: one frame's channel values.
    values: Vec<f64>,
    /// Filtered history, frame-major ring: `ring[i * channels + c]` (one contiguous write per
    /// frame; the gather into per-channel windows happens once per observation).
    ring: Vec<f64>,
    /// Next write position in each ring.
    head: usize,
    /// Frames pushed since the start (or the last reset).
    seen: u64,
    /// Frames still to push before the next observation is due (a countdown, so the hot path
    /// has no division).
    until_due: usize,
    /// Scratch: one channel's window, oldest first.
    scratch: Vec<f64>,
}

impl Featurizer {
    /// A featurizer at rest (filters at zero state, no history).
    pub fn new(config: FeaturizerConfig) -> Result<Featurizer, SignalError> {
        if config.window == 0 || config.stride == 0 {
            return Err(SignalError::InvalidWindow(format!(
                "window {} and stride {} must both be at least 1",
                config.window, config.stride
            )));
        }
        let plan = SpectrogramPlan::new(config.spectrogram, config.window)?;
        let sections = butterworth_lowpass_sos(config.filter)?;
        let channels = config.channels.count();
        Ok(Featurizer {
            config,
            plan,
            filters: SosBank::new(sections, channels),
            values: vec![0.0; channels],
            ring: vec![0.0; channels * config.window],
            head: 0,
            seen: 0,
            until_due: config.window,
            scratch: vec![0.0; config.window],
        })
    }

    /// The configuration in force.
    pub fn config(&self) -> &FeaturizerConfig {
        &self.config
    }

    /// Frames pushed since construction or the last [`reset`](Featurizer::reset).
    pub fn frames_seen(&self) -> u64 {
        self.seen
    }

    /// Back to rest: filters at zero state, history forgotten.
    pub fn reset(&mut self) {
        self.filters.reset();
        self.ring.iter_mut().for_each(|v| *v = 0.0);
        self.head = 0;
        self.seen = 0;
        self.until_due = self.config.window;
    }

    /// Pushes one frame; returns the observation of the window ending at this frame when one is
    /// due (every `stride` frames after the first `window`).
    pub fn push(&mut self, frame: &Frame) -> Option<Observation> {
        let all = frame.channels();
        let w = self.config.window;
        for (v, x) in self.values.iter_mut().zip(all) {
            *v = f64::from(x).abs();
        }
        self.filters.push(&mut self.values);
        let n = self.values.len();
        self.ring[self.head * n..(self.head + 1) * n].copy_from_slice(&self.values);
        self.head += 1;
        if self.head == w {
            self.head = 0;
        }
        self.seen += 1;
        self.until_due -= 1;
        if self.until_due == 0 {
            self.until_due = self.config.stride;
            Some(self.observe())
        } else {
            None
        }
    }

    /// Pushes many frames, collecting every observation that falls due.
    pub fn push_all<'a>(
        &mut self,
        frames: impl IntoIterator<Item = &'a Frame>,
    ) -> Vec<Observation> {
        frames.into_iter().filter_map(|f| self.push(f)).collect()
    }

    /// Featurizes a whole finite recording from rest (the filter starts at its first frame).
    /// Resets the featurizer first.
    pub fn featurize_recording(&mut self, frames: &[Frame], padding: Padding) -> Vec<Observation> {
        self.reset();
        let want = self.config.windows_in(frames.len(), padding);
        let mut out = self.push_all(frames);
        let silent = Frame {
            imu_present: frames.last().is_some_and(|f| f.imu_present),
            ..Frame::default()
        };
        while out.len() < want {
            if let Some(o) = self.push(&silent) {
                out.push(o);
            }
        }
        out.truncate(want);
        out
    }

    fn observe(&mut self) -> Observation {
        let w = self.config.window;
        let (bins, frames, channels) = self.config.observation_shape();
        let per_channel = bins * frames;
        let mut data = vec![0.0f32; channels * per_channel];
        for c in 0..channels {
            // The ring's oldest frame sits at `head` (it was about to be overwritten).
            for (i, x) in self.scratch.iter_mut().enumerate() {
                let slot = if self.head + i < w {
                    self.head + i
                } else {
                    self.head + i - w
                };
                *x = self.ring[slot * channels + c];
            }
            self.plan.power_into(
                &self.scratch,
                &mut data[c * per_channel..(c + 1) * per_channel],
            );
        }
        Observation {
            data,
            bins,
            frames,
            channels,
            start_frame: self.seen - w as u64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(n: usize) -> Vec<Frame> {
        (0..n)
            .map(|i| Frame {
                emg: std::array::from_fn(|c| (((i * (c + 3)) % 17) as f32 - 8.0) / 128.0),
                quat: [1.0, 0.0, 0.0, 0.0],
                imu_present: true,
            })
            .collect()
    }

    #[test]
    fn window_counts_follow_the_padding_rule() {
        let cfg = FeaturizerConfig::default();
        assert_eq!(cfg.windows_in(1000, Padding::None), 18);
        assert_eq!(cfg.windows_in(1000, Padding::Zero), 25);
        assert_eq!(cfg.windows_in(299, Padding::None), 0);
        assert_eq!(cfg.observation_shape(), (13, 24, 12));
        let mut f = Featurizer::new(cfg).unwrap();
        let obs = f.featurize_recording(&frames(1000), Padding::Zero);
        assert_eq!(obs.len(), 25);
        assert_eq!(obs[0].start_frame, 0);
        assert_eq!(obs[24].start_frame, 960);
        assert_eq!(obs[0].data.len(), 13 * 24 * 12);
    }

    #[test]
    fn chunked_pushes_equal_one_stream() {
        let fr = frames(900);
        let mut a = Featurizer::new(FeaturizerConfig::default()).unwrap();
        let whole = a.push_all(&fr);
        let mut b = Featurizer::new(FeaturizerConfig::default()).unwrap();
        let mut parts = Vec::new();
        for chunk in fr.chunks(13) {
            parts.extend(b.push_all(chunk));
        }
        assert_eq!(whole, parts);
        assert_eq!(whole.len(), 16);
    }

    #[test]
    fn emg_only_profiles_get_eight_channels() {
        let cfg = FeaturizerConfig {
            channels: ChannelSet::Emg,
            ..FeaturizerConfig::default()
        };
        let mut f = Featurizer::new(cfg).unwrap();
        let obs = f.featurize_recording(&frames(300), Padding::None);
        assert_eq!(obs.len(), 1);
        assert_eq!(obs[0].channels, 8);
        assert_eq!(obs[0].data.len(), 13 * 24 * 8);
    }

    #[test]
    fn zero_stride_is_an_error() {
        let cfg = FeaturizerConfig {
            stride: 0,
            ..FeaturizerConfig::default()
        };
        assert!(Featurizer::new(cfg).is_err());
    }
}
