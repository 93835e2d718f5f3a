//! The console's state and how it changes: `App::update(action)` for what the operator asks,
//! `App::advance(dt_s)` for time passing (frames from the source through the pipeline, the
//! Commander and its watchdog, the platform). Replay, picker and help actions go to those
//! components, and the App carries out the effects they hand back. No terminal here: `draw`
//! renders an `App`, the terminal loop and the script runner drive one.

mod armband;
mod components;
pub mod interlock;
pub mod jobs;
mod quit;
mod route;
mod shown;

pub use quit::QuitQuestion;

use super::action::Action;
use super::effect::Effect;
use super::help::Help;
use super::keymap::{Key, Keymap, Scope};
pub use super::pickers::{PickItem, Picker, PickerKind};
use super::replay::Replay;
use crate::control::{Attitude, HeliSetpoint, SafetyState};
use crate::gesture::Gesture;
use crate::platform::heli::HeliTelemetry;
use crate::platform::link::LinkConfig;
use crate::platform::{PlatformKind, Registry, Steer};
use crate::profile::Profile;
use crate::runtime::flight::{FlightLoop, FlightSetup, Hidden, Sight};
use crate::runtime::source::{Player, Source};
use crate::runtime::{LivePipeline, WindowOutput};
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use interlock::Change;
use std::collections::VecDeque;
use std::path::PathBuf;

/// Smallest terminal the console lays out in (columns, rows).
pub const MIN_SIZE: (u16, u16) = (80, 24);

/// Seconds of history the Operate screen keeps (timeline and charts).
pub const HISTORY_S: f64 = 20.0;

/// The screens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
    /// Fly.
    Operate,
    /// Calibrate a user.
    Calibrate,
    /// Replay and annotate.
    Replay,
}

impl Screen {
    /// The keymap table of this screen.
    pub fn scope(self) -> Scope {
        match self {
            Screen::Operate => Scope::Operate,
            Screen::Calibrate => Scope::Calibrate,
            Screen::Replay => Scope::Replay,
        }
    }
}

/// One point of the platform charts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryPoint {
    /// Console time, seconds.
    pub t: f64,
    /// Measured travel, elevation, pitch, degrees (None: no telemetry).
    pub angles: Option<[f64; 3]>,
    /// The setpoint in force (None: nothing sent).
    pub setpoint: Option<HeliSetpoint>,
}

/// One window on the timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimelinePoint {
    /// Console time, seconds.
    pub t: f64,
    /// Predicted gesture.
    pub predicted: Gesture,
    /// The labelled gesture at that point of the replay (None: no labels).
    pub truth: Option<Gesture>,
}

/// How long after its labelled onset the last event fired, on a source with labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventDelay {
    /// The event's gesture.
    pub gesture: Gesture,
    /// Seconds of data time from the onset of the labelled span under the event to the
    /// event's window end; `None` when no span of that gesture is under it (a wrong event).
    pub delay_s: Option<f64>,
}

/// A recognised gesture event on the timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventPoint {
    /// Console time, seconds.
    pub t: f64,
    /// The gesture.
    pub gesture: Gesture,
    /// Its confidence.
    pub confidence: f32,
    /// Whether it reached the platform (armed and the watchdog active).
    pub applied: bool,
    /// The network's correction of the onset decider's event (the platform undid that one).
    pub corrects: bool,
}

/// Console settings from the command line.
pub struct ConsoleConfig {
    /// The keymap in force.
    pub keymap: Keymap,
    /// Where recordings go when no --record file is given.
    pub sessions_dir: PathBuf,
    /// --record FILE: start recording there at once.
    pub record: Option<PathBuf>,
    /// The session file being replayed (for saving labels); None for the bundled demo.
    pub session_path: Option<PathBuf>,
    /// The XBee link settings, when a port was given.
    pub link: Option<LinkConfig>,
    /// The platform to start on.
    pub platform: PlatformKind,
    /// The platform kinds there are, in the platform key's turn.
    pub platforms: Registry,
    /// Where calibrated profiles are saved (`profiles/`).
    pub profiles_dir: PathBuf,
    /// Training settings for calibration.
    pub calibration_hyper: crate::hgr::Hyper,
    /// Scripts and tests: hide wall-clock measures and the live network's figures (Q-values,
    /// their bars, the confidence), so screens are reproducible on any CPU.
    pub deterministic: bool,
    /// Colours on (NO_COLOR unset).
    pub color: bool,
    /// A message for the status line at start (e.g. why the armband is not in use).
    pub startup_note: Option<String>,
    /// The armband to pick (MAC or name) when the live source starts.
    pub device: Option<String>,
    /// A short vibration of the armband for every gesture that is applied.
    pub vibrate_on_gesture: bool,
}

