//! Inference benchmark: one window featurized and passed through the Q-network, batch 1, one
//! thread (set RAYON_NUM_THREADS=1 as the console does). `cargo bench --bench inference`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::hgr::{q_values, Head, NetConfig, QNetwork};
use myopilot::signal::{Featurizer, FeaturizerConfig, Frame};
use myopilot::synth::{synthetic_sample, Rng};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // As the binary does at start (see `myopilot::alloc`).
    myopilot::alloc::keep_freed_memory();
    let mut rng = Rng::new(5);
    let sample = synthetic_sample(
        &mut rng,
        myopilot::gesture::Gesture::Open,
        myopilot::session::Split::Training,
        "b".into(),
        2000,
        true,
    );
    let frames: Vec<Frame> = sample.frames();
    // Fig. 3's dense head at F = 4 and 8, and the supervised preset's time-pooled head.
    for (filters, head) in [
        (4usize, Head::Dense),
        (8, Head::Dense),
        (8, Head::TimePooled),
    ] {
        let (net, _vars) = QNetwork::fresh(NetConfig {
            in_channels: 12,
            filters,
            head,
            ..NetConfig::default()
        })
        .expect("network");
        let mut featurizer = Featurizer::new(FeaturizerConfig::default()).expect("featurizer");
        featurizer.push_all(&frames[..300]);
        let mut i = 300;
        let name = match head {
            Head::Dense => format!("featurize + forward, batch 1, F={filters}"),
            other => format!(
                "featurize + forward, batch 1, F={filters}, {}",
                other.name()
            ),
        };
        c.bench_function(&name, |b| {
            b.iter(|| {
                // Push frames until the next window is due (40 frames), then run the network.
                loop {
                    let f = &frames[i];
                    i = if i + 1 == frames.len() { 300 } else { i + 1 };
                    if let Some(o) = featurizer.push(f) {
                        return black_box(q_values(&net, &[&o]).expect("forward"));
                    }
                }
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
