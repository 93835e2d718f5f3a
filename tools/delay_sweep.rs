//! Onset → event delays of stored models under other strides and recognizer rules, without
//! retraining (a diagnostic for issue 19's "faster response"). Each participant's base model is
//! replayed once per stride over their testing session (greedy window labels), then every
//! recognizer setting runs on those labels. Per setting, over the participants given: median
//! and 90th percentile of the delay from a gesture's groundTruth onset to the end of the window
//! at which the right event fired, gesture samples without the right event, samples whose first
//! event was another gesture, and events fired during noGesture samples.
//!
//! ```sh
//! myopilot eval --train-each FILES... --seed 1 --recalibrate 0 --models /tmp/models   # stores them
//! cargo run --example delay_sweep -- /tmp/models FILES...
//! ```

use anyhow::{Context, Result};
use myopilot::hgr::{self, RecognizerConfig};
use myopilot::profile::Profile;
use myopilot::session::{read_epn, Split};
use std::path::PathBuf;

/// Strides tried, frames (the profile's own is 40).
const STRIDES: [usize; 3] = [40, 20, 10];
/// Windows the leading gesture needs before an event.
const MIN_WINDOWS: [usize; 5] = [1, 2, 3, 4, 6];
/// Vote shares the leading gesture needs.
const FLOORS: [f32; 3] = [0.5, 0.6, 0.8];

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let models = PathBuf::from(args.next().context(
        "usage: delay_sweep MODELS_DIR FILES... (MODELS_DIR from eval --train-each --models)",
    )?);
    let files: Vec<PathBuf> = args.map(PathBuf::from).collect();
    anyhow::ensure!(
        !files.is_empty(),
        "name the participants' EPN files after MODELS_DIR"
    );
    // Per stride, every participant's replayed samples.
    let mut replayed: Vec<Vec<hgr::ReplayedSample>> = vec![Vec::new(); STRIDES.len()];
    let mut names = Vec::new();
    for f in &files {
        let user = read_epn(f).with_context(|| f.display().to_string())?;
        let dir = models.join(&user.name);
        let profile = Profile::load(&dir).with_context(|| dir.display().to_string())?;
        let channels = profile.file.featurizer.featurizer().channels;
        for (k, &stride) in STRIDES.iter().enumerate() {
            replayed[k].extend(
                hgr::replay_labels(&profile.net, &user, Split::Testing, channels, stride)
                    .with_context(|| f.display().to_string())?,
            );
        }
        names.push(user.name);
    }
    println!("participants: {}", names.join(", "));
    println!(
        "{:>6} {:>4} {:>5} {:>8} {:>8} {:>7} {:>7} {:>12}",
        "stride", "min", "floor", "median s", "p90 s", "missed", "wrong1", "rest events"
    );
    for (k, &stride) in STRIDES.iter().enumerate() {
        for &min_windows in &MIN_WINDOWS {
            for &confidence_floor in &FLOORS {
                let config = RecognizerConfig {
                    min_windows,
                    confidence_floor,
                    ..RecognizerConfig::default()
                };
                let d = hgr::delays_of(&replayed[k], stride, config);
                let (med, p90) = hgr::median_p90(&d.delays_s).unwrap_or((f64::NAN, f64::NAN));
                println!(
                    "{stride:>6} {min_windows:>4} {confidence_floor:>5.2} {med:>8.2} {p90:>8.2} {:>7} {:>7} {:>5} / {:<5}",
                    d.missed, d.wrong_first, d.rest_events, d.rest_samples
                );
            }
        }
    }
    Ok(())
}
