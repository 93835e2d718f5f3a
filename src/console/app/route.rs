//! Routing: an action the keymap names goes to the screen, component or flight-loop request it
//! means ([`App::apply`]), and the effects the components hand back are carried out
//! ([`App::apply_effects`]).

use super::*;

impl App {
    pub(super) fn apply(&mut self, action: Action) {
        match action {
            Action::Quit => self.request_quit(),
            Action::Stop => {
                self.replay_update(Action::Stop);
                self.stop_platform();
                let what = self.flight.platform().stop_words();
                self.say(format!("{what} {} again", arm_hint(&self.config.keymap)));
            }
            Action::ToggleArm => {
                if self.flight.armed() {
                    self.flight.disarm_by_operator();
                    self.say("disarmed: the safe command was sent (as the stop sends it); gestures are shown, no setpoint leaves");
                } else {
                    let refused = self.arming_refused();
                    match self.flight.arm(refused) {
                        Ok(()) => {
                            let waiting = if self.flight.model_waiting() {
                                " (a learned model waits for the next disarm)"
                            } else {
                                ""
                            };
                            self.say(format!("ARMED: setpoints follow the operator{waiting}"))
                        }
                        Err(why) => self.say(format!("not armed: {why}")),
                    }
                }
            }
            Action::ToggleRecording => {
                if self.recording().is_some() {
                    self.stop_recording();
                } else {
                    let name = format!(
                        "session-{}.jsonl",
                        crate::session::rfc3339_utc_now().replace(':', "-")
                    );
                    let path = self.config.sessions_dir.join(name);
                    self.start_recording(path);
                }
            }
            Action::Help
            | Action::ScrollUp
            | Action::ScrollDown
            | Action::PageUp
            | Action::PageDown => {
                let effects = self.help.update(action);
                self.apply_effects(effects);
            }
            Action::Back | Action::Accept | Action::PickerUp | Action::PickerDown
                if self.picker.is_some() =>
            {
                self.picker_update(action)
            }
            Action::PickerUp | Action::PickerDown => {}
            Action::PickProfile | Action::PickSession | Action::PickPort => {
                self.open_picker(action)
            }
            Action::PickArmband => self.scan_armbands(),
            Action::Back => {
                if self.replay.note_input.is_some() {
                    self.replay_update(action);
                } else if self.help.open {
                    let effects = self.help.update(action);
                    self.apply_effects(effects);
                } else if self.screen != Screen::Operate {
                    self.show(Screen::Operate);
                }
            }
            Action::ShowOperate => self.show(Screen::Operate),
            Action::ShowCalibrate => self.show(Screen::Calibrate),
            Action::ShowReplay => self.show(Screen::Replay),
            Action::NextPlatform => self.next_platform(),
            Action::SyncTake => self.start_sync_take(),
            Action::FeedbackRight => self.give_feedback(crate::console::adapt::Feedback::Right),
            Action::FeedbackWrong => self.give_feedback(crate::console::adapt::Feedback::Wrong),
            Action::FeedbackName => self.open_picker(action),
            Action::RevertModel => self.revert_model(),
            Action::SaveModel => self.save_model(),
            Action::ToggleArmband => self.toggle_armband(),
            Action::ToggleMode => match self.flight.toggle_mode() {
                Ok(mode) => {
                    let no_imu = mode == crate::control::HeliMode::Imu
                        && !self.source().is_some_and(|s| s.has_imu());
                    if no_imu {
                        self.say(format!(
                            "helicopter mode: {} — no IMU here: the setpoint holds (m goes back)",
                            mode.label()
                        ));
                    } else {
                        self.say(format!("helicopter mode: {}", mode.label()));
                    }
                }
                Err(why) => self.say(why),
            },
            Action::Char(c) if self.calibrate_typing() => self.calibrate_text(Some(c)),
            Action::PlayPause
            | Action::SpeedUp
            | Action::SpeedDown
            | Action::SeekBack
            | Action::SeekForward
            | Action::NextEvent
            | Action::MarkSpan
            | Action::CycleGesture
            | Action::PrevLabel
            | Action::NextLabel
            | Action::EditNote
            | Action::Char(_)
            | Action::Backspace
            | Action::Enter
            | Action::DeleteLabel
            | Action::UndoLabel
            | Action::SaveLabels
            | Action::ExportLabels => self.replay_update(action),
            Action::StartTake
            | Action::Accept
            | Action::Redo
            | Action::NudgeEarlier
            | Action::NudgeLater
            | Action::SpanStartEarlier
            | Action::SpanStartLater
            | Action::SpanEndEarlier
            | Action::SpanEndLater
            | Action::MoreReps
            | Action::FewerReps
            | Action::Recalibrate => self.calibrate_action(action),
        }
    }

    /// Open the picker `action` asks for, or say why there is nothing to pick.
    fn open_picker(&mut self, action: Action) {
        let ctx = crate::console::pickers::ListCtx {
            profiles_dir: &self.config.profiles_dir,
            sessions_dir: &self.config.sessions_dir,
            bundled_profile_toml: crate::console::bundled::DEMO_PROFILE_TOML,
            last_event: self.events.back().map(|e| e.gesture),
        };
        match crate::console::pickers::open(action, &ctx) {
            Ok(picker) => {
                self.help.close();
                self.picker = Some(picker);
            }
            Err(said) => self.apply_effects(said),
        }
    }

