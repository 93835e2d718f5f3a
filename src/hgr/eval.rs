//! EPN's post-processing and evaluation protocol (the laboratory's `evalRecognition` toolbox),
//! exactly: sample class, label runs and validity, labels expanded onto points, Dice overlap,
//! thresholds, per-user accuracy, mean ± std over users, confusion matrix.

use crate::gesture::{Gesture, GESTURE_COUNT};
use serde::Serialize;

/// EPN's recognition threshold on the overlap factor (toolbox default).
pub const RECOGNITION_THRESHOLD: f64 = 0.25;
/// The paper's overlap for the +10 episode reward, also reported as a stricter recognition.
pub const STRICT_THRESHOLD: f64 = 0.7;

/// Which point of a window its prediction refers to (also `--time-point`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum TimePoint {
    /// The window's first point, as EPN's DQN code does (1, 41, 81, …).
    #[default]
    #[value(help = "The window's first point (EPN's DQN code)")]
    First,
    /// The window's last point: what a causal system can actually know (300, 340, …).
    #[value(help = "The window's last point (causal)")]
    Last,
}

impl TimePoint {
    /// 1-based time point of the window starting at 0-based `start` with `len` points.
    pub fn of(self, start: usize, len: usize) -> usize {
        match self {
            TimePoint::First => start + 1,
            TimePoint::Last => start + len,
        }
    }
}

/// The class of a sample from its window labels: the mode of the labels that are not
/// noGesture (ties go to the lowest gesture index), noGesture when there are none.
pub fn sample_class(labels: &[Gesture]) -> Gesture {
    let mut counts = [0usize; GESTURE_COUNT];
    for g in labels {
        counts[g.index()] += 1;
    }
    let mut best = Gesture::NoGesture;
    let mut best_count = 0;
    for g in Gesture::ALL.into_iter().skip(1) {
        if counts[g.index()] > best_count {
            best = g;
            best_count = counts[g.index()];
        }
    }
    best
}

/// The paper's post-processing: every label that is not noGesture becomes the sample class.
pub fn post_process(labels: &[Gesture]) -> (Gesture, Vec<Gesture>) {
    let class = sample_class(labels);
    let out = labels
        .iter()
        .map(|&g| if g == Gesture::NoGesture { g } else { class })
        .collect();
    (class, out)
}

/// Runs of identical consecutive labels: (label, length).
pub fn runs(labels: &[Gesture]) -> Vec<(Gesture, usize)> {
    let mut out: Vec<(Gesture, usize)> = Vec::new();
    for &g in labels {
        match out.last_mut() {
            Some((last, n)) if *last == g => *n += 1,
            _ => out.push((g, 1)),
        }
    }
    out
}

/// EPN's validity of a label vector: one run; two runs with exactly one not noGesture; three
/// runs as noGesture, G, noGesture; never four or more.
pub fn is_valid(labels: &[Gesture]) -> bool {
    let r = runs(labels);
    let rest = Gesture::NoGesture;
    match r.as_slice() {
        [_] => true,
        [(a, _), (b, _)] => (*a == rest) != (*b == rest),
        [(a, _), (b, _), (c, _)] => *a == rest && *b != rest && *c == rest,
        _ => false,
    }
}

/// Window labels expanded onto `points` sample points: point k (1-based) takes the label of the
/// first prediction whose time point is ≥ k; points after the last time point take the last
/// label.
pub fn equivalent_vector(labels: &[Gesture], time_points: &[usize], points: usize) -> Vec<Gesture> {
    let mut out = Vec::with_capacity(points);
    let mut j = 0;
    for k in 1..=points {
        while j < time_points.len() && time_points[j] < k {
            j += 1;
        }
        let idx = j.min(labels.len().saturating_sub(1));
        out.push(labels.get(idx).copied().unwrap_or(Gesture::NoGesture));
    }
    out
}

/// Dice overlap 2|A∩B| / (|A| + |B|) of `groundTruth` and the points labelled `class`.
pub fn overlap_factor(ground_truth: &[bool], equivalent: &[Gesture], class: Gesture) -> f64 {
    let a = ground_truth.iter().filter(|&&v| v).count();
    let b = equivalent.iter().filter(|&&g| g == class).count();
    let ab = ground_truth
        .iter()
        .zip(equivalent)
        .filter(|(&t, &g)| t && g == class)
        .count();
    if a + b == 0 {
        0.0
    } else {
        2.0 * ab as f64 / (a + b) as f64
    }
}

