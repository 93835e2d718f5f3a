//! A trained agent applied to samples: greedy window labels, post-processing, EPN responses and
//! scores.

use super::episode::Episode;
use super::eval::{evaluate, post_process, Response, SampleResult, TimePoint, UserScore};
use super::net::QNetwork;
use super::train::batch_tensor;
use crate::gesture::Gesture;
use crate::signal::Observation;

/// The agent's answer for one sample.
#[derive(Debug, Clone)]
pub struct Answer {
    /// Sample key.
    pub id: String,
    /// Greedy labels before post-processing.
    pub raw_labels: Vec<Gesture>,
    /// The EPN response (post-processed labels, time points, processing times).
    pub response: Response,
    /// Its score.
    pub result: SampleResult,
    /// The streaming recognizer's events on the sample's windows, exactly as the console
    /// fires them replaying this sample alone (`eval --events`).
    pub events: Vec<SampleEvent>,
}

/// A gesture event the console would fire on a sample: which, and the 1-based sample point
/// at which it fired (the last point of the window it fired at; decided from points up to it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SampleEvent {
    /// The gesture, in EPN's words.
    pub gesture: Gesture,
    /// 1-based sample point.
    pub point: usize,
}

/// The events the live recognizer ([`super::Recognizer`] with the console's settings) fires on
/// greedy `labels` of windows starting at `starts` (0-based points), `window` points long,
/// in a sample of `points` points: windows running past its end (EPN's zero padding) are
/// not seen live and fire nothing.
pub fn sample_events(
    labels: &[Gesture],
    starts: impl IntoIterator<Item = usize>,
    window: usize,
    points: usize,
) -> Vec<SampleEvent> {
    let mut rec = super::Recognizer::new(super::RecognizerConfig::default());
    labels
        .iter()
        .zip(starts)
        .map(|(l, start)| (*l, start + window))
        .take_while(|(_, end)| *end <= points)
        .filter_map(|(l, end)| {
            rec.push(l).map(|ev| SampleEvent {
                gesture: ev.gesture,
                point: end,
            })
        })
        .collect()
}

/// Greedy labels and Q-values of a batch of observations.
pub fn q_values(net: &QNetwork, obs: &[&Observation]) -> candle_core::Result<Vec<Vec<f32>>> {
    net.forward(&batch_tensor(obs)?)?.to_vec2::<f32>()
}

/// The natural log of the softmax share of `q[index]` (≤ 0), computed from `q`'s maximum so no
/// term overflows; −∞ when `q` has no finite maximum, holds a NaN, or `index` is out of range.
/// Why: the network's outputs read as a preference over the gestures, for the console's
/// confidence and the rotation check.
pub fn log_softmax(q: &[f32], index: usize) -> f32 {
    let max = q.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !max.is_finite() {
        return f32::NEG_INFINITY;
    }
    let sum: f32 = q.iter().map(|v| (v - max).exp()).sum();
    match q.get(index) {
        Some(&v) if sum > 0.0 => v - max - sum.ln(),
        _ => f32::NEG_INFINITY,
    }
}

/// Index of the largest value of `q` (the first of equals; 0 for an empty or all-NaN `q`):
/// the greedy action over a row of Q-values.
pub fn best_index(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in q.iter().enumerate() {
        if *v > q[best] {
            best = i;
        }
    }
    best
}

fn argmax(q: &[f32]) -> Gesture {
    Gesture::from_index(best_index(q)).unwrap_or(Gesture::NoGesture)
}

/// Runs the agent over one episode: one batched forward pass, post-processing, the response
/// with 1-based time points, and the score. Processing time per window is the measured wall time
/// of the forward pass divided by the windows (featurization, ~45 µs a window, excluded).
pub fn answer(net: &QNetwork, e: &Episode, time_point: TimePoint) -> candle_core::Result<Answer> {
    let obs: Vec<&Observation> = e.observations.iter().collect();
    let started = std::time::Instant::now();
    let q = q_values(net, &obs)?;
    let per_window = started.elapsed().as_secs_f64() / obs.len().max(1) as f64;
    let raw: Vec<Gesture> = q.iter().map(|row| argmax(row)).collect();
    let (class, labels) = post_process(&raw);
    let time_points = e
        .observations
        .iter()
        .map(|o| time_point.of(o.start_frame as usize, e.window))
        .collect();
    let response = Response {
        class,
        labels,
        time_points,
        processing_s: vec![per_window; obs.len()],
    };
    let result = evaluate(e.gesture, e.ground_truth.as_deref(), e.points, &response);
    let events = sample_events(
        &raw,
        e.observations.iter().map(|o| o.start_frame as usize),
        e.window,
        e.points,
    );
    Ok(Answer {
        id: e.id.clone(),
        raw_labels: raw,
        response,
        result,
        events,
    })
}

/// Scores the agent on a user's episodes.
pub fn score(
    net: &QNetwork,
    episodes: &[Episode],
    time_point: TimePoint,
) -> candle_core::Result<(UserScore, Vec<Answer>)> {
    let answers = episodes
        .iter()
        .map(|e| answer(net, e, time_point))
        .collect::<candle_core::Result<Vec<_>>>()?;
    let results: Vec<SampleResult> = answers.iter().map(|a| a.result).collect();
    Ok((UserScore::of(&results), answers))
}
