//! The armband driver: find a Myo, connect, subscribe, stream raw EMG + IMU, keep the link alive,
//! reconnect when it drops, and leave the armband as it was found on exit.
//!
//! It is generic over [`Transport`], so the same code runs over btleplug and over the in-memory
//! [`super::fake::FakeArmband`] on simulated time (tokio's paused clock). Everything it learns
//! leaves as [`ArmbandEvent`]s on an unbounded channel; it takes [`DriverCommand`]s (vibrate,
//! stop) on another. Every Bluetooth call has a timeout (btleplug calls can hang forever on a
//! device that vanished).

use super::protocol::{
    self, CharKind, Command, FirmwareVersion, ImuData, SleepMode, Vibration, BATTERY_CHAR,
    COMMAND_CHAR, EMG_CHARS, FIRMWARE_CHAR, IMU_CHAR,
};
use super::timing::{FrameClock, RateMonitor, RateReport};
use super::transport::{Advert, LinkEvent, Transport, TransportError};
use serde::Serialize;
use std::future::Future;
use std::time::Duration;
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender};
use tokio::time::Instant;

/// Driver settings. The defaults are what the console and `myopilot record` use.
#[derive(Debug, Clone)]
pub struct DriverConfig {
    /// Pick this armband (MAC, any case, or name) when several are in range.
    pub device: Option<String>,
    /// How long one scan listens.
    pub scan_window: Duration,
    /// Limit on `connect`.
    pub connect_timeout: Duration,
    /// Limit on every other call (discover, subscribe, read, write, disconnect).
    pub op_timeout: Duration,
    /// Re-send never-sleep this often (the armband otherwise may drop the link).
    pub keep_alive: Duration,
    /// First wait before reconnecting; doubles per failure up to `backoff_max`.
    pub backoff_min: Duration,
    /// Longest wait between reconnection attempts (1 s: an armband that reappears is back
    /// within about 2 s).
    pub backoff_max: Duration,
    /// No EMG for this long while connected: re-send the streaming mode.
    pub stall_resend: Duration,
    /// No EMG for this long: drop the link and reconnect.
    pub stall_drop: Duration,
    /// How often a [`RateReport`] is sent.
    pub report_every: Duration,
}

impl Default for DriverConfig {
    fn default() -> Self {
        DriverConfig {
            device: None,
            scan_window: Duration::from_secs(2),
            connect_timeout: Duration::from_secs(5),
            op_timeout: Duration::from_secs(3),
            keep_alive: Duration::from_secs(10),
            backoff_min: Duration::from_millis(250),
            backoff_max: Duration::from_secs(1),
            stall_resend: Duration::from_secs(1),
            stall_drop: Duration::from_secs(4),
            report_every: Duration::from_secs(1),
        }
    }
}

/// Where the link is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkState {
    /// Looking for an armband.
    Scanning,
    /// Connecting and setting up.
    Connecting,
    /// Data flowing.
    Streaming,
    /// Connected, but no EMG for a while.
    Stalled,
    /// The link dropped; trying again.
    Reconnecting,
    /// Stopped on request; the armband was left in normal sleep mode.
    Stopped,
    /// Stopped by an error no retry can fix.
    Failed,
}

impl LinkState {
    /// Short word for the status line.
    pub fn label(self) -> &'static str {
        match self {
            LinkState::Scanning => "scanning",
            LinkState::Connecting => "connecting",
            LinkState::Streaming => "streaming",
            LinkState::Stalled => "stalled",
            LinkState::Reconnecting => "reconnecting",
            LinkState::Stopped => "stopped",
            LinkState::Failed => "failed",
        }
    }
}

/// The armband in use.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceSummary {
    /// Transport identifier.
    pub id: String,
    /// Name and address, for the operator.
    pub label: String,
    /// Bluetooth address.
    pub mac: Option<String>,
    /// Signal strength at the scan, dBm.
    pub rssi: Option<i16>,
    /// Firmware version, when it could be read.
    pub firmware: Option<FirmwareVersion>,
    /// Battery percent, when it could be read.
    pub battery: Option<u8>,
}

