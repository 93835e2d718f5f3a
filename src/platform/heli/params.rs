//! The helicopter rig's physical parameters (a TOML file; defaults: Quanser's published 3-DOF
//! helicopter, `setup_heli_3d_configuration.m`).

use serde::{Deserialize, Serialize};
use std::path::Path;

/// A parameter file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for this table.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value is out of its physical range.
    #[error("{path}: {field} = {value} is not allowed ({why})")]
    Invalid {
        /// The file (or "defaults").
        path: String,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
}

/// Masses, lengths, inertias, damping, motor range and stops. SI units: kg, m, kg·m², N·m·s/rad,
/// N; angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeliParams {
    /// m_H: the body with both motor-propeller assemblies, kg (Quanser 1.15).
    pub mass_body_kg: f64,
    /// m_W: the counterweight, kg (Quanser 1.87).
    pub mass_counterweight_kg: f64,
    /// L_M: elevation (travel) axis to the body, m (Quanser L_a = 26 in = 0.6604).
    pub arm_body_m: f64,
    /// L_W: elevation axis to the counterweight, m (Quanser 18.5 in = 0.4699).
    pub arm_counterweight_m: f64,
    /// L_H: pitch axis to each motor, m (Quanser 7 in = 0.1778).
    pub arm_motor_m: f64,
    /// Gravitational acceleration, m/s².
    pub gravity_mps2: f64,
    /// I_ρ = m_H L_H², kg·m² (Quanser J_p = 0.0364).
    pub inertia_pitch: f64,
    /// I_ε = m_W L_W² + m_H L_M², kg·m² (Quanser J_e ≈ 0.91).
    pub inertia_elevation: f64,
    /// I_λ = m_H (L_M² + L_H²) + m_W L_W², kg·m² (Quanser J_t).
    pub inertia_travel: f64,
    /// Viscous damping about the pitch axis, N·m·s/rad (not in Quanser's model; a light value).
    pub damping_pitch: f64,
    /// Viscous damping about the elevation axis, N·m·s/rad.
    pub damping_elevation: f64,
    /// Viscous damping about the travel axis, N·m·s/rad.
    pub damping_travel: f64,
    /// Least thrust of one motor, N (0: the paper's BLDC propellers do not reverse).
    pub motor_force_min_n: f64,
    /// Most thrust of one motor, N (Quanser K_f·V_max = 0.1188 N/V · 24 V).
    pub motor_force_max_n: f64,
    /// Lower elevation stop, degrees (Quanser −27.5).
    pub elevation_min_deg: f64,
    /// Upper elevation stop, degrees (Quanser +27.5).
    pub elevation_max_deg: f64,
    /// Pitch stop, ± degrees (Quanser ±0.8 rad).
    pub pitch_limit_deg: f64,
}

impl Default for HeliParams {
    fn default() -> Self {
        let (m_h, m_w, l_m, l_w, l_h) = (1.15, 1.87, 26.0 * 0.0254, 18.5 * 0.0254, 7.0 * 0.0254);
        HeliParams {
            mass_body_kg: m_h,
            mass_counterweight_kg: m_w,
            arm_body_m: l_m,
            arm_counterweight_m: l_w,
            arm_motor_m: l_h,
            gravity_mps2: 9.81,
            inertia_pitch: m_h * l_h * l_h,
            inertia_elevation: m_w * l_w * l_w + m_h * l_m * l_m,
            inertia_travel: m_h * (l_m * l_m + l_h * l_h) + m_w * l_w * l_w,
            damping_pitch: 0.005,
            damping_elevation: 0.05,
            damping_travel: 0.05,
            motor_force_min_n: 0.0,
            motor_force_max_n: 0.1188 * 24.0,
            elevation_min_deg: -27.5,
            elevation_max_deg: 27.5,
            pitch_limit_deg: 0.8f64.to_degrees(),
        }
    }
}

impl HeliParams {
    /// T_g, the gravity moment the thrust must lift at level elevation, N·m (see the model).
    pub fn gravity_torque_nm(&self) -> f64 {
        self.gravity_mps2
            * (self.arm_counterweight_m * self.mass_counterweight_kg
                - self.arm_body_m * self.mass_body_kg)
    }

    /// F_sum that holds level elevation at zero pitch, N.
    pub fn hover_force_sum_n(&self) -> f64 {
        self.gravity_torque_nm() / self.arm_body_m
    }

    /// Read a parameter file (missing fields take the defaults) and check it.
    pub fn load(path: &Path) -> Result<HeliParams, ParamsError> {
        let (p, name): (HeliParams, String) = read_toml(path)?;
        p.validate(&name)?;
        Ok(p)
    }

