//! Adding a platform is its folder and one registry line: a test platform (a slider on a rail,
//! moved by wave out / wave in) written here against the public `Platform` trait alone, in a
//! registry beside the shipped kinds, driven through the flight loop and the console with
//! nothing else changed. (In the program, its folder would be `src/platform/slider/` and its
//! line one more entry in `platform::registry::SHIPPED`.)

mod common;

use myopilot::console::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::control::{Attitude, Commander, Mapping, WatchdogConfig};
use myopilot::gesture::Gesture;
use myopilot::platform::heli::station::{HELI_SIM, HELI_XBEE};
use myopilot::platform::ur5::station::UR5_SIM;
use myopilot::platform::{
    Drive, Platform, PlatformEntry, PlatformSettings, PlatformStatus, Reading, Registry, Steer,
    Step,
};
use myopilot::runtime::flight::{FlightLoop, FlightSetup};
use ratatui::backend::TestBackend;
use ratatui::Terminal;

/// Where a gesture moves the slider's target, metres a step.
const STEP_M: f64 = 0.1;
/// The rail's half length, metres: the target is clamped to it.
const RAIL_M: f64 = 0.5;
/// The carriage's speed toward its target, metres a second.
const SPEED_MPS: f64 = 0.5;

/// Gestures → the carriage's target position.
#[derive(Debug, Clone)]
struct SliderMapping {
    target_m: f64,
    /// Where the carriage is (the safe command holds it there).
    position_m: f64,
}

impl Mapping for SliderMapping {
    type Command = f64;
    fn on_gesture(&mut self, gesture: Gesture) {
        let step = match gesture {
            Gesture::WaveOut => STEP_M,
            Gesture::WaveIn => -STEP_M,
            _ => 0.0,
        };
        self.target_m = (self.target_m + step).clamp(-RAIL_M, RAIL_M);
    }
    fn on_attitude(&mut self, _attitude: Attitude) {}
    fn current(&self) -> f64 {
        self.target_m
    }
    fn make_safe(&mut self) -> f64 {
        self.target_m = self.position_m;
        self.target_m
    }
}

struct Slider {
    commander: Commander<SliderMapping>,
    position_m: f64,
    readings: Vec<Reading>,
}

static SLIDER: PlatformEntry = PlatformEntry {
    name: "slider",
    about: "a test slider on a rail",
    real: false,
    radio: false,
    verb: "slide",
    build: |_settings: &PlatformSettings, _link| {
        Ok(Box::new(Slider {
            commander: Commander::new(
                SliderMapping {
                    target_m: 0.0,
                    position_m: 0.0,
                },
                WatchdogConfig::default(),
            ),
            position_m: 0.0,
            readings: Vec::new(),
        }))
    },
};

/// The shipped kinds and the slider: the one line a new platform adds.
static PLATFORMS: Registry = Registry::new(&[&HELI_SIM, &HELI_XBEE, &UR5_SIM, &SLIDER]);

impl Platform for Slider {
    fn kind(&self) -> &'static PlatformEntry {
        &SLIDER
    }
    fn steering(&self) -> &dyn Steer {
        &self.commander
    }
    fn steering_mut(&mut self) -> &mut dyn Steer {
        &mut self.commander
    }
    fn make_safe_now(&mut self, _now_s: f64) {
        self.commander.mapping.make_safe();
    }
    fn step(&mut self, drive: Drive) -> Step {
        let (target_m, safety) = self.commander.command(drive.now_s);
        if drive.armed {
            let room = target_m - self.position_m;
            self.position_m += room.clamp(-SPEED_MPS * drive.dt_s, SPEED_MPS * drive.dt_s);
        }
        self.commander.mapping.position_m = self.position_m;
        self.readings = vec![
            Reading {
                label: "position".into(),
                value: format!("{:+.2} m", self.position_m),
            },
            Reading {
                label: "target".into(),
                value: format!("{:+.2} m", self.commander.mapping.target_m),
            },
        ];
        Step {
            safety,
            handed: None,
        }
    }
    fn status(&self) -> PlatformStatus<'_> {
        PlatformStatus {
            readings: &self.readings,
            ..PlatformStatus::of(self.kind())
        }
    }
    fn follow_hold(&mut self) {
        self.commander.mapping.target_m = self.position_m;
    }
    fn gesture_help(&self) -> Vec<String> {
        vec![
            "[gestures → slider] (when armed)".into(),
            format!("  wave out   +{STEP_M} m (wave in: −{STEP_M} m)"),
        ]
    }
}

