//! The helicopter as a [`Platform`]: heli-sim (the simulated rig and its board, on the
//! console's clock) and heli-xbee (a real board over the [`HeliLink`] thread).

use super::hold::{BoardHold, BOARD_HOLD_S};
use super::{ControllerConfig, HeliParams, HeliSim, HeliTelemetry};
use crate::control::{
    Commander, HeliCommands, HeliLimits, HeliMapper, HeliMapping, HeliMode, HeliSetpoint, Mapping,
    SafetyState, WatchdogConfig,
};
use crate::gesture::Gesture;
use crate::platform::link::{HeliLink, LinkConfig, LinkStatus, StampedSetpoint};
use crate::platform::{
    Drive, HeliView, Platform, PlatformEntry, PlatformKind, PlatformSettings, PlatformStatus,
    Steer, Step,
};

/// heli-sim in the registry.
pub static HELI_SIM: PlatformEntry = PlatformEntry {
    name: "heli-sim",
    about: "the built-in simulated helicopter",
    real: false,
    radio: false,
    verb: "fly",
    build: |settings, _| Ok(Box::new(SimHeli::new(settings))),
};

/// heli-xbee in the registry.
pub static HELI_XBEE: PlatformEntry = PlatformEntry {
    name: "heli-xbee",
    about: "a helicopter over an XBee radio",
    real: true,
    radio: true,
    verb: "fly",
    build: |settings, link| match link {
        Some(link) => Ok(Box::new(XbeeHeli::start(link.clone(), settings))),
        None => Err(HELI_XBEE.needs_port()),
    },
};

/// What both helicopters share: the Commander (the profile's mapping and limits behind the
/// watchdog) and the last setpoint handed over.
struct HeliDriving {
    commander: Commander<HeliCommands>,
    last_handed: Option<(f64, HeliSetpoint)>,
}

impl HeliDriving {
    /// At rest, with `settings`' mapping and forearm calibration.
    fn new(settings: &PlatformSettings) -> HeliDriving {
        let mut commander = Commander::new(
            HeliCommands {
                mapper: HeliMapper::new(HeliMapping::default(), HeliLimits::default()),
                measured_travel_deg: 0.0,
                travel_known: false,
            },
            WatchdogConfig::default(),
        );
        commander.mapping.mapper.mapping = settings.heli;
        commander.mapping.mapper.calibration = settings.imu;
        HeliDriving {
            commander,
            last_handed: None,
        }
    }

    fn limits(&self) -> HeliLimits {
        self.commander.mapping.mapper.limits
    }

    /// The tick's setpoint: IMU mode's travel follows `rest_travel_deg` (where the body can
    /// come to rest), then the Commander's setpoint (its safe form when the watchdog tripped)
    /// while armed, nothing otherwise. A stop or a disarm sent the safe command once when it
    /// happened; after it the board's own hold takes over (a setpoint repeated while disarmed
    /// would fly a board that comes back on the link to where the console last was).
    fn setpoint(
        &mut self,
        drive: Drive,
        rest_travel_deg: Option<f64>,
    ) -> (Option<HeliSetpoint>, SafetyState) {
        if let Some(travel_deg) = rest_travel_deg {
            self.commander.mapping.measured_travel_deg = travel_deg;
            self.commander.mapping.travel_known = true;
        }
        let (command, safety) = self.commander.command(drive.now_s);
        let handed = drive.armed.then_some(command);
        if let Some(s) = handed {
            self.last_handed = Some((drive.now_s, s));
        }
        (handed, safety)
    }

    /// The safe form of the setpoint, handed over at `now_s`.
    fn make_safe(&mut self, now_s: f64) -> HeliSetpoint {
        let safe = self.commander.mapping.make_safe();
        self.last_handed = Some((now_s, safe));
        safe
    }

    fn use_settings(&mut self, settings: &PlatformSettings) {
        let mapper = &mut self.commander.mapping.mapper;
        mapper.mapping = settings.heli;
        mapper.calibration = settings.imu;
        mapper.neutral = None;
    }

    /// The mode key: a fist, as the operator's own command.
    fn toggle_mode(&mut self) -> HeliMode {
        self.commander.mapping.on_gesture(Gesture::Fist);
        self.commander.mapping.current().mode
    }

