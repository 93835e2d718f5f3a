//! The flight loop on its own, with no console and no terminal: the bundled demo replayed
//! through the demo profile into the simulated helicopter and UR5, on simulated time. Each
//! test holds one of the loop's promises (I1–I5 in `runtime::flight`'s doc and the README).

mod common;

use myopilot::console::bundled::load_profile;
use myopilot::console::setup::demo_player;
use myopilot::control::HeliSetpoint;
use myopilot::platform::heli::station::HELI_SIM;
use myopilot::platform::ur5::station::UR5_SIM;
use myopilot::platform::PlatformKind;
use myopilot::runtime::flight::{
    ArmState, Change, FlightLoop, FlightSetup, Hidden, ModelOffer, ModelUpdate, Sight,
};

const DT_S: f64 = 0.01;

/// A loop replaying the bundled demo through the demo profile on `platform`.
fn flight(platform: PlatformKind) -> FlightLoop {
    common::portable_kernels();
    let profile = load_profile(&None, std::path::Path::new("profiles")).expect("demo profile");
    FlightLoop::new(
        FlightSetup {
            platform,
            ..FlightSetup::simulated()
        },
        Some(demo_player().expect("bundled demo")),
        None,
        Some(profile),
    )
}

/// Ticks for `s` seconds from `clock` (console seconds), returning the gesture events applied.
fn run(f: &mut FlightLoop, clock: &mut f64, s: f64) -> usize {
    let mut applied = 0;
    for _ in 0..(s / DT_S).round() as usize {
        *clock += DT_S;
        let r = f.tick(*clock, DT_S, true);
        applied += r.events.iter().filter(|e| e.applied).count();
    }
    applied
}

fn setpoint(f: &FlightLoop) -> HeliSetpoint {
    f.heli_commander()
        .expect("a helicopter")
        .mapping
        .mapper
        .setpoint()
}

fn elevation_deg(f: &FlightLoop) -> f64 {
    f.platform()
        .status()
        .heli
        .and_then(|h| h.telemetry)
        .map_or(f64::NAN, |t| t.angles.elevation_deg)
}

#[test]
fn arming_starts_from_the_hold_so_the_helicopter_does_not_jump() {
    // Finding 2: fly 16 s (the demo's open lifts the setpoint to +5°), disarm, let the board's
    // own hold bring it down for 6 s, arm: it used to fly straight back to +5°.
    let mut f = flight(&HELI_SIM);
    let mut clock = 0.0;
    assert!(f.armed(), "the simulation starts armed");
    assert!(
        run(&mut f, &mut clock, 16.0) > 0,
        "the demo's gestures flew it"
    );
    assert!(setpoint(&f).elevation_deg > 1.0, "{:?}", setpoint(&f));
    f.disarm_by_operator();
    run(&mut f, &mut clock, 6.0);
    let hold = f.platform().holding().expect("the board holds");
    assert_eq!(
        setpoint(&f),
        hold,
        "disarmed, the setpoint is the hold (I2)"
    );
    assert!(
        hold.elevation_deg.abs() < 1e-9,
        "the board holds level: {hold:?}"
    );
    let before = elevation_deg(&f);
    f.arm(None).expect("arms");
    assert_eq!(setpoint(&f), hold, "arming starts from the hold");
    // Half a second armed with no gesture event: the body stays where it held.
    for _ in 0..50 {
        clock += DT_S;
        let r = f.tick(clock, DT_S, true);
        if r.events.iter().any(|e| e.applied) {
            break;
        }
        assert!(
            (elevation_deg(&f) - before).abs() < 0.5,
            "arming moved it: {before:+.2}° → {:+.2}°",
            elevation_deg(&f)
        );
    }
}

#[test]
fn disarmed_the_gestures_of_the_model_change_no_setpoint() {
    let mut f = flight(&HELI_SIM);
    let mut clock = 0.0;
    f.disarm_by_operator();
    let mut events = 0;
    for _ in 0..2000 {
        clock += DT_S;
        let r = f.tick(clock, DT_S, true);
        events += r.events.len();
        assert_eq!(
            r.applied_inputs, 0,
            "an input reached the Commander disarmed (I1)"
        );
        if let Some(hold) = f.platform().holding() {
            assert_eq!(setpoint(&f), hold, "I2: the setpoint follows the hold");
        }
    }
    assert!(
        events > 0,
        "the demo's gestures were recognised, and changed nothing"
    );
}