/// What the driver reports, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmbandEvent {
    /// The link state changed, with a line for the operator.
    Status {
        /// New state.
        state: LinkState,
        /// What happened, in words.
        text: String,
    },
    /// Connected and streaming set up.
    Connected(DeviceSummary),
    /// One EMG notification: two frames and their times (seconds since the driver started).
    Emg {
        /// Frame times, seconds.
        t_s: [f64; 2],
        /// The frames, raw readings.
        frames: protocol::EmgPair,
    },
    /// One IMU sample.
    Imu {
        /// Arrival time, seconds.
        t_s: f64,
        /// The sample.
        data: ImuData,
    },
    /// A battery reading.
    Battery {
        /// Arrival time, seconds.
        t_s: f64,
        /// Percent.
        percent: u8,
    },
    /// The link dropped.
    Disconnected {
        /// When, seconds.
        t_s: f64,
        /// Why, in words.
        reason: String,
    },
    /// Rates and gaps as measured now.
    Rates {
        /// When, seconds.
        t_s: f64,
        /// The figures.
        report: RateReport,
    },
    /// The driver stopped on an error no retry can fix.
    Failed(TransportError),
}

/// What the driver can be asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverCommand {
    /// Vibrate (feedback when a gesture is recognised).
    Vibrate(Vibration),
    /// Stop streaming, restore normal sleep, disconnect, end.
    Stop,
}

/// Picks the armband to use from a scan: only devices that advertise the Myo control service
/// (checked here, not trusted to the scan filter); the one named by `wanted` (MAC or name);
/// otherwise the strongest. The note says when there was a choice.
pub fn pick<'a>(
    adverts: &'a [Advert],
    wanted: Option<&str>,
) -> Result<(&'a Advert, Option<String>), String> {
    let myos: Vec<&Advert> = adverts.iter().filter(|a| a.is_myo()).collect();
    if let Some(w) = wanted {
        return myos
            .iter()
            .find(|a| a.matches(w))
            .map(|a| (*a, None))
            .ok_or_else(|| {
                let seen: Vec<String> = myos.iter().map(|a| a.label()).collect();
                if seen.is_empty() {
                    format!("armband {w} not in range (no Myo seen)")
                } else {
                    format!("armband {w} not in range (seen: {})", seen.join(", "))
                }
            });
    }
    let best = myos
        .iter()
        .max_by_key(|a| a.rssi.unwrap_or(i16::MIN))
        .ok_or_else(|| "no Myo armband in range (is it charged and awake? tap it)".to_string())?;
    let note = (myos.len() > 1).then(|| {
        format!(
            "{} armbands in range; using {} (strongest signal) — pick one with --device MAC",
            myos.len(),
            best.label()
        )
    });
    Ok((best, note))
}

enum Ended {
    Stopped,
    Lost(String),
}

struct Driver {
    config: DriverConfig,
    tx: UnboundedSender<ArmbandEvent>,
    start: Instant,
    clock: FrameClock,
    monitor: RateMonitor,
    last_value: [Option<(Instant, Vec<u8>)>; 5],
    state: Option<LinkState>,
}

async fn limited<T>(
    what: &str,
    limit: Duration,
    f: impl Future<Output = Result<T, TransportError>>,
) -> Result<T, TransportError> {
    match tokio::time::timeout(limit, f).await {
        Ok(r) => r,
        Err(_) => Err(TransportError::Timeout {
            what: what.to_string(),
            seconds: limit.as_secs_f64(),
        }),
    }
}

