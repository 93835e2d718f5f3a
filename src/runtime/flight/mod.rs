//! The flight loop: source → pipeline → recognizer → Commander → platform → recorder, one tick
//! in and a report out, with no terminal anywhere.
//!
//! It alone owns what drives a platform: the arm state, the setpoints (through the Commanders)
//! and the model in use (the pipeline). The console, `myopilot script` and the tests drive it
//! with requests ([`FlightLoop::arm`], [`FlightLoop::use_profile`], [`FlightLoop::seek`] …) that it
//! refuses (arming, with the reason) or answers by disarming first. Its promises (the README's
//! safety section), each held here:
//!
//! - **I1** a setpoint changes only while armed, from an event (or, in IMU mode, an attitude) of
//!   the model and source in force: gestures and attitudes reach the Commander only while armed
//!   ([`FlightLoop::tick`]), and the mode key is refused while disarmed.
//! - **I2** arming never moves the platform: while disarmed the Commanders follow the pose the
//!   platform holds ([`FlightLoop::follow_hold`], every tick), so arming starts there, and the
//!   panel shows that hold.
//! - **I3** anything that changes what drives the platform disarms first and says why
//!   ([`Change`]): every method that swaps the source, the model, the platform, the replay's
//!   position or speed calls [`FlightLoop::disarm`] before it acts; a model learned in the
//!   background never goes into use while armed (it waits for the next disarm).
//! - **I4** the platform is never driven out of the operator's sight: the console says what is
//!   shown ([`FlightLoop::set_sight`]); hidden while armed disarms, and arming is refused while
//!   hidden.
//! - **I5** the stop acts within the call ([`FlightLoop::stop`]: the safe command leaves at
//!   once), and nothing here blocks: file writes other than the recorder's buffered appends,
//!   model copies and loads run on the console's workers, whose results come back as requests.

use super::pipeline::{LivePipeline, WindowOutput};
use super::source::{ArrivedFrame, ArrivedImu, Player, Source, SyntheticArmband};
use crate::control::{Attitude, Commander, HeliCommands, HeliMode, HeliSetpoint, SafetyState};
use crate::gesture::Gesture;
use crate::hgr::GestureEvent;
use crate::myo::LiveArmband;
use crate::platform::heli::station::SimHeli;
use crate::platform::link::{LinkConfig, LinkState};
use crate::platform::{
    registry, Drive, Platform, PlatformKind, PlatformSettings, Registry, Steer, Step,
};
use crate::profile::{Profile, ProfileFile};
use crate::session::{ImuKind, Record, Recorder, SessionHeader};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod change;
mod record;
mod tick;

pub use change::{ArmState, Change, Hidden, ModelOffer, ModelUpdate, Sight};

/// Seconds between the recording's command and telemetry records (10 Hz, as the charts sample).
pub const TELEMETRY_PERIOD_S: f64 = 0.1;

/// The platform to start on.
#[derive(Debug, Clone)]
pub struct FlightSetup {
    /// The platform kinds there are (the platform key's turn): [`registry::SHIPPED`].
    pub platforms: Registry,
    /// Which platform (a radio one needs `link`; started on the default kind if it cannot be).
    pub platform: PlatformKind,
    /// The radio's settings (heli-xbee).
    pub link: Option<LinkConfig>,
    /// A short vibration of the armband for every gesture that is applied.
    pub vibrate_on_gesture: bool,
}

impl FlightSetup {
    /// The shipped platforms' default (heli-sim), no radio, no vibration.
    pub fn simulated() -> FlightSetup {
        FlightSetup {
            platforms: registry::SHIPPED,
            platform: registry::SHIPPED.default_kind(),
            link: None,
            vibrate_on_gesture: false,
        }
    }
}

/// A profile's command settings, as the platforms take them.
fn settings_of(file: &ProfileFile) -> PlatformSettings {
    PlatformSettings {
        heli: file.heli.unwrap_or_default(),
        ur5: file.ur5.unwrap_or_default(),
        imu: file.imu,
    }
}

/// One window's part of a tick's report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowReport {
    /// The pipeline's output.
    pub output: WindowOutput,
    /// The session time of the window's newest frame, seconds.
    pub session_t: f64,
    /// The labelled gesture there (None: the source has no labels).
    pub truth: Option<Gesture>,
}

