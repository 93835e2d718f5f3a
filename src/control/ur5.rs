//! Gestures and forearm attitude → UR5 painting commands (the paper's mapping):
//! fist toggles the paint gun; waveIn / waveOut cycle through three orientation presets (one per
//! surface) and pinch commits the selected one; open toggles the speed 0.01 ↔ 0.02 m/s; the
//! armband's angles beyond ± a limit from the neutral pose move the position reference along x
//! (yaw), y (roll) and z (pitch) at that speed. The reference stays inside a workspace box.

use super::attitude::Attitude;
use super::Mapping;
use crate::gesture::Gesture;
use serde::{Deserialize, Serialize};

/// Number of orientation presets.
pub const PRESETS: usize = 3;

/// Names of the presets (the surface each one faces).
pub const PRESET_NAMES: [&str; PRESETS] = ["wall (Y–Z)", "floor panel", "side wall (X–Z)"];

/// What the UR5 is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ur5Command {
    /// Position reference of the tool, m, base frame.
    pub p_ref: [f64; 3],
    /// Reference velocity (feed-forward), m/s.
    pub v_ref: [f64; 3],
    /// The committed orientation preset.
    pub preset_active: usize,
    /// The preset selected (waveIn/waveOut) but not committed yet.
    pub preset_selected: usize,
    /// Paint gun on.
    pub gun_on: bool,
    /// Speed of armband moves, m/s.
    pub speed_mps: f64,
    /// Safe: zero joint speed, gun off.
    pub hold: bool,
}

/// Settings of the UR5 mapping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ur5Mapping {
    /// Armband angle beyond which the reference moves, degrees.
    pub angle_limit_deg: f64,
    /// The two speeds open toggles between, m/s.
    pub speeds_mps: [f64; 2],
    /// Workspace box the reference stays in: min corner, m.
    pub box_min: [f64; 3],
    /// Workspace box: max corner, m.
    pub box_max: [f64; 3],
}

impl Default for Ur5Mapping {
    fn default() -> Self {
        Ur5Mapping {
            angle_limit_deg: 15.0,
            speeds_mps: [0.01, 0.02],
            // The painting wall is at x = −0.75: the tool stays 5 cm clear of it.
            box_min: [-0.70, -0.55, 0.05],
            box_max: [0.70, 0.55, 0.90],
        }
    }
}

impl Ur5Mapping {
    /// Check the values are finite and sensible (a profile is hand-editable).
    pub fn validate(&self) -> Result<(), String> {
        if !(self.angle_limit_deg.is_finite() && (1.0..=80.0).contains(&self.angle_limit_deg)) {
            return Err(format!(
                "angle_limit_deg = {} is outside 1..80",
                self.angle_limit_deg
            ));
        }
        for v in self.speeds_mps {
            if !(v.is_finite() && v > 0.0 && v <= 0.25) {
                return Err(format!("speeds_mps has {v}: each must be in (0, 0.25] m/s"));
            }
        }
        for i in 0..3 {
            let (lo, hi) = (self.box_min[i], self.box_max[i]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -0.85 && hi <= 0.95) {
                return Err(format!(
                    "box_min/box_max axis {i}: {lo}..{hi} must be ordered and inside the UR5's reach"
                ));
            }
        }
        Ok(())
    }
}

/// The UR5 mapping's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Ur5Mapper {
    /// Settings.
    pub mapping: Ur5Mapping,
    /// Neutral forearm pose (first attitude seen if not calibrated).
    pub neutral: Option<Attitude>,
    command: Ur5Command,
}

impl Ur5Mapper {
    /// A mapper holding the tool at `p_start` in orientation `preset`, gun off, slow speed.
    pub fn new(mapping: Ur5Mapping, p_start: [f64; 3], preset: usize) -> Ur5Mapper {
        let preset = preset.min(PRESETS - 1);
        let mut m = Ur5Mapper {
            mapping,
            neutral: None,
            command: Ur5Command {
                p_ref: p_start,
                v_ref: [0.0; 3],
                preset_active: preset,
                preset_selected: preset,
                gun_on: false,
                speed_mps: mapping.speeds_mps[0],
                hold: false,
            },
        };
        m.clamp();
        m
    }

    fn clamp(&mut self) {
        for i in 0..3 {
            let v = self.command.p_ref[i];
            let (lo, hi) = (self.mapping.box_min[i], self.mapping.box_max[i]);
            self.command.p_ref[i] = if v.is_finite() {
                v.clamp(lo, hi)
            } else {
                (lo + hi) / 2.0
            };
        }
    }

