//! The phase machine: the screen's actions, leaving it, the frames and attitudes as they arrive, the takes and the IMU step.

use super::*;

impl Calibration {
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
                    let pick = Keys(ctx.keymap).of(Action::PickProfile);
                    fx.push(notice(&format!(
                        "no profile in use to recalibrate: pick one ({pick}) or calibrate a new user"
                    )));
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
                    let keys = Keys(ctx.keymap);
                    fx.push(notice(&format!(
                        "a profile named {name} exists in {}: choose another name, or pick it ({}) and recalibrate it ({})",
                        ctx.profiles_dir.display(),
                        keys.of(Action::PickProfile),
                        keys.of(Action::Recalibrate)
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
                let keys = Keys(ctx.keymap);
                fx.push(notice(&format!(
                    "span drawn over the cue window: move it with {} {}, then {} accepts",
                    keys.pair(Action::NudgeEarlier, Action::NudgeLater),
                    span_keys(&keys),
                    keys.of(Action::Accept)
                )));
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
                        let keys = Keys(ctx.keymap);
                        fx.push(notice(&format!(
                            "this take has no gesture span: draw one ({} or {}) or redo it ({})",
                            span_keys(&keys),
                            keys.pair(Action::NudgeEarlier, Action::NudgeLater),
                            keys.of(Action::Redo)
                        )));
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
    pub fn leave(&mut self, keymap: &Keymap) -> Vec<Effect> {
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
                "calibration paused: {what} in progress was dropped, {} take(s) kept; {} then {} goes on",
                self.takes.len(),
                Keys(keymap).on(Scope::Operate, Action::ShowCalibrate),
                Keys(keymap).of(Action::StartTake)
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

    pub(super) fn begin_take(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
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
    pub(super) fn after_takes(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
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

    pub(super) fn begin_pose(&mut self, fx: &mut Vec<Effect>) {
        self.phase = Phase::Pose {
            sweeping: false,
            elapsed_s: 0.0,
            hold: Vec::new(),
            sweep: Vec::new(),
        };
        fx.push(Effect::Cue(None));
        fx.push(Effect::CueSweep(false));
    }

    pub(super) fn advance_pose(&mut self, dt_s: f64, ctx: &Ctx<'_>, fx: &mut Vec<Effect>) {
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
}

/// The four span keys as a sentence names them ("[ ] { }").
fn span_keys(keys: &Keys<'_>) -> String {
    [
        Action::SpanStartEarlier,
        Action::SpanStartLater,
        Action::SpanEndEarlier,
        Action::SpanEndLater,
    ]
    .map(|a| keys.of(a))
    .join(" ")
}
