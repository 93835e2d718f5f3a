//! Calibrate a new user on site: name, a guided protocol of N repetitions of each gesture (5 s
//! takes: 1 s relax lead-in, a 3 s cue, 1 s relax), each take's gesture span found from the cue
//! window refined by the EMG energy onset/offset and shown for the operator to accept or nudge,
//! quality advice; the forearm's IMU neutral pose (a still hold) and comfortable range (a
//! sweep) for the IMU modes, when the source has an IMU; then training (in the background, with
//! progress) and a report on held-out takes; accepted, the profile is saved with its
//! calibration recordings and put in use. Or, with Tab, recalibrate the profile in use from a
//! few takes ([`crate::console::recalibrate`]).
//!
//! A component: [`Calibration`] holds the state and its phase machine; what it needs of the
//! console comes in a [`Ctx`], what it asks of the console goes out as [`Effect`]s.
//! `takes` is the pure analysis, `machine` the phase machine, `work` what it hands to workers
//! (training, saving, recalibrating), `training` the worker and the profile writing, `view` the
//! drawing.

mod machine;
pub mod takes;
pub mod training;
pub mod view;
mod work;

pub use takes::*;
pub use view::draw;

use super::action::Action;
use super::effect::{Change, Effect};
use super::job_result::{JobId, JobKind, JobResult, VersionFor, Worker};
use super::keymap::{Key, Keymap, Scope};
use super::recalibrate::{self, RecalResult};
use crate::control::{Attitude, HeliMapping, ImuCalibration};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::{Hyper, UserOutcome};
use crate::runtime::LivePipeline;
use crate::session::{EpnSample, EpnUser, Split, TimedFrame};
use std::path::Path;

/// Where the calibration is.
pub enum Phase {
    /// Naming the user and choosing repetitions.
    Setup,
    /// Recording a take.
    Recording {
        /// The gesture cued.
        gesture: Gesture,
        /// Its repetition.
        rep: usize,
        /// Seconds into the take.
        elapsed_s: f64,
        /// EMG so far.
        emg: Vec<[f32; crate::signal::EMG_CHANNELS]>,
    },
    /// Reviewing the take just recorded.
    Review(Take),
    /// Measuring the forearm's IMU neutral pose (a still hold), then its range (a sweep).
    Pose {
        /// False: the neutral hold; true: the sweep.
        sweeping: bool,
        /// Seconds into this step.
        elapsed_s: f64,
        /// Attitudes of the hold (after its settling second).
        hold: Vec<Attitude>,
        /// Attitudes of the sweep.
        sweep: Vec<Attitude>,
    },
    /// The IMU neutral pose and range measured, with advice, waiting for accept or redo.
    PoseReview(Result<(ImuCalibration, Vec<String>), String>),
    /// Training.
    Training {
        /// Epochs finished.
        done: usize,
        /// Per finished epoch: the training windows' accuracy (0..1) and the mean loss.
        curve: Vec<(f64, f64)>,
        /// Console time training started.
        started_s: f64,
        /// The training (or recalibration) job whose progress and result this phase takes;
        /// any other job's are ignored.
        job: JobId,
    },
    /// The held-out report.
    Report {
        /// The outcome.
        outcome: Box<UserOutcome>,
        /// Gesture selected for "redo" (6 = all).
        selected: usize,
        /// Redo of every take asked, waiting for y (redo all) or n (keep them).
        confirm_all: bool,
    },
    /// A recalibration finished: its figures, waiting for accept.
    Recalibrated(Box<RecalResult>),
    /// An accepted recalibration being written on a worker (its job): the model goes into use
    /// when it is saved.
    Saving {
        /// The write's job.
        job: JobId,
        /// The profile's name.
        name: String,
    },
    /// Saved and in use: the profile's name, and what the save said when it was not a new
    /// profile (a recalibration's new version, or the bundled demo's, kept for this session only).
    Saved(String, Option<String>),
    /// Training or saving failed.
    Failed(String),
}

