//! Console benchmarks: drawing one frame of the Operate screen at 160×50 into ratatui's
//! TestBackend (target ≤ 2 ms), and one second of console time (200 frames of the demo replay
//! through the pipeline, Commander and simulated helicopter). `cargo bench --bench console`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::console::draw::draw;
use myopilot::console::setup::{build, ConsoleOptions};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    // As the binary does at start (see `myopilot::alloc`).
    myopilot::alloc::keep_freed_memory();
    let mut options = ConsoleOptions::demo();
    options.deterministic = true;
    let mut app = build(&options).expect("console");
    for _ in 0..1200 {
        app.advance(0.01); // 12 s in: a waveOut on screen, history filled
    }
    let mut terminal = Terminal::new(TestBackend::new(160, 50)).expect("terminal");
    c.bench_function("draw Operate 160x50", |b| {
        b.iter(|| {
            terminal.draw(|f| draw(black_box(&app), f)).expect("draw");
        })
    });
    c.bench_function("one second of console time (1x replay)", |b| {
        b.iter(|| {
            for _ in 0..100 {
                app.advance(0.01);
            }
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