pub use crate::runtime::flight::PRACTICE_DEVICE;

/// The console.
pub struct App {
    /// Settings.
    pub config: ConsoleConfig,
    /// Current screen.
    pub screen: Screen,
    /// The help overlay.
    pub help: Help,
    /// A picker overlay, when open.
    pub picker: Option<Picker>,
    /// Quit requested.
    pub quit: bool,
    /// The quit question waiting for its answer (unsaved takes or labels); the next key
    /// answers it.
    pub quit_asked: Option<quit::QuitQuestion>,
    /// A session picked while the labels were unsaved, waiting for the question's answer
    /// (its file, None: the bundled demo; its label).
    pub pending_session: Option<(Option<PathBuf>, String)>,
    /// A profile picked while a recalibration's takes were unsaved, waiting likewise.
    pub pending_profile: Option<(Option<PathBuf>, String)>,
    /// Console time since start, seconds (simulated in scripts).
    pub clock_s: f64,
    /// The flight loop: the sources, the model in use, the Commanders, the platform, the arm
    /// state and the recorder. The console reads it to draw and sends it requests.
    pub flight: FlightLoop,
    /// Sync take, feedback learning, undo.
    pub adapt: super::adapt::AdaptState,
    /// Slow work on worker threads (session and profile loads, the armband's stop, armband
    /// scans, the components' training, recalibration and feedback updates), reporting
    /// through one channel that `advance` drains once per tick.
    pub jobs: jobs::Jobs,
    /// The calibration in progress.
    pub calibration: super::calibrate::Calibration,
    /// The interlock's word, joined to every status message of the same action or tick.
    pub(crate) interlock_note: Option<String>,
    /// EMG envelope per channel, 0..1.
    pub envelope: [f32; 8],
    /// Latest forearm attitude.
    pub attitude: Option<Attitude>,
    /// Latest window output.
    pub last_output: Option<WindowOutput>,
    /// Windows of the last [`HISTORY_S`].
    pub timeline: VecDeque<TimelinePoint>,
    /// Gesture events of the last [`HISTORY_S`].
    pub events: VecDeque<EventPoint>,
    /// The last event's delay after its labelled onset (only when the source has labels).
    pub last_event_delay: Option<EventDelay>,
    /// The right events' delays (seconds) since the session and profile named here ("SESSION
    /// with PROFILE") began: Operate shows their running median beside the last one.
    pub session_delays: (Option<String>, Vec<f64>),
    /// Platform chart history.
    pub history: VecDeque<HistoryPoint>,
    /// Status message and when it was set.
    pub message: Option<(f64, String)>,
    /// Mean pipeline latency per window, seconds (wall clock).
    pub latency_s: Option<f64>,
    /// Frames per second measured over the last 2 s of console time.
    pub emg_rate_hz: f64,
    /// IMU samples per second measured likewise.
    pub imu_rate_hz: f64,
    rate_window: VecDeque<(f64, bool)>,
    /// The Replay screen (transport and label editing).
    pub replay: Replay,
    next_history: f64,
    /// Terminal size (columns, rows) the console is drawn at (None: not drawn yet); below
    /// [`MIN_SIZE`] only the stop and quit keys act, and the platform is out of sight.
    pub size: Option<(u16, u16)>,
    /// The bundled general model (the quick and none calibrations start from it; None if it
    /// did not load, then only the full calibration works).
    pub general: Option<Profile>,
}