/// One gesture event's part of a tick's report: the onset decider's (at any frame) or the
/// window recognizer's (at a window).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventReport {
    /// The event.
    pub event: GestureEvent,
    /// Its data time: when the frame it fired at arrived, seconds on the console's clock.
    pub data_s: f64,
    /// The session time of that frame, seconds.
    pub session_t: f64,
    /// The event reached the platform's mapping (armed, fresh, the watchdog active).
    pub applied: bool,
    /// On a labelled source: seconds of data time after the onset of the labelled span of
    /// its gesture under it (None inside: a wrong event).
    pub delay_s: Option<Option<f64>>,
}

/// What one tick did, for the console to show.
#[derive(Debug, Default)]
pub struct TickReport {
    /// The frames the source handed over, in order.
    pub frames: Vec<ArrivedFrame>,
    /// The IMU samples, in order.
    pub imu: Vec<ArrivedImu>,
    /// The windows that fell due, in order.
    pub windows: Vec<WindowReport>,
    /// The gesture events fired, in order.
    pub events: Vec<EventReport>,
    /// The source's link notes (status line).
    pub notes: Vec<String>,
    /// The live armband failed and was dropped (why): the console picks a fallback source.
    pub live_failed: Option<String>,
    /// The platform's step (None: no step, the tick was empty).
    pub step: Option<Step>,
    /// The recording stopped (why).
    pub recording_stopped: Option<String>,
    /// Gesture events and attitudes the Commander applied this tick (I1's witnesses).
    pub applied_inputs: usize,
}

/// The flight loop. See the module's doc.
pub struct FlightLoop {
    player: Option<Player>,
    synthetic: Option<SyntheticArmband>,
    live: Option<LiveArmband>,
    pipeline: Option<LivePipeline>,
    profile_name: String,
    platform: Box<dyn Platform>,
    platforms: Registry,
    link: Option<LinkConfig>,
    settings: PlatformSettings,
    arm: ArmState,
    /// Why the loop is in [`ArmState::Disarmed`], for the status line: the operator's key,
    /// the start on a real machine, or a new platform.
    quiet_why: &'static str,
    armband_streaming: bool,
    radio_connected: bool,
    sight: Sight,
    safety: SafetyState,
    recorder: Option<Recorder>,
    clock_s: f64,
    vibrate_on_gesture: bool,
    /// A disarm not said on the status line yet.
    unsaid: Option<Change>,
    /// A learned model waiting for the next disarm.
    waiting: Option<ModelUpdate>,
    /// A waiting model went into use at a disarm, not said yet.
    swapped_unsaid: bool,
    /// Gesture events and attitudes the Commanders applied since start.
    applied_inputs: u64,
}

impl FlightLoop {
    /// A loop over `player` and `synthetic` (the first present one is the source, after a live
    /// armband), recognising with `profile` (None: no recognition; a profile whose pipeline
    /// cannot be built is named unusable), on the platform `setup` names. A simulated platform
    /// starts armed (the bare console flies its demo); a real one starts disarmed.
    pub fn new(
        setup: FlightSetup,
        player: Option<Player>,
        synthetic: Option<SyntheticArmband>,
        profile: Option<(String, Profile)>,
    ) -> FlightLoop {
        let (profile_name, pipeline) = match profile {
            Some((name, p)) => match LivePipeline::new(p) {
                Ok(pl) => (name, Some(pl)),
                Err(e) => (format!("{name} (unusable: {e})"), None),
            },
            None => ("none".into(), None),
        };
        let settings = pipeline
            .as_ref()
            .map(|p| settings_of(&p.profile.file))
            .unwrap_or_default();
        // A kind that cannot start (a radio one without a port) starts the registry's default;
        // a registry whose default needs something starts the simulated helicopter.
        let platform = setup
            .platform
            .start(&settings, setup.link.as_ref())
            .or_else(|_| (setup.platforms.default_kind()).start(&settings, setup.link.as_ref()))
            .unwrap_or_else(|_| Box::new(SimHeli::new(&settings)));
        let arm = if platform.kind().real {
            ArmState::Disarmed
        } else {
            ArmState::Armed
        };
        FlightLoop {
            player,
            synthetic,
            live: None,
            pipeline,
            profile_name,
            platform,
            platforms: setup.platforms,
            link: setup.link,
            settings,
            arm,
            quiet_why: "at start",
            armband_streaming: false,
            radio_connected: false,
            sight: Sight::Shown,
            safety: SafetyState::NoInput,
            recorder: None,
            clock_s: 0.0,
            vibrate_on_gesture: setup.vibrate_on_gesture,
            unsaid: None,
            waiting: None,
            swapped_unsaid: false,
            applied_inputs: 0,
        }
    }