    fn view(
        &self,
        telemetry: Option<HeliTelemetry>,
        in_force: Option<HeliSetpoint>,
    ) -> HeliView<'_> {
        HeliView {
            telemetry,
            in_force,
            last_handed: self.last_handed,
            commander: &self.commander,
        }
    }

    /// What each gesture commands in the mode in use, on the helicopter called `name`.
    fn gesture_help(&self, name: &str) -> Vec<String> {
        let c = self.commander.mapping.mapper.setpoint();
        let m = self.commander.mapping.mapper.mapping;
        let mut lines = vec![format!(
            "[gestures → {name}, {} mode] (when armed)",
            c.mode.label()
        )];
        match c.mode {
            HeliMode::Gesture => {
                lines.push(format!(
                    "  wave out   travel +{0:.0}° (wave in: −{0:.0}°)",
                    m.travel_step_deg
                ));
                lines.push(format!(
                    "  open       elevation +{0:.0}° (pinch: −{0:.0}°)",
                    m.elevation_step_deg
                ));
                lines.push("  fist       IMU mode: forearm pitch → elevation,".into());
                lines.push(format!(
                    "             roll → pitch (±{:.0}° dead band)",
                    m.imu_dead_band_deg
                ));
            }
            HeliMode::Imu => {
                lines.push(format!(
                    "  forearm    pitch → elevation, roll → pitch, past ±{:.0}°",
                    m.imu_dead_band_deg
                ));
                lines.push("  fist       back to gesture mode (travel held".into());
                lines.push("             where it comes to rest)".into());
            }
        }
        lines
    }
}

/// The [`Platform`] methods both helicopters answer from their [`HeliDriving`] alike.
macro_rules! heli_driving {
    () => {
        fn steering(&self) -> &dyn Steer {
            &self.driving.commander
        }
        fn steering_mut(&mut self) -> &mut dyn Steer {
            &mut self.driving.commander
        }
        fn follow_hold(&mut self) {
            if let Some(hold) = self.holding() {
                self.driving.commander.mapping.mapper.set(hold);
            }
        }
        fn gesture_help(&self) -> Vec<String> {
            self.driving.gesture_help(self.kind().name)
        }
        fn use_settings(&mut self, settings: &PlatformSettings) {
            self.driving.use_settings(settings);
        }
        fn toggle_mode(&mut self) -> Option<HeliMode> {
            Some(self.driving.toggle_mode())
        }
        fn mode(&self) -> Result<HeliMode, &'static str> {
            Ok(self.driving.commander.mapping.current().mode)
        }
    };
}

/// heli-sim: the dynamics and embedded controller stepped by the console's clock, behind the
/// board's own hold ([`BoardHold`], with the profile's limits).
pub struct SimHeli {
    /// The simulated rig.
    pub sim: HeliSim,
    hold: BoardHold,
    last: Option<HeliSetpoint>,
    telemetry: Option<HeliTelemetry>,
    in_force: Option<HeliSetpoint>,
    driving: HeliDriving,
}

impl SimHeli {
    /// A rig at rest with the default parameters, holding, commanded with `settings`.
    pub fn new(settings: &PlatformSettings) -> SimHeli {
        SimHeli {
            sim: HeliSim::new(HeliParams::default(), ControllerConfig::default()),
            hold: BoardHold::new(BOARD_HOLD_S),
            last: None,
            telemetry: None,
            in_force: None,
            driving: HeliDriving::new(settings),
        }
    }

    fn apply(&mut self, now_s: f64, setpoint: Option<HeliSetpoint>) {
        if let Some(s) = setpoint {
            self.last = Some(s);
            self.hold.received(now_s);
        }
    }
}

impl Platform for SimHeli {
    heli_driving!();

    fn kind(&self) -> PlatformKind {
        &HELI_SIM
    }

    fn make_safe_now(&mut self, now_s: f64) {
        let safe = self.driving.make_safe(now_s);
        self.apply(now_s, Some(safe));
    }

    fn step(&mut self, drive: Drive) -> Step {
        // IMU mode's travel, the safe command and the hold follow where the body can come to
        // rest (its travel plus its stopping distance), not where it is while it turns.
        let (sp, safety) = self
            .driving
            .setpoint(drive, Some(self.sim.hold_travel_deg()));
        let limits = self.driving.limits();
        let now = drive.now_s;
        self.apply(now, sp);
        let fresh = self.hold.is_fresh(now);
        let fly = if fresh {
            self.last
        } else {
            let sim = &self.sim;
            Some(self.hold.hold(|| sim.hold_travel_deg(), &limits))
        };
        if let Some(fly) = fly {
            self.sim.advance(&fly, drive.dt_s);
        }
        self.telemetry = Some(self.sim.telemetry(!fresh));
        self.in_force = if fresh { self.last } else { self.hold.held() };
        Step { safety, handed: sp }
    }

    fn holding(&self) -> Option<HeliSetpoint> {
        self.in_force
    }

    fn status(&self) -> PlatformStatus<'_> {
        PlatformStatus {
            heli: Some(self.driving.view(self.telemetry, self.in_force)),
            ..PlatformStatus::of(self.kind())
        }
    }
}

