//! The helicopter as a [`Platform`]: heli-sim (the simulated rig and its board, on the
//! console's clock) and heli-xbee (a real board over the [`HeliLink`] thread).

use super::hold::{BoardHold, BOARD_HOLD_S};
use super::{ControllerConfig, HeliParams, HeliSim, HeliTelemetry};
use crate::control::{HeliLimits, HeliSetpoint};
use crate::platform::link::{HeliLink, LinkConfig, LinkStatus, StampedSetpoint};
use crate::platform::{Drive, HeliView, Platform, PlatformKind, PlatformStatus, Step};

/// heli-sim: the dynamics and embedded controller stepped by the console's clock, behind the
/// board's own hold ([`BoardHold`], with the profile's limits).
pub struct SimHeli {
    /// The simulated rig.
    pub sim: HeliSim,
    hold: BoardHold,
    last: Option<HeliSetpoint>,
    view: HeliView,
}

impl SimHeli {
    /// A rig at rest with the default parameters, holding.
    pub fn new() -> SimHeli {
        SimHeli {
            sim: HeliSim::new(HeliParams::default(), ControllerConfig::default()),
            hold: BoardHold::new(BOARD_HOLD_S),
            last: None,
            view: HeliView::default(),
        }
    }
}

impl Default for SimHeli {
    fn default() -> Self {
        SimHeli::new()
    }
}

impl Platform for SimHeli {
    fn kind(&self) -> PlatformKind {
        PlatformKind::HeliSim
    }

    fn apply(&mut self, now_s: f64, setpoint: Option<HeliSetpoint>, _limits: &HeliLimits) {
        if let Some(s) = setpoint {
            self.last = Some(s);
            self.hold.received(now_s);
        }
    }

    fn step(&mut self, mut drive: Drive<'_>) -> Step {
        // IMU mode's travel, the safe command and the hold follow where the body can come to
        // rest (its travel plus its stopping distance), not where it is while it turns.
        let (sp, safety) = drive.heli_setpoint(Some(self.sim.hold_travel_deg()));
        let limits = drive.heli.mapping.mapper.limits;
        let now = drive.now_s;
        self.apply(now, sp, &limits);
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
        self.view = HeliView {
            telemetry: Some(self.sim.telemetry(!fresh)),
            in_force: if fresh { self.last } else { self.hold.held() },
        };
        Step { safety, handed: sp }
    }

    fn holding(&self, _limits: &HeliLimits) -> Option<HeliSetpoint> {
        self.view.in_force
    }

    fn status(&self) -> PlatformStatus<'_> {
        PlatformStatus {
            kind: self.kind(),
            heli: Some(self.view),
            radio: false,
            link: None,
            ur5: None,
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
}

impl XbeeHeli {
    /// Open the link (it sends nothing until a setpoint is handed over).
    pub fn start(config: LinkConfig) -> XbeeHeli {
        XbeeHeli {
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

impl Platform for XbeeHeli {
    fn kind(&self) -> PlatformKind {
        PlatformKind::HeliXbee
    }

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

    fn step(&mut self, mut drive: Drive<'_>) -> Step {
        let rest = self.rest_travel_deg();
        self.rest_travel_deg = rest;
        let (sp, safety) = drive.heli_setpoint(rest);
        let limits = drive.heli.mapping.mapper.limits;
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
    fn holding(&self, limits: &HeliLimits) -> Option<HeliSetpoint> {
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

    fn status(&self) -> PlatformStatus<'_> {
        PlatformStatus {
            kind: self.kind(),
            heli: Some(HeliView {
                telemetry: self.status.as_ref().and_then(|s| s.telemetry),
                in_force: self.in_force,
            }),
            radio: true,
            link: self.status.as_ref(),
            ur5: None,
        }
    }
}
