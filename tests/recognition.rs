//! Recognition on tiny synthetic data (fast; real-data figures come from `myopilot eval`):
//! both training methods learn, a seed repeats a run, profiles round-trip, bad profiles and bad
//! data are clear errors.

mod common;

use common::{all_weights, tmpdir};
use myopilot::gesture::Gesture;
use myopilot::hgr::{
    episodes, q_values, score, train, Episode, Hyper, Method, NetConfig, TimePoint,
};
use myopilot::profile::{
    FeaturizerSettings, Profile, ProfileFile, PROFILE_FORMAT, PROFILE_VERSION,
};
use myopilot::session::Split;
use myopilot::signal::{ChannelSet, Featurizer, FeaturizerConfig};
use myopilot::synth::{synthetic_user, SynthConfig};

fn data(seed: u64) -> (Vec<Episode>, Vec<Episode>) {
    let user = synthetic_user(SynthConfig {
        seed,
        per_gesture: 3,
        points: 600,
        imu: false,
    });
    let mut f = Featurizer::new(FeaturizerConfig {
        channels: ChannelSet::Emg,
        ..FeaturizerConfig::default()
    })
    .unwrap();
    (
        episodes(&user, Split::Training, &mut f),
        episodes(&user, Split::Testing, &mut f),
    )
}

fn tiny() -> NetConfig {
    NetConfig {
        in_channels: 8,
        filters: 2,
        ..NetConfig::default()
    }
}

/// Supervised settings for the tiny network: learns the synthetic gestures in a few epochs.
fn tiny_supervised(epochs: usize) -> Hyper {
    Hyper {
        method: Method::Supervised,
        filters: 2,
        epochs,
        learning_rate: 3e-3,
        beta1: 0.9,
        batch: 16,
        ..Hyper::paper()
    }
}

#[test]
fn supervised_training_learns_synthetic_gestures() {
    common::portable_kernels();
    let (tr, te) = data(11);
    let h = tiny_supervised(8);
    let trained = train(&tr, tiny(), &h, |_| {}).unwrap();
    let first = trained.curve.first().unwrap().window_accuracy;
    let last = trained.curve.last().unwrap().window_accuracy;
    assert!(last > first, "window accuracy {first} → {last}");
    let (s, answers) = score(&trained.net, &te, TimePoint::First).unwrap();
    assert!(
        s.classification >= 0.6,
        "classification {}",
        s.classification
    );
    assert_eq!(answers.len(), 18);
    assert_eq!(answers[0].response.time_points[..3], [1, 41, 81]);
}

/// DQN settings for the tiny network, a short run of `base`.
fn tiny_dqn(base: Hyper) -> Hyper {
    Hyper {
        filters: 2,
        epochs: 2,
        batch: 8,
        train_every: 8,
        epsilon_decay: 5e-3,
        ..base
    }
}

/// Trains twice with `h` and checks the runs are the same; returns one.
fn trained_twice(tr: &[Episode], h: &Hyper) -> myopilot::hgr::Trained {
    let a = train(tr, tiny(), h, |_| {}).unwrap();
    let b = train(tr, tiny(), h, |_| {}).unwrap();
    assert_eq!(a.curve, b.curve, "same seed, same run");
    a
}

#[test]
fn dqn_training_runs_the_paper_loop_and_a_seed_repeats_it() {
    common::portable_kernels();
    let (tr, _) = data(12);
    let h = tiny_dqn(Hyper::paper());
    let a = trained_twice(&tr, &h);
    let last = a.curve.last().unwrap();
    assert!(last.epsilon < h.epsilon && last.epsilon >= h.epsilon_min);
    // Rewards are ±1 per window plus +10 on recognition: bounded by the episode length.
    let windows = tr[0].observations.len() as f64;
    assert!(last.mean_reward.abs() <= windows + 10.0);
    let c = train(&tr, tiny(), &Hyper { seed: 99, ..h }, |_| {}).unwrap();
    assert_ne!(a.curve, c.curve, "another seed, another run");
}

#[test]
fn the_dqn_open_choices_run_and_a_seed_repeats_them() {
    common::portable_kernels();
    let (tr, _) = data(14);
    let h = Hyper {
        target_copy_every: 3,
        double_dqn: true,
        replay: myopilot::hgr::Replay::Balanced,
        interleave_gestures: true,
        recognition_timing: myopilot::hgr::RewardTiming::Spread,
        ..tiny_dqn(Hyper::paper())
    };
    let a = trained_twice(&tr, &h);
    // Each open choice changes the run (none is silently ignored).
    for other in [
        Hyper {
            double_dqn: false,
            ..h
        },
        Hyper {
            replay: myopilot::hgr::Replay::Uniform,
            ..h
        },
        Hyper {
            interleave_gestures: false,
            ..h
        },
        Hyper {
            target_copy_every: 0,
            ..h
        },
    ] {
        let c = train(&tr, tiny(), &other, |_| {}).unwrap();
        assert_ne!(a.curve, c.curve, "{other:?}");
    }
}