    // ---- what the console reads ----

    /// The arm state.
    pub fn arm_state(&self) -> ArmState {
        self.arm
    }

    /// Why the loop is disarmed in [`ArmState::Disarmed`] ("by you", "at start", "new
    /// platform"), for the status line.
    pub fn quiet_why(&self) -> &'static str {
        self.quiet_why
    }

    /// Setpoints follow the operator.
    pub fn armed(&self) -> bool {
        self.arm == ArmState::Armed
    }

    /// The stop or the interlock disarmed (its safe command left then) and the operator has
    /// not armed since.
    pub fn stopped(&self) -> bool {
        matches!(self.arm, ArmState::Stopped | ArmState::Interlocked(_))
    }

    /// The interlock disarmed (not the stop key).
    pub fn interlocked(&self) -> bool {
        matches!(self.arm, ArmState::Interlocked(_))
    }

    /// The recognition pipeline, the model in use (None: no profile).
    pub fn pipeline(&self) -> Option<&LivePipeline> {
        self.pipeline.as_ref()
    }

    /// The profile's display name.
    pub fn profile_name(&self) -> &str {
        &self.profile_name
    }

    /// The replayed session, when there is one (its labels are the console's to edit; its
    /// playhead and speed move only through the loop: [`FlightLoop::seek`] …).
    pub fn player(&self) -> Option<&Player> {
        self.player.as_ref()
    }

    /// [`FlightLoop::player`], to edit its labels.
    pub fn player_mut(&mut self) -> Option<&mut Player> {
        self.player.as_mut()
    }

    /// The practice armband, when it is in use.
    pub fn synthetic(&self) -> Option<&SyntheticArmband> {
        self.synthetic.as_ref()
    }

    /// The practice armband, to cue its wearer (what the wearer does is the source's data,
    /// not what drives the platform: the model still reads it).
    pub fn synthetic_mut(&mut self) -> Option<&mut SyntheticArmband> {
        self.synthetic.as_mut()
    }

    /// The live armband, when it is in use.
    pub fn live(&self) -> Option<&LiveArmband> {
        self.live.as_ref()
    }

    /// The live armband, to wait for its data ([`LiveArmband::ready`]: the terminal loop wakes
    /// on it); what the console uses as its source changes only through the loop's requests.
    pub fn live_mut(&mut self) -> Option<&mut LiveArmband> {
        self.live.as_mut()
    }

    /// The source frames come from: the live armband, else the synthetic one, else the replay.
    pub fn source(&self) -> Option<&dyn Source> {
        if let Some(l) = &self.live {
            return Some(l);
        }
        if let Some(s) = &self.synthetic {
            return Some(s);
        }
        self.player.as_ref().map(|p| p as &dyn Source)
    }

    fn source_mut(&mut self) -> Option<&mut dyn Source> {
        if let Some(l) = &mut self.live {
            return Some(l);
        }
        if let Some(s) = &mut self.synthetic {
            return Some(s);
        }
        self.player.as_mut().map(|p| p as &mut dyn Source)
    }

    /// The replay is the source (no armband, live or practice).
    pub fn replaying(&self) -> bool {
        self.live.is_none() && self.synthetic.is_none() && self.player.is_some()
    }

    /// The platform.
    pub fn platform(&self) -> &dyn Platform {
        self.platform.as_ref()
    }

    /// The platform kinds there are, in the platform key's turn.
    pub fn platforms(&self) -> Registry {
        self.platforms
    }

    /// The helicopter's Commander (None: the platform is not a helicopter).
    pub fn heli_commander(&self) -> Option<&Commander<HeliCommands>> {
        self.platform.status().heli.map(|h| h.commander)
    }

    /// The platform's Commander, which recognition reaches.
    pub fn steering(&self) -> &dyn Steer {
        self.platform.steering()
    }

    fn steer(&mut self) -> &mut dyn Steer {
        self.platform.steering_mut()
    }

    /// The watchdog's state at the last tick.
    pub fn safety(&self) -> SafetyState {
        self.safety
    }

    /// The last helicopter setpoint handed to the platform and when (console seconds; None:
    /// none yet, or not a helicopter).
    pub fn last_command(&self) -> Option<(f64, HeliSetpoint)> {
        self.platform.status().heli.and_then(|h| h.last_handed)
    }

    /// The radio's settings, when a port was given.
    pub fn link_config(&self) -> Option<&LinkConfig> {
        self.link.as_ref()
    }

    /// The profile's command settings, as the platforms take them.
    pub fn settings(&self) -> PlatformSettings {
        self.settings
    }

    /// What the operator sees, as last told.
    pub fn sight(&self) -> Sight {
        self.sight
    }

    /// The file being recorded (None: not recording).
    pub fn recording(&self) -> Option<&Path> {
        self.recorder.as_ref().map(Recorder::path)
    }

    /// Gesture events and attitudes the Commanders applied since start: the only inputs that
    /// move a setpoint while armed (I1).
    pub fn applied_inputs(&self) -> u64 {
        self.applied_inputs
    }

    /// A learned model waits for the next disarm.
    pub fn model_waiting(&self) -> bool {
        self.waiting.is_some()
    }

    /// A disarm the status line has not said yet (taken once).
    pub fn take_unsaid(&mut self) -> Option<Change> {
        self.unsaid.take()
    }

    /// A learned model went into use at a disarm and the status line has not said so (once).
    pub fn take_swapped(&mut self) -> bool {
        std::mem::take(&mut self.swapped_unsaid)
    }

    /// Source seconds per console second: a playing replay's speed (when it is the source),
    /// else 1 (the live and practice armbands run in real time; a paused replay sends nothing).
    pub fn source_rate(&self) -> f64 {
        match (&self.live, &self.synthetic, &self.player) {
            (None, None, Some(p)) if !p.paused() => p.speed(),
            _ => 1.0,
        }
    }

    // ---- arming (one state, one place) ----

    /// Arm: refused (with why) when `console_refusal` says so (the console's own pre-arm
    /// checks: a calibration screen, a text field, work in flight), when the platform is out
    /// of sight, when the radio link is not connected, or when the platform's pose is not
    /// known. Arming starts from the platform's present hold (I2): it never moves it.
    pub fn arm(&mut self, console_refusal: Option<&str>) -> Result<(), String> {
        if let Some(why) = console_refusal {
            return Err(why.to_string());
        }
        if let Sight::Hidden(h) = self.sight {
            return Err(format!("the platform is out of sight ({})", h.describe()));
        }
        if let Some(link) = self.platform.link_now() {
            if link.state != LinkState::Connected {
                return Err(format!(
                    "the radio link is {}: arm once it connects",
                    link.state.label()
                ));
            }
        }
        if !self.platform.pose_known() {
            return Err(format!(
                "no telemetry from {} yet: its pose is unknown",
                self.platform.kind().name
            ));
        }
        self.follow_hold();
        // A correction never reaches back before the arming (I2).
        self.steer().forget_undo();
        self.arm = ArmState::Armed;
        Ok(())
    }

    /// The operator disarms: the safe command leaves now (once), then nothing; the platform
    /// holds by itself.
    pub fn disarm_by_operator(&mut self) {
        if self.armed() {
            self.make_safe_now();
            self.arm = ArmState::Disarmed;
            self.quiet_why = "by you";
            self.on_disarm();
        }
    }

    /// The stop: the safe command leaves now and every tick until the operator arms (I5).
    pub fn stop(&mut self) {
        self.make_safe_now();
        self.arm = ArmState::Stopped;
        self.on_disarm();
    }

    /// The interlock (I3): `change` is about to alter what drives the platform. When armed,
    /// the safe command leaves now (once: the board's own hold follows) and nothing more until the
    /// operator arms again; true when it
    /// disarmed (the status line says so: [`FlightLoop::take_unsaid`]).
    pub fn disarm(&mut self, change: Change) -> bool {
        if !self.armed() {
            return false;
        }
        self.make_safe_now();
        self.arm = ArmState::Interlocked(change);
        self.unsaid = Some(change);
        self.on_disarm();
        true
    }

    /// Whatever waited for a disarm goes into use now.
    fn on_disarm(&mut self) {
        if let Some(update) = self.waiting.take() {
            self.apply_model(update);
            self.swapped_unsaid = true;
        }
        self.follow_hold();
        self.steer().forget_undo();
    }

    /// What the operator sees now (I4): hidden while armed disarms.
    pub fn set_sight(&mut self, sight: Sight) {
        self.sight = sight;
        if let Sight::Hidden(h) = sight {
            self.disarm(Change::OutOfSight(h));
        }
    }

    /// While disarmed the Commanders follow the pose the platform holds (I2): the helicopter's
    /// setpoint is its hold, the UR5's reference its tool where it stands.
    fn follow_hold(&mut self) {
        if self.armed() {
            return;
        }
        self.platform.follow_hold();
    }

    /// The safe command to the platform at once.
    pub fn make_safe_now(&mut self) {
        self.platform.make_safe_now(self.clock_s);
    }

    /// The helicopter's mode key: refused while disarmed (the mode is part of the setpoint,
    /// which changes only while armed, I1) and on a platform without modes.
    pub fn toggle_mode(&mut self) -> Result<HeliMode, String> {
        self.platform.mode().map_err(str::to_string)?;
        if !self.armed() {
            return Err(
                "disarmed: the mode is part of the setpoint, which changes only while armed".into(),
            );
        }
        let mode = self
            .platform
            .toggle_mode()
            .ok_or_else(|| "this platform has no modes".to_string())?;
        // The operator's own command, as a fist would be.
        self.applied_inputs += 1;
        self.record_event(Record::Mode {
            t: 0.0,
            mode: mode.label().to_lowercase(),
        });
        Ok(mode)
    }

    // ---- what drives the platform: each change disarms first (I3) ----

    /// Use the live armband from now on (replay and practice sources rest).
    pub fn use_live(&mut self, live: LiveArmband) {
        self.disarm(Change::Source);
        self.live = Some(live);
        self.reset_pipeline();
    }

    /// Let the live armband go (the caller stops it off the loop).
    pub fn take_live(&mut self) -> Option<LiveArmband> {
        self.disarm(Change::Source);
        let live = self.live.take();
        self.reset_pipeline();
        live
    }

    /// Replay `player` from now on (the practice armband rests); the old replay is handed
    /// back (to be freed off the loop).
    pub fn use_player(&mut self, player: Player) -> Option<Player> {
        self.disarm(Change::Source);
        self.synthetic = None;
        self.reset_pipeline();
        self.player.replace(player)
    }

    /// A replay to fall back on when no source is left (kept out of the way of any source in
    /// use: it becomes the source only when there is none).
    pub fn fall_back_to(&mut self, player: Player) {
        if self.live.is_none() && self.player.is_none() && self.synthetic.is_none() {
            self.disarm(Change::Source);
            self.player = Some(player);
            self.reset_pipeline();
        }
    }

    /// Use the practice armband from now on (the caller releases a live armband first).
    pub fn use_synthetic(&mut self, synthetic: SyntheticArmband) {
        self.disarm(Change::Source);
        self.synthetic = Some(synthetic);
        self.reset_pipeline();
    }

    /// Move the replay's playhead to `t_s` (session seconds): the data that drives the
    /// platform jumps, so this disarms; the pipeline starts its windows afresh.
    pub fn seek(&mut self, t_s: f64) {
        if self.player.is_none() {
            return;
        }
        self.disarm(Change::Seek);
        if let Some(p) = &mut self.player {
            p.seek(t_s);
        }
        self.reset_pipeline();
    }

    /// Set the replay's speed (clamped to 0.25 … 8×); returns the speed in force.
    pub fn set_speed(&mut self, speed: f64) -> Option<f64> {
        self.player.as_ref()?;
        self.disarm(Change::Speed);
        let p = self.player.as_mut()?;
        p.set_speed(speed);
        Some(p.speed())
    }

    /// Pause or resume the replay; returns whether it is paused now.
    pub fn toggle_pause(&mut self) -> Option<bool> {
        self.player.as_ref()?;
        self.disarm(Change::Pause);
        let p = self.player.as_mut()?;
        let paused = !p.paused();
        p.set_paused(paused);
        Some(paused)
    }

    /// Another profile in use (its command settings with it): the old pipeline is handed back
    /// (to be freed off the loop). Whatever learned model waited is dropped: it was learned on
    /// the old one.
    pub fn use_profile(&mut self, name: String, pipeline: LivePipeline) -> Option<LivePipeline> {
        self.disarm(Change::Profile);
        self.waiting = None;
        self.use_profile_settings(&pipeline.profile.file);
        self.profile_name = name;
        self.pipeline.replace(pipeline)
    }

    /// Take a profile's command settings into use: the helicopter's steps and gains, the UR5's,
    /// and the forearm's neutral pose and range (defaults where the profile has none). A UR5 in
    /// use keeps its settings until it is switched to again.
    fn use_profile_settings(&mut self, file: &ProfileFile) {
        self.settings = settings_of(file);
        self.platform.use_settings(&self.settings);
    }

    /// New weights, a saved file or a rotation for the profile in use. A learned model
    /// ([`ModelUpdate::learned`]) offered while armed waits for the next disarm; anything else
    /// disarms first (I3).
    pub fn offer_model(&mut self, update: ModelUpdate) -> ModelOffer {
        if self.pipeline.is_none() {
            return ModelOffer::NoProfile;
        }
        if update.learned && self.armed() {
            self.waiting = Some(update);
            return ModelOffer::Waiting;
        }
        self.disarm(update.why);
        // A later offer replaces one that waited (it is newer).
        self.waiting = None;
        self.apply_model(update);
        ModelOffer::InUse
    }

    fn apply_model(&mut self, update: ModelUpdate) {
        let Some(pl) = &mut self.pipeline else {
            return;
        };
        // New pods (a rotation) make new windows; a new model only new votes.
        if update.rotation.is_some() {
            pl.reset();
        } else {
            pl.reset_recognizer();
        }
        if let Some((net, varmap)) = update.model {
            // A swap, never a copy into the weights in use: nothing writes to a model while it
            // recognises, and the old one goes when its last handle does.
            pl.profile.net = net;
            pl.profile.varmap = varmap;
        }
        if let Some((rotation, estimate)) = update.rotation {
            pl.rotation = rotation;
            pl.rotation_estimate = estimate;
        }
        let settings = update.file.as_deref().map(|f| {
            let changed = f.heli != pl.profile.file.heli
                || f.ur5 != pl.profile.file.ur5
                || f.imu != pl.profile.file.imu;
            pl.set_file(f.clone());
            changed.then(|| f.clone())
        });
        if let Some(Some(file)) = settings {
            self.use_profile_settings(&file);
        }
    }

    /// The next platform in the registry's turn whose needs are met (one over a radio only
    /// once a port is known), disarmed; the kind for the status line's words (the console
    /// adds how to arm).
    pub fn next_platform(&mut self) -> Result<PlatformKind, String> {
        // Armed, the disarm sends the old platform its safe command; disarmed, nothing leaves.
        self.disarm(Change::Platform);
        let next = self
            .platforms
            .next_after(self.platform.kind(), self.link.is_some());
        self.switch_to(next)?;
        Ok(next)
    }

    /// Fly the radio platform (the one in use if it has a radio, else the registry's first
    /// that does) over `port` from now on, disarmed.
    pub fn use_port(&mut self, port: &str) -> Result<PlatformKind, String> {
        self.disarm(Change::Platform);
        let mut link = self.link.clone().unwrap_or_else(|| LinkConfig::new(port));
        link.port = port.to_string();
        self.link = Some(link);
        let kind = self
            .platforms
            .radio_kind(self.platform.kind())
            .ok_or_else(|| "no platform here uses a radio".to_string())?;
        self.switch_to(kind)?;
        Ok(kind)
    }

    /// A new platform of `kind`, at its rest pose with its own Commander at rest there,
    /// disarmed.
    fn switch_to(&mut self, kind: PlatformKind) -> Result<(), String> {
        self.platform = kind.start(&self.settings, self.link.as_ref())?;
        self.arm = ArmState::Disarmed;
        self.quiet_why = "new platform";
        self.radio_connected = false;
        Ok(())
    }

    fn reset_pipeline(&mut self) {
        if let Some(pl) = &mut self.pipeline {
            pl.reset();
        }
    }
}

/// The device name a recording of the practice armband carries in its header (its EMG is
/// synthetic: no armband was worn).
pub const PRACTICE_DEVICE: &str = "practice armband (synthetic EMG)";
