//! Calibrate a new user on site: name, a guided protocol of N repetitions of each gesture (5 s
//! takes: 1 s relax lead-in, a 3 s cue, 1 s relax), each take's gesture span found from the cue
//! window refined by the EMG energy onset/offset and shown for the operator to accept or nudge,
//! quality advice; the forearm's IMU neutral pose (a still hold) and comfortable range (a
//! sweep) for the IMU modes, when the source has an IMU; then training (in the background, with
//! progress) and a report on held-out takes; accepted, the profile is saved with its
//! calibration recordings and put in use.

use super::app::App;
use crate::control::{Attitude, ImuCalibration};
use crate::gesture::{Gesture, GESTURE_COUNT};
use crate::hgr::{self, Hyper, TimePoint, UserOutcome};
use crate::session::{EpnSample, EpnUser, Split};
use crate::signal::{ImuSample, EMG_CHANNELS};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Gauge, Paragraph, Sparkline};
use ratatui::Frame;
use std::sync::mpsc;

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
        emg: Vec<[f32; EMG_CHANNELS]>,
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
        /// Window accuracy per finished epoch.
        curve: Vec<f64>,
        /// Console time training started.
        started_s: f64,
        /// Progress and the result from the training thread.
        rx: mpsc::Receiver<TrainMsg>,
    },
    /// The held-out report.
    Report {
        /// The outcome.
        outcome: Box<UserOutcome>,
        /// Gesture selected for "redo" (6 = all).
        selected: usize,
    },
    /// A recalibration finished: its figures, waiting for accept.
    Recalibrated(Box<RecalResult>),
    /// Saved and in use.
    Saved(String),
    /// Training or saving failed.
    Failed(String),
}

/// Messages from the training thread.
pub enum TrainMsg {
    /// An epoch finished.
    Epoch(hgr::EpochStats),
    /// Training finished.
    Done(Result<Box<UserOutcome>, String>),
    /// A recalibration finished.
    Recalibrated(Result<Box<RecalResult>, String>),
}

/// What a recalibration produced.
pub struct RecalResult {
    /// The adapted weights (the profile in use is untouched until accepted).
    pub varmap: candle_nn::VarMap,
    /// The rotation the waveOut take shows. When clear ([`hgr::adapt::RotationEstimate::is_clear`])
    /// it was applied to the takes before the fine-tune, and accepting applies it to the frames:
    /// the network stays in its calibration's frame of pods.
    pub rotation: Option<hgr::adapt::RotationEstimate>,
    /// Why there is no rotation, when there is none.
    pub rotation_note: Option<String>,
    /// Window accuracy on the new takes before and after (the takes it trained on, so this
    /// shows it learned them, not how it generalises).
    pub before: f64,
    /// After.
    pub after: f64,
    /// Seconds it took.
    pub secs: f64,
    /// Old calibration takes replayed.
    pub replayed: usize,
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
    /// The IMU neutral pose and range accepted (None: not measured, or the source has none).
    pub imu: Option<ImuCalibration>,
    /// The IMU step is behind (accepted or skipped), so redone takes go straight to training.
    pub pose_done: bool,
}

impl Calibration {
    /// A fresh calibration with `hyper` for training.
    pub fn new(hyper: Hyper) -> Calibration {
        Calibration {
            name: String::new(),
            reps: 5,
            takes: Vec::new(),
            phase: Phase::Setup,
            hyper,
            recalibrate: false,
            imu: None,
            pose_done: false,
        }
    }

    /// The next (gesture, repetition) still to record, in protocol order.
    pub fn next_needed(&self) -> Option<(Gesture, usize)> {
        for g in Gesture::ALL {
            let have = self.takes.iter().filter(|t| t.gesture == g).count();
            if have < self.reps {
                return Some((g, have));
            }
        }
        None
    }

    /// Total takes of the protocol.
    pub fn total(&self) -> usize {
        self.reps * GESTURE_COUNT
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

fn source_line(app: &App) -> &'static str {
    match (&app.live, &app.player, &app.synthetic) {
        (Some(_), _, _) => "Source: the live armband.",
        (None, _, Some(_)) => {
            "Source: synthetic practice armband (no real EMG: for learning the flow)."
        }
        (None, Some(_), _) => "Source: a replayed session (its EMG does not follow the cues).",
        _ => "Source: none.",
    }
}

fn safe_name(s: &str) -> String {
    s.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
        .take(40)
        .collect()
}

impl App {
    /// Takes were made and are not in a saved profile yet (quitting asks first).
    pub fn calibration_unsaved(&self) -> bool {
        !self.calibration.takes.is_empty()
            && !matches!(self.calibration.phase, Phase::Saved(_) | Phase::Failed(_))
    }

    /// The calibration's text field is taking keys (the Setup phase).
    pub fn calibrate_typing(&self) -> bool {
        self.screen == super::app::Screen::Calibrate
            && matches!(self.calibration.phase, Phase::Setup)
    }