impl App {
    /// A console over `player` (None: no source) and `profile` (None: no recognition).
    pub fn new(
        config: ConsoleConfig,
        player: Option<Player>,
        synthetic: Option<crate::runtime::source::SyntheticArmband>,
        profile: Option<(String, Profile)>,
    ) -> App {
        let setup = FlightSetup {
            platforms: config.platforms,
            platform: config.platform,
            link: config.link.clone(),
            vibrate_on_gesture: config.vibrate_on_gesture,
        };
        let flight = FlightLoop::new(setup, player, synthetic, profile);
        let mut message = config.startup_note.clone().map(|m| (0.0, m));
        let kind = flight.platform().kind();
        if kind.real {
            // A real machine: start disarmed.
            message = Some((0.0, switch_words(kind, &config.keymap, None)));
        }
        let mut app = App {
            screen: Screen::Operate,
            help: Help::default(),
            picker: None,
            quit: false,
            quit_asked: None,
            pending_session: None,
            pending_profile: None,
            clock_s: 0.0,
            flight,
            adapt: Default::default(),
            jobs: Default::default(),
            calibration: super::calibrate::Calibration::new(config.calibration_hyper),
            interlock_note: None,
            envelope: [0.0; 8],
            attitude: None,
            last_output: None,
            timeline: VecDeque::new(),
            events: VecDeque::new(),
            last_event_delay: None,
            session_delays: (None, Vec::new()),
            history: VecDeque::new(),
            message,
            latency_s: None,
            emg_rate_hz: 0.0,
            imu_rate_hz: 0.0,
            rate_window: VecDeque::new(),
            replay: Replay::default(),
            next_history: 0.0,
            size: None,
            general: super::bundled::general_profile().ok(),
            config,
        };
        if let Some(path) = app.config.record.clone() {
            app.start_recording(path);
        }
        app
    }