#[test]
fn bad_training_data_and_settings_are_errors() {
    common::portable_kernels();
    let (tr, _) = data(13);
    let h = Hyper {
        filters: 2,
        epochs: 1,
        ..Hyper::preset("supervised").unwrap()
    };
    let err = train(&[], tiny(), &h, |_| {}).err().unwrap().to_string();
    assert!(err.contains("no training samples"), "{err}");
    let no_pinch: Vec<Episode> = tr
        .iter()
        .filter(|e| e.gesture != Gesture::Pinch)
        .cloned()
        .collect();
    let err = train(&no_pinch, tiny(), &h, |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("pinch"), "{err}");
    let twelve = NetConfig {
        in_channels: 12,
        ..tiny()
    };
    let err = train(&tr, twelve, &h, |_| {}).err().unwrap().to_string();
    assert!(err.contains("channels"), "{err}");
    let mut nan = tr.clone();
    nan[0].observations[0].data[0] = f32::NAN;
    assert!(train(&nan, tiny(), &h, |_| {})
        .err()
        .unwrap()
        .to_string()
        .contains("non-finite"));
    let err = train(&tr, tiny(), &Hyper { gamma: 1.5, ..h }, |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("gamma"), "{err}");
}

fn profile_file(net: NetConfig, h: Hyper) -> ProfileFile {
    ProfileFile {
        format: PROFILE_FORMAT.into(),
        version: PROFILE_VERSION,
        user: "synthetic".into(),
        created: "2026-12-13T00:00:00Z".into(),
        gestures: Gesture::ALL.to_vec(),
        trained_on: "synthetic".into(),
        featurizer: FeaturizerSettings {
            window: 300,
            stride: 40,
            channels: ChannelSet::Emg,
        },
        network: net,
        training: h,
        heli: None,
        ur5: None,
        sync: None,
        imu: None,
        model_version: 1,
        general: None,
        rotation: None,
        check: None,
        onset: None,
    }
}

#[test]
fn profiles_round_trip_and_bad_profiles_are_clear_errors() {
    common::portable_kernels();
    let (tr, te) = data(14);
    let h = Hyper {
        filters: 2,
        epochs: 1,
        ..Hyper::preset("supervised").unwrap()
    };
    let trained = train(&tr, tiny(), &h, |_| {}).unwrap();
    let dir = tmpdir("profile");
    let file = profile_file(tiny(), h);
    Profile::save(
        &dir,
        &file,
        &trained.varmap,
        &serde_json::json!({"ok": true}),
    )
    .unwrap();
    let loaded = Profile::load(&dir).unwrap();
    assert_eq!(loaded.file, file);
    let obs: Vec<_> = te[0].observations.iter().collect();
    assert_eq!(
        q_values(&loaded.net, &obs).unwrap(),
        q_values(&trained.net, &obs).unwrap()
    );

    // A truncated weights file.
    let model = dir.join("model.safetensors");
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 2]).unwrap();
    let err = Profile::load(&dir).err().unwrap().to_string();
    assert!(err.contains("model.safetensors"), "{err}");
    std::fs::write(&model, &bytes).unwrap();

    // A [rotation] beyond the armband's 8 pods.
    let mut turned = profile_file(tiny(), h);
    turned.rotation = Some(myopilot::hgr::adapt::Rotation {
        shift: 9,
        reversed: false,
    });
    std::fs::write(dir.join("profile.toml"), toml::to_string(&turned).unwrap()).unwrap();
    let err = Profile::load(&dir).err().unwrap().to_string();
    assert!(
        err.contains("profile.toml") && err.contains("[rotation]"),
        "{err}"
    );

    // Weights that do not fit the declared network.
    let wider = NetConfig {
        filters: 3,
        ..tiny()
    };
    let toml_path = dir.join("profile.toml");
    std::fs::write(
        &toml_path,
        toml::to_string(&profile_file(wider, h)).unwrap(),
    )
    .unwrap();
    assert!(Profile::load(&dir)
        .err()
        .unwrap()
        .to_string()
        .contains("model.safetensors"));

    // A newer version, a different gesture set, a corrupt file, a missing model.
    let mut newer = profile_file(tiny(), h);
    newer.version = PROFILE_VERSION + 1;
    std::fs::write(&toml_path, toml::to_string(&newer).unwrap()).unwrap();
    assert!(Profile::load(&dir)
        .err()
        .unwrap()
        .to_string()
        .contains("newer myopilot"));
    let mut fewer = profile_file(tiny(), h);
    fewer.gestures.pop();
    std::fs::write(&toml_path, toml::to_string(&fewer).unwrap()).unwrap();
    assert!(Profile::load(&dir)
        .err()
        .unwrap()
        .to_string()
        .contains("gesture list"));
    // An [imu] table edited by hand into nonsense, and a good one that round-trips.
    let mut imu = profile_file(tiny(), h);
    imu.imu = Some(myopilot::control::ImuCalibration {
        neutral: myopilot::control::Attitude {
            roll_deg: 3.0,
            pitch_deg: -4.0,
            yaw_deg: 170.0,
        },
        pitch_range_deg: [-20.0, 30.0],
        roll_range_deg: [-40.0, 35.0],
        yaw_range_deg: [-10.0, 10.0],
    });
    std::fs::write(&toml_path, toml::to_string(&imu).unwrap()).unwrap();
    assert_eq!(Profile::load(&dir).unwrap().file.imu, imu.imu);
    let text = toml::to_string(&imu)
        .unwrap()
        .replace("pitch_range_deg = [-20.0,", "pitch_range_deg = [20.0,");
    assert!(text.contains("pitch_range_deg = [20.0,"), "{text}");
    std::fs::write(&toml_path, text).unwrap();
    let err = Profile::load(&dir).err().unwrap().to_string();
    assert!(
        err.contains("profile.toml") && err.contains("[imu] pitch_range_deg"),
        "{err}"
    );
    std::fs::write(&toml_path, "format = \"myopilot-profile\"\nversion = ").unwrap();
    assert!(Profile::load(&dir)
        .err()
        .unwrap()
        .to_string()
        .contains("profile.toml"));
    std::fs::write(&toml_path, toml::to_string(&file).unwrap()).unwrap();
    std::fs::remove_file(&model).unwrap();
    assert!(Profile::load(&dir)
        .err()
        .unwrap()
        .to_string()
        .contains("no trained model"));
}