    /// A typed character / backspace on the Setup phase.
    pub(crate) fn calibrate_text(&mut self, c: Option<char>) {
        if self.calibration.recalibrate {
            return;
        }
        match c {
            Some(c) if (c.is_ascii_alphanumeric() || c == '-' || c == '_') => {
                if self.calibration.name.len() < 40 {
                    self.calibration.name.push(c);
                }
            }
            Some(_) => {}
            None => {
                self.calibration.name.pop();
            }
        }
    }

    pub(crate) fn calibrate_key_action(&mut self, action: super::Action) {
        use super::Action;
        let cal = &mut self.calibration;
        match (&mut cal.phase, action) {
            (Phase::Setup, Action::MoreReps) => cal.reps = (cal.reps + 1).min(MAX_REPS),
            (Phase::Setup, Action::FewerReps) => {
                let min = if cal.recalibrate { 1 } else { 2 };
                cal.reps = cal.reps.saturating_sub(1).max(min)
            }
            (Phase::Setup, Action::Recalibrate) => {
                if self.pipeline.is_none() {
                    self.say_msg(
                        "no profile in use to recalibrate: pick one (o) or calibrate a new user",
                    );
                    return;
                }
                cal.recalibrate = !cal.recalibrate;
                if cal.recalibrate {
                    cal.name = self.profile_name.clone();
                    cal.reps = 1;
                } else {
                    cal.name.clear();
                    cal.reps = 5;
                }
            }
            (Phase::Setup, Action::StartTake) => {
                let name = safe_name(&cal.name);
                if name.is_empty() {
                    self.say_msg("name the user first (letters, digits, - or _)");
                    return;
                }
                let taken = !cal.recalibrate
                    && (name == "demo"
                        || self
                            .config
                            .profiles_dir
                            .join(&name)
                            .join("profile.toml")
                            .exists());
                if taken {
                    let msg = format!(
                        "a profile named {name} exists in {}: choose another name, or pick it (o) and recalibrate it (Tab)",
                        self.config.profiles_dir.display()
                    );
                    self.say_msg(&msg);
                    return;
                }
                cal.name = name;
                self.begin_take();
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
            (Phase::Review(_), Action::Accept) => {
                if let Phase::Review(take) = std::mem::replace(&mut cal.phase, Phase::Setup) {
                    if take.gesture != Gesture::NoGesture && take.span.is_none() {
                        cal.phase = Phase::Review(take);
                        self.say_msg("this take has no gesture span: redo it (n)");
                        return;
                    }
                    cal.takes.push(take);
                }
                if self.calibration.next_needed().is_some() {
                    self.begin_take();
                } else {
                    self.after_takes();
                }
            }
            (Phase::Review(_), Action::Redo) => self.begin_take(),
            (Phase::PoseReview(result), Action::Accept) => {
                match result {
                    Ok((c, _)) => cal.imu = Some(*c),
                    Err(_) => {
                        cal.imu = None;
                        self.say_msg("no IMU calibration: the IMU modes will take the first attitude as neutral");
                    }
                }
                self.calibration.pose_done = true;
                self.start_training();
            }
            (Phase::PoseReview(_), Action::Redo) => self.begin_pose(),
            (Phase::Report { selected, .. }, Action::NudgeEarlier) => {
                *selected = (*selected + GESTURE_COUNT) % (GESTURE_COUNT + 1);
            }
            (Phase::Report { selected, .. }, Action::NudgeLater) => {
                *selected = (*selected + 1) % (GESTURE_COUNT + 1);
            }
            (Phase::Report { selected, .. }, Action::Redo) => {
                let sel = *selected;
                if sel >= GESTURE_COUNT {
                    cal.takes.clear();
                } else if let Some(g) = Gesture::from_index(sel) {
                    cal.takes.retain(|t| t.gesture != g);
                }
                self.begin_take();
            }
            (Phase::Report { .. }, Action::Accept) => self.save_calibration(),
            (Phase::Recalibrated(_), Action::Accept) => self.accept_recalibration(),
            (Phase::Recalibrated(_), Action::Redo) => {
                cal.takes.clear();
                self.begin_take();
            }
            (Phase::Saved(_) | Phase::Failed(_), Action::StartTake) => {
                let hyper = cal.hyper;
                self.calibration = Calibration::new(hyper);
            }
            _ => {}
        }
    }

    fn say_msg(&mut self, m: &str) {
        self.message = Some((self.clock_s, m.to_string()));
    }

    fn begin_take(&mut self) {
        let Some((gesture, rep)) = self.calibration.next_needed() else {
            self.after_takes();
            return;
        };
        self.calibration.phase = Phase::Recording {
            gesture,
            rep,
            elapsed_s: 0.0,
            emg: Vec::with_capacity(TAKE_POINTS),
        };
        if let Some(s) = &mut self.synthetic {
            s.cue(None);
        }
    }

    /// Every take is in: the IMU step when the source has an IMU and it is not behind yet, then
    /// training.
    fn after_takes(&mut self) {
        let has_imu = self.source().is_some_and(|s| s.has_imu());
        if !self.calibration.pose_done && has_imu {
            self.begin_pose();
            return;
        }
        if !self.calibration.pose_done {
            self.calibration.pose_done = true;
            self.say_msg("this source has no IMU: the IMU neutral pose and range are skipped");
        }
        self.start_training();
    }

    fn begin_pose(&mut self) {
        self.calibration.phase = Phase::Pose {
            sweeping: false,
            elapsed_s: 0.0,
            hold: Vec::new(),
            sweep: Vec::new(),
        };
        if let Some(s) = &mut self.synthetic {
            s.cue(None);
            s.cue_sweep(false);
        }
    }

    /// A forearm attitude arriving (called by `advance` with every IMU sample): kept while the
    /// IMU step measures.
    pub(crate) fn calibrate_attitude(&mut self, a: Attitude) {
        if let Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } = &mut self.calibration.phase
        {
            if *sweeping {
                sweep.push(a);
            } else if *elapsed_s >= HOLD_SETTLE_S {
                hold.push(a);
            }
        }
    }