#[test]
fn a_learned_model_waits_for_the_disarm_and_any_other_model_change_disarms_first() {
    let mut f = flight(&HELI_SIM);
    let mut clock = 0.0;
    run(&mut f, &mut clock, 2.0);
    assert!(f.armed());
    let in_use = |f: &FlightLoop| f.pipeline().expect("profile").profile.varmap.data() as *const _;
    let (net, varmap) = {
        let p = &f.pipeline().expect("profile").profile;
        myopilot::hgr::feedback::clone_model(&p.net, &p.varmap).expect("a copy")
    };
    let new_vars = varmap.data() as *const _;
    let before = in_use(&f);
    let learned = ModelUpdate {
        model: Some((net.clone(), varmap.clone())),
        file: None,
        rotation: None,
        why: Change::Model,
        learned: true,
    };
    assert_eq!(f.offer_model(learned), ModelOffer::Waiting);
    assert!(f.armed(), "a learned model never disarms the flight");
    run(&mut f, &mut clock, 1.0);
    assert_eq!(
        in_use(&f),
        before,
        "the model in use never changes while armed (I3)"
    );
    assert!(f.model_waiting());
    f.disarm_by_operator();
    assert_eq!(in_use(&f), new_vars, "in use from the disarm on");
    assert!(f.take_swapped(), "and said once");
    assert!(!f.take_swapped());
    // Anything else (a version reverted, a recalibration) disarms first.
    f.arm(None).expect("arms");
    let other = ModelUpdate {
        model: Some((net, varmap)),
        file: None,
        rotation: None,
        why: Change::Profile,
        learned: false,
    };
    assert_eq!(f.offer_model(other), ModelOffer::InUse);
    assert_eq!(f.arm_state(), ArmState::Interlocked(Change::Profile));
    assert_eq!(f.take_unsaid(), Some(Change::Profile));
}

#[test]
fn seeking_and_changing_the_replay_speed_disarm() {
    for (what, act) in [
        (
            "seek",
            (|f: &mut FlightLoop| f.seek(20.0)) as fn(&mut FlightLoop),
        ),
        ("speed", |f| {
            f.set_speed(2.0);
        }),
        ("pause", |f| {
            f.toggle_pause();
        }),
    ] {
        let mut f = flight(&HELI_SIM);
        let mut clock = 0.0;
        run(&mut f, &mut clock, 1.0);
        act(&mut f);
        assert!(!f.armed(), "{what}: still armed");
        assert!(matches!(f.arm_state(), ArmState::Interlocked(_)), "{what}");
    }
    let mut f = flight(&HELI_SIM);
    f.seek(20.0);
    assert!((f.player().expect("replay").position_s() - 20.0).abs() < 1e-9);
}

#[test]
fn out_of_sight_disarms_and_arming_waits_until_it_is_shown() {
    let mut f = flight(&HELI_SIM);
    f.set_sight(Sight::Hidden(Hidden::TooSmall));
    assert_eq!(
        f.arm_state(),
        ArmState::Interlocked(Change::OutOfSight(Hidden::TooSmall))
    );
    let refused = f.arm(None).expect_err("armed out of sight");
    assert!(refused.contains("out of sight"), "{refused}");
    f.set_sight(Sight::Shown);
    assert!(
        !f.armed(),
        "shown again: still disarmed, arming is the operator's"
    );
    f.arm(None).expect("arms once shown");
}

#[test]
fn the_stop_sends_the_safe_command_at_once_from_every_state() {
    for state in ["armed", "disarmed", "stopped"] {
        let mut f = flight(&HELI_SIM);
        let mut clock = 0.0;
        run(&mut f, &mut clock, 16.0);
        match state {
            "disarmed" => f.disarm_by_operator(),
            "stopped" => f.stop(),
            _ => {}
        }
        f.stop();
        let limits = f
            .heli_commander()
            .expect("a helicopter")
            .mapping
            .mapper
            .limits;
        let (at, sent) = f.last_command().expect("sent");
        assert_eq!(at, clock, "{state}: within the call, not at the next tick");
        assert_eq!(sent, sent.safe(&limits), "{state}: the safe command");
        assert_eq!(f.arm_state(), ArmState::Stopped);
    }
}

#[test]
fn the_ur5_arms_where_its_tool_stands() {
    use myopilot::control::Mapping;
    let mut f = flight(&UR5_SIM);
    let mut clock = 0.0;
    f.disarm_by_operator();
    run(&mut f, &mut clock, 3.0);
    let ur5 = f.platform().status().ur5.expect("the UR5");
    let p_ref = ur5.commander.mapping.current().p_ref;
    let q = ur5.sim.controller.q;
    let tool = myopilot::platform::ur5::kinematics::position(
        &myopilot::platform::ur5::kinematics::forward(&q),
    );
    for i in 0..3 {
        assert!((p_ref[i] - tool[i]).abs() < 1e-9, "{p_ref:?} vs {tool:?}");
    }
    assert!(
        ur5.commander.mapping.current().hold,
        "held until the next input"
    );
    f.arm(None).expect("arms");
}

