use super::batch::random_shifts;
use super::*;

#[test]
fn copying_a_map_onto_itself_returns_at_once() {
    // Clones of a VarMap share its variables: copying one onto its clone locked the same
    // mutex twice and waited for ever (the console froze keeping a learned model).
    let (_, v) = QNetwork::fresh(NetConfig {
        filters: 2,
        ..NetConfig::default()
    })
    .expect("a network");
    copy_vars(&v, &v.clone(), 1.0).expect("nothing to copy");
    copy_vars(&v, &v, 0.5).expect("nothing to mix");
}
use crate::signal::Observation;

/// A 12-channel observation whose every value is its channel's index.
fn channel_index_observation() -> Observation {
    let plane = 13 * 24;
    Observation {
        data: (0..12).flat_map(|c| vec![c as f32; plane]).collect(),
        bins: 13,
        frames: 24,
        channels: 12,
        start_frame: 0,
    }
}

fn episode_of(gesture: Gesture, labels: Vec<Gesture>) -> Episode {
    let n = labels.len();
    Episode {
        id: format!("{gesture:?}"),
        gesture,
        ground_truth: None,
        points: 40 * n,
        observations: vec![channel_index_observation(); n],
        labels,
        window: 300,
        stride: 40,
    }
}

fn transition(label: Gesture) -> Transition {
    Transition {
        episode: 0,
        window: 0,
        action: 0,
        reward: 0.0,
        done: false,
        label,
    }
}

#[test]
fn the_dqn_preset_keeps_table_2_but_the_learning_rate_and_the_discount() {
    let paper = Hyper::paper();
    let dqn = Hyper::preset("dqn").unwrap();
    // Table 2, as stated, but for the two settings the measurements single out.
    assert_eq!((dqn.learning_rate, dqn.gamma), (1e-3, 0.0));
    assert_eq!(
        (dqn.beta1, dqn.l2, dqn.batch),
        (paper.beta1, paper.l2, paper.batch)
    );
    assert_eq!(
        (dqn.tau, dqn.epsilon_decay),
        (paper.tau, paper.epsilon_decay)
    );
    assert_eq!((dqn.buffer, dqn.epsilon), (paper.buffer, paper.epsilon));
    assert_eq!((dqn.head, dqn.filters), (paper.head, paper.filters));
    assert_eq!(
        (paper.learning_rate, paper.gamma, paper.train_every),
        (0.07e-3, 0.99, 1)
    );
    assert_eq!(
        (dqn.recognition_reward, dqn.method, dqn.augment_shift),
        (paper.recognition_reward, Method::Dqn, 0)
    );
    // The paper preset keeps the paper's reading of what it leaves open.
    assert_eq!(paper.replay, Replay::Uniform);
    assert_eq!(paper.recognition_timing, RewardTiming::End);
    assert!(!paper.double_dqn && !paper.interleave_gestures);
    assert_eq!(paper.target_copy_every, 0);
    assert!(dqn.validate().is_ok());
}

#[test]
fn interleaved_passes_take_the_gestures_in_turn() {
    let mut episodes = Vec::new();
    for g in Gesture::ALL {
        for _ in 0..3 {
            episodes.push(episode_of(g, vec![g; 2]));
        }
    }
    let mut rng = Rng::new(3);
    let order = pass_order(&episodes, true, &mut rng);
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..episodes.len()).collect::<Vec<_>>(), "each once");
    for round in order.chunks(GESTURE_COUNT) {
        let mut seen: Vec<usize> = round.iter().map(|&i| episodes[i].gesture.index()).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..GESTURE_COUNT).collect::<Vec<_>>(), "{order:?}");
    }
    // Without interleaving, one shuffle: some round repeats a gesture.
    let plain = pass_order(&episodes, false, &mut rng);
    assert!(plain.chunks(GESTURE_COUNT).any(|round| {
        let mut g: Vec<usize> = round.iter().map(|&i| episodes[i].gesture.index()).collect();
        g.sort_unstable();
        g.dedup();
        g.len() < GESTURE_COUNT
    }));
}

