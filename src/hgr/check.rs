//! How sure a profile's model is of each gesture, from the calibration takes it has: how the
//! model named the takes' windows (or, for a full calibration, its held-out takes), kept in
//! the profile as `[check]`. The calibration report says it per gesture; Operate marks a
//! recognised gesture the check calls unsure, so an operator knows which answers to doubt
//! (a quick profile that reads open as pinch says so before it flies).

use crate::gesture::{Gesture, GESTURE_COUNT};
use serde::{Deserialize, Serialize};

/// Below this share right (of a gesture's own windows, or of the windows the model named
/// it) a gesture is unsure: one in five wrong is more than an operator can fly on.
pub const SURE_SHARE: f64 = 0.8;

/// What the check counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CheckUnit {
    /// The takes' 300-point windows, each by its own label (quick and sync-only profiles).
    Windows,
    /// Whole takes, classified as EPN's protocol does (the full calibration's held-out takes).
    Takes,
}

/// `[check]` of a profile: the calibration takes by their label (row) and the model's answer
/// (column), in [`Gesture::ALL`] order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TakeCheck {
    /// What was counted.
    pub unit: CheckUnit,
    /// The takes were held out of the training (true) or are the ones it was fine-tuned on
    /// (false: the check shows what it took in, not how it generalises).
    pub held_out: bool,
    /// Counts: `confusion[label][answer]`.
    pub confusion: [[u32; GESTURE_COUNT]; GESTURE_COUNT],
}

impl TakeCheck {
    /// A check from counts of any integer width.
    pub fn new(
        unit: CheckUnit,
        held_out: bool,
        counts: &[[usize; GESTURE_COUNT]; GESTURE_COUNT],
    ) -> TakeCheck {
        let confusion = counts.map(|row| row.map(|c| u32::try_from(c).unwrap_or(u32::MAX)));
        TakeCheck {
            unit,
            held_out,
            confusion,
        }
    }

    /// Of `g`'s own windows (or takes), the share the model named `g`; None when the takes
    /// hold none of `g`.
    pub fn recall(&self, g: Gesture) -> Option<f64> {
        let row = &self.confusion[g.index()];
        let n: u32 = row.iter().sum();
        (n > 0).then(|| f64::from(row[g.index()]) / f64::from(n))
    }

    /// Of the windows (or takes) the model named `g`, the share that were `g`: how far to
    /// trust the answer `g` when it comes. None when it never answered `g`.
    pub fn precision(&self, g: Gesture) -> Option<f64> {
        let n: u32 = self.confusion.iter().map(|row| row[g.index()]).sum();
        (n > 0).then(|| f64::from(self.confusion[g.index()][g.index()]) / f64::from(n))
    }

    /// What `g`'s windows were most often read as instead, when any were read wrong.
    pub fn read_as(&self, g: Gesture) -> Option<Gesture> {
        let row = &self.confusion[g.index()];
        Gesture::ALL
            .into_iter()
            .filter(|o| *o != g && row[o.index()] > 0)
            .max_by_key(|o| (row[o.index()], std::cmp::Reverse(o.index())))
    }

    /// How sure the check is of `g`.
    pub fn sureness(&self, g: Gesture) -> Sureness {
        match (self.recall(g), self.precision(g)) {
            (None, _) => Sureness::Unchecked,
            (Some(r), p) if r < SURE_SHARE || p.is_some_and(|p| p < SURE_SHARE) => {
                Sureness::Unsure {
                    recall: r,
                    precision: p,
                }
            }
            (Some(r), p) => Sureness::Sure {
                recall: r,
                precision: p,
            },
        }
    }

    /// The gestures that are not [`Sureness::Sure`] (unsure, or without a take): what
    /// Operate will mark.
    pub fn not_sure(&self) -> Vec<Gesture> {
        Gesture::ALL
            .into_iter()
            .filter(|g| !matches!(self.sureness(*g), Sureness::Sure { .. }))
            .collect()
    }

