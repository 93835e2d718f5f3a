//! The helicopter link: the line protocol inside XBee frames (or raw, in transparent mode), as a
//! pure codec for either end, and the console's serial-port link that repeats the setpoint at a
//! fixed rate while it is fresh (setpoints carry the time they were made and expire: see
//! [`HeliLink`]), reads telemetry and reconnects with backoff; plus the helicopter side that
//! `myopilot heli-sim` serves over a real serial device.
//!
//! The codec is in `codec.rs`, the helicopter side in `board.rs`; both are re-exported here.

mod board;
mod codec;

pub use board::{serve_helicopter, BoardConfig, BoardStats};
pub use codec::{Incoming, LinkCodec, Side, TxFrame};

use super::heli::HeliTelemetry;
use super::protocol::{LineStats, Message};
use super::xbee::{ApiMode, DecoderStats};
use crate::control::{HeliLimits, HeliSetpoint};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Settings of the console's serial link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkConfig {
    /// Serial device, e.g. /dev/ttyUSB0.
    pub port: String,
    /// Baud rate (XBee factory setting 9600).
    pub baud: u32,
    /// The radio's AP mode.
    pub mode: ApiMode,
    /// Transmit request type (API modes).
    pub frame: TxFrame,
    /// The helicopter radio's 64-bit address (API modes).
    pub dest64: u64,
    /// Setpoint repeat rate, Hz: a lost packet is healed by the next.
    pub rate_hz: f64,
    /// No telemetry for this long while the port is open → "silent", seconds.
    pub silent_after_s: f64,
    /// A setpoint older than this is no longer sent, seconds (default
    /// [`SETPOINT_MAX_AGE_S`]): the link sends its safe form once and then nothing, so the
    /// board's own hold engages: a frozen console is held this long plus the board's 0.5 s
    /// after its last setpoint (0.84 s measured over a pty with the defaults). Zero, negative
    /// or not a number treats every setpoint as stale (nothing but safe commands leaves).
    #[serde(default = "default_setpoint_max_age_s")]
    pub setpoint_max_age_s: f64,
}

/// The default [`LinkConfig::setpoint_max_age_s`], seconds: the console hands over a setpoint
/// every 10 ms tick, so 0.3 s is thirty missed ticks, the same bound as the console's
/// recognition watchdog.
pub const SETPOINT_MAX_AGE_S: f64 = 0.3;

fn default_setpoint_max_age_s() -> f64 {
    SETPOINT_MAX_AGE_S
}

impl LinkConfig {
    /// Defaults for `port`: 9600 baud, transparent mode, 20 Hz, silent after 1 s, setpoints
    /// expire after [`SETPOINT_MAX_AGE_S`].
    pub fn new(port: &str) -> LinkConfig {
        LinkConfig {
            port: port.to_string(),
            baud: 9600,
            mode: ApiMode::Transparent,
            frame: TxFrame::Transmit,
            dest64: 0,
            rate_hz: 20.0,
            silent_after_s: 1.0,
            setpoint_max_age_s: SETPOINT_MAX_AGE_S,
        }
    }
}

/// A setpoint as handed to the link: the command, the limits its safe form is made with, and
/// when it was made. The link sends it only while it is younger than
/// [`LinkConfig::setpoint_max_age_s`]; the caller hands over a fresh one every tick of its loop
/// (the same setpoint, newly stamped, when nothing changed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedSetpoint {
    /// The setpoint (clamped by the caller).
    pub setpoint: HeliSetpoint,
    /// The limits in force (the console's: its mapper's, from the profile): when the setpoint
    /// goes stale the link sends `setpoint.safe(&limits)`, travel held.
    pub limits: HeliLimits,
    /// When it was made (monotonic clock). A stamp in the future counts as age 0.
    pub made_at: Instant,
}

impl StampedSetpoint {
    /// `setpoint` within `limits`, made now.
    pub fn now(setpoint: HeliSetpoint, limits: HeliLimits) -> StampedSetpoint {
        StampedSetpoint {
            setpoint,
            limits,
            made_at: Instant::now(),
        }
    }