/// A model's answer for one sample, as EPN's evaluator takes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Response {
    /// The sample's class.
    pub class: Gesture,
    /// Window labels after post-processing.
    #[serde(rename = "vectorOfLabels")]
    pub labels: Vec<Gesture>,
    /// 1-based sample point each label refers to.
    #[serde(rename = "vectorOfTimePoints")]
    pub time_points: Vec<usize>,
    /// Processing time of each window, seconds.
    #[serde(rename = "vectorOfProcessingTimes")]
    pub processing_s: Vec<f64>,
}

/// The verdict on one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleResult {
    /// The true gesture.
    pub truth: Gesture,
    /// The predicted class.
    pub predicted: Gesture,
    /// Class right.
    pub classified: bool,
    /// Recognised at [`RECOGNITION_THRESHOLD`]; `None` for noGesture samples (left out of the
    /// recognition mean, as the toolbox does).
    pub recognised: Option<bool>,
    /// Recognised at [`STRICT_THRESHOLD`].
    pub recognised_strict: Option<bool>,
    /// The overlap factor, when the vector was valid and the class right.
    pub overlap: Option<f64>,
}

/// Scores one sample's response against its truth.
pub fn evaluate(
    truth: Gesture,
    ground_truth: Option<&[bool]>,
    points: usize,
    r: &Response,
) -> SampleResult {
    let classified = r.class == truth;
    let (recognised, recognised_strict, overlap) = if truth == Gesture::NoGesture {
        (None, None, None)
    } else if !classified || !is_valid(&r.labels) {
        (Some(false), Some(false), None)
    } else {
        let eq = equivalent_vector(&r.labels, &r.time_points, points);
        let of = match ground_truth {
            Some(gt) => overlap_factor(gt, &eq, truth),
            None => 0.0,
        };
        (
            Some(of >= RECOGNITION_THRESHOLD),
            Some(of >= STRICT_THRESHOLD),
            Some(of),
        )
    };
    SampleResult {
        truth,
        predicted: r.class,
        classified,
        recognised,
        recognised_strict,
        overlap,
    }
}

/// A user's scores over their samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UserScore {
    /// Samples scored.
    pub samples: usize,
    /// Fraction classified right.
    pub classification: f64,
    /// Fraction of gesture samples recognised (overlap ≥ 0.25).
    pub recognition: f64,
    /// Fraction of gesture samples recognised with overlap ≥ 0.7.
    pub recognition_strict: f64,
    /// `confusion[true][predicted]` counts, gesture-index order.
    pub confusion: [[usize; GESTURE_COUNT]; GESTURE_COUNT],
}

impl UserScore {
    /// Aggregates sample results.
    pub fn of(results: &[SampleResult]) -> UserScore {
        let mut confusion = [[0usize; GESTURE_COUNT]; GESTURE_COUNT];
        for r in results {
            confusion[r.truth.index()][r.predicted.index()] += 1;
        }
        let frac = |f: &dyn Fn(&SampleResult) -> Option<bool>| -> f64 {
            let v: Vec<bool> = results.iter().filter_map(f).collect();
            if v.is_empty() {
                0.0
            } else {
                v.iter().filter(|&&b| b).count() as f64 / v.len() as f64
            }
        };
        UserScore {
            samples: results.len(),
            classification: frac(&|r| Some(r.classified)),
            recognition: frac(&|r| r.recognised),
            recognition_strict: frac(&|r| r.recognised_strict),
            confusion,
        }
    }
}

impl UserScore {
    /// The score of several disjoint sets of samples taken together: what [`UserScore::of`]
    /// gives on all their results (classification over every sample, recognition over the
    /// gesture samples, the confusion counts summed).
    pub fn pooled(parts: &[&UserScore]) -> UserScore {
        let mut confusion = [[0usize; GESTURE_COUNT]; GESTURE_COUNT];
        let (mut samples, mut gestures) = (0usize, 0usize);
        let (mut classified, mut recognised, mut strict) = (0.0, 0.0, 0.0);
        for p in parts {
            for (row, part) in confusion.iter_mut().zip(&p.confusion) {
                for (c, n) in row.iter_mut().zip(part) {
                    *c += n;
                }
            }
            let rest: usize = p.confusion[Gesture::NoGesture.index()].iter().sum();
            let g = p.samples.saturating_sub(rest);
            samples += p.samples;
            gestures += g;
            classified += p.classification * p.samples as f64;
            recognised += p.recognition * g as f64;
            strict += p.recognition_strict * g as f64;
        }
        // Fractions of counts: rounded back to the count they came from.
        let frac = |x: f64, n: usize| if n == 0 { 0.0 } else { x.round() / n as f64 };
        UserScore {
            samples,
            classification: frac(classified, samples),
            recognition: frac(recognised, gestures),
            recognition_strict: frac(strict, gestures),
            confusion,
        }
    }
}

