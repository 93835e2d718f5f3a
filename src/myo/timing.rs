//! Time on the host side of the link: frame times from notification arrivals, and a monitor of
//! the measured rates and of gaps.
//!
//! The armband sends no sequence number and no timestamp, so the host's arrival time is the only
//! clock: both frames of an EMG notification arrive together, the first is given the arrival time
//! less 5 ms (one frame at 200 Hz) and the second the arrival time. Loss is inferred from timing:
//! over a continuous stretch of streaming, 200 frames per second are expected, and what did not
//! arrive was lost.

use serde::Serialize;
use std::collections::VecDeque;

use super::protocol::EMG_FRAME_SPACING_S;

/// Gives the two frames of each EMG notification their times, never decreasing.
#[derive(Debug, Clone, Default)]
pub struct FrameClock {
    last_s: Option<f64>,
}

impl FrameClock {
    /// A clock with no frame yet.
    pub fn new() -> FrameClock {
        FrameClock::default()
    }

    /// Times (seconds) of the two frames of a notification that arrived at `arrival_s`:
    /// `arrival − 5 ms` and `arrival`, each held at or after the previous frame's time so that
    /// frames stay in arrival order even when notifications bunch up.
    pub fn stamp(&mut self, arrival_s: f64) -> [f64; 2] {
        let floor = self.last_s.unwrap_or(f64::NEG_INFINITY);
        let first = (arrival_s - EMG_FRAME_SPACING_S).max(floor);
        let second = arrival_s.max(first);
        self.last_s = Some(second);
        [first, second]
    }
}

/// What the monitor measured, for the status line and the session file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct RateReport {
    /// EMG frames per second over the last window.
    pub emg_hz: f64,
    /// IMU samples per second over the last window.
    pub imu_hz: f64,
    /// EMG frames received in total.
    pub emg_frames: u64,
    /// IMU samples received in total.
    pub imu_samples: u64,
    /// Pauses between EMG notifications longer than the gap threshold while connected.
    pub gaps: u64,
    /// The longest pause between EMG notifications while connected, seconds.
    pub longest_gap_s: f64,
    /// EMG frames that should have arrived while connected but did not (estimated from timing).
    pub lost_frames: u64,
    /// Notifications dropped as duplicates of the one before on the same characteristic.
    pub duplicates: u64,
    /// Notifications that could not be decoded (wrong length).
    pub malformed: u64,
}

/// Measures EMG and IMU rates over a sliding window, counts gaps and estimates lost frames.
#[derive(Debug, Clone)]
pub struct RateMonitor {
    window_s: f64,
    gap_threshold_s: f64,
    emg_rate_hz: f64,
    emg: VecDeque<(f64, u32)>,
    imu: VecDeque<f64>,
    stretch_start_s: Option<f64>,
    stretch_first_s: Option<f64>,
    stretch_last_s: Option<f64>,
    stretch_frames: u64,
    lost_before: u64,
    report: RateReport,
}

impl RateMonitor {
    /// A monitor over a `window_s` sliding window (2 s in the console), counting a gap when EMG
    /// notifications pause longer than `gap_threshold_s` (0.05 s: five notification periods),
    /// expecting `emg_rate_hz` frames per second (200).
    pub fn new(window_s: f64, gap_threshold_s: f64, emg_rate_hz: f64) -> RateMonitor {
        RateMonitor {
            window_s,
            gap_threshold_s,
            emg_rate_hz,
            emg: VecDeque::new(),
            imu: VecDeque::new(),
            stretch_start_s: None,
            stretch_first_s: None,
            stretch_last_s: None,
            stretch_frames: 0,
            lost_before: 0,
            report: RateReport::default(),
        }
    }

    /// Streaming (re)started at `t_s`: a new continuous stretch begins; the time disconnected
    /// is neither a gap nor loss.
    pub fn start_stretch(&mut self, t_s: f64) {
        self.lost_before = self.report.lost_frames;
        self.stretch_start_s = Some(t_s);
        self.stretch_first_s = None;
        self.stretch_last_s = None;
        self.stretch_frames = 0;
    }

    /// Streaming stopped (disconnect): the stretch ends.
    pub fn end_stretch(&mut self) {
        self.stretch_start_s = None;
        self.stretch_first_s = None;
        self.stretch_last_s = None;
    }

