//! UR5 kinematics (nalgebra): forward kinematics from Universal Robots' published standard DH
//! table (CB3 "UR5 serie 3"), the geometric Jacobian in the base frame, and the joint limits.
//! Checked against roboticstoolbox-python's DH model (with UR's d1) through
//! `tests/fixtures/ur5.json` (tools/gen_ur5_fixtures.py).

use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3};

/// Joints.
pub const JOINTS: usize = 6;

/// One standard-DH row: a (m), d (m), α (rad); θ is the joint angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Link length a, m.
    pub a: f64,
    /// Link offset d, m.
    pub d: f64,
    /// Link twist α, rad.
    pub alpha: f64,
}

/// UR5 (CB3) standard DH parameters as Universal Robots publish them.
pub const UR5_DH: [DhRow; JOINTS] = [
    DhRow {
        a: 0.0,
        d: 0.089159,
        alpha: std::f64::consts::FRAC_PI_2,
    },
    DhRow {
        a: -0.425,
        d: 0.0,
        alpha: 0.0,
    },
    DhRow {
        a: -0.39225,
        d: 0.0,
        alpha: 0.0,
    },
    DhRow {
        a: 0.0,
        d: 0.10915,
        alpha: std::f64::consts::FRAC_PI_2,
    },
    DhRow {
        a: 0.0,
        d: 0.09465,
        alpha: -std::f64::consts::FRAC_PI_2,
    },
    DhRow {
        a: 0.0,
        d: 0.0823,
        alpha: 0.0,
    },
];

/// Joint position limit, ± rad (every UR5 joint turns ±360°).
pub const JOINT_LIMIT_RAD: f64 = 2.0 * std::f64::consts::PI;
/// Joint speed limit, rad/s (UR5 CB3: 180°/s on every joint).
pub const JOINT_SPEED_LIMIT: f64 = std::f64::consts::PI;

/// Joint angles, rad.
pub type Joints = [f64; JOINTS];

fn dh(row: &DhRow, theta: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = row.alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        row.a * ct, //
        st,
        ct * ca,
        -ct * sa,
        row.a * st, //
        0.0,
        sa,
        ca,
        row.d, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The base-to-frame transforms T_0^1 … T_0^6 (index i = after joint i+1).
pub fn frames(q: &Joints) -> [Matrix4<f64>; JOINTS] {
    let mut out = [Matrix4::identity(); JOINTS];
    let mut t = Matrix4::identity();
    for i in 0..JOINTS {
        t *= dh(&UR5_DH[i], q[i]);
        out[i] = t;
    }
    out
}

/// The tool flange pose T_0^6.
pub fn forward(q: &Joints) -> Matrix4<f64> {
    frames(q)[JOINTS - 1]
}

/// Position of a pose, m.
pub fn position(t: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
}

/// Rotation of a pose.
pub fn rotation(t: &Matrix4<f64>) -> Matrix3<f64> {
    t.fixed_view::<3, 3>(0, 0).into_owned()
}

/// The geometric Jacobian in the base frame, rows (vx, vy, vz, ωx, ωy, ωz), as roboticstoolbox's
/// `jacob0`: column i is [z_{i−1} × (p_e − p_{i−1}); z_{i−1}].
pub fn jacobian(q: &Joints) -> Matrix6<f64> {
    let f = frames(q);
    let pe = position(&f[JOINTS - 1]);
    let mut j = Matrix6::zeros();
    for i in 0..JOINTS {
        let (z, p) = if i == 0 {
            (Vector3::z(), Vector3::zeros())
        } else {
            (
                rotation(&f[i - 1]).column(2).into_owned(),
                position(&f[i - 1]),
            )
        };
        let lin = z.cross(&(pe - p));
        for r in 0..3 {
            j[(r, i)] = lin[r];
            j[(r + 3, i)] = z[r];
        }
    }
    j
}

/// Yoshikawa's manipulability √det(J Jᵀ): zero at a singularity.
pub fn manipulability(j: &Matrix6<f64>) -> f64 {
    (j * j.transpose()).determinant().max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_pose_by_hand() {
        // q = 0: the arm lies along −x; the flange sits at x = a2 + a3, y = −(d4 + d6), z = d1 − d5.
        let t = forward(&[0.0; 6]);
        let p = position(&t);
        assert!((p.x - (-0.425 - 0.39225)).abs() < 1e-12);
        assert!((p.y - (-(0.10915 + 0.0823))).abs() < 1e-12);
        assert!((p.z - (0.089159 - 0.09465)).abs() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let q = [0.3, -1.1, 1.4, -0.7, 1.2, 0.5];
        let j = jacobian(&q);
        let h = 1e-7;
        for i in 0..6 {
            let mut qp = q;
            qp[i] += h;
            let dp = (position(&forward(&qp)) - position(&forward(&q))) / h;
            for r in 0..3 {
                assert!((dp[r] - j[(r, i)]).abs() < 1e-5, "joint {i} row {r}");
            }
            // Angular part: dR Rᵀ / h = [ω]×.
            let dr = (rotation(&forward(&qp)) - rotation(&forward(&q))) / h;
            let w = dr * rotation(&forward(&q)).transpose();
            let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            for r in 0..3 {
                assert!((omega[r] - j[(r + 3, i)]).abs() < 1e-5, "joint {i} ω{r}");
            }
        }
        assert!(manipulability(&j) > 1e-4);
        // Wrist singularity: q5 = 0 aligns joints 4 and 6.
        let sing = jacobian(&[0.3, -1.1, 1.4, -0.7, 0.0, 0.5]);
        assert!(manipulability(&sing) < 1e-6, "{}", manipulability(&sing));
    }
}
