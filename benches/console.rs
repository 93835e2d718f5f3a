//! Console benchmarks: drawing one frame of the Operate screen at 160×50 into ratatui's
//! TestBackend (target ≤ 2 ms), one second of console time (200 frames of the demo replay
//! through the pipeline, Commander and simulated helicopter), and one loop iteration's work
//! (`App::advance` of a 10 ms tick, then a redraw) while a big session (about 100 MB) and a
//! profile load on the jobs' threads, again and again, and while a learned model is kept as a
//! new version of a user's profile (target: the longest ≤ 20 ms, printed at the end).
//! `cargo bench --bench console`.

use criterion::{criterion_group, criterion_main, Criterion};
use myopilot::console::draw::draw;
use myopilot::console::setup::{build, ConsoleOptions};
use myopilot::console::{Action, App};
use ratatui::backend::TestBackend;
use ratatui::Terminal;
use std::hint::black_box;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Copies of the bundled demo session (45 s, 0.77 MB each) in the big session.
const COPIES: usize = 130;

/// A session of `COPIES` demo sessions end to end (times shifted), written once into `dir`.
fn big_session(dir: &Path) -> PathBuf {
    let demo = std::str::from_utf8(myopilot::console::setup::DEMO_SESSION).expect("UTF-8");
    let mut lines = demo.lines();
    let header = lines.next().expect("header");
    // Each record as (text before its time, time, text after).
    let records: Vec<(&str, f64, &str)> = lines
        .filter_map(|l| {
            let at = l.find("\"t\":")? + 4;
            let end = at + l[at..].find([',', '}'])?;
            Some((&l[..at], l[at..end].parse().ok()?, &l[end..]))
        })
        .collect();
    let span = records.last().map(|r| r.1).unwrap_or(0.0) + 0.01;
    std::fs::create_dir_all(dir).expect("bench folder");
    let path = dir.join("big.jsonl");
    let want = (demo.len() * COPIES) as u64;
    if std::fs::metadata(&path).is_ok_and(|m| m.len() + (1 << 20) >= want) {
        return path;
    }
    let mut out = std::io::BufWriter::new(std::fs::File::create(&path).expect("create"));
    writeln!(out, "{header}").expect("write");
    for k in 0..COPIES {
        let shift = k as f64 * span;
        for (before, t, after) in &records {
            writeln!(out, "{before}{:.3}{after}", t + shift).expect("write");
        }
    }
    out.flush().expect("flush");
    path
}

/// Picks the entry labelled `label` in the picker `action` opens; returns how long the
/// console's side of it took.
fn pick(app: &mut App, action: Action, label: &str) -> Duration {
    let t0 = Instant::now();
    app.update(action);
    if let Some(p) = app.picker.as_mut() {
        if let Some(i) = p.items.iter().position(|(l, _)| l == label) {
            p.selected = i;
        }
    }
    app.update(Action::Accept);
    t0.elapsed()
}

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

    // The terminal's console (jobs on threads), a big session and the bundled profile loading
    // over and over while the loop's work is timed.
    let dir = std::env::temp_dir().join("myopilot-bench-console");
    let big = big_session(&dir.join("sessions"));
    let mut options = ConsoleOptions::demo();
    options.color = false;
    options.sessions_dir = big.parent().expect("folder").to_path_buf();
    options.profiles_dir = dir.join("profiles");
    let mut app = build(&options).expect("console");
    for _ in 0..1200 {
        app.advance(0.01);
    }
    let mut longest = Duration::ZERO;
    // The longest of the ticks that applied a finished load.
    let mut longest_applying = Duration::ZERO;
    let mut loads = 0u32;
    let mut ticks = 0u64;
    c.bench_function("advance + draw while a session and a profile load", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if !app.jobs.busy() {
                    longest = longest.max(pick(&mut app, Action::PickSession, "big.jsonl"));
                    longest = longest.max(pick(&mut app, Action::PickProfile, "demo (bundled)"));
                    loads += 1;
                }
                let busy = app.jobs.running().len();
                let t0 = Instant::now();
                app.advance(0.01);
                terminal.draw(|f| draw(black_box(&app), f)).expect("draw");
                let took = t0.elapsed();
                longest = longest.max(took);
                if app.jobs.running().len() < busy {
                    longest_applying = longest_applying.max(took);
                }
                total += took;
                ticks += 1;
            }
            total
        })
    });
    eprintln!(
        "longest loop iteration (advance + draw, or a pick) while loading: {:.2} ms over {ticks} ticks ({:.2} ms applying a result), {loads} loads of {:.0} MB + the profile",
        longest.as_secs_f64() * 1e3,
        longest_applying.as_secs_f64() * 1e3,
        std::fs::metadata(&big).map(|m| m.len()).unwrap_or(0) as f64 / 1e6
    );
    // The same ticks with nothing loading, then loading, paced as the terminal paces them
    // (10 ms apart): the longest and the 99th percentile of each (this machine's own noise
    // is in both).
    for loading in [false, true] {
        let mut took = Vec::new();
        for _ in 0..3000 {
            if loading && !app.jobs.busy() {
                took.push(pick(&mut app, Action::PickSession, "big.jsonl"));
                took.push(pick(&mut app, Action::PickProfile, "demo (bundled)"));
            }
            let t0 = Instant::now();
            app.advance(0.01);
            terminal.draw(|f| draw(black_box(&app), f)).expect("draw");
            let t = t0.elapsed();
            took.push(t);
            std::thread::sleep(Duration::from_millis(10).saturating_sub(t));
        }
        let what = if loading {
            "loading"
        } else {
            "nothing loading"
        };
        eprintln!("{what}: {}", paced_figures(&mut took));
    }
    while_saving(&dir);
}