    /// Hold the tool at `p` (metres, the base frame; clamped to the box): no velocity, gun
    /// off, held until the next gesture or attitude.
    pub fn hold_at(&mut self, p: [f64; 3]) {
        self.command.p_ref = p;
        self.command.v_ref = [0.0; 3];
        self.command.gun_on = false;
        self.command.hold = true;
        self.clamp();
    }

    /// Move the reference along its velocity for `dt_s` (the caller's clock), clamped.
    pub fn step(&mut self, dt_s: f64) {
        if self.command.hold || !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        for i in 0..3 {
            self.command.p_ref[i] += self.command.v_ref[i] * dt_s;
        }
        self.clamp();
    }
}

impl Mapping for Ur5Mapper {
    type Command = Ur5Command;

    fn on_gesture(&mut self, gesture: Gesture) {
        let c = &mut self.command;
        c.hold = false;
        match gesture {
            Gesture::Fist => c.gun_on = !c.gun_on,
            Gesture::WaveOut => c.preset_selected = (c.preset_selected + 1) % PRESETS,
            Gesture::WaveIn => c.preset_selected = (c.preset_selected + PRESETS - 1) % PRESETS,
            Gesture::Pinch => c.preset_active = c.preset_selected,
            Gesture::Open => {
                let [slow, fast] = self.mapping.speeds_mps;
                c.speed_mps = if c.speed_mps == slow { fast } else { slow };
            }
            Gesture::NoGesture => {}
        }
    }

    fn on_attitude(&mut self, attitude: Attitude) {
        // An attitude applied is the operator's input as a gesture is: it ends the safe hold
        // (else after a stop or a watchdog trip the forearm moved nothing until a gesture).
        self.command.hold = false;
        let neutral = *self.neutral.get_or_insert(attitude);
        let rel = attitude.relative_to(&neutral);
        let lim = self.mapping.angle_limit_deg;
        let dir = |a: f64| {
            if a > lim {
                1.0
            } else if a < -lim {
                -1.0
            } else {
                0.0
            }
        };
        let s = self.command.speed_mps;
        self.command.v_ref = [
            s * dir(rel.yaw_deg),
            s * dir(rel.roll_deg),
            s * dir(rel.pitch_deg),
        ];
    }

    fn current(&self) -> Ur5Command {
        self.command
    }

    fn make_safe(&mut self) -> Ur5Command {
        self.command.v_ref = [0.0; 3];
        self.command.gun_on = false;
        self.command.hold = true;
        self.command
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gestures_map_as_the_paper() {
        let mut m = Ur5Mapper::new(Ur5Mapping::default(), [0.3, 0.0, 0.4], 0);
        m.on_gesture(Gesture::Fist);
        assert!(m.current().gun_on);
        m.on_gesture(Gesture::WaveIn);
        assert_eq!(
            (m.current().preset_selected, m.current().preset_active),
            (2, 0)
        );
        m.on_gesture(Gesture::Pinch);
        assert_eq!(m.current().preset_active, 2);
        m.on_gesture(Gesture::WaveOut);
        assert_eq!(m.current().preset_selected, 0);
        m.on_gesture(Gesture::Open);
        assert_eq!(m.current().speed_mps, 0.02);
        m.on_gesture(Gesture::Open);
        assert_eq!(m.current().speed_mps, 0.01);
        let safe = m.make_safe();
        assert!(safe.hold && !safe.gun_on);
    }

    #[test]
    fn armband_angles_beyond_the_limit_move_the_reference_inside_the_box() {
        let mut m = Ur5Mapper::new(Ur5Mapping::default(), [0.3, 0.0, 0.4], 0);
        m.on_attitude(Attitude::default());
        m.on_attitude(Attitude {
            roll_deg: 20.0,
            pitch_deg: -20.0,
            yaw_deg: 10.0,
        });
        assert_eq!(m.current().v_ref, [0.0, 0.01, -0.01]);
        m.step(2.0);
        let p = m.current().p_ref;
        assert!((p[1] - 0.02).abs() < 1e-12 && (p[2] - 0.38).abs() < 1e-12);
        m.step(1e6);
        assert_eq!(m.current().p_ref[2], 0.05);
        m.make_safe();
        m.step(1.0);
        assert_eq!(m.current().p_ref[2], 0.05);
    }
}