/// Repetitions of each gesture a full calibration starts with: 3 to train on, the last one
/// held out for the report. Three training takes is where the within-session curve on the
/// shared data flattens (docs/results.md → Within-session: LDA 93.3 → 96.6 % from 2 to 3 takes
/// and +2 points more at 4; the network 94.8 % at 2).
pub const FULL_DEFAULT_REPS: usize = 4;

/// How a new user is calibrated (chosen with ←/→ on the setup screen).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationMode {
    /// The full protocol: N takes of each gesture, a model trained from nothing, a report on
    /// the held-out takes.
    Full,
    /// One take of each gesture: the general model turned to the user by the waveOut take,
    /// then fine-tuned on the six takes for a few seconds.
    Quick,
    /// One waveOut take alone: the general model turned to the user, no training.
    SyncOnly,
}

impl CalibrationMode {
    /// The next mode (`forward`) or the previous one.
    pub fn cycle(self, forward: bool) -> CalibrationMode {
        use CalibrationMode::*;
        match (self, forward) {
            (Full, true) | (SyncOnly, false) => Quick,
            (Quick, true) | (Full, false) => SyncOnly,
            (SyncOnly, true) | (Quick, false) => Full,
        }
    }

    /// Its name on screen and in the saved profile's report.
    pub fn name(self) -> &'static str {
        match self {
            CalibrationMode::Full => "full",
            CalibrationMode::Quick => "quick",
            CalibrationMode::SyncOnly => "none",
        }
    }

    /// What it does, in a line.
    pub fn describe(self) -> &'static str {
        match self {
            CalibrationMode::Full => {
                "full: N takes of each gesture (1–3 min in all), then your own model trained"
            }
            CalibrationMode::Quick => {
                "quick: one take of each gesture; the general model, turned to you by the wave-out take, fine-tuned for a few seconds"
            }
            CalibrationMode::SyncOnly => {
                "none: one wave-out take; the general model turned to you, no training"
            }
        }
    }
}

/// What the calibration reads of the console (and the one part it changes in place: the
/// pipeline in use, when a recalibration is accepted).
pub struct Ctx<'a> {
    /// Console time, seconds.
    pub clock_s: f64,
    /// Where profiles are saved.
    pub profiles_dir: &'a Path,
    /// The profile in use's display name.
    pub profile_name: &'a str,
    /// The recognition pipeline in use (None: no profile).
    pub pipeline: Option<&'a LivePipeline>,
    /// The source has an IMU (then the IMU step runs).
    pub has_imu: bool,
    /// The helicopter command settings in use (the IMU dead band; saved with a new profile).
    pub heli_mapping: HeliMapping,
    /// The source's name, for the saved takes' headers.
    pub source_name: Option<&'a str>,
    /// The bundled demo excerpt when the demo profile is in use (its old takes).
    pub bundled_takes: Option<&'static [u8]>,
    /// The general model new users start from in the quick and none modes (None: not
    /// available, then only the full mode works).
    pub general: Option<&'a crate::profile::Profile>,
    /// The keymap in use: the keys the notices name.
    pub keymap: &'a Keymap,
}

/// The keys the screen's sentences name, from the keymap in use.
pub(crate) struct Keys<'a>(pub(crate) &'a Keymap);

impl Keys<'_> {
    /// `action`'s key on Calibrate as a sentence names it ("Enter", "←").
    pub(crate) fn of(&self, action: Action) -> String {
        named(self.0.key_for(Scope::Calibrate, action), Key::prose)
    }

    /// Its key as the keymap spells it ("left").
    pub(crate) fn spelled(&self, action: Action) -> String {
        named(self.0.key_for(Scope::Calibrate, action), |k| k.to_string())
    }

    /// `action`'s key on `scope`'s screen as a sentence names it.
    pub(crate) fn on(&self, scope: Scope, action: Action) -> String {
        named(self.0.key_for(scope, action), Key::prose)
    }

    /// Two keys as a sentence names them ("←/→").
    pub(crate) fn pair(&self, a: Action, b: Action) -> String {
        format!("{}/{}", self.of(a), self.of(b))
    }
}

/// A key's name, or a word saying none is bound.
pub(crate) fn named(key: Option<Key>, name: impl Fn(Key) -> String) -> String {
    key.map(name).unwrap_or_else(|| "(unbound)".into())
}