#[test]
fn figures_are_drawn_as_svg() {
    common::portable_kernels();
    let dir = tmpdir("plots");
    let mut confusion = [[0usize; 6]; 6];
    confusion[0][0] = 5;
    confusion[3][1] = 2;
    let path = dir.join("confusion.svg");
    myopilot::plot::confusion_svg(&path, "test", &confusion).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("noGesture") && svg.contains("\n5\n"));
    let stats = |epoch, acc| myopilot::hgr::EpochStats {
        epoch,
        mean_reward: 0.0,
        window_accuracy: acc,
        epsilon: 0.0,
        loss: 0.0,
    };
    let path = dir.join("curves.svg");
    myopilot::plot::curves_svg(
        &path,
        "t",
        &[("u1".into(), vec![stats(1, 0.5), stats(2, 0.8)])],
    )
    .unwrap();
    assert!(std::fs::read_to_string(&path).unwrap().contains("u1"));
    // An unwritable place is an error naming it, not a panic.
    let bad = dir.join("no/such/dir/x.svg");
    let err = myopilot::plot::confusion_svg(&bad, "t", &confusion)
        .unwrap_err()
        .to_string();
    assert!(err.contains("x.svg"), "{err}");
}

/// The bundled demo profile loads with no training state and classifies the bundled real
/// testing samples of its participant (session 3, not seen in training).
#[test]
fn the_demo_profile_classifies_the_bundled_recording() {
    common::portable_kernels();
    let profile = Profile::load(std::path::Path::new("profiles/demo")).unwrap();
    assert_eq!(profile.file.user, "12345");
    let user = myopilot::session::read_epn(std::path::Path::new(common::EXCERPT)).unwrap();
    let mut f = Featurizer::new(profile.file.featurizer.featurizer()).unwrap();
    let testing = episodes(&user, Split::Testing, &mut f);
    let (s, _) = score(&profile.net, &testing, TimePoint::First).unwrap();
    assert!(
        s.classification >= 5.0 / 6.0,
        "classification {}",
        s.classification
    );
}

