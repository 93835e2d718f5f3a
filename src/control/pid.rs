//! A discrete PID term with an output clamp, the building block of the helicopter's embedded
//! controller (paper eqs. 8–10).

use serde::{Deserialize, Serialize};

/// PID gains and limits. Units follow the loop: error in degrees, output in the actuator's unit
/// (degrees of pitch reference, or newtons of thrust).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Proportional gain (output per degree of error).
    pub kp: f64,
    /// Integral gain (output per degree·second).
    pub ki: f64,
    /// Derivative gain (output per degree/second). Applied to the measurement, not the error,
    /// so a setpoint step gives no derivative kick.
    pub kd: f64,
    /// Symmetric clamp of the output, |u| ≤ out_limit.
    pub out_limit: f64,
    /// Clamp of the integral term's contribution, |ki·∫e| ≤ integral_limit (anti-windup).
    pub integral_limit: f64,
}

/// The state of one PID loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    /// Its gains.
    pub gains: PidGains,
    integral: f64,
    last_measurement: Option<f64>,
}

impl Pid {
    /// A loop at rest (no integral, no derivative history).
    pub fn new(gains: PidGains) -> Pid {
        Pid {
            gains,
            integral: 0.0,
            last_measurement: None,
        }
    }

    /// Clear the integral (the paper's reset) without touching the derivative history.
    pub fn reset_integral(&mut self) {
        self.integral = 0.0;
    }

    /// The integral term's current contribution to the output.
    pub fn integral_term(&self) -> f64 {
        self.gains.ki * self.integral
    }

    /// One step: `setpoint` and `measurement` in the loop's unit, `dt_s` seconds since the last
    /// step; `integrate` false runs the loop as a PD (the integral is held, not accumulated).
    /// Returns the clamped output.
    pub fn step(&mut self, setpoint: f64, measurement: f64, dt_s: f64, integrate: bool) -> f64 {
        let g = self.gains;
        let error = setpoint - measurement;
        let derivative = match self.last_measurement {
            Some(last) if dt_s > 0.0 => -(measurement - last) / dt_s,
            _ => 0.0,
        };
        self.last_measurement = Some(measurement);
        if integrate && g.ki != 0.0 {
            self.integral += error * dt_s;
            let cap = g.integral_limit / g.ki.abs();
            self.integral = self.integral.clamp(-cap, cap);
        }
        let u = g.kp * error + g.ki * self.integral + g.kd * derivative;
        u.clamp(-g.out_limit, g.out_limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains() -> PidGains {
        PidGains {
            kp: 2.0,
            ki: 1.0,
            kd: 0.5,
            out_limit: 10.0,
            integral_limit: 3.0,
        }
    }

    #[test]
    fn proportional_integral_and_derivative_terms_by_hand() {
        let mut pid = Pid::new(gains());
        // First step: no derivative history. e = 1 → 2·1 + 1·(1·0.1) = 2.1.
        assert!((pid.step(1.0, 0.0, 0.1, true) - 2.1).abs() < 1e-12);
        // Measurement rises 0.2 in 0.1 s: derivative on measurement −2 → −1.0.
        // e = 0.8, ∫ = 0.1 + 0.08 = 0.18 → 1.6 + 0.18 − 1.0 = 0.78.
        assert!((pid.step(1.0, 0.2, 0.1, true) - 0.78).abs() < 1e-12);
    }

    #[test]
    fn output_and_integral_are_clamped() {
        let mut pid = Pid::new(gains());
        for _ in 0..1000 {
            let u = pid.step(100.0, 0.0, 0.1, true);
            assert!(u.abs() <= 10.0);
        }
        assert!((pid.integral_term() - 3.0).abs() < 1e-12);
        pid.reset_integral();
        assert_eq!(pid.integral_term(), 0.0);
    }

    #[test]
    fn pd_mode_holds_the_integral() {
        let mut pid = Pid::new(gains());
        pid.step(1.0, 0.0, 0.1, true);
        let held = pid.integral_term();
        pid.step(1.0, 0.0, 0.1, false);
        assert_eq!(pid.integral_term(), held);
    }
}
