//! The six hand gestures the system recognises, with their EPN dataset spellings.
//!
//! The serialised names (`noGesture`, `waveIn`, `waveOut`, `fist`, `open`, `pinch`) are the ones
//! the EMG-EPN datasets use, so sessions, profiles and exported JSON stay readable by EPN tools.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One of the six gestures. `NoGesture` is the relaxed hand.
///
/// The discriminant is the action index of the Q-network (0..6), fixed so that a saved model's
/// output order never silently changes.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default,
)]
pub enum Gesture {
    /// Relaxed hand, no gesture (EPN `noGesture`).
    #[serde(rename = "noGesture")]
    #[default]
    NoGesture = 0,
    /// Wrist flexion toward the body (EPN `waveIn`).
    #[serde(rename = "waveIn")]
    WaveIn = 1,
    /// Wrist extension away from the body (EPN `waveOut`); EPN's synchronisation gesture.
    #[serde(rename = "waveOut")]
    WaveOut = 2,
    /// Closed fist (EPN `fist`).
    #[serde(rename = "fist")]
    Fist = 3,
    /// Open, spread hand (EPN `open`).
    #[serde(rename = "open")]
    Open = 4,
    /// Thumb-index pinch (EPN `pinch`).
    #[serde(rename = "pinch")]
    Pinch = 5,
}

/// Number of gestures, i.e. of Q-network actions.
pub const GESTURE_COUNT: usize = 6;

/// Error for a gesture name that is not one of the six EPN spellings.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown gesture {0:?} (expected one of noGesture, waveIn, waveOut, fist, open, pinch)")]
pub struct UnknownGesture(pub String);

impl Gesture {
    /// All gestures in action-index order.
    pub const ALL: [Gesture; GESTURE_COUNT] = [
        Gesture::NoGesture,
        Gesture::WaveIn,
        Gesture::WaveOut,
        Gesture::Fist,
        Gesture::Open,
        Gesture::Pinch,
    ];

    /// The EPN spelling, e.g. `"waveIn"`.
    pub fn name(self) -> &'static str {
        match self {
            Gesture::NoGesture => "noGesture",
            Gesture::WaveIn => "waveIn",
            Gesture::WaveOut => "waveOut",
            Gesture::Fist => "fist",
            Gesture::Open => "open",
            Gesture::Pinch => "pinch",
        }
    }

    /// A short human label for screens, e.g. `"wave in"`.
    pub fn label(self) -> &'static str {
        match self {
            Gesture::NoGesture => "relax",
            Gesture::WaveIn => "wave in",
            Gesture::WaveOut => "wave out",
            Gesture::Fist => "fist",
            Gesture::Open => "open",
            Gesture::Pinch => "pinch",
        }
    }

    /// The action index (0..6) used by the Q-network's output.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The gesture for an action index, or `None` when `index >= 6`.
    pub fn from_index(index: usize) -> Option<Gesture> {
        Gesture::ALL.get(index).copied()
    }

    /// Display colour as an RGB triple, fixed per gesture so every screen and plot agrees.
    pub fn rgb(self) -> (u8, u8, u8) {
        match self {
            Gesture::NoGesture => (128, 128, 128),
            Gesture::WaveIn => (66, 135, 245),
            Gesture::WaveOut => (245, 158, 66),
            Gesture::Fist => (220, 50, 47),
            Gesture::Open => (80, 200, 120),
            Gesture::Pinch => (180, 90, 220),
        }
    }
}

impl fmt::Display for Gesture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Gesture {
    type Err = UnknownGesture;

    /// Parses the EPN spelling; case-insensitive so hand-written scripts and TOML are forgiving.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Gesture::ALL
            .into_iter()
            .find(|g| g.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| UnknownGesture(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde_and_from_str() {
        for g in Gesture::ALL {
            let json = serde_json::to_string(&g).unwrap();
            assert_eq!(json, format!("\"{}\"", g.name()));
            assert_eq!(serde_json::from_str::<Gesture>(&json).unwrap(), g);
            assert_eq!(g.name().parse::<Gesture>().unwrap(), g);
            assert_eq!(Gesture::from_index(g.index()), Some(g));
        }
        assert_eq!("WAVEOUT".parse::<Gesture>().unwrap(), Gesture::WaveOut);
        assert!("wave".parse::<Gesture>().is_err());
        assert_eq!(Gesture::from_index(6), None);
    }
}
