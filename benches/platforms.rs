//! Platform benchmarks: one simulated second of the helicopter (RK4 at 1 kHz under its embedded
//! controller at 100 Hz) and of the UR5 (controller, rapier scene, ray casts at 100 Hz); target
//! ≥ 100× real time on one core. `cargo bench --bench platforms`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::control::{HeliMode, HeliSetpoint};
use myopilot::platform::heli::{ControllerConfig, HeliParams, HeliSim};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // As the binary does at start (see `myopilot::alloc`).
    myopilot::alloc::keep_freed_memory();
    let mut sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
    let sp = HeliSetpoint {
        mode: HeliMode::Gesture,
        travel_deg: 30.0,
        elevation_deg: 5.0,
        pitch_deg: 0.0,
    };
    c.bench_function("helicopter: one simulated second", |b| {
        b.iter(|| sim.advance(black_box(&sp), 1.0))
    });
    // UR5: 100 controller steps with the rapier scene (link updates, contact queries) and the
    // paint gun's ray cast every step, tracing a moving reference.
    use myopilot::control::ur5::Ur5Command;
    use myopilot::platform::ur5::sim::{Ur5Sim, CONTROL_DT_S, HOME};
    use myopilot::platform::ur5::Ur5Gains;
    let mut arm = Ur5Sim::new(Ur5Gains::default(), HOME);
    let p0 = myopilot::platform::ur5::kinematics::forward(&HOME);
    let mut cmd = Ur5Command {
        p_ref: [p0[(0, 3)] - 0.03, p0[(1, 3)], p0[(2, 3)]],
        v_ref: [0.0, 0.01, 0.0],
        preset_active: 0,
        preset_selected: 0,
        gun_on: true,
        speed_mps: 0.01,
        hold: false,
    };
    c.bench_function("UR5: one simulated second (scene + ray casts)", |b| {
        b.iter(|| {
            for _ in 0..100 {
                cmd.p_ref[1] = (cmd.p_ref[1] + 0.01 * CONTROL_DT_S).min(0.3);
                arm.step(black_box(&cmd));
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