/// Mean and sample standard deviation (N − 1, as MATLAB's `std`).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use Gesture::*;

    #[test]
    fn pooled_scores_equal_the_score_of_all_results() {
        let r = |truth, predicted, recognised: Option<bool>| SampleResult {
            truth,
            predicted,
            classified: truth == predicted,
            recognised,
            recognised_strict: recognised.map(|b| b && truth == Fist),
            overlap: None,
        };
        let a = [
            r(NoGesture, NoGesture, None),
            r(Fist, Fist, Some(true)),
            r(WaveIn, WaveOut, Some(false)),
        ];
        let b = [
            r(Fist, Fist, Some(true)),
            r(NoGesture, Pinch, None),
            r(Open, Open, Some(false)),
            r(Pinch, Pinch, Some(true)),
        ];
        let all: Vec<SampleResult> = a.iter().chain(&b).copied().collect();
        let want = UserScore::of(&all);
        let got = UserScore::pooled(&[&UserScore::of(&a), &UserScore::of(&b)]);
        assert_eq!(got.samples, 7);
        assert_eq!(got.confusion, want.confusion);
        for (g, w) in [
            (got.classification, want.classification),
            (got.recognition, want.recognition),
            (got.recognition_strict, want.recognition_strict),
        ] {
            assert!((g - w).abs() < 1e-12, "{g} vs {w}");
        }
        assert_eq!(UserScore::pooled(&[]).samples, 0);
    }

    #[test]
    fn the_toolbox_example() {
        // doc/example_evalRecognition.m: groundTruth 200:400, labels {noGesture×3, waveIn×2,
        // noGesture}, time points [40 200 300 600 800 999].
        let mut gt = vec![false; 1000];
        gt[199..400].iter_mut().for_each(|v| *v = true);
        let labels = vec![NoGesture, NoGesture, NoGesture, WaveIn, WaveIn, NoGesture];
        let tp = vec![40, 200, 300, 600, 800, 999];
        let eq = equivalent_vector(&labels, &tp, 1000);
        assert_eq!(eq.iter().filter(|&&g| g == WaveIn).count(), 500);
        assert_eq!(eq[300], WaveIn); // point 301
        assert_eq!(eq[299], NoGesture); // point 300
        let of = overlap_factor(&gt, &eq, WaveIn);
        assert!((of - 200.0 / 701.0).abs() < 1e-12);
        let r = Response {
            class: WaveIn,
            labels,
            time_points: tp,
            processing_s: vec![0.0; 6],
        };
        let res = evaluate(WaveIn, Some(&gt), 1000, &r);
        assert!(
            res.classified && res.recognised == Some(true) && res.recognised_strict == Some(false)
        );
    }

    #[test]
    fn validity_rules() {
        assert!(is_valid(&[NoGesture, NoGesture]));
        assert!(is_valid(&[Fist, Fist]));
        assert!(is_valid(&[NoGesture, Fist]));
        assert!(is_valid(&[Fist, NoGesture]));
        assert!(!is_valid(&[Fist, Open]));
        assert!(is_valid(&[NoGesture, Fist, NoGesture]));
        assert!(!is_valid(&[Fist, NoGesture, Fist]));
        assert!(!is_valid(&[NoGesture, Fist, NoGesture, Fist]));
    }

    #[test]
    fn class_and_post_processing() {
        let labels = [NoGesture, Fist, Open, Fist, NoGesture, Pinch];
        assert_eq!(sample_class(&labels), Fist);
        let (c, post) = post_process(&labels);
        assert_eq!(c, Fist);
        assert_eq!(post, vec![NoGesture, Fist, Fist, Fist, NoGesture, Fist]);
        assert_eq!(sample_class(&[NoGesture, NoGesture]), NoGesture);
        assert_eq!(
            sample_class(&[Open, Fist]),
            Fist,
            "ties go to the lowest index"
        );
    }

    #[test]
    fn no_gesture_samples_count_for_classification_only() {
        let r = Response {
            class: NoGesture,
            labels: vec![NoGesture; 3],
            time_points: vec![1, 41, 81],
            processing_s: vec![0.0; 3],
        };
        let res = evaluate(NoGesture, None, 1000, &r);
        assert!(res.classified && res.recognised.is_none());
        let wrong = Response {
            class: Fist,
            ..r.clone()
        };
        let res2 = evaluate(Fist, None, 1000, &wrong);
        let score = UserScore::of(&[res, res2]);
        assert_eq!(score.classification, 1.0);
        assert_eq!(
            score.recognition, 0.0,
            "the fist sample has no groundTruth: overlap 0"
        );
        assert_eq!(score.confusion[0][0], 1);
        let (m, s) = mean_std(&[1.0, 0.5]);
        assert!((m - 0.75).abs() < 1e-12 && (s - 0.353_553_390_593_273_8).abs() < 1e-12);
    }
}