    /// An EMG notification of `frames` frames arrived at `t_s`.
    pub fn on_emg(&mut self, t_s: f64, frames: u32) {
        self.emg.push_back((t_s, frames));
        self.report.emg_frames += u64::from(frames);
        if self.stretch_start_s.is_none() {
            self.start_stretch(t_s);
        }
        if let Some(last) = self.stretch_last_s {
            let gap = t_s - last;
            if gap > self.gap_threshold_s {
                self.report.gaps += 1;
            }
            self.report.longest_gap_s = self.report.longest_gap_s.max(gap);
        }
        if self.stretch_first_s.is_none() {
            self.stretch_first_s = Some(t_s);
        }
        self.stretch_last_s = Some(t_s);
        self.stretch_frames += u64::from(frames);
        if let Some(first) = self.stretch_first_s {
            // The first notification carries 2 frames ending at `first`; from there on one frame
            // per period.
            let expected = ((t_s - first) * self.emg_rate_hz).round() as i64 + 2;
            let lost = (expected - self.stretch_frames as i64).max(0) as u64;
            self.report.lost_frames = self.lost_before + lost;
        }
    }

    /// An IMU sample arrived at `t_s`.
    pub fn on_imu(&mut self, t_s: f64) {
        self.imu.push_back(t_s);
        self.report.imu_samples += 1;
    }

    /// A notification was dropped as a duplicate.
    pub fn on_duplicate(&mut self) {
        self.report.duplicates += 1;
    }

    /// A notification could not be decoded.
    pub fn on_malformed(&mut self) {
        self.report.malformed += 1;
    }

    /// The figures as of `now_s`.
    pub fn report(&mut self, now_s: f64) -> RateReport {
        let from = now_s - self.window_s;
        while self.emg.front().is_some_and(|(t, _)| *t <= from) {
            self.emg.pop_front();
        }
        while self.imu.front().is_some_and(|t| *t <= from) {
            self.imu.pop_front();
        }
        // While data flows: frames after the window's first notification over the time from
        // it to the last (independent of where the report falls between two notifications).
        // When it has stopped: what the window holds over the window, falling to zero.
        let span = match self.stretch_start_s {
            Some(s) => (now_s - s).clamp(0.0, self.window_s),
            None => self.window_s,
        };
        let flowing =
            |last: Option<f64>| last.is_some_and(|t| now_s - t <= 2.0 * self.gap_threshold_s);
        let emg_hz = match (self.emg.front(), self.emg.back()) {
            (Some(&(t0, n0)), Some(&(t1, _))) if t1 > t0 && flowing(Some(t1)) => {
                let frames: u32 = self.emg.iter().map(|(_, n)| n).sum();
                f64::from(frames - n0) / (t1 - t0)
            }
            _ if span > 0.0 => f64::from(self.emg.iter().map(|(_, n)| n).sum::<u32>()) / span,
            _ => 0.0,
        };
        let imu_hz = match (self.imu.front(), self.imu.back()) {
            (Some(&t0), Some(&t1)) if t1 > t0 && now_s - t1 <= 0.1 => {
                (self.imu.len() - 1) as f64 / (t1 - t0)
            }
            _ if span > 0.0 => self.imu.len() as f64 / span,
            _ => 0.0,
        };
        self.report.emg_hz = emg_hz;
        self.report.imu_hz = imu_hz;
        self.report
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_frames_per_notification_five_ms_apart_never_backwards() {
        let mut c = FrameClock::new();
        assert_eq!(c.stamp(1.0), [0.995, 1.0]);
        // A notification bunched 2 ms after the last one: its first frame is held at 1.0.
        assert_eq!(c.stamp(1.002), [1.0, 1.002]);
        let [a, b] = c.stamp(1.012);
        assert!((a - 1.007).abs() < 1e-12 && b == 1.012);
    }

    #[test]
    fn steady_stream_measures_200_and_50_hz_with_no_loss() {
        let mut m = RateMonitor::new(2.0, 0.05, 200.0);
        m.start_stretch(0.0);
        for k in 1..=1000 {
            let t = k as f64 * 0.01;
            m.on_emg(t, 2);
            if k % 2 == 0 {
                m.on_imu(t);
            }
        }
        let r = m.report(10.0);
        assert!((r.emg_hz - 200.0).abs() < 1e-9, "{}", r.emg_hz);
        assert!((r.imu_hz - 50.0).abs() < 1e-9, "{}", r.imu_hz);
        assert_eq!((r.gaps, r.lost_frames), (0, 0));
        assert_eq!(r.emg_frames, 2000);
    }

    #[test]
    fn a_silent_half_second_is_one_gap_and_a_hundred_lost_frames() {
        let mut m = RateMonitor::new(2.0, 0.05, 200.0);
        m.start_stretch(0.0);
        let mut t = 0.0;
        for k in 0..300 {
            t += if k == 150 { 0.51 } else { 0.01 };
            m.on_emg(t, 2);
        }
        let r = m.report(t);
        assert_eq!(r.gaps, 1);
        assert_eq!(r.lost_frames, 100);
        assert!((r.longest_gap_s - 0.51).abs() < 1e-9);
        // A disconnect ends the stretch: the time away is not counted as loss.
        m.end_stretch();
        m.on_emg(t + 10.0, 2);
        m.on_emg(t + 10.01, 2);
        assert_eq!(m.report(t + 10.01).lost_frames, 100);
    }
}
