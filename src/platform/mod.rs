//! What the gestures drive: the helicopter (simulated, or real over an XBee radio) and the
//! simulated UR5 (the `platform` room of the design), behind one [`Platform`] trait the console
//! holds as a `Box<dyn Platform>`.
//!
//! **The command type.** The helicopter and the UR5 are commanded differently: the helicopter
//! takes a [`HeliSetpoint`] that the console's `Commander<HeliCommands>` makes (shared by
//! heli-sim and heli-xbee, so a switch between the simulation and the radio keeps the
//! operator's setpoint, the profile's limits and the calibration's settings), while the UR5's
//! painting mapper integrates motion on its own clock and holds state (gun, presets) a
//! helicopter setpoint cannot express. So the trait does not pretend one setpoint type fits
//! both: a platform that turns gestures into commands itself gives its Commander to the console
//! ([`Platform::own_commander`], the UR5), and every platform is stepped with the console's
//! helicopter Commander lent in [`Drive`] and handed the helicopter's setpoint with its time
//! ([`Platform::apply`]), which a platform with its own Commander ignores. Recognition reaches
//! whichever Commander that is through one face, [`Steer`], judged on data time.

pub mod heli;
pub mod link;
pub mod protocol;
pub mod ur5;
pub mod xbee;

use crate::control::{
    Attitude, Commander, HeliCommands, HeliLimits, HeliSetpoint, ImuCalibration, Mapping,
    SafetyState,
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
    /// The forearm's attitude from an IMU sample that arrived at `data_s`; returns whether it
    /// reached the mapping.
    fn on_attitude_from(&mut self, data_s: f64, now_s: f64, attitude: Attitude) -> bool;
    /// The watchdog's state at `now_s`.
    fn safety(&self, now_s: f64) -> SafetyState;
    /// The confidence below which the watchdog trips (0..1).
    fn confidence_floor(&self) -> f32;
    /// Move the mapping to its safe state (later gestures start from there).
    fn make_safe(&mut self);
}

impl<M: Mapping> Steer for Commander<M> {
    fn on_window(&mut self, data_s: f64, now_s: f64, confidence: f32) -> bool {
        Commander::on_window(self, data_s, now_s, confidence)
    }
    fn on_window_gesture(&mut self, data_s: f64, now_s: f64, gesture: Gesture) -> bool {
        Commander::on_window_gesture(self, data_s, now_s, gesture)
    }
    fn on_attitude_from(&mut self, data_s: f64, now_s: f64, attitude: Attitude) -> bool {
        Commander::on_attitude_from(self, data_s, now_s, attitude)
    }
    fn safety(&self, now_s: f64) -> SafetyState {
        self.watchdog.state(now_s)
    }
    fn confidence_floor(&self) -> f32 {
        self.watchdog.config.confidence_floor
    }
    fn make_safe(&mut self) {
        self.mapping.make_safe();
    }
}

/// Which platform it is (the console's platform key cycles them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatformKind {
    /// The built-in simulated helicopter (dynamics + embedded controller, on the console's
    /// clock).
    HeliSim,
    /// A real helicopter over the XBee link.
    HeliXbee,
    /// The simulated UR5 painting arm.
    Ur5Sim,
}

impl PlatformKind {
    /// The display name (also written into recordings).
    pub fn name(self) -> &'static str {
        match self {
            PlatformKind::HeliSim => "heli-sim",
            PlatformKind::HeliXbee => "heli-xbee",
            PlatformKind::Ur5Sim => "ur5-sim",
        }
    }
}

/// How the console drives the platform for one tick.
pub struct Drive<'a> {
    /// The console's clock now (the data time of this tick), seconds.
    pub now_s: f64,
    /// Seconds since the last tick.
    pub dt_s: f64,
    /// Setpoints may leave.
    pub armed: bool,
    /// The stop was pressed or the interlock disarmed (the safe command left when it happened).
    pub stopped: bool,
    /// The console's helicopter Commander (its limits are the profile's).
    pub heli: &'a mut Commander<HeliCommands>,
}

