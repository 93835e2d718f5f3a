//! `demo`: the signal pipeline over the bundled real recording, for a first look.

use anyhow::Result;
use myopilot::session::{read_epn_bytes, EpnUser};
use myopilot::signal::{Featurizer, FeaturizerConfig, Observation, Padding};
use std::io::Write;
use std::path::Path;

/// The bundled real recording (myo-readings-dataset, MIT, © 2021 Aljaž Frančič), compiled into
/// the library once: the bare command works with nothing else.
const BUNDLED_EPN: &[u8] = myopilot::console::setup::DEMO_EXCERPT;
/// The name the bundled recording goes by in messages.
const BUNDLED_NAME: &str = "tests/data/myo-readings/user-12345-excerpt.json (bundled)";

/// `demo`, and the bare command without a terminal: the pipeline over the bundled recording, one line per sample with each
/// channel's mean low-passed envelope as a bar, so a newcomer sees the data and the pipeline.
pub fn demo(out: &mut (impl Write + ?Sized)) -> Result<()> {
    let user: EpnUser = read_epn_bytes(Path::new(BUNDLED_NAME), BUNDLED_EPN)?;
    writeln!(out,
        "myopilot — bundled real recording: participant {} (myo-readings-dataset, MIT, © 2021 Aljaž Frančič)",
        user.name
    )?;
    writeln!(out,
        "pipeline: |x| → Butterworth 4th order 15 Hz → windows 300/40 → |STFT|² 24/12, 0..12 Hz → 13 × 24 × 12"
    )?;
    writeln!(
        out,
        "energy per EMG pod while the gesture is held (mean DC power of its windows):"
    )?;
    writeln!(out, "{:<28} {:>7}  pods 1 ........ 8", "sample", "windows")?;
    let bars = [' ', '▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let mut featurizer = Featurizer::new(FeaturizerConfig::default())?;
    for sample in &user.samples {
        let obs = featurizer.featurize_recording(&sample.frames(), Padding::None);
        // Windows whose last frame lies inside the gesture (all windows for noGesture).
        let active: Vec<&Observation> = obs
            .iter()
            .filter(|o| match &sample.ground_truth {
                Some(gt) => gt.get(o.end_frame(300) as usize).copied().unwrap_or(false),
                None => true,
            })
            .collect();
        let mut energy = [0.0f64; 8];
        for o in &active {
            for (c, e) in energy.iter_mut().enumerate() {
                *e += f64::from(o.at(0, 12, c)) / active.len() as f64;
            }
        }
        let line: String = energy
            .iter()
            .map(|&e| {
                // Log scale: 1e-3 (rest) .. 1e2 (strong contraction) over the 8 bar heights.
                let level = ((e.max(1e-12).log10() + 3.0) / 5.0 * 8.0).round();
                bars[level.clamp(0.0, 8.0) as usize]
            })
            .collect();
        writeln!(
            out,
            "{:<28} {:>7}  |{line}|",
            format!(
                "{}/{} {}",
                sample.split.short(),
                sample.id,
                sample.gesture.map(|g| g.name()).unwrap_or("?")
            ),
            obs.len()
        )?;
    }
    writeln!(out)?;
    writeln!(
        out,
        "next: `myopilot features FILE --sample ID --window K` prints an observation in full;"
    )?;
    writeln!(
        out,
        "      `myopilot import epn FILE --out DIR` turns EPN samples into session files."
    )?;
    Ok(())
}