#[test]
fn after_the_stop_or_a_disarm_nothing_more_leaves() {
    // Only the one safe command at the stop: a hold repeated every tick flew a board that came
    // back on the link to where the console last was.
    for how in ["stop", "interlock", "operator"] {
        let mut f = flight(&HELI_SIM);
        let mut clock = 0.0;
        run(&mut f, &mut clock, 16.0);
        match how {
            "stop" => f.stop(),
            "interlock" => {
                f.disarm(Change::Platform);
            }
            _ => f.disarm_by_operator(),
        }
        let sent = f.last_command();
        for _ in 0..300 {
            clock += DT_S;
            let r = f.tick(clock, DT_S, true);
            assert_eq!(
                r.step.and_then(|s| s.handed),
                None,
                "{how}: a setpoint left"
            );
        }
        assert_eq!(f.last_command(), sent, "{how}");
    }
}

#[test]
fn the_stop_holds_the_travel_where_the_body_comes_to_rest_not_the_target() {
    // Second fresh-eye trial: the stop held the travel target (30° away), so the body went on
    // flying there, and arming just after flew the rest of the way.
    let mut f = flight(&HELI_SIM);
    let mut clock = 0.0;
    // Until a wave out sets a travel target the body has not reached yet.
    let mut moving = false;
    for _ in 0..3000 {
        clock += DT_S;
        f.tick(clock, DT_S, true);
        let travel = f
            .platform()
            .status()
            .heli
            .and_then(|h| h.telemetry)
            .map_or(0.0, |t| t.angles.travel_deg);
        if (setpoint(&f).travel_deg - travel).abs() > 20.0 {
            moving = true;
            break;
        }
    }
    assert!(moving, "the demo's wave out sets a travel target");
    let target = setpoint(&f).travel_deg;
    let rest = f
        .heli_commander()
        .expect("a helicopter")
        .mapping
        .measured_travel_deg;
    f.stop();
    let (_, sent) = f.last_command().expect("the safe command");
    assert!(
        (sent.travel_deg - rest).abs() < 1e-9 && (sent.travel_deg - target).abs() > 10.0,
        "held at the rest point {rest:+.1}°, not the target {target:+.1}°: {sent:?}"
    );
}

/// With an onset model in the profile, the decider's events reach the helicopter between the
/// network's windows, armed only: disarmed they are shown and change nothing (I1), and the
/// network's event on the same movement only confirms them (no second event).
#[test]
fn with_an_onset_model_events_fire_between_windows_and_move_it_only_armed() {
    common::portable_kernels();
    let scratch = common::tmpdir("flight-onset");
    let dir = common::onset_profile(&scratch.join("onset"));
    let profile = myopilot::profile::Profile::load(&dir).expect("onset profile");
    let mut f = FlightLoop::new(
        FlightSetup {
            platform: &HELI_SIM,
            ..FlightSetup::simulated()
        },
        Some(demo_player().expect("bundled demo")),
        None,
        Some(("onset".to_string(), profile)),
    );
    assert!(f.pipeline().is_some_and(|p| p.decides_at_onset()));
    let mut clock = 0.0;
    f.disarm_by_operator();
    // Disarmed: events fire (some at the onset, between windows) and none is applied.
    let (mut at_onset, mut between) = (0, 0);
    for _ in 0..2000 {
        clock += DT_S;
        let r = f.tick(clock, DT_S, true);
        assert_eq!(
            r.applied_inputs, 0,
            "an input reached the Commander disarmed (I1)"
        );
        for e in &r.events {
            assert!(!e.applied);
            at_onset += usize::from(e.event.at_onset);
            // A window ends at the event's frame only when its data time is a window's.
            between += usize::from(!r.windows.iter().any(|w| w.output.arrived_s == e.data_s));
        }
    }
    assert!(
        at_onset >= 2,
        "{at_onset} events at the onset in 20 s of the demo"
    );
    assert!(
        between >= 1,
        "the decider fires between the network's windows"
    );
    // Armed: the decider's events reach the mapping.
    f.arm(None).expect("arms");
    let mut applied_at_onset = 0;
    for _ in 0..3000 {
        clock += DT_S;
        let r = f.tick(clock, DT_S, true);
        applied_at_onset += r
            .events
            .iter()
            .filter(|e| e.applied && e.event.at_onset)
            .count();
    }
    assert!(
        applied_at_onset >= 1,
        "no event at the onset reached the helicopter armed"
    );
}