#[test]
fn balanced_replay_draws_the_buffers_labels_equally() {
    let mut buffer = vec![transition(Gesture::NoGesture); 50];
    buffer.extend(vec![transition(Gesture::Fist); 10]);
    let mut rng = Rng::new(4);
    let share = |replay| {
        let slots = draw_slots(&buffer, 6000, replay, &mut Rng::new(5));
        slots
            .iter()
            .filter(|&&s| buffer[s].label == Gesture::Fist)
            .count() as f64
            / 6000.0
    };
    let (balanced, uniform) = (share(Replay::Balanced), share(Replay::Uniform));
    assert!((balanced - 0.5).abs() < 0.03, "{balanced}");
    assert!((uniform - 10.0 / 60.0).abs() < 0.03, "{uniform}");
    assert!(draw_slots(&buffer, 3, Replay::Balanced, &mut rng)
        .iter()
        .all(|&s| s < buffer.len()));
}

#[test]
fn a_spread_recognition_reward_pays_the_right_gesture_steps_still_held() {
    use Gesture::{Fist, NoGesture as R};
    let labels = vec![R, Fist, Fist, Fist, R];
    let e = episode_of(Fist, labels.clone());
    let actions = vec![R, Fist, Fist, Gesture::Open, R];
    let mut buffer: Vec<Transition> = (0..5)
        .map(|t| Transition {
            window: t,
            label: labels[t],
            ..transition(labels[t])
        })
        .collect();
    // Window 2's slot was overwritten by another episode: it is not paid.
    buffer[2].episode = 7;
    let slots = [0, 1, 2, 3, 4];
    let h = Hyper::paper();
    let paid = pay_spread(&mut buffer, &slots, 0, &e, &labels, &actions, &h);
    assert_eq!(paid, h.recognition_reward);
    let rewards: Vec<f32> = buffer.iter().map(|t| t.reward).collect();
    // Only window 1 (right on the gesture, still held) earns; rest windows and the wrong
    // action do not.
    assert_eq!(rewards, vec![0.0, 10.0, 0.0, 0.0, 0.0]);
    // A rest sample pays each of its right steps.
    let rest = episode_of(R, vec![R; 4]);
    let mut b: Vec<Transition> = (0..4)
        .map(|t| Transition {
            window: t,
            ..transition(R)
        })
        .collect();
    pay_spread(
        &mut b,
        &[0, 1, 2, 3],
        0,
        &rest,
        &[R; 4],
        &[R, R, Fist, R],
        &h,
    );
    let r: Vec<f32> = b.iter().map(|t| t.reward).collect();
    let third = 10.0f32 / 3.0;
    assert_eq!(r, vec![third, third, 0.0, third]);
}

#[test]
fn rotation_shifts_emg_pods_and_leaves_imu() {
    let plane = 13 * 24;
    let o = channel_index_observation();
    let shifts = Augmentation {
        shifts: vec![1, -1],
        power_gains: Vec::new(),
    };
    let t = batch_tensor_augmented(&[&o, &o], &shifts).unwrap();
    let v = t.to_vec3::<f32>().ok();
    assert!(v.is_none(), "4-D tensor");
    let flat = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
    let at = |n: usize, c: usize| flat[(n * 12 + c) * plane];
    let f = |p: f32| (1.0 + 100.0 * p).ln();
    assert_eq!(at(0, 0), f(1.0)); // channel 0 takes pod 1
    assert_eq!(at(0, 7), f(0.0)); // channel 7 takes pod 0 (wraps)
    assert_eq!(at(1, 0), f(7.0)); // shift −1: channel 0 takes pod 7
    assert_eq!(at(0, 9), f(9.0)); // quaternion channels unshifted
    let mut rng = Rng::new(1);
    let s = random_shifts(1000, 1, &mut rng);
    assert!(s.iter().all(|v| (-1..=1).contains(v)) && s.contains(&-1) && s.contains(&1));
    assert!(random_shifts(10, 0, &mut rng).is_empty());
}