#[test]
fn weight_averaging_keeps_the_mean_of_the_last_epochs() {
    common::portable_kernels();
    use myopilot::hgr::{QNetwork, WeightAverage};
    // Every weight, in variable-name order.
    let values = |m: &candle_nn::VarMap| -> Vec<f32> {
        all_weights(m).into_iter().flat_map(|(_, v)| v).collect()
    };
    // Three weight sets, every value k in the k-th: their mean is 2 everywhere.
    let mut avg = WeightAverage::new(tiny()).unwrap();
    for k in 1..=3 {
        let (_, m) = QNetwork::fresh(tiny()).unwrap();
        for v in m.all_vars() {
            v.set(&(v.as_tensor().ones_like().unwrap() * f64::from(k)).unwrap())
                .unwrap();
        }
        avg.add(&m).unwrap();
    }
    assert_eq!(avg.count(), 3);
    let (_, out) = QNetwork::fresh(tiny()).unwrap();
    avg.write_to(&out).unwrap();
    let v = values(&out);
    assert!(!v.is_empty() && v.iter().all(|&x| (x - 2.0).abs() < 1e-6));

    // Wired into supervised training: the same run with the last two epochs averaged ends
    // with other weights (the curve, measured while training, is the same).
    let (tr, _) = data(14);
    let h = tiny_supervised(4);
    let last = train(&tr, tiny(), &h, |_| {}).unwrap();
    let averaged = train(
        &tr,
        tiny(),
        &Hyper {
            average_last: 2,
            ..h
        },
        |_| {},
    )
    .unwrap();
    assert_eq!(last.curve, averaged.curve);
    assert!(values(&last.varmap) != values(&averaged.varmap));
    assert_eq!(Hyper::preset("supervised").unwrap().average_last, 2);

    // At most half the epochs are averaged: asking for all four averages the last two.
    let capped = train(
        &tr,
        tiny(),
        &Hyper {
            average_last: 4,
            ..h
        },
        |_| {},
    )
    .unwrap();
    assert!(values(&capped.varmap) == values(&averaged.varmap));
    // DQN training refuses it, naming the setting.
    let dqn = Hyper {
        average_last: 2,
        ..Hyper::paper()
    };
    let err = train(&tr, tiny(), &dqn, |_| {}).err().unwrap().to_string();
    assert!(err.contains("supervised training only"), "{err}");
}

/// Sets every variable from a formula of its index (no random draws, no libm), in name order.
fn formula_weights(varmap: &candle_nn::VarMap) {
    let data = varmap.data().lock().expect("varmap");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let var = &data[name];
        let n = var.elem_count();
        let values: Vec<f32> = (0..n)
            .map(|i| ((i * 7919 + name.len() * 31) % 1000) as f32 / 4000.0 - 0.12)
            .collect();
        let t = candle_core::Tensor::from_vec(values, var.shape(), var.device()).expect("values");
        var.set(&t).expect("set");
    }
}

/// FNV-1a over the bits of `values`, folded into `h`.
fn fold_bits(mut h: u64, values: &[f32]) -> u64 {
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    }
    h
}

/// With the portable kernels forced, the network's Q-values and weight gradients have fixed
/// bits: its matrix products (the 1×1 convolutions, the time mean, the head) go through the
/// portable 1×1 kernel, not candle's gemm, whose kernel (FMA, AVX-512, NEON, scalar) and
/// splitting of the sums (from the cache sizes) follow the CPU. The bits below are the portable
/// path's, the same on any x86-64 CPU; gemm's differ, so this fails if a product goes back to
/// gemm in the forced mode (what the snapshots and the trained-model digits rely on).
#[test]
fn forced_portable_network_digits_do_not_depend_on_the_cpu() {
    use candle_core::{Device, Tensor};
    use myopilot::hgr::{Head, QNetwork};
    common::portable_kernels();
    let mut got = Vec::new();
    for head in [Head::Dense, Head::TimePooled] {
        let cfg = NetConfig {
            in_channels: 8,
            filters: 4,
            head,
            ..NetConfig::default()
        };
        let (net, varmap) = QNetwork::fresh(cfg).expect("network");
        formula_weights(&varmap);
        let n = 2 * 8 * 13 * 24;
        let x: Vec<f32> = (0..n).map(|i| ((i * 37) % 101) as f32 / 101.0).collect();
        let x = Tensor::from_vec(x, (2, 8, 13, 24), &Device::Cpu).expect("input");
        let q = net.forward(&x).expect("forward");
        let mut h = fold_bits(
            0xcbf2_9ce4_8422_2325,
            &q.flatten_all().and_then(|t| t.to_vec1()).expect("q"),
        );
        let grads = q
            .sqr()
            .and_then(|s| s.sum_all())
            .and_then(|s| s.backward())
            .expect("backward");
        let data = varmap.data().lock().expect("varmap");
        let mut names: Vec<&String> = data.keys().filter(|k| k.ends_with("weight")).collect();
        names.sort();
        for name in names {
            let g = grads.get(data[name].as_tensor()).expect("a gradient");
            h = fold_bits(h, &g.flatten_all().and_then(|t| t.to_vec1()).expect("g"));
        }
        got.push(h);
    }
    assert_eq!(
        got,
        [17_817_487_766_216_641_880, 17_226_455_882_849_709_382],
        "the portable path's bits changed"
    );
}
