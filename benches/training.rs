//! Training benchmark and roofline (issue 32): one supervised training step, one DQN update and
//! the forward passes they contain, each with its floating-point work as the throughput
//! (criterion's "elem/s" is FLOP/s), and the machine's measured peak (FMA throughput).
//! `RAYON_NUM_THREADS=1 cargo bench --bench training` for one core; `=2` for two.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use myopilot::gesture::Gesture;
use myopilot::hgr::{
    batch_tensor, continue_training, dqn_updates, seed_weights, Episode, Head, Hyper, NetConfig,
    QNetwork,
};
use myopilot::hgr::{training_flops, NetFlops};
use myopilot::signal::Observation;
use myopilot::synth::Rng;
use std::hint::black_box;

/// `n` episodes of `windows` random observations each, gestures in turn (powers in [0, 0.1)).
fn episodes(n: usize, windows: usize, rng: &mut Rng) -> Vec<Episode> {
    (0..n)
        .map(|i| {
            let gesture = Gesture::ALL[i % Gesture::ALL.len()];
            let observations: Vec<Observation> = (0..windows)
                .map(|_| Observation {
                    data: (0..12 * 13 * 24)
                        .map(|_| 0.1 * rng.uniform() as f32)
                        .collect(),
                    bins: 13,
                    frames: 24,
                    channels: 12,
                    start_frame: 0,
                })
                .collect();
            Episode {
                id: format!("idx_{i}"),
                gesture,
                ground_truth: None,
                points: 300 + 40 * (windows - 1),
                observations,
                labels: vec![gesture; windows],
                window: 300,
                stride: 40,
            }
        })
        .collect()
}

fn network(head: Head) -> (QNetwork, candle_nn::VarMap) {
    let cfg = NetConfig {
        in_channels: 12,
        filters: 8,
        head,
        ..NetConfig::default()
    };
    let (net, vars) = QNetwork::fresh(cfg).expect("network");
    seed_weights(&vars, 1).expect("seed");
    (net, vars)
}

fn bench(c: &mut Criterion) {
    myopilot::alloc::keep_freed_memory();
    let mut rng = Rng::new(32);
    let mut group = c.benchmark_group("training");
    group.sample_size(20);

    // The 5×5 and 3×3 convolutions alone (F = 8 in and out, a 36-window batch): the kernels
    // the step spends most of its time in, forward and forward + backward.
    for k in [5usize, 3] {
        let x = candle_core::Var::from_tensor(
            &candle_core::Tensor::rand(0f32, 1.0, (36, 13, 24, 8), &candle_core::Device::Cpu)
                .expect("x"),
        )
        .expect("var");
        let w = candle_core::Var::from_tensor(
            &candle_core::Tensor::rand(-0.1f32, 0.1, (8, k * k * 8), &candle_core::Device::Cpu)
                .expect("w"),
        )
        .expect("var");
        let op = myopilot::hgr::ConvNhwc { k };
        let macs = (36 * 312 * k * k * 64) as u64;
        group.throughput(Throughput::Elements(2 * macs));
        group.bench_function(format!("conv {k}x{k} forward, batch 36"), |b| {
            b.iter(|| black_box(x.as_tensor().apply_op2(w.as_tensor(), op).expect("conv")))
        });
        group.throughput(Throughput::Elements(6 * macs));
        group.bench_function(format!("conv {k}x{k} forward + backward, batch 36"), |b| {
            b.iter(|| {
                let y = x.as_tensor().apply_op2(w.as_tensor(), op).expect("conv");
                black_box(y.sum_all().expect("sum").backward().expect("backward"))
            })
        });
    }

    // The supervised preset's step: a minibatch of 32 windows, the time-pooled head.
    let sup = Hyper {
        epochs: 1,
        average_last: 0,
        ..Hyper::preset("supervised").expect("preset")
    };
    let one_batch = episodes(6, sup.batch.div_ceil(6), &mut rng);
    let windows: usize = one_batch.iter().map(|e| e.observations.len()).sum();
    let (net, vars) = network(Head::TimePooled);
    let flops: NetFlops = training_flops(net.config());
    let obs: Vec<&Observation> = one_batch.iter().flat_map(|e| &e.observations).collect();
    let x = batch_tensor(&obs).expect("batch");
    group.throughput(Throughput::Elements(flops.forward * windows as u64));
    group.bench_function(format!("forward, batch {windows}, time-pooled"), |b| {
        b.iter(|| black_box(net.forward(&x).expect("forward")))
    });
    group.throughput(Throughput::Elements(flops.step(windows as u64)));
    // One thread, and the minibatch split over two (`Hyper::threads`); the kernels in a
    // pool of one thread either way, as `myopilot` runs them.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    for threads in [1usize, 2] {
        let h = Hyper { threads, ..sup };
        group.bench_function(
            format!("supervised step, batch {windows}, time-pooled, {threads} thread(s)"),
            |b| {
                b.iter(|| {
                    pool.install(|| {
                        continue_training(&net, &vars, &one_batch, &h, false, |_| {}).expect("step")
                    });
                })
            },
        );
    }

    // The DQN presets' update: a minibatch of 64, Fig. 3's dense head; `paper` (γ 0.99) also
    // runs the target network's forward on the next observations, `dqn` (γ 0) does not.
    let replay = episodes(6, 25, &mut rng);
    let (net, vars) = network(Head::Dense);
    let flops = training_flops(net.config());
    for (preset, threads) in [("dqn", 1usize), ("dqn", 2), ("paper", 1)] {
        let h = Hyper {
            threads,
            ..Hyper::preset(preset).expect("preset")
        };
        let targets = if h.gamma == 0.0 { 0 } else { flops.forward };
        group.throughput(Throughput::Elements(
            flops.step(h.batch as u64) + targets * h.batch as u64,
        ));
        group.bench_function(
            format!(
                "DQN update ({preset}), batch {}, dense, {threads} thread(s)",
                h.batch
            ),
            |b| {
                b.iter(|| {
                    pool.install(|| {
                        black_box(dqn_updates(&net, &vars, &replay, &h, 1).expect("update"))
                    })
                })
            },
        );
    }
    group.finish();

    // The machine's peak: independent multiply-add chains, 2 FLOP per lane each.
    let mut peak = c.benchmark_group("peak");
    for (name, lanes) in myopilot::hgr::fma_kernels() {
        peak.throughput(Throughput::Elements(
            myopilot::hgr::FMA_PEAK_OPS * lanes as u64 * 2,
        ));
        peak.bench_function(name, |b| {
            b.iter(|| black_box(myopilot::hgr::fma_peak(name, black_box(1.0001))))
        });
    }
    peak.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