impl Driver {
    fn seconds(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.start).as_secs_f64()
    }

    fn emit(&self, event: ArmbandEvent) {
        // A consumer that went away is noticed by `tx.is_closed()` in the loop.
        let _ = self.tx.send(event);
    }

    fn status(&mut self, state: LinkState, text: impl Into<String>) {
        self.state = Some(state);
        self.emit(ArmbandEvent::Status {
            state,
            text: text.into(),
        });
    }

    fn duplicate(&mut self, slot: usize, value: &[u8], at: Instant) -> bool {
        let dup = self.last_value[slot].as_ref().is_some_and(|(t, v)| {
            v.as_slice() == value && at.saturating_duration_since(*t) < Duration::from_millis(2)
        });
        self.last_value[slot] = Some((at, value.to_vec()));
        dup
    }

    /// Decode one notification and pass it on; true when it carried EMG or IMU data.
    fn on_notification(&mut self, uuid: uuid::Uuid, value: &[u8], at: Instant) -> bool {
        let Some(kind) = CharKind::of(uuid) else {
            return false;
        };
        let t = self.seconds(at);
        match kind {
            CharKind::Emg(i) => {
                if self.duplicate(usize::from(i), value, at) {
                    self.monitor.on_duplicate();
                    return false;
                }
                match protocol::decode_emg(value) {
                    Ok(frames) => {
                        self.monitor.on_emg(t, 2);
                        let t_s = self.clock.stamp(t);
                        self.emit(ArmbandEvent::Emg { t_s, frames });
                        true
                    }
                    Err(_) => {
                        self.monitor.on_malformed();
                        false
                    }
                }
            }
            CharKind::Imu => {
                if self.duplicate(4, value, at) {
                    self.monitor.on_duplicate();
                    return false;
                }
                match protocol::decode_imu(value) {
                    Ok(data) => {
                        self.monitor.on_imu(t);
                        self.emit(ArmbandEvent::Imu { t_s: t, data });
                        true
                    }
                    Err(_) => {
                        self.monitor.on_malformed();
                        false
                    }
                }
            }
            CharKind::Battery => {
                if let Ok(percent) = protocol::decode_battery(value) {
                    self.emit(ArmbandEvent::Battery { t_s: t, percent });
                } else {
                    self.monitor.on_malformed();
                }
                false
            }
            _ => false,
        }
    }

    async fn write<T: Transport>(
        &self,
        t: &T,
        id: &str,
        command: Command,
    ) -> Result<(), TransportError> {
        limited(
            "write",
            self.config.op_timeout,
            t.write(id, COMMAND_CHAR, &command.encode()),
        )
        .await
    }

    async fn shutdown<T: Transport>(&mut self, t: &T, id: &str) {
        // Best effort each: the armband may already be gone.
        let _ = self.write(t, id, Command::STREAM_OFF).await;
        let _ = self
            .write(t, id, Command::SetSleepMode(SleepMode::Normal))
            .await;
        let _ = limited("disconnect", self.config.op_timeout, t.disconnect(id)).await;
        // The final figures, so a recording ends with what the whole stretch measured.
        let t_s = self.seconds(Instant::now());
        let report = self.monitor.report(t_s);
        self.emit(ArmbandEvent::Rates { t_s, report });
        self.monitor.end_stretch();
        self.status(
            LinkState::Stopped,
            "armband released (streaming off, normal sleep)",
        );
    }

    async fn session<T: Transport>(
        &mut self,
        t: &T,
        dev: &Advert,
        commands: &mut UnboundedReceiver<DriverCommand>,
    ) -> Result<Ended, TransportError> {
        let id = dev.id.as_str();
        let op = self.config.op_timeout;
        self.status(
            LinkState::Connecting,
            format!("connecting to {}", dev.label()),
        );
        limited("connect", self.config.connect_timeout, t.connect(id)).await?;
        let result = match self.set_up(t, dev).await {
            Ok((events, since)) => self.stream(t, id, events, since, commands).await,
            Err(e) => Err(e),
        };
        if let Ok(Ended::Lost(_)) | Err(_) = &result {
            let _ = limited("disconnect", op, t.disconnect(id)).await;
            self.monitor.end_stretch();
        }
        result
    }

    /// Discovers, reads, subscribes and starts raw streaming; returns the notification queue
    /// and the instant streaming began.
    async fn set_up<T: Transport>(
        &mut self,
        t: &T,
        dev: &Advert,
    ) -> Result<(UnboundedReceiver<LinkEvent>, Instant), TransportError> {
        let id = dev.id.as_str();
        let op = self.config.op_timeout;
        let chars = limited("discover services", op, t.discover(id)).await?;
        for needed in EMG_CHARS.iter().chain([&IMU_CHAR, &COMMAND_CHAR]) {
            if !chars.contains(needed) {
                return Err(TransportError::MissingCharacteristic {
                    device: dev.label(),
                    uuid: *needed,
                });
            }
        }
        let events = t.events(id).await?;
        let firmware = match limited("read firmware", op, t.read(id, FIRMWARE_CHAR)).await {
            Ok(bytes) => protocol::decode_firmware(&bytes).ok(),
            Err(_) => None,
        };
        let battery = if chars.contains(&BATTERY_CHAR) {
            match limited("read battery", op, t.read(id, BATTERY_CHAR)).await {
                Ok(bytes) => protocol::decode_battery(&bytes).ok(),
                Err(_) => None,
            }
        } else {
            None
        };
        for c in EMG_CHARS.iter().chain([&IMU_CHAR]) {
            limited("subscribe", op, t.subscribe(id, *c)).await?;
        }
        if chars.contains(&BATTERY_CHAR) {
            // Battery notifications are a nicety; a refusal is not a reason to drop the link.
            let _ = limited("subscribe", op, t.subscribe(id, BATTERY_CHAR)).await;
        }
        self.write(t, id, Command::SetSleepMode(SleepMode::NeverSleep))
            .await?;
        self.write(t, id, Command::STREAM_RAW).await?;
        let now = Instant::now();
        self.monitor.start_stretch(self.seconds(now));
        self.last_value = Default::default();
        let summary = DeviceSummary {
            id: dev.id.clone(),
            label: dev.label(),
            mac: dev.mac.clone(),
            rssi: dev.rssi,
            firmware,
            battery,
        };
        if let Some(p) = battery {
            self.emit(ArmbandEvent::Battery {
                t_s: self.seconds(now),
                percent: p,
            });
        }
        self.emit(ArmbandEvent::Connected(summary));
        let fw = firmware
            .map(|f| format!(", firmware {f}"))
            .unwrap_or_default();
        self.status(
            LinkState::Streaming,
            format!("{} connected{fw}: raw EMG 200 Hz + IMU 50 Hz", dev.label()),
        );
        Ok((events, now))
    }

    /// Streams until the link is lost or a stop arrives: notifications decoded, the keep-alive
    /// sent, a stall asked to stream again once and then dropped, rates reported.
    async fn stream<T: Transport>(
        &mut self,
        t: &T,
        id: &str,
        mut events: UnboundedReceiver<LinkEvent>,
        now: Instant,
        commands: &mut UnboundedReceiver<DriverCommand>,
    ) -> Result<Ended, TransportError> {
        let mut keep_alive =
            tokio::time::interval_at(now + self.config.keep_alive, self.config.keep_alive);
        let mut tick = tokio::time::interval(Duration::from_millis(250));
        let mut last_data = now;
        let mut next_report = now + self.config.report_every;
        let mut resent = false;
        loop {
            tokio::select! {
                ev = events.recv() => match ev {
                    Some(LinkEvent::Notification { uuid, value, at }) => {
                        if self.on_notification(uuid, &value, at) {
                            last_data = at;
                            if self.state == Some(LinkState::Stalled) {
                                self.status(LinkState::Streaming, "data flowing again");
                            }
                            resent = false;
                        }
                    }
                    Some(LinkEvent::Disconnected { .. }) => {
                        return Ok(Ended::Lost("the armband dropped the link".into()));
                    }
                    None => return Ok(Ended::Lost("the notification stream ended".into())),
                },
                _ = keep_alive.tick() => {
                    if let Err(e) = self.write(t, id, Command::SetSleepMode(SleepMode::NeverSleep)).await {
                        return Ok(Ended::Lost(format!("keep-alive failed: {e}")));
                    }
                }
                _ = tick.tick() => {
                    let now = Instant::now();
                    if self.tx.is_closed() {
                        self.shutdown(t, id).await;
                        return Ok(Ended::Stopped);
                    }
                    let silent = now.saturating_duration_since(last_data);
                    if silent >= self.config.stall_drop {
                        return Ok(Ended::Lost(format!(
                            "no data for {:.1} s",
                            silent.as_secs_f64()
                        )));
                    }
                    if silent >= self.config.stall_resend && !resent {
                        resent = true;
                        self.status(
                            LinkState::Stalled,
                            format!("no EMG for {:.1} s: asking the armband to stream again", silent.as_secs_f64()),
                        );
                        if let Err(e) = self.write(t, id, Command::STREAM_RAW).await {
                            return Ok(Ended::Lost(format!("re-sending the streaming mode failed: {e}")));
                        }
                    }
                    if now >= next_report {
                        next_report += self.config.report_every;
                        let t_s = self.seconds(now);
                        let report = self.monitor.report(t_s);
                        self.emit(ArmbandEvent::Rates { t_s, report });
                    }
                }
                cmd = commands.recv() => match cmd {
                    Some(DriverCommand::Vibrate(v)) => {
                        // Feedback only: a failed vibration is not worth the link.
                        let _ = self.write(t, id, Command::Vibrate(v)).await;
                    }
                    Some(DriverCommand::Stop) | None => {
                        self.shutdown(t, id).await;
                        return Ok(Ended::Stopped);
                    }
                },
            }
        }
    }
}

