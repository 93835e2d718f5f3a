//! The 3-DOF tandem helicopter's rigid-body model (paper eqs. 3–6) with viscous damping, motor
//! saturation and the mechanical stops, integrated with RK4.
//!
//! ```text
//! F_f = (F_sum + F_dif)/2,  F_b = (F_sum − F_dif)/2                      (3)
//! I_ρ ρ̈ = L_H F_dif − b_ρ ρ̇                                              (4)
//! I_ε ε̈ = L_M cos ρ F_sum − T_g cos ε − b_ε ε̇                            (5)
//! I_λ λ̈ = L_M cos ε sin ρ F_sum − b_λ λ̇                                  (6)
//! ```
//! T_g is the net gravity moment about the elevation axis. The paper writes it as
//! (L_M m_H − L_W m_W)·g; Quanser's published parameter set (the default here) has the
//! counterweight's moment the larger of the two and its own nonlinear model (`nl_heliQ`) applies
//! T_g = g·(L_W m_W − L_M m_H) = 1.17 N·m as the moment the thrust must lift, so the default rig
//! needs 1.77 N to hover (7.46 V per motor at K_f = 0.1188 N/V, Quanser's V_op). We follow
//! Quanser: [`HeliParams::gravity_torque_nm`] is that moment, and must be positive.

use super::params::HeliParams;

/// The helicopter's state: angles in radians, rates in rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeliState {
    /// Travel λ (rotation about the vertical axis), rad.
    pub travel_rad: f64,
    /// Elevation ε (arm above level), rad.
    pub elevation_rad: f64,
    /// Pitch ρ (body about the arm), rad; positive pitch pushes travel positive.
    pub pitch_rad: f64,
    /// dλ/dt, rad/s.
    pub travel_rate: f64,
    /// dε/dt, rad/s.
    pub elevation_rate: f64,
    /// dρ/dt, rad/s.
    pub pitch_rate: f64,
}

/// The two propeller thrusts, newtons.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorForces {
    /// Front motor thrust F_f, N.
    pub front_n: f64,
    /// Back motor thrust F_b, N.
    pub back_n: f64,
}

impl MotorForces {
    /// Eq. 3: from the sum and difference of thrusts.
    pub fn from_sum_dif(sum_n: f64, dif_n: f64) -> MotorForces {
        MotorForces {
            front_n: (sum_n + dif_n) / 2.0,
            back_n: (sum_n - dif_n) / 2.0,
        }
    }

    /// Each thrust clamped to the motors' range (a non-finite thrust becomes the minimum).
    pub fn saturated(&self, p: &HeliParams) -> MotorForces {
        let s = |f: f64| {
            if f.is_finite() {
                f.clamp(p.motor_force_min_n, p.motor_force_max_n)
            } else {
                p.motor_force_min_n
            }
        };
        MotorForces {
            front_n: s(self.front_n),
            back_n: s(self.back_n),
        }
    }

    /// F_sum = F_f + F_b, N.
    pub fn sum_n(&self) -> f64 {
        self.front_n + self.back_n
    }

    /// F_dif = F_f − F_b, N.
    pub fn dif_n(&self) -> f64 {
        self.front_n - self.back_n
    }
}

/// Accelerations (λ̈, ε̈, ρ̈) in rad/s² at a state and (already saturated) thrusts.
pub fn accelerations(p: &HeliParams, s: &HeliState, f: &MotorForces) -> [f64; 3] {
    let (sum, dif) = (f.sum_n(), f.dif_n());
    let pitch_acc = (p.arm_motor_m * dif - p.damping_pitch * s.pitch_rate) / p.inertia_pitch;
    let elev_acc = (p.arm_body_m * s.pitch_rad.cos() * sum
        - p.gravity_torque_nm() * s.elevation_rad.cos()
        - p.damping_elevation * s.elevation_rate)
        / p.inertia_elevation;
    let travel_acc = (p.arm_body_m * s.elevation_rad.cos() * s.pitch_rad.sin() * sum
        - p.damping_travel * s.travel_rate)
        / p.inertia_travel;
    [travel_acc, elev_acc, pitch_acc]
}

