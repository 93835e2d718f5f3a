//! Headless recording of the live armband into a session file (`myopilot record`).
//!
//! The file is created only once the armband streams (so a failed connection leaves no empty
//! file behind) and never overwrites one that exists; it is written by the one session
//! [`Recorder`] (the console's too) on the driver's clock, line by line through the crash-safe
//! session writer, and records the link's events and measured rates next to the
//! data, so a session says whether it lost anything.

use super::driver::{self, ArmbandEvent, DriverCommand, DriverConfig, LinkState};
use super::timing::RateReport;
use super::transport::{Transport, TransportError};
use crate::session::{DeviceInfo, ImuKind, Record, Recorder, SessionError, SessionHeader};
use std::future::Future;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::mpsc::unbounded_channel;
use tokio::time::Instant;

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The session file.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// Bluetooth.
    #[error(transparent)]
    Bluetooth(#[from] TransportError),
    /// The output exists already.
    #[error("{0}: exists already; a recording never overwrites a file (choose another --out)")]
    Exists(PathBuf),
    /// Stopped before the armband ever streamed.
    #[error("stopped before any armband streamed: nothing recorded")]
    NothingRecorded,
}

/// Progress, sent about once a second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Seconds recorded.
    pub seconds: f64,
    /// Link state.
    pub state: LinkState,
    /// Rates and gaps.
    pub rates: RateReport,
    /// Battery percent.
    pub battery: Option<u8>,
}

/// What was recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    /// The file.
    pub path: PathBuf,
    /// Seconds of session time.
    pub seconds: f64,
    /// EMG frames written.
    pub emg_frames: u64,
    /// IMU samples written.
    pub imu_samples: u64,
    /// The last rate figures.
    pub rates: RateReport,
    /// Samples refused as out of range (a corrupted packet), not written.
    pub refused: u64,
}

struct Writer {
    /// The recording, from the first data on (its clock: the driver's seconds, rate 1).
    recorder: Option<Recorder>,
    path: PathBuf,
    user: Option<String>,
    emg_frames: u64,
    imu_samples: u64,
    refused: u64,
    pending_notes: Vec<String>,
    pending_battery: Option<u8>,
    device: DeviceInfo,
}

impl Writer {
    /// The recording, created at the first data (driver time `t_s`: the recording's zero).
    fn ensure(&mut self, t_s: f64) -> Result<&mut Recorder, RecordError> {
        if self.recorder.is_none() {
            let mut header = SessionHeader::new_myo(self.user.clone(), ImuKind::Real);
            header.device = self.device.clone();
            header.source = Some(serde_json::json!({ "kind": "myopilot record" }));
            let mut r = Recorder::create(&self.path, &header, t_s, 1.0)?;
            for text in std::mem::take(&mut self.pending_notes) {
                r.write_at_last(Record::Note { t: 0.0, text })?;
            }
            if let Some(percent) = self.pending_battery.take() {
                r.write_at_last(Record::Battery { t: 0.0, percent })?;
            }
            self.recorder = Some(r);
        }
        self.recorder.as_mut().ok_or(RecordError::NothingRecorded)
    }

    /// Seconds recorded so far.
    fn seconds(&self) -> f64 {
        self.recorder.as_ref().map_or(0.0, Recorder::last_t)
    }

    /// `record` at driver time `t_s`, or refused (counted) when its values are out of range.
    fn append(&mut self, t_s: f64, record: Record) -> Result<bool, RecordError> {
        if record.validate().is_err() {
            self.refused += 1;
            return Ok(false);
        }
        self.ensure(t_s)?.write_at(t_s, record)?;
        Ok(true)
    }

    fn note(&mut self, text: String) -> Result<(), RecordError> {
        match &mut self.recorder {
            Some(r) => r.write_at_last(Record::Note { t: 0.0, text })?,
            None => self.pending_notes.push(text),
        }
        Ok(())
    }