/// The calibration in progress.
pub struct Calibration {
    /// The user's name (the profile folder's name).
    pub name: String,
    /// Repetitions of each gesture.
    pub reps: usize,
    /// Accepted takes.
    pub takes: Vec<Take>,
    /// Where it is.
    pub phase: Phase,
    /// Training settings.
    pub hyper: Hyper,
    /// Recalibrating the profile in use (a few takes, a short fine-tune) instead of
    /// calibrating a new user.
    pub recalibrate: bool,
    /// The folder of the profile the recalibration is for (the one in use when it began): its
    /// result goes nowhere else.
    pub recal_dir: Option<std::path::PathBuf>,
    /// The IMU neutral pose and range accepted (None: not measured, or the source has none).
    pub imu: Option<ImuCalibration>,
    /// The IMU step is behind (accepted or skipped), so redone takes go straight to training.
    pub pose_done: bool,
    /// How a new user is calibrated (recalibration ignores it).
    pub mode: CalibrationMode,
}

impl Calibration {
    /// A fresh calibration with `hyper` for training.
    pub fn new(hyper: Hyper) -> Calibration {
        Calibration {
            name: String::new(),
            reps: FULL_DEFAULT_REPS,
            takes: Vec::new(),
            phase: Phase::Setup,
            hyper,
            recalibrate: false,
            recal_dir: None,
            imu: None,
            pose_done: false,
            mode: CalibrationMode::Full,
        }
    }

    /// The mode in effect: a recalibration is always of the profile in use.
    fn new_user_mode(&self) -> CalibrationMode {
        if self.recalibrate {
            CalibrationMode::Full
        } else {
            self.mode
        }
    }

