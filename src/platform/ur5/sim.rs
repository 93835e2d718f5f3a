//! The simulated UR5: its controller at 100 Hz on simulated time, the rapier scene, the paint
//! gun; and the paper's square-path painting task driven by a scripted stream of gestures and
//! armband angles through the Commander, with its figures.

use super::controller::{Ur5Controller, Ur5Gains};
use super::kinematics::{forward, position, rotation, Joints};
use super::scene::{preset_rotation, Ur5Scene, WALL_X};
use crate::control::attitude::Attitude;
use crate::control::script::{ControlScript, ScriptEvent};
use crate::control::ur5::{Ur5Command, Ur5Mapper, Ur5Mapping};
use crate::control::{Commander, Mapping, SafetyState, WatchdogConfig};
use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Serialize;

/// The arm's start pose: elbow up, tool down, in front of the base.
pub const HOME: Joints = [0.0, -1.2, 1.5, -1.87, -1.57, 0.0];

/// The preset matching [`HOME`]'s orientation (tool down: the floor panel's).
pub const HOME_PRESET: usize = 1;

/// Controller step, seconds (100 Hz).
pub const CONTROL_DT_S: f64 = 0.01;

/// The simulated arm in its scene.
pub struct Ur5Sim {
    /// Controller and joint state.
    pub controller: Ur5Controller,
    /// The rapier scene.
    pub scene: Ur5Scene,
    /// Why the arm stopped (a link touched this), if it did.
    pub stopped_by: Option<&'static str>,
}

/// One recorded instant of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ur5Sample {
    /// Time, seconds.
    pub t_s: f64,
    /// Tool position, m.
    pub p: [f64; 3],
    /// Position reference, m.
    pub p_ref: [f64; 3],
    /// ‖e_p‖, m.
    pub e_p_m: f64,
    /// ‖e_o‖ (sin of the orientation error angle).
    pub e_o: f64,
    /// Angle between the tool and its reference orientation, degrees.
    pub angle_deg: f64,
    /// Gun on.
    pub gun_on: bool,
    /// The watchdog's state.
    pub safety: SafetyState,
}

fn rotvec(r: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

impl Ur5Sim {
    /// The arm at `q` in a fresh scene.
    pub fn new(gains: Ur5Gains, q: Joints) -> Ur5Sim {
        Ur5Sim {
            controller: Ur5Controller::new(gains, q),
            scene: Ur5Scene::new(&q),
            stopped_by: None,
        }
    }

    /// Advance one control step toward `cmd` (zero joint speed when holding or stopped).
    pub fn step(&mut self, cmd: &Ur5Command) {
        if cmd.hold || self.stopped_by.is_some() {
            return;
        }
        let p_d = Vector3::from(cmd.p_ref);
        let r_d = preset_rotation(cmd.preset_active);
        let v_d = Vector3::from(cmd.v_ref);
        let s = self.controller.command(&p_d, &r_d, &v_d, &Vector3::zeros());
        let before = self.controller.q;
        self.controller.integrate(&s.qdot, CONTROL_DT_S);
        if let Some(hit) = self.scene.update(&self.controller.q) {
            // A link touches the scene: back to the last free pose and stop.
            self.controller.q = before;
            self.scene.update(&before);
            self.stopped_by = Some(hit);
            return;
        }
        if cmd.gun_on {
            self.scene.spray(&forward(&self.controller.q));
        }
    }
}

/// The square task's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SquareReport {
    /// Mean of ‖e_p‖² while the square is traced, m² (eq. 17).
    pub position_mse_m2: f64,
    /// Largest ‖e_p‖ while tracing, m.
    pub position_max_m: f64,
    /// Orientation change at the preset commit, degrees.
    pub orientation_step_deg: f64,
    /// Time from the commit until the orientation error stays under 2 % of the step, s.
    pub orientation_settling_s: Option<f64>,
    /// Largest excursion past the new orientation, percent of the step.
    pub orientation_overshoot_pct: f64,
    /// Paint points on the wall (y, z), m.
    pub painted_yz: Vec<[f64; 2]>,
    /// The arm stopped on contact with this surface, if it did.
    pub stopped_by: Option<&'static str>,
    /// The recording.
    pub samples: Vec<Ur5Sample>,
}

/// The scripted stream of the square task: select and commit the wall preset (waveIn, pinch),
/// approach the wall (yaw), speed up (open), gun on (fist), trace a 0.1 m square with roll and
/// pitch, gun off. Times in seconds.
pub fn square_script() -> ControlScript {
    let text = "\
0 imu 0 0 0
1 waveIn
2 pinch
9 imu 0 0 -25
13 imu 0 0 0
14 open
15 fist
16 imu 25 0 0
21 imu 0 25 0
26 imu -25 0 0
31 imu 0 -25 0
36 imu 0 0 0
37 fist
40 end
";
    ControlScript::parse(text, "square task").unwrap_or(ControlScript {
        steps: Vec::new(),
        duration_s: 0.0,
    })
}

