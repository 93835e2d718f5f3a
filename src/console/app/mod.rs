//! The console's state and how it changes: `App::update(action)` for what the operator asks,
//! `App::advance(dt_s)` for time passing (frames from the source through the pipeline, the
//! Commander and its watchdog, the platform). Replay, picker and help actions go to those
//! components, and the App carries out the effects they hand back. No terminal here: `draw`
//! renders an `App`, the terminal loop and the script runner drive one.

mod components;
pub mod interlock;
pub mod jobs;
mod quit;

pub use quit::QuitQuestion;

use super::action::Action;
use super::effect::Effect;
use super::help::Help;
use super::keymap::{Key, Keymap, Scope};
pub use super::pickers::{PickItem, Picker, PickerKind};
use super::replay::Replay;
use super::source::{Player, Source};
use crate::control::{
    Attitude, Commander, HeliCommands, HeliLimits, HeliMapper, HeliMapping, HeliMode, HeliSetpoint,
    Mapping, SafetyState, WatchdogConfig,
};
use crate::gesture::Gesture;
use crate::platform::heli::station::{SimHeli, XbeeHeli};
use crate::platform::heli::HeliTelemetry;
use crate::platform::link::LinkConfig;
use crate::platform::ur5::station::Ur5Station;
use crate::platform::{Drive, Platform, PlatformKind, Steer};
use crate::profile::Profile;
use crate::runtime::{LivePipeline, WindowOutput};
use crate::session::{ImuKind, Record, SessionHeader, SessionWriter};
use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use interlock::Change;
use std::collections::{BTreeMap, VecDeque};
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
    /// Start with the helicopter over XBee (otherwise the simulation).
    pub start_on_xbee: bool,
    /// Start with the simulated UR5.
    pub start_on_ur5: bool,
    /// Where calibrated profiles are saved (`profiles/`).
    pub profiles_dir: PathBuf,
    /// Training settings for calibration.
    pub calibration_hyper: crate::hgr::Hyper,
    /// Scripts and tests: hide wall-clock measures so screens are reproducible.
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

/// A recording in progress. Records are stamped with the recording's clock: the source's own
/// seconds since the recording started ([`Recorder::rate`] of them per console second: a
/// replay's speed), plus `shift_s`. Data records (EMG, IMU, predictions, gestures) take their
/// data's arrival ([`super::source::ArrivedFrame::arrived_s`]), the rest the console's clock
/// when they happen, so a recording made across a stall of the console's loop keeps the
/// frames' real spacing instead of piling them onto one tick, and one made while a replay runs
/// at 4× stores the session's own 1× spacing, not a sped-up stream.
struct Recorder {
    writer: SessionWriter,
    /// Console time the recording's clock was last re-anchored at (its start, or a change of
    /// rate), seconds.
    anchor_clock: f64,
    /// The recording's time at `anchor_clock` (before `shift_s`), seconds.
    anchor_t: f64,
    /// Source seconds per console second since `anchor_clock`: a playing replay's speed, else 1.
    rate: f64,
    /// Seconds added to console times so the file's clock never runs backwards: where the
    /// console's clock advanced less than a stall lasted (the terminal clamps a tick to
    /// 0.1 s), data that arrived during the stall is stamped before what was already written;
    /// the recording's clock then moves on by the difference (the record landing one EMG
    /// record after the last, [`RECORDING_RESUME_S`]), keeping the data's spacing.
    shift_s: f64,
    /// The latest time written, recording seconds.
    last_t: f64,
    /// The first frame of an EMG pair and its arrival (console seconds), until its second.
    pending_frame: Option<([i8; 8], f64)>,
    next_telemetry: f64,
}

/// A slip of the recording's clock behind what was written that is clock jitter, not a stall
/// (seconds): stamped at the last time written instead of moving the clock on.
const RECORDING_SLIP_S: f64 = 0.05;

/// The device name a recording of the practice armband carries in its header (its EMG is
/// synthetic: no armband was worn).
pub const PRACTICE_DEVICE: &str = "practice armband (synthetic EMG)";

/// Where a record that slipped back by a stall lands after the last one written (seconds): the
/// stream's own spacing, one EMG record (two frames at 200 Hz), so a stream that ran on
/// through the stall stays evenly spaced in the file.
const RECORDING_RESUME_S: f64 = 2.0 / crate::signal::EMG_RATE_HZ;

impl Recorder {
    /// The recording's time, seconds, for console time `console_s`: never before the last
    /// time written (see [`Recorder::shift_s`]), never negative.
    fn stamp(&mut self, console_s: f64) -> f64 {
        let mut t = self.source_time(console_s) + self.shift_s;
        if !t.is_finite() {
            t = self.last_t;
        }
        if t < self.last_t {
            let behind = self.last_t - t;
            if behind > RECORDING_SLIP_S {
                self.shift_s += behind + RECORDING_RESUME_S;
                t += behind + RECORDING_RESUME_S;
            } else {
                t = self.last_t;
            }
        }
        self.last_t = t.max(0.0);
        self.last_t
    }

    /// The recording's time at console time `console_s`, before `shift_s`.
    fn source_time(&self, console_s: f64) -> f64 {
        self.anchor_t + (console_s - self.anchor_clock) * self.rate
    }