    fn advance_pose(&mut self, dt_s: f64) {
        let min_reach = self.commander.mapping.mapper.mapping.imu_dead_band_deg
            + MIN_REACH_BEYOND_DEAD_BAND_DEG;
        let Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } = &mut self.calibration.phase
        else {
            return;
        };
        *elapsed_s += dt_s;
        if !*sweeping && *elapsed_s >= HOLD_SETTLE_S + HOLD_S {
            *sweeping = true;
            *elapsed_s = 0.0;
            if let Some(s) = &mut self.synthetic {
                s.cue_sweep(true);
            }
        } else if *sweeping && *elapsed_s >= SWEEP_S {
            let result =
                ImuCalibration::from_poses(hold, sweep, min_reach).map_err(|e| e.to_string());
            self.calibration.phase = Phase::PoseReview(result);
            if let Some(s) = &mut self.synthetic {
                s.cue_sweep(false);
            }
        }
    }

    /// Frames arriving while a take records (called by `advance` with every frame).
    pub(crate) fn calibrate_frames(&mut self, frames: &[crate::session::TimedFrame], dt_s: f64) {
        let Phase::Recording {
            gesture,
            elapsed_s,
            emg,
            rep,
        } = &mut self.calibration.phase
        else {
            self.advance_pose(dt_s);
            self.poll_training();
            return;
        };
        let before = *elapsed_s;
        *elapsed_s += dt_s;
        for f in frames {
            if emg.len() < TAKE_POINTS {
                emg.push(f.frame.emg);
            }
        }
        // Cue the practice armband at the cue's start and end.
        if let Some(s) = &mut self.synthetic {
            if before < LEAD_IN_S && *elapsed_s >= LEAD_IN_S {
                s.cue(Some(*gesture));
            }
            if before < LEAD_IN_S + CUE_S && *elapsed_s >= LEAD_IN_S + CUE_S {
                s.cue(None);
            }
        }
        if emg.len() >= TAKE_POINTS || *elapsed_s >= TAKE_S + 1.0 {
            let (g, r) = (*gesture, *rep);
            let emg = std::mem::take(emg);
            let (span, mut advice, energy) = analyse_take(g, &emg);
            if emg.len() < TAKE_POINTS * 9 / 10 {
                advice.push(format!(
                    "only {} of {TAKE_POINTS} points arrived: check the armband's link",
                    emg.len()
                ));
            }
            self.calibration.phase = Phase::Review(Take {
                gesture: g,
                rep: r,
                emg,
                span,
                advice,
                energy,
            });
        }
    }

    fn start_training(&mut self) {
        if self.calibration.recalibrate {
            self.start_recalibration();
            return;
        }
        let user = self.calibration.as_epn_user();
        let hyper = self.calibration.hyper;
        let (tx, rx) = mpsc::channel();
        let job = move || {
            let progress_tx = tx.clone();
            let r = hgr::train_and_score(&user, &hyper, TimePoint::First, |s| {
                let _ = progress_tx.send(TrainMsg::Epoch(*s));
            })
            .map(Box::new)
            .map_err(|e| e.to_string());
            let _ = tx.send(TrainMsg::Done(r));
        };
        self.launch_training(rx, job);
    }

    /// Show the Training phase and run `job` (its messages arrive on `rx`): in a thread, or in
    /// place in scripts so the same script gives the same screens.
    fn launch_training(
        &mut self,
        rx: mpsc::Receiver<TrainMsg>,
        job: impl FnOnce() + Send + 'static,
    ) {
        self.calibration.phase = Phase::Training {
            done: 0,
            curve: Vec::new(),
            started_s: self.clock_s,
            rx,
        };
        if self.config.deterministic {
            job();
        } else {
            std::thread::spawn(job);
        }
        self.poll_training();
    }

    fn poll_training(&mut self) {
        let Phase::Training {
            done, curve, rx, ..
        } = &mut self.calibration.phase
        else {
            return;
        };
        let mut finished = None;
        while let Ok(m) = rx.try_recv() {
            match m {
                TrainMsg::Epoch(s) => {
                    *done = s.epoch;
                    curve.push(s.window_accuracy);
                }
                TrainMsg::Done(r) => finished = Some(r),
                TrainMsg::Recalibrated(r) => {
                    self.calibration.phase = match r {
                        Ok(res) => Phase::Recalibrated(res),
                        Err(e) => Phase::Failed(format!("recalibration failed: {e}")),
                    };
                    return;
                }
            }
        }
        match finished {
            Some(Ok(outcome)) => {
                self.calibration.phase = Phase::Report {
                    outcome,
                    selected: GESTURE_COUNT,
                }
            }
            Some(Err(e)) => self.calibration.phase = Phase::Failed(format!("training failed: {e}")),
            None => {}
        }
    }

