//! The simulated UR5 as a [`Platform`] (ur5-sim): the arm in its scene with its own
//! Commander, since its painting mapper turns gestures into motion on its own clock.

use super::kinematics::{forward, position, rotation};
use super::sim::{Ur5Sim, CONTROL_DT_S, HOME, HOME_PRESET};
use crate::control::ur5::{Ur5Command, Ur5Mapper, Ur5Mapping};
use crate::control::{Commander, ImuCalibration, WatchdogConfig};
use crate::platform::{
    Drive, Platform, PlatformEntry, PlatformKind, PlatformSettings, PlatformStatus, Steer, Step,
};

/// ur5-sim in the registry.
pub static UR5_SIM: PlatformEntry = PlatformEntry {
    name: "ur5-sim",
    about: "the simulated UR5 painting arm",
    real: false,
    radio: false,
    verb: "move the arm",
    build: |settings, _| Ok(Box::new(Ur5Station::new(settings.ur5, settings.imu))),
};

/// The simulated UR5 with its own Commander.
pub struct Ur5Station {
    /// Gestures and armband → painting commands, behind the watchdog.
    pub commander: Commander<Ur5Mapper>,
    /// The arm in its scene.
    pub sim: Ur5Sim,
    /// The last command applied.
    pub last: Option<Ur5Command>,
    /// Tool position error, m.
    pub e_p_m: f64,
    /// Angle to the active preset's orientation, degrees.
    pub angle_deg: f64,
    pending_s: f64,
}

impl Ur5Station {
    /// The arm at home, holding its pose, with the user's command settings and the forearm's
    /// calibrated neutral pose (the first attitude seen when there is none).
    pub fn new(mapping: Ur5Mapping, imu: Option<ImuCalibration>) -> Ur5Station {
        let p0 = forward(&HOME);
        let mut station = Ur5Station {
            commander: Commander::new(
                Ur5Mapper::new(mapping, [p0[(0, 3)], p0[(1, 3)], p0[(2, 3)]], HOME_PRESET),
                WatchdogConfig::default(),
            ),
            sim: Ur5Sim::new(super::Ur5Gains::default(), HOME),
            last: None,
            e_p_m: 0.0,
            angle_deg: 0.0,
            pending_s: 0.0,
        };
        station.use_imu_calibration(imu);
        station
    }

    fn use_imu_calibration(&mut self, imu: Option<ImuCalibration>) {
        self.commander.mapping.neutral = imu.map(|c| c.neutral);
    }
}

impl Platform for Ur5Station {
    fn kind(&self) -> PlatformKind {
        &UR5_SIM
    }

    fn steering(&self) -> &dyn Steer {
        &self.commander
    }

    fn steering_mut(&mut self) -> &mut dyn Steer {
        &mut self.commander
    }

    /// The mapping's safe state: the arm holds, gun off, from the next step on.
    fn make_safe_now(&mut self, _now_s: f64) {
        use crate::control::Mapping;
        self.commander.mapping.make_safe();
    }

    fn step(&mut self, drive: Drive) -> Step {
        let (command, safety) = self.commander.command(drive.now_s);
        // Disarmed or stopped: the arm holds (zero joint speed, gun off).
        let applied = if drive.armed {
            self.commander.mapping.step(drive.dt_s);
            command
        } else {
            Ur5Command {
                hold: true,
                gun_on: false,
                ..command
            }
        };
        self.pending_s += drive.dt_s;
        while self.pending_s >= CONTROL_DT_S - 1e-9 {
            self.pending_s -= CONTROL_DT_S;
            self.sim.step(&applied);
        }
        self.last = Some(applied);
        let tool = forward(&self.sim.controller.q);
        self.e_p_m = (nalgebra::Vector3::from(applied.p_ref) - position(&tool)).norm();
        let rel =
            super::scene::preset_rotation(applied.preset_active) * rotation(&tool).transpose();
        self.angle_deg = nalgebra::Rotation3::from_matrix_unchecked(rel)
            .angle()
            .to_degrees();
        Step {
            safety,
            handed: None,
        }
    }

    fn status(&self) -> PlatformStatus<'_> {
        PlatformStatus {
            ur5: Some(self),
            ..PlatformStatus::of(self.kind())
        }
    }

    fn stop_words(&self) -> &'static str {
        "STOP — the arm holds, gun off; disarmed."
    }

    fn mode(&self) -> Result<crate::control::HeliMode, &'static str> {
        Err("the UR5 has no modes: fist toggles the gun, waveIn/waveOut select a preset, pinch commits, open changes speed")
    }

    /// The reference is the tool where it stands, held, gun off: arming starts there.
    fn follow_hold(&mut self) {
        let tool = position(&forward(&self.sim.controller.q));
        self.commander.mapping.hold_at([tool[0], tool[1], tool[2]]);
    }

    /// The forearm's neutral pose only: the arm keeps its mapping until it is switched to
    /// again (a new mapping mid-stroke would jump the tool).
    fn use_settings(&mut self, settings: &PlatformSettings) {
        self.use_imu_calibration(settings.imu);
    }

    fn gesture_help(&self) -> Vec<String> {
        let m = self.commander.mapping.mapping;
        vec![
            format!("[gestures → {}] (when armed)", self.kind().name),
            "  fist       paint gun on / off".into(),
            "  wave out   next orientation preset (wave in: previous)".into(),
            "  pinch      turn the tool to the preset chosen".into(),
            format!(
                "  open       speed {:.2} ↔ {:.2} m/s",
                m.speeds_mps[0], m.speeds_mps[1]
            ),
            format!(
                "  forearm    yaw / roll / pitch past ±{:.0}°",
                m.angle_limit_deg
            ),
            "             move the tool along x / y / z".into(),
        ]
    }
}
