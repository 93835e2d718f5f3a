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
//! `takes` is the pure analysis, `training` the worker and the profile writing, `view` the
//! drawing.

pub mod takes;
pub mod training;
pub mod view;

pub use takes::*;
pub use view::draw;

use super::action::Action;
use super::effect::{Change, Effect};
use super::job_result::{JobId, JobKind, JobResult, VersionFor, Worker};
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
                "full: N takes of each gesture, a model of your own trained (about 1–3 min)"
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
                // `?` is text here: the way to help is out of the field.
                h.push((
                    Back,
                    if self.recalibrate {
                        "back, then ? help"
                    } else {
                        "leaves the field, then ? help"
                    },
                ));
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
    pub fn text(&mut self, c: Option<char>) -> Option<String> {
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
            Some('?') => Some(
                "'?' can't be in a profile name: to get help, esc leaves the field, then ?".into(),
            ),
            Some(c) => Some(format!(
                "'{c}' can't be in a profile name (letters, digits, - and _)"
            )),
            None => {
                self.name.pop();
                None
            }
        }
    }

    /// One of the Calibrate screen's actions.
    pub fn update(&mut self, action: Action, ctx: Ctx<'_>) -> Vec<Effect> {
        let mut fx = Vec::new();
        let full = self.new_user_mode() == CalibrationMode::Full;
        match (&mut self.phase, action) {
            (Phase::Setup, Action::NudgeEarlier | Action::NudgeLater) if !self.recalibrate => {
                let mode = self.mode.cycle(action == Action::NudgeLater);
                if mode != CalibrationMode::Full && ctx.general.is_none() {
                    fx.push(notice(
                        "no general model in this build: only the full calibration works",
                    ));
                    return fx;
                }
                self.mode = mode;
                self.reps = if mode == CalibrationMode::Full {
                    FULL_DEFAULT_REPS
                } else {
                    1
                };
            }
            (Phase::Setup, Action::MoreReps | Action::FewerReps) if !full => {}
            (Phase::Setup, Action::MoreReps) => self.reps = (self.reps + 1).min(MAX_REPS),
            (Phase::Setup, Action::FewerReps) => {
                let min = if self.recalibrate { 1 } else { 2 };
                self.reps = self.reps.saturating_sub(1).max(min)
            }
            (Phase::Setup, Action::Recalibrate) => {
                if ctx.pipeline.is_none() {
                    fx.push(notice(
                        "no profile in use to recalibrate: pick one (o) or calibrate a new user",
                    ));
                    return fx;
                }
                let general_in_use = ctx
                    .pipeline
                    .as_ref()
                    .is_some_and(|p| p.profile.file.general.is_some());
                if general_in_use && !self.recalibrate {
                    fx.push(notice(
                        "the general model is everyone's: calibrate a new user from it (←/→ quick or none) instead of recalibrating it",
                    ));
                    return fx;
                }
                self.recalibrate = !self.recalibrate;
                self.recal_dir = ctx
                    .pipeline
                    .filter(|_| self.recalibrate)
                    .map(|p| p.profile.dir.clone());
                if self.recalibrate {
                    self.name = ctx.profile_name.to_string();
                    self.reps = 1;
                } else {
                    self.name.clear();
                    self.reps = if self.mode == CalibrationMode::Full {
                        FULL_DEFAULT_REPS
                    } else {
                        1
                    };
                }
            }
            (Phase::Setup, Action::StartTake) => {
                let name = safe_name(&self.name);
                if name.is_empty() {
                    fx.push(notice("name the user first (letters, digits, - or _)"));
                    return fx;
                }
                let taken = !self.recalibrate
                    && (name == "demo"
                        || ctx.profiles_dir.join(&name).join("profile.toml").exists());
                if taken {
                    fx.push(notice(&format!(
                        "a profile named {name} exists in {}: choose another name, or pick it (o) and recalibrate it (Tab)",
                        ctx.profiles_dir.display()
                    )));
                    return fx;
                }
                // A fresh line replaces whatever the name field said before.
                fx.push(notice(&format!(
                    "calibrating {name} ({}): {} take(s) of 5 s",
                    if self.recalibrate {
                        "recalibration"
                    } else {
                        self.mode.name()
                    },
                    self.total()
                )));
                self.name = name;
                self.begin_take(ctx, &mut fx);
            }
            // No span found (a replayed source's EMG does not follow the cues): a span key
            // draws one over the cue window, to move into place by hand.
            (
                Phase::Review(take),
                Action::NudgeEarlier
                | Action::NudgeLater
                | Action::SpanStartEarlier
                | Action::SpanStartLater
                | Action::SpanEndEarlier
                | Action::SpanEndLater,
            ) if take.span.is_none() && take.gesture != Gesture::NoGesture => {
                take.span = Some(cue_span(take.emg.len()));
                fx.push(notice(
                    "span drawn over the cue window: move it with ←/→ [ ] { }, then y accepts",
                ));
            }
            (Phase::Review(take), Action::NudgeEarlier | Action::NudgeLater) => {
                if let Some((a, b)) = take.span {
                    let n = take.emg.len();
                    let (a, b) = if action == Action::NudgeEarlier {
                        let d = a.min(NUDGE_POINTS);
                        (a - d, b - d)
                    } else {
                        let d = (n - b).min(NUDGE_POINTS);
                        (a + d, b + d)
                    };
                    take.span = Some((a, b));
                }
            }
            (
                Phase::Review(take),
                a @ (Action::SpanStartEarlier
                | Action::SpanStartLater
                | Action::SpanEndEarlier
                | Action::SpanEndLater),
            ) => {
                if let Some(span) = take.span {
                    let start = matches!(a, Action::SpanStartEarlier | Action::SpanStartLater);
                    let later = matches!(a, Action::SpanStartLater | Action::SpanEndLater);
                    take.span = Some(nudge_edge(span, take.emg.len(), start, later));
                }
            }
            (Phase::Review(_), Action::Accept) => {
                if let Phase::Review(take) = std::mem::replace(&mut self.phase, Phase::Setup) {
                    if take.gesture != Gesture::NoGesture && take.span.is_none() {
                        self.phase = Phase::Review(take);
                        fx.push(notice(
                            "this take has no gesture span: draw one ([ ] { } or ←/→) or redo it (n)",
                        ));
                        return fx;
                    }
                    self.takes.push(take);
                }
                if self.next_needed().is_some() {
                    self.begin_take(ctx, &mut fx);
                } else {
                    self.after_takes(ctx, &mut fx);
                }
            }
            (Phase::Review(_), Action::Redo) => self.begin_take(ctx, &mut fx),
            (Phase::PoseReview(result), Action::Accept) => {
                match result {
                    Ok((c, _)) => self.imu = Some(*c),
                    Err(_) => {
                        self.imu = None;
                        fx.push(notice("no IMU calibration: the IMU modes will take the first attitude as neutral"));
                    }
                }
                self.pose_done = true;
                self.start_training(ctx, &mut fx);
            }
            (Phase::PoseReview(_), Action::Redo) => self.begin_pose(&mut fx),
            // Asked to redo every take: y redoes them, anything else keeps them (as quitting
            // with unsaved work asks first).
            (
                Phase::Report {
                    confirm_all: confirm @ true,
                    ..
                },
                a,
            ) => {
                *confirm = false;
                if a == Action::Accept {
                    self.takes.clear();
                    self.begin_take(ctx, &mut fx);
                } else {
                    fx.push(notice("the takes are kept"));
                }
            }
            (Phase::Report { selected, .. }, Action::NudgeEarlier) => {
                *selected = (*selected + GESTURE_COUNT) % (GESTURE_COUNT + 1);
            }
            (Phase::Report { selected, .. }, Action::NudgeLater) => {
                *selected = (*selected + 1) % (GESTURE_COUNT + 1);
            }
            (
                Phase::Report {
                    selected,
                    confirm_all,
                    ..
                },
                Action::Redo,
            ) => {
                let sel = *selected;
                if sel >= GESTURE_COUNT {
                    *confirm_all = true;
                    return fx;
                } else if let Some(g) = Gesture::from_index(sel) {
                    self.takes.retain(|t| t.gesture != g);
                }
                self.begin_take(ctx, &mut fx);
            }
            (Phase::Report { .. }, Action::Accept) => self.save(ctx, &mut fx),
            (Phase::Recalibrated(_), Action::Accept) if !self.recalibrate => {
                self.save_from_general(ctx, &mut fx)
            }
            (Phase::Recalibrated(_), Action::Accept) => self.accept_recalibration(ctx, &mut fx),
            (Phase::Recalibrated(_), Action::Redo) => {
                self.takes.clear();
                self.begin_take(ctx, &mut fx);
            }
            (Phase::Saved(..) | Phase::Failed(_), Action::StartTake) => {
                let mode = self.mode;
                *self = Calibration::new(self.hyper);
                self.mode = mode;
                if mode != CalibrationMode::Full {
                    self.reps = 1;
                }
            }
            _ => {}
        }
        fx
    }

    /// The Calibrate screen left (Esc, another screen): a take or an IMU step in progress is
    /// dropped, so nothing records out of sight; the accepted takes and the name are kept, and
    /// the setup screen goes on from the next take.
    pub fn leave(&mut self) -> Vec<Effect> {
        if !matches!(self.phase, Phase::Recording { .. } | Phase::Pose { .. }) {
            return Vec::new();
        }
        let what = if matches!(self.phase, Phase::Pose { .. }) {
            "the IMU step"
        } else {
            "the take"
        };
        self.phase = Phase::Setup;
        vec![
            Effect::Cue(None),
            Effect::CueSweep(false),
            notice(&format!(
                "calibration paused: {what} in progress was dropped, {} take(s) kept; 2 then Enter goes on",
                self.takes.len()
            )),
        ]
    }

    /// A forearm attitude arriving (with every IMU sample): kept while the IMU step measures.
    pub fn on_attitude(&mut self, a: Attitude) {
        if let Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } = &mut self.phase
        {
            if *sweeping {
                sweep.push(a);
            } else if *elapsed_s >= HOLD_SETTLE_S {
                hold.push(a);
            }
        }
    }

    /// Time passing with the frames that arrived (every tick): a take records, the IMU step
    /// times its hold and sweep.
    pub fn on_frames(&mut self, frames: &[TimedFrame], dt_s: f64, ctx: Ctx<'_>) -> Vec<Effect> {
        let mut fx = Vec::new();
        let Phase::Recording {
            gesture,
            elapsed_s,
            emg,
            rep,
        } = &mut self.phase
        else {
            self.advance_pose(dt_s, &ctx, &mut fx);
            return fx;
        };
        let before = *elapsed_s;
        *elapsed_s += dt_s;
        for f in frames {
            if emg.len() < TAKE_POINTS {
                emg.push(f.frame.emg);
            }
        }
        // Cue the practice armband at the cue's start and end.
        if before < LEAD_IN_S && *elapsed_s >= LEAD_IN_S {
            fx.push(Effect::Cue(Some(*gesture)));
        }
        if before < LEAD_IN_S + CUE_S && *elapsed_s >= LEAD_IN_S + CUE_S {
            fx.push(Effect::Cue(None));
        }
        if emg.len() >= TAKE_POINTS || *elapsed_s >= TAKE_S + 1.0 {
            let (g, r) = (*gesture, *rep);
            let emg = std::mem::take(emg);
            self.phase = Phase::Review(finish_take(g, r, emg));
        }
        fx
    }

    fn begin_take(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Some((gesture, rep)) = self.next_needed() else {
            self.after_takes(ctx, fx);
            return;
        };
        self.phase = Phase::Recording {
            gesture,
            rep,
            elapsed_s: 0.0,
            emg: Vec::with_capacity(TAKE_POINTS),
        };
        fx.push(Effect::Cue(None));
    }

    /// Every take is in: the IMU step when the source has an IMU and it is not behind yet, then
    /// training.
    fn after_takes(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        if !self.pose_done && ctx.has_imu {
            self.begin_pose(fx);
            return;
        }
        if !self.pose_done {
            self.pose_done = true;
            fx.push(notice(
                "this source has no IMU: the IMU neutral pose and range are skipped",
            ));
        }
        self.start_training(ctx, fx);
    }

    fn begin_pose(&mut self, fx: &mut Vec<Effect>) {
        self.phase = Phase::Pose {
            sweeping: false,
            elapsed_s: 0.0,
            hold: Vec::new(),
            sweep: Vec::new(),
        };
        fx.push(Effect::Cue(None));
        fx.push(Effect::CueSweep(false));
    }

    fn advance_pose(&mut self, dt_s: f64, ctx: &Ctx<'_>, fx: &mut Vec<Effect>) {
        let min_reach = ctx.heli_mapping.imu_dead_band_deg + MIN_REACH_BEYOND_DEAD_BAND_DEG;
        let Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } = &mut self.phase
        else {
            return;
        };
        *elapsed_s += dt_s;
        if !*sweeping && *elapsed_s >= HOLD_SETTLE_S + HOLD_S {
            *sweeping = true;
            *elapsed_s = 0.0;
            fx.push(Effect::CueSweep(true));
        } else if *sweeping && *elapsed_s >= SWEEP_S {
            let result =
                ImuCalibration::from_poses(hold, sweep, min_reach).map_err(|e| e.to_string());
            self.phase = Phase::PoseReview(result);
            fx.push(Effect::CueSweep(false));
        }
    }

    fn start_training(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        if self.recalibrate {
            self.start_recalibration(ctx, fx);
            return;
        }
        if self.mode != CalibrationMode::Full {
            self.start_from_general(ctx, fx);
            return;
        }
        let job = JobId::next();
        let worker = training::training_worker(self.as_epn_user(), self.hyper, job);
        self.launch(job, worker, &ctx, fx);
    }

    /// Show the Training phase, waiting for `job`, and ask the App to run its `worker`.
    fn launch(&mut self, job: JobId, worker: Worker, ctx: &Ctx<'_>, fx: &mut Vec<Effect>) {
        self.phase = Phase::Training {
            done: 0,
            curve: Vec::new(),
            started_s: ctx.clock_s,
            job,
        };
        fx.push(Effect::Start(Box::new(worker)));
    }

    /// A training or recalibration worker's progress or result (from the App's jobs channel):
    /// taken only while the Training phase waits for that job, ignored otherwise (the
    /// calibration moved on, or the job is not this calibration's).
    pub fn on_job_result(&mut self, result: JobResult) -> Vec<Effect> {
        if let Phase::Saving { job: waiting, name } = &self.phase {
            let (job, fx) = match result {
                JobResult::ModelVersion { job, outcome, .. } => (
                    job,
                    outcome.map(|(update, message)| {
                        (
                            Some(message.clone()),
                            vec![Effect::UseModel(update), notice(&message)],
                        )
                    }),
                ),
                JobResult::ProfileWritten { job, outcome } => (
                    job,
                    outcome.map(|(name, pipeline)| {
                        (None, vec![Effect::UseProfile { name, pipeline }])
                    }),
                ),
                _ => return Vec::new(),
            };
            if job != *waiting {
                return Vec::new();
            }
            return match fx {
                Ok((said, fx)) => {
                    self.phase = Phase::Saved(name.clone(), said);
                    fx
                }
                Err(e) => {
                    self.phase = Phase::Failed(format!("not saved: {e}"));
                    Vec::new()
                }
            };
        }
        let Phase::Training {
            done,
            curve,
            job: waiting,
            ..
        } = &mut self.phase
        else {
            return Vec::new();
        };
        match result {
            JobResult::TrainingProgress { job, epoch } if job == *waiting => {
                *done = epoch.epoch;
                curve.push((epoch.window_accuracy, epoch.loss));
            }
            JobResult::TrainingDone { job, outcome } if job == *waiting => {
                self.phase = match outcome {
                    Ok(outcome) => Phase::Report {
                        outcome,
                        selected: GESTURE_COUNT,
                        confirm_all: false,
                    },
                    Err(e) => Phase::Failed(format!("training failed: {e}")),
                };
            }
            JobResult::RecalibrationDone { job, result } if job == *waiting => {
                self.phase = match result {
                    Ok(res) => Phase::Recalibrated(res),
                    Err(e) => Phase::Failed(format!("recalibration failed: {e}")),
                };
            }
            _ => {}
        }
        Vec::new()
    }

    /// The report accepted: the profile and its takes are written (on a worker) and put in
    /// use when they are.
    fn save(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Report { outcome, .. } = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let (name, dir) = self.profile_dir(&ctx);
        let new = self.new_profile(&name, self.hyper, &ctx);
        self.write_profile(name, fx, move || {
            training::save_profile(&dir, &new, &outcome)
        });
    }

    /// The new profile's name and folder.
    fn profile_dir(&self, ctx: &Ctx<'_>) -> (String, std::path::PathBuf) {
        (self.name.clone(), ctx.profiles_dir.join(&self.name))
    }

    /// What an accepted calibration saves, trained with `hyper` (its takes copied: the
    /// worker writes them while the screen goes on).
    fn new_profile(&self, name: &str, hyper: Hyper, ctx: &Ctx<'_>) -> training::NewProfile {
        training::NewProfile {
            name: name.to_string(),
            takes: self.takes.clone(),
            reps: self.reps,
            imu: self.imu,
            hyper,
            heli: ctx.heli_mapping,
            source_name: ctx.source_name.map(str::to_string),
        }
    }

    /// Writes a new profile on a worker (`write`: the files, returning the profile as saved);
    /// the calibration waits in [`Phase::Saving`] and puts it in use when it is written.
    fn write_profile(
        &mut self,
        name: String,
        fx: &mut Vec<Effect>,
        write: impl FnOnce() -> Result<crate::profile::Profile, String> + Send + 'static,
    ) {
        let job = JobId::next();
        self.phase = Phase::Saving {
            job,
            name: name.clone(),
        };
        fx.push(Effect::Start(Box::new(Worker {
            kind: JobKind::ModelVersion,
            work: Box::new(move |_| JobResult::ProfileWritten {
                job,
                outcome: write().and_then(|profile| {
                    LivePipeline::new(profile)
                        .map(|pl| (name, Box::new(pl)))
                        .map_err(|e| format!("saved, but not usable here: {e}"))
                }),
            }),
            failed: JobResult::ProfileWritten {
                job,
                outcome: Err("the saving worker stopped (a bug: see the log)".into()),
            },
        })));
    }

    fn start_recalibration(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Some(pl) = ctx.pipeline else {
            self.phase = Phase::Failed("no profile in use to recalibrate".into());
            return;
        };
        if let Some(why) = self.other_profile(pl) {
            self.phase = Phase::Failed(why);
            return;
        }
        let work = recalibrate::job(pl, self.samples("new"), ctx.bundled_takes);
        self.launch_adaptation(work, "recalibration", ctx, fx);
    }

    /// Why the recalibration cannot go to the profile in use `pl`: another profile came into
    /// use since it began (its takes are for that one). None: the same profile.
    fn other_profile(&self, pl: &LivePipeline) -> Option<String> {
        let dir = self.recal_dir.as_ref()?;
        (&pl.profile.dir != dir).then(|| {
            format!(
                "these takes are for {}, and another profile is in use now: pick {} again (o) to recalibrate it",
                self.name, self.name
            )
        })
    }

    /// Drops the takes and starts again from the setup (the operator chose to lose them).
    pub fn discard(&mut self) {
        let (mode, hyper) = (self.mode, self.hyper);
        *self = Calibration::new(hyper);
        self.mode = mode;
        if mode != CalibrationMode::Full {
            self.reps = 1;
        }
    }

    /// The accepted takes as training samples, ids `PREFIX_N`.
    fn samples(&self, prefix: &str) -> Vec<EpnSample> {
        self.takes
            .iter()
            .enumerate()
            .map(|(i, t)| take_as_sample(t, &format!("{prefix}_{}", i + 1), Split::Training))
            .collect()
    }

    /// Runs an adaptation `work` (a recalibration, or a new user's from the general model) on a
    /// worker, its result awaited in the Training phase; `what` names it in failures.
    fn launch_adaptation(
        &mut self,
        work: Result<impl FnOnce() -> Result<Box<RecalResult>, String> + Send + 'static, String>,
        what: &str,
        ctx: Ctx<'_>,
        fx: &mut Vec<Effect>,
    ) {
        let work = match work {
            Ok(w) => w,
            Err(e) => {
                self.phase = Phase::Failed(format!("{what} failed: {e}"));
                return;
            }
        };
        let job = JobId::next();
        let worker = Worker {
            kind: JobKind::Recalibration,
            work: Box::new(move |_| JobResult::RecalibrationDone {
                job,
                result: work(),
            }),
            failed: JobResult::RecalibrationDone {
                job,
                result: Err(format!("the {what} worker stopped (a bug: see the log)")),
            },
        };
        self.launch(job, worker, &ctx, fx);
    }

    /// Quick and none: the general model turned to this user by the waveOut take (and, quick,
    /// fine-tuned on the takes), on a worker; its result waits in the Recalibrated phase.
    fn start_from_general(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Some(general) = ctx.general else {
            self.phase = Phase::Failed("no general model in this build".into());
            return;
        };
        let fine_tune = self.mode == CalibrationMode::Quick;
        let work =
            recalibrate::adaptation_job(general, self.samples("idx"), Vec::new, fine_tune, true);
        self.launch_adaptation(work, "calibration", ctx, fx);
    }

    /// Quick and none accepted: a new profile (the general model's settings and this user's
    /// weights, turn, takes and command settings) is written and put in use.
    fn save_from_general(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Recalibrated(res) = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let Some(general) = ctx.general else {
            self.phase = Phase::Failed("not saved: no general model in this build".into());
            return;
        };
        let (name, dir) = self.profile_dir(&ctx);
        let new = self.new_profile(&name, general.file.training, &ctx);
        // Handles on the general model's weights (nothing writes to them) for the worker.
        let general = crate::profile::Profile {
            dir: general.dir.clone(),
            file: general.file.clone(),
            net: general.net.clone(),
            varmap: general.varmap.clone(),
        };
        let mode = self.mode;
        self.write_profile(name, fx, move || {
            training::save_from_general(&dir, &new, &general, &res, mode)
        });
    }

    fn accept_recalibration(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Recalibrated(res) = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let Some(pl) = ctx.pipeline else { return };
        if let Some(why) = self.other_profile(pl) {
            self.phase = Phase::Failed(format!("not saved: {why}"));
            return;
        }
        fx.push(Effect::Interlock(Change::Profile));
        fx.push(Effect::ForgetFeedbackLearning);
        let name = ctx.profile_name.to_string();
        let bundled = ctx.bundled_takes.is_some();
        let new = self.new_profile(&name, self.hyper, &ctx);
        let work = recalibrate::accept_job(&res, pl, self.imu, new, bundled);
        let job = JobId::next();
        self.phase = Phase::Saving { job, name };
        fx.push(Effect::Start(Box::new(Worker {
            kind: JobKind::ModelVersion,
            work: Box::new(move |_| JobResult::ModelVersion {
                job,
                from: VersionFor::Calibration,
                outcome: work(),
            }),
            failed: JobResult::ModelVersion {
                job,
                from: VersionFor::Calibration,
                outcome: Err("the saving worker stopped (a bug: see the log)".into()),
            },
        })));
        self.recalibrate = false;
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
            assert_eq!(c.text(Some(ch)), None);
        }
        // A space is refused visibly, with the spelling to use instead.
        let said = c.text(Some(' ')).expect("refused");
        assert!(said.contains("use - or _"), "{said}");
        assert_eq!(c.name, "fred");
        assert!(c.text(Some('?')).expect("refused").contains("help"));
        assert_eq!(c.text(Some('-')), None);
        assert_eq!(c.text(Some('l')), None);
        assert_eq!(c.name, "fred-l");
    }
}
