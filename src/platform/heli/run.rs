//! A scripted flight of the simulated helicopter: a control script through the Commander (with
//! its watchdog) into the simulated rig, recorded at 100 Hz, with the paper's figures: settling
//! time and overshoot of every setpoint step, and the MSE of the error norm (eq. 17).

use super::controller::{Angles, ControllerConfig};
use super::params::HeliParams;
use super::sim::{step_metrics, HeliSim, StepMetrics};
use crate::control::script::{ControlScript, ScriptEvent};
use crate::control::{
    Commander, HeliCommands, HeliLimits, HeliMapper, HeliMapping, HeliMode, HeliSetpoint,
    SafetyState, WatchdogConfig,
};
use serde::Serialize;

/// Recording interval, seconds.
pub const SAMPLE_DT_S: f64 = 0.01;
/// Interval of the simulated recognition outputs (one per window at stride 40), seconds.
pub const OUTPUT_DT_S: f64 = 0.2;

/// One recorded instant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeliSample {
    /// Time, seconds.
    pub t_s: f64,
    /// Measured angles, degrees.
    pub angles: Angles,
    /// The setpoint being flown.
    pub setpoint: HeliSetpoint,
    /// The pitch reference the board used (travel loop output in gesture mode), degrees.
    pub pitch_ref_deg: f64,
    /// √(e_ρ² + e_ε² + e_λ²), degrees (e_λ = 0 in IMU mode, as the paper).
    pub error_norm_deg: f64,
    /// The watchdog's state.
    pub safety: SafetyState,
}

/// One setpoint step and how the helicopter answered it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepReport {
    /// When the setpoint changed, seconds.
    pub t_s: f64,
    /// "travel" or "elevation".
    pub axis: &'static str,
    /// Setpoint before, degrees.
    pub from_deg: f64,
    /// Setpoint after, degrees.
    pub to_deg: f64,
    /// Settling (2 %) and overshoot, measured until the next step.
    pub metrics: StepMetrics,
}

/// A whole scripted flight.
#[derive(Debug, Clone, Serialize)]
pub struct HeliRun {
    /// The recording.
    pub samples: Vec<HeliSample>,
    /// Every setpoint step.
    pub steps: Vec<StepReport>,
    /// Mean of the squared error norm over the run, deg² (eq. 17).
    pub mse_deg2: f64,
    /// Times the watchdog tripped after having been active.
    pub watchdog_trips: usize,
}

/// Fly `script` on a fresh simulated rig.
pub fn run_script(
    script: &ControlScript,
    params: HeliParams,
    controller: ControllerConfig,
    mapping: HeliMapping,
    limits: HeliLimits,
    watchdog: WatchdogConfig,
) -> HeliRun {
    let mut sim = HeliSim::new(params, controller);
    let mut commander = Commander::new(
        HeliCommands {
            mapper: HeliMapper::new(mapping, limits),
            measured_travel_deg: 0.0,
            travel_known: false,
        },
        watchdog,
    );
    let mut samples = Vec::new();
    let mut next_step = 0;
    let mut outputs_on = true;
    let mut next_output = 0.0;
    let mut attitude = None;
    let n = (script.duration_s / SAMPLE_DT_S).round() as usize;
    let mut trips = 0;
    let mut was_active = false;
    for k in 0..=n {
        let t = k as f64 * SAMPLE_DT_S;
        if outputs_on && t + 1e-9 >= next_output {
            commander.on_output(t, 1.0);
            next_output += OUTPUT_DT_S;
        }
        while next_step < script.steps.len() && script.steps[next_step].0 <= t + 1e-9 {
            match script.steps[next_step].1 {
                ScriptEvent::Gesture(g) => commander.on_gesture(t, g),
                ScriptEvent::Attitude(a) => attitude = Some(a),
                ScriptEvent::Stop => outputs_on = false,
                ScriptEvent::Resume => {
                    outputs_on = true;
                    next_output = t;
                    commander.on_output(t, 1.0);
                }
                ScriptEvent::End => {}
            }
            next_step += 1;
        }
        // IMU mode follows the travel's rest point, so leaving it holds where the body stops.
        commander.mapping.measured_travel_deg = sim.hold_travel_deg();
        commander.mapping.travel_known = true;
        if let Some(a) = attitude {
            commander.on_attitude(t, a);
        }
        let (sp, safety) = commander.command(t);
        if was_active && safety.is_tripped() {
            trips += 1;
        }
        was_active = !safety.is_tripped();
        let m = sim.angles();
        let pitch_ref = sim.controller.pitch_ref_deg;
        let e_travel = match sp.mode {
            HeliMode::Gesture => sp.travel_deg - m.travel_deg,
            HeliMode::Imu => 0.0,
        };
        let e_elev = sp.elevation_deg - m.elevation_deg;
        let e_pitch = pitch_ref - m.pitch_deg;
        samples.push(HeliSample {
            t_s: t,
            angles: m,
            setpoint: sp,
            pitch_ref_deg: pitch_ref,
            error_norm_deg: (e_travel * e_travel + e_elev * e_elev + e_pitch * e_pitch).sqrt(),
            safety,
        });
        sim.advance(&sp, SAMPLE_DT_S);
    }
    let mse = samples
        .iter()
        .map(|s| s.error_norm_deg.powi(2))
        .sum::<f64>()
        / samples.len().max(1) as f64;
    HeliRun {
        steps: step_reports(&samples),
        samples,
        mse_deg2: mse,
        watchdog_trips: trips,
    }
}

