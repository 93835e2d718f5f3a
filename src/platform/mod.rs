//! What the gestures drive: the helicopter (simulated, or real over an XBee radio) and the
//! simulated UR5 (the `platform` room of the design), behind one [`Platform`] trait the flight
//! loop holds as a `Box<dyn Platform>`, and one [`registry`] of the kinds there are.
//!
//! **Each platform owns its driving.** The helicopter takes a [`HeliSetpoint`], the UR5's
//! painting mapper integrates motion on its own clock and holds state (gun, presets) a
//! helicopter setpoint cannot express; so no command type is shared. Each platform holds its
//! own [`Commander`] (mapping + watchdog) built from the profile's [`PlatformSettings`], and
//! recognition reaches it through one face, [`Steer`], judged on data time. The flight loop
//! only says when it is armed ([`Drive`]) and asks for the safe command
//! ([`Platform::make_safe_now`]); what a gesture means is the platform's.
//!
//! **Adding a platform**: its folder under `platform/` (a type implementing [`Platform`] and a
//! `static` [`PlatformEntry`] naming it and building it) and one line in
//! [`registry::SHIPPED`]. The command line's `--platform` values, the scripts' `platform`
//! directive, the console's platform key and its words come from the registry; a platform the
//! console has no view of its own for shows its [`PlatformStatus::readings`].

pub mod heli;
pub mod link;
pub mod protocol;
pub mod ur5;
pub mod xbee;

pub mod registry;

use crate::control::ur5::Ur5Mapping;
use crate::control::{
    Attitude, Commander, HeliCommands, HeliMapping, HeliMode, HeliSetpoint, ImuCalibration,
    Mapping, SafetyState, StaleCounts,
};
use crate::gesture::Gesture;
use heli::HeliTelemetry;
use link::LinkStatus;

/// The object-safe face of a [`Commander`] over any mapping, as the console feeds it: windows,
/// their gesture events and forearm attitudes, each judged by its data time (see
/// [`Commander::on_window`]).
pub trait Steer {
    /// A window's output whose data arrived at `data_s`, processed at `now_s` (seconds, the
    /// console's clock); returns whether it is fresh.
    fn on_window(&mut self, data_s: f64, now_s: f64, confidence: f32) -> bool;
    /// A gesture event of that window; returns whether it reached the mapping.
    fn on_window_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool;
    /// A gesture event that corrects the last one ([`Commander::on_corrected_gesture`]).
    fn on_corrected_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool;
    /// Forgets what a correction would restore ([`Commander::forget_undo`]).
    fn forget_undo(&mut self);
    /// The forearm's attitude from an IMU sample that arrived at `data_s`; returns whether it
    /// reached the mapping.
    fn on_attitude_from(&mut self, data_s: f64, now_s: f64, attitude: Attitude) -> bool;
    /// The watchdog's state at `now_s`.
    fn safety(&self, now_s: f64) -> SafetyState;
    /// Whether data that arrived at `data_s` is still fresh at `now_s` (the watchdog's rule).
    fn is_fresh(&self, data_s: f64, now_s: f64) -> bool;
    /// The confidence below which the watchdog trips (0..1).
    fn confidence_floor(&self) -> f32;
    /// Move the mapping to its safe state (later gestures start from there).
    fn make_safe(&mut self);
    /// What it dropped for being stale, since it was built.
    fn stale(&self) -> StaleCounts;
    /// The watchdog's age limit for data, seconds.
    fn timeout_s(&self) -> f64;
}

impl<M: Mapping> Steer for Commander<M> {
    fn on_window(&mut self, data_s: f64, now_s: f64, confidence: f32) -> bool {
        Commander::on_window(self, data_s, now_s, confidence)
    }
    fn on_window_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool {
        Commander::on_window_gesture(self, data_s, now_s, gesture)
    }
    fn on_corrected_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool {
        Commander::on_corrected_gesture(self, data_s, now_s, gesture)
    }
    fn forget_undo(&mut self) {
        Commander::forget_undo(self)
    }
    fn on_attitude_from(&mut self, data_s: f64, now_s: f64, attitude: Attitude) -> bool {
        Commander::on_attitude_from(self, data_s, now_s, attitude)
    }
    fn safety(&self, now_s: f64) -> SafetyState {
        self.watchdog.state(now_s)
    }
    fn is_fresh(&self, data_s: f64, now_s: f64) -> bool {
        self.watchdog.is_fresh(data_s, now_s)
    }
    fn confidence_floor(&self) -> f32 {
        self.watchdog.config.confidence_floor
    }
    fn make_safe(&mut self) {
        Commander::forget_undo(self);
        self.mapping.make_safe();
    }
    fn stale(&self) -> StaleCounts {
        self.stale
    }
    fn timeout_s(&self) -> f64 {
        self.watchdog.config.timeout_s
    }
}

pub use registry::{PlatformEntry, PlatformKind, Registry};

