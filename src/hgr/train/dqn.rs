//! The DQN loop: the replay buffer, the episodes' pass order, rewards and one update.

use super::*;

/// One stored transition; observations are referenced by (episode, window).
#[derive(Clone, Copy)]
pub(super) struct Transition {
    pub(super) episode: usize,
    pub(super) window: usize,
    pub(super) action: usize,
    pub(super) reward: f32,
    /// Whether `window` is the episode's last (no next observation).
    pub(super) done: bool,
    /// The window's training label (what balanced replay draws by).
    pub(super) label: Gesture,
}

/// One pass's episode order: one shuffle of all, or with `interleave` the gestures in turn
/// (each round a shuffled order of the gestures that still have episodes, each gesture's
/// episodes shuffled).
pub(super) fn pass_order(episodes: &[Episode], interleave: bool, rng: &mut Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..episodes.len()).collect();
    order.shuffle(rng);
    if !interleave {
        return order;
    }
    let mut by_gesture: Vec<Vec<usize>> = vec![Vec::new(); GESTURE_COUNT];
    for i in order {
        by_gesture[episodes[i].gesture.index()].push(i);
    }
    let mut out = Vec::with_capacity(episodes.len());
    let mut round: Vec<usize> = (0..GESTURE_COUNT).collect();
    let mut next = [0usize; GESTURE_COUNT];
    while out.len() < episodes.len() {
        round.shuffle(rng);
        for &g in &round {
            if let Some(&i) = by_gesture[g].get(next[g]) {
                out.push(i);
                next[g] += 1;
            }
        }
    }
    out
}

/// Draws a minibatch's buffer slots: uniformly with replacement, or balanced over the window
/// labels the buffer holds.
pub(super) fn draw_slots(
    buffer: &[Transition],
    n: usize,
    replay: Replay,
    rng: &mut Rng,
) -> Vec<usize> {
    match replay {
        Replay::Uniform => (0..n).map(|_| rng.random_range(0..buffer.len())).collect(),
        Replay::Balanced => {
            let mut by_label: Vec<Vec<usize>> = vec![Vec::new(); GESTURE_COUNT];
            for (slot, t) in buffer.iter().enumerate() {
                by_label[t.label.index()].push(slot);
            }
            by_label.retain(|v| !v.is_empty());
            (0..n)
                .map(|_| {
                    let group = &by_label[rng.random_range(0..by_label.len())];
                    group[rng.random_range(0..group.len())]
                })
                .collect()
        }
    }
}

/// Whether an episode's actions, post-processed, recognise the sample at `overlap`.
pub(super) fn episode_recognised(e: &Episode, actions: &[Gesture], overlap: f64) -> bool {
    let (class, labels) = post_process(actions);
    if class != e.gesture || !is_valid(&labels) {
        return false;
    }
    if e.gesture == Gesture::NoGesture {
        return true;
    }
    let Some(gt) = &e.ground_truth else {
        return false;
    };
    let tp: Vec<usize> = (0..labels.len())
        .map(|k| TimePoint::First.of(k * e.stride, e.window))
        .collect();
    let eq = equivalent_vector(&labels, &tp, e.points);
    overlap_factor(gt, &eq, class) > overlap
}

