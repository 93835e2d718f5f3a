//! The helicopter board's own controller (paper eqs. 7–10, Fig. 6): a cascade from travel to
//! the pitch reference with the PD-PID switch, a pitch PID giving F_dif and an elevation PID
//! giving F_sum, with output limits. Runs at its own rate on the board's clock.
//!
//! Travel integral (eq. 7): active only while 3° ≤ |e_λ| < 20° and reset outside that band —
//! below 3° so the approach does not overshoot on stored integral, above 20° so a large step
//! does not wind it up (there the loop is a PD). `plain_pid = true` keeps the integral on
//! everywhere: the comparison that shows what the band buys.
//!
//! F_sum gets a constant feed-forward (the hover trim of the rig) added to eq. 10's PID, so the
//! integral does not have to find the hover thrust from zero after every reset of the board.

use super::model::MotorForces;
use crate::control::{HeliMode, HeliSetpoint, Pid, PidGains};
use serde::{Deserialize, Serialize};

/// Gains, limits and rate of the embedded controller (a TOML table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Travel loop: degrees of travel error → degrees of pitch reference.
    pub travel: PidGains,
    /// Pitch loop: degrees of pitch error → newtons of F_dif.
    pub pitch: PidGains,
    /// Elevation loop: degrees of elevation error → newtons of F_sum (added to the feed-forward).
    pub elevation: PidGains,
    /// |e_λ| below this resets the travel integral, degrees (paper: 3).
    pub integral_band_low_deg: f64,
    /// |e_λ| at or above this resets the travel integral (PD only), degrees (paper: 20).
    pub integral_band_high_deg: f64,
    /// Feed-forward added to F_sum, N (default: the default rig's hover trim).
    pub elevation_feedforward_n: f64,
    /// Controller rate, Hz (the board's loop).
    pub rate_hz: f64,
    /// Integral everywhere (no PD-PID switch): only for comparison.
    pub plain_pid: bool,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            travel: PidGains {
                kp: 0.6,
                ki: 0.08,
                kd: 1.1,
                out_limit: 15.0,
                integral_limit: 5.0,
            },
            pitch: PidGains {
                kp: 0.12,
                ki: 0.02,
                kd: 0.025,
                out_limit: 1.5,
                integral_limit: 0.3,
            },
            elevation: PidGains {
                kp: 0.6,
                ki: 0.05,
                kd: 0.15,
                out_limit: 2.5,
                integral_limit: 0.6,
            },
            integral_band_low_deg: 3.0,
            integral_band_high_deg: 20.0,
            elevation_feedforward_n: super::params::HeliParams::default().hover_force_sum_n(),
            rate_hz: 100.0,
            plain_pid: false,
        }
    }
}

impl ControllerConfig {
    /// Check every gain and limit is finite and in range; `path` names the source in errors.
    pub fn validate(&self, path: &str) -> Result<(), super::params::ParamsError> {
        let bad = |field: &'static str, value: f64, why: &'static str| {
            Err(super::params::ParamsError::Invalid {
                path: path.to_string(),
                field,
                value,
                why,
            })
        };
        let tables = [
            (
                [
                    "travel.kp",
                    "travel.ki",
                    "travel.kd",
                    "travel.out_limit",
                    "travel.integral_limit",
                ],
                self.travel,
            ),
            (
                [
                    "pitch.kp",
                    "pitch.ki",
                    "pitch.kd",
                    "pitch.out_limit",
                    "pitch.integral_limit",
                ],
                self.pitch,
            ),
            (
                [
                    "elevation.kp",
                    "elevation.ki",
                    "elevation.kd",
                    "elevation.out_limit",
                    "elevation.integral_limit",
                ],
                self.elevation,
            ),
        ];
        for (names, g) in tables {
            let values = [g.kp, g.ki, g.kd, g.out_limit, g.integral_limit];
            for (field, v) in names.into_iter().zip(values) {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(field, v, "a finite number ≥ 0");
                }
            }
        }
        if !(self.integral_band_low_deg.is_finite()
            && self.integral_band_high_deg.is_finite()
            && 0.0 <= self.integral_band_low_deg
            && self.integral_band_low_deg < self.integral_band_high_deg)
        {
            return bad(
                "integral_band_low_deg",
                self.integral_band_low_deg,
                "0 ≤ integral_band_low_deg < integral_band_high_deg",
            );
        }
        if !(self.elevation_feedforward_n.is_finite() && self.elevation_feedforward_n >= 0.0) {
            return bad(
                "elevation_feedforward_n",
                self.elevation_feedforward_n,
                "a finite number ≥ 0",
            );
        }
        if !(self.rate_hz.is_finite() && (1.0..=1000.0).contains(&self.rate_hz)) {
            return bad(
                "rate_hz",
                self.rate_hz,
                "1 to 1000 Hz (physics runs at 1 kHz)",
            );
        }
        Ok(())
    }
}

