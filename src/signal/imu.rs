//! Bringing the 50 Hz IMU onto the 200 Hz EMG clock.
//!
//! The project holds (zero-order hold): each EMG frame carries the latest IMU sample taken at or
//! before it. Holding is causal, so the live console (which cannot see the next IMU sample) and
//! offline replay give the same frames; interpolation would need a sample from the future.

use serde::{Deserialize, Serialize};

/// One IMU reading of the armband, in physical units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuSample {
    /// Orientation quaternion (w, x, y, z), unit norm.
    pub quat: [f64; 4],
    /// Accelerometer in g (raw / 2048).
    pub accel_g: [f64; 3],
    /// Gyroscope in degrees per second (raw / 16).
    pub gyro_dps: [f64; 3],
}

/// The IMU sample index held at each of `emg_len` EMG frames, for recordings whose two streams
/// start together at index 0 (as EPN files do): frame `i` at time `i / emg_rate_hz` takes IMU
/// sample `floor(i · imu_rate_hz / emg_rate_hz)`, clamped to the last one.
///
/// Returns an empty vector when there is no IMU sample.
pub fn hold_imu_onto_emg(
    emg_len: usize,
    imu_len: usize,
    emg_rate_hz: f64,
    imu_rate_hz: f64,
) -> Vec<usize> {
    if imu_len == 0 {
        return Vec::new();
    }
    (0..emg_len)
        .map(|i| {
            let j = (i as f64 * imu_rate_hz / emg_rate_hz + 1e-9).floor() as usize;
            j.min(imu_len - 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_each_imu_sample_for_four_emg_frames() {
        let idx = hold_imu_onto_emg(10, 3, 200.0, 50.0);
        assert_eq!(idx, vec![0, 0, 0, 0, 1, 1, 1, 1, 2, 2]);
        assert!(hold_imu_onto_emg(10, 0, 200.0, 50.0).is_empty());
    }
}