    /// Seconds since it was made, at `now` (0 for a stamp after `now`).
    pub fn age_s(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.made_at).as_secs_f64()
    }
}

/// Why the link is sending nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quiet {
    /// No setpoint to send (a disarmed console).
    Disarmed,
    /// The setpoint is older than [`LinkConfig::setpoint_max_age_s`] (the console stopped
    /// handing new ones over): its safe form went out once, then silence, so the board holds.
    Stale,
}

impl Quiet {
    /// Short display name.
    pub fn label(self) -> &'static str {
        match self {
            Quiet::Disarmed => "disarmed",
            Quiet::Stale => "stale setpoint",
        }
    }
}

/// What the link sends at one repeat tick: the decision of [`transmit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transmit {
    /// The setpoint: it is fresh.
    Setpoint(HeliSetpoint),
    /// The stale setpoint made safe (safe elevation, level pitch, travel held), sent once.
    Safe(HeliSetpoint),
    /// Nothing, and why.
    Nothing(Quiet),
}

/// What the link sends for `command` at `now` (pure; the link thread calls it every loop and
/// writes a [`Transmit::Setpoint`] at its repeat rate, a [`Transmit::Safe`] at once).
///
/// - `None` (disarmed): nothing.
/// - younger than `max_age_s`: the setpoint.
/// - older: its safe form (`HeliSetpoint::safe` with the command's limits; travel held at
///   `held_travel_deg`, the measured travel from fresh telemetry, else the setpoint's) once,
///   that is unless `safe_sent_for` already holds this command's stamp; then nothing, so the
///   board's own hold engages.
///
/// A `max_age_s` that is not a positive number makes every setpoint stale.
pub fn transmit(
    command: Option<&StampedSetpoint>,
    now: Instant,
    max_age_s: f64,
    safe_sent_for: Option<Instant>,
    held_travel_deg: Option<f64>,
) -> Transmit {
    let Some(c) = command else {
        return Transmit::Nothing(Quiet::Disarmed);
    };
    if c.age_s(now) < max_age_s {
        return Transmit::Setpoint(c.setpoint);
    }
    if safe_sent_for == Some(c.made_at) {
        return Transmit::Nothing(Quiet::Stale);
    }
    let held = HeliSetpoint {
        travel_deg: held_travel_deg
            .filter(|t| t.is_finite())
            .unwrap_or(c.setpoint.travel_deg),
        ..c.setpoint
    };
    Transmit::Safe(held.safe(&c.limits))
}

/// Where the link stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// Opening the port.
    Connecting,
    /// Port open, telemetry arriving.
    Connected,
    /// Port open, no telemetry for a while (helicopter off, radio out of range).
    Silent,
    /// Port failed (unplugged, missing, busy); retrying after a backoff.
    Down,
}

impl LinkState {
    /// Short display name.
    pub fn label(self) -> &'static str {
        match self {
            LinkState::Connecting => "connecting",
            LinkState::Connected => "connected",
            LinkState::Silent => "silent",
            LinkState::Down => "down",
        }
    }
}

/// A snapshot of the link for display.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkStatus {
    /// State.
    pub state: LinkState,
    /// The last port error, one line.
    pub error: Option<String>,
    /// Setpoint messages written.
    pub sent: u64,
    /// Telemetry messages read.
    pub received: u64,
    /// Delivery reports: ok, failed.
    pub delivered: (u64, u64),
    /// Latest telemetry.
    pub telemetry: Option<HeliTelemetry>,
    /// Seconds since the latest telemetry.
    pub telemetry_age_s: Option<f64>,
    /// Seconds since the setpoint the link holds was made (None: none, a disarmed console).
    /// Over [`LinkConfig::setpoint_max_age_s`] the link has stopped sending it.
    pub setpoint_age_s: Option<f64>,
    /// Why the link is sending nothing now (None: it is sending the setpoint, or the port has
    /// not opened yet; while the port is down, the last decision before it went).
    pub quiet: Option<Quiet>,
    /// Times a setpoint went stale and the link sent its safe form and fell silent.
    pub stale_stops: u64,
    /// Times the port was (re)opened.
    pub opens: u64,
    /// Frame decoder counts.
    pub frames: DecoderStats,
    /// Line decoder counts.
    pub lines: LineStats,
}