/// Run a script on the simulated UR5 through the Commander (recognition outputs simulated every
/// 0.2 s with full confidence, except between `stop` and `resume`).
pub fn run_square(script: &ControlScript, gains: Ur5Gains) -> SquareReport {
    let mut sim = Ur5Sim::new(gains, HOME);
    let start = forward(&HOME);
    let p0 = position(&start);
    let mut commander = Commander::new(
        Ur5Mapper::new(Ur5Mapping::default(), [p0.x, p0.y, p0.z], HOME_PRESET),
        WatchdogConfig::default(),
    );
    let mut samples = Vec::new();
    let mut next = 0;
    let mut outputs = true;
    let mut next_output = 0.0;
    let mut attitude: Option<Attitude> = None;
    let mut commit: Option<(f64, Vector3<f64>)> = None;
    let mut tracing: Option<(f64, f64)> = None;
    let mut gun_started = None;
    // Signed orientation error along the commit's axis (negative: past the new preset).
    let mut along: Vec<(f64, f64)> = Vec::new();
    let n = (script.duration_s / CONTROL_DT_S).round() as usize;
    for k in 0..=n {
        let t = k as f64 * CONTROL_DT_S;
        if outputs && t + 1e-9 >= next_output {
            commander.on_output(t, 1.0);
            next_output += 0.2;
        }
        while next < script.steps.len() && script.steps[next].0 <= t + 1e-9 {
            match script.steps[next].1 {
                ScriptEvent::Gesture(g) => {
                    let before = commander.mapping.current().preset_active;
                    commander.on_gesture(t, g);
                    let c = commander.mapping.current();
                    if c.preset_active != before {
                        let r_e = rotation(&forward(&sim.controller.q));
                        let err = rotvec(&(preset_rotation(c.preset_active) * r_e.transpose()));
                        commit = Some((t, err));
                    }
                    if g == crate::gesture::Gesture::Fist {
                        if c.gun_on {
                            gun_started = Some(t);
                        } else if let Some(s) = gun_started.take() {
                            tracing = Some((s, t));
                        }
                    }
                }
                ScriptEvent::Attitude(a) => attitude = Some(a),
                ScriptEvent::Stop => outputs = false,
                ScriptEvent::Resume => {
                    outputs = true;
                    next_output = t;
                }
                ScriptEvent::End => {}
            }
            next += 1;
        }
        if let Some(a) = attitude {
            commander.on_attitude(t, a);
        }
        let (cmd, safety) = commander.command(t);
        commander.mapping.step(CONTROL_DT_S);
        sim.step(&cmd);
        let tool = forward(&sim.controller.q);
        let p = position(&tool);
        let r_d = preset_rotation(cmd.preset_active);
        let rel = r_d * rotation(&tool).transpose();
        let e_p = Vector3::from(cmd.p_ref) - p;
        if let Some((t0, err0)) = commit {
            if t >= t0 {
                along.push((t, rotvec(&rel).dot(&(err0 / err0.norm().max(1e-12)))));
            }
        }
        samples.push(Ur5Sample {
            t_s: t,
            p: [p.x, p.y, p.z],
            p_ref: cmd.p_ref,
            e_p_m: e_p.norm(),
            e_o: super::controller::orientation_error(&r_d, &rotation(&tool)).norm(),
            angle_deg: rotvec(&rel).norm().to_degrees(),
            gun_on: cmd.gun_on,
            safety,
        });
    }
    let (mse, max) = match tracing {
        Some((a, b)) => {
            let seg: Vec<f64> = samples
                .iter()
                .filter(|s| s.t_s >= a && s.t_s <= b)
                .map(|s| s.e_p_m)
                .collect();
            (
                seg.iter().map(|e| e * e).sum::<f64>() / seg.len().max(1) as f64,
                seg.iter().copied().fold(0.0, f64::max),
            )
        }
        None => (f64::NAN, f64::NAN),
    };
    let (step_deg, settling, overshoot) = match commit {
        Some((t0, err0)) => {
            let theta0 = err0.norm();
            let band = 0.02 * theta0;
            let last_out = samples
                .iter()
                .filter(|s| s.t_s >= t0 && s.angle_deg.to_radians() > band)
                .map(|s| s.t_s)
                .fold(None, |_, t| Some(t));
            let end = samples.last().map_or(t0, |s| s.t_s);
            let settle = match last_out {
                None => Some(0.0),
                Some(t) if t >= end => None,
                Some(t) => Some(t - t0 + CONTROL_DT_S),
            };
            let past = along.iter().map(|(_, v)| -v).fold(0.0f64, f64::max);
            (
                theta0.to_degrees(),
                settle,
                100.0 * past / theta0.max(1e-12),
            )
        }
        None => (0.0, None, 0.0),
    };
    let painted = sim
        .scene
        .paint
        .iter()
        .filter(|p| (p[0] - WALL_X).abs() < 1e-3)
        .map(|p| [p[1], p[2]])
        .collect();
    SquareReport {
        position_mse_m2: mse,
        position_max_m: max,
        orientation_step_deg: step_deg,
        orientation_settling_s: settling,
        orientation_overshoot_pct: overshoot,
        painted_yz: painted,
        stopped_by: sim.stopped_by,
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_square_task_paints_a_square_on_the_wall() {
        let r = run_square(&square_script(), Ur5Gains::default());
        assert_eq!(r.stopped_by, None);
        assert!(
            (r.orientation_step_deg - 90.0).abs() < 10.0,
            "{}",
            r.orientation_step_deg
        );
        let settle = r.orientation_settling_s.expect("settles");
        assert!(
            settle < 5.0,
            "orientation settling {settle:.2} s (paper: < 5 s)"
        );
        assert!(
            r.orientation_overshoot_pct < 1.0,
            "{:.2} %",
            r.orientation_overshoot_pct
        );
        assert!(r.position_max_m < 0.01, "{}", r.position_max_m);
        assert!(
            r.painted_yz.len() > 1000,
            "{} paint points",
            r.painted_yz.len()
        );
        let (ys, zs): (Vec<f64>, Vec<f64>) = r.painted_yz.iter().map(|p| (p[0], p[1])).unzip();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        assert!(
            (span(&ys) - 0.1).abs() < 0.01 && (span(&zs) - 0.1).abs() < 0.01,
            "{} × {}",
            span(&ys),
            span(&zs)
        );
    }
}
