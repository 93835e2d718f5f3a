//! The App's side of its components (Calibrate with its recalibration, adaptation): each gets
//! what it reads of the console in its context (its workers' results, routed from the jobs
//! channel, included), and the App applies the effects it returns, in order. The components
//! never see the App.

use super::{App, Screen};
use crate::console::action::Action;
use crate::console::adapt::{AdaptCtx, Feedback};
use crate::console::calibrate::{self, Calibration};
use crate::console::effect::Effect;
use crate::console::job_result::{JobId, JobResult};
use crate::control::Attitude;
use crate::session::TimedFrame;

impl App {
    /// True while the bundled demo profile is in use (it lives in the binary: nothing to save).
    pub(crate) fn profile_is_bundled(&self) -> bool {
        self.profile_name() == "demo"
    }

    /// The bundled demo excerpt (the demo profile's old takes) while the demo profile is in use.
    fn bundled_takes(&self) -> Option<&'static [u8]> {
        self.profile_is_bundled()
            .then_some(crate::console::bundled::DEMO_EXCERPT)
    }

    /// Runs `step` on the calibration with its context, then applies its effects.
    fn calibration_step(
        &mut self,
        step: impl FnOnce(&mut Calibration, calibrate::Ctx<'_>) -> Vec<Effect>,
    ) {
        let has_imu = self.source().is_some_and(|s| s.has_imu());
        let bundled_takes = self.bundled_takes();
        let f = &self.flight;
        let ctx = calibrate::Ctx {
            clock_s: self.clock_s,
            profiles_dir: &self.config.profiles_dir,
            profile_name: f.profile_name(),
            pipeline: f.pipeline(),
            has_imu,
            heli_mapping: f.settings().heli,
            source_name: f
                .player()
                .map(|p| p.name.as_str())
                .or(f.synthetic().map(|_| "synthetic practice armband")),
            bundled_takes,
            general: self.general.as_ref(),
            keymap: &self.config.keymap,
        };
        let effects = step(&mut self.calibration, ctx);
        self.apply_effects(effects);
    }

    /// Runs `step` on the adaptation state with its context, then applies its effects.
    fn adapt_step(
        &mut self,
        step: impl FnOnce(&mut crate::console::adapt::AdaptState, AdaptCtx<'_>) -> Vec<Effect>,
    ) {
        let ctx = AdaptCtx {
            bundled_takes: self.bundled_takes(),
            last_event: self.events.back().map(|e| e.gesture),
            replayed: self.flight.replaying(),
            armed: self.armed(),
            pipeline: self.flight.pipeline(),
        };
        let effects = step(&mut self.adapt, ctx);
        self.apply_effects(effects);
    }

    /// Takes were made and are not in a saved profile yet (quitting asks first).
    pub fn calibration_unsaved(&self) -> bool {
        self.calibration.unsaved()
    }

    /// The calibration's text field is taking keys (the Setup phase).
    pub fn calibrate_typing(&self) -> bool {
        self.screen == Screen::Calibrate && self.calibration.typing()
    }

    /// A typed character / backspace on the Setup phase.
    pub(crate) fn calibrate_text(&mut self, c: Option<char>) {
        if let Some(why) = self.calibration.text(c, &self.config.keymap) {
            self.say(why);
        }
    }

    /// One of the Calibrate screen's actions.
    pub(crate) fn calibrate_key_action(&mut self, action: Action) {
        self.calibration_step(|cal, ctx| cal.update(action, ctx));
    }

    /// A training or recalibration result (from the jobs channel) to the calibration.
    pub(crate) fn calibration_result(&mut self, result: JobResult) {
        self.calibration_step(|cal, _| cal.on_job_result(result));
    }

    /// A forearm attitude arriving (called by `advance` with every IMU sample).
    pub(crate) fn calibrate_attitude(&mut self, a: Attitude) {
        self.calibration.on_attitude(a);
    }

    /// Frames arriving (called by `advance` every tick).
    pub(crate) fn calibrate_frames(&mut self, frames: &[TimedFrame], dt_s: f64) {
        self.calibration_step(|cal, ctx| cal.on_frames(frames, dt_s, ctx));
    }

    /// Start a sync take (the operator performs the sync gesture once).
    pub(crate) fn start_sync_take(&mut self) {
        self.adapt_step(|a, ctx| a.start_sync_take(ctx));
    }

    /// Frames for the sync take (raw, before rotation), called by `advance`.
    pub(crate) fn sync_frames(&mut self, frames: &[TimedFrame], dt_s: f64) {
        self.adapt_step(|a, ctx| a.sync_frames(frames, dt_s, ctx));
    }

    /// The operator's feedback on the last recognised gesture.
    pub(crate) fn give_feedback(&mut self, feedback: Feedback) {
        self.adapt_step(|a, ctx| a.give_feedback(feedback, ctx));
    }

    /// A feedback update's result (from the jobs channel) to adaptation.
    pub(crate) fn feedback_learned(
        &mut self,
        job: JobId,
        result: Result<Box<crate::console::adapt::LearnResult>, String>,
    ) {
        self.adapt_step(|a, ctx| a.on_learned(job, result, ctx.armed));
    }

    /// A profile write or revert (from the jobs channel) to adaptation.
    pub(crate) fn model_version_done(
        &mut self,
        job: JobId,
        outcome: Result<(Box<crate::runtime::flight::ModelUpdate>, String), String>,
    ) {
        self.adapt_step(|a, _| a.on_version(job, outcome));
    }

    /// Forgets what feedback learning knew of the model in use (it was replaced).
    pub(crate) fn forget_feedback_learning(&mut self) {
        self.adapt.forget();
    }

    /// Undo what feedback taught, else go back to the profile's previous version.
    pub(crate) fn revert_model(&mut self) {
        self.adapt_step(|a, ctx| a.revert_model(ctx));
    }

    /// Keep what feedback taught as the profile's next model version.
    pub(crate) fn save_model(&mut self) {
        self.adapt_step(|a, ctx| a.save_model(ctx));
    }

    /// A note into the recording, when one runs.
    pub(crate) fn record_note(&mut self, text: &str) {
        if let Some(why) = self.flight.record_note(text) {
            self.say(why);
        }
    }
}
