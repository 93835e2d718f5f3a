//! A calibration take and what is found in it, pure: the protocol's timing, the gesture's span
//! from the cue window refined by the EMG energy onset/offset, the quality checks' advice, and
//! the take as an EPN sample for training and the sync pattern.

use crate::gesture::Gesture;
use crate::session::{EpnSample, Split};
use crate::signal::{ImuSample, EMG_CHANNELS};

/// Length of one take, seconds.
pub const TAKE_S: f64 = 5.0;
/// Relax before the cue, seconds.
pub const LEAD_IN_S: f64 = 1.0;
/// The cue's length, seconds.
pub const CUE_S: f64 = 3.0;
/// Points per take at 200 Hz.
pub const TAKE_POINTS: usize = 1000;
/// Most repetitions per gesture (EPN records 25).
pub const MAX_REPS: usize = 25;
/// A nudge moves the span by this many points (0.1 s).
pub const NUDGE_POINTS: usize = 20;
/// The IMU neutral hold: settle this long (not measured), seconds.
pub const HOLD_SETTLE_S: f64 = 1.0;
/// The IMU neutral hold, measured part, seconds.
pub const HOLD_S: f64 = 3.0;
/// The IMU range sweep, seconds.
pub const SWEEP_S: f64 = 8.0;
/// The least reach beyond the IMU dead band each side of the sweep should show, degrees.
pub const MIN_REACH_BEYOND_DEAD_BAND_DEG: f64 = 5.0;

/// One recorded take.
#[derive(Debug, Clone)]
pub struct Take {
    /// The gesture cued.
    pub gesture: Gesture,
    /// Repetition index (0-based).
    pub rep: usize,
    /// EMG, raw/128, 200 Hz.
    pub emg: Vec<[f32; EMG_CHANNELS]>,
    /// The gesture's span in points [start, end), None for relax or no activity.
    pub span: Option<(usize, usize)>,
    /// Plain advice from the quality checks (empty: fine).
    pub advice: Vec<String>,
    /// Smoothed energy per point, for drawing.
    pub energy: Vec<f32>,
}

/// The longest a relax take's energy may stay well above its quiet level (200 ms at 200 Hz)
/// before its quality check calls it a movement.
pub const RELAX_MOVEMENT_POINTS: usize = 40;

/// Energy onset/offset inside the cue window, and quality advice, for one take.
pub fn analyse_take(
    gesture: Gesture,
    emg: &[[f32; EMG_CHANNELS]],
) -> (Option<(usize, usize)>, Vec<String>, Vec<f32>) {
    let n = emg.len();
    let mut advice = Vec::new();
    // Smoothed energy: mean |x| over channels, moving average over 50 ms.
    let raw: Vec<f32> = emg
        .iter()
        .map(|f| f.iter().map(|v| v.abs()).sum::<f32>() / EMG_CHANNELS as f32)
        .collect();
    let k = 10usize;
    let mut energy = vec![0.0f32; n];
    let mut acc = 0.0f32;
    for i in 0..n {
        acc += raw[i];
        if i > 2 * k {
            acc -= raw[i - 2 * k - 1];
        }
        let centre = i.saturating_sub(k);
        let len = (i + 1).min(2 * k + 1) as f32;
        energy[centre] = acc / len;
    }
    for c in 0..EMG_CHANNELS {
        let saturated = emg.iter().filter(|f| f[c].abs() >= 127.0 / 128.0).count();
        if n > 0 && saturated * 100 > n {
            advice.push(format!(
                "channel {} saturates: check the armband's fit (too tight, or a pod on bone)",
                c + 1
            ));
        }
        let mean = emg.iter().map(|f| f[c]).sum::<f32>() / n.max(1) as f32;
        let var = emg.iter().map(|f| (f[c] - mean).powi(2)).sum::<f32>() / n.max(1) as f32;
        if n > 0 && var.sqrt() < 0.5 / 128.0 {
            advice.push(format!(
                "channel {} is flat: check that the pod touches the skin",
                c + 1
            ));
        }
    }
    if gesture == Gesture::NoGesture {
        // A relax take is the rest level the onset decider opens against: a movement in it
        // (a sustained 200 ms well above its own quiet tenth) would set that level high.
        let mut sorted = energy.clone();
        sorted.sort_by(f32::total_cmp);
        let quiet = sorted.get(sorted.len() / 10).copied().unwrap_or(0.0);
        let level = 3.0 * quiet + 2.0 / 128.0;
        let longest = energy
            .iter()
            .fold((0usize, 0usize), |(run, best), &e| {
                let run = if e > level { run + 1 } else { 0 };
                (run, best.max(run))
            })
            .1;
        if longest >= RELAX_MOVEMENT_POINTS {
            advice.push("movement in the relax take: keep the hand still and redo it".into());
        }
        return (None, advice, energy);
    }
    let lead = ((LEAD_IN_S * 200.0) as usize).min(n);
    let mut base: Vec<f32> = energy[..lead].to_vec();
    base.sort_by(f32::total_cmp);
    let baseline = base.get(base.len() / 2).copied().unwrap_or(0.0);
    let cue_from = lead.saturating_sub(40);
    let cue_to = (((LEAD_IN_S + CUE_S) * 200.0) as usize + 40).min(n);
    let peak = energy[cue_from.min(n)..cue_to]
        .iter()
        .copied()
        .fold(0.0f32, f32::max);
    if peak < baseline * 2.0 + 2.0 / 128.0 {
        advice.push("too little activity in this take: redo it with a firmer gesture".into());
        return (None, advice, energy);
    }
    let threshold = baseline + 0.3 * (peak - baseline);
    let above: Vec<usize> = (cue_from..cue_to)
        .filter(|&i| energy[i] >= threshold)
        .collect();
    let span = match (above.first(), above.last()) {
        (Some(&a), Some(&b)) if b > a => Some((a, b + 1)),
        _ => None,
    };
    if span.is_none() {
        advice.push("no clear gesture in the cue window: redo this take".into());
    }
    (span, advice, energy)
}