struct Shared {
    command: Option<StampedSetpoint>,
    status: LinkStatus,
    last_telemetry_at: Option<Instant>,
}

/// The console's link to a helicopter over a serial port (a thread; blocking serial I/O never
/// touches the console's loop). Dropping it stops the thread and closes the port.
///
/// **No thread keeps commanding a machine on stale data: setpoints carry their time and
/// expire.** Every setpoint handed over ([`HeliLink::send`]) is a [`StampedSetpoint`]; the
/// thread repeats it only while it is younger than [`LinkConfig::setpoint_max_age_s`]. Past
/// that it sends the setpoint's safe form once and then nothing (see [`transmit`]), so a stalled
/// console loop silences the radio and the board's own hold (0.5 s without a setpoint,
/// [`serve_helicopter`]) takes over, instead of the helicopter flying on its last command. A
/// fresh setpoint resumes sending. Any future platform thread that repeats commands follows the
/// same rule.
pub struct HeliLink {
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

fn lock(m: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl HeliLink {
    /// Start the link; it begins repeating `initial` as soon as the port opens, for as long as
    /// it is fresh (a port that takes longer to open than the age limit sends only its safe
    /// form). `None` sends nothing (a disarmed console) while still reading telemetry.
    pub fn start(config: LinkConfig, initial: Option<StampedSetpoint>) -> HeliLink {
        let shared = Arc::new(Mutex::new(Shared {
            command: initial,
            status: LinkStatus {
                state: LinkState::Connecting,
                error: None,
                sent: 0,
                received: 0,
                delivered: (0, 0),
                telemetry: None,
                telemetry_age_s: None,
                setpoint_age_s: None,
                quiet: None,
                stale_stops: 0,
                opens: 0,
                frames: DecoderStats::default(),
                lines: LineStats::default(),
            },
            last_telemetry_at: None,
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let (s, st) = (shared.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("heli-link".into())
            .spawn(move || run_link(config, s, st))
            .ok();
        HeliLink {
            shared,
            stop,
            thread,
        }
    }

    /// The setpoint to repeat from now on, while it is fresh; `None` stops sending. Call it
    /// every tick of the loop that makes setpoints (with a new stamp, e.g.
    /// [`StampedSetpoint::now`]): one that is not renewed expires.
    pub fn send(&self, command: Option<StampedSetpoint>) {
        lock(&self.shared).command = command;
    }

    /// The link's state now.
    pub fn status(&self) -> LinkStatus {
        let g = lock(&self.shared);
        let mut s = g.status.clone();
        let now = Instant::now();
        s.telemetry_age_s = g.last_telemetry_at.map(|t| t.elapsed().as_secs_f64());
        s.setpoint_age_s = g.command.map(|c| c.age_s(now));
        s
    }
}

impl Drop for HeliLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn sleep_unless_stopped(stop: &AtomicBool, d: Duration) {
    let end = Instant::now() + d;
    while !stop.load(Ordering::Relaxed) && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn run_link(config: LinkConfig, shared: Arc<Mutex<Shared>>, stop: Arc<AtomicBool>) {
    let mut backoff = Duration::from_millis(250);
    let period = Duration::from_secs_f64(1.0 / config.rate_hz.clamp(0.5, 200.0));
    // The stamp of the stale setpoint whose safe form went out.
    let mut safe_sent_for: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let opened = serialport::new(&config.port, config.baud)
            .timeout(Duration::from_millis(10))
            .open();
        let mut port = match opened {
            Ok(p) => p,
            Err(e) => {
                let mut g = lock(&shared);
                g.status.state = LinkState::Down;
                g.status.error = Some(format!("{}: {e}", config.port));
                drop(g);
                sleep_unless_stopped(&stop, backoff);
                backoff = (backoff * 2).min(Duration::from_secs(4));
                continue;
            }
        };
        backoff = Duration::from_millis(250);
        let mut codec = LinkCodec::new(Side::Console, config.mode, config.frame, config.dest64);
        {
            let mut g = lock(&shared);
            g.status.opens += 1;
            g.status.state = LinkState::Silent;
        }
        let mut next_send = Instant::now();
        // A setpoint handed over before this port opened was meant for a board that may have
        // restarted since: nothing of it goes out (not even its safe form, whose travel is the
        // old board's); the board's own hold stands until a new setpoint is made.
        let opened_at = Instant::now();
        let mut buf = [0u8; 512];
        let failure = loop {
            if stop.load(Ordering::Relaxed) {
                // Leaving (a platform switch, a quit): the machine's last word from here is the
                // safe form of what it was last given (once, as for a stale setpoint), never a
                // flying command cut off by the link closing.
                let command = lock(&shared).command.filter(|c| c.made_at >= opened_at);
                let last = transmit(command.as_ref(), Instant::now(), 0.0, safe_sent_for, None);
                if let Transmit::Safe(sp) = last {
                    let _ = port
                        .write_all(&codec.setpoint(&sp))
                        .and_then(|_| port.flush());
                }
                break None;
            }
            // Decide every loop (a setpoint that just went stale is made safe at once, not at
            // the next repeat); copy out first: a guard in a `match` head would live through it.
            let now = Instant::now();
            let (command, held_travel) = {
                let g = lock(&shared);
                let fresh = g
                    .last_telemetry_at
                    .is_some_and(|t| t.elapsed().as_secs_f64() < config.silent_after_s);
                let travel = g
                    .status
                    .telemetry
                    .filter(|_| fresh)
                    .map(|t| t.angles.travel_deg);
                (g.command.filter(|c| c.made_at >= opened_at), travel)
            };
            let decision = transmit(
                command.as_ref(),
                now,
                config.setpoint_max_age_s,
                safe_sent_for,
                held_travel,
            );
            let due = now >= next_send;
            let out = match decision {
                Transmit::Setpoint(sp) if due => Some(sp),
                Transmit::Safe(sp) => Some(sp),
                _ => None,
            };
            if let Some(sp) = out {
                let bytes = codec.setpoint(&sp);
                if let Err(e) = port.write_all(&bytes).and_then(|_| port.flush()) {
                    break Some(e);
                }
                let mut g = lock(&shared);
                g.status.sent += 1;
                if matches!(decision, Transmit::Safe(_)) {
                    safe_sent_for = command.map(|c| c.made_at);
                    g.status.stale_stops += 1;
                }
            }
            lock(&shared).status.quiet = match decision {
                Transmit::Setpoint(_) => None,
                Transmit::Safe(_) => Some(Quiet::Stale),
                Transmit::Nothing(q) => Some(q),
            };
            if due {
                next_send += period;
                if next_send < Instant::now() {
                    next_send = Instant::now() + period;
                }
            }
            match port.read(&mut buf) {
                Ok(0) => {}
                Ok(n) => {
                    let incoming = codec.feed(&buf[..n]);
                    let mut g = lock(&shared);
                    for i in incoming {
                        match i {
                            Incoming::Message(Message::Telemetry { telemetry, .. }) => {
                                g.status.received += 1;
                                g.status.telemetry = Some(telemetry);
                                g.last_telemetry_at = Some(Instant::now());
                            }
                            Incoming::Delivery { ok: true, .. } => g.status.delivered.0 += 1,
                            Incoming::Delivery { ok: false, .. } => g.status.delivered.1 += 1,
                            Incoming::Message(Message::Setpoint { .. }) => {}
                        }
                    }
                    (g.status.frames, g.status.lines) = codec.stats();
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => break Some(e),
            }
            let mut g = lock(&shared);
            let fresh = g
                .last_telemetry_at
                .is_some_and(|t| t.elapsed().as_secs_f64() < config.silent_after_s);
            g.status.state = if fresh {
                LinkState::Connected
            } else {
                LinkState::Silent
            };
        };
        if let Some(e) = failure {
            let mut g = lock(&shared);
            g.status.state = LinkState::Down;
            g.status.error = Some(format!("{}: {e}", config.port));
            drop(g);
            sleep_unless_stopped(&stop, backoff);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::HeliMode;

    fn flying(t0: Instant) -> StampedSetpoint {
        StampedSetpoint {
            setpoint: HeliSetpoint {
                mode: HeliMode::Imu,
                travel_deg: 40.0,
                elevation_deg: 8.0,
                pitch_deg: -5.0,
            },
            limits: HeliLimits {
                safe_elevation_deg: -2.0,
                ..HeliLimits::default()
            },
            made_at: t0,
        }
    }

    #[test]
    fn a_fresh_setpoint_is_sent_as_it_is() {
        let t0 = Instant::now();
        let c = flying(t0);
        for ms in [0, 100, 299] {
            let now = t0 + Duration::from_millis(ms);
            assert_eq!(
                transmit(Some(&c), now, 0.3, None, Some(12.0)),
                Transmit::Setpoint(c.setpoint),
                "{ms} ms"
            );
        }
        // A stamp after `now` counts as age 0.
        assert_eq!(
            transmit(
                Some(&flying(t0 + Duration::from_secs(1))),
                t0,
                0.3,
                None,
                None
            ),
            Transmit::Setpoint(c.setpoint)
        );
    }

    #[test]
    fn a_stale_setpoint_is_made_safe_once_then_the_link_is_quiet() {
        let t0 = Instant::now();
        let c = flying(t0);
        let late = t0 + Duration::from_millis(300);
        let safe = HeliSetpoint {
            mode: HeliMode::Gesture,
            travel_deg: 12.0,
            elevation_deg: -2.0,
            pitch_deg: 0.0,
        };
        // Travel held where the helicopter is (fresh telemetry), the command's own limits.
        assert_eq!(
            transmit(Some(&c), late, 0.3, None, Some(12.0)),
            Transmit::Safe(safe)
        );
        // No telemetry: travel held at the setpoint's.
        assert_eq!(
            transmit(Some(&c), late, 0.3, None, None),
            Transmit::Safe(HeliSetpoint {
                travel_deg: 40.0,
                ..safe
            })
        );
        assert_eq!(
            transmit(Some(&c), late, 0.3, None, Some(f64::NAN)),
            Transmit::Safe(HeliSetpoint {
                travel_deg: 40.0,
                ..safe
            })
        );
        // Once its safe form is out: nothing, however long it stays stale.
        for s in [0.3, 1.0, 3600.0] {
            let now = t0 + Duration::from_secs_f64(s);
            assert_eq!(
                transmit(Some(&c), now, 0.3, Some(t0), Some(12.0)),
                Transmit::Nothing(Quiet::Stale),
                "{s} s"
            );
        }
        // A fresh setpoint resumes sending; when it goes stale, its own safe form goes out.
        let t1 = t0 + Duration::from_secs(5);
        let again = flying(t1);
        assert_eq!(
            transmit(Some(&again), t1, 0.3, Some(t0), None),
            Transmit::Setpoint(again.setpoint)
        );
        assert!(matches!(
            transmit(
                Some(&again),
                t1 + Duration::from_secs(1),
                0.3,
                Some(t0),
                None
            ),
            Transmit::Safe(_)
        ));
    }

    #[test]
    fn disarmed_sends_nothing_and_a_bad_age_limit_fails_safe() {
        let t0 = Instant::now();
        assert_eq!(
            transmit(None, t0, 0.3, None, Some(1.0)),
            Transmit::Nothing(Quiet::Disarmed)
        );
        let c = flying(t0);
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(
                matches!(transmit(Some(&c), t0, bad, None, None), Transmit::Safe(_)),
                "{bad}"
            );
        }
    }

    #[test]
    fn the_age_limit_defaults_to_0_3_s_and_old_configs_still_load() {
        assert_eq!(
            LinkConfig::new("/dev/x").setpoint_max_age_s,
            SETPOINT_MAX_AGE_S
        );
        let old = r#"{"port":"/dev/x","baud":9600,"mode":"transparent","frame":"transmit","dest64":0,"rate_hz":20.0,"silent_after_s":1.0}"#;
        let c: LinkConfig = serde_json::from_str(old).expect("a config without the field");
        assert_eq!(c.setpoint_max_age_s, SETPOINT_MAX_AGE_S);
    }
}