fn derivative(p: &HeliParams, s: &HeliState, f: &MotorForces) -> [f64; 6] {
    let [a_t, a_e, a_p] = accelerations(p, s, f);
    [s.travel_rate, s.elevation_rate, s.pitch_rate, a_t, a_e, a_p]
}

fn offset(s: &HeliState, k: &[f64; 6], h: f64) -> HeliState {
    HeliState {
        travel_rad: s.travel_rad + h * k[0],
        elevation_rad: s.elevation_rad + h * k[1],
        pitch_rad: s.pitch_rad + h * k[2],
        travel_rate: s.travel_rate + h * k[3],
        elevation_rate: s.elevation_rate + h * k[4],
        pitch_rate: s.pitch_rate + h * k[5],
    }
}

/// One RK4 step of `dt_s` seconds with the thrusts saturated first, then the mechanical stops
/// (elevation and pitch; travel turns freely on its slip ring): an angle past a stop is put on
/// it and its rate into the stop is zeroed (an inelastic stop).
pub fn rk4_step(p: &HeliParams, s: &HeliState, forces: &MotorForces, dt_s: f64) -> HeliState {
    let f = forces.saturated(p);
    let k1 = derivative(p, s, &f);
    let k2 = derivative(p, &offset(s, &k1, dt_s / 2.0), &f);
    let k3 = derivative(p, &offset(s, &k2, dt_s / 2.0), &f);
    let k4 = derivative(p, &offset(s, &k3, dt_s), &f);
    let mut k = [0.0; 6];
    for i in 0..6 {
        k[i] = (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0;
    }
    let mut n = offset(s, &k, dt_s);
    let (e_lo, e_hi) = (
        p.elevation_min_deg.to_radians(),
        p.elevation_max_deg.to_radians(),
    );
    if n.elevation_rad < e_lo {
        n.elevation_rad = e_lo;
        n.elevation_rate = n.elevation_rate.max(0.0);
    } else if n.elevation_rad > e_hi {
        n.elevation_rad = e_hi;
        n.elevation_rate = n.elevation_rate.min(0.0);
    }
    let p_max = p.pitch_limit_deg.to_radians();
    if n.pitch_rad.abs() > p_max {
        n.pitch_rad = n.pitch_rad.clamp(-p_max, p_max);
        if n.pitch_rad * n.pitch_rate > 0.0 {
            n.pitch_rate = 0.0;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn undamped() -> HeliParams {
        HeliParams {
            damping_elevation: 0.0,
            damping_pitch: 0.0,
            damping_travel: 0.0,
            ..HeliParams::default()
        }
    }

    #[test]
    fn hover_trim_force_holds_level_elevation() {
        let p = HeliParams::default();
        let trim = p.hover_force_sum_n();
        // By hand: T_g = 9.81·(0.4699·1.87 − 0.6604·1.15) = 1.16988 N·m; /L_M = 1.77147 N.
        assert!((trim - 1.771_47).abs() < 1e-4, "{trim}");
        let mut s = HeliState::default();
        let f = MotorForces::from_sum_dif(trim, 0.0);
        for _ in 0..5000 {
            s = rk4_step(&p, &s, &f, 1e-3);
        }
        assert!(s.elevation_rad.abs() < 1e-9 && s.travel_rad.abs() < 1e-12);
    }

    #[test]
    fn free_fall_of_elevation_starts_at_minus_tg_over_ie() {
        let p = undamped();
        let s = HeliState::default();
        let [_, a_e, _] = accelerations(&p, &s, &MotorForces::default());
        let by_hand = -p.gravity_torque_nm() / p.inertia_elevation;
        assert!((a_e - by_hand).abs() < 1e-12);
        // Falls until the lower stop and rests on it.
        let mut s = s;
        for _ in 0..3000 {
            s = rk4_step(&p, &s, &MotorForces::default(), 1e-3);
        }
        assert!((s.elevation_rad - p.elevation_min_deg.to_radians()).abs() < 1e-12);
        assert_eq!(s.elevation_rate, 0.0);
        // Short fall from level with no thrust: ε(t) ≈ ½ ε̈ t² while cos ε ≈ 1.
        let mut s = HeliState::default();
        for _ in 0..100 {
            s = rk4_step(&p, &s, &MotorForces::default(), 1e-3);
        }
        assert!((s.elevation_rad - 0.5 * by_hand * 0.01).abs() < 1e-5);
    }

    #[test]
    fn travel_acceleration_at_a_given_pitch() {
        let p = undamped();
        let s = HeliState {
            pitch_rad: 10f64.to_radians(),
            elevation_rad: 5f64.to_radians(),
            ..Default::default()
        };
        let f = MotorForces::from_sum_dif(2.0, 0.0);
        let [a_t, _, a_p] = accelerations(&p, &s, &f);
        let by_hand =
            0.6604 * 5f64.to_radians().cos() * 10f64.to_radians().sin() * 2.0 / p.inertia_travel;
        assert!((a_t - by_hand).abs() < 1e-12);
        assert_eq!(a_p, 0.0);
    }

    #[test]
    fn linearisation_matches_quanser_a_and_b() {
        // setup_embed_heli.m: |A(6,2)| = |(2 m_f La − m_w Lw) g| / Jt (travel per pitch at
        // hover), B(5,1) = Kf/(2 m_f Lh) per volt = Lh/Jp per newton, B(4,1) = La Kf / Je.
        let p = undamped();
        let trim = MotorForces::from_sum_dif(p.hover_force_sum_n(), 0.0);
        let h = 1e-6;
        let tilted = HeliState {
            pitch_rad: h,
            ..Default::default()
        };
        let d_travel = accelerations(&p, &tilted, &trim)[0] / h;
        let (mf, la, lw, mw, lh): (f64, f64, f64, f64, f64) =
            (1.15 / 2.0, 0.6604, 0.4699, 1.87, 0.1778);
        let jt = 2.0 * mf * la * la + 2.0 * mf * lh * lh + mw * lw * lw;
        let a62 = ((2.0 * mf * la - mw * lw) * 9.81 / jt).abs();
        assert!((d_travel - a62).abs() < 1e-6, "{d_travel} vs {a62}");
        let kf = 0.1188;
        let per_volt_pitch = accelerations(
            &p,
            &HeliState::default(),
            &MotorForces {
                front_n: trim.front_n + kf,
                back_n: trim.back_n,
            },
        )[2];
        assert!((per_volt_pitch - kf / (2.0 * mf * lh)).abs() < 1e-9);
        let per_volt_elev = accelerations(
            &p,
            &HeliState::default(),
            &MotorForces {
                front_n: trim.front_n + kf,
                back_n: trim.back_n,
            },
        )[1];
        let je = mw * lw * lw + 2.0 * mf * la * la;
        assert!((per_volt_elev - la * kf / je).abs() < 1e-9);
    }

    #[test]
    fn thrust_saturates_and_stops_hold() {
        let p = HeliParams::default();
        let f = MotorForces {
            front_n: 100.0,
            back_n: f64::NAN,
        }
        .saturated(&p);
        assert_eq!(
            (f.front_n, f.back_n),
            (p.motor_force_max_n, p.motor_force_min_n)
        );
        let mut s = HeliState::default();
        for _ in 0..5000 {
            s = rk4_step(&p, &s, &MotorForces::from_sum_dif(3.0, 1.0), 1e-3);
        }
        assert!(s.pitch_rad <= p.pitch_limit_deg.to_radians() + 1e-12);
        assert!(s.elevation_rad <= p.elevation_max_deg.to_radians() + 1e-12);
    }
}