    fn save_calibration(&mut self) {
        let Phase::Report { outcome, .. } =
            std::mem::replace(&mut self.calibration.phase, Phase::Setup)
        else {
            return;
        };
        let name = self.calibration.name.clone();
        let dir = self.config.profiles_dir.join(&name);
        let file = crate::profile::ProfileFile {
            heli: Some(self.commander.mapping.mapper.mapping),
            ur5: Some(crate::control::ur5::Ur5Mapping::default()),
            imu: self.calibration.imu,
            ..crate::profile::ProfileFile::trained(
                &name,
                "calibration/ (recorded in the console)".into(),
                crate::signal::ChannelSet::Emg,
                outcome.trained.net.config(),
                self.calibration.hyper,
                self.sync_reference(),
            )
        };
        let report = serde_json::json!({
            "user": name,
            "held_out": outcome.score,
            "train_seconds": outcome.train_s,
            "curve": outcome.trained.curve,
            "takes": self.calibration.takes.len(),
            "repetitions": self.calibration.reps,
        });
        let saved = crate::profile::Profile::save(&dir, &file, &outcome.trained.varmap, &report)
            .map_err(|e| e.to_string())
            .and_then(|()| self.save_takes(&dir.join("calibration")));
        match saved {
            Ok(()) => {
                let profile = crate::profile::Profile {
                    dir: dir.clone(),
                    file,
                    net: outcome.trained.net.clone(),
                    varmap: outcome.trained.varmap.clone(),
                };
                match crate::runtime::LivePipeline::new(profile) {
                    Ok(p) => {
                        self.use_profile_settings(&p.profile.file);
                        self.forget_feedback_learning();
                        self.pipeline = Some(p);
                        self.profile_name = name.clone();
                    }
                    Err(e) => self.say_msg(&format!("saved, but not usable here: {e}")),
                }
                self.calibration.phase = Phase::Saved(name);
            }
            Err(e) => {
                self.calibration.phase = Phase::Failed(format!("not saved: {e}"));
            }
        }
    }

    fn start_recalibration(&mut self) {
        let Some(pl) = &self.pipeline else {
            self.calibration.phase = Phase::Failed("no profile in use to recalibrate".into());
            return;
        };
        let samples: Vec<EpnSample> = self
            .calibration
            .takes
            .iter()
            .enumerate()
            .map(|(i, t)| take_as_sample(t, &format!("new_{}", i + 1), Split::Training))
            .collect();
        let reference = pl.profile.file.sync.clone();
        let featurizer = pl.profile.file.featurizer.featurizer();
        let (net, varmap) = match hgr::day::clone_model(&pl.profile.net, &pl.profile.varmap) {
            Ok(m) => m,
            Err(e) => {
                self.calibration.phase = Phase::Failed(format!("recalibration failed: {e}"));
                return;
            }
        };
        let hyper = pl.profile.file.training;
        let old_samples =
            super::adapt::calibration_samples(&pl.profile.dir, self.profile_is_bundled())
                .unwrap_or_default();
        let (tx, rx) = mpsc::channel();
        let job = move || {
            let started = std::time::Instant::now();
            let r = (|| -> Result<Box<RecalResult>, String> {
                use hgr::adapt::{estimate_rotation, take_pattern};
                let (rotation, rotation_note) = match (
                    &reference,
                    samples.iter().find(|s| s.gesture == Some(Gesture::WaveOut)),
                ) {
                    (Some(r), Some(s)) => {
                        match take_pattern(&s.id, &s.emg, s.ground_truth.as_deref(), r.gesture)
                            .and_then(|p| estimate_rotation(r, &[p], false))
                        {
                            Ok(e) => (Some(e), None),
                            Err(e) => (None, Some(e.to_string())),
                        }
                    }
                    (None, _) => (
                        None,
                        Some("the profile has no sync reference: rotation not corrected".into()),
                    ),
                    (Some(_), None) => {
                        (None, Some("no waveOut take: rotation not corrected".into()))
                    }
                };
                // A clear turn is taken out of the takes first (as the sync take would), so the
                // fine-tune only learns what the turn does not explain (measured on the shared
                // data: README → Adaptation); the old takes are in the calibration's frame.
                let turn = rotation
                    .filter(hgr::adapt::RotationEstimate::is_clear)
                    .map_or(hgr::adapt::Rotation::IDENTITY, |e| e.rotation);
                let mut f =
                    crate::signal::Featurizer::new(featurizer).map_err(|e| e.to_string())?;
                let new: Vec<hgr::Episode> = samples
                    .iter()
                    .map(|s| turn.apply_sample(s))
                    .filter_map(|s| hgr::Episode::from_sample(&s, &mut f))
                    .collect();
                let old: Vec<hgr::Episode> = old_samples
                    .iter()
                    .filter_map(|s| hgr::Episode::from_sample(s, &mut f))
                    .collect();
                let before = hgr::day::window_accuracy(&net, &new).map_err(|e| e.to_string())?;
                hgr::adapt::recalibrate(
                    &net,
                    &varmap,
                    &hyper,
                    &new,
                    &old,
                    &Default::default(),
                    |_| {},
                )
                .map_err(|e| e.to_string())?;
                let after = hgr::day::window_accuracy(&net, &new).map_err(|e| e.to_string())?;
                Ok(Box::new(RecalResult {
                    varmap,
                    rotation,
                    rotation_note,
                    before,
                    after,
                    secs: started.elapsed().as_secs_f64(),
                    replayed: old.len(),
                }))
            })();
            let _ = tx.send(TrainMsg::Recalibrated(r));
        };
        self.launch_training(rx, job);
    }