impl Drive<'_> {
    /// The helicopter's side of a tick, shared by heli-sim and heli-xbee: IMU mode's travel
    /// follows `rest_travel_deg` (where the body can come to rest), then the setpoint to hand
    /// over — the Commander's (its safe form when the watchdog tripped) while armed, nothing
    /// otherwise. A stop or a disarm sent the safe command once when it happened; after it the
    /// board's own hold takes over (a setpoint repeated while disarmed would fly a board that
    /// comes back on the link to where the console last was).
    pub fn heli_setpoint(
        &mut self,
        rest_travel_deg: Option<f64>,
    ) -> (Option<HeliSetpoint>, SafetyState) {
        if let Some(travel_deg) = rest_travel_deg {
            self.heli.mapping.measured_travel_deg = travel_deg;
            self.heli.mapping.travel_known = true;
        }
        let (command, safety) = self.heli.command(self.now_s);
        (self.armed.then_some(command), safety)
    }
}

/// What one tick did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The watchdog's state of the Commander that drives the platform.
    pub safety: SafetyState,
    /// The helicopter setpoint handed over this tick (None: nothing, or not a helicopter).
    pub handed: Option<HeliSetpoint>,
}

/// A helicopter's side of the view: its telemetry and the setpoint in force.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeliView {
    /// Latest telemetry (None: none yet).
    pub telemetry: Option<HeliTelemetry>,
    /// The setpoint in force at the last tick: the last one handed over while it is fresh
    /// (within the board's hold), else the simulated board's hold (None: nothing in force).
    pub in_force: Option<HeliSetpoint>,
}

/// What the platform panel and the status line show.
pub struct PlatformStatus<'a> {
    /// Which platform.
    pub kind: PlatformKind,
    /// A helicopter's telemetry and setpoint (None: not a helicopter).
    pub heli: Option<HeliView>,
    /// Over a radio link (heli-xbee), whatever its state.
    pub radio: bool,
    /// The link's state at the last tick (None: no link, or not polled yet).
    pub link: Option<&'a LinkStatus>,
    /// The simulated UR5, for its panel (None: not the UR5).
    pub ur5: Option<&'a ur5::station::Ur5Station>,
}

/// A machine the console drives. See the module's doc for why the command is a helicopter
/// setpoint lent alongside an optional Commander of the platform's own.
pub trait Platform {
    /// Which platform it is.
    fn kind(&self) -> PlatformKind;
    /// Its Commander, when it turns gestures into commands itself (the UR5); None: the
    /// console's helicopter Commander drives it.
    fn own_commander(&mut self) -> Option<&mut dyn Steer> {
        None
    }
    /// [`Platform::own_commander`], to read.
    fn own_commander_ref(&self) -> Option<&dyn Steer> {
        None
    }
    /// Hand over the helicopter setpoint made at `now_s` (console seconds; None: nothing
    /// leaves), within `limits` (the profile's: its safe form when it expires). A platform with
    /// its own Commander ignores it.
    fn apply(&mut self, now_s: f64, setpoint: Option<HeliSetpoint>, limits: &HeliLimits);
    /// One tick of the console's clock.
    fn step(&mut self, drive: Drive<'_>) -> Step;
    /// What the panel and the status line show.
    fn status(&self) -> PlatformStatus<'_>;
    /// The radio link's state now, not the one polled at the last tick (None: no link).
    fn link_now(&self) -> Option<LinkStatus> {
        None
    }
    /// What the stop did, for the status line (the console adds how to arm again).
    fn stop_words(&self) -> &'static str {
        "STOP — safe command sent, disarmed."
    }
    /// Why the helicopter's mode key means nothing here (None: it toggles the mode).
    fn no_modes(&self) -> Option<&'static str> {
        None
    }
    /// Take the profile's IMU neutral pose into use (a platform with its own mapping).
    fn use_imu_calibration(&mut self, _imu: Option<ImuCalibration>) {}
    /// The helicopter setpoint the platform holds now, as of the last tick (its pose at rest:
    /// what it flies, or the board's own hold), within `limits`; None when unknown (no
    /// telemetry yet) or not a helicopter. While disarmed the console's Commander follows it,
    /// so arming starts where the platform is (the flight loop's I2).
    fn holding(&self, _limits: &HeliLimits) -> Option<HeliSetpoint> {
        None
    }
    /// A platform with its own Commander: its mapping starts from the pose the platform holds
    /// now (called every tick while disarmed, so arming never moves it).
    fn hold_where_it_is(&mut self) {}
}