    /// Check every value is finite and physical; `path` names the source in the error.
    pub fn validate(&self, path: &str) -> Result<(), ParamsError> {
        let bad = |field, value, why| {
            Err(ParamsError::Invalid {
                path: path.to_string(),
                field,
                value,
                why,
            })
        };
        let positive = [
            ("mass_body_kg", self.mass_body_kg),
            ("mass_counterweight_kg", self.mass_counterweight_kg),
            ("arm_body_m", self.arm_body_m),
            ("arm_counterweight_m", self.arm_counterweight_m),
            ("arm_motor_m", self.arm_motor_m),
            ("gravity_mps2", self.gravity_mps2),
            ("inertia_pitch", self.inertia_pitch),
            ("inertia_elevation", self.inertia_elevation),
            ("inertia_travel", self.inertia_travel),
            ("motor_force_max_n", self.motor_force_max_n),
            ("pitch_limit_deg", self.pitch_limit_deg),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "a finite number > 0");
            }
        }
        let non_negative = [
            ("damping_pitch", self.damping_pitch),
            ("damping_elevation", self.damping_elevation),
            ("damping_travel", self.damping_travel),
            ("motor_force_min_n", self.motor_force_min_n),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "a finite number ≥ 0");
            }
        }
        if !(self.elevation_min_deg.is_finite()
            && self.elevation_max_deg.is_finite()
            && self.elevation_min_deg < self.elevation_max_deg
            && self.elevation_min_deg > -90.0
            && self.elevation_max_deg < 90.0)
        {
            return bad(
                "elevation_min_deg",
                self.elevation_min_deg,
                "−90 < elevation_min_deg < elevation_max_deg < 90",
            );
        }
        if self.motor_force_min_n >= self.motor_force_max_n {
            return bad(
                "motor_force_min_n",
                self.motor_force_min_n,
                "below motor_force_max_n",
            );
        }
        let tg = self.gravity_torque_nm();
        if tg.is_nan() || tg <= 0.0 {
            return bad(
                "mass_counterweight_kg",
                self.mass_counterweight_kg,
                "the body must need thrust to hover: L_W·m_W > L_M·m_H (see docs)",
            );
        }
        if self.hover_force_sum_n() >= 2.0 * self.motor_force_max_n {
            return bad(
                "motor_force_max_n",
                self.motor_force_max_n,
                "two motors must be able to lift the hover load",
            );
        }
        Ok(())
    }
}

/// A rig file: the model's parameters and the embedded controller's gains, each table optional
/// (missing values take the defaults). `docs/heli-rig.toml` is the default rig written out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct RigFile {
    /// `[model]`: masses, lengths, inertias, damping, motor range, stops.
    pub model: HeliParams,
    /// `[controller]`: gains, integral band, feed-forward, rate.
    pub controller: super::controller::ControllerConfig,
}

impl RigFile {
    /// Read a rig file and check both tables.
    pub fn load(path: &Path) -> Result<RigFile, ParamsError> {
        let (rig, name): (RigFile, String) = read_toml(path)?;
        rig.model.validate(&name)?;
        rig.controller.validate(&name)?;
        Ok(rig)
    }
}

/// Read and parse a TOML file; returns the value and the path as errors name it.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<(T, String), ParamsError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
        path: name.clone(),
        source,
    })?;
    let value = toml::from_str(&text).map_err(|e| ParamsError::Toml {
        path: name.clone(),
        message: e.message().to_string() + &line_of(&text, e.span()),
    })?;
    Ok((value, name))
}

/// " (line N)" for a byte span in `text`, or nothing.
pub(crate) fn line_of(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(r) => {
            let line = text[..r.start.min(text.len())].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_quanser() {
        let p = HeliParams::default();
        p.validate("defaults").unwrap();
        assert!((p.inertia_pitch - 0.03636).abs() < 1e-4);
        assert!((p.inertia_elevation - 0.91).abs() < 0.01);
    }

    #[test]
    fn the_shipped_rig_file_is_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/heli-rig.toml");
        let rig = RigFile::load(&path).unwrap();
        let d = RigFile::default();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
        let (a, b) = (rig.model, d.model);
        assert!(
            close(a.inertia_pitch, b.inertia_pitch) && close(a.inertia_travel, b.inertia_travel)
        );
        assert!(close(a.inertia_elevation, b.inertia_elevation));
        assert!(close(a.motor_force_max_n, b.motor_force_max_n));
        assert!(close(a.arm_body_m, b.arm_body_m) && close(a.pitch_limit_deg, b.pitch_limit_deg));
        assert!(close(
            rig.controller.elevation_feedforward_n,
            d.controller.elevation_feedforward_n
        ));
        assert_eq!(rig.controller.travel, d.controller.travel);
        assert_eq!(rig.controller.pitch, d.controller.pitch);
        assert_eq!(rig.controller.elevation, d.controller.elevation);
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let dir = std::env::temp_dir().join(format!("myopilot-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cases = [
            ("mass_body_kg = -1.0\n", "mass_body_kg = -1"),
            ("mass_body_kg = nan\n", "mass_body_kg = NaN"),
            ("\n\nmass_bdy_kg = 1.0\n", "line 3"),
            ("damping_travel = \"x\"\n", "line 1"),
            ("mass_body_kg = 3.0\n", "need thrust to hover"),
            ("[controller.travel]\nkp = -1.0\nki = 0.0\nkd = 0.0\nout_limit = 1.0\nintegral_limit = 1.0\n", "travel.kp = -1"),
            ("[controller]\nrate_hz = 0.0\n", "rate_hz = 0"),
            ("[model]\nmass_body_kg = nan\n", "mass_body_kg = NaN"),
        ];
        for (i, (text, needle)) in cases.iter().enumerate() {
            let path = dir.join(format!("p{i}.toml"));
            std::fs::write(&path, text).unwrap();
            let err = if text.contains('[') {
                RigFile::load(&path).unwrap_err().to_string()
            } else {
                HeliParams::load(&path).unwrap_err().to_string()
            };
            assert!(err.contains(needle), "{text:?} → {err}");
            assert!(err.contains(&path.display().to_string()));
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