    fn accept_recalibration(&mut self) {
        let Phase::Recalibrated(res) = std::mem::replace(&mut self.calibration.phase, Phase::Setup)
        else {
            return;
        };
        self.interlock(super::interlock::Change::Profile);
        let bundled = self.profile_is_bundled();
        self.forget_feedback_learning();
        let Some(pl) = &mut self.pipeline else { return };
        // The network learned the takes turned by their clear rotation (raw when none was
        // clear): the frames get the same from now on.
        let clear = res.rotation.filter(hgr::adapt::RotationEstimate::is_clear);
        pl.rotation = clear.map_or(hgr::adapt::Rotation::IDENTITY, |e| e.rotation);
        pl.rotation_estimate = clear;
        pl.reset();
        let name = self.profile_name.clone();
        // Today's IMU neutral pose and range go with the new version (the old stay if none,
        // and come back if saving fails).
        let kept_imu = pl.profile.file.imu;
        pl.profile.file.imu = self.calibration.imu.or(kept_imu);
        let outcome = if bundled {
            hgr::copy_vars(&res.varmap, &pl.profile.varmap, 1.0)
                .map(|_| format!("{name}: recalibrated for this session (the bundled demo profile is not saved)"))
                .map_err(|e| e.to_string())
        } else {
            pl.profile
                .save_new_version(
                    &res.varmap,
                    &format!("recalibrated from {} takes", self.calibration.takes.len()),
                )
                .map(|v| {
                    format!("{name}: recalibrated, saved as model v{v} (u in Operate goes back)")
                })
                .map_err(|e| e.to_string())
        };
        match outcome {
            Ok(m) => {
                if self.calibration.imu.is_some() {
                    let file = pl.profile.file.clone();
                    self.use_profile_settings(&file);
                }
                self.calibration.phase = Phase::Saved(name);
                self.say_msg(&m);
            }
            Err(e) => {
                pl.profile.file.imu = kept_imu;
                self.calibration.phase = Phase::Failed(format!("not saved: {e}"));
            }
        }
        self.calibration.recalibrate = false;
    }

    /// The waveOut takes' pattern, stored for rotation correction on another day.
    fn sync_reference(&self) -> Option<hgr::adapt::SyncReference> {
        let samples: Vec<crate::session::EpnSample> = self
            .calibration
            .takes
            .iter()
            .filter(|t| t.gesture == Gesture::WaveOut)
            .map(|t| take_as_sample(t, "sync", Split::Training))
            .collect();
        hgr::adapt::reference_from(&samples.iter().collect::<Vec<_>>(), Gesture::WaveOut).ok()
    }