/// Wait `d`, or return true early when a stop arrives.
async fn wait_or_stop(d: Duration, commands: &mut UnboundedReceiver<DriverCommand>) -> bool {
    let deadline = Instant::now() + d;
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(deadline) => return false,
            cmd = commands.recv() => match cmd {
                Some(DriverCommand::Stop) | None => return true,
                Some(DriverCommand::Vibrate(_)) => {}
            },
        }
    }
}

/// Run the driver until a [`DriverCommand::Stop`] (or the command sender is dropped) or an error
/// no retry can fix (then [`ArmbandEvent::Failed`] is the last event). Times in events count
/// seconds from the call.
pub async fn run<T: Transport>(
    transport: T,
    config: DriverConfig,
    tx: UnboundedSender<ArmbandEvent>,
    mut commands: UnboundedReceiver<DriverCommand>,
) {
    let mut d = Driver {
        monitor: RateMonitor::new(2.0, 0.05, crate::signal::EMG_RATE_HZ),
        config,
        tx,
        start: Instant::now(),
        clock: FrameClock::new(),
        last_value: Default::default(),
        state: None,
    };
    let mut target: Option<Advert> = None;
    let mut failures: u32 = 0;
    loop {
        if d.tx.is_closed() {
            return;
        }
        let dev = match target.clone() {
            Some(dev) => dev,
            None => {
                d.status(LinkState::Scanning, "scanning for a Myo armband");
                let window = d.config.scan_window;
                let scanned = tokio::select! {
                    r = transport.scan(window) => r,
                    cmd = commands.recv() => match cmd {
                        Some(DriverCommand::Stop) | None => {
                            d.status(LinkState::Stopped, "stopped");
                            return;
                        }
                        Some(DriverCommand::Vibrate(_)) => continue,
                    },
                };
                match scanned {
                    Err(e) if e.is_fatal() => {
                        d.state = Some(LinkState::Failed);
                        d.emit(ArmbandEvent::Failed(e));
                        return;
                    }
                    Err(e) => {
                        d.status(LinkState::Scanning, format!("scan failed: {e}"));
                        if wait_or_stop(d.config.backoff_max, &mut commands).await {
                            d.status(LinkState::Stopped, "stopped");
                            return;
                        }
                        continue;
                    }
                    Ok(adverts) => match pick(&adverts, d.config.device.as_deref()) {
                        Ok((dev, note)) => {
                            if let Some(n) = note {
                                d.status(LinkState::Scanning, n);
                            }
                            target = Some(dev.clone());
                            dev.clone()
                        }
                        Err(why) => {
                            d.status(LinkState::Scanning, why);
                            continue;
                        }
                    },
                }
            }
        };
        let result = d.session(&transport, &dev, &mut commands).await;
        let reason = match result {
            Ok(Ended::Stopped) => return,
            Ok(Ended::Lost(reason)) => {
                // It streamed: the next failure starts the backoff from the bottom.
                failures = 0;
                reason
            }
            Err(e) if e.is_fatal() => {
                d.state = Some(LinkState::Failed);
                d.emit(ArmbandEvent::Failed(e));
                return;
            }
            Err(e) => e.to_string(),
        };
        if d.state == Some(LinkState::Streaming) || d.state == Some(LinkState::Stalled) {
            let t_s = d.seconds(Instant::now());
            d.emit(ArmbandEvent::Disconnected {
                t_s,
                reason: reason.clone(),
            });
        }
        failures = failures.saturating_add(1);
        let wait = d
            .config
            .backoff_min
            .saturating_mul(1 << (failures - 1).min(8))
            .min(d.config.backoff_max);
        d.status(
            LinkState::Reconnecting,
            format!(
                "{reason}; reconnecting in {:.2} s (attempt {failures})",
                wait.as_secs_f64()
            ),
        );
        // After many failed attempts on one armband, scan again (it may be another one now),
        // unless the operator named it.
        if failures >= 20 && d.config.device.is_none() {
            target = None;
            failures = 0;
        }
        if wait_or_stop(wait, &mut commands).await {
            d.status(LinkState::Stopped, "stopped");
            return;
        }
    }
}