pub(super) fn train_dqn(
    net: &QNetwork,
    varmap: &VarMap,
    net_config: NetConfig,
    episodes: &[Episode],
    h: &Hyper,
    progress: &mut impl FnMut(&EpochStats),
) -> Result<Vec<EpochStats>, TrainError> {
    let (target, target_vars) = QNetwork::fresh(net_config)?;
    copy_vars(varmap, &target_vars, 1.0)?;
    let mut opt = optimizer(varmap, h)?;
    let mut rng = Rng::new(h.seed ^ 0xD9A);
    let mut buffer: Vec<Transition> = Vec::with_capacity(h.buffer);
    let mut next_slot = 0usize;
    let mut epsilon = h.epsilon;
    let tau_k = 1.0 - (1.0 - h.tau).powi(h.train_every as i32);
    let mut steps = 0usize;
    let mut total_updates = 0usize;
    let mut curve = Vec::new();
    for epoch in 1..=h.epochs {
        let order = pass_order(episodes, h.interleave_gestures, &mut rng);
        let (mut reward_sum, mut right, mut total, mut loss_sum, mut updates) =
            (0.0, 0usize, 0usize, 0.0, 0usize);
        for &ei in &order {
            let e = &episodes[ei];
            let labels = e.training_labels(h.onset_label_points);
            let all: Vec<&crate::signal::Observation> = e.observations.iter().collect();
            let greedy = net.greedy(&batch_tensor(&all)?)?;
            let mut actions = Vec::with_capacity(all.len());
            let mut slots = Vec::with_capacity(all.len());
            for (t, &g) in greedy.iter().enumerate() {
                let a = if rng.uniform() < epsilon {
                    rng.random_range(0..GESTURE_COUNT)
                } else {
                    g as usize
                };
                let gesture = Gesture::from_index(a).unwrap_or(Gesture::NoGesture);
                actions.push(gesture);
                let mut reward = if gesture == labels[t] { 1.0 } else { -1.0 };
                let done = t + 1 == all.len();
                if done
                    && h.recognition_timing == RewardTiming::End
                    && episode_recognised(e, &actions, h.recognition_overlap)
                {
                    reward += h.recognition_reward;
                }
                reward_sum += reward;
                right += usize::from(gesture == labels[t]);
                total += 1;
                let tr = Transition {
                    episode: ei,
                    window: t,
                    action: a,
                    reward: reward as f32,
                    done,
                    label: labels[t],
                };
                if buffer.len() < h.buffer {
                    buffer.push(tr);
                } else {
                    buffer[next_slot] = tr;
                }
                slots.push(next_slot);
                next_slot = (next_slot + 1) % h.buffer;
                steps += 1;
                epsilon = (epsilon * (1.0 - h.epsilon_decay)).max(h.epsilon_min);
                if steps.is_multiple_of(h.train_every) {
                    loss_sum += dqn_update(
                        net, &target, varmap, &mut opt, episodes, &buffer, h, &mut rng,
                    )?;
                    updates += 1;
                    total_updates += 1;
                    // With γ = 0 no target is ever read, so it is not kept up to date.
                    match h.target_copy_every {
                        _ if h.gamma == 0.0 => {}
                        0 => copy_vars(varmap, &target_vars, tau_k)?,
                        n if total_updates.is_multiple_of(n) => {
                            copy_vars(varmap, &target_vars, 1.0)?
                        }
                        _ => {}
                    }
                }
            }
            if h.recognition_timing == RewardTiming::Spread
                && episode_recognised(e, &actions, h.recognition_overlap)
            {
                reward_sum += pay_spread(&mut buffer, &slots, ei, e, &labels, &actions, h);
            }
        }
        let stats = EpochStats {
            epoch,
            mean_reward: reward_sum / episodes.len() as f64,
            window_accuracy: right as f64 / total.max(1) as f64,
            epsilon,
            loss: loss_sum / updates.max(1) as f64,
        };
        progress(&stats);
        curve.push(stats);
    }
    Ok(curve)
}

/// Pays a recognised episode's reward shared equally by its steps whose action was right on
/// the gesture's windows (on every window of a rest sample) that the buffer still holds;
/// returns what was paid.
pub(super) fn pay_spread(
    buffer: &mut [Transition],
    slots: &[usize],
    ei: usize,
    e: &Episode,
    labels: &[Gesture],
    actions: &[Gesture],
    h: &Hyper,
) -> f64 {
    let earned: Vec<usize> = (0..actions.len())
        .filter(|&t| {
            actions[t] == labels[t]
                && (labels[t] != Gesture::NoGesture || e.gesture == Gesture::NoGesture)
        })
        .filter(|&t| {
            buffer
                .get(slots[t])
                .is_some_and(|tr| tr.episode == ei && tr.window == t)
        })
        .collect();
    if earned.is_empty() {
        return 0.0;
    }
    let share = h.recognition_reward / earned.len() as f64;
    for &t in &earned {
        buffer[slots[t]].reward += share as f32;
    }
    h.recognition_reward
}

