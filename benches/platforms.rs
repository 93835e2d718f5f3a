//! Platform benchmarks: one simulated second of the helicopter (RK4 at 1 kHz under its embedded
//! controller at 100 Hz), target ≥ 100× real time on one core. `cargo bench --bench platforms`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::control::{HeliMode, HeliSetpoint};
use myopilot::platform::heli::{ControllerConfig, HeliParams, HeliSim};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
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
}

criterion_group!(benches, bench);
criterion_main!(benches);