    /// From console time `console_s` on, `rate` source seconds pass per console second.
    fn set_rate(&mut self, console_s: f64, rate: f64) {
        let rate = if rate.is_finite() && rate > 0.0 {
            rate
        } else {
            1.0
        };
        if rate != self.rate {
            self.anchor_t = self.source_time(console_s);
            self.anchor_clock = console_s;
            self.rate = rate;
        }
    }

    /// Append `record` stamped at console time `console_s` (its own `t` is replaced).
    fn write_at(
        &mut self,
        console_s: f64,
        mut record: Record,
    ) -> Result<(), crate::session::SessionError> {
        let t = self.stamp(console_s);
        match &mut record {
            Record::Emg { t: rt, .. }
            | Record::Imu { t: rt, .. }
            | Record::Prediction { t: rt, .. }
            | Record::Gesture { t: rt, .. }
            | Record::Command { t: rt, .. }
            | Record::Telemetry { t: rt, .. }
            | Record::Mode { t: rt, .. }
            | Record::Note { t: rt, .. }
            | Record::Rates { t: rt, .. }
            | Record::Battery { t: rt, .. } => *rt = t,
            Record::Unknown => return Ok(()),
        }
        self.writer.append(&record)
    }
}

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
    /// Console time since start, seconds (simulated in scripts).
    pub clock_s: f64,
    /// The replayed source.
    pub player: Option<Player>,
    /// The synthetic practice armband (instead of a replay).
    pub synthetic: Option<super::source::SyntheticArmband>,
    /// The live Myo armband (instead of both).
    pub live: Option<crate::myo::LiveArmband>,
    /// Sync take, feedback learning, undo.
    pub adapt: super::adapt::AdaptState,
    /// Slow work on worker threads (session and profile loads, the armband's stop, armband
    /// scans, the components' training, recalibration and feedback updates), reporting
    /// through one channel that `advance` drains once per tick.
    pub jobs: jobs::Jobs,
    /// The calibration in progress.
    pub calibration: super::calibrate::Calibration,
    /// The recognition pipeline (None: no profile).
    pub pipeline: Option<LivePipeline>,
    /// Profile display name.
    pub profile_name: String,
    /// Gestures → setpoints, behind the watchdog.
    pub commander: Commander<HeliCommands>,
    /// What the setpoints drive: heli-sim, heli-xbee or ur5-sim.
    pub platform: Box<dyn Platform>,
    /// The profile's UR5 command settings (for a UR5 switched to later).
    pub ur5_mapping: crate::control::ur5::Ur5Mapping,
    /// The profile's IMU neutral pose and range (for the helicopter's IMU mode and a UR5
    /// switched to later); None = the first attitude is neutral.
    pub imu_calibration: Option<crate::control::ImuCalibration>,
    /// Setpoints may leave.
    pub armed: bool,
    /// The stop was pressed, or the interlock disarmed (safe command held until armed again).
    pub stopped: bool,
    /// The live armband was streaming at the last look (a drop is a source change).
    pub(crate) armband_streaming: bool,
    /// The radio link (heli-xbee) was connected at the last tick: its loss disarms.
    pub(crate) radio_connected: bool,
    /// The safe command is held because the interlock disarmed (not the stop key).
    pub interlocked: bool,
    /// The interlock's word, joined to every status message of the same action or tick.
    pub(crate) interlock_note: Option<String>,
    /// The watchdog's state now.
    pub safety: SafetyState,
    /// The last helicopter setpoint handed to the platform and when (console seconds).
    pub last_command: Option<(f64, HeliSetpoint)>,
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
    recorder: Option<Recorder>,
    next_history: f64,
    /// Terminal size (columns, rows) the console is drawn at (None: not drawn yet); below
    /// [`MIN_SIZE`] only the stop and quit keys act.
    pub size: Option<(u16, u16)>,
    /// The bundled general model (the quick and none calibrations start from it; None if it
    /// did not load, then only the full calibration works).
    pub general: Option<Profile>,
}

fn mapper() -> HeliMapper {
    HeliMapper::new(HeliMapping::default(), HeliLimits::default())
}