    /// The platform's display name.
    pub fn platform_name(&self) -> &'static str {
        self.flight.platform().kind().name
    }

    /// The radio link's state at the last tick (None: no radio link on this platform).
    pub fn radio_link_state(&self) -> Option<crate::platform::link::LinkState> {
        self.flight.platform().status().link.map(|s| s.state)
    }

    /// The helicopter's latest telemetry (None: none yet, or not a helicopter).
    pub fn telemetry(&self) -> Option<HeliTelemetry> {
        self.flight
            .platform()
            .status()
            .heli
            .and_then(|h| h.telemetry)
    }

    /// The Commander recognition reaches, to read (the view's confidence floor).
    pub fn steering(&self) -> &dyn Steer {
        self.flight.steering()
    }

    /// The source frames come from: the live armband, else the synthetic one, else the replay.
    pub fn source(&self) -> Option<&dyn Source> {
        self.flight.source()
    }

    /// The replayed session, if any.
    pub fn player(&self) -> Option<&Player> {
        self.flight.player()
    }

    /// The recognition pipeline in use (None: no profile).
    pub fn pipeline(&self) -> Option<&LivePipeline> {
        self.flight.pipeline()
    }

    /// The profile's display name.
    pub fn profile_name(&self) -> &str {
        self.flight.profile_name()
    }

    /// Setpoints follow the operator.
    pub fn armed(&self) -> bool {
        self.flight.armed()
    }

    /// The safe command is held (the stop, or the interlock) until the operator arms.
    pub fn stopped(&self) -> bool {
        self.flight.stopped()
    }

    /// The watchdog's state at the last tick.
    pub fn safety(&self) -> SafetyState {
        self.flight.safety()
    }

    /// The last helicopter setpoint handed to the platform and when (console seconds).
    pub fn last_command(&self) -> Option<(f64, HeliSetpoint)> {
        self.flight.last_command()
    }

    /// True while recording.
    pub fn recording(&self) -> Option<&std::path::Path> {
        self.flight.recording()
    }

    pub(crate) fn say(&mut self, text: impl Into<String>) {
        let mut text = text.into();
        // The interlock's word stays on screen beside whatever else this action or tick says,
        // unless that already says the platform is disarmed (each disarm is said once).
        if let Some(note) = &self.interlock_note {
            if !text.to_lowercase().contains("disarm") {
                text = format!("{text} — {note}");
            }
        }
        self.message = Some((self.clock_s, text));
    }

    /// The keymap scope in force (help overlay, else the screen).
    pub fn scope(&self) -> Scope {
        if self.picker.is_some() {
            Scope::Picker
        } else if self.help.open {
            Scope::Help
        } else {
            self.screen.scope()
        }
    }

    /// A terminal key. Whatever owns the keyboard takes it, in this order: the quit question
    /// (y / n / Esc), a terminal below [`MIN_SIZE`] (nothing to see, so only stop and quit
    /// act), an overlay (a picker or the help: its own keys only), an open text field (every
    /// printable key is text, space included; Enter accepts, Esc cancels, ctrl-c quits), else
    /// the keymap of the screen. The stop key acts under every one of them but the text field:
    /// no key typed into a field ever runs a command, and the interlock disarmed the platform
    /// when the field opened, so no stop is needed there.
    pub fn handle_key(&mut self, event: KeyEvent) {
        let Some(key) = Key::from_event(&event) else {
            return;
        };
        let global = self.config.keymap.action(Scope::Global, key);
        if self.quit_asked.is_some() {
            let ctrl = event.modifiers.contains(KeyModifiers::CONTROL);
            match event.code {
                // The stop is never held up by a question: stop, and stay.
                _ if global == Some(Action::Stop) => {
                    self.quit_asked = None;
                    self.update(Action::Stop);
                }
                KeyCode::Char('y' | 'Y') if !ctrl => self.answer_quit(Some(true)),
                KeyCode::Char('n' | 'N') if !ctrl => self.answer_quit(Some(false)),
                _ => self.answer_quit(None),
            }
            return;
        }
        if self.too_small() {
            if let Some(a @ (Action::Stop | Action::Quit)) = global {
                self.update(a);
            }
            return;
        }
        if self.picker.is_some() || self.help.open {
            if let Some(action) = self.config.keymap.overlay_action(self.scope(), key) {
                self.update(action);
            }
            return;
        }
        if self.text_field_open() {
            self.text_key(&event, key);
            return;
        }
        if let Some(action) = self.config.keymap.action(self.scope(), key) {
            self.update(action);
        }
    }

    /// The terminal is below [`MIN_SIZE`]: the screen only says so.
    pub fn too_small(&self) -> bool {
        self.size
            .is_some_and(|(w, h)| w < MIN_SIZE.0 || h < MIN_SIZE.1)
    }

    /// Leave now: the platform gets its safe command, a recording is finished.
    pub(crate) fn quit_now(&mut self) {
        self.stop_platform();
        self.stop_recording();
        self.quit = true;
    }

    fn text_key(&mut self, event: &KeyEvent, key: Key) {
        let ctrl = event.modifiers.contains(KeyModifiers::CONTROL);
        let calibrating = self.calibrate_typing();
        match event.code {
            KeyCode::Char('c') if ctrl => self.update(Action::Quit),
            KeyCode::Char(c) if !ctrl && calibrating => self.calibrate_text(Some(c)),
            KeyCode::Char(c) if !ctrl => self.update(Action::Char(c)),
            KeyCode::Backspace if calibrating => self.calibrate_text(None),
            KeyCode::Backspace => self.update(Action::Backspace),
            KeyCode::Enter if calibrating => self.update(Action::StartTake),
            KeyCode::Enter => self.update(Action::Enter),
            KeyCode::Esc => self.update(Action::Back),
            // The calibration's setup keeps its own keys beside the name.
            KeyCode::Up if calibrating => self.update(Action::MoreReps),
            KeyCode::Down if calibrating => self.update(Action::FewerReps),
            KeyCode::Tab if calibrating => self.update(Action::Recalibrate),
            KeyCode::Left if calibrating => self.update(Action::NudgeEarlier),
            KeyCode::Right if calibrating => self.update(Action::NudgeLater),
            KeyCode::F(_) => {
                if let Some(a) = self.config.keymap.action(Scope::Global, key) {
                    self.update(a);
                }
            }
            _ => {}
        }
    }

    /// Apply one action, then tell the flight loop what the operator sees now (hidden while
    /// armed disarms it) and say any disarm the action caused that is not said yet.
    pub fn update(&mut self, action: Action) {
        self.apply(action);
        self.after_change();
        self.interlock_note = None;
    }

    /// The terminal was resized to `cols` × `rows`: below [`MIN_SIZE`] the platform is out of
    /// sight.
    pub fn resize(&mut self, cols: u16, rows: u16) {
        self.size = Some((cols, rows));
        self.after_change();
        self.interlock_note = None;
    }

    /// Where the operator's view stands: whether the platform's panel is on screen.
    pub fn sight(&self) -> Sight {
        if self.too_small() {
            Sight::Hidden(Hidden::TooSmall)
        } else if self.quit_asked.is_some() {
            Sight::Hidden(Hidden::Question)
        } else if self.picker.is_some() || self.help.open {
            Sight::Hidden(Hidden::Overlay)
        } else if self.screen != Screen::Operate {
            Sight::Hidden(Hidden::NoPanel)
        } else {
            Sight::Shown
        }
    }

    /// After an action or a tick: the flight loop learns what is in sight, and a disarm it
    /// made by itself (out of sight, a link lost, a learned model's swap) is said.
    fn after_change(&mut self) {
        self.flight.set_sight(self.sight());
        if let Some(change) = self.flight.take_unsaid() {
            self.say_disarmed(change);
        }
        if self.flight.take_swapped() {
            self.say(
                "the model that waited for the disarm is in use now (feedback learning: u undoes)",
            );
        }
    }

    /// Load the profile in `dir` (None: the bundled demo) on a worker: disarmed from now on, on
    /// the old profile until the new one is loaded (or the load fails).
    pub(crate) fn load_profile(&mut self, dir: Option<PathBuf>, label: String) {
        use jobs::{JobKind, Running};
        let spec = dir.map(|d| d.display().to_string());
        self.interlock(Change::Profile);
        let profiles = self.config.profiles_dir.clone();
        let job = Running::new(
            JobKind::Profile,
            format!("loading profile {label}"),
            &label,
            self.clock_s,
        );
        self.start_job(job, move || jobs::load_profile_job(spec, profiles));
    }

    /// Read `file` (None: the bundled demo) on a worker and replay it: disarmed from now on,
    /// on the old source until the new one is read (or reading fails).
    pub(crate) fn load_session(&mut self, file: Option<PathBuf>, label: String) {
        use jobs::{JobKind, Running};
        self.interlock(Change::Source);
        let job = Running::new(
            JobKind::Session,
            format!("loading {label}"),
            &label,
            self.clock_s,
        );
        self.start_job(job, move || jobs::load_session_job(file, label));
    }

    fn show(&mut self, screen: Screen) {
        if screen != self.screen {
            self.interlock(Change::Screen);
        }
        if self.screen == Screen::Calibrate && screen != Screen::Calibrate {
            let fx = self.calibration.leave(&self.config.keymap);
            self.apply_effects(fx);
        }
        self.screen = screen;
        self.help.close();
    }

    /// The next platform in the registry's turn (one over a radio once a port is known).
    /// Every switch disarms (the interlock); the operator arms the new one.
    fn next_platform(&mut self) {
        self.interlock(Change::Platform);
        match self.flight.next_platform() {
            Ok(kind) => {
                // The last of the turn says how a radio platform left out joins it.
                let platforms = self.flight.platforms();
                let last = platforms.entries().last().is_some_and(|e| *e == kind);
                let left_out = (last && self.flight.link_config().is_none())
                    .then(|| platforms.names(|e| e.radio))
                    .filter(|names| !names.is_empty());
                let words = switch_words(kind, &self.config.keymap, left_out.as_deref());
                self.say(words);
            }
            Err(why) => self.say(why),
        }
    }

    /// The safe command to the platform at once.
    pub(crate) fn make_safe_now(&mut self) {
        self.flight.make_safe_now();
    }

    fn stop_platform(&mut self) {
        self.flight.stop();
    }

    /// A replay transport request (play/pause, speed, seek) from the Replay component: the
    /// flight loop moves the replay, disarming first (the data that drives changes).
    fn transport(&mut self, t: super::effect::Transport) {
        use super::effect::Transport;
        let change = match t {
            Transport::SeekTo(_) | Transport::SeekBy(_) => Change::Seek,
            Transport::PlayPause => Change::Pause,
            Transport::Faster | Transport::Slower => Change::Speed,
        };
        self.interlock(change);
        let Some((position_s, speed)) = self.player().map(|p| (p.position_s(), p.speed())) else {
            return;
        };
        match t {
            Transport::SeekTo(at) => self.flight.seek(at),
            Transport::SeekBy(d) => self.flight.seek(position_s + d),
            Transport::PlayPause => {
                self.flight.toggle_pause();
            }
            Transport::Faster | Transport::Slower => {
                let to = if t == Transport::Faster {
                    speed * 2.0
                } else {
                    speed / 2.0
                };
                if let Some(now) = self.flight.set_speed(to) {
                    self.say(format!("replay speed {now}×"));
                }
            }
        }
    }

    /// A model update from a component (feedback learned or undone, a rotation, a version
    /// saved, a recalibration accepted) offered to the flight loop.
    fn use_model(&mut self, update: crate::runtime::flight::ModelUpdate) {
        use crate::runtime::flight::ModelOffer;
        if !update.learned {
            self.interlock(update.why);
        }
        if self.flight.offer_model(update) == ModelOffer::Waiting {
            self.say("learned from your feedback: the new model goes into use at the next disarm (it never changes while armed)");
        }
    }

    fn start_recording(&mut self, path: PathBuf) {
        match self.flight.start_recording(&path) {
            Ok(()) => {
                let name = file_label(&path);
                let dir = path
                    .parent()
                    .map(|d| d.display().to_string())
                    .unwrap_or_default();
                self.say(format!("recording to {name} in {dir}/ (r stops)"));
            }
            Err(e) => self.say(format!("cannot record: {e}")),
        }
    }

    fn stop_recording(&mut self) {
        match self.flight.stop_recording() {
            Some(Ok((p, n))) => {
                let name = file_label(&p);
                self.say(format!("recorded {n} records to {name}"))
            }
            Some(Err(e)) => self.say(format!("recording not finished cleanly: {e}")),
            None => {}
        }
    }

    /// Let `dt_s` seconds of console time pass: one tick of the flight loop, then what the
    /// screens show of it, the components' frames and the workers' results.
    pub fn advance(&mut self, dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        self.clock_s += dt_s;
        let now = self.clock_s;
        // The practice wearer makes each gesture in turn on Operate (explicit cues of a
        // calibration or a sync take take over).
        let practice = self.screen == Screen::Operate;
        let report = self.flight.tick(now, dt_s, practice);
        // A disarm of the tick's own (a link lost, an armband failed) is said first: what else
        // the tick says keeps its words beside.
        if let Some(change) = self.flight.take_unsaid() {
            self.say_disarmed(change);
        }
        for note in &report.notes {
            self.say(note.clone());
        }
        if let Some(why) = &report.recording_stopped {
            self.say(why.clone());
        }
        if let Some(err) = &report.live_failed {
            // Bluetooth is unusable: say why, and keep the console useful on a replay.
            if let Ok(p) = super::bundled::demo_player() {
                self.flight.fall_back_to(p);
            }
            self.say(format!(
                "{err} — replaying the bundled demo (O opens a session)"
            ));
        }
        self.show_tick(&report, now);
        let frames: Vec<crate::session::TimedFrame> =
            report.frames.iter().map(|f| f.timed()).collect();
        self.calibrate_frames(&frames, dt_s);
        self.sync_frames(&frames, dt_s);
        self.poll_jobs();
        self.after_change();
        self.interlock_note = None;
    }

    fn calibrate_action(&mut self, action: Action) {
        if self.screen == Screen::Calibrate {
            self.calibrate_key_action(action);
        }
    }
}