/// A take as an EPN sample (its span as groundTruth), for training and the sync pattern.
pub fn take_as_sample(t: &Take, id: &str, split: Split) -> EpnSample {
    let (ground_truth, ground_truth_index, start_point) = match t.span {
        Some((a, b)) if t.gesture != Gesture::NoGesture => (
            Some((0..t.emg.len()).map(|p| p >= a && p < b).collect()),
            Some([a + 1, b]),
            Some(a + 1),
        ),
        _ => (None, None, None),
    };
    EpnSample {
        id: id.to_string(),
        split,
        gesture: Some(t.gesture),
        emg: t.emg.clone(),
        imu: Vec::<ImuSample>::new(),
        ground_truth,
        ground_truth_index,
        start_point,
    }
}

/// The typed user name as a profile folder's name: letters, digits, - and _, at most 40.
pub fn safe_name(s: &str) -> String {
    s.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
        .take(40)
        .collect()
}

/// A recorded take analysed: its span, its advice (a short take also says the link dropped
/// points) and its energy.
pub fn finish_take(gesture: Gesture, rep: usize, emg: Vec<[f32; EMG_CHANNELS]>) -> Take {
    let (span, mut advice, energy) = analyse_take(gesture, &emg);
    if emg.len() < TAKE_POINTS * 9 / 10 {
        advice.push(format!(
            "only {} of {TAKE_POINTS} points arrived: check the armband's link",
            emg.len()
        ));
    }
    Take {
        gesture,
        rep,
        emg,
        span,
        advice,
        energy,
    }
}

/// The cue window of a take of `n` points, [start, end) in points: the span drawn by hand
/// when none was found (a replayed source's EMG does not follow the cues).
pub fn cue_span(n: usize) -> (usize, usize) {
    let a = ((LEAD_IN_S * 200.0) as usize).min(n.saturating_sub(NUDGE_POINTS));
    let b = (((LEAD_IN_S + CUE_S) * 200.0) as usize)
        .min(n)
        .max(a + NUDGE_POINTS.min(n));
    (a, b)
}

