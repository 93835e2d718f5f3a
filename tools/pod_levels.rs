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

mod shared_users;

use anyhow::{Context, Result};
use myopilot::hgr::{self, Episode, TimePoint};
use myopilot::profile::Profile;
use myopilot::session::Split;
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

/// `testing` with every window corrected by the whole session's mean (the upper bound).
fn corrected_whole(testing: &[Episode], reference: &[f64; EMG_CHANNELS]) -> Vec<Episode> {
    let seen = mean_log_energy(testing);
    let gain = std::array::from_fn(|p| reference[p] - seen[p]);
    let mut out = testing.to_vec();
    for o in out.iter_mut().flat_map(|e| &mut e.observations) {
        scale(o, &gain);
    }
    out
}

/// `testing` with each window corrected by the running mean of the windows up to it, shrunk
/// by `n0` windows' weight (what a live console could do).
fn corrected_causal(testing: &[Episode], reference: &[f64; EMG_CHANNELS], n0: f64) -> Vec<Episode> {
    let mut out = testing.to_vec();
    let mut sum = [0.0; EMG_CHANNELS];
    let mut n = 0.0;
    for o in out.iter_mut().flat_map(|e| &mut e.observations) {
        for (pod, s) in sum.iter_mut().enumerate() {
            *s += log_energy(o, pod);
        }
        n += 1.0;
        let w = n / (n + n0);
        let gain = std::array::from_fn(|p| w * (reference[p] - sum[p] / n));
        scale(o, &gain);
    }
    out
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let models = PathBuf::from(args.next().context(
        "usage: pod_levels MODELS_DIR [DATA_DIR] [N0] (MODELS_DIR from eval --train-each --models)",
    )?);
    let data = PathBuf::from(args.next().as_deref().unwrap_or(shared_users::DEFAULT_DIR));
    let n0: f64 = match args.next() {
        Some(s) => s
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .with_context(|| format!("N0 {s:?}: a number of windows ≥ 0"))?,
        None => 300.0,
    };
    let users = shared_users::read_users(&data)?;
    let mut totals = [(0.0, 0.0); 3];
    println!(
        "per-pod level correction of the test session (causal: N0 = {n0} windows); cls / rec %"
    );
    println!(
        "{:8} {:>15} {:>15} {:>15}",
        "user", "none", "whole", "causal"
    );
    for user in &users {
        let dir = models.join(&user.name);
        let profile = Profile::load(&dir).with_context(|| dir.display().to_string())?;
        let mut featurizer = Featurizer::new(FeaturizerConfig {
            channels: hgr::channels_for(user),
            ..FeaturizerConfig::default()
        })?;
        let reference = mean_log_energy(&hgr::episodes(user, Split::Training, &mut featurizer));
        let testing = hgr::episodes(user, Split::Testing, &mut featurizer);
        let whole = corrected_whole(&testing, &reference);
        let causal = corrected_causal(&testing, &reference, n0);
        let mut line = format!("{:8}", user.name);
        for (total, episodes) in totals.iter_mut().zip([&testing, &whole, &causal]) {
            let (score, _) = hgr::score(&profile.net, episodes, TimePoint::First)?;
            total.0 += score.classification;
            total.1 += score.recognition;
            line += &format!(
                " {:>7.1} / {:>5.1}",
                100.0 * score.classification,
                100.0 * score.recognition
            );
        }
        println!("{line}");
    }
    let n = users.len() as f64;
    let mut line = format!("{:8}", "mean");
    for (c, r) in totals {
        line += &format!(" {:>7.1} / {:>5.1}", 100.0 * c / n, 100.0 * r / n);
    }
    println!("{line}");
    Ok(())
}