    /// The gestures the protocol takes: every gesture, or the waveOut alone for a sync take.
    fn protocol_gestures(&self) -> &'static [Gesture] {
        if self.new_user_mode() == CalibrationMode::SyncOnly {
            &[Gesture::WaveOut]
        } else {
            &Gesture::ALL
        }
    }

    /// The next (gesture, repetition) still to record, in protocol order.
    pub fn next_needed(&self) -> Option<(Gesture, usize)> {
        for &g in self.protocol_gestures() {
            let have = self.takes.iter().filter(|t| t.gesture == g).count();
            if have < self.reps {
                return Some((g, have));
            }
        }
        None
    }

    /// Total takes of the protocol.
    pub fn total(&self) -> usize {
        self.reps * self.protocol_gestures().len()
    }

    /// The takes as an EPN user: the last repetition of each gesture held out as testing (when
    /// there are two or more), the rest training.
    pub fn as_epn_user(&self) -> EpnUser {
        let mut samples = Vec::new();
        for (i, t) in self.takes.iter().enumerate() {
            let split = if self.reps >= 2 && t.rep == self.reps - 1 {
                Split::Testing
            } else {
                Split::Training
            };
            samples.push(take_as_sample(t, &format!("idx_{}", i + 1), split));
        }
        EpnUser {
            path: format!("calibration of {}", self.name).into(),
            name: self.name.clone(),
            general_info: serde_json::Value::Null,
            user_info: serde_json::json!({ "name": self.name }),
            samples,
        }
    }

    /// Takes were made and are not in a saved profile yet (quitting asks first).
    pub fn unsaved(&self) -> bool {
        !self.takes.is_empty() && !matches!(self.phase, Phase::Saved(..) | Phase::Failed(_))
    }

    /// The text field (the user's name) is open: the Setup phase.
    pub fn typing(&self) -> bool {
        matches!(self.phase, Phase::Setup)
    }

    /// The keys the hint line shows for the phase, with a word each: only what the phase
    /// takes (while the name is typed, space and `?` are text, so neither STOP nor help). An
    /// empty word joins the key to the next one's (`left/right span`).
    pub fn hints(&self) -> Vec<(Action, &'static str)> {
        use Action::*;
        let always = [(Stop, "STOP")];
        let mut h: Vec<(Action, &'static str)> = match &self.phase {
            Phase::Setup => {
                let mut h = vec![(StartTake, "start")];
                if self.new_user_mode() == CalibrationMode::Full {
                    h.extend([(MoreReps, "reps+"), (FewerReps, "reps−")]);
                }
                if !self.recalibrate {
                    h.extend([(NudgeEarlier, ""), (NudgeLater, "mode")]);
                }
                h.push((
                    Recalibrate,
                    if self.recalibrate {
                        "new user"
                    } else {
                        "recalibrate"
                    },
                ));
                // The help key is text here: help is on the screen this key goes back to.
                h.push((Back, "back (help is there)"));
                return h;
            }
            Phase::Review(take) if take.span.is_some() => vec![
                (Accept, "accept"),
                (Redo, "redo"),
                (NudgeEarlier, ""),
                (NudgeLater, "span"),
                (SpanStartEarlier, ""),
                (SpanStartLater, "start"),
                (SpanEndEarlier, ""),
                (SpanEndLater, "end"),
            ],
            Phase::Review(take) if take.gesture != Gesture::NoGesture => vec![
                (Redo, "redo"),
                (SpanStartEarlier, ""),
                (SpanStartLater, ""),
                (SpanEndEarlier, ""),
                (SpanEndLater, "draw span"),
            ],
            Phase::Review(_) => vec![(Accept, "accept"), (Redo, "redo")],
            Phase::PoseReview(_) | Phase::Recalibrated(_) => {
                vec![(Accept, "accept"), (Redo, "redo")]
            }
            Phase::Saving { .. } => Vec::new(),
            Phase::Report {
                confirm_all: true, ..
            } => vec![(Accept, "redo all"), (Redo, "keep")],
            Phase::Report { .. } => vec![
                (Accept, "accept & save"),
                (Redo, "redo ▶"),
                (NudgeEarlier, ""),
                (NudgeLater, "choose"),
            ],
            Phase::Saved(..) | Phase::Failed(_) => vec![(StartTake, "new calibration")],
            Phase::Recording { .. } | Phase::Pose { .. } | Phase::Training { .. } => Vec::new(),
        };
        h.splice(0..0, always);
        h.push((Help, "help"));
        h
    }

    /// A typed character / backspace (None) on the Setup phase. A character a profile name
    /// cannot hold is not typed; the line to show the user says why (None: nothing to say).
    pub fn text(&mut self, c: Option<char>, keymap: &Keymap) -> Option<String> {
        if self.recalibrate {
            return None;
        }
        match c {
            Some(c) if (c.is_ascii_alphanumeric() || c == '-' || c == '_') => {
                if self.name.len() < 40 {
                    self.name.push(c);
                    None
                } else {
                    Some("a profile name has at most 40 characters".into())
                }
            }
            Some(' ') => Some(
                "a space can't be in a profile name (it names a folder): use - or _ (fred-lee)"
                    .into(),
            ),
            Some('?') => Some(format!(
                "'?' can't be in a profile name: for help, {} goes back to Operate, then {}",
                Keys(keymap).of(Action::Back),
                Keys(keymap).on(Scope::Operate, Action::Help)
            )),
            Some(c) => Some(format!(
                "'{c}' can't be in a profile name (letters, digits, - and _)"
            )),
            None => {
                self.name.pop();
                None
            }
        }
    }
}

fn notice(m: &str) -> Effect {
    Effect::Notice(m.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_refuses_what_a_folder_name_cannot_hold_and_says_what_to_type() {
        let mut c = Calibration::new(Hyper::default());
        for ch in "fred".chars() {
            assert_eq!(c.text(Some(ch), &Keymap::default_keymap()), None);
        }
        // A space is refused visibly, with the spelling to use instead.
        let said = c
            .text(Some(' '), &Keymap::default_keymap())
            .expect("refused");
        assert!(said.contains("use - or _"), "{said}");
        assert_eq!(c.name, "fred");
        assert!(c
            .text(Some('?'), &Keymap::default_keymap())
            .expect("refused")
            .contains("help"));
        assert_eq!(c.text(Some('-'), &Keymap::default_keymap()), None);
        assert_eq!(c.text(Some('l'), &Keymap::default_keymap()), None);
        assert_eq!(c.name, "fred-l");
    }
}