pub(crate) use super::files::file_label;

impl Drop for App {
    fn drop(&mut self) {
        // Leaving by any path: the platform gets its safe command and recordings are finished.
        self.make_safe_now();
        self.stop_recording();
    }
}

/// How the operator arms, in the keymap's own words ("a arms"), for the messages that say a
/// platform is disarmed.
/// What the status line says on a switch to `kind`, disarmed: a real machine leads with so,
/// a simulation says what it is; `left_out` names radio platforms not in the turn yet (how they
/// join it: the port picker's key).
fn switch_words(kind: PlatformKind, keymap: &Keymap, left_out: Option<&str>) -> String {
    let hint = arm_hint(keymap);
    if kind.real {
        let when = if kind.radio {
            " once its radio link connects"
        } else {
            ""
        };
        return format!("{}: {} — DISARMED, {hint}{when}", kind.name, kind.about);
    }
    let joins = left_out
        .map(
            |names| match keymap.key_for(Scope::Operate, Action::PickPort) {
                Some(k) => format!(" ({names} joins the turn once its port is picked: {k})"),
                None => format!(" ({names} joins the turn once its port is given: --port)"),
            },
        )
        .unwrap_or_default();
    format!("{}: {} — DISARMED, {hint}{joins}", kind.name, kind.about)
}

fn arm_hint(keymap: &Keymap) -> String {
    match keymap.key_for(Scope::Operate, Action::ToggleArm) {
        Some(k) => format!("{k} arms"),
        None => "no key arms it (the keymap binds no toggle_arm)".into(),
    }
}
