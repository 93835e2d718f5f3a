//! How well the labels an operator's feedback implies agree with groundTruth: for every gesture
//! take of each participant, the windows at or above a fraction of the take's peak EMG power
//! (what `hgr::feedback::implied_labels` marks) against the windows groundTruth labels (the labels
//! the model is trained and scored on), as a Dice factor; the mean per participant and over
//! them, for a range of fractions, on the training and the testing sessions.
//!
//! Why: `IMPLIED_POWER_FRACTION` is chosen from the training sessions' figures this prints.
//!
//! ```sh
//! cargo run --release --example feedback_labels [DIR]   # DIR: ../shared/data/myo-readings
//! ```

mod shared_users;

use anyhow::Result;
use myopilot::gesture::Gesture;
use myopilot::hgr;
use myopilot::hgr::feedback::working_windows;
use myopilot::session::Split;
use myopilot::signal::{Featurizer, FeaturizerConfig};
use std::path::PathBuf;

const FRACTIONS: [f32; 8] = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5];

fn main() -> Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(shared_users::DEFAULT_DIR));
    let users = shared_users::read_users(&dir)?;
    for split in [Split::Training, Split::Testing] {
        println!(
            "{split:?} sessions: mean Dice of implied and groundTruth windows over gesture takes"
        );
        print!("{:8}", "user");
        for f in FRACTIONS {
            print!(" {f:>6.2}");
        }
        println!();
        let mut sums = [0.0f64; FRACTIONS.len()];
        for user in &users {
            let mut featurizer = Featurizer::new(FeaturizerConfig {
                channels: hgr::channels_for(user),
                ..FeaturizerConfig::default()
            })?;
            let takes: Vec<hgr::Episode> = hgr::episodes(user, split, &mut featurizer)
                .into_iter()
                .filter(|e| e.gesture != Gesture::NoGesture)
                .collect();
            print!("{:8}", user.name);
            for (k, &f) in FRACTIONS.iter().enumerate() {
                let mean = takes
                    .iter()
                    .map(|e| {
                        let truth: Vec<bool> =
                            e.labels.iter().map(|&g| g != Gesture::NoGesture).collect();
                        let marked: Vec<Gesture> = working_windows(&e.observations, f)
                            .into_iter()
                            .map(|w| if w { e.gesture } else { Gesture::NoGesture })
                            .collect();
                        hgr::overlap_factor(&truth, &marked, e.gesture)
                    })
                    .sum::<f64>()
                    / takes.len().max(1) as f64;
                sums[k] += mean;
                print!(" {mean:>6.3}");
            }
            println!();
        }
        print!("{:8}", "mean");
        for s in sums {
            print!(" {:>6.3}", s / users.len() as f64);
        }
        println!("\n");
    }
    Ok(())
}