/// The profile's command settings, which a platform builds its Commander from: the
/// helicopter's steps and gains, the UR5's, and the forearm's neutral pose and range
/// (defaults where the profile has none).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlatformSettings {
    /// The helicopter's mapping.
    pub heli: HeliMapping,
    /// The UR5's mapping.
    pub ur5: Ur5Mapping,
    /// The forearm's calibrated neutral pose and range (None: the first attitude seen).
    pub imu: Option<ImuCalibration>,
}

/// How the flight loop drives the platform for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The console's clock now (the data time of this tick), seconds.
    pub now_s: f64,
    /// Seconds since the last tick.
    pub dt_s: f64,
    /// Setpoints may leave.
    pub armed: bool,
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The watchdog's state of the Commander that drives the platform.
    pub safety: SafetyState,
    /// The helicopter setpoint handed over this tick (None: nothing, or not a helicopter).
    pub handed: Option<HeliSetpoint>,
}

/// A helicopter's side of the view: its telemetry, the setpoint in force and its Commander.
#[derive(Debug, Clone, Copy)]
pub struct HeliView<'a> {
    /// Latest telemetry (None: none yet).
    pub telemetry: Option<HeliTelemetry>,
    /// The setpoint in force at the last tick: the last one handed over while it is fresh
    /// (within the board's hold), else the simulated board's hold (None: nothing in force).
    pub in_force: Option<HeliSetpoint>,
    /// The last setpoint handed over and when (console seconds; None: none yet).
    pub last_handed: Option<(f64, HeliSetpoint)>,
    /// The helicopter's Commander: its mapping (mode, steps, limits), watchdog and stale counts.
    pub commander: &'a Commander<HeliCommands>,
}

/// One line of a platform's generic panel: what it is and its value with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// What it is ("position").
    pub label: String,
    /// Its value, formatted with its unit ("+0.30 m").
    pub value: String,
}

/// What the platform panel and the status line show.
pub struct PlatformStatus<'a> {
    /// Which platform.
    pub kind: PlatformKind,
    /// A helicopter's telemetry, setpoint and Commander (None: not a helicopter).
    pub heli: Option<HeliView<'a>>,
    /// The link's state at the last tick (None: no link, or not polled yet).
    pub link: Option<&'a LinkStatus>,
    /// The simulated UR5, for its panel (None: not the UR5).
    pub ur5: Option<&'a ur5::station::Ur5Station>,
    /// What a platform without a view of its own in the console shows in its panel.
    pub readings: &'a [Reading],
}

impl PlatformStatus<'_> {
    /// A status with nothing but the kind, for a platform to fill in.
    pub fn of(kind: PlatformKind) -> PlatformStatus<'static> {
        PlatformStatus {
            kind,
            heli: None,
            link: None,
            ur5: None,
            readings: &[],
        }
    }

    /// Over a radio link, whatever its state.
    pub fn radio(&self) -> bool {
        self.kind.radio
    }
}

/// A machine the console drives, with its own Commander (see the module's doc).
pub trait Platform {
    /// Which platform it is (its registry entry).
    fn kind(&self) -> PlatformKind;
    /// Its Commander, as recognition reaches it.
    fn steering(&self) -> &dyn Steer;
    /// [`Platform::steering`], to feed.
    fn steering_mut(&mut self) -> &mut dyn Steer;
    /// The safe command, now, at `now_s` (console seconds): the mapping goes to its safe state
    /// and the platform is told at once (a stop, a disarm).
    fn make_safe_now(&mut self, now_s: f64);
    /// One tick of the console's clock: armed, what the Commander makes leaves; disarmed,
    /// nothing does.
    fn step(&mut self, drive: Drive) -> Step;
    /// What the panel and the status line show.
    fn status(&self) -> PlatformStatus<'_>;
    /// While disarmed, called every tick and at arming: the Commander starts from the pose the
    /// platform holds now, so arming never moves it (the flight loop's I2).
    fn follow_hold(&mut self);
    /// Whether the platform's pose is known (a real machine before its first telemetry is
    /// not): arming is refused until it is.
    fn pose_known(&self) -> bool {
        true
    }
    /// What each gesture commands now, as the help shows it: one line a gesture after a
    /// heading (from the settings in use).
    fn gesture_help(&self) -> Vec<String>;
    /// Take the profile's command settings into use.
    fn use_settings(&mut self, _settings: &PlatformSettings) {}
    /// The radio link's state now, not the one polled at the last tick (None: no link).
    fn link_now(&self) -> Option<LinkStatus> {
        None
    }
    /// What the stop did, for the status line (the console adds how to arm again).
    fn stop_words(&self) -> &'static str {
        "STOP — safe command sent, disarmed."
    }
    /// The helicopter's mode now, or why the platform has none (for the mode key's refusal).
    fn mode(&self) -> Result<HeliMode, &'static str> {
        Err("this platform has no modes")
    }
    /// The mode key, which the flight loop calls only while armed on a platform whose
    /// [`Platform::mode`] is one: the new mode (None: no modes).
    fn toggle_mode(&mut self) -> Option<HeliMode> {
        None
    }
    /// The helicopter setpoint the platform holds now, as of the last tick (its pose at rest:
    /// what it flies, or the board's own hold); None when unknown or not a helicopter.
    fn holding(&self) -> Option<HeliSetpoint> {
        None
    }
}