    /// Route an action to the open picker and carry out what it asks.
    fn picker_update(&mut self, action: Action) {
        if let Some(p) = &mut self.picker {
            let effects = p.update(action);
            self.apply_effects(effects);
        }
    }

    /// Route an action to the Replay component, lending it the replayed session and where its
    /// labels go, and carry out what it asks.
    pub(crate) fn replay_update(&mut self, action: Action) {
        let ctx = crate::console::replay::Ctx {
            player: self.flight.player_mut(),
            session_path: &mut self.config.session_path,
            sessions_dir: &self.config.sessions_dir,
            demo_session: crate::console::bundled::DEMO_SESSION,
        };
        let effects = self.replay.update(action, ctx);
        self.apply_effects(effects);
    }

    /// Carry out components' requests, in order.
    pub fn apply_effects(&mut self, effects: Vec<Effect>) {
        for e in effects {
            self.apply_effect(e);
        }
    }

    /// Carry out one component's request. A pick (a load, an armband, a port, a gesture)
    /// closes the picker it came from, unless it is refused while the same kind of work is
    /// still running: then the picker stays for a later pick.
    fn apply_effect(&mut self, effect: Effect) {
        use jobs::{JobKind, Running};
        let busy = |app: &App, kind: JobKind| app.jobs.get(kind).map(|j| j.what.clone());
        match effect {
            Effect::Notice(m) => self.message = Some((self.clock_s, m)),
            Effect::Say(text) => self.say(text),
            Effect::Interlock(change) => self.interlock(change),
            Effect::Cue(g) => {
                if let Some(s) = self.flight.synthetic_mut() {
                    s.cue(g);
                }
            }
            Effect::CueSweep(on) => {
                if let Some(s) = self.flight.synthetic_mut() {
                    s.cue_sweep(on);
                }
            }
            Effect::RecordNote(text) => self.record_note(&text),
            Effect::ForgetFeedbackLearning => self.forget_feedback_learning(),
            Effect::UseProfile { name, pipeline } => {
                self.interlock(Change::Profile);
                self.forget_feedback_learning();
                if let Some(old) = self.flight.use_profile(name, *pipeline) {
                    jobs::drop_elsewhere(old);
                }
            }
            Effect::UseModel(update) => self.use_model(*update),
            Effect::Transport(t) => self.transport(t),
            Effect::ClosePicker => self.picker = None,
            Effect::Start(worker) => self.start_worker(*worker),
            Effect::LoadProfile { dir, label } => {
                if let Some(what) = busy(self, JobKind::Profile) {
                    self.say(format!("still {what} … (pick again when it is done)"));
                    return;
                }
                self.picker = None;
                if self.calibration.recalibrate && self.calibration_unsaved() {
                    // The recalibration's takes are for the profile in use: asked first (I6).
                    self.ask_before_profile(dir, label);
                    return;
                }
                self.load_profile(dir, label);
            }
            Effect::LoadSession { file, label } => {
                if let Some(what) = busy(self, JobKind::Session) {
                    self.say(format!("still {what} … (pick again when it is done)"));
                    return;
                }
                self.picker = None;
                if self.replay.dirty {
                    // Another session replaces this one's labels: asked first (I6).
                    self.ask_before_session(file, label);
                    return;
                }
                self.load_session(file, label);
            }
            Effect::UsePracticeArmband => {
                self.picker = None;
                self.interlock(Change::Source);
                // The live armband comes before it: it lets go (no fall-back replay needed).
                self.flight
                    .use_synthetic(crate::runtime::source::SyntheticArmband::new(1));
                if self.flight.live().is_some() {
                    self.toggle_armband();
                }
                self.say(
                    "practice armband in use (synthetic EMG: it follows the calibration cues)",
                );
            }
            Effect::GestureWas(g) => {
                self.picker = None;
                self.give_feedback(crate::console::adapt::Feedback::Was(g));
            }
            Effect::ConnectArmband { id, label } => {
                if self.jobs.get(JobKind::ArmbandStop).is_some() {
                    self.say("still releasing the armband … (pick again when it is done)");
                    return;
                }
                self.picker = None;
                self.interlock(Change::Source);
                let live = self
                    .flight
                    .live()
                    .is_some()
                    .then(|| self.flight.take_live())
                    .flatten();
                match live {
                    // The armband in use lets go on a worker; the new one connects after.
                    Some(live) => {
                        self.config.device = Some(id.clone());
                        let mut job = Running::new(
                            JobKind::ArmbandStop,
                            "releasing the armband",
                            &label,
                            self.clock_s,
                        );
                        job.then_connect = Some((id, label));
                        self.start_job(job, move || jobs::stop_armband_job(live, false));
                    }
                    None => self.connect_armband(id, &label),
                }
            }
            Effect::UsePort(port) => {
                self.picker = None;
                self.interlock(Change::Platform);
                let used = self.flight.use_port(&port);
                self.config.link = self.flight.link_config().cloned();
                match used {
                    Ok(kind) => self.say(format!(
                        "{} on {port}: DISARMED — {} once its radio link connects",
                        kind.name,
                        arm_hint(&self.config.keymap)
                    )),
                    Err(why) => self.say(why),
                }
            }
        }
    }
}
