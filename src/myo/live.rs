//! The live armband as the console and the recorder see it: the driver running in the
//! background, its events drained without blocking into frames (IMU held onto them, as replay
//! does), IMU samples, battery and link state.

use super::driver::{self, ArmbandEvent, DeviceSummary, DriverCommand, DriverConfig, LinkState};
use super::protocol::Vibration;
use super::timing::RateReport;
use super::transport::{Transport, TransportError};
use crate::session::TimedFrame;
use crate::signal::{Frame, ImuSample};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant as StdInstant};
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver, UnboundedSender};
use tokio::time::Instant;

/// What arrived since the last drain.
#[derive(Debug, Default)]
pub struct LiveBatch {
    /// EMG frames in arrival order, times in seconds since the driver started (the driver's
    /// arrival stamps: [`LiveArmband::driver_now_s`] maps them onto another clock), the latest
    /// IMU orientation held onto each.
    pub frames: Vec<TimedFrame>,
    /// IMU samples, (arrival, seconds since the driver started; sample).
    pub imu: Vec<(f64, ImuSample)>,
    /// A new battery reading.
    pub battery: Option<u8>,
    /// Link events in words (connected, dropped, stalled, …), for the status line and the
    /// session file.
    pub notes: Vec<String>,
    /// The stream was interrupted (a reconnect): what follows is not continuous with before.
    pub restarted: bool,
    /// New rate figures.
    pub rates: Option<RateReport>,
}

/// A live armband: the driver and the state it reported.
pub struct LiveArmband {
    events: UnboundedReceiver<ArmbandEvent>,
    commands: UnboundedSender<DriverCommand>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Link state.
    pub state: LinkState,
    /// The last status line from the driver.
    pub status: String,
    /// The armband in use, once connected.
    pub device: Option<DeviceSummary>,
    /// Latest battery percent.
    pub battery: Option<u8>,
    /// Latest rate figures.
    pub rates: RateReport,
    /// The error that stopped the driver, if one did.
    pub failed: Option<TransportError>,
    held_imu: Option<ImuSample>,
    connections: u64,
    pending: std::collections::VecDeque<ArmbandEvent>,
    /// When the driver's clock started (its stamps count from there), set by the task that
    /// runs it just before the driver takes its own start.
    origin: Arc<OnceLock<Instant>>,
}

impl LiveArmband {
    fn with_channels(
        events: UnboundedReceiver<ArmbandEvent>,
        commands: UnboundedSender<DriverCommand>,
        thread: Option<std::thread::JoinHandle<()>>,
        origin: Arc<OnceLock<Instant>>,
    ) -> LiveArmband {
        LiveArmband {
            events,
            commands,
            thread,
            state: LinkState::Scanning,
            status: "starting the Bluetooth driver".into(),
            device: None,
            battery: None,
            rates: RateReport::default(),
            failed: None,
            held_imu: None,
            connections: 0,
            pending: std::collections::VecDeque::new(),
            origin,
        }
    }

    /// Where the driver's clock stands now: seconds since it started, the scale of every
    /// arrival stamp it sends (`t_s`). A caller maps a stamp onto its own clock by its age,
    /// `own_now - (driver_now_s - t_s)`, which stays true however late the stamp is handed
    /// over. None until the driver has started. Measured on tokio's clock, as the driver's
    /// stamps are (real time, or a test's paused time).
    pub fn driver_now_s(&self) -> Option<f64> {
        self.origin
            .get()
            .map(|o| Instant::now().saturating_duration_since(*o).as_secs_f64())
    }

    /// The real armband: a thread of its own runs a tokio runtime with btleplug and the driver
    /// (so the console's loop never waits on Bluetooth). When Bluetooth is unusable the first
    /// drain reports why ([`LiveArmband::failed`]).
    pub fn start_ble(config: DriverConfig) -> LiveArmband {
        LiveArmband::start_thread(config, super::ble::BleTransport::new)
    }

    /// The driver on a thread of its own, over the transport `make` opens there.
    pub fn start_thread<T, F, Fut>(config: DriverConfig, make: F) -> LiveArmband
    where
        T: Transport,
        F: FnOnce() -> Fut + Send + 'static,
        Fut: std::future::Future<Output = Result<T, TransportError>>,
    {
        let (etx, erx) = unbounded_channel();
        let (ctx, crx) = unbounded_channel();
        let thread_tx = etx.clone();
        let origin = Arc::new(OnceLock::new());
        let thread_origin = origin.clone();
        let spawned = std::thread::Builder::new()
            .name("myo".into())
            .spawn(move || {
                let rt = match tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                {
                    Ok(rt) => rt,
                    Err(e) => {
                        let _ = thread_tx.send(ArmbandEvent::Failed(TransportError::Other(
                            format!("cannot start the Bluetooth runtime: {e}"),
                        )));
                        return;
                    }
                };
                rt.block_on(async move {
                    match make().await {
                        Ok(t) => {
                            // The driver's stamps count from its first poll, just after this.
                            let _ = thread_origin.set(Instant::now());
                            driver::run(t, config, thread_tx, crx).await
                        }
                        Err(e) => {
                            let _ = thread_tx.send(ArmbandEvent::Failed(e));
                        }
                    }
                });
            });
        match spawned {
            Ok(h) => LiveArmband::with_channels(erx, ctx, Some(h), origin),
            Err(e) => {
                let _ = etx.send(ArmbandEvent::Failed(TransportError::Other(format!(
                    "cannot start the Bluetooth thread: {e}"
                ))));
                LiveArmband::with_channels(erx, ctx, None, origin)
            }
        }
    }

