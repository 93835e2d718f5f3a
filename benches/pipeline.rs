//! Signal pipeline benchmarks: featurizing one window and streaming one second of frames.
//! Run with `cargo bench --bench pipeline`; figures go in the README's performance table.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::signal::{Featurizer, FeaturizerConfig, Frame};
use myopilot::synth::{synthetic_sample, Rng};
use std::hint::black_box;

fn frames(n: usize) -> Vec<Frame> {
    let mut rng = Rng::new(3);
    let s = synthetic_sample(
        &mut rng,
        myopilot::gesture::Gesture::Fist,
        myopilot::session::Split::Training,
        "b".into(),
        n,
        true,
    );
    s.frames()
}

fn bench(c: &mut Criterion) {
    // As the binary does at start (see `myopilot::alloc`).
    myopilot::alloc::keep_freed_memory();
    let fr = frames(2000);
    let cfg = FeaturizerConfig::default();

    // One window from scratch: 300 frames × 12 channels rectified and filtered, then the
    // 13 × 24 × 12 spectrogram.
    c.bench_function("featurize one window (300 frames -> 13x24x12)", |b| {
        let mut f = Featurizer::new(cfg).unwrap();
        b.iter(|| {
            f.reset();
            let mut out = None;
            for frame in &fr[..300] {
                out = f.push(black_box(frame));
            }
            black_box(out.expect("one window"))
        })
    });

    // Steady state: one second (200 frames) of a running stream, 5 observations at stride 40.
    c.bench_function("stream one second (200 frames, 5 windows)", |b| {
        let mut f = Featurizer::new(cfg).unwrap();
        f.push_all(&fr[..300]);
        let mut i = 300;
        b.iter(|| {
            let mut n = 0;
            for _ in 0..200 {
                if f.push(black_box(&fr[i])).is_some() {
                    n += 1;
                }
                i = if i + 1 == fr.len() { 300 } else { i + 1 };
            }
            black_box(n)
        })
    });

    // The spectrogram alone (one window, 12 channels), without filtering.
    c.bench_function("spectrogram only (12 channels x 300 points)", |b| {
        let plan = myopilot::signal::SpectrogramPlan::new(cfg.spectrogram, 300).unwrap();
        let x: Vec<f64> = (0..300).map(|i| (i as f64 * 0.1).sin().abs()).collect();
        let mut out = vec![0.0f32; 13 * 24];
        b.iter(|| {
            for _ in 0..12 {
                plan.power_into(black_box(&x), &mut out);
            }
            black_box(out[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