impl ControllerConfig {
    /// The deceleration the travel loop can brake a spinning body with on `params`' rig, °/s²:
    /// eq. 6 at level elevation with F_sum at the hover trim and the pitch at the travel loop's
    /// output limit (the largest pitch reference the cascade asks for),
    /// L_M·F_hover·sin(ρ_max)/I_λ, times [`BRAKING_SHARE`] for the time the pitch loop takes to
    /// tilt the body and for the PD's braking fading near the target. 16.4 °/s² on the default
    /// rig (ρ_max = 15°). [`crate::control::heli::hold_travel_deg`] uses it to put a travel hold
    /// where the body can stop.
    pub fn travel_braking_dps2(&self, params: &super::params::HeliParams) -> f64 {
        let pitch_max = self
            .travel
            .out_limit
            .min(params.pitch_limit_deg)
            .to_radians();
        let a = params.arm_body_m * params.hover_force_sum_n() * pitch_max.sin()
            / params.inertia_travel;
        BRAKING_SHARE * a.to_degrees()
    }
}

/// Share of the travel loop's full braking ([`ControllerConfig::travel_braking_dps2`]) a hold
/// counts on, measured on the simulated rig: a body held at its instantaneous travel at 32 °/s
/// stops 31° further (0.93 of full braking). Leaving IMU mode at 41 °/s with the hold at the
/// rest point, the body went past it by 9.2° / 2.8° / 1.0° / 0.7° at shares 1.2 / 1.0 / 0.9 /
/// 0.8 and was at rest after 5.0 / 4.4 / 3.1 / 3.7 s: 0.9 is the quickest to rest.
pub const BRAKING_SHARE: f64 = 0.9;

/// Measured angles, degrees (what the encoders give).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Angles {
    /// Travel, degrees.
    pub travel_deg: f64,
    /// Elevation, degrees.
    pub elevation_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
}

/// The controller's state.
#[derive(Debug, Clone, PartialEq)]
pub struct EmbeddedController {
    /// Its configuration.
    pub config: ControllerConfig,
    travel: Pid,
    pitch: Pid,
    elevation: Pid,
    /// The pitch reference of the last step, degrees (the travel loop's output in gesture mode).
    pub pitch_ref_deg: f64,
    /// Whether the travel integral was active in the last step.
    pub travel_integral_on: bool,
}

impl EmbeddedController {
    /// A controller at rest.
    pub fn new(config: ControllerConfig) -> EmbeddedController {
        EmbeddedController {
            travel: Pid::new(config.travel),
            pitch: Pid::new(config.pitch),
            elevation: Pid::new(config.elevation),
            config,
            pitch_ref_deg: 0.0,
            travel_integral_on: false,
        }
    }

    /// One control step of `dt_s` seconds; returns the (unsaturated) motor thrusts.
    pub fn step(&mut self, sp: &HeliSetpoint, m: &Angles, dt_s: f64) -> MotorForces {
        let c = self.config;
        self.pitch_ref_deg = match sp.mode {
            HeliMode::Gesture => {
                let e = (sp.travel_deg - m.travel_deg).abs();
                let in_band = e >= c.integral_band_low_deg && e < c.integral_band_high_deg;
                self.travel_integral_on = c.plain_pid || in_band;
                if !self.travel_integral_on {
                    self.travel.reset_integral();
                }
                self.travel
                    .step(sp.travel_deg, m.travel_deg, dt_s, self.travel_integral_on)
            }
            HeliMode::Imu => {
                // Cascade off: the travel loop idles and tracks the measurement.
                self.travel.reset_integral();
                self.travel.step(m.travel_deg, m.travel_deg, dt_s, false);
                self.travel_integral_on = false;
                sp.pitch_deg
            }
        };
        let dif = self.pitch.step(self.pitch_ref_deg, m.pitch_deg, dt_s, true);
        let sum = c.elevation_feedforward_n
            + self
                .elevation
                .step(sp.elevation_deg, m.elevation_deg, dt_s, true);
        MotorForces::from_sum_dif(sum, dif)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::platform::heli::params::HeliParams;

    #[test]
    fn travel_braking_by_hand() {
        // L_M·F_hover·sin 15°/I_λ = 0.6604·1.77146·0.258819/0.950809 = 0.31845 rad/s²
        // = 18.246 °/s², of which the hold counts on 0.9.
        let p = HeliParams::default();
        let a = ControllerConfig::default().travel_braking_dps2(&p);
        assert!((a - 0.9 * 18.246).abs() < 0.01, "{a}");
        // A pitch stop below the loop's output limit bounds the braking instead.
        let low = HeliParams {
            pitch_limit_deg: 5.0,
            ..p
        };
        let b = ControllerConfig::default().travel_braking_dps2(&low);
        assert!((b / a - 5f64.to_radians().sin() / 15f64.to_radians().sin()).abs() < 1e-9);
    }
}
