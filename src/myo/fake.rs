//! An in-memory Myo armband implementing [`Transport`] on tokio's clock, for testing the driver
//! (and the console) without a radio.
//!
//! It behaves as the fact sheet says the real one does: it advertises the control service,
//! streams only after `set_mode` raw EMG + IMU and only on subscribed characteristics, sends one
//! EMG notification every 10 ms rotating over the four EMG characteristics (two frames each,
//! 200 frames/s) and one IMU packet every 20 ms, stops streaming on a disconnect, and drops the
//! link after 30 s unless told never to sleep. Faults are injected on its own timeline (seconds
//! since it was made): lost, duplicated and truncated notifications, a dropped link with the
//! armband out of reach for a while, and a stall. Under `tokio::time::pause` an hour of
//! streaming runs in seconds.

use super::protocol::{
    self, Command, BATTERY_CHAR, COMMAND_CHAR, CONTROL_SERVICE, EMG_CHARS, FIRMWARE_CHAR, IMU_CHAR,
    INFO_CHAR,
};
use super::transport::{Advert, LinkEvent, Transport, TransportError};
use std::collections::HashSet;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};
use tokio::time::Instant;
use uuid::Uuid;

/// A fault on the fake's timeline.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Every notification between the two times (seconds) is lost in the air.
    Drop {
        /// From, seconds.
        from_s: f64,
        /// To, seconds.
        to_s: f64,
    },
    /// Every `every`-th EMG notification is delivered twice.
    Duplicate {
        /// Period, notifications.
        every: u64,
    },
    /// Every `every`-th EMG notification arrives cut to 15 bytes.
    WrongLength {
        /// Period, notifications.
        every: u64,
    },
    /// The link drops at `at_s`; the armband cannot be reached for `absent_s`.
    Disconnect {
        /// When, seconds.
        at_s: f64,
        /// Out of reach for, seconds.
        absent_s: f64,
    },
    /// Connected, but nothing is sent from `at_s` for `for_s`.
    Stall {
        /// From, seconds.
        at_s: f64,
        /// For, seconds.
        for_s: f64,
    },
}

/// How the fake armband is made.
#[derive(Debug, Clone)]
pub struct FakeConfig {
    /// Its address (also its transport id).
    pub mac: String,
    /// Its name.
    pub name: String,
    /// Signal strength, dBm.
    pub rssi: i16,
    /// Battery percent.
    pub battery: u8,
    /// EMG frames it plays in a loop (empty: low seeded noise).
    pub emg: Vec<[i8; 8]>,
    /// Faults.
    pub faults: Vec<Fault>,
    /// Other devices in range (other armbands, or devices that are not Myos at all).
    pub others: Vec<Advert>,
    /// Every call fails with this (no adapter, Bluetooth off, …).
    pub fail_with: Option<TransportError>,
    /// How long a connect takes.
    pub connect_delay: Duration,
}

impl Default for FakeConfig {
    fn default() -> Self {
        FakeConfig {
            mac: "D2:3B:85:94:32:8E".into(),
            name: "Myo".into(),
            rssi: -60,
            battery: 87,
            emg: Vec::new(),
            faults: Vec::new(),
            others: Vec::new(),
            fail_with: None,
            connect_delay: Duration::from_millis(80),
        }
    }
}

/// What the fake did, for tests to compare with what the driver delivered.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FakeCounters {
    /// EMG notifications put on the air (including lost ones, excluding duplicates).
    pub emg_notifications: u64,
    /// EMG notifications lost in the air.
    pub emg_lost: u64,
    /// IMU notifications put on the air.
    pub imu_notifications: u64,
    /// Successful connections.
    pub connections: u64,
    /// Commands written, with the fake's time in seconds.
    pub writes: Vec<(f64, Vec<u8>)>,
    /// Whether the armband was left in never-sleep mode.
    pub never_sleep: bool,
    /// Whether it is streaming.
    pub streaming: bool,
    /// Whether it is connected.
    pub connected: bool,
}

