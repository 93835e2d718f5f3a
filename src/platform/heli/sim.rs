//! The simulated helicopter: the rig's dynamics at 1 kHz (RK4) under its embedded controller at
//! the controller's rate, on simulated time. The same thing `heli-sim` serves over a serial
//! port, and the console's built-in helicopter.

use super::controller::{Angles, ControllerConfig, EmbeddedController};
use super::model::{rk4_step, HeliState, MotorForces};
use super::params::HeliParams;
use crate::control::HeliSetpoint;
use serde::{Deserialize, Serialize};

/// Physics step, seconds (1 kHz).
pub const PHYSICS_DT_S: f64 = 1e-3;

/// What the helicopter reports: its angles and motor thrusts.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HeliTelemetry {
    /// Simulated (or board) time, seconds.
    pub t_s: f64,
    /// Measured angles, degrees.
    pub angles: Angles,
    /// Thrusts applied (after saturation), N.
    pub front_n: f64,
    /// Back motor thrust, N.
    pub back_n: f64,
    /// True while the board is in its safe hold (no fresh setpoint).
    pub safe_hold: bool,
}

/// Dynamics + embedded controller, stepped on simulated time.
#[derive(Debug, Clone)]
pub struct HeliSim {
    /// Rig parameters.
    pub params: HeliParams,
    /// The board's controller.
    pub controller: EmbeddedController,
    /// The state.
    pub state: HeliState,
    forces: MotorForces,
    t_s: f64,
    next_control_s: f64,
}

impl HeliSim {
    /// A helicopter at rest at level elevation (as if held there at power-on).
    pub fn new(params: HeliParams, controller: ControllerConfig) -> HeliSim {
        HeliSim {
            params,
            controller: EmbeddedController::new(controller),
            state: HeliState::default(),
            forces: MotorForces::default(),
            t_s: 0.0,
            next_control_s: 0.0,
        }
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Measured angles now, degrees.
    pub fn angles(&self) -> Angles {
        Angles {
            travel_deg: self.state.travel_rad.to_degrees(),
            elevation_deg: self.state.elevation_rad.to_degrees(),
            pitch_deg: self.state.pitch_rad.to_degrees(),
        }
    }

    /// Travel rate now, °/s.
    pub fn travel_rate_dps(&self) -> f64 {
        self.state.travel_rate.to_degrees()
    }

    /// Where to hold the travel now so the board's cascade can stop the body there: the
    /// travel plus the stopping distance at the current rate with this rig's braking,
    /// [`crate::control::heli::hold_travel_deg`] with
    /// [`ControllerConfig::travel_braking_dps2`], degrees (not clamped). The travel itself when
    /// the body is at rest.
    pub fn hold_travel_deg(&self) -> f64 {
        crate::control::heli::hold_travel_deg(
            self.angles().travel_deg,
            self.travel_rate_dps(),
            self.controller.config.travel_braking_dps2(&self.params),
        )
    }

    /// Telemetry now.
    pub fn telemetry(&self, safe_hold: bool) -> HeliTelemetry {
        let f = self.forces.saturated(&self.params);
        HeliTelemetry {
            t_s: self.t_s,
            angles: self.angles(),
            front_n: f.front_n,
            back_n: f.back_n,
            safe_hold,
        }
    }

    /// Advance `dt_s` seconds toward `setpoint` (the controller runs at its rate, physics at
    /// 1 kHz; dt_s is rounded to whole physics steps).
    pub fn advance(&mut self, setpoint: &HeliSetpoint, dt_s: f64) {
        let steps = (dt_s / PHYSICS_DT_S).round().max(0.0) as u64;
        let control_dt = 1.0 / self.controller.config.rate_hz.max(1.0);
        for _ in 0..steps {
            if self.t_s + 1e-12 >= self.next_control_s {
                let m = self.angles();
                self.forces = self.controller.step(setpoint, &m, control_dt);
                self.next_control_s += control_dt;
            }
            self.state = rk4_step(&self.params, &self.state, &self.forces, PHYSICS_DT_S);
            self.t_s += PHYSICS_DT_S;
        }
    }
}

/// Step-response figures of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    /// Time after the step until the response stays within 2 % of the step size of the target,
    /// seconds (None: never settled in the record).
    pub settling_s: Option<f64>,
    /// Largest excursion past the target, percent of the step size.
    pub overshoot_pct: f64,
}

