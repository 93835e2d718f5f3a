//! One minibatch's gradients (a supervised step's, a DQN update's), on one thread or split
//! over several.
//!
//! Why: a model trained alone leaves the machine's other cores idle. Splitting each operation
//! over a thread pool was measured slower (the kernels are a few milliseconds each and the
//! passes between them run on one thread: docs/experiments.md, 2026-12-25); splitting the
//! minibatch is one hand-off a step: each thread runs the forward and backward passes of its
//! part of the windows on the shared weights, and the parts' gradients are summed in a fixed
//! order. The sum is the whole minibatch's gradient up to float rounding, so the model is the
//! same but not the same bits as one thread's: [`Hyper::threads`] is a training setting, kept
//! with the others.

use super::*;
use candle_core::backprop::GradStore;

/// What one minibatch gave: the gradients of its loss, the mean loss (without the L2 penalty)
/// and the network's highest output for each window.
pub(crate) struct MinibatchGradients {
    /// The gradient of each variable.
    pub grads: GradStore,
    /// The minibatch's mean loss.
    pub loss: f64,
    /// The index of the highest output (the label, the greedy action), per window, in the
    /// minibatch's order.
    pub predicted: Vec<u32>,
}

impl MinibatchGradients {
    /// How many windows' highest output is their label.
    pub fn matching(&self, labels: &[u32]) -> usize {
        self.predicted
            .iter()
            .zip(labels)
            .filter(|(a, b)| a == b)
            .count()
    }
}

/// The gradients of the mean cross-entropy of `net` on `x` (`[N, C, bins, frames]`) against
/// `labels` (N), plus `l2 / 2 · Σ w²`, computed in `threads` contiguous parts of the windows
/// at once (1: all on this thread, the plain graph).
pub(crate) fn minibatch_gradients(
    net: &QNetwork,
    varmap: &VarMap,
    x: &Tensor,
    labels: &[u32],
    l2: f64,
    threads: usize,
) -> candle_core::Result<MinibatchGradients> {
    gradients_in_parts(net, varmap, x, l2, threads, |logits, from, to| {
        let y = Tensor::from_vec(labels[from..to].to_vec(), to - from, &Device::Cpu)?;
        candle_nn::loss::cross_entropy(logits, &y)
    })
}

/// The gradients of `mean_loss` of `net`'s outputs on `x`, plus `l2 / 2 · Σ w²`, in `threads`
/// contiguous parts of the minibatch at once. `mean_loss(outputs, from, to)` is the mean loss
/// of windows `[from, to)` from their outputs; each part's is weighted by its share of the
/// windows, so the parts' losses sum to the minibatch's mean. With one part it is the plain
/// graph: `mean_loss` of every output, the penalty added, one backward pass.
pub(super) fn gradients_in_parts(
    net: &QNetwork,
    varmap: &VarMap,
    x: &Tensor,
    l2: f64,
    threads: usize,
    mean_loss: impl Fn(&Tensor, usize, usize) -> candle_core::Result<Tensor> + Sync,
) -> candle_core::Result<MinibatchGradients> {
    let n = x.dim(0)?;
    let parts = threads.clamp(1, n.max(1));
    let part = |index: usize, from: usize, to: usize| -> candle_core::Result<_> {
        let outputs = if parts == 1 {
            net.forward(x)?
        } else {
            net.forward(&x.narrow(0, from, to - from)?)?
        };
        let predicted = outputs.argmax(D::Minus1)?.to_vec1::<u32>()?;
        let mean = mean_loss(&outputs, from, to)?;
        let value = f64::from(mean.to_scalar::<f32>()?);
        let (mut loss, share) = if parts == 1 {
            (mean, 1.0)
        } else {
            let share = (to - from) as f64 / n as f64;
            ((mean * share)?, share)
        };
        if index == 0 {
            if let Some(p) = l2_penalty(varmap, l2)? {
                loss = (loss + p)?;
            }
        }
        Ok((loss.backward()?, value * share, predicted))
    };
    // Part i holds windows [i·n/parts, (i+1)·n/parts): sizes differ by one at most.
    let bound = |i: usize| (i * n / parts, (i + 1) * n / parts);
    let results: Vec<candle_core::Result<_>> = std::thread::scope(|scope| {
        let others: Vec<_> = (1..parts)
            .map(|i| {
                let (from, to) = bound(i);
                scope.spawn(move || part(i, from, to))
            })
            .collect();
        let (from, to) = bound(0);
        let first = part(0, from, to);
        std::iter::once(first)
            .chain(others.into_iter().map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(candle_core::Error::Msg("a training thread panicked".into()))
                })
            }))
            .collect()
    });
    let mut grads: Option<GradStore> = None;
    let (mut loss, mut predicted) = (0.0, Vec::with_capacity(n));
    for result in results {
        let (part_grads, part_loss, part_predicted) = result?;
        loss += part_loss;
        predicted.extend(part_predicted);
        grads = Some(match grads {
            None => part_grads,
            Some(mut sum) => {
                for var in varmap.all_vars() {
                    let t = var.as_tensor();
                    if let Some(g) = part_grads.get(t) {
                        let total = match sum.get(t) {
                            Some(s) => (s + g)?,
                            None => g.clone(),
                        };
                        sum.insert(t, total);
                    }
                }
                sum
            }
        });
    }
    Ok(MinibatchGradients {
        grads: grads.ok_or_else(|| candle_core::Error::Msg("an empty minibatch".into()))?,
        loss,
        predicted,
    })
}
