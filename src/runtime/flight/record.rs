//! The flight loop's recording: started and stopped by the operator, the header saying what the
//! source, the profile and the platform are, the command and telemetry records at 10 Hz.

use super::*;

impl FlightLoop {
    /// Start recording to `path` (refused when it exists); the header says what the source,
    /// the profile and the platform are.
    pub fn start_recording(&mut self, path: &Path) -> Result<(), String> {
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
            "platform": self.platform.kind().name,
        }));
        let rate = self.source_rate();
        let r = Recorder::create(path, &header, self.clock_s, rate).map_err(|e| e.to_string())?;
        self.recorder = Some(r);
        Ok(())
    }

    /// Finish the recording: its file and how many records it holds, or why it did not finish
    /// cleanly (None: nothing was recording).
    pub fn stop_recording(&mut self) -> Option<Result<(PathBuf, u64), String>> {
        let r = self.recorder.take()?;
        Some(r.finish().map_err(|e| e.to_string()))
    }

    /// A note into the recording, when one runs.
    pub fn record_note(&mut self, text: &str) -> Option<String> {
        self.record_event(Record::Note {
            t: 0.0,
            text: text.to_string(),
        })
    }

    /// Append a record stamped with the recording's clock at the loop's time now; the error
    /// that stopped the recording, if it did.
    pub(super) fn record_event(&mut self, record: Record) -> Option<String> {
        let now = self.clock_s;
        self.record_at(now, record)
    }

    pub(super) fn record_at(&mut self, console_s: f64, record: Record) -> Option<String> {
        let r = self.recorder.as_mut()?;
        match r.write_at(console_s, record) {
            Ok(()) => None,
            Err(e) => {
                self.recorder = None;
                Some(format!("recording stopped: {e}"))
            }
        }
    }

    /// The command and telemetry records, at 10 Hz, and the writer's periodic flush.
    pub(super) fn record_platform(&mut self, now_s: f64) -> Option<String> {
        let due = self
            .recorder
            .as_ref()
            .is_some_and(|r| now_s >= r.next_periodic_s);
        let view = self
            .platform
            .status()
            .heli
            .map(|h| (h.last_handed, h.telemetry));
        let mut stopped = None;
        if let (true, Some((last_handed, telemetry))) = (due, view) {
            if let Some(r) = &mut self.recorder {
                r.next_periodic_s = now_s + TELEMETRY_PERIOD_S;
            }
            let platform = self.platform.kind().name.to_string();
            if let Some((_, c)) = last_handed {
                let setpoint = BTreeMap::from([
                    ("travel_deg".to_string(), c.travel_deg),
                    ("elevation_deg".to_string(), c.elevation_deg),
                    ("pitch_deg".to_string(), c.pitch_deg),
                ]);
                let armed = self.armed();
                stopped = self.record_event(Record::Command {
                    t: 0.0,
                    platform: platform.clone(),
                    armed,
                    setpoint,
                });
            }
            if let Some(t) = telemetry {
                let values = BTreeMap::from([
                    ("travel_deg".to_string(), t.angles.travel_deg),
                    ("elevation_deg".to_string(), t.angles.elevation_deg),
                    ("pitch_deg".to_string(), t.angles.pitch_deg),
                    ("front_n".to_string(), t.front_n),
                    ("back_n".to_string(), t.back_n),
                ]);
                stopped = stopped.or(self.record_event(Record::Telemetry {
                    t: 0.0,
                    platform,
                    values,
                }));
            }
        }
        stopped.or(self.flush_recording())
    }

    pub(super) fn flush_recording(&mut self) -> Option<String> {
        let r = self.recorder.as_mut()?;
        match r.tick() {
            Ok(()) => None,
            Err(e) => {
                self.recorder = None;
                Some(format!("recording stopped: {e}"))
            }
        }
    }
}
