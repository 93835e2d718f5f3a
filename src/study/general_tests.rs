use super::*;
use crate::synth::{synthetic_user, SynthConfig};

fn bump(peak: usize) -> [f32; 8] {
    unit(crate::synth::ring_pattern(
        peak,
        [1.0, 0.55, 0.2, 0.08, 0.03],
    ))
}

#[test]
fn users_turned_by_known_shifts_come_back_to_one_frame() {
    // One asymmetric waveOut shape, each user wearing the armband turned by a known shift
    // (pod c of user u reads canonical pod c − shift), with a little per-user noise.
    let base = unit([1.0, 0.7, 0.25, 0.05, 0.02, 0.03, 0.1, 0.4]);
    let shifts = [0usize, 3, 5, 1, 6, 2, 7];
    let mut rng = Rng::new(4);
    let patterns: Vec<[f32; 8]> = shifts
        .iter()
        .map(|&s| {
            unit(std::array::from_fn(|c| {
                base[(c + 8 - s) % 8] * (1.0 + 0.05 * rng.normal() as f32)
            }))
        })
        .collect();
    let frame = canonical_frame(&patterns, false).unwrap();
    assert!(frame.rounds <= CANONICAL_ROUNDS);
    // Every user turned by their rotation lands on the same pattern: the first user's
    // frame (shift 0), up to the noise.
    for (p, r) in patterns.iter().zip(&frame.rotations) {
        let turned = r.apply(p);
        let cos: f32 = turned.iter().zip(&base).map(|(a, b)| a * b).sum();
        assert!(cos > 0.99, "{r:?}: {cos}");
    }
    // Relative turns are the known shifts: user u's rotation undoes shift u.
    for (&s, r) in shifts.iter().zip(&frame.rotations) {
        assert_eq!(usize::from(r.shift), s, "{:?}", frame.rotations);
        assert!(!r.reversed);
    }
    let cos: f32 = frame
        .reference
        .pattern
        .iter()
        .zip(&base)
        .map(|(a, b)| a * b)
        .sum();
    assert!(cos > 0.999, "the mean is the shared shape: {cos}");
    assert_eq!(frame.reference.takes, shifts.len());
    assert!(canonical_frame(&[], false).is_err());
    // Bumps around different pods: the frame is the first user's.
    let f = canonical_frame(&[bump(2), bump(5), bump(0)], false).unwrap();
    let peaks: Vec<usize> = [bump(2), bump(5), bump(0)]
        .iter()
        .zip(&f.rotations)
        .map(|(p, r)| {
            let t = r.apply(p);
            (0..8).max_by(|&a, &b| t[a].total_cmp(&t[b])).unwrap()
        })
        .collect();
    assert_eq!(peaks, [2, 2, 2]);
}

fn users(n: usize) -> Vec<EpnUser> {
    (0..n)
        .map(|i| {
            let u = synthetic_user(SynthConfig {
                seed: 20 + i as u64,
                per_gesture: 1,
                points: 600,
                imu: false,
            });
            // Each user wears the armband turned by i pods.
            let r = Rotation {
                shift: (i % 8) as u8,
                reversed: false,
            };
            EpnUser {
                samples: u.samples.iter().map(|s| r.apply_sample(s)).collect(),
                ..u
            }
        })
        .collect()
}

fn tiny() -> Hyper {
    Hyper {
        filters: 2,
        epochs: 4,
        batch: 16,
        average_last: 2,
        ..Hyper::preset("supervised").unwrap()
    }
}

fn frame_of(us: &[EpnUser]) -> CanonicalFrame {
    let patterns: Vec<_> = us.iter().map(|u| user_pattern(u).unwrap()).collect();
    canonical_frame(&patterns, false).unwrap()
}

fn weights(t: &GeneralTrainer) -> Vec<(String, Vec<f32>)> {
    let data = t.varmap.data().lock().unwrap();
    let mut v: Vec<(String, Vec<f32>)> = data
        .iter()
        .map(|(k, var)| {
            (
                k.clone(),
                var.as_tensor().flatten_all().unwrap().to_vec1().unwrap(),
            )
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn synthetic_users_turned_apart_are_undone_by_the_frame() {
    let us = users(4);
    let f = frame_of(&us);
    // User i's channel c reads pod c + i of the first user: the turn back takes raw pod
    // c − i, a shift of −i.
    for (i, r) in f.rotations.iter().enumerate() {
        assert_eq!(usize::from(r.shift), (8 - i % 8) % 8, "{:?}", f.rotations);
    }
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    crate::signal::force_portable_kernels(true);
    let us = users(4);
    let names: Vec<String> = (0..us.len()).map(|i| format!("u{i}")).collect();
    let frame = frame_of(&us);
    let settings = GeneralSettings {
        mix_users: 2,
        checkpoint_every: 2,
        stop_after: None,
    };
    let mut loads = 0usize;
    let mut whole = GeneralTrainer::new(tiny(), names.clone(), frame.clone(), 2).unwrap();
    let mut seen = Vec::new();
    let end = whole
        .run(
            &settings,
            |i| {
                loads += 1;
                Ok(us[i].clone())
            },
            |p| seen.push((p.pass, p.done)),
            |_| Ok(()),
        )
        .unwrap();
    assert_eq!(end, RunEnd::Finished);
    assert_eq!(loads, 4 * 4, "each user loaded once per pass");
    assert_eq!(seen.len(), 16);
    assert_eq!(whole.state.passes.len(), 4);
    assert_eq!(whole.state.averaged, 2);

    // The same run stopped after 5 users (mid-pass 2, at the next block boundary), its checkpoint through a safetensors
    // file and JSON, then resumed in a new trainer.
    let mut part = GeneralTrainer::new(tiny(), names, frame, 2).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("checkpoint.safetensors");
    let mut saved = None;
    let end = part
        .run(
            &GeneralSettings {
                stop_after: Some(5),
                ..settings
            },
            |i| Ok(us[i].clone()),
            |_| {},
            |c| {
                candle_core::safetensors::save(&c.tensors, &file)?;
                saved = Some(serde_json::to_string(&c.state).unwrap());
                Ok(())
            },
        )
        .unwrap();
    assert_eq!(end, RunEnd::Stopped);
    let state = saved.unwrap();
    let state: GeneralState = serde_json::from_str(&state).unwrap();
    // Pass 1 took blocks of 2 and 2; pass 2 one block of 2: 6 users loaded.
    assert_eq!(
        (state.pass, state.position),
        (1, 2),
        "stopped at a block boundary"
    );
    let tensors = candle_core::safetensors::load(&file, &candle_core::Device::Cpu).unwrap();
    drop(part);
    let mut resumed = GeneralTrainer::resume(Checkpoint { state, tensors }).unwrap();
    let end = resumed
        .run(&settings, |i| Ok(us[i].clone()), |_| {}, |_| Ok(()))
        .unwrap();
    assert_eq!(end, RunEnd::Finished);
    assert_eq!(resumed.state.steps, whole.state.steps);
    for ((n, a), (_, b)) in weights(&whole).iter().zip(weights(&resumed)) {
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0f32, f32::max);
        assert!(worst < 1e-5, "{n}: differs by {worst}");
    }
    assert_eq!(resumed.state.passes, whole.state.passes);
}

#[test]
fn only_the_supervised_method_streams() {
    let us = users(2);
    let frame = frame_of(&us);
    let err = GeneralTrainer::new(
        Hyper::preset("fast").unwrap(),
        vec!["a".into(), "b".into()],
        frame,
        2,
    )
    .err()
    .unwrap();
    assert!(err.to_string().contains("supervised"), "{err}");
}