/// heli-xbee: setpoints go to the [`HeliLink`] thread stamped with their time (they expire
/// there; the link sends the safe form once on stale and on close), telemetry comes back.
pub struct XbeeHeli {
    link: HeliLink,
    status: Option<LinkStatus>,
    last: Option<(f64, HeliSetpoint)>,
    in_force: Option<HeliSetpoint>,
    /// The telemetry the travel rate was last measured from.
    travel_rate_from: Option<HeliTelemetry>,
    /// The travel rate from the last two telemetry samples, degrees per second.
    travel_rate_dps: f64,
    /// Where the travel comes to rest, from the last telemetry (None: none yet), degrees.
    rest_travel_deg: Option<f64>,
    driving: HeliDriving,
}

impl XbeeHeli {
    /// Open the link (it sends nothing until a setpoint is handed over), commanded with
    /// `settings`.
    pub fn start(config: LinkConfig, settings: &PlatformSettings) -> XbeeHeli {
        XbeeHeli {
            driving: HeliDriving::new(settings),
            link: HeliLink::start(config, None),
            status: None,
            last: None,
            in_force: None,
            travel_rate_from: None,
            travel_rate_dps: 0.0,
            rest_travel_deg: None,
        }
    }

    /// Where the travel comes to rest, from the last two telemetry samples.
    fn rest_travel_deg(&mut self) -> Option<f64> {
        let t = self.status.as_ref()?.telemetry?;
        if let Some(p) = self.travel_rate_from.filter(|p| t.t_s > p.t_s) {
            self.travel_rate_dps = (t.angles.travel_deg - p.angles.travel_deg) / (t.t_s - p.t_s);
        }
        if self.travel_rate_from.is_none_or(|p| t.t_s > p.t_s) {
            self.travel_rate_from = Some(t);
        }
        Some(crate::control::heli::hold_travel_deg(
            t.angles.travel_deg,
            self.travel_rate_dps,
            ControllerConfig::default().travel_braking_dps2(&HeliParams::default()),
        ))
    }
}

impl XbeeHeli {
    fn apply(&mut self, now_s: f64, setpoint: Option<HeliSetpoint>, limits: &HeliLimits) {
        // Stamped now, with the profile's limits for its safe form: the link repeats it while
        // it is younger than its age limit, then sends its safe form once and nothing more. No
        // setpoint (disarmed) leaves the last one to expire so: the safe command a disarm
        // handed over still goes out at the link's next repeat, not cut off by the next tick.
        if let Some(s) = setpoint {
            self.last = Some((now_s, s));
            self.link.send(Some(StampedSetpoint::now(s, *limits)));
        }
    }
}

impl Platform for XbeeHeli {
    heli_driving!();

    fn kind(&self) -> PlatformKind {
        &HELI_XBEE
    }

    fn make_safe_now(&mut self, now_s: f64) {
        let safe = self.driving.make_safe(now_s);
        let limits = self.driving.limits();
        self.apply(now_s, Some(safe), &limits);
    }

    fn step(&mut self, drive: Drive) -> Step {
        let rest = self.rest_travel_deg();
        self.rest_travel_deg = rest;
        let (sp, safety) = self.driving.setpoint(drive, rest);
        let limits = self.driving.limits();
        let now = drive.now_s;
        self.apply(now, sp, &limits);
        self.status = Some(self.link.status());
        // The real board holds by itself; the console shows what it last handed over while
        // that is fresh.
        self.in_force = self
            .last
            .filter(|(t, _)| now - t <= BOARD_HOLD_S)
            .map(|(_, s)| s);
        Step { safety, handed: sp }
    }

    /// What it flies while that is fresh, else the board's own hold (the safe form of where
    /// its travel comes to rest, as [`BoardHold`] makes it) from the telemetry.
    fn holding(&self) -> Option<HeliSetpoint> {
        let limits = &self.driving.commander.mapping.mapper.limits;
        self.in_force.or_else(|| {
            self.rest_travel_deg.map(|travel_deg| {
                HeliSetpoint {
                    travel_deg,
                    ..HeliSetpoint::default()
                }
                .safe(limits)
            })
        })
    }

    fn link_now(&self) -> Option<LinkStatus> {
        Some(self.link.status())
    }

    /// Before the first telemetry the board's pose is unknown: arming waits for it.
    fn pose_known(&self) -> bool {
        self.holding().is_some()
    }

    fn status(&self) -> PlatformStatus<'_> {
        let telemetry = self.status.as_ref().and_then(|s| s.telemetry);
        PlatformStatus {
            heli: Some(self.driving.view(telemetry, self.in_force)),
            link: self.status.as_ref(),
            ..PlatformStatus::of(self.kind())
        }
    }
}
