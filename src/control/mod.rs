//! From recognition to commands: PID loops, the per-platform gesture/IMU mappings, and the
//! safety watchdog that guards them (the `control` room of the design).
//!
//! The [`Commander`] is a pure state machine on the caller's clock (seconds, simulated or real):
//! every recognition output feeds its [`Watchdog`]; gesture events and forearm attitude go to the
//! platform's mapping; [`Commander::command`] gives the command to send now, which is the
//! platform's safe command whenever the watchdog has tripped. Nothing leaves unclamped.

pub mod attitude;
pub mod heli;
pub mod pid;
pub mod script;
pub mod ur5;

use crate::gesture::Gesture;
pub use attitude::{Attitude, ImuCalibration};
pub use heli::{HeliLimits, HeliMapper, HeliMapping, HeliMode, HeliSetpoint};
pub use pid::{Pid, PidGains};
use serde::{Deserialize, Serialize};

/// Watchdog settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogConfig {
    /// Longest time without a fresh recognition output before the safe command, seconds.
    pub timeout_s: f64,
    /// A recognition output with confidence below this trips the watchdog (0..1; the chance
    /// level of six gestures is 1/6).
    pub confidence_floor: f32,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        WatchdogConfig {
            timeout_s: 0.3,
            confidence_floor: 0.3,
        }
    }
}

/// What the watchdog says about the recognition stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyState {
    /// Fresh and confident: commands follow the operator.
    Active,
    /// No recognition output has arrived yet.
    NoInput,
    /// The last output is older than the timeout.
    Stale,
    /// The last output's confidence is below the floor.
    LowConfidence,
}

impl SafetyState {
    /// True when the platform must get its safe command.
    pub fn is_tripped(self) -> bool {
        self != SafetyState::Active
    }

    /// Short display name.
    pub fn label(self) -> &'static str {
        match self {
            SafetyState::Active => "ok",
            SafetyState::NoInput => "no input",
            SafetyState::Stale => "stale",
            SafetyState::LowConfidence => "low confidence",
        }
    }
}

/// Watches the recognition stream's freshness and confidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    /// Its settings.
    pub config: WatchdogConfig,
    last_output_s: Option<f64>,
    last_confidence: f32,
}

impl Watchdog {
    /// A watchdog that has seen nothing (tripped: [`SafetyState::NoInput`]).
    pub fn new(config: WatchdogConfig) -> Watchdog {
        Watchdog {
            config,
            last_output_s: None,
            last_confidence: 0.0,
        }
    }

    /// One recognition output at `t_s` with its confidence (0..1). A non-finite confidence
    /// counts as zero.
    pub fn feed(&mut self, t_s: f64, confidence: f32) {
        self.last_output_s = Some(t_s);
        self.last_confidence = if confidence.is_finite() {
            confidence
        } else {
            0.0
        };
    }

    /// The state at `now_s`.
    pub fn state(&self, now_s: f64) -> SafetyState {
        match self.last_output_s {
            None => SafetyState::NoInput,
            Some(t) if (now_s - t).is_nan() || now_s - t > self.config.timeout_s => {
                SafetyState::Stale
            }
            Some(_) if self.last_confidence < self.config.confidence_floor => {
                SafetyState::LowConfidence
            }
            Some(_) => SafetyState::Active,
        }
    }
}

/// A platform's command mapping, as the [`Commander`] drives it.
pub trait Mapping {
    /// What the platform is sent.
    type Command: Copy + PartialEq + std::fmt::Debug;
    /// Apply one recognised gesture.
    fn on_gesture(&mut self, gesture: Gesture);
    /// Apply the forearm's attitude (and, for platforms that need it, fresh telemetry).
    fn on_attitude(&mut self, attitude: Attitude);
    /// The command that holds the current state (clamped).
    fn current(&self) -> Self::Command;
    /// Switch to the platform's safe state and return its command; later gestures start from
    /// there.
    fn make_safe(&mut self) -> Self::Command;
}

/// The helicopter's mapping, with the measured travel it follows in IMU mode.
#[derive(Debug, Clone, PartialEq)]
pub struct HeliCommands {
    /// Gestures and attitude → setpoint.
    pub mapper: HeliMapper,
    /// Latest measured travel (from telemetry), degrees.
    pub measured_travel_deg: f64,
}

impl Mapping for HeliCommands {
    type Command = HeliSetpoint;
    fn on_gesture(&mut self, gesture: Gesture) {
        self.mapper.on_gesture(gesture);
    }
    fn on_attitude(&mut self, attitude: Attitude) {
        self.mapper.on_attitude(attitude, self.measured_travel_deg);
    }
    fn current(&self) -> HeliSetpoint {
        self.mapper.setpoint()
    }
    fn make_safe(&mut self) -> HeliSetpoint {
        let safe = self.mapper.setpoint().safe(&self.mapper.limits);
        self.mapper.set(safe);
        self.mapper.setpoint()
    }
}