struct State {
    connected: bool,
    streaming: bool,
    never_sleep: bool,
    connected_at: Instant,
    subscribed: HashSet<Uuid>,
    sink: Option<UnboundedSender<LinkEvent>>,
    absent_until: Option<Instant>,
    fired: Vec<bool>,
    ticker: bool,
    counters: FakeCounters,
}

/// The fake armband; cheap to clone (clones share one armband).
#[derive(Clone)]
pub struct FakeArmband {
    config: Arc<FakeConfig>,
    epoch: Instant,
    state: Arc<Mutex<State>>,
}

impl FakeArmband {
    /// A fake armband, powered on now (its fault timeline starts now).
    pub fn new(config: FakeConfig) -> FakeArmband {
        let n = config.faults.len();
        FakeArmband {
            config: Arc::new(config),
            epoch: Instant::now(),
            state: Arc::new(Mutex::new(State {
                connected: false,
                streaming: false,
                never_sleep: false,
                connected_at: Instant::now(),
                subscribed: HashSet::new(),
                sink: None,
                absent_until: None,
                fired: vec![false; n],
                ticker: false,
                counters: FakeCounters::default(),
            })),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic in a test while holding the lock poisons it; the data is still usable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// What it did so far.
    pub fn counters(&self) -> FakeCounters {
        let s = self.lock();
        let mut c = s.counters.clone();
        c.never_sleep = s.never_sleep;
        c.streaming = s.streaming;
        c.connected = s.connected;
        c
    }

    /// Seconds on its timeline.
    pub fn seconds(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.epoch).as_secs_f64()
    }

    /// Its advertisement.
    pub fn advert(&self) -> Advert {
        Advert {
            id: self.config.mac.clone(),
            mac: Some(self.config.mac.clone()),
            name: Some(self.config.name.clone()),
            rssi: Some(self.config.rssi),
            services: vec![CONTROL_SERVICE],
        }
    }

    fn check(&self) -> Result<(), TransportError> {
        match &self.config.fail_with {
            Some(e) => Err(e.clone()),
            None => Ok(()),
        }
    }

    fn reachable(&self, s: &State, now: Instant) -> bool {
        s.absent_until.is_none_or(|t| now >= t)
    }

    fn own(&self, id: &str) -> Result<(), TransportError> {
        if id.eq_ignore_ascii_case(&self.config.mac) {
            Ok(())
        } else {
            Err(TransportError::NotFound(id.to_string()))
        }
    }

    fn connected(&self, id: &str) -> Result<MutexGuard<'_, State>, TransportError> {
        self.check()?;
        self.own(id)?;
        let s = self.lock();
        if s.connected {
            Ok(s)
        } else {
            Err(TransportError::NotConnected(id.to_string()))
        }
    }

    fn drop_link(&self, s: &mut State, now: Instant, absent: Duration) {
        s.connected = false;
        s.streaming = false;
        s.never_sleep = false;
        s.subscribed.clear();
        if let Some(sink) = s.sink.take() {
            let _ = sink.send(LinkEvent::Disconnected { at: now });
        }
        if absent > Duration::ZERO {
            s.absent_until = Some(now + absent);
        }
    }

    fn start_ticker(&self) {
        let mut s = self.lock();
        if s.ticker {
            return;
        }
        s.ticker = true;
        drop(s);
        let me = self.clone();
        tokio::spawn(async move { me.tick_forever().await });
    }

    fn emg_pair(&self, k: u64, rng: &mut crate::synth::Rng) -> [u8; 16] {
        let mut out = [0u8; 16];
        for half in 0..2 {
            let frame: [i8; 8] = if self.config.emg.is_empty() {
                std::array::from_fn(|_| (2.0 * rng.normal()).round().clamp(-128.0, 127.0) as i8)
            } else {
                let i = (2 * k + half) as usize % self.config.emg.len();
                self.config.emg[i]
            };
            for (c, v) in frame.iter().enumerate() {
                out[8 * half as usize + c] = *v as u8;
            }
        }
        out
    }

