//! Travel holds of a spinning helicopter (issue 18, finding 8): leaving IMU mode while the body
//! turns must hold it where it can stop, not where it was at that instant, and the body must
//! come to rest without a large swing past the hold. Flown on the simulated rig on simulated
//! time (no wall clock).
//!
//! Bounds: the paper's own for a travel step (Fig. 13: overshoot under 30 % of the 30° step,
//! i.e. 9°, settling under 7 s) — a hold should be no worse than a step.
//!
//! Measured (`cargo test --test heli_hold -- --nocapture` prints each hold), before → now:
//! - leaving IMU mode at −41 °/s (`spin` below): held at the instantaneous travel, the body
//!   swung 48.3° past and was at rest 7.0 s later; held at the rest point, 1.0° and 3.1 s;
//! - the demo flight (`docs/heli-demo.flight`, leaving IMU mode at 50 s at −40 °/s, still
//!   rolled): 50.9°, 7.0 s → 4.2°, 4.8 s;
//! - the demo flight as it was (IMU mode until 54 s, by when the body had passed the −180°
//!   travel limit): the hold was the clamped −180° while the body was at −245° turning at
//!   −32 °/s, and it swung to −276° (96.3° past the hold), at rest 7.7 s later; now the travel
//!   fence returns to gesture mode at 50.85 s: 1.0° past −180°, at rest 2.9 s later.

use myopilot::control::script::ControlScript;
use myopilot::control::{HeliLimits, HeliMapping, HeliMode, WatchdogConfig};
use myopilot::platform::heli::run::{run_script, HeliSample};
use myopilot::platform::heli::{ControllerConfig, HeliParams};

/// How a hold went: the travel held, how far the body went past it, and when it came to rest.
#[derive(Debug)]
struct Hold {
    /// When the travel loop took over (gesture mode after IMU mode), seconds.
    t_s: f64,
    /// The travel rate then, °/s.
    rate_dps: f64,
    /// The travel held, degrees.
    held_deg: f64,
    /// Farthest travel past the held travel in the direction the body was turning, degrees.
    overshoot_deg: f64,
    /// From the hold until the travel rate stays below 1 °/s, seconds.
    to_rest_s: f64,
    /// How long the hold was recorded, seconds.
    observed_s: f64,
}

/// The first hold after IMU mode in a recording, measured until the setpoint next moves (the
/// mode, or the travel by more than a degree).
fn first_hold(samples: &[HeliSample]) -> Hold {
    let i = samples
        .windows(2)
        .position(|w| {
            w[0].setpoint.mode == HeliMode::Imu && w[1].setpoint.mode == HeliMode::Gesture
        })
        .expect("the flight leaves IMU mode")
        + 1;
    let rate = |w: &[HeliSample]| {
        (w[1].angles.travel_deg - w[0].angles.travel_deg) / (w[1].t_s - w[0].t_s)
    };
    let held = samples[i].setpoint.travel_deg;
    let rate_dps = rate(&samples[i - 1..=i]);
    let end = samples[i..]
        .iter()
        .position(|s| {
            // The watchdog's safe command re-holds travel where the body rests (within a degree
            // of the hold once it has stopped): that is still this hold.
            s.setpoint.mode != HeliMode::Gesture || (s.setpoint.travel_deg - held).abs() > 1.0
        })
        .map_or(samples.len(), |p| i + p);
    let mut overshoot: f64 = 0.0;
    let mut last_moving = samples[i].t_s;
    for w in samples[i - 1..end].windows(2) {
        overshoot = overshoot.max((w[1].angles.travel_deg - held) * rate_dps.signum());
        if rate(w).abs() >= 1.0 {
            last_moving = w[1].t_s;
        }
    }
    Hold {
        t_s: samples[i].t_s,
        rate_dps,
        held_deg: held,
        overshoot_deg: overshoot,
        to_rest_s: last_moving - samples[i].t_s,
        observed_s: samples[end - 1].t_s - samples[i].t_s,
    }
}

fn fly(script: &ControlScript) -> Vec<HeliSample> {
    run_script(
        script,
        HeliParams::default(),
        ControllerConfig::default(),
        HeliMapping::default(),
        HeliLimits::default(),
        WatchdogConfig::default(),
    )
    .samples
}

fn check(name: &str, h: &Hold) {
    eprintln!("{name}: {h:?}");
    assert!(
        h.overshoot_deg <= 9.0,
        "{name}: {:.1}° past the hold",
        h.overshoot_deg
    );
    assert!(
        h.to_rest_s <= 7.0,
        "{name}: at rest {:.1} s after the hold",
        h.to_rest_s
    );
    assert!(
        h.observed_s >= h.to_rest_s + 2.0,
        "{name}: rest not seen long enough: {h:?}"
    );
}

#[test]
fn leaving_imu_mode_while_spinning_holds_where_the_body_can_stop() {
    // Rolled forearm for 5 s (pitch −7.5°), then neutral (coasting), then fist.
    let spin = ControlScript::parse(
        "0 imu 0 0 0\n1 fist\n2 imu -20 0 0\n7 imu 0 0 0\n7.5 fist\n30 end\n",
        "spin",
    )
    .unwrap();
    let h = first_hold(&fly(&spin));
    assert!(h.rate_dps < -35.0, "the flight spins the body: {h:?}");
    assert!(
        h.held_deg.abs() < 180.0,
        "held inside the travel range: {h:?}"
    );
    check("spin", &h);
}

#[test]
fn the_demo_flight_leaves_imu_mode_at_speed_and_stops() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/heli-demo.flight");
    let h = first_hold(&fly(&ControlScript::load(&path).unwrap()));
    assert!(
        h.rate_dps < -35.0,
        "the demo leaves IMU mode at speed: {h:?}"
    );
    check("demo", &h);
}

#[test]
fn the_travel_fence_stops_the_body_on_the_limit_in_imu_mode() {
    // The demo flight before this change: IMU mode rolled for 5 s, then neutral until 54 s, by
    // when the body has turned well past −180°.
    let old_demo = ControlScript::parse(
        "0 imu 0 0 0\n38 fist\n39 imu 0 20 0\n45 imu -20 20 0\n50 imu 0 0 0\n54 fist\n70 end\n",
        "old demo",
    )
    .unwrap();
    let samples = fly(&old_demo);
    let h = first_hold(&samples);
    assert!(h.t_s < 54.0, "the fence acts before the operator: {h:?}");
    assert_eq!(h.held_deg, -180.0);
    check("old demo", &h);
    let farthest = samples
        .iter()
        .map(|s| s.angles.travel_deg)
        .fold(f64::INFINITY, f64::min);
    assert!(
        farthest >= -189.0,
        "the body stays near the range: {farthest:.1}°"
    );
}