#[allow(clippy::too_many_arguments)]
pub(super) fn dqn_update(
    net: &QNetwork,
    target: &QNetwork,
    varmap: &VarMap,
    opt: &mut AdamW,
    episodes: &[Episode],
    buffer: &[Transition],
    h: &Hyper,
    rng: &mut Rng,
) -> Result<f64, TrainError> {
    let batch: Vec<Transition> = draw_slots(buffer, h.batch, h.replay, rng)
        .into_iter()
        .map(|slot| buffer[slot])
        .collect();
    let obs: Vec<&crate::signal::Observation> = batch
        .iter()
        .map(|t| &episodes[t.episode].observations[t.window])
        .collect();
    // The next observation of a terminal step is never used (its target is r alone); the
    // step's own observation stands in so the batch keeps its shape.
    let next: Vec<&crate::signal::Observation> = batch
        .iter()
        .map(|t| {
            let o = &episodes[t.episode].observations;
            if t.done {
                &o[t.window]
            } else {
                &o[t.window + 1]
            }
        })
        .collect();
    // The same transform for a step's observation and its successor (one armband placement).
    let aug = Augmentation::random(batch.len(), h.augment_shift, h.augment_gain, rng);
    // With γ = 0 the target is the reward alone: the next observations are not evaluated.
    let q_next = if h.gamma == 0.0 {
        vec![0.0f32; batch.len()]
    } else {
        let next_x = batch_tensor_augmented(&next, &aug)?;
        let q_target = target.forward(&next_x)?;
        if h.double_dqn {
            let picked = net.forward(&next_x)?.argmax_keepdim(D::Minus1)?;
            q_target.gather(&picked, 1)?.squeeze(1)?
        } else {
            q_target.max(D::Minus1)?
        }
        .to_vec1::<f32>()?
    };
    let y: Vec<f32> = batch
        .iter()
        .zip(&q_next)
        .map(|(t, &qn)| t.reward + if t.done { 0.0 } else { h.gamma as f32 * qn })
        .collect();
    let actions: Vec<u32> = batch.iter().map(|t| t.action as u32).collect();
    let x = batch_tensor_augmented(&obs, &aug)?;
    // The squared TD error of the actions taken, on the online network's Q-values.
    let step =
        super::parallel::gradients_in_parts(net, varmap, &x, h.l2, h.threads, |q, from, to| {
            let idx = Tensor::from_vec(actions[from..to].to_vec(), (to - from, 1), &Device::Cpu)?;
            let q_taken = q.gather(&idx, 1)?.squeeze(1)?;
            let y = Tensor::from_vec(y[from..to].to_vec(), to - from, &Device::Cpu)?;
            (q_taken - y)?.sqr()?.mean_all()
        })?;
    opt.step(&step.grads)?;
    Ok(step.loss)
}

/// Runs `updates` DQN updates of `h` on a replay buffer holding every window of `episodes`
/// (each with its label as the action and reward +1), as [`train`] runs one after a step: the
/// minibatch draw, the target's forward when γ > 0, the online forward, backward and Adam step.
/// Returns the last update's loss. What the training benchmark (`benches/training.rs`) times, so
/// the figure is the trainer's own update, not a copy of it.
pub fn dqn_updates(
    net: &QNetwork,
    varmap: &VarMap,
    episodes: &[Episode],
    h: &Hyper,
    updates: usize,
) -> Result<f64, TrainError> {
    let (target, target_vars) = QNetwork::fresh(net.config())?;
    copy_vars(varmap, &target_vars, 1.0)?;
    let buffer: Vec<Transition> = episodes
        .iter()
        .enumerate()
        .flat_map(|(ei, e)| {
            let n = e.observations.len();
            e.labels
                .iter()
                .enumerate()
                .map(move |(t, &label)| Transition {
                    episode: ei,
                    window: t,
                    action: label.index(),
                    reward: 1.0,
                    done: t + 1 == n,
                    label,
                })
        })
        .collect();
    if buffer.is_empty() {
        return Err(TrainError::Data("no windows to replay".into()));
    }
    let mut opt = optimizer(varmap, h)?;
    let mut rng = Rng::new(h.seed);
    let mut loss = 0.0;
    for _ in 0..updates {
        loss = dqn_update(
            net, &target, varmap, &mut opt, episodes, &buffer, h, &mut rng,
        )?;
    }
    Ok(loss)
}