/// Move one edge of the span `(a, b)` (points of a take of `n`) by a nudge: the start when
/// `start`, else the end; later when `later`, else earlier. The edges stay inside the take
/// and at least a nudge apart, so a span never turns empty or inside out.
pub fn nudge_edge(span: (usize, usize), n: usize, start: bool, later: bool) -> (usize, usize) {
    let (a, b) = span;
    match (start, later) {
        (true, false) => (a.saturating_sub(NUDGE_POINTS), b),
        (true, true) => (
            (a + NUDGE_POINTS)
                .min(b.saturating_sub(NUDGE_POINTS))
                .max(a),
            b,
        ),
        (false, false) => (
            a,
            b.saturating_sub(NUDGE_POINTS).max(a + NUDGE_POINTS).min(b),
        ),
        (false, true) => (a, (b + NUDGE_POINTS).min(n).max(b)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_span_drawn_by_hand_covers_the_cue_window_inside_the_take() {
        assert_eq!(cue_span(TAKE_POINTS), (200, 800));
        let (a, b) = cue_span(300);
        assert!(a < b && b <= 300, "{a}..{b}");
    }

    #[test]
    fn edges_move_alone_and_stay_apart_inside_the_take() {
        let n = TAKE_POINTS;
        assert_eq!(nudge_edge((200, 800), n, true, false), (180, 800));
        assert_eq!(nudge_edge((200, 800), n, true, true), (220, 800));
        assert_eq!(nudge_edge((200, 800), n, false, false), (200, 780));
        assert_eq!(nudge_edge((200, 800), n, false, true), (200, 820));
        assert_eq!(nudge_edge((10, 800), n, true, false), (0, 800));
        assert_eq!(nudge_edge((200, 990), n, false, true), (200, n));
        // At a nudge apart neither edge crosses the other.
        assert_eq!(nudge_edge((200, 220), n, true, true), (200, 220));
        assert_eq!(nudge_edge((200, 220), n, false, false), (200, 220));
    }

    fn take_with_burst(from: usize, to: usize, amp: f32) -> Vec<[f32; EMG_CHANNELS]> {
        let mut rng = crate::synth::Rng::new(3);
        (0..TAKE_POINTS)
            .map(|i| {
                let a = if i >= from && i < to { amp } else { 0.0 };
                std::array::from_fn(|_| ((0.01 + a) * rng.normal() as f32 * 128.0).round() / 128.0)
            })
            .collect()
    }

    #[test]
    fn onset_and_offset_are_found_inside_the_cue() {
        let emg = take_with_burst(300, 700, 0.3);
        let (span, advice, _) = analyse_take(Gesture::Fist, &emg);
        let (a, b) = span.expect("a span");
        assert!(
            (a as i64 - 300).abs() <= 15 && (b as i64 - 700).abs() <= 15,
            "{a}..{b}"
        );
        assert!(advice.is_empty(), "{advice:?}");
    }

    #[test]
    fn quality_checks_give_plain_advice() {
        let quiet = take_with_burst(0, 0, 0.0);
        let (span, advice, _) = analyse_take(Gesture::Open, &quiet);
        assert!(span.is_none());
        assert!(advice.iter().any(|a| a.contains("too little activity")));
        let mut flat = take_with_burst(300, 700, 0.3);
        for f in &mut flat {
            f[2] = 0.0;
            f[5] = 127.0 / 128.0;
        }
        let (_, advice, _) = analyse_take(Gesture::Fist, &flat);
        assert!(
            advice.iter().any(|a| a.contains("channel 3 is flat")),
            "{advice:?}"
        );
        assert!(
            advice.iter().any(|a| a.contains("channel 6 saturates")),
            "{advice:?}"
        );
        // A relax take: quiet is fine, a burst in it is a movement.
        let (_, advice, _) = analyse_take(Gesture::NoGesture, &quiet);
        assert!(advice.is_empty(), "{advice:?}");
        let (_, advice, _) = analyse_take(Gesture::NoGesture, &take_with_burst(300, 700, 0.3));
        assert!(
            advice
                .iter()
                .any(|a| a.contains("movement in the relax take")),
            "{advice:?}"
        );
    }

    #[test]
    fn the_recorded_relax_takes_pass_the_relax_check() {
        // Real rest (the excerpt's noGesture takes, both splits) is not called a movement.
        let user = crate::session::read_epn(std::path::Path::new(
            "tests/data/myo-readings/user-12345-excerpt.json",
        ))
        .expect("the excerpt");
        let mut checked = 0;
        for s in user
            .samples
            .iter()
            .filter(|s| s.gesture == Some(Gesture::NoGesture))
        {
            let (_, advice, _) = analyse_take(Gesture::NoGesture, &s.emg);
            assert!(advice.is_empty(), "{}: {advice:?}", s.id);
            checked += 1;
        }
        assert!(checked >= 2, "{checked} relax takes");
    }
}