    fn handle(&mut self, ev: ArmbandEvent) -> Result<(), RecordError> {
        match ev {
            ArmbandEvent::Emg { t_s, frames } => {
                let record = Record::Emg {
                    t: 0.0,
                    frames: frames.to_vec(),
                };
                if self.append(t_s[1], record)? {
                    self.emg_frames += 2;
                }
            }
            ArmbandEvent::Imu { t_s, data } => {
                let record = Record::Imu {
                    t: 0.0,
                    quat: data.quat,
                    accel_g: data.accel_g,
                    gyro_dps: data.gyro_dps,
                };
                if self.append(t_s, record)? {
                    self.imu_samples += 1;
                }
            }
            ArmbandEvent::Battery { t_s, percent } => {
                if self.recorder.is_some() {
                    self.append(t_s, Record::Battery { t: 0.0, percent })?;
                } else {
                    self.pending_battery = Some(percent);
                }
            }
            ArmbandEvent::Rates { report, .. } => {
                if let Some(r) = &mut self.recorder {
                    r.write_at_last(Record::Rates {
                        t: 0.0,
                        emg_hz: report.emg_hz,
                        imu_hz: report.imu_hz,
                        gaps: report.gaps,
                        lost_frames: report.lost_frames,
                    })?;
                }
            }
            ArmbandEvent::Connected(d) => {
                self.device.mac = d.mac.clone();
                self.device.firmware = d.firmware.map(|f| f.to_string());
                self.note(format!("connected: {}", d.label))?;
            }
            ArmbandEvent::Status { text, .. } => self.note(text)?,
            ArmbandEvent::Disconnected { reason, .. } => {
                self.note(format!("link lost: {reason}"))?
            }
            _ => {}
        }
        if let Some(r) = &mut self.recorder {
            r.tick()?;
        }
        Ok(())
    }
}

/// Record from the armband found by `config` into `out` until `seconds` of data are in (None:
/// until `stop` completes, e.g. Ctrl-C). `progress` is called on every rate report.
pub async fn record<T: Transport>(
    transport: T,
    config: DriverConfig,
    out: &Path,
    user: Option<String>,
    seconds: Option<f64>,
    stop: impl Future<Output = ()>,
    mut progress: impl FnMut(&Progress),
) -> Result<RecordSummary, RecordError> {
    if out.exists() {
        return Err(RecordError::Exists(out.to_path_buf()));
    }
    let (etx, mut erx) = unbounded_channel();
    let (ctx, crx) = unbounded_channel();
    let driver = tokio::spawn(driver::run(transport, config, etx, crx));
    let mut w = Writer {
        recorder: None,
        path: out.to_path_buf(),
        user,
        emg_frames: 0,
        imu_samples: 0,
        refused: 0,
        pending_notes: Vec::new(),
        pending_battery: None,
        device: DeviceInfo {
            name: "Myo Armband".into(),
            mac: None,
            firmware: None,
        },
    };
    tokio::pin!(stop);
    let mut state = LinkState::Scanning;
    let mut battery = None;
    let mut rates = RateReport::default();
    let mut failure: Option<TransportError> = None;
    let far = Instant::now() + Duration::from_secs(86_400 * 365);
    let mut deadline = far;
    loop {
        tokio::select! {
            ev = erx.recv() => {
                let Some(ev) = ev else { break };
                match &ev {
                    ArmbandEvent::Status { state: s, .. } => state = *s,
                    ArmbandEvent::Battery { percent, .. } => battery = Some(*percent),
                    ArmbandEvent::Rates { report, .. } => {
                        rates = *report;
                        progress(&Progress { seconds: w.seconds(), state, rates, battery });
                    }
                    ArmbandEvent::Failed(e) => failure = Some(e.clone()),
                    _ => {}
                }
                let first = w.recorder.is_none();
                w.handle(ev)?;
                if first && w.recorder.is_some() {
                    if let Some(s) = seconds {
                        deadline = Instant::now() + Duration::from_secs_f64(s.max(0.0));
                    }
                }
                if failure.is_some() {
                    break;
                }
            }
            _ = &mut stop => break,
            _ = tokio::time::sleep_until(deadline) => break,
        }
    }
    let _ = ctx.send(DriverCommand::Stop);
    let rates_after = &mut rates;
    // The driver releases the armband; its last words go in the file, data after the stop
    // does not (the recording is the requested length).
    let _ = tokio::time::timeout(Duration::from_secs(5), async {
        while let Some(ev) = erx.recv().await {
            match ev {
                ArmbandEvent::Rates { report, .. } => {
                    *rates_after = report;
                    w.handle(ev)?;
                }
                ArmbandEvent::Status { .. } | ArmbandEvent::Disconnected { .. } => w.handle(ev)?,
                _ => {}
            }
        }
        Ok::<_, RecordError>(())
    })
    .await;
    let _ = driver.await;
    let seconds = w.seconds();
    let Some(recorder) = w.recorder.take() else {
        return Err(match failure {
            Some(e) => RecordError::Bluetooth(e),
            None => RecordError::NothingRecorded,
        });
    };
    let (path, _) = recorder.finish()?;
    Ok(RecordSummary {
        path,
        seconds,
        emg_frames: w.emg_frames,
        imu_samples: w.imu_samples,
        rates,
        refused: w.refused,
    })
}