    /// The driver over any transport, spawned on the current tokio runtime (tests and the fake
    /// armband).
    pub fn start_on<T: Transport>(transport: T, config: DriverConfig) -> LiveArmband {
        let (etx, erx) = unbounded_channel();
        let (ctx, crx) = unbounded_channel();
        let origin = Arc::new(OnceLock::new());
        let task_origin = origin.clone();
        tokio::spawn(async move {
            // The driver's stamps count from its first poll, which is now.
            let _ = task_origin.set(Instant::now());
            driver::run(transport, config, etx, crx).await
        });
        LiveArmband::with_channels(erx, ctx, None, origin)
    }

    /// Wait until something has arrived (for a loop that wakes on data instead of polling;
    /// the event is kept for the next [`LiveArmband::drain`]). Never returns once the driver
    /// has ended.
    pub async fn ready(&mut self) {
        if !self.pending.is_empty() {
            return;
        }
        match self.events.recv().await {
            Some(ev) => self.pending.push_back(ev),
            None => std::future::pending::<()>().await,
        }
    }

    /// Everything that arrived since the last call; never waits.
    pub fn drain(&mut self) -> LiveBatch {
        let mut out = LiveBatch::default();
        while let Some(ev) = self
            .pending
            .pop_front()
            .or_else(|| self.events.try_recv().ok())
        {
            match ev {
                ArmbandEvent::Emg { t_s, frames } => {
                    for (t, raw) in t_s.into_iter().zip(frames) {
                        let mut frame = Frame::from_raw_emg(raw);
                        if let Some(s) = self.held_imu {
                            frame.quat = s.quat.map(|v| v as f32);
                            frame.imu_present = true;
                        }
                        out.frames.push(TimedFrame { t, frame });
                    }
                }
                ArmbandEvent::Imu { t_s, data } => {
                    let s = ImuSample::from(data);
                    self.held_imu = Some(s);
                    out.imu.push((t_s, s));
                }
                ArmbandEvent::Battery { percent, .. } => {
                    self.battery = Some(percent);
                    out.battery = Some(percent);
                }
                ArmbandEvent::Connected(d) => {
                    self.connections += 1;
                    if let Some(b) = d.battery {
                        self.battery = Some(b);
                    }
                    self.device = Some(d);
                    out.restarted = true;
                }
                ArmbandEvent::Status { state, text } => {
                    self.state = state;
                    self.status = text.clone();
                    out.notes.push(text);
                }
                ArmbandEvent::Disconnected { reason, .. } => {
                    self.held_imu = None;
                    out.notes.push(format!("armband link lost: {reason}"));
                }
                ArmbandEvent::Rates { report, .. } => {
                    self.rates = report;
                    out.rates = Some(report);
                }
                ArmbandEvent::Failed(e) => {
                    self.state = LinkState::Failed;
                    self.status = e.to_string();
                    out.notes.push(e.to_string());
                    self.failed = Some(e);
                }
            }
        }
        out
    }

    /// Times the armband connected (1 after the first connection; more after reconnects).
    pub fn connections(&self) -> u64 {
        self.connections
    }

    /// A short vibration on the armband (feedback for a recognised gesture).
    pub fn vibrate(&self, v: Vibration) {
        let _ = self.commands.send(DriverCommand::Vibrate(v));
    }

    /// Stop: streaming off, normal sleep, disconnect. Waits up to 3 s for a driver on its own
    /// thread to finish.
    pub fn stop(&mut self) {
        let _ = self.commands.send(DriverCommand::Stop);
        if let Some(h) = self.thread.take() {
            let start = StdInstant::now();
            while !h.is_finished() && start.elapsed() < Duration::from_secs(3) {
                std::thread::sleep(Duration::from_millis(10));
            }
            if h.is_finished() {
                let _ = h.join();
            }
        }
    }

    /// One line for the status bar: device, state, measured rates, battery.
    pub fn summary(&self) -> String {
        let name = self
            .device
            .as_ref()
            .map(|d| d.label.clone())
            .unwrap_or_else(|| "Myo".into());
        let mut s = format!("{name} {}", self.state.label());
        if matches!(self.state, LinkState::Streaming | LinkState::Stalled) {
            s.push_str(&format!(
                " EMG {:.1} IMU {:.1} Hz",
                self.rates.emg_hz, self.rates.imu_hz
            ));
            if self.rates.gaps > 0 {
                s.push_str(&format!(
                    " gaps {} (~{} lost)",
                    self.rates.gaps, self.rates.lost_frames
                ));
            }
        }
        if let Some(b) = self.battery {
            s.push_str(&format!(" bat {b}%"));
        }
        s
    }
}

impl Drop for LiveArmband {
    fn drop(&mut self) {
        self.stop();
    }
}