/// The loop's longest iterations while a user's learned model is kept (`W`) as a new version
/// of their profile on a worker, again and again, the ticks paced as the terminal paces them.
fn while_saving(dir: &Path) {
    let fred = dir.join("profiles/fred");
    std::fs::create_dir_all(&fred).expect("profile folder");
    for f in ["profile.toml", "model.safetensors", "report.json"] {
        std::fs::copy(Path::new("profiles/demo").join(f), fred.join(f)).expect("copy");
    }
    let _ = std::fs::remove_dir_all(fred.join("history"));
    let mut options = ConsoleOptions::demo();
    options.color = false;
    options.profiles_dir = dir.join("profiles");
    options.profile = Some("fred".into());
    let mut app = build(&options).expect("console");
    let mut terminal = Terminal::new(TestBackend::new(160, 50)).expect("terminal");
    for _ in 0..300 {
        app.advance(0.01);
    }
    let (mut took, mut saves) = (Vec::new(), 0u32);
    for _ in 0..3000 {
        if app.adapt.saving.is_none() && app.adapt.kept == 0 {
            // A learned model in use (here: the weights as loaded), kept as the next version.
            let (net, varmap) = {
                let p = &app.pipeline().expect("fred").profile;
                (p.net.clone(), p.varmap.clone())
            };
            app.adapt.kept = 1;
            app.adapt.learned_in_use = true;
            app.adapt.learning_model = Some((net, varmap));
            if !app.armed() {
                app.update(Action::ToggleArm);
            }
            let t0 = Instant::now();
            app.update(Action::SaveModel);
            took.push(t0.elapsed());
            saves += 1;
        }
        let t0 = Instant::now();
        app.advance(0.01);
        terminal.draw(|f| draw(black_box(&app), f)).expect("draw");
        let t = t0.elapsed();
        took.push(t);
        std::thread::sleep(Duration::from_millis(10).saturating_sub(t));
    }
    eprintln!(
        "keeping a learned model: {saves} versions written, {}",
        paced_figures(&mut took)
    );
}

/// The paced iterations' figures: how many, the longest, the 99th percentile, how many over
/// the 20 ms goal.
fn paced_figures(took: &mut [Duration]) -> String {
    took.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    format!(
        "{} iterations, longest {:.2} ms, 99th percentile {:.2} ms, {} over 20 ms",
        took.len(),
        ms(took[took.len() - 1]),
        ms(took[took.len() * 99 / 100]),
        took.iter()
            .filter(|t| **t > Duration::from_millis(20))
            .count()
    )
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