/// Settling time (2 % band) and overshoot of a response `y(t)` to a step from `from` to `to`
/// at `t0_s`; `samples` are (t_s, y) in time order.
pub fn step_metrics(samples: &[(f64, f64)], t0_s: f64, from: f64, to: f64) -> StepMetrics {
    let size = to - from;
    let band = 0.02 * size.abs();
    let mut last_outside = None;
    let mut overshoot: f64 = 0.0;
    for &(t, y) in samples.iter().filter(|(t, _)| *t >= t0_s) {
        if (y - to).abs() > band {
            last_outside = Some(t);
        }
        if size != 0.0 {
            overshoot = overshoot.max((y - to) / size * 100.0);
        }
    }
    let settling_s = match (last_outside, samples.last()) {
        (Some(t), Some(&(t_end, _))) if t >= t_end => None,
        (Some(t), _) => Some(t - t0_s),
        (None, _) => Some(0.0),
    };
    StepMetrics {
        settling_s,
        overshoot_pct: overshoot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::HeliMode;

    fn travel_step(config: ControllerConfig) -> (Vec<(f64, f64)>, StepMetrics, HeliSim) {
        let mut sim = HeliSim::new(HeliParams::default(), config);
        let sp = HeliSetpoint {
            mode: HeliMode::Gesture,
            travel_deg: 30.0,
            elevation_deg: 0.0,
            pitch_deg: 0.0,
        };
        let mut samples = Vec::new();
        for _ in 0..2000 {
            sim.advance(&sp, 0.01);
            samples.push((sim.time_s(), sim.angles().travel_deg));
        }
        let m = step_metrics(&samples, 0.0, 0.0, 30.0);
        (samples, m, sim)
    }

    #[test]
    fn thirty_degree_travel_step_settles_under_7_s_with_under_30_pct_overshoot() {
        let (_, m, sim) = travel_step(ControllerConfig::default());
        eprintln!("band: {m:?}");
        let settle = m.settling_s.expect("settles");
        assert!(settle < 7.0, "settling {settle:.2} s");
        assert!(m.overshoot_pct < 30.0, "overshoot {:.1} %", m.overshoot_pct);
        assert!(sim.angles().elevation_deg.abs() < 1.0);
    }

    #[test]
    fn integral_band_keeps_overshoot_below_a_plain_pid() {
        let (_, band, _) = travel_step(ControllerConfig::default());
        let (_, plain, _) = travel_step(ControllerConfig {
            plain_pid: true,
            ..ControllerConfig::default()
        });
        eprintln!("band {band:?} plain {plain:?}");
        assert!(
            band.overshoot_pct + 5.0 < plain.overshoot_pct,
            "band {:.1} % vs plain {:.1} %",
            band.overshoot_pct,
            plain.overshoot_pct
        );
    }

    #[test]
    fn elevation_and_imu_pitch_track() {
        let mut sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
        let sp = HeliSetpoint {
            mode: HeliMode::Imu,
            travel_deg: 0.0,
            elevation_deg: 10.0,
            pitch_deg: 8.0,
        };
        for _ in 0..1000 {
            sim.advance(&sp, 0.01);
        }
        let a = sim.angles();
        assert!((a.elevation_deg - 10.0).abs() < 0.5, "{a:?}");
        assert!((a.pitch_deg - 8.0).abs() < 0.5, "{a:?}");
        assert!(a.travel_deg > 10.0, "positive pitch drives travel: {a:?}");
    }

    #[test]
    fn step_metrics_by_hand() {
        let s = [
            (0.0, 0.0),
            (1.0, 12.0),
            (2.0, 9.9),
            (3.0, 10.1),
            (4.0, 10.0),
        ];
        let m = step_metrics(&s, 0.0, 0.0, 10.0);
        assert_eq!(m.settling_s, Some(1.0));
        assert!((m.overshoot_pct - 20.0).abs() < 1e-9);
        let never = step_metrics(&[(0.0, 0.0), (1.0, 0.0)], 0.0, 0.0, 10.0);
        assert_eq!(never.settling_s, None);
    }
}
