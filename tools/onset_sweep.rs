//! The onset decider's settings (issue 30): per setting, the decider trained on each recording
//! session's first K takes of each gesture (`--within-session K`'s split) or on the
//! trainingSamples (cross-session), replayed over the takes scored there, pooled over the
//! participants given: movement onset → first right event (median, p90; from the label
//! beside), first event after the onset right, takes with no right event, events per minute of
//! rest. No network is trained: the decider is the whole of it, so a sweep takes seconds.
//!
//! ```sh
//! cargo run --release --example onset_sweep -- [--k 4] [--cross] FILES...
//! ```

use anyhow::{Context, Result};
use myopilot::hgr::onset::RestLevel;
use myopilot::session::{read_epn, EpnSample, Split};
use myopilot::study::onset::{replay, EventFigures, OnsetModel, OnsetSettings};
use myopilot::study::within::{plan, SessionIndex};
use std::path::PathBuf;

/// Points after the onset from which the gesture can be named.
const DELTAS: [usize; 7] = [10, 20, 30, 40, 60, 100, 200];
/// Points of EMG the features are taken from.
const WINDOWS: [usize; 2] = [40, 60];
/// SD above the rest mean at which the decider opens.
const OPEN_SD: [f64; 1] = [3.0];
/// The latest decision, points after the onset, and the share that decides before it (0: one
/// fixed decision at the delta).
const DEADLINES: [(usize, f64); 2] = [(0, 0.0), (100, 0.999)];

/// One session's calibration takes and the takes scored there.
type Session = (Vec<EpnSample>, Vec<EpnSample>);

fn main() -> Result<()> {
    let mut k = 4usize;
    let mut cross = false;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--k" => k = args.next().context("--k N")?.parse().context("--k N")?,
            "--cross" => cross = true,
            _ => files.push(PathBuf::from(a)),
        }
    }
    anyhow::ensure!(!files.is_empty(), "name the participants' EPN files");
    // Per participant: (calibration takes, scored takes) per session.
    let mut splits: Vec<(String, Vec<Session>)> = Vec::new();
    for f in &files {
        let user = read_epn(f).with_context(|| f.display().to_string())?;
        let sessions = if cross {
            let train: Vec<EpnSample> = user.split(Split::Training).cloned().collect();
            let test: Vec<EpnSample> = user.split(Split::Testing).cloned().collect();
            vec![(train, test)]
        } else {
            let index = SessionIndex::find_for(f)?.map(|(_, i)| i);
            plan(&user, index.as_ref(), k)?
                .into_iter()
                .map(|p| (p.calibration, p.scored))
                .collect()
        };
        splits.push((user.name.clone(), sessions));
    }
    println!(
        "{} participants, {}",
        splits.len(),
        if cross {
            "cross-session (trainingSamples → testingSamples)".to_string()
        } else {
            format!("within-session K = {k}")
        }
    );
    // Every setting of the grid.
    let mut grid = Vec::new();
    for &(deadline_points, min_share) in &DEADLINES {
        for &open_sd in &OPEN_SD {
            for &delta_points in &DELTAS {
                for &window_points in &WINDOWS {
                    grid.push(OnsetSettings {
                        delta_points,
                        window_points,
                        open_sd,
                        deadline_points: deadline_points.max(delta_points),
                        min_share,
                        ..OnsetSettings::default()
                    });
                }
            }
        }
    }
    for settings in grid {
        let mut all = EventFigures::default();
        let mut failed = 0;
        // Gesture takes with no event after the onset (rest named, or no opening), with a wrong
        // first event, never opened, and whose onset is the label's (no run above the level).
        let (mut silent, mut wrong, mut unopened, mut no_run) = (0usize, 0usize, 0usize, 0usize);
        for (_, sessions) in &splits {
            for (calibration, scored) in sessions {
                let refs: Vec<&EpnSample> = calibration.iter().collect();
                let (Ok(model), Some(rest)) = (
                    OnsetModel::fit(&refs, settings),
                    RestLevel::from_takes(&refs),
                ) else {
                    failed += 1;
                    continue;
                };
                for s in scored {
                    let t = replay(&model, s, &rest);
                    if let Some(onset) = t.onset {
                        if Some(onset) == t.labelled {
                            no_run += 1;
                        }
                        if t.decisions == 0 {
                            unopened += 1;
                        }
                        match t.events.iter().find(|e| e.point as usize >= onset) {
                            None => silent += 1,
                            Some(e) if e.gesture != t.gesture => wrong += 1,
                            _ => {}
                        }
                    }
                    all.add(&t);
                }
            }
        }
        println!(
            "open {} SD, from {} pts ({:.2} s), deadline {} pts at share {}, window {} pts: {} [first after onset: none {silent}, wrong {wrong}; never opened {unopened}; onset = label (no run) {no_run}]{}",
            settings.open_sd,
            settings.delta_points,
            settings.delta_points as f64 / 200.0,
            settings.deadline_points,
            settings.min_share,
            settings.window_points,
            all.line(),
            if failed > 0 {
                format!(" ({failed} sessions could not be fitted)")
            } else {
                String::new()
            }
        );
    }
    Ok(())
}
