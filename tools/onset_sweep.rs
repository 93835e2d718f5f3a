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
use myopilot::hgr::decider::{FeatureSet, OnsetModel, OnsetSettings};
use myopilot::hgr::event_figures::EventFigures;
use myopilot::hgr::onset::RestLevel;
use myopilot::session::{read_epn, EpnSample, Split};
use myopilot::study::onset::replay;
use myopilot::study::within::{plan, SessionIndex};
use std::path::PathBuf;

/// Points after the onset from which the gesture can be named.
const DELTAS: [usize; 3] = [40, 60, 100];
/// Points of EMG the features are taken from.
const WINDOWS: [usize; 2] = [40, 60];
/// Training windows' spread around the decision points.
const SPREADS: [usize; 2] = [0, 20];
/// SD above the rest mean at which the decider opens.
const OPEN_SD: [f64; 1] = [3.0];
/// The latest decision, points after the onset, and the share that decides before it (0: one
/// fixed decision at the delta).
const DEADLINES: [(usize, f64); 1] = [(0, 0.0)];

/// One session's calibration takes and the takes scored there.
type Session = (Vec<EpnSample>, Vec<EpnSample>);

fn main() -> Result<()> {
    let mut k = 4usize;
    let mut cross = false;
    let mut dump: Option<PathBuf> = None;
    let mut network: Option<PathBuf> = None;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--k" => k = args.next().context("--k N")?.parse().context("--k N")?,
            "--cross" => cross = true,
            "--network-events" => {
                network = Some(PathBuf::from(args.next().context("--network-events FILE")?))
            }
            "--dump" => dump = Some(PathBuf::from(args.next().context("--dump FILE")?)),
            _ => files.push(PathBuf::from(a)),
        }
    }
    anyhow::ensure!(!files.is_empty(), "name the participants' EPN files");
    // Per participant: (calibration takes, scored takes) per session.
    let mut splits: Vec<(String, Vec<Session>)> = Vec::new();
    // (The sessions' scored takes keep their split and key: `--network-events` finds them so.)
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
    if let Some(path) = dump {
        return dump_rows(&splits, &path);
    }
    if let Some(path) = network {
        return with_network(&splits, &path);
    }
    // Every setting of the grid.
    let mut grid = Vec::new();
    for &(deadline_points, min_share) in &DEADLINES {
        for &open_sd in &OPEN_SD {
            for &delta_points in &DELTAS {
                for &window_points in &WINDOWS {
                    for features in FeatureSet::ALL {
                        for &train_spread_points in &SPREADS {
                            grid.push(OnsetSettings {
                                delta_points,
                                window_points,
                                open_sd,
                                deadline_points: deadline_points.max(delta_points),
                                min_share,
                                features,
                                train_spread_points,
                                ..OnsetSettings::default()
                            });
                        }
                    }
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
            "open {} SD, from {} pts ({:.2} s), deadline {} pts at share {}, window {} pts, {:?}, spread {}: {} [first after onset: none {silent}, wrong {wrong}; never opened {unopened}; onset = label (no run) {no_run}]{}",
            settings.open_sd,
            settings.delta_points,
            settings.delta_points as f64 / 200.0,
            settings.deadline_points,
            settings.min_share,
            settings.window_points,
            settings.features,
            settings.train_spread_points,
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

/// Writes, per session, the classifier's training rows and rows at each scored gesture take's
/// movement onset + 60 points (rest takes: every 20 points), all features, as CSV
/// (`user,session,part,label,features...`), for trying other classifiers outside.
fn dump_rows(splits: &[(String, Vec<Session>)], path: &std::path::Path) -> Result<()> {
    use myopilot::hgr::decider::training_rows;
    use myopilot::hgr::onset::{labelled_onset, movement_onset};
    use std::io::Write;
    let settings = OnsetSettings {
        features: FeatureSet::TdCovHalves,
        train_spread_points: 20,
        ..OnsetSettings::default()
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    let row = |out: &mut std::io::BufWriter<std::fs::File>,
               u: &str,
               si: usize,
               part: &str,
               g: myopilot::gesture::Gesture,
               r: &[f64]|
     -> Result<()> {
        write!(out, "{u},{si},{part},{}", g.index())?;
        for v in r {
            write!(out, ",{v}")?;
        }
        writeln!(out)?;
        Ok(())
    };
    for (u, sessions) in splits {
        for (si, (calibration, scored)) in sessions.iter().enumerate() {
            let refs: Vec<&EpnSample> = calibration.iter().collect();
            let Some(rest) = RestLevel::from_takes(&refs) else {
                continue;
            };
            let (rows, labels) = training_rows(&refs, settings, &rest);
            for (r, g) in rows.iter().zip(&labels) {
                row(&mut out, u, si, "train", *g, r)?;
            }
            let w = settings.window_points;
            for s in scored {
                let g = s.gesture.unwrap_or(myopilot::gesture::Gesture::NoGesture);
                match labelled_onset(s).filter(|_| g != myopilot::gesture::Gesture::NoGesture) {
                    Some(l) => {
                        let onset = movement_onset(&s.emg, l, &rest);
                        for delta in [40, 50, 60, 80, 100] {
                            let end = onset + delta;
                            if end >= w && end <= s.emg.len() {
                                let part = format!("test{delta}");
                                row(
                                    &mut out,
                                    u,
                                    si,
                                    &part,
                                    g,
                                    &settings.features.of(&s.emg[end - w..end]),
                                )?;
                            }
                        }
                    }
                    None => {
                        let mut end = w;
                        while end <= s.emg.len() {
                            row(
                                &mut out,
                                u,
                                si,
                                "rest",
                                g,
                                &settings.features.of(&s.emg[end - w..end]),
                            )?;
                            end += 20;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// The decider (default settings) and the network's events from `eval --events FILE` on the
/// same takes: each alone and merged as the console merges them
/// ([`myopilot::hgr::decider::onset_first_events`]), the figures of each.
fn with_network(splits: &[(String, Vec<Session>)], path: &std::path::Path) -> Result<()> {
    for open_sd in [3.0, 4.0, 5.0, 6.0] {
        for delta_points in [40, 60] {
            for abstain_below in [0.0, 0.9, 0.99, 0.999] {
                // Deciding at the delay when sure (min_share), else looking again until the
                // deadline, then abstaining below abstain_below.
                for (deadline_points, min_share) in [
                    (delta_points, 0.0),
                    (delta_points + 20, 0.99),
                    (delta_points + 40, 0.99),
                ] {
                    let settings = OnsetSettings {
                        open_sd,
                        delta_points,
                        deadline_points,
                        min_share,
                        abstain_below,
                        ..OnsetSettings::default()
                    };
                    println!(
                        "open {open_sd} SD, {delta_points} pts after the opening (sure: share {min_share}, else up to {deadline_points} pts), abstaining below a share of {abstain_below}:"
                    );
                    with_network_at(splits, path, settings)?;
                }
            }
        }
    }
    Ok(())
}

fn with_network_at(
    splits: &[(String, Vec<Session>)],
    path: &std::path::Path,
    settings: OnsetSettings,
) -> Result<()> {
    use myopilot::gesture::Gesture;
    use myopilot::hgr::decider::onset_first_events;
    use myopilot::hgr::event_figures::TakeEvents;
    type Events = std::collections::HashMap<
        String,
        std::collections::HashMap<
            String,
            std::collections::HashMap<String, Vec<serde_json::Value>>,
        >,
    >;
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let all: Events = serde_json::from_str(&text).with_context(|| path.display().to_string())?;
    let (mut alone, mut net, mut merged) = (
        EventFigures::default(),
        EventFigures::default(),
        EventFigures::default(),
    );
    let mut missing = 0usize;
    for (user, sessions) in splits {
        for (calibration, scored) in sessions {
            let refs: Vec<&EpnSample> = calibration.iter().collect();
            let (Ok(model), Some(rest)) = (
                OnsetModel::fit(&refs, settings),
                RestLevel::from_takes(&refs),
            ) else {
                continue;
            };
            for s in scored {
                let Some(list) = all
                    .get(user)
                    .and_then(|u| u.get(s.split.short()))
                    .and_then(|sp| sp.get(&s.id))
                else {
                    missing += 1;
                    continue;
                };
                let network: Vec<(Gesture, usize)> = list
                    .iter()
                    .filter_map(|e| {
                        let name = e.get("gesture")?.as_str()?;
                        let g = Gesture::ALL.into_iter().find(|g| g.name() == name)?;
                        let p = e.get("point")?.as_u64()?;
                        Some((g, usize::try_from(p).ok()?))
                    })
                    .collect();
                alone.add(&replay(&model, s, &rest));
                net.add(&TakeEvents::of(s, &network, &rest));
                let both = onset_first_events(&model, &s.emg, &network);
                merged.add(&TakeEvents::of(s, &both, &rest));
            }
        }
    }
    if missing > 0 {
        println!("  takes missing from {}: {missing}", path.display());
    }
    println!("  the decider alone: {}", alone.line());
    println!("  the network alone (its events): {}", net.line());
    println!("  the decider, the network correcting: {}", merged.line());
    Ok(())
}