impl App {
    /// A console over `player` (None: no source) and `profile` (None: no recognition).
    pub fn new(
        config: ConsoleConfig,
        player: Option<Player>,
        synthetic: Option<super::source::SyntheticArmband>,
        profile: Option<(String, Profile)>,
    ) -> App {
        let (profile_name, pipeline) = match profile {
            Some((name, p)) => match LivePipeline::new(p) {
                Ok(pl) => (name, Some(pl)),
                Err(e) => (format!("{name} (unusable: {e})"), None),
            },
            None => ("none".into(), None),
        };
        // The user's command settings come with the profile (defaults when it has none).
        let (heli_mapping, ur5_mapping, imu_calibration) = pipeline
            .as_ref()
            .map(|p| (p.profile.file.heli, p.profile.file.ur5, p.profile.file.imu))
            .unwrap_or((None, None, None));
        let mut commander = Commander::new(
            HeliCommands {
                mapper: mapper(),
                measured_travel_deg: 0.0,
            },
            WatchdogConfig::default(),
        );
        commander.mapping.mapper.mapping = heli_mapping.unwrap_or_default();
        commander.mapping.mapper.calibration = imu_calibration;
        let mut message = config.startup_note.clone().map(|m| (0.0, m));
        let (mut platform, armed): (Box<dyn Platform>, bool) =
            match (&config.link, config.start_on_xbee) {
                (Some(link), true) => {
                    // A real machine: start disarmed.
                    message = Some((
                        0.0,
                        format!("heli-xbee: DISARMED — {}", arm_hint(&config.keymap)),
                    ));
                    (Box::new(XbeeHeli::start(link.clone())), false)
                }
                _ => (Box::new(SimHeli::new()), true),
            };
        if config.start_on_ur5 {
            platform = Box::new(Ur5Station::new(
                ur5_mapping.unwrap_or_default(),
                imu_calibration,
            ));
        }
        let mut app = App {
            screen: Screen::Operate,
            help: Help::default(),
            picker: None,
            quit: false,
            quit_asked: None,
            clock_s: 0.0,
            player,
            synthetic,
            live: None,
            adapt: Default::default(),
            jobs: Default::default(),
            calibration: super::calibrate::Calibration::new(config.calibration_hyper),
            pipeline,
            profile_name,
            commander,
            platform,
            ur5_mapping: ur5_mapping.unwrap_or_default(),
            imu_calibration,
            armed,
            stopped: false,
            armband_streaming: false,
            radio_connected: false,
            interlocked: false,
            interlock_note: None,
            safety: SafetyState::NoInput,
            last_command: None,
            envelope: [0.0; 8],
            attitude: None,
            last_output: None,
            timeline: VecDeque::new(),
            events: VecDeque::new(),
            last_event_delay: None,
            history: VecDeque::new(),
            message,
            latency_s: None,
            emg_rate_hz: 0.0,
            imu_rate_hz: 0.0,
            rate_window: VecDeque::new(),
            replay: Replay::default(),
            recorder: None,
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
        self.platform.kind().name()
    }

    /// The radio link's state at the last tick (None: no radio link on this platform).
    pub fn radio_link_state(&self) -> Option<crate::platform::link::LinkState> {
        self.platform.status().link.map(|s| s.state)
    }

    /// The helicopter's latest telemetry (None: none yet, or not a helicopter).
    pub fn telemetry(&self) -> Option<HeliTelemetry> {
        self.platform.status().heli.and_then(|h| h.telemetry)
    }

    /// The Commander recognition reaches: the platform's own (the UR5's), else the console's
    /// helicopter Commander.
    fn steer(&mut self) -> &mut dyn Steer {
        match self.platform.own_commander() {
            Some(c) => c,
            None => &mut self.commander,
        }
    }

    /// [`App::steer`], to read (the view's confidence floor).
    pub fn steering(&self) -> &dyn Steer {
        match self.platform.own_commander_ref() {
            Some(c) => c,
            None => &self.commander,
        }
    }

    /// Take a profile's command settings into use: the helicopter's steps and gains, the UR5's,
    /// and the forearm's neutral pose and range (defaults where the profile has none). A UR5 in
    /// use keeps its settings until it is switched to again.
    pub(crate) fn use_profile_settings(&mut self, file: &crate::profile::ProfileFile) {
        let mapper = &mut self.commander.mapping.mapper;
        mapper.mapping = file.heli.unwrap_or_default();
        mapper.calibration = file.imu;
        mapper.neutral = None;
        self.ur5_mapping = file.ur5.unwrap_or_default();
        self.imu_calibration = file.imu;
        self.platform.use_imu_calibration(file.imu);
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

    /// Use the live armband from now on (replay and synthetic sources rest).
    pub fn use_live(&mut self, live: crate::myo::LiveArmband) {
        self.interlock(Change::Source);
        self.live = Some(live);
        if let Some(pl) = &mut self.pipeline {
            pl.reset();
        }
        self.say("armband: starting Bluetooth");
    }

    /// Start a background scan for armbands (a job); the picker opens when it reports.
    fn scan_armbands(&mut self) {
        use jobs::{JobKind, JobResult, Running};
        if self.config.deterministic {
            self.say("armband: not available in scripted runs");
            return;
        }
        if self.jobs.get(JobKind::ArmbandScan).is_some() {
            self.say("still scanning for armbands");
            return;
        }
        let job = Running::new(
            JobKind::ArmbandScan,
            "scanning for Myo armbands (about 3 s)",
            "",
            self.clock_s,
        );
        self.start_job(job, || {
            JobResult::ArmbandScan(
                tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                    .map_err(|e| crate::myo::TransportError::Other(e.to_string()))
                    .and_then(|rt| {
                        rt.block_on(async {
                            let t = crate::myo::ble::BleTransport::new().await?;
                            crate::myo::survey(
                                &t,
                                std::time::Duration::from_secs(3),
                                std::time::Duration::from_secs(3),
                            )
                            .await
                        })
                    }),
            )
        });
    }

    /// A finished armband scan: the picker, or why not.
    pub(crate) fn armband_scan_done(&mut self, result: jobs::ScanReport) {
        match result {
            Ok(found) if found.is_empty() => {
                self.say("no Myo armband in range (charged? awake? tap it)")
            }
            Ok(found) => {
                self.help.close();
                self.picker = Some(super::pickers::armbands(found));
            }
            Err(e) => self.say(e.to_string()),
        }
    }

    /// The armband key: release the live armband (its driver stops on a worker; the interlock
    /// now), or start the live armband.
    fn toggle_armband(&mut self) {
        use jobs::{JobKind, Running};
        if self.jobs.get(JobKind::ArmbandStop).is_some() {
            self.say("still releasing the armband …");
        } else if let Some(live) = self.live.take() {
            self.interlock(Change::Source);
            if let Some(pl) = &mut self.pipeline {
                pl.reset();
            }
            let need_fallback = self.player.is_none() && self.synthetic.is_none();
            let job = Running::new(
                JobKind::ArmbandStop,
                "releasing the armband",
                "",
                self.clock_s,
            );
            self.start_job(job, move || jobs::stop_armband_job(live, need_fallback));
        } else if self.config.deterministic {
            // Scripts and tests never touch the machine's Bluetooth.
            self.say("armband: not available in scripted runs");
        } else {
            let config = crate::myo::DriverConfig {
                device: self.config.device.clone(),
                ..Default::default()
            };
            self.use_live(crate::myo::LiveArmband::start_ble(config));
        }
    }

    /// True while recording.
    pub fn recording(&self) -> Option<&std::path::Path> {
        self.recorder.as_ref().map(|r| r.writer.path())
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

    /// Apply one action.
    pub fn update(&mut self, action: Action) {
        self.apply(action);
        self.interlock_note = None;
    }

    fn apply(&mut self, action: Action) {
        match action {
            Action::Quit => self.request_quit(),
            Action::Stop => {
                self.replay_update(Action::Stop);
                self.stop_platform();
                let what = self.platform.stop_words();
                self.say(format!("{what} {} again", arm_hint(&self.config.keymap)));
            }
            Action::ToggleArm => {
                if self.armed {
                    self.armed = false;
                    self.say("disarmed: gestures are shown, no setpoint leaves");
                } else if let Some(why) = self.arming_refused() {
                    self.say(format!("not armed: {why}"));
                } else {
                    self.armed = true;
                    self.stopped = false;
                    self.interlocked = false;
                    let status = self.platform.status();
                    let link_down = status.radio
                        && status
                            .link
                            .is_none_or(|s| s.state != crate::platform::link::LinkState::Connected);
                    if link_down {
                        let state = status.link.map_or("not open yet", |s| s.state.label());
                        self.say(format!(
                            "ARMED — but the radio link is {state}: nothing reaches the helicopter until it connects"
                        ));
                    } else {
                        self.say("ARMED: setpoints follow the operator");
                    }
                }
            }
            Action::ToggleRecording => {
                if self.recorder.is_some() {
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
            Action::FeedbackRight => self.give_feedback(super::adapt::Feedback::Right),
            Action::FeedbackWrong => self.give_feedback(super::adapt::Feedback::Wrong),
            Action::FeedbackName => self.open_picker(action),
            Action::RevertModel => self.revert_model(),
            Action::SaveModel => self.save_model(),
            Action::ToggleArmband => self.toggle_armband(),
            Action::ToggleMode if self.platform.no_modes().is_some() => {
                let why = self.platform.no_modes().unwrap_or_default();
                self.say(why);
            }
            Action::ToggleMode => {
                self.commander.mapping.on_gesture(Gesture::Fist);
                let mode = self.commander.mapping.current().mode;
                self.record_event(Record::Mode {
                    t: 0.0,
                    mode: mode.label().to_lowercase(),
                });
                let no_imu = mode == HeliMode::Imu && !self.source().is_some_and(|s| s.has_imu());
                if no_imu {
                    self.say(format!(
                        "helicopter mode: {} — this source has no IMU, so the setpoint holds (m or a fist goes back)",
                        mode.label()
                    ));
                } else {
                    self.say(format!("helicopter mode: {}", mode.label()));
                }
            }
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
        let ctx = super::pickers::ListCtx {
            profiles_dir: &self.config.profiles_dir,
            sessions_dir: &self.config.sessions_dir,
            bundled_profile_toml: super::bundled::DEMO_PROFILE_TOML,
            have_events: !self.events.is_empty(),
        };
        match super::pickers::open(action, &ctx) {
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
        let ctx = super::replay::Ctx {
            player: self.player.as_mut(),
            session_path: &mut self.config.session_path,
            sessions_dir: &self.config.sessions_dir,
            demo_session: super::bundled::DEMO_SESSION,
        };
        let effects = self.replay.update(action, ctx);
        self.apply_effects(effects);
    }

    /// Carry out components' requests, in order.
    pub(crate) fn apply_effects(&mut self, effects: Vec<Effect>) {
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
                if let Some(s) = &mut self.synthetic {
                    s.cue(g);
                }
            }
            Effect::CueSweep(on) => {
                if let Some(s) = &mut self.synthetic {
                    s.cue_sweep(on);
                }
            }
            Effect::RecordNote(text) => self.record_note(&text),
            Effect::ForgetFeedbackLearning => self.forget_feedback_learning(),
            Effect::UseProfileSettings(file) => self.use_profile_settings(&file),
            Effect::UseProfile { name, pipeline } => {
                self.use_profile_settings(&pipeline.profile.file);
                self.forget_feedback_learning();
                self.pipeline = Some(*pipeline);
                self.profile_name = name;
            }
            Effect::ResetPipeline => {
                if let Some(pl) = &mut self.pipeline {
                    pl.reset();
                }
            }
            Effect::ClosePicker => self.picker = None,
            Effect::Start(worker) => self.start_worker(*worker),
            Effect::LoadProfile { dir, label } => {
                if let Some(what) = busy(self, JobKind::Profile) {
                    self.say(format!("still {what} … (pick again when it is done)"));
                    return;
                }
                self.picker = None;
                let spec = dir.map(|d| d.display().to_string());
                // The operator means to change the model: disarmed from now on, on the old
                // profile until the new one is loaded (or the load fails).
                self.interlock(Change::Profile);
                let dir = self.config.profiles_dir.clone();
                let job = Running::new(
                    JobKind::Profile,
                    format!("loading profile {label}"),
                    &label,
                    self.clock_s,
                );
                self.start_job(job, move || jobs::load_profile_job(spec, dir));
            }
            Effect::LoadSession { file, label } => {
                if let Some(what) = busy(self, JobKind::Session) {
                    self.say(format!("still {what} … (pick again when it is done)"));
                    return;
                }
                self.picker = None;
                // The operator means to change the source: disarmed from now on, on the old
                // source until the new one is read (or reading fails).
                self.interlock(Change::Source);
                let job = Running::new(
                    JobKind::Session,
                    format!("loading {label}"),
                    &label,
                    self.clock_s,
                );
                self.start_job(job, move || jobs::load_session_job(file, label));
            }
            Effect::UsePracticeArmband => {
                self.picker = None;
                self.interlock(Change::Source);
                // The live armband comes before it: it lets go (no fall-back replay needed).
                self.synthetic = Some(super::source::SyntheticArmband::new(1));
                if self.live.is_some() {
                    self.toggle_armband();
                }
                if let Some(pl) = &mut self.pipeline {
                    pl.reset();
                }
                self.say(
                    "practice armband in use (synthetic EMG: it follows the calibration cues)",
                );
            }
            Effect::GestureWas(g) => {
                self.picker = None;
                self.give_feedback(super::adapt::Feedback::Was(g));
            }
            Effect::ConnectArmband { id, label } => {
                if self.jobs.get(JobKind::ArmbandStop).is_some() {
                    self.say("still releasing the armband … (pick again when it is done)");
                    return;
                }
                self.picker = None;
                self.interlock(Change::Source);
                match self.live.take() {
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
                self.make_safe_now();
                let mut link = self
                    .config
                    .link
                    .clone()
                    .unwrap_or_else(|| LinkConfig::new(&port));
                link.port = port.clone();
                self.config.link = Some(link.clone());
                self.platform = Box::new(XbeeHeli::start(link));
                self.armed = false;
                self.stopped = false;
                self.say(format!(
                    "heli-xbee on {port}: DISARMED — {}",
                    arm_hint(&self.config.keymap)
                ));
            }
        }
    }

    fn show(&mut self, screen: Screen) {
        if screen != self.screen {
            self.interlock(Change::Screen);
        }
        if self.screen == Screen::Calibrate && screen != Screen::Calibrate {
            let fx = self.calibration.leave();
            self.apply_effects(fx);
        }
        self.screen = screen;
        self.help.close();
    }

    /// The next platform in turn (ur5-sim → heli-sim → heli-xbee when a port was given →
    /// ur5-sim). Every switch disarms (the interlock); the operator arms the new one.
    fn next_platform(&mut self) {
        self.interlock(Change::Platform);
        self.make_safe_now();
        self.armed = false;
        self.stopped = false;
        let next = match (self.platform.kind(), &self.config.link) {
            (PlatformKind::Ur5Sim, _) => PlatformKind::HeliSim,
            (PlatformKind::HeliXbee, _) | (_, None) => PlatformKind::Ur5Sim,
            (PlatformKind::HeliSim, Some(_)) => PlatformKind::HeliXbee,
        };
        match (next, self.config.link.clone()) {
            (PlatformKind::HeliSim, _) => {
                self.platform = Box::new(SimHeli::new());
                self.say(format!(
                    "heli-sim: the built-in simulated helicopter — DISARMED, {}",
                    arm_hint(&self.config.keymap)
                ));
            }
            (PlatformKind::Ur5Sim, link) => {
                self.platform = Box::new(Ur5Station::new(self.ur5_mapping, self.imu_calibration));
                // Without a port heli-xbee is not in the turn: say how it gets there.
                let xbee = if link.is_none() {
                    " (heli-xbee joins the turn once its port is picked: P)"
                } else {
                    ""
                };
                self.say(format!(
                    "ur5-sim: the simulated UR5 painting arm — DISARMED, {}{xbee}",
                    arm_hint(&self.config.keymap)
                ));
            }
            (PlatformKind::HeliXbee, Some(link)) => {
                self.platform = Box::new(XbeeHeli::start(link));
                self.say(format!(
                    "heli-xbee: DISARMED — {}",
                    arm_hint(&self.config.keymap)
                ));
            }
            (PlatformKind::HeliXbee, None) => {
                self.say("heli-xbee needs --port PATH on the command line")
            }
        }
        // The new platform starts from its rest pose: the helicopter Commander's setpoint (held
        // from the platform before) starts there too, so arming never drives the new machine
        // to where the old one was.
        let m = &mut self.commander.mapping.mapper;
        let rest = HeliMapper::new(m.mapping, m.limits).setpoint();
        m.set(rest);
        self.commander.mapping.measured_travel_deg = 0.0;
    }

    /// The safe command to the platform at once.
    pub(crate) fn make_safe_now(&mut self) {
        if let Some(own) = self.platform.own_commander() {
            own.make_safe();
        }
        let safe = self.commander.mapping.make_safe();
        self.send(Some(safe));
    }

    fn stop_platform(&mut self) {
        self.make_safe_now();
        self.armed = false;
        self.stopped = true;
        self.interlocked = false;
    }

    /// Hand `sp` to the platform now (None: nothing leaves), with the profile's limits.
    fn send(&mut self, sp: Option<HeliSetpoint>) {
        if let Some(s) = sp {
            self.last_command = Some((self.clock_s, s));
        }
        let limits = self.commander.mapping.mapper.limits;
        self.platform.apply(self.clock_s, sp, &limits);
    }

    fn start_recording(&mut self, path: PathBuf) {
        let imu = match (&self.live, &self.synthetic, &self.player) {
            (Some(_), _, _) => ImuKind::Real,
            (None, Some(_), _) => ImuKind::Synthetic,
            (None, None, Some(p)) if p.has_imu => p.imu_kind,
            _ => ImuKind::None,
        };
        let mut header =
            SessionHeader::new_myo(self.player.as_ref().and_then(|p| p.user.clone()), imu);
        if let Some(d) = self.live.as_ref().and_then(|l| l.device.as_ref()) {
            header.device.mac = d.mac.clone();
            header.device.firmware = d.firmware.map(|f| f.to_string());
        }
        // No armband was worn: `session info` and a replay say so, not "Myo Armband".
        if self.live.is_none() && self.synthetic.is_some() {
            header.device.name = PRACTICE_DEVICE.into();
        }
        header.source = Some(serde_json::json!({
            "kind": "console",
            "replay_of": if self.live.is_some() { None } else { self.player.as_ref().map(|p| p.name.clone()) },
            "profile": self.profile_name,
            "platform": self.platform_name(),
        }));
        match SessionWriter::create(&path, &header) {
            Ok(writer) => {
                let rate = self.source_rate();
                self.recorder = Some(Recorder {
                    writer,
                    anchor_clock: self.clock_s,
                    anchor_t: 0.0,
                    rate,
                    shift_s: 0.0,
                    last_t: 0.0,
                    pending_frame: None,
                    next_telemetry: 0.0,
                });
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

    /// Source seconds per console second: a playing replay's speed (when it is the source),
    /// else 1 (the live and practice armbands run in real time; a paused replay sends nothing).
    fn source_rate(&self) -> f64 {
        match (&self.live, &self.synthetic, &self.player) {
            (None, None, Some(p)) if !p.paused => p.speed,
            _ => 1.0,
        }
    }

    fn stop_recording(&mut self) {
        if let Some(mut r) = self.recorder.take() {
            if let Some((f, arrived_s)) = r.pending_frame.take() {
                let _ = r.write_at(
                    arrived_s,
                    Record::Emg {
                        t: 0.0,
                        frames: vec![f],
                    },
                );
            }
            let n = r.writer.records_written();
            match r.writer.finish() {
                Ok(p) => {
                    let name = file_label(&p);
                    self.say(format!("recorded {n} records to {name}"))
                }
                Err(e) => self.say(format!("recording not finished cleanly: {e}")),
            }
        }
    }

    /// Append a record stamped with the recording's clock at the console's time now (the
    /// record's own `t` is replaced). Data records are stamped with their arrival by
    /// `advance` instead.
    pub(crate) fn record_event(&mut self, record: Record) {
        let now = self.clock_s;
        self.record_at(now, record);
    }

    /// Append a record stamped with the recording's clock at console time `console_s`.
    fn record_at(&mut self, console_s: f64, record: Record) {
        let Some(r) = &mut self.recorder else {
            return;
        };
        if let Err(e) = r.write_at(console_s, record) {
            self.recorder = None;
            self.say(format!("recording stopped: {e}"));
        }
    }

    /// Let `dt_s` seconds of console time pass.
    ///
    /// Data is judged by its own time, not by this tick's: every frame carries its arrival on
    /// the console's clock ([`super::source::ArrivedFrame::arrived_s`]), every window the
    /// arrival of its newest frame ([`WindowOutput::arrived_s`]), and the Commander is fed that.
    /// A window, its gesture event or an attitude older than the watchdog's timeout when this
    /// tick processes it (it queued while the console's loop stalled) is dropped, not applied:
    /// counted in [`crate::control::Commander::stale`], its event shown as not applied. The
    /// recorder writes the arrival times too, so a recording made across a stall keeps the
    /// data's real span.
    pub fn advance(&mut self, dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        // The recording's clock runs at the source's rate over this tick (a replay's speed as
        // it hands this tick's frames over).
        let rate = self.source_rate();
        if let Some(r) = &mut self.recorder {
            r.set_rate(self.clock_s, rate);
        }
        self.clock_s += dt_s;
        let now = self.clock_s;
        // The practice wearer makes each gesture in turn on Operate (explicit cues of a
        // calibration or a sync take take over).
        if let Some(s) = &mut self.synthetic {
            s.practice = self.screen == Screen::Operate;
        }
        let emitted = match self.source_mut() {
            Some(s) => s.advance(now, dt_s),
            None => Default::default(),
        };
        self.watch_armband_link();
        self.watch_radio_link();
        // This tick's records, each with its console time (data: its arrival), written in time
        // order once the tick's data is through (IMU samples interleave with the frames).
        let recording = self.recorder.is_some();
        let mut staged: Vec<(f64, Record)> = Vec::new();
        for note in &emitted.notes {
            self.say(note.clone());
            if recording {
                staged.push((
                    now,
                    Record::Note {
                        t: 0.0,
                        text: note.clone(),
                    },
                ));
            }
        }
        if let Some(percent) = emitted.battery.filter(|_| recording) {
            staged.push((now, Record::Battery { t: 0.0, percent }));
        }
        if let Some(r) = emitted.rates.filter(|_| recording) {
            staged.push((
                now,
                Record::Rates {
                    t: 0.0,
                    emg_hz: r.emg_hz,
                    imu_hz: r.imu_hz,
                    gaps: r.gaps,
                    lost_frames: r.lost_frames,
                },
            ));
        }
        if let Some(err) = self.live.as_ref().and_then(|l| l.failed.clone()) {
            // Bluetooth is unusable: say why, and keep the console useful on a replay.
            self.interlock(Change::Source);
            self.live = None;
            if self.player.is_none() && self.synthetic.is_none() {
                self.player = super::bundled::demo_player().ok();
            }
            self.say(format!(
                "{err} — replaying the bundled demo (O opens a session)"
            ));
        }
        if emitted.restarted {
            if let Some(pl) = &mut self.pipeline {
                pl.reset();
            }
        }
        let alpha = 1.0 - (-1.0f32 / (200.0 * 0.1)).exp();
        for f in &emitted.frames {
            self.rate_window.push_back((now, true));
            for (e, x) in self.envelope.iter_mut().zip(f.frame.emg) {
                *e += alpha * (x.abs() - *e);
            }
            if let Some(r) = &mut self.recorder {
                let raw = f.frame.raw_emg();
                match r.pending_frame.take() {
                    None => r.pending_frame = Some((raw, f.arrived_s)),
                    // A record's time is its newest frame's (the reader spaces the others
                    // before it at the EMG rate).
                    Some((first, _)) => staged.push((
                        f.arrived_s,
                        Record::Emg {
                            t: 0.0,
                            frames: vec![first, raw],
                        },
                    )),
                }
            }
            let Some(out) = self
                .pipeline
                .as_mut()
                .and_then(|pl| pl.push(&f.frame, f.arrived_s))
            else {
                continue;
            };
            // The labelled gesture, looked up once per window (not per frame).
            let truth = self
                .player
                .as_ref()
                .filter(|p| !p.labels.is_empty())
                .map(|p| p.label_at(f.t).map_or(Gesture::NoGesture, |l| l.gesture));
            self.latency_s = Some(match self.latency_s {
                None => out.latency_s,
                Some(m) => m + 0.1 * (out.latency_s - m),
            });
            // The window's data time: its newest frame's arrival.
            let window_s = out.arrived_s;
            let fresh = self.steer().on_window(window_s, now, out.confidence);
            if recording {
                staged.push((
                    window_s,
                    Record::Prediction {
                        t: 0.0,
                        gesture: out.gesture,
                        q: out.q,
                    },
                ));
            }
            self.timeline.push_back(TimelinePoint {
                t: now,
                predicted: out.gesture,
                truth,
            });
            if let Some(ev) = out.event {
                let before = self.commander.mapping.current().mode;
                // A stale window's event never reaches the mapping (nor buzzes the armband).
                let active = fresh && !self.steering().safety(now).is_tripped();
                // Disarmed, gestures are shown but change nothing: arming never jumps to where
                // unseen gestures would have taken the setpoint.
                let applied =
                    self.armed && self.steer().on_window_gesture(window_s, now, ev.gesture);
                if self.config.vibrate_on_gesture && active && ev.gesture != Gesture::NoGesture {
                    if let Some(l) = &self.live {
                        l.vibrate(crate::myo::protocol::Vibration::Short);
                    }
                }
                // What the operator feels: how long after the labelled onset it fired.
                self.last_event_delay =
                    self.player
                        .as_ref()
                        .filter(|p| !p.labels.is_empty())
                        .map(|p| EventDelay {
                            gesture: ev.gesture,
                            delay_s: p
                                .label_at(f.t)
                                .filter(|l| l.gesture == ev.gesture)
                                .map(|l| f.t - l.start_s),
                        });
                self.events.push_back(EventPoint {
                    t: now,
                    gesture: ev.gesture,
                    confidence: ev.confidence,
                    applied,
                });
                if recording {
                    staged.push((
                        window_s,
                        Record::Gesture {
                            t: 0.0,
                            gesture: ev.gesture,
                            confidence: ev.confidence,
                        },
                    ));
                }
                let after = self.commander.mapping.current().mode;
                if after != before && recording {
                    staged.push((
                        window_s,
                        Record::Mode {
                            t: 0.0,
                            mode: after.label().to_lowercase(),
                        },
                    ));
                }
            }
            self.last_output = Some(out);
        }
        for s in &emitted.imu {
            self.rate_window.push_back((now, false));
            if recording {
                staged.push((
                    s.arrived_s,
                    Record::Imu {
                        t: 0.0,
                        quat: s.sample.quat,
                        accel_g: s.sample.accel_g,
                        gyro_dps: s.sample.gyro_dps,
                    },
                ));
            }
            let a = Attitude::from_quaternion(s.sample.quat);
            self.attitude = Some(a);
            self.calibrate_attitude(a);
            // A stale attitude is dropped (counted), as a stale window is.
            self.steer().on_attitude_from(s.arrived_s, now, a);
        }
        // Stable: records of equal time keep the order they happened in.
        staged.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (at, record) in staged {
            self.record_at(at, record);
        }
        while self
            .rate_window
            .front()
            .is_some_and(|(t, _)| now - t >= 2.0 - 1e-9)
        {
            self.rate_window.pop_front();
        }
        let span = now.min(2.0);
        let emg = self.rate_window.iter().filter(|(_, e)| *e).count();
        self.emg_rate_hz = emg as f64 / span;
        self.imu_rate_hz = (self.rate_window.len() - emg) as f64 / span;
        // Calibration and the sync take (below) keep frames by their session time only.
        struct SessionFrames {
            frames: Vec<crate::session::TimedFrame>,
        }
        let emitted = SessionFrames {
            frames: emitted
                .frames
                .iter()
                .map(super::source::ArrivedFrame::timed)
                .collect(),
        };

        // Platform.
        self.advance_platform(now, dt_s);
        self.finish_advance(now);
        self.calibrate_frames(&emitted.frames, dt_s);
        self.sync_frames(&emitted.frames, dt_s);
        self.poll_jobs();
        self.interlock_note = None;
    }

    /// The platform's tick (it hands over what the Commander made, or its safe form), then
    /// the helicopter's charts and its command and telemetry records.
    fn advance_platform(&mut self, now: f64, dt_s: f64) {
        let step = self.platform.step(Drive {
            now_s: now,
            dt_s,
            armed: self.armed,
            stopped: self.stopped,
            heli: &mut self.commander,
        });
        self.safety = step.safety;
        if let Some(s) = step.handed {
            self.last_command = Some((now, s));
        }
        let Some(view) = self.platform.status().heli else {
            return;
        };
        if now >= self.next_history {
            self.next_history = now + 0.1;
            let angles = view.telemetry.map(|t| {
                [
                    t.angles.travel_deg,
                    t.angles.elevation_deg,
                    t.angles.pitch_deg,
                ]
            });
            self.history.push_back(HistoryPoint {
                t: now,
                angles,
                setpoint: view.in_force,
            });
            if self
                .recorder
                .as_ref()
                .is_some_and(|r| now >= r.next_telemetry)
            {
                if let Some(r) = &mut self.recorder {
                    r.next_telemetry = now + 0.1;
                }
                let platform = self.platform_name().to_string();
                if let Some((_, c)) = self.last_command {
                    let setpoint = BTreeMap::from([
                        ("travel_deg".to_string(), c.travel_deg),
                        ("elevation_deg".to_string(), c.elevation_deg),
                        ("pitch_deg".to_string(), c.pitch_deg),
                    ]);
                    let armed = self.armed;
                    self.record_event(Record::Command {
                        t: 0.0,
                        platform: platform.clone(),
                        armed,
                        setpoint,
                    });
                }
                if let Some(t) = view.telemetry {
                    let values = BTreeMap::from([
                        ("travel_deg".to_string(), t.angles.travel_deg),
                        ("elevation_deg".to_string(), t.angles.elevation_deg),
                        ("pitch_deg".to_string(), t.angles.pitch_deg),
                        ("front_n".to_string(), t.front_n),
                        ("back_n".to_string(), t.back_n),
                    ]);
                    self.record_event(Record::Telemetry {
                        t: 0.0,
                        platform,
                        values,
                    });
                }
            }
        }
    }

    fn finish_advance(&mut self, now: f64) {
        let keep = |t: f64| now - t <= HISTORY_S;
        while self.timeline.front().is_some_and(|p| !keep(p.t)) {
            self.timeline.pop_front();
        }
        while self.events.front().is_some_and(|p| !keep(p.t)) {
            self.events.pop_front();
        }
        while self.history.front().is_some_and(|p| !keep(p.t)) {
            self.history.pop_front();
        }
        if let Some(r) = &mut self.recorder {
            if let Err(e) = r.writer.tick() {
                self.recorder = None;
                self.say(format!("recording stopped: {e}"));
            }
        }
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
fn arm_hint(keymap: &Keymap) -> String {
    match keymap.key_for(Scope::Operate, Action::ToggleArm) {
        Some(k) => format!("{k} arms"),
        None => "no key arms it (the keymap binds no toggle_arm)".into(),
    }
}
