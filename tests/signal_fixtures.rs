//! The signal pipeline against fixtures written once by scipy (`tools/gen_fixtures.py`):
//! Butterworth coefficients, the causal filtered stream of real EMG, and spectrogram
//! observations of real windows. Agreement is required to 1e-6 relative or better.

use myopilot::session::read_epn;
use myopilot::signal::{
    butterworth_lowpass_sos, Featurizer, FeaturizerConfig, FilterSpec, Frame, Padding, SosFilter,
};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
struct Design {
    order: usize,
    cutoff_hz: f64,
    fs_hz: f64,
    sos: Vec<[f64; 6]>,
}

#[derive(Deserialize)]
struct Case {
    split: String,
    sample: String,
    points: usize,
    windows_total: usize,
    quaternions: Vec<[f64; 4]>,
    filtered: Vec<Vec<f64>>,
    observations: std::collections::BTreeMap<String, Vec<Vec<Vec<f64>>>>,
}

#[derive(Deserialize)]
struct Fixture {
    designs: Vec<Design>,
    cases: Vec<Case>,
}

fn fixture() -> Fixture {
    let text = std::fs::read_to_string("tests/fixtures/signal.json").expect("fixture present");
    serde_json::from_str(&text).expect("fixture parses")
}

fn rel_err(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// The excerpt's EMG with the fixture's quaternion track, as pipeline frames.
fn case_frames(case: &Case) -> Vec<Frame> {
    let user = read_epn(Path::new("tests/data/myo-readings/user-12345-excerpt.json"))
        .expect("excerpt loads");
    let split = if case.split == "trainingSamples" {
        "training"
    } else {
        "testing"
    };
    let sample = user
        .find(&format!("{split}/{}", case.sample))
        .expect("sample in excerpt");
    assert_eq!(sample.emg.len(), case.points);
    sample
        .emg
        .iter()
        .zip(&case.quaternions)
        .map(|(emg, q)| Frame {
            emg: *emg,
            quat: q.map(|v| v as f32),
            imu_present: true,
        })
        .collect()
}

#[test]
fn butterworth_coefficients_match_scipy() {
    for d in fixture().designs {
        let sos = butterworth_lowpass_sos(FilterSpec {
            order: d.order,
            cutoff_hz: d.cutoff_hz,
            fs_hz: d.fs_hz,
        })
        .unwrap();
        assert_eq!(sos.len(), d.sos.len(), "order {}", d.order);
        if d.order % 2 == 0 {
            // Even orders: the same sections in the same order, coefficient by coefficient.
            for (mine, theirs) in sos.iter().zip(&d.sos) {
                let m = [
                    mine.b[0], mine.b[1], mine.b[2], mine.a[0], mine.a[1], mine.a[2],
                ];
                for (a, b) in m.iter().zip(theirs) {
                    assert!(
                        rel_err(*a, *b) < 1e-12,
                        "order {}: {m:?} vs {theirs:?}",
                        d.order
                    );
                }
            }
        }
        // Every order: the same impulse response (scipy pairs an odd order's zeros differently,
        // which changes the sections but not the filter).
        let mut mine = SosFilter::new(sos);
        let mut theirs = SosFilter::new(
            d.sos
                .iter()
                .map(|s| myopilot::signal::Biquad {
                    b: [s[0], s[1], s[2]],
                    a: [s[3], s[4], s[5]],
                })
                .collect(),
        );
        for i in 0..400 {
            let x = if i == 0 { 1.0 } else { 0.0 };
            let (a, b) = (mine.push(x), theirs.push(x));
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1e-6),
                "order {} step {i}",
                d.order
            );
        }
    }
}

#[test]
fn causal_filter_of_real_emg_matches_scipy_sosfilt() {
    for case in fixture().cases {
        let frames = case_frames(&case);
        let mut filters: Vec<SosFilter> = (0..12)
            .map(|_| SosFilter::from_spec(FilterSpec::PAPER).unwrap())
            .collect();
        let mut worst = 0.0f64;
        for (i, expected) in case.filtered.iter().enumerate() {
            let values = frames.get(i).map(Frame::channels).unwrap_or([0.0; 12]);
            for c in 0..12 {
                let y = filters[c].push(f64::from(values[c]).abs());
                // Relative to the channel's signal scale, so near-zero points don't dominate.
                let scale = expected[c].abs().max(1e-9);
                worst = worst.max((y - expected[c]).abs() / scale);
            }
        }
        assert!(
            worst < 1e-9,
            "{} {}: worst relative error {worst:e}",
            case.split,
            case.sample
        );
    }
}

#[test]
fn observations_of_real_windows_match_scipy_spectrogram() {
    for case in fixture().cases {
        let frames = case_frames(&case);
        let mut f = Featurizer::new(FeaturizerConfig::default()).unwrap();
        let obs = f.featurize_recording(&frames, Padding::Zero);
        assert_eq!(obs.len(), case.windows_total);
        for (k, expected) in &case.observations {
            let k: usize = k.parse().unwrap();
            let o = &obs[k];
            assert_eq!((o.bins, o.frames, o.channels), (13, 24, 12));
            assert_eq!(o.start_frame, 40 * k as u64);
            let mut worst = 0.0f64;
            let mut floored = 0usize;
            for (c, per_channel) in expected.iter().enumerate() {
                // Below 1e-12 of the channel's peak power both implementations are rounding
                // noise (the DFT sums terms up to the peak's size), so the comparison there is
                // absolute at that floor; everywhere else it is relative per element.
                let peak = per_channel
                    .iter()
                    .flatten()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                let floor = 1e-12 * peak;
                for (b, per_bin) in per_channel.iter().enumerate() {
                    for (t, &v) in per_bin.iter().enumerate() {
                        let mine = f64::from(o.at(b, t, c));
                        if v.abs() < floor {
                            floored += 1;
                            assert!((mine - v).abs() < floor, "ch {c} bin {b} frame {t}");
                        } else {
                            worst = worst.max(rel_err(mine, v));
                        }
                    }
                }
            }
            eprintln!(
                "{} {} window {k}: worst relative error {worst:.2e} ({floored} values under the floor)",
                case.split, case.sample
            );
            // Only the padded last window (mostly the filter's ring-down) may sit under the floor.
            if k + 1 < case.windows_total {
                assert!(floored < 20, "window {k}: {floored} values under the floor");
            }
            assert!(
                worst < 1e-6,
                "{} {} window {k}: worst relative error {worst:e}",
                case.split,
                case.sample
            );
        }
    }
}