    fn imu_packet(t_s: f64) -> [u8; 20] {
        // The forearm turning slowly about the vertical, at rest otherwise.
        let yaw = 0.2 * (0.1 * t_s).sin();
        let q = [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()];
        let mut raw = [0i16; 10];
        for i in 0..4 {
            raw[i] = (q[i] * protocol::ORIENTATION_SCALE).round() as i16;
        }
        raw[6] = protocol::ACCELEROMETER_SCALE as i16;
        let mut out = [0u8; 20];
        for (i, v) in raw.iter().enumerate() {
            out[2 * i..2 * i + 2].copy_from_slice(&v.to_le_bytes());
        }
        out
    }

    async fn tick_forever(self) {
        let period = Duration::from_millis(10);
        let mut rng = crate::synth::Rng::new(7);
        let mut k: u64 = 0;
        let mut emg_sent: u64 = 0;
        loop {
            k += 1;
            let at = self.epoch + period * (k as u32);
            tokio::time::sleep_until(at).await;
            let t = self.seconds(at);
            let mut s = self.lock();
            // Faults that change the link.
            for (i, f) in self.config.faults.iter().enumerate() {
                if let Fault::Disconnect { at_s, absent_s } = f {
                    if !s.fired[i] && t >= *at_s {
                        s.fired[i] = true;
                        if s.connected {
                            self.drop_link(&mut s, at, Duration::from_secs_f64(*absent_s));
                        } else {
                            s.absent_until = Some(at + Duration::from_secs_f64(*absent_s));
                        }
                    }
                }
            }
            if s.connected
                && !s.never_sleep
                && at.saturating_duration_since(s.connected_at) >= Duration::from_secs(30)
            {
                // The armband's own idle sleep: what never-sleep is for.
                self.drop_link(&mut s, at, Duration::ZERO);
            }
            if !(s.connected && s.streaming) {
                continue;
            }
            let stalled = self.config.faults.iter().any(
                |f| matches!(f, Fault::Stall { at_s, for_s } if t >= *at_s && t < at_s + for_s),
            );
            if stalled {
                continue;
            }
            let lost =
                self.config.faults.iter().any(
                    |f| matches!(f, Fault::Drop { from_s, to_s } if t >= *from_s && t < *to_s),
                );
            let ch = EMG_CHARS[(k % 4) as usize];
            if s.subscribed.contains(&ch) {
                let bytes = self.emg_pair(emg_sent, &mut rng);
                emg_sent += 1;
                s.counters.emg_notifications += 1;
                let n = s.counters.emg_notifications;
                if lost {
                    s.counters.emg_lost += 1;
                } else if let Some(sink) = &s.sink {
                    let cut = self.config.faults.iter().any(
                        |f| matches!(f, Fault::WrongLength { every } if *every > 0 && n.is_multiple_of(*every)),
                    );
                    let value = if cut {
                        bytes[..15].to_vec()
                    } else {
                        bytes.to_vec()
                    };
                    let twice = self.config.faults.iter().any(
                        |f| matches!(f, Fault::Duplicate { every } if *every > 0 && n.is_multiple_of(*every)),
                    );
                    for _ in 0..(1 + usize::from(twice)) {
                        let _ = sink.send(LinkEvent::Notification {
                            uuid: ch,
                            value: value.clone(),
                            at,
                        });
                    }
                }
            }
            if k.is_multiple_of(2) && s.subscribed.contains(&IMU_CHAR) {
                s.counters.imu_notifications += 1;
                if !lost {
                    if let Some(sink) = &s.sink {
                        let _ = sink.send(LinkEvent::Notification {
                            uuid: IMU_CHAR,
                            value: Self::imu_packet(t).to_vec(),
                            at,
                        });
                    }
                }
            }
        }
    }
}

