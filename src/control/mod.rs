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
///
/// Freshness is judged on **data time**: the time the data behind an output arrived (for a
/// window, its newest frame's arrival on the caller's clock), not the time the output happens
/// to be processed. After a stall of the caller's loop, queued outputs are as old as their data,
/// and [`Watchdog::is_fresh`] says which of them may still be acted on.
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

    /// One recognition output whose data arrived at `t_s` (seconds, the caller's clock), with
    /// its confidence (0..1). Outputs are fed in order; a non-finite confidence counts as zero.
    pub fn feed(&mut self, t_s: f64, confidence: f32) {
        self.last_output_s = Some(t_s);
        self.last_confidence = if confidence.is_finite() {
            confidence
        } else {
            0.0
        };
    }

    /// Whether data that arrived at `data_s` may still be acted on at `now_s` (both seconds on
    /// the caller's clock): its age is at most the timeout. NaN times are never fresh; data
    /// stamped after `now_s` (clock jitter) counts as fresh.
    pub fn is_fresh(&self, data_s: f64, now_s: f64) -> bool {
        now_s - data_s <= self.config.timeout_s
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

/// A platform's command mapping, as the [`Commander`] drives it. Clone: a correction puts
/// back the mapping as it was before the event it replaces ([`Commander::on_corrected_gesture`]).
pub trait Mapping: Clone {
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
    /// Latest measured travel (from telemetry), degrees: where the travel comes to rest.
    pub measured_travel_deg: f64,
    /// Whether `measured_travel_deg` is measured (telemetry has come), not the start's 0.
    pub travel_known: bool,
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
    /// The safe form, its travel held where the body comes to rest (when that is measured):
    /// not the travel target a gesture set, which a moving helicopter would go on flying to.
    fn make_safe(&mut self) -> HeliSetpoint {
        let mut at = self.mapper.setpoint();
        if self.travel_known && self.measured_travel_deg.is_finite() {
            at.travel_deg = self.measured_travel_deg;
        }
        let safe = at.safe(&self.mapper.limits);
        self.mapper.set(safe);
        self.mapper.setpoint()
    }
}

/// Data the [`Commander`] dropped because it was older than the watchdog's timeout when it was
/// processed (a stall of the caller's loop queued it): counted so the screen can say so.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StaleCounts {
    /// Recognition outputs (windows) that were stale when processed.
    pub windows: u64,
    /// Gesture events dropped because their window was stale (never applied).
    pub gestures: u64,
    /// Forearm attitudes (IMU samples) dropped because they were stale.
    pub attitudes: u64,
}

impl StaleCounts {
    /// Everything dropped, all kinds together.
    pub fn total(&self) -> u64 {
        self.windows + self.gestures + self.attitudes
    }
}

/// Recognition → platform command, behind the watchdog.
#[derive(Debug, Clone)]
pub struct Commander<M: Mapping> {
    /// The platform's mapping.
    pub mapping: M,
    /// The freshness/confidence guard.
    pub watchdog: Watchdog,
    /// What was dropped for being stale ([`Commander::on_window`],
    /// [`Commander::on_window_gesture`], [`Commander::on_attitude_from`]).
    pub stale: StaleCounts,
    was_tripped: bool,
    /// The mapping before the last gesture event it applied, and the command that event left:
    /// what a correction of that event restores, while nothing else has changed the command.
    undo: Option<(M, M::Command)>,
}

impl<M: Mapping> Commander<M> {
    /// A commander whose watchdog has seen nothing yet (so it starts safe).
    pub fn new(mapping: M, watchdog: WatchdogConfig) -> Commander<M> {
        let mut mapping = mapping;
        mapping.make_safe();
        Commander {
            mapping,
            watchdog: Watchdog::new(watchdog),
            stale: StaleCounts::default(),
            was_tripped: true,
            undo: None,
        }
    }

    /// One recognition output (a window's prediction) with its confidence: `t_s` is its data
    /// time (seconds: when the window's newest frame arrived), which the watchdog's freshness
    /// is measured from. A caller that also knows the time it processes the output uses
    /// [`Commander::on_window`], which counts stale ones.
    pub fn on_output(&mut self, t_s: f64, confidence: f32) {
        self.watchdog.feed(t_s, confidence);
    }

    /// One window's output whose newest frame arrived at `data_s`, processed at `now_s` (both
    /// seconds, the caller's clock): fed to the watchdog by its data time. Returns whether it is
    /// fresh (age within the watchdog's timeout); a stale one is counted in
    /// [`Commander::stale`] and its gesture, if any, must go to
    /// [`Commander::on_window_gesture`], which drops it.
    pub fn on_window(&mut self, data_s: f64, now_s: f64, confidence: f32) -> bool {
        self.on_output(data_s, confidence);
        let fresh = self.watchdog.is_fresh(data_s, now_s);
        if !fresh {
            self.stale.windows += 1;
        }
        fresh
    }

    /// A recognised gesture at `t_s`; ignored while the watchdog is tripped.
    pub fn on_gesture(&mut self, t_s: f64, gesture: Gesture) {
        if !self.watchdog.state(t_s).is_tripped() {
            self.mapping.on_gesture(gesture);
        }
    }

    /// A gesture event fired by the window whose newest frame arrived at `data_s`, processed at
    /// `now_s` (seconds, the caller's clock). Applied only when that window is fresh at `now_s`
    /// and the watchdog is active then; a stale one is dropped and counted. Returns whether it
    /// reached the mapping.
    pub fn on_window_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool {
        if !self.watchdog.is_fresh(data_s, now_s) {
            self.stale.gestures += 1;
            return false;
        }
        if self.watchdog.state(now_s).is_tripped() {
            return false;
        }
        let before = self.mapping.clone();
        self.mapping.on_gesture(gesture);
        self.undo = Some((before, self.mapping.current()));
        true
    }

