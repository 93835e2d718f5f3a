//! What more than one command uses: input folders expanded, progress on a terminal or a
//! pipe, training settings and outcomes in words, and files handled on worker threads. One
//! copy each, so `train`, `eval` and the adaptation runs say things the same way.

use anyhow::{bail, Context, Result};
use myopilot::hgr::{self, Hyper, Method, TimePoint};
use std::path::PathBuf;

/// Files as given, folders expanded to the files in them that `wanted` accepts (sorted);
/// `what` names them in errors ("session files (*.jsonl)").
pub fn expand_inputs(
    inputs: &[PathBuf],
    wanted: fn(&str) -> bool,
    what: &str,
) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.file_name().is_some_and(|n| wanted(&n.to_string_lossy())))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no {what} in this folder", p.display());
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        bail!("no {what} given");
    }
    Ok(out)
}

/// Training settings in words (method, head, filters, epochs, optimiser, the method's own
/// settings, augmentation, seed), for the headers of `train` and `eval`.
pub fn settings_in_words(h: &Hyper) -> String {
    let mut parts: Vec<String> = vec![
        match h.method {
            Method::Dqn => "DQN (the paper's agent)",
            Method::Supervised => "supervised (cross-entropy on the window labels)",
        }
        .into(),
        match h.head {
            hgr::Head::Dense => "dense head (Fig. 3)",
            hgr::Head::TimePooled => "time-pooled head",
        }
        .into(),
        format!("F = {} filters per branch", h.filters),
        if h.epochs == 1 {
            "1 epoch".into()
        } else {
            format!("{} epochs", h.epochs)
        },
        format!("minibatch {}", h.batch),
        format!("learning rate {}", h.learning_rate),
        format!("L2 {}", h.l2),
    ];
    match h.method {
        Method::Dqn => {
            parts.push(format!(
                "γ {}, τ {}, buffer {}, ε {} × (1 − {}) a step down to {}",
                h.gamma, h.tau, h.buffer, h.epsilon, h.epsilon_decay, h.epsilon_min
            ));
            parts.push(if h.train_every == 1 {
                "one update per window".into()
            } else {
                format!("one update every {} windows", h.train_every)
            });
            if h.target_copy_every > 0 {
                parts.push(format!(
                    "the target network copied every {} updates",
                    h.target_copy_every
                ));
            }
            if h.double_dqn {
                parts.push("Double DQN targets".into());
            }
            if h.replay == hgr::Replay::Balanced {
                parts.push("replay balanced over the window labels".into());
            }
            if h.interleave_gestures {
                parts.push("episodes gesture by gesture in turn".into());
            }
            if h.recognition_timing == hgr::RewardTiming::Spread {
                parts.push("the recognition reward shared by the right steps".into());
            }
        }
        Method::Supervised => parts.push(if h.average_last > 1 {
            format!("the weights of the last {} epochs averaged", h.average_last)
        } else {
            "the last epoch's weights".into()
        }),
    }
    let mut augment = Vec::new();
    if h.augment_shift > 0 {
        augment.push(format!("rotation augmentation ±{} pod(s)", h.augment_shift));
    }
    if h.augment_gain > 0.0 {
        augment.push(format!("gain augmentation σ {}", h.augment_gain));
    }
    if augment.is_empty() {
        augment.push("no augmentation".into());
    }
    parts.extend(augment);
    if h.onset_label_points > 0 {
        parts.push(format!(
            "a window ending inside the gesture labelled it from {} points in",
            h.onset_label_points
        ));
    }
    if h.threads > 1 {
        parts.push(format!("each minibatch split over {} threads", h.threads));
    }
    parts.push(format!("seed {}", h.seed));
    parts.join(", ")
}

/// The name of a method in words.
pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::Dqn => "DQN",
        Method::Supervised => "supervised",
    }
}

/// Whether long runs draw live progress bars: only when stdout and stderr are both terminals.
/// On a pipe (CI, `| tee`) a bar is drawn nowhere, so `train` prints one line per epoch and
/// `eval --train-each` one line per user on stderr instead (stdout keeps the results).
pub fn progress_bars() -> bool {
    use std::io::IsTerminal;
    std::io::stdout().is_terminal() && std::io::stderr().is_terminal()
}

/// A progress bar over a user's training epochs, prefixed by the user.
pub fn epoch_bar(user: &str, epochs: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(epochs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>8} [{bar:24}] epoch {pos}/{len} {msg} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(user.to_string());
    bar
}

/// One epoch's figures in words, for the bar or the line per epoch: the method's own
/// (exploration and reward for the DQN, loss for supervised) and the window accuracy.
pub fn epoch_message(s: &hgr::EpochStats, method: Method) -> String {
    match method {
        Method::Dqn => format!(
            "ε {:.3} reward {:+.1} window acc {:.1}%",
            s.epsilon,
            s.mean_reward,
            100.0 * s.window_accuracy
        ),
        Method::Supervised => format!(
            "loss {:.3} window acc {:.1}%",
            s.loss,
            100.0 * s.window_accuracy
        ),
    }
}

/// A user's training and scoring as JSON: `eval --json`'s rows and `train`'s report.json.
pub fn outcome_report(o: &hgr::UserOutcome, h: &Hyper, time_point: TimePoint) -> serde_json::Value {
    serde_json::json!({
        "user": o.user,
        "method": h.method,
        "time_point": time_point,
        "train_seconds": o.train_s,
        "testing": o.score,
        "processing_seconds_per_window": o.per_window_s,
        "curve": o.trained.curve,
        "event_delays": o.delays,
        "parameters": hgr::parameter_count(&o.trained.varmap),
    })
}

/// Runs `work` on every file with `jobs` threads (each file on one thread, taken in order as
/// threads free up) and returns the results in file order; the first error, in file order,
/// is the answer. Used by `eval --train-each` and its adaptation experiments.
pub fn for_each_file<T: Send>(
    files: &[PathBuf],
    jobs: usize,
    work: impl Fn(&PathBuf) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<(usize, Result<T>)>> = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(path) = files.get(i) else { break };
                let r = work(path);
                if let Ok(mut v) = results.lock() {
                    v.push((i, r));
                }
            });
        }
    });
    let mut results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker thread panicked"))?;
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}