    /// The report's words for each gesture, one per gesture: its share right, what it was
    /// read as, and "unsure" or "no take". `masked` (scripts) leaves the figures out, whose
    /// last digits depend on the float path.
    pub fn describe(&self, masked: bool) -> Vec<String> {
        let pct = |v: f64| {
            if masked {
                "·· %".to_string()
            } else {
                format!("{:.0} %", 100.0 * v)
            }
        };
        Gesture::ALL
            .into_iter()
            .map(|g| match self.sureness(g) {
                Sureness::Unchecked => format!("{:<8} no take of it: not checked", g.label()),
                Sureness::Sure { recall, .. } => format!("{:<8} {} right", g.label(), pct(recall)),
                Sureness::Unsure { recall, precision } => {
                    let mut s = format!("{:<8} {} right, UNSURE", g.label(), pct(recall));
                    if let Some(o) = self.read_as(g) {
                        s.push_str(&format!(": read as {}", o.label()));
                    }
                    if let Some(p) = precision.filter(|p| *p < SURE_SHARE) {
                        s.push_str(&format!("; when it says {}, {} right", g.label(), pct(p)));
                    }
                    s
                }
            })
            .collect()
    }
}

/// How sure a check is of one gesture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sureness {
    /// The takes hold none of it.
    Unchecked,
    /// Right often enough both ways: recall and precision (None: never answered) at least
    /// [`SURE_SHARE`].
    Sure {
        /// Share of its windows named right.
        recall: f64,
        /// Share of its answers that were right.
        precision: Option<f64>,
    },
    /// Read wrong, or answered wrongly, more than one time in five.
    Unsure {
        /// Share of its windows named right.
        recall: f64,
        /// Share of its answers that were right.
        precision: Option<f64>,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check() -> TakeCheck {
        // Relax always right; open read as pinch 6 of 10; pinch read as wave in 5 of 10;
        // no fist take at all.
        let mut c = [[0usize; GESTURE_COUNT]; GESTURE_COUNT];
        c[Gesture::NoGesture.index()][Gesture::NoGesture.index()] = 40;
        c[Gesture::WaveIn.index()][Gesture::WaveIn.index()] = 10;
        c[Gesture::WaveOut.index()][Gesture::WaveOut.index()] = 10;
        c[Gesture::Open.index()][Gesture::Open.index()] = 4;
        c[Gesture::Open.index()][Gesture::Pinch.index()] = 6;
        c[Gesture::Pinch.index()][Gesture::Pinch.index()] = 5;
        c[Gesture::Pinch.index()][Gesture::WaveIn.index()] = 5;
        TakeCheck::new(CheckUnit::Windows, false, &c)
    }

    #[test]
    fn shares_both_ways_and_what_a_gesture_is_read_as() {
        let c = check();
        assert_eq!(c.recall(Gesture::Open), Some(0.4));
        assert_eq!(c.read_as(Gesture::Open), Some(Gesture::Pinch));
        assert_eq!(c.read_as(Gesture::NoGesture), None);
        // Wave in is always read right, yet a third of its answers were pinch.
        assert_eq!(c.recall(Gesture::WaveIn), Some(1.0));
        assert!((c.precision(Gesture::WaveIn).unwrap() - 10.0 / 15.0).abs() < 1e-12);
        assert_eq!(c.recall(Gesture::Fist), None);
        assert_eq!(c.precision(Gesture::Fist), None);
    }

    #[test]
    fn sureness_flags_a_gesture_wrong_either_way_and_one_without_a_take() {
        let c = check();
        assert!(matches!(
            c.sureness(Gesture::NoGesture),
            Sureness::Sure { .. }
        ));
        assert!(matches!(
            c.sureness(Gesture::WaveOut),
            Sureness::Sure { .. }
        ));
        assert!(matches!(c.sureness(Gesture::Open), Sureness::Unsure { .. }));
        assert!(matches!(
            c.sureness(Gesture::Pinch),
            Sureness::Unsure { .. }
        ));
        assert!(matches!(
            c.sureness(Gesture::WaveIn),
            Sureness::Unsure { .. }
        ));
        assert_eq!(c.sureness(Gesture::Fist), Sureness::Unchecked);
        assert_eq!(c.not_sure().len(), 4);
    }

    #[test]
    fn the_report_names_each_gesture_and_masks_figures_for_scripts() {
        let c = check();
        let words = c.describe(false);
        assert_eq!(words.len(), GESTURE_COUNT);
        assert_eq!(words[Gesture::NoGesture.index()], "relax    100 % right");
        assert_eq!(
            words[Gesture::Open.index()],
            "open     40 % right, UNSURE: read as pinch"
        );
        assert!(words[Gesture::Fist.index()].contains("no take"));
        let masked = c.describe(true);
        assert!(masked
            .iter()
            .all(|w| !w.chars().any(|ch| ch.is_ascii_digit())));
    }

    #[test]
    fn a_check_reads_back_from_toml() {
        let c = check();
        let text = toml::to_string(&c).unwrap();
        let back: TakeCheck = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        assert!(text.contains("unit = \"windows\""), "{text}");
    }
}