/// Recognition → platform command, behind the watchdog.
#[derive(Debug, Clone)]
pub struct Commander<M: Mapping> {
    /// The platform's mapping.
    pub mapping: M,
    /// The freshness/confidence guard.
    pub watchdog: Watchdog,
    was_tripped: bool,
}

impl<M: Mapping> Commander<M> {
    /// A commander whose watchdog has seen nothing yet (so it starts safe).
    pub fn new(mapping: M, watchdog: WatchdogConfig) -> Commander<M> {
        let mut mapping = mapping;
        mapping.make_safe();
        Commander {
            mapping,
            watchdog: Watchdog::new(watchdog),
            was_tripped: true,
        }
    }

    /// One recognition output (a window's prediction) at `t_s` with its confidence.
    pub fn on_output(&mut self, t_s: f64, confidence: f32) {
        self.watchdog.feed(t_s, confidence);
    }

    /// A recognised gesture at `t_s`; ignored while the watchdog is tripped.
    pub fn on_gesture(&mut self, t_s: f64, gesture: Gesture) {
        if !self.watchdog.state(t_s).is_tripped() {
            self.mapping.on_gesture(gesture);
        }
    }

    /// The forearm's attitude at `t_s`; ignored while the watchdog is tripped.
    pub fn on_attitude(&mut self, t_s: f64, attitude: Attitude) {
        if !self.watchdog.state(t_s).is_tripped() {
            self.mapping.on_attitude(attitude);
        }
    }

    /// The command to send at `now_s` and the watchdog's state: the safe command while
    /// tripped (the mapping is moved to its safe state on the trip, so recovery resumes from
    /// there), the mapping's command otherwise.
    pub fn command(&mut self, now_s: f64) -> (M::Command, SafetyState) {
        let state = self.watchdog.state(now_s);
        let tripped = state.is_tripped();
        let command = if tripped && !self.was_tripped {
            self.mapping.make_safe()
        } else {
            self.mapping.current()
        };
        self.was_tripped = tripped;
        (command, state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heli() -> Commander<HeliCommands> {
        Commander::new(
            HeliCommands {
                mapper: HeliMapper::new(HeliMapping::default(), HeliLimits::default()),
                measured_travel_deg: 0.0,
            },
            WatchdogConfig::default(),
        )
    }

    #[test]
    fn watchdog_states() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        assert_eq!(w.state(0.0), SafetyState::NoInput);
        w.feed(1.0, 0.9);
        assert_eq!(w.state(1.29), SafetyState::Active);
        assert_eq!(w.state(1.31), SafetyState::Stale);
        assert_eq!(w.state(f64::NAN), SafetyState::Stale);
        w.feed(1.4, 0.1);
        assert_eq!(w.state(1.4), SafetyState::LowConfidence);
        w.feed(1.5, f32::NAN);
        assert_eq!(w.state(1.5), SafetyState::LowConfidence);
    }

    #[test]
    fn stale_recognition_brings_the_safe_command_within_the_timeout() {
        let mut c = heli();
        c.on_output(0.0, 0.9);
        c.on_gesture(0.0, Gesture::Open);
        c.on_gesture(0.0, Gesture::Open);
        c.on_gesture(0.0, Gesture::WaveOut);
        let (cmd, state) = c.command(0.1);
        assert_eq!(state, SafetyState::Active);
        assert_eq!((cmd.elevation_deg, cmd.travel_deg), (10.0, 30.0));
        // Outputs stop at t = 0: at every tick after 0.3 s the command is the safe one.
        for k in 1..100 {
            let t = 0.3 + k as f64 * 0.01;
            let (cmd, state) = c.command(t);
            assert!(state.is_tripped());
            assert_eq!(cmd.elevation_deg, 0.0, "t = {t}");
            assert_eq!(cmd.travel_deg, 30.0, "travel is held");
        }
        // Gestures while tripped are ignored; recovery resumes from the safe hold.
        c.on_gesture(2.0, Gesture::Open);
        c.on_output(2.0, 0.9);
        let (cmd, state) = c.command(2.0);
        assert_eq!((cmd.elevation_deg, state), (0.0, SafetyState::Active));
        c.on_gesture(2.0, Gesture::Open);
        assert_eq!(c.command(2.0).0.elevation_deg, 5.0);
    }

    #[test]
    fn low_confidence_trips_and_imu_mode_falls_back_to_cascade() {
        let mut c = heli();
        c.on_output(0.0, 0.9);
        c.on_gesture(0.0, Gesture::Fist);
        assert_eq!(c.command(0.0).0.mode, HeliMode::Imu);
        c.on_output(0.1, 0.05);
        let (cmd, state) = c.command(0.1);
        assert_eq!(state, SafetyState::LowConfidence);
        assert_eq!(cmd.mode, HeliMode::Gesture);
        assert_eq!(cmd.pitch_deg, 0.0);
    }

    #[test]
    fn starts_safe_before_any_output() {
        let mut c = heli();
        c.on_gesture(0.0, Gesture::Open);
        let (cmd, state) = c.command(0.0);
        assert_eq!(state, SafetyState::NoInput);
        assert_eq!(cmd.elevation_deg, 0.0);
    }
}
