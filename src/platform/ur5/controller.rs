//! The UR5's minimum-norm controller (paper eqs. 14–16):
//! q̇ = J⁺ [ẋ_d + K_p e_p ; ω_d + K_o e_o], e_p = p_d − p, and e_o from R̃ = R_d R_eᵀ as
//! e_o = ½ (R̃₃₂ − R̃₂₃, R̃₁₃ − R̃₃₁, R̃₂₁ − R̃₁₂) = sin θ · axis (Siciliano et al.), which the
//! geometric Jacobian's angular rows act on directly.
//!
//! J⁺ is damped least squares, Jᵀ(JJᵀ + λ²I)⁻¹, with λ² = λ²_max (1 − w/w₀)² when the
//! manipulability w falls below w₀ and 0 above it: away from singularities it is exactly the
//! minimum-norm pseudo-inverse; near one (wrist q5 → 0, elbow stretched, wrist over the base)
//! the plain inverse's joint speeds grow without bound, while the damping trades a little
//! tracking error for bounded speeds. Joint speeds are then scaled down together (direction
//! kept) to the speed limit, and joint angles clamped to ±2π.

use super::kinematics::{
    forward, jacobian, manipulability, position, rotation, Joints, JOINTS, JOINT_LIMIT_RAD,
    JOINT_SPEED_LIMIT,
};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Controller gains and damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ur5Gains {
    /// Position gain K_p, 1/s.
    pub kp: f64,
    /// Orientation gain K_o, 1/s.
    pub ko: f64,
    /// Manipulability below which damping starts, w₀.
    pub w0: f64,
    /// Largest damping λ_max.
    pub lambda_max: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
}

impl Default for Ur5Gains {
    fn default() -> Self {
        Ur5Gains {
            kp: 2.0,
            ko: 2.0,
            w0: 0.01,
            lambda_max: 0.05,
            rate_hz: 100.0,
        }
    }
}

/// e_o of R̃ = R_d R_eᵀ.
pub fn orientation_error(r_desired: &Matrix3<f64>, r_actual: &Matrix3<f64>) -> Vector3<f64> {
    let rt = r_desired * r_actual.transpose();
    0.5 * Vector3::new(
        rt[(2, 1)] - rt[(1, 2)],
        rt[(0, 2)] - rt[(2, 0)],
        rt[(1, 0)] - rt[(0, 1)],
    )
}

/// One controller step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ur5Step {
    /// Joint speeds commanded, rad/s (after damping and the speed limit).
    pub qdot: Joints,
    /// Position error, m.
    pub e_p: Vector3<f64>,
    /// Orientation error vector.
    pub e_o: Vector3<f64>,
    /// Manipulability at this pose.
    pub manipulability: f64,
    /// Damping used, λ².
    pub lambda2: f64,
}

/// The controller with the arm's joint state (simulated: joints follow their commanded speed).
#[derive(Debug, Clone, PartialEq)]
pub struct Ur5Controller {
    /// Gains.
    pub gains: Ur5Gains,
    /// Joint angles, rad.
    pub q: Joints,
}

impl Ur5Controller {
    /// A controller with the arm at `q`.
    pub fn new(gains: Ur5Gains, q: Joints) -> Ur5Controller {
        Ur5Controller { gains, q }
    }

    /// The joint speeds toward (p_d, R_d) with feed-forward (ẋ_d, ω_d), without moving.
    pub fn command(
        &self,
        p_d: &Vector3<f64>,
        r_d: &Matrix3<f64>,
        v_d: &Vector3<f64>,
        w_d: &Vector3<f64>,
    ) -> Ur5Step {
        let t = forward(&self.q);
        let e_p = p_d - position(&t);
        let e_o = orientation_error(r_d, &rotation(&t));
        let j = jacobian(&self.q);
        let w = manipulability(&j);
        let g = self.gains;
        let lambda2 = if w < g.w0 {
            g.lambda_max.powi(2) * (1.0 - w / g.w0).powi(2)
        } else {
            0.0
        };
        let lin = v_d + g.kp * e_p;
        let ang = w_d + g.ko * e_o;
        let nu = Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z);
        let jjt = j * j.transpose() + Matrix6::identity() * lambda2;
        let qdot_v = match jjt.try_inverse() {
            Some(inv) => j.transpose() * inv * nu,
            None => Vector6::zeros(),
        };
        let mut qdot = [0.0; JOINTS];
        let fastest = qdot_v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if fastest > JOINT_SPEED_LIMIT {
            JOINT_SPEED_LIMIT / fastest
        } else {
            1.0
        };
        for (out, v) in qdot.iter_mut().zip(qdot_v.iter()) {
            let v = v * scale;
            *out = if v.is_finite() { v } else { 0.0 };
        }
        Ur5Step {
            qdot,
            e_p,
            e_o,
            manipulability: w,
            lambda2,
        }
    }

    /// Move the joints at `qdot` for `dt_s` (clamped to the joint limits).
    pub fn integrate(&mut self, qdot: &Joints, dt_s: f64) {
        for (q, v) in self.q.iter_mut().zip(qdot) {
            *q = (*q + v * dt_s).clamp(-JOINT_LIMIT_RAD, JOINT_LIMIT_RAD);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn home() -> Joints {
        [0.0, -1.2, 1.5, -1.87, -1.57, 0.0]
    }

    #[test]
    fn converges_to_a_nearby_pose() {
        let mut c = Ur5Controller::new(Ur5Gains::default(), home());
        let start = forward(&c.q);
        let p_d = position(&start) + Vector3::new(0.05, -0.04, 0.03);
        let r_d =
            rotation(&start) * nalgebra::Rotation3::from_euler_angles(0.1, -0.1, 0.2).matrix();
        let dt = 1.0 / c.gains.rate_hz;
        let mut last = None;
        for _ in 0..400 {
            let s = c.command(&p_d, &r_d, &Vector3::zeros(), &Vector3::zeros());
            for v in s.qdot {
                assert!(v.abs() <= JOINT_SPEED_LIMIT + 1e-12);
            }
            c.integrate(&s.qdot, dt);
            last = Some(s);
        }
        let s = last.unwrap();
        assert!(s.e_p.norm() < 1e-3, "{}", s.e_p.norm());
        assert!(s.e_o.norm() < 1e-3, "{}", s.e_o.norm());
    }

    #[test]
    fn orientation_error_is_sin_theta_axis() {
        let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3);
        let e = orientation_error(r.matrix(), &Matrix3::identity());
        assert!((e.z - 0.3f64.sin()).abs() < 1e-12 && e.x.abs() < 1e-12);
    }

    #[test]
    fn damping_bounds_speeds_at_a_singularity() {
        // Wrist singular (q5 = 0): the plain inverse fails; damped least squares stays bounded.
        let c = Ur5Controller::new(Ur5Gains::default(), [0.0, -1.2, 1.5, -1.87, 0.0, 0.0]);
        let t = forward(&c.q);
        let r_d = rotation(&t) * nalgebra::Rotation3::from_euler_angles(0.3, 0.0, 0.0).matrix();
        let s = c.command(&position(&t), &r_d, &Vector3::zeros(), &Vector3::zeros());
        assert!(s.lambda2 > 0.0);
        assert!(s
            .qdot
            .iter()
            .all(|v| v.is_finite() && v.abs() <= JOINT_SPEED_LIMIT + 1e-12));
    }
}
