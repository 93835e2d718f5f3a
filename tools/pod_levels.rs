//! Per-pod level correction of a new session, measured on stored base models (a diagnostic,
//! not a method of the console): each pod's powers in the test session scaled so that its mean
//! log window energy matches the training sessions'. Three ways, side by side with the model
//! as it is:
//!
//! * `whole`: from every window of the scored session (it sees the session before scoring it:
//!   an upper bound, not something a live console can do);
//! * `causal`: from the windows seen so far, the current one included, shrunk towards no
//!   correction by `N0` windows' weight (w = n / (n + N0)), as a live running estimate would;
//! * `none`: the model as it is (the frozen figure of `eval --train-each`).
//!
//! Why: README → Recognition ("Per-pod levels") reports what it gains and what it costs, and
//! why it is not kept. `tools/lda_features.py --levels N0` gives LDA the same causal correction.
//!
//! ```sh
//! cargo run --release -- eval --train-each ../shared/data/myo-readings --preset supervised \
//!   --seed 1 --models /tmp/models-1 --recalibrate 0        # stores the base models
//! cargo run --release --example pod_levels -- /tmp/models-1 [DATA_DIR] [N0]   # N0: 300
//! ```

use anyhow::{Context, Result};
use myopilot::hgr::{self, Episode, Profile, TimePoint};
use myopilot::session::{read_epn, Split};
use myopilot::signal::{Featurizer, FeaturizerConfig, Observation, EMG_CHANNELS};
use std::path::PathBuf;

/// ln of one pod's total power over a window (13 bins × 24 frames); 1e-6 keeps a silent pod
/// finite.
fn log_energy(o: &Observation, pod: usize) -> f64 {
    let plane = o.bins * o.frames;
    let sum: f64 = o.data[pod * plane..(pod + 1) * plane]
        .iter()
        .map(|&v| f64::from(v))
        .sum();
    (sum + 1e-6).ln()
}

/// Mean log energy per pod over every window of `episodes`.
fn mean_log_energy(episodes: &[Episode]) -> [f64; EMG_CHANNELS] {
    let mut sum = [0.0; EMG_CHANNELS];
    let mut n = 0usize;
    for o in episodes.iter().flat_map(|e| &e.observations) {
        for (pod, s) in sum.iter_mut().enumerate() {
            *s += log_energy(o, pod);
        }
        n += 1;
    }
    sum.map(|s| s / n.max(1) as f64)
}

/// Multiplies each pod's powers by `exp(log_gain[pod])`.
fn scale(o: &mut Observation, log_gain: &[f64; EMG_CHANNELS]) {
    let plane = o.bins * o.frames;
    for (pod, g) in log_gain.iter().enumerate() {
        let k = g.exp() as f32;
        for v in &mut o.data[pod * plane..(pod + 1) * plane] {
            *v *= k;
        }
    }
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let models = PathBuf::from(args.next().context(
        "usage: pod_levels MODELS_DIR [DATA_DIR] [N0] (MODELS_DIR from eval --train-each --models)",
    )?);
    let data = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared/data/myo-readings"));
    let n0: f64 = match args.next() {
        Some(s) => s
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .with_context(|| format!("N0 {s:?}: a number of windows ≥ 0"))?,
        None => 300.0,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&data)
        .with_context(|| format!("{}: cannot list the data folder", data.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{}: no .json data files", data.display());
    let modes = ["none", "whole", "causal"];
    let mut totals = [(0.0, 0.0); 3];
    println!(
        "per-pod level correction of the test session (causal: N0 = {n0} windows); cls / rec %"
    );
    println!(
        "{:8} {:>15} {:>15} {:>15}",
        "user", modes[0], modes[1], modes[2]
    );
    for path in &files {
        let user = read_epn(path).with_context(|| path.display().to_string())?;
        let dir = models.join(&user.name);
        let profile = Profile::load(&dir).with_context(|| dir.display().to_string())?;
        let mut featurizer = Featurizer::new(FeaturizerConfig {
            channels: hgr::channels_for(&user),
            ..FeaturizerConfig::default()
        })?;
        let training = hgr::episodes(&user, Split::Training, &mut featurizer);
        let testing = hgr::episodes(&user, Split::Testing, &mut featurizer);
        let reference = mean_log_energy(&training);
        let mut line = format!("{:8}", user.name);
        for (m, mode) in modes.iter().enumerate() {
            let mut episodes = testing.clone();
            match *mode {
                "whole" => {
                    let seen = mean_log_energy(&testing);
                    let gain = std::array::from_fn(|p| reference[p] - seen[p]);
                    for o in episodes.iter_mut().flat_map(|e| &mut e.observations) {
                        scale(o, &gain);
                    }
                }
                "causal" => {
                    let mut sum = [0.0; EMG_CHANNELS];
                    let mut n = 0.0;
                    for o in episodes.iter_mut().flat_map(|e| &mut e.observations) {
                        for (pod, s) in sum.iter_mut().enumerate() {
                            *s += log_energy(o, pod);
                        }
                        n += 1.0;
                        let w = n / (n + n0);
                        let gain = std::array::from_fn(|p| w * (reference[p] - sum[p] / n));
                        scale(o, &gain);
                    }
                }
                _ => {}
            }
            let (score, _) = hgr::score(&profile.net, &episodes, TimePoint::First)?;
            totals[m].0 += score.classification;
            totals[m].1 += score.recognition;
            line += &format!(
                " {:>7.1} / {:>5.1}",
                100.0 * score.classification,
                100.0 * score.recognition
            );
        }
        println!("{line}");
    }
    let n = files.len() as f64;
    let mut line = format!("{:8}", "mean");
    for (c, r) in totals {
        line += &format!(" {:>7.1} / {:>5.1}", 100.0 * c / n, 100.0 * r / n);
    }
    println!("{line}");
    Ok(())
}