    fn save_takes(&self, dir: &std::path::Path) -> Result<(), String> {
        use crate::session::{
            labels_path, write_labels, ImuKind, Label, Record, SessionHeader, SessionWriter,
        };
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let stamp = crate::session::rfc3339_utc_now().replace(':', "-");
        for t in &self.calibration.takes {
            let path = dir.join(format!("{stamp}-{}-{}.jsonl", t.gesture.name(), t.rep + 1));
            let mut header =
                SessionHeader::new_myo(Some(self.calibration.name.clone()), ImuKind::None);
            header.source = Some(serde_json::json!({
                "kind": "calibration",
                "gesture": t.gesture.name(),
                "repetition": t.rep + 1,
                "source": self.player.as_ref().map(|p| p.name.clone()).or(self.synthetic.as_ref().map(|_| "synthetic practice armband".to_string())),
            }));
            let mut w = SessionWriter::create(&path, &header).map_err(|e| e.to_string())?;
            for (i, pair) in t.emg.chunks(2).enumerate() {
                let frames = pair.iter().map(|f| f.map(crate::signal::raw_of)).collect();
                let tt = (i * 2 + pair.len() - 1) as f64 / 200.0;
                w.append(&Record::Emg { t: tt, frames })
                    .map_err(|e| e.to_string())?;
            }
            let p = w.finish().map_err(|e| e.to_string())?;
            if let Some((a, b)) = t.span {
                write_labels(
                    &labels_path(&p),
                    &[Label {
                        start_s: a as f64 / 200.0,
                        end_s: b as f64 / 200.0,
                        gesture: t.gesture,
                        note: "calibration span".into(),
                    }],
                )
                .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    }
}

fn energy_row(take: &Take, width: usize) -> (Vec<u64>, String) {
    let n = take.energy.len().max(1);
    let bins: Vec<u64> = (0..width)
        .map(|c| {
            let a = c * n / width;
            let b = ((c + 1) * n / width).max(a + 1).min(n);
            let m = take.energy[a.min(n - 1)..b]
                .iter()
                .copied()
                .fold(0.0f32, f32::max);
            (m * 1000.0) as u64
        })
        .collect();
    let mut marks = vec![' '; width];
    if let Some((a, b)) = take.span {
        let ca = a * width / n;
        let cb = (b * width / n).min(width.saturating_sub(1));
        for m in marks.iter_mut().take(cb + 1).skip(ca) {
            *m = '─';
        }
        marks[ca.min(width - 1)] = '[';
        marks[cb] = ']';
    }
    (bins, marks.into_iter().collect())
}

/// Draw the Calibrate screen.
pub fn draw(app: &App, frame: &mut Frame, area: Rect) {
    let cal = &app.calibration;
    let block = Block::bordered().title(if cal.recalibrate {
        " recalibrate the profile in use "
    } else {
        " calibrate a new user "
    });
    let inner = block.inner(area);
    frame.render_widget(block, area);
    let bold = Style::new().add_modifier(Modifier::BOLD);
    match &cal.phase {
        Phase::Setup if cal.recalibrate => {
            let lines = vec![
                Line::from(""),
                Line::styled(format!("Recalibrate {} (the profile in use)", cal.name), bold),
                Line::from(format!(
                    "Takes per gesture: {} (up/down, 1..{MAX_REPS})   → {} takes of 5 s",
                    cal.reps,
                    cal.total()
                )),
                Line::from(""),
                Line::from("For the day the armband sits differently: the network is trained a little further"),
                Line::from("on the new takes, old takes replayed (seconds)."),
                Line::from("The model before is kept: u in Operate goes back to it."),
                Line::from(""),
                Line::styled("Enter to start · Tab back to a new user", bold),
                Line::from(source_line(app)),
            ];
            frame.render_widget(Paragraph::new(lines), inner);
        }
        Phase::Setup => {
            let lines = vec![
                Line::from(""),
                Line::from(format!("User name: {}▏", cal.name)),
                Line::from(format!(
                    "Repetitions per gesture: {} (up/down, 2..{MAX_REPS})   → {} takes of 5 s",
                    cal.reps,
                    cal.total()
                )),
                Line::from(""),
                Line::from("Each take: relax 1 s, then do the gesture shown for about 3 s, then relax."),
                Line::from("After each take, check the gesture span drawn on it, nudge it if needed, accept or redo."),
                Line::from("The last repetition of each gesture is held out to report the accuracy."),
                Line::from(""),
                Line::styled("Type the name, then press Enter to start · Tab recalibrates the profile in use instead", bold),
                Line::from(source_line(app)),
            ];
            frame.render_widget(Paragraph::new(lines), inner);
        }
        Phase::Recording {
            gesture,
            rep,
            elapsed_s,
            emg,
        } => {
            let [cue, gauge, bars] = Layout::vertical([
                Constraint::Length(5),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            let in_cue = *elapsed_s >= LEAD_IN_S && *elapsed_s < LEAD_IN_S + CUE_S;
            let (text, left) = if *elapsed_s < LEAD_IN_S {
                (format!("relax… {} next", gesture.label()), LEAD_IN_S - elapsed_s)
            } else if in_cue {
                (format!("{} — NOW", gesture.label().to_uppercase()), LEAD_IN_S + CUE_S - elapsed_s)
            } else {
                ("relax".to_string(), (TAKE_S - elapsed_s).max(0.0))
            };
            let done = cal.takes.len();
            frame.render_widget(
                Paragraph::new(vec![
                    Line::from(format!(
                        "take {} of {} — {} repetition {} of {}",
                        done + 1,
                        cal.total(),
                        gesture.label(),
                        rep + 1,
                        cal.reps
                    )),
                    Line::from(""),
                    Line::styled(format!("   {text}   "), bold.add_modifier(Modifier::REVERSED)),
                    Line::from(format!("{left:.1} s")),
                ]),
                cue,
            );
            frame.render_widget(
                Gauge::default().ratio((elapsed_s / TAKE_S).clamp(0.0, 1.0)).label(format!(
                    "{} / {TAKE_POINTS} points",
                    emg.len()
                )),
                gauge,
            );
            let lines: Vec<Line> = app
                .envelope
                .iter()
                .enumerate()
                .map(|(i, e)| {
                    let w = (inner.width as usize).saturating_sub(12).max(4);
                    let n = ((e * 4.0).min(1.0) * w as f32) as usize;
                    Line::from(format!("ch{} {}", i + 1, "█".repeat(n)))
                })
                .collect();
            frame.render_widget(Paragraph::new(lines), bars);
        }
        Phase::Review(take) => {
            let w = inner.width.saturating_sub(2) as usize;
            let (bins, marks) = energy_row(take, w.max(10));
            let [head, spark, mark, advice] = Layout::vertical([
                Constraint::Length(2),
                Constraint::Length(4),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            let span_text = match take.span {
                Some((a, b)) => format!("gesture span {:.2}–{:.2} s", a as f64 / 200.0, b as f64 / 200.0),
                None if take.gesture == Gesture::NoGesture => "relax take: no span".into(),
                None => "no gesture span found".into(),
            };
            frame.render_widget(
                Paragraph::new(vec![
                    Line::from(format!(
                        "take {} of {}: {} repetition {} — {span_text}",
                        cal.takes.len() + 1,
                        cal.total(),
                        take.gesture.label(),
                        take.rep + 1
                    )),
                    Line::from("energy of the take (the span is marked below it):"),
                ]),
                head,
            );
            // A fixed floor for the scale, so a quiet relax take looks quiet.
            let top = bins.iter().copied().max().unwrap_or(0).max(100);
            frame.render_widget(Sparkline::default().max(top).data(&bins), spark);
            frame.render_widget(Paragraph::new(marks), mark);
            let mut lines: Vec<Line> = take.advice.iter().map(|a| Line::from(format!("! {a}"))).collect();
            if lines.is_empty() {
                lines.push(Line::from("quality: fine"));
            }
            lines.push(Line::from(""));
            lines.push(Line::styled("y accept · n redo · left/right nudge the span by 0.1 s", bold));
            frame.render_widget(Paragraph::new(lines), advice);
        }
        Phase::Pose {
            sweeping,
            elapsed_s,
            hold,
            sweep,
        } => draw_pose(app, frame, inner, *sweeping, *elapsed_s, hold.len() + sweep.len()),
        Phase::PoseReview(result) => {
            let mut lines = vec![Line::styled("IMU neutral pose and range", bold), Line::from("")];
            match result {
                Ok((c, advice)) => {
                    let n = c.neutral;
                    lines.push(Line::from(format!(
                        "neutral: roll {:+.1}°  pitch {:+.1}°  yaw {:+.1}°",
                        n.roll_deg, n.pitch_deg, n.yaw_deg
                    )));
                    for (axis, [lo, hi], maps) in [
                        ("pitch", c.pitch_range_deg, "spans the helicopter's elevation range (IMU mode)"),
                        ("roll", c.roll_range_deg, "spans the helicopter's pitch range (IMU mode)"),
                        ("yaw", c.yaw_range_deg, "the UR5 measures from the neutral"),
                    ] {
                        lines.push(Line::from(format!(
                            "{axis:<5} reach {lo:+6.1}° … {hi:+6.1}° from neutral → {maps}"
                        )));
                    }
                    lines.push(Line::from(""));
                    if advice.is_empty() {
                        lines.push(Line::from("quality: fine"));
                    }
                    lines.extend(advice.iter().map(|a| Line::from(format!("! {a}"))));
                    lines.push(Line::from(""));
                    lines.push(Line::styled("y accept · n redo the hold and the sweep", bold));
                }
                Err(e) => {
                    lines.push(Line::from(format!("! {e}")));
                    lines.push(Line::from(""));
                    lines.push(Line::styled(
                        "y go on without IMU calibration (the IMU modes take the first attitude as neutral) · n redo",
                        bold,
                    ));
                }
            }
            frame.render_widget(Paragraph::new(lines), inner);
        }
        Phase::Training {
            done,
            curve,
            started_s,
            ..
        } => {
            let total = cal.hyper.epochs.max(1);
            let mut lines = vec![
                Line::from(format!(
                    "training {}'s model on {} takes ({:?}, {} epochs)…",
                    cal.name,
                    cal.takes.len(),
                    cal.hyper.method,
                    total
                )),
            ];
            if !app.config.deterministic && *done > 0 {
                let per = (app.clock_s - started_s) / *done as f64;
                lines.push(Line::from(format!(
                    "about {:.0} s left",
                    per * (total - done) as f64
                )));
            }
            let [text, gauge, spark] = Layout::vertical([
                Constraint::Length(3),
                Constraint::Length(1),
                Constraint::Min(3),
            ])
            .areas(inner);
            frame.render_widget(Paragraph::new(lines), text);
            frame.render_widget(
                Gauge::default()
                    .ratio((*done as f64 / total as f64).clamp(0.0, 1.0))
                    .label(format!("epoch {done} / {total}")),
                gauge,
            );
            let data: Vec<u64> = curve.iter().map(|a| (a * 100.0) as u64).collect();
            frame.render_widget(
                Sparkline::default()
                    .block(Block::bordered().title(" training window accuracy "))
                    .max(100)
                    .data(&data),
                spark,
            );
        }
        Phase::Report { outcome, selected } => {
            let s = &outcome.score;
            let mut lines = vec![
                Line::from(format!(
                    "held-out takes: {}   classification {:.1} %   recognition {:.1} %   (trained in {:.1} s)",
                    s.samples,
                    100.0 * s.classification,
                    100.0 * s.recognition,
                    if app.config.deterministic { 0.0 } else { outcome.train_s }
                )),
                Line::from(""),
                Line::styled("true \\ predicted  relax  wIn   wOut  fist  open  pinch   accuracy", bold),
            ];
            for g in Gesture::ALL {
                let row = s.confusion[g.index()];
                let n: usize = row.iter().sum();
                let acc = if n > 0 {
                    format!("{:5.1} %", 100.0 * row[g.index()] as f64 / n as f64)
                } else {
                    "   —".into()
                };
                let cells: String = row.iter().map(|c| format!("{c:>6}")).collect();
                let marker = if *selected == g.index() { "▶" } else { " " };
                lines.push(Line::from(format!("{marker}{:<16}{cells}   {acc}", g.label())));
            }
            lines.push(Line::from(format!(
                "{}all gestures",
                if *selected == GESTURE_COUNT { "▶" } else { " " }
            )));
            lines.push(Line::from(""));
            lines.push(Line::styled(
                "y accept and save the profile · n redo the gesture marked ▶ (left/right choose)",
                bold,
            ));
            frame.render_widget(Paragraph::new(lines), inner);
        }
        Phase::Recalibrated(r) => {
            let rot = match (&r.rotation, &r.rotation_note) {
                (Some(e), _) if e.is_clear() => format!(
                    "the waveOut take shows a rotation of {} (confidence {:.2}, correlation {:.2}): applied to the takes, and to the frames once accepted",
                    e.describe(),
                    e.confidence(),
                    e.similarity
                ),
                (Some(e), _) => format!(
                    "the waveOut take shows a rotation of {} but unclearly (confidence {:.2}, correlation {:.2}): not applied, the fine-tune learns the placement",
                    e.describe(),
                    e.confidence(),
                    e.similarity
                ),
                (None, Some(n)) => n.clone(),
                (None, None) => "rotation not estimated".into(),
            };
            let lines = vec![
                Line::styled(format!("recalibration of {}", cal.name), bold),
                Line::from(rot),
                Line::from(format!(
                    "window accuracy on the new takes: {:.1} % before, {:.1} % after ({} old takes replayed{})",
                    100.0 * r.before,
                    100.0 * r.after,
                    r.replayed,
                    if app.config.deterministic { String::new() } else { format!(", {:.1} s", r.secs) }
                )),
                Line::from("(the takes it trained on: this shows it took them in, not how it generalises)"),
                Line::from(""),
                Line::styled("y accept (a new model version; u in Operate goes back) · n redo the takes", bold),
            ];
            frame.render_widget(Paragraph::new(lines), inner);
        }
        Phase::Saved(dir) => frame.render_widget(
            Paragraph::new(vec![
                Line::from(format!("saved profile {dir} (profiles/{dir}/ with its calibration recordings); it is now the profile in use.")),
                Line::from("Enter starts another calibration; F1 goes to Operate."),
            ]),
            inner,
        ),
        Phase::Failed(m) => frame.render_widget(
            Paragraph::new(vec![
                Line::from(m.clone()),
                Line::from("Enter starts again."),
            ]),
            inner,
        ),
    }
}

fn draw_pose(
    app: &App,
    frame: &mut Frame,
    area: Rect,
    sweeping: bool,
    elapsed_s: f64,
    samples: usize,
) {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let (text, left, total) = if !sweeping && elapsed_s < HOLD_SETTLE_S {
        (
            "get ready: forearm as you will fly (level, relaxed)".to_string(),
            HOLD_SETTLE_S + HOLD_S - elapsed_s,
            HOLD_SETTLE_S + HOLD_S,
        )
    } else if !sweeping {
        (
            "HOLD STILL — this is your neutral pose".to_string(),
            HOLD_SETTLE_S + HOLD_S - elapsed_s,
            HOLD_SETTLE_S + HOLD_S,
        )
    } else {
        (
            "SWEEP — raise and lower the forearm, roll the wrist both ways, as far as is comfortable".to_string(),
            SWEEP_S - elapsed_s,
            SWEEP_S,
        )
    };
    let [cue, gauge, now] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(1),
        Constraint::Min(2),
    ])
    .areas(area);
    frame.render_widget(
        Paragraph::new(vec![
            Line::from(format!(
                "IMU step {} of 2 — {} (for the IMU modes)",
                if sweeping { 2 } else { 1 },
                if sweeping { "range" } else { "neutral pose" }
            )),
            Line::from(""),
            Line::styled(
                format!("   {text}   "),
                bold.add_modifier(Modifier::REVERSED),
            ),
            Line::from(format!("{:.1} s", left.max(0.0))),
        ]),
        cue,
    );
    frame.render_widget(
        Gauge::default()
            .ratio((elapsed_s / total).clamp(0.0, 1.0))
            .label(format!("{samples} IMU samples")),
        gauge,
    );
    let attitude = match app.attitude {
        Some(a) => format!(
            "forearm now: roll {:+.1}°  pitch {:+.1}°  yaw {:+.1}°",
            a.roll_deg, a.pitch_deg, a.yaw_deg
        ),
        None => "forearm now: no IMU data yet".into(),
    };
    frame.render_widget(Paragraph::new(attitude), now);
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
