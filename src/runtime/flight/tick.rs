//! The flight loop's tick: the source's frames through the pipeline, windows to the platform's
//! Commander (only while armed), the platform's step, the recording, the links watched.

use super::*;

impl FlightLoop {
    /// Let time pass to `now_s` (console seconds, `dt_s` since the last tick): the source's
    /// frames through the pipeline, the Commander (events and attitudes only while armed: I1),
    /// the platform, the recorder.
    ///
    /// Data is judged by its own time, not by this tick's: every frame carries its arrival on
    /// the console's clock, every window the arrival of its newest frame, and the Commander is
    /// fed that. A window, its gesture event or an attitude older than the watchdog's timeout
    /// when this tick processes it (it queued while the loop stalled) is dropped, not applied:
    /// counted in [`Commander::stale`], its event shown as not applied. The recorder writes the
    /// arrival times too, so a recording made across a stall keeps the data's real span.
    pub fn tick(&mut self, now_s: f64, dt_s: f64, practice: bool) -> TickReport {
        let mut report = TickReport::default();
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return report;
        }
        // The recording's clock runs at the source's rate over this tick.
        let rate = self.source_rate();
        if let Some(r) = &mut self.recorder {
            r.set_rate(self.clock_s, rate);
        }
        self.clock_s = now_s;
        if let Some(s) = &mut self.synthetic {
            s.practice = practice;
        }
        let emitted = match self.source_mut() {
            Some(s) => s.advance(now_s, dt_s),
            None => Default::default(),
        };
        self.watch_armband_link();
        self.watch_radio_link();
        let recording = self.recorder.is_some();
        // This tick's records, each with its console time (data: its arrival), written in time
        // order once the tick's data is through (IMU samples interleave with the frames).
        let mut staged: Vec<(f64, Record)> = Vec::new();
        if recording {
            for note in &emitted.notes {
                staged.push((
                    now_s,
                    Record::Note {
                        t: 0.0,
                        text: note.clone(),
                    },
                ));
            }
            if let Some(percent) = emitted.battery {
                staged.push((now_s, Record::Battery { t: 0.0, percent }));
            }
            if let Some(r) = emitted.rates {
                staged.push((
                    now_s,
                    Record::Rates {
                        t: 0.0,
                        emg_hz: r.emg_hz,
                        imu_hz: r.imu_hz,
                        gaps: r.gaps,
                        lost_frames: r.lost_frames,
                    },
                ));
            }
        }
        report.notes = emitted.notes;
        if let Some(err) = self.live.as_ref().and_then(|l| l.failed.clone()) {
            // Bluetooth is unusable: the console falls back on a replay.
            self.disarm(Change::Source);
            self.live = None;
            report.live_failed = Some(err.to_string());
        }
        if emitted.restarted {
            self.reset_pipeline();
        }
        for f in &emitted.frames {
            if let Some(r) = &mut self.recorder {
                if let Some(pair) = r.pair_frame(f.frame.raw_emg(), f.arrived_s) {
                    staged.push(pair);
                }
            }
            let (window, event) = self.frame(f, now_s, recording, &mut staged);
            report.windows.extend(window);
            if let Some(e) = event {
                report.applied_inputs += usize::from(e.applied);
                report.events.push(e);
            }
        }
        for s in &emitted.imu {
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
            // Disarmed, the forearm moves nothing (I1); a stale attitude is dropped (counted),
            // as a stale window is.
            if self.armed() {
                let a = Attitude::from_quaternion(s.sample.quat);
                report.applied_inputs +=
                    usize::from(self.steer().on_attitude_from(s.arrived_s, now_s, a));
            }
        }
        // Stable: records of equal time keep the order they happened in.
        staged.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (at, record) in staged {
            if let Some(e) = self.record_at(at, record) {
                report.recording_stopped = Some(e);
            }
        }
        report.step = Some(self.step_platform(now_s, dt_s));
        if let Some(e) = self.record_platform(now_s) {
            report.recording_stopped = Some(e);
        }
        report.frames = emitted.frames;
        report.imu = emitted.imu;
        self.applied_inputs += report.applied_inputs as u64;
        report
    }

    /// One frame through the pipeline: the window's report when one falls due, and the
    /// event's when one fires (at the onset, or at a window).
    fn frame(
        &mut self,
        f: &ArrivedFrame,
        now_s: f64,
        recording: bool,
        staged: &mut Vec<(f64, Record)>,
    ) -> (Option<WindowReport>, Option<EventReport>) {
        let Some(pipeline) = self.pipeline.as_mut() else {
            return (None, None);
        };
        let out = pipeline.push(&f.frame, f.arrived_s);
        let window = out.window.map(|w| {
            let labels = self.player.as_ref().filter(|p| !p.labels.is_empty());
            let truth = labels.map(|p| p.label_at(f.t).map_or(Gesture::NoGesture, |l| l.gesture));
            // The window's data time: its newest frame's arrival. The watchdog judges by it.
            self.steer().on_window(w.arrived_s, now_s, w.confidence);
            if recording {
                staged.push((
                    w.arrived_s,
                    Record::Prediction {
                        t: 0.0,
                        gesture: w.gesture,
                        q: w.q,
                    },
                ));
            }
            WindowReport {
                output: w,
                session_t: f.t,
                truth,
            }
        });
        let event = out
            .event
            .map(|ev| self.event(ev, f, now_s, recording, staged));
        (window, event)
    }

    /// A gesture event fired at frame `f`: to the platform's mapping when armed and fresh
    /// (the Commander drops a stale one), the armband's buzz, its delay on a labelled source,
    /// and the recording.
    fn event(
        &mut self,
        ev: GestureEvent,
        f: &ArrivedFrame,
        now_s: f64,
        recording: bool,
        staged: &mut Vec<(f64, Record)>,
    ) -> EventReport {
        let data_s = f.arrived_s;
        let before = self.platform.mode().ok();
        // A stale event never reaches the mapping (nor buzzes the armband).
        let active =
            self.steering().is_fresh(data_s, now_s) && !self.steering().safety(now_s).is_tripped();
        // Disarmed, gestures are shown but change nothing (I1).
        // A correction of the onset decider's event undoes that event first (the Commander
        // checks that nothing else moved the mapping since).
        let applied = self.armed()
            && if ev.corrects {
                self.steer().on_corrected_gesture(data_s, now_s, ev.gesture)
            } else {
                self.steer().on_window_gesture(data_s, now_s, ev.gesture)
            };
        if self.vibrate_on_gesture && active && ev.gesture != Gesture::NoGesture {
            if let Some(l) = &self.live {
                l.vibrate(crate::myo::protocol::Vibration::Short);
            }
        }
        // What the operator feels: how long after the labelled onset it fired.
        let delay_s = self
            .player
            .as_ref()
            .filter(|p| !p.labels.is_empty())
            .map(|p| {
                p.label_at(f.t)
                    .filter(|l| l.gesture == ev.gesture)
                    .map(|l| f.t - l.start_s)
            });
        if recording {
            staged.push((
                data_s,
                Record::Gesture {
                    t: 0.0,
                    gesture: ev.gesture,
                    confidence: ev.confidence,
                },
            ));
            match self.platform.mode().ok() {
                Some(after) if Some(after) != before => staged.push((
                    data_s,
                    Record::Mode {
                        t: 0.0,
                        mode: after.label().to_lowercase(),
                    },
                )),
                _ => {}
            }
        }
        EventReport {
            event: ev,
            data_s,
            session_t: f.t,
            applied,
            delay_s,
        }
    }

    /// The platform's tick: it hands over what the Commander made (armed) or nothing; then,
    /// disarmed, the Commanders follow its hold.
    fn step_platform(&mut self, now_s: f64, dt_s: f64) -> Step {
        let step = self.platform.step(Drive {
            now_s,
            dt_s,
            armed: self.armed(),
        });
        self.safety = step.safety;
        self.follow_hold();
        step
    }

    /// A radio link (heli-xbee) that was connected and went down or silent disarms, so
    /// setpoints do not resume by themselves when it comes back (the operator arms again).
    fn watch_radio_link(&mut self) {
        match self.platform.status().link.map(|s| s.state) {
            Some(LinkState::Connected) => self.radio_connected = true,
            Some(LinkState::Down | LinkState::Silent) => {
                if std::mem::take(&mut self.radio_connected) {
                    self.disarm(Change::RadioLost);
                }
            }
            Some(LinkState::Connecting) => {}
            None => self.radio_connected = false,
        }
    }

    /// A live link that was streaming and dropped is a source change the operator did not make.
    fn watch_armband_link(&mut self) {
        use crate::myo::LinkState;
        let Some(state) = self.live.as_ref().map(|l| l.state) else {
            self.armband_streaming = false;
            return;
        };
        match state {
            LinkState::Streaming | LinkState::Stalled => self.armband_streaming = true,
            LinkState::Reconnecting
            | LinkState::Scanning
            | LinkState::Connecting
            | LinkState::Stopped
            | LinkState::Failed => {
                if std::mem::take(&mut self.armband_streaming) {
                    self.disarm(Change::ArmbandLost);
                }
            }
        }
    }
}