fn step_reports(samples: &[HeliSample]) -> Vec<StepReport> {
    let mut changes: Vec<(usize, &'static str, f64, f64)> = Vec::new();
    for (i, w) in samples.windows(2).enumerate() {
        let (a, b) = (w[0].setpoint, w[1].setpoint);
        if b.mode == HeliMode::Gesture && a.mode == HeliMode::Gesture {
            if a.travel_deg != b.travel_deg {
                changes.push((i + 1, "travel", a.travel_deg, b.travel_deg));
            }
            if a.elevation_deg != b.elevation_deg {
                changes.push((i + 1, "elevation", a.elevation_deg, b.elevation_deg));
            }
        }
    }
    changes
        .iter()
        .enumerate()
        .map(|(c, &(i, axis, from, to))| {
            let end = changes[c + 1..]
                .iter()
                .find(|n| n.1 == axis)
                .map(|n| n.0)
                .unwrap_or(samples.len());
            let end = samples[i..end]
                .iter()
                .position(|s| s.setpoint.mode != HeliMode::Gesture)
                .map(|p| i + p)
                .unwrap_or(end);
            let series: Vec<(f64, f64)> = samples[i..end]
                .iter()
                .map(|s| {
                    let y = if axis == "travel" {
                        s.angles.travel_deg
                    } else {
                        s.angles.elevation_deg
                    };
                    (s.t_s, y)
                })
                .collect();
            StepReport {
                t_s: samples[i].t_s,
                axis,
                from_deg: from,
                to_deg: to,
                metrics: step_metrics(&series, samples[i].t_s, from, to),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scripted_flight_reports_each_step_and_the_watchdog() {
        let script = ControlScript::parse(
            "0 imu 0 0 0\n1 waveOut\n12 open\n20 stop\n22 resume\n24 fist\n25 imu 0 30 0\n30 end\n",
            "t",
        )
        .unwrap();
        let run = run_script(
            &script,
            HeliParams::default(),
            ControllerConfig::default(),
            HeliMapping::default(),
            HeliLimits::default(),
            WatchdogConfig::default(),
        );
        let travel = run.steps.iter().find(|s| s.axis == "travel").unwrap();
        assert_eq!((travel.from_deg, travel.to_deg), (0.0, 30.0));
        assert!(travel.metrics.settling_s.unwrap() < 7.0);
        assert!(travel.metrics.overshoot_pct < 30.0);
        assert_eq!(run.watchdog_trips, 1);
        // The stop at 20 s: safe elevation by 20.3 s at the latest.
        let at = run.samples.iter().find(|s| s.t_s >= 20.31).unwrap();
        assert!(at.safety.is_tripped() && at.setpoint.elevation_deg == 0.0);
        // IMU mode at the end: forearm pitch 30° → (30 − 5)·0.5 = 12.5° elevation.
        let last = run.samples.last().unwrap();
        assert_eq!(last.setpoint.mode, HeliMode::Imu);
        assert!((last.angles.elevation_deg - 12.5).abs() < 1.5, "{last:?}");
        assert!(run.mse_deg2.is_finite() && run.mse_deg2 > 0.0);
    }
}