impl Transport for FakeArmband {
    async fn scan(&self, window: Duration) -> Result<Vec<Advert>, TransportError> {
        self.check()?;
        self.start_ticker();
        tokio::time::sleep(window).await;
        let now = Instant::now();
        let mut out = self.config.others.clone();
        let s = self.lock();
        if self.reachable(&s, now) && !s.connected {
            out.push(self.advert());
        }
        Ok(out)
    }

    async fn connect(&self, id: &str) -> Result<(), TransportError> {
        self.check()?;
        self.own(id)?;
        self.start_ticker();
        tokio::time::sleep(self.config.connect_delay).await;
        let now = Instant::now();
        let mut s = self.lock();
        if !self.reachable(&s, now) {
            return Err(TransportError::NotFound(id.to_string()));
        }
        if !s.connected {
            s.connected = true;
            s.connected_at = now;
            s.counters.connections += 1;
        }
        Ok(())
    }

    async fn discover(&self, id: &str) -> Result<Vec<Uuid>, TransportError> {
        drop(self.connected(id)?);
        tokio::time::sleep(Duration::from_millis(40)).await;
        let mut chars = vec![
            INFO_CHAR,
            FIRMWARE_CHAR,
            COMMAND_CHAR,
            IMU_CHAR,
            BATTERY_CHAR,
        ];
        chars.extend(EMG_CHARS);
        Ok(chars)
    }

    async fn subscribe(&self, id: &str, uuid: Uuid) -> Result<(), TransportError> {
        self.connected(id)?.subscribed.insert(uuid);
        Ok(())
    }

    async fn read(&self, id: &str, uuid: Uuid) -> Result<Vec<u8>, TransportError> {
        drop(self.connected(id)?);
        Ok(match uuid {
            FIRMWARE_CHAR => vec![1, 0, 5, 0, 0xb2, 0x07, 2, 0],
            BATTERY_CHAR => vec![self.config.battery],
            INFO_CHAR => {
                let mut v = vec![0u8; 20];
                let mac = self
                    .config
                    .mac
                    .split(':')
                    .filter_map(|h| u8::from_str_radix(h, 16).ok())
                    .collect::<Vec<u8>>();
                for (i, b) in mac.iter().rev().take(6).enumerate() {
                    v[i] = *b;
                }
                v
            }
            other => {
                return Err(TransportError::Other(format!(
                    "characteristic {other} is not readable"
                )))
            }
        })
    }

    async fn write(&self, id: &str, uuid: Uuid, bytes: &[u8]) -> Result<(), TransportError> {
        let mut s = self.connected(id)?;
        if uuid != COMMAND_CHAR {
            return Err(TransportError::Other(format!(
                "characteristic {uuid} is not writable"
            )));
        }
        let t = self.seconds(Instant::now());
        s.counters.writes.push((t, bytes.to_vec()));
        if bytes == Command::STREAM_RAW.encode().as_slice() {
            s.streaming = true;
        } else if bytes.first() == Some(&0x01) {
            s.streaming = false;
        } else if bytes == [0x09, 0x01, 0x01] {
            s.never_sleep = true;
        } else if bytes == [0x09, 0x01, 0x00] {
            s.never_sleep = false;
        }
        Ok(())
    }

    async fn events(&self, id: &str) -> Result<UnboundedReceiver<LinkEvent>, TransportError> {
        let mut s = self.connected(id)?;
        let (tx, rx) = unbounded_channel();
        s.sink = Some(tx);
        Ok(rx)
    }

    async fn disconnect(&self, id: &str) -> Result<(), TransportError> {
        self.check()?;
        self.own(id)?;
        let mut s = self.lock();
        if s.connected {
            s.connected = false;
            s.streaming = false;
            s.subscribed.clear();
            s.sink = None;
        }
        Ok(())
    }
}