fn slider(f: &FlightLoop) -> (f64, f64) {
    let s = f.platform().status();
    let value = |label: &str| {
        s.readings
            .iter()
            .find(|r| r.label == label)
            .and_then(|r| r.value.trim_end_matches(" m").parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (value("position"), value("target"))
}

fn run(f: &mut FlightLoop, clock: &mut f64, s: f64) -> usize {
    let dt_s = 0.01;
    let mut applied = 0;
    for _ in 0..(s / dt_s).round() as usize {
        *clock += dt_s;
        applied += f
            .tick(*clock, dt_s, true)
            .events
            .iter()
            .filter(|e| e.applied)
            .count();
    }
    applied
}

#[test]
fn the_flight_loop_drives_a_platform_it_was_never_told_about() {
    common::portable_kernels();
    let profile = myopilot::console::bundled::load_profile(&None, std::path::Path::new("profiles"))
        .expect("demo profile");
    let mut f = FlightLoop::new(
        FlightSetup {
            platforms: PLATFORMS,
            platform: &SLIDER,
            ..FlightSetup::simulated()
        },
        Some(myopilot::console::setup::demo_player().expect("bundled demo")),
        None,
        Some(profile),
    );
    assert_eq!(f.platform().kind().name, "slider");
    assert!(f.armed(), "a simulated platform starts armed");
    let mut clock = 0.0;
    // The demo's wave in / wave out move it while armed.
    let mut moved = false;
    for _ in 0..30 {
        run(&mut f, &mut clock, 1.0);
        moved |= slider(&f).0.abs() > 0.05;
    }
    assert!(
        moved,
        "the demo's gestures moved the slider: {:?}",
        slider(&f)
    );
    // Disarmed, nothing moves it, and its target follows where it is (I2).
    f.disarm_by_operator();
    run(&mut f, &mut clock, 0.5);
    let (held, _) = slider(&f);
    run(&mut f, &mut clock, 20.0);
    let (position, target) = slider(&f);
    assert_eq!(position, held, "disarmed, the slider holds");
    assert_eq!(target, position, "disarmed, the target follows the hold");
    // Arming never moves it.
    f.arm(None).expect("arms");
    run(&mut f, &mut clock, 0.01);
    assert!(
        (slider(&f).0 - held).abs() < 1e-9,
        "arming moved it: {:?}",
        slider(&f)
    );
    // The stop holds it where it is.
    f.stop();
    assert!(!f.armed());
    run(&mut f, &mut clock, 5.0);
    assert!((slider(&f).0 - held).abs() < 0.05 + 1e-9);
    // The helicopter's mode key means nothing here.
    assert!(f.toggle_mode().is_err());
}

#[test]
fn the_platform_key_takes_it_in_its_turn_and_the_console_shows_its_readings() {
    common::portable_kernels();
    let scratch = common::tmpdir("registry-slider");
    let mut options = ConsoleOptions::demo().scripted();
    options.source = SourceSpec::Demo;
    options.platforms = PLATFORMS;
    options.platform = PlatformSpec::of(&HELI_SIM);
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    let mut app = build(&options).expect("console");
    // heli-sim → ur5-sim → slider (heli-xbee waits for a port) → heli-sim.
    let mut turn = Vec::new();
    for _ in 0..3 {
        common::key(&mut app, "p");
        turn.push(app.platform_name());
        assert!(!app.armed(), "a switch disarms");
    }
    assert_eq!(turn, ["ur5-sim", "slider", "heli-sim"]);
    common::key(&mut app, "p");
    common::key(&mut app, "p");
    let said = common::message(&app);
    assert!(
        said.starts_with("slider: a test slider on a rail — DISARMED")
            && said.contains("(heli-xbee joins the turn once its port is picked: P)"),
        "{said}"
    );
    for _ in 0..50 {
        app.advance(0.02);
    }
    let mut t = Terminal::new(TestBackend::new(120, 40)).expect("terminal");
    t.draw(|f| myopilot::console::draw::draw(&app, f))
        .expect("draw");
    let screen = myopilot::console::script::screen_text(&t);
    assert!(screen.contains(" slider "), "{screen}");
    assert!(screen.contains("position: +0.00 m"), "{screen}");
    // The interlock's words use its verb.
    common::key(&mut app, "a");
    assert!(app.armed(), "{}", common::message(&app));
    common::key(&mut app, "f2");
    assert!(
        common::message(&app).contains("to slide"),
        "{}",
        common::message(&app)
    );
}