    /// A gesture event that replaces the last one (the network correcting the onset decider,
    /// [`crate::hgr::GestureEvent::corrects`]), as [`Commander::on_window_gesture`] judges it:
    /// the mapping goes back to where it was before the replaced event, if its command is
    /// still the one that event left (nothing else moved it since: no attitude, no safe state,
    /// no other gesture), and the gesture is applied. Returns whether it reached the mapping.
    pub fn on_corrected_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool {
        if !self.watchdog.is_fresh(data_s, now_s) || self.watchdog.state(now_s).is_tripped() {
            return self.on_window_gesture(data_s, now_s, gesture);
        }
        if let Some((before, left)) = self.undo.take() {
            if self.mapping.current() == left {
                self.mapping = before;
            }
        }
        self.on_window_gesture(data_s, now_s, gesture)
    }

    /// Forgets what a correction would restore (the mapping was moved otherwise: the safe
    /// state, the hold, an arming).
    pub fn forget_undo(&mut self) {
        self.undo = None;
    }

    /// The forearm's attitude at `t_s`; ignored while the watchdog is tripped.
    pub fn on_attitude(&mut self, t_s: f64, attitude: Attitude) {
        if !self.watchdog.state(t_s).is_tripped() {
            self.mapping.on_attitude(attitude);
        }
    }

    /// The forearm's attitude from an IMU sample that arrived at `data_s`, processed at `now_s`
    /// (seconds, the caller's clock): applied only when the sample is fresh at `now_s` and the
    /// watchdog is active then; a stale one is dropped and counted. Returns whether it reached
    /// the mapping.
    pub fn on_attitude_from(&mut self, data_s: f64, now_s: f64, attitude: Attitude) -> bool {
        if !self.watchdog.is_fresh(data_s, now_s) {
            self.stale.attitudes += 1;
            return false;
        }
        if self.watchdog.state(now_s).is_tripped() {
            return false;
        }
        self.mapping.on_attitude(attitude);
        true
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
                travel_known: false,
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
    fn windows_are_judged_by_their_data_time_not_when_they_are_processed() {
        let mut c = heli();
        assert!(c.on_window(0.0, 0.0, 0.9));
        // The caller's loop stalled: at t = 2.0 it processes windows whose data arrived at
        // 0.2 … 2.0. Those older than 0.3 s are stale; their gestures never reach the mapping.
        for k in 1..=10 {
            let data = 0.2 * k as f64;
            let fresh = c.on_window(data, 2.0, 0.9);
            assert_eq!(fresh, 2.0 - data <= 0.3, "window at {data}");
            assert_eq!(c.on_window_gesture(data, 2.0, Gesture::Open), fresh);
            assert_eq!(
                c.on_attitude_from(data, 2.0, Attitude::default()),
                fresh,
                "attitude at {data}"
            );
        }
        assert_eq!(
            c.stale,
            StaleCounts {
                windows: 8,
                gestures: 8,
                attitudes: 8
            }
        );
        assert_eq!(c.stale.total(), 24);
        let (cmd, state) = c.command(2.0);
        assert_eq!(state, SafetyState::Active);
        assert_eq!(cmd.elevation_deg, 10.0, "the two fresh Opens only");
        // The newest output is 0.31 s old at 2.31: stale, safe command.
        assert_eq!(c.command(2.31).1, SafetyState::Stale);
        assert!(!c.watchdog.is_fresh(f64::NAN, 1.0));
        assert!(
            c.watchdog.is_fresh(1.1, 1.0),
            "jitter ahead of the clock is fresh"
        );
    }

    #[test]
    fn a_correction_undoes_the_event_it_replaces_while_nothing_else_moved_it() {
        let mut c = heli();
        assert!(c.on_window(0.0, 0.0, 0.9));
        // The decider's pinch, then the network's open correcting it: as the open alone.
        assert!(c.on_window_gesture(0.0, 0.0, Gesture::Pinch));
        assert!(c.on_corrected_gesture(0.0, 0.0, Gesture::Open));
        let mut alone = heli();
        assert!(alone.on_window(0.0, 0.0, 0.9));
        assert!(alone.on_window_gesture(0.0, 0.0, Gesture::Open));
        assert_eq!(c.mapping.current(), alone.mapping.current());
        // A correction replaces the last event, whichever it was: the open once.
        assert!(c.on_corrected_gesture(0.0, 0.0, Gesture::Open));
        assert_eq!(c.mapping.current(), alone.mapping.current());
        // A plain event after it is one more step.
        assert!(c.on_window_gesture(0.0, 0.0, Gesture::Open));
        assert_eq!(c.mapping.current().elevation_deg, 10.0);
        // Something moved the mapping between (the safe state): nothing is undone.
        let mut moved = heli();
        assert!(moved.on_window(0.0, 0.0, 0.9));
        assert!(moved.on_window_gesture(0.0, 0.0, Gesture::WaveIn));
        moved.mapping.make_safe();
        let safe = moved.mapping.current();
        assert!(moved.on_corrected_gesture(0.0, 0.0, Gesture::Open));
        let mut expected = moved.mapping.clone();
        expected.make_safe();
        expected.on_gesture(Gesture::Open);
        assert_ne!(safe, expected.current());
        assert_eq!(moved.mapping.current(), expected.current());
        // Forgotten (an arming): the correction is a plain event.
        let mut armed = heli();
        assert!(armed.on_window(0.0, 0.0, 0.9));
        assert!(armed.on_window_gesture(0.0, 0.0, Gesture::Open));
        armed.forget_undo();
        assert!(armed.on_corrected_gesture(0.0, 0.0, Gesture::Open));
        assert_eq!(armed.mapping.current().elevation_deg, 10.0);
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