#[test]
fn gain_augmentation_scales_emg_powers_after_the_shift() {
    let plane = 13 * 24;
    let o = channel_index_observation();
    let mut gains = [1.0f32; 8];
    gains[0] = 4.0;
    let aug = Augmentation {
        shifts: vec![1],
        power_gains: vec![gains],
    };
    let flat = batch_tensor_augmented(&[&o], &aug)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    let f = |p: f32| (1.0 + 100.0 * p).ln();
    assert_eq!(flat[0], f(4.0 * 1.0)); // channel 0 takes pod 1, then gain 4
    assert_eq!(flat[plane], f(2.0)); // channel 1: pod 2, gain 1
    assert_eq!(flat[9 * plane], f(9.0)); // quaternion channels untouched
                                         // Log-normal gains of the asked σ (the power's log is twice the amplitude's).
    let mut rng = Rng::new(2);
    let a = Augmentation::random(2000, 0, 0.25, &mut rng);
    assert!(a.shifts.is_empty());
    let logs: Vec<f64> = a
        .power_gains
        .iter()
        .flatten()
        .map(|&g| f64::from(g).ln() / 2.0)
        .collect();
    let mean = logs.iter().sum::<f64>() / logs.len() as f64;
    let sd = (logs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
    assert!(mean.abs() < 0.01 && (sd - 0.25).abs() < 0.01, "{mean} {sd}");
    assert!(Augmentation::random(5, 0, 0.0, &mut rng)
        .power_gains
        .is_empty());
    assert!(Hyper {
        augment_gain: -0.1,
        ..Hyper::paper()
    }
    .validate()
    .is_err());
}

#[test]
fn a_minibatch_split_over_threads_gives_the_whole_minibatchs_gradient() {
    // Seven windows (parts of 2, 2, 3 on three threads), the L2 penalty on: every variable's
    // gradient, the mean loss and the answers as the minibatch computed on one thread.
    let cfg = NetConfig {
        in_channels: 8,
        filters: 3,
        head: super::super::net::Head::TimePooled,
        ..NetConfig::default()
    };
    let (net, varmap) = QNetwork::fresh(cfg).unwrap();
    seed_weights(&varmap, 5).unwrap();
    let mut rng = Rng::new(9);
    let n = 7;
    let data: Vec<f32> = (0..n * 8 * 13 * 24)
        .map(|_| rng.uniform() as f32 * 3.0)
        .collect();
    let x = Tensor::from_vec(data, (n, 8, 13, 24), &Device::Cpu).unwrap();
    let labels: Vec<u32> = (0..n as u32).map(|i| i % 6).collect();
    let one = minibatch_gradients(&net, &varmap, &x, &labels, 3e-4, 1).unwrap();
    for threads in [2, 3, 7, 20] {
        let split = minibatch_gradients(&net, &varmap, &x, &labels, 3e-4, threads).unwrap();
        assert_eq!(split.predicted, one.predicted, "{threads} threads");
        assert!(
            (split.loss - one.loss).abs() < 1e-6 * one.loss,
            "{threads}: {} against {}",
            split.loss,
            one.loss
        );
        for (name, var) in vars_by_name(&varmap).unwrap() {
            let (a, b) = (
                split.grads.get(var.as_tensor()).unwrap(),
                one.grads.get(var.as_tensor()).unwrap(),
            );
            let what = format!("{threads} threads, {name}");
            super::super::ops::assert_close_to_scale(a, b, 1e-5, 1e-3, &what);
        }
    }
}

#[test]
fn training_on_two_threads_learns_what_one_thread_learns() {
    // Each gesture lights its own channel: both thread counts learn them about as well (the
    // runs part after the first step's rounding, so not to the same windows).
    let plane = 13 * 24;
    let lit = |channel: usize| Observation {
        data: (0..12)
            .flat_map(|c| vec![if c == channel { 2.0f32 } else { 0.01 }; plane])
            .collect(),
        bins: 13,
        frames: 24,
        channels: 12,
        start_frame: 0,
    };
    let mut episodes = Vec::new();
    for (i, g) in Gesture::ALL.iter().enumerate() {
        let mut e = episode_of(*g, vec![*g; 4]);
        e.observations = vec![lit(i); 4];
        episodes.push(e);
    }
    let mut accuracy = Vec::new();
    for threads in [1, 2] {
        let h = Hyper {
            epochs: 30,
            filters: 2,
            batch: 8,
            threads,
            ..Hyper::preset("supervised").unwrap()
        };
        let trained = train(&episodes, h.net_config(12), &h, |_| {}).unwrap();
        accuracy.push(trained.curve.last().unwrap().window_accuracy);
    }
    assert!(
        accuracy.iter().all(|&a| a >= 0.75) && (accuracy[0] - accuracy[1]).abs() <= 0.2,
        "{accuracy:?}"
    );
}
