//! What the screens show of a flight-loop tick: the EMG envelope and rates, the timeline of
//! windows and events, the last event's delay, the forearm's attitude and the platform's
//! charts. Display only: nothing here reaches the platform.

use super::{App, EventDelay, EventPoint, HistoryPoint, TimelinePoint, HISTORY_S};
use crate::control::Attitude;
use crate::runtime::TickReport;

/// Seconds between two points of the platform charts.
const HISTORY_PERIOD_S: f64 = 0.1;

/// Seconds the measured rates average over.
const RATE_SPAN_S: f64 = 2.0;

impl App {
    /// Takes what the tick ending at `now` (console seconds) did onto the screens' state.
    pub(super) fn show_tick(&mut self, report: &TickReport, now: f64) {
        let alpha = 1.0 - (-1.0f32 / (200.0 * 0.1)).exp();
        for f in &report.frames {
            self.rate_window.push_back((now, true));
            for (e, x) in self.envelope.iter_mut().zip(f.frame.emg) {
                *e += alpha * (x.abs() - *e);
            }
        }
        for w in &report.windows {
            let out = w.output;
            self.latency_s = Some(match self.latency_s {
                None => out.latency_s,
                Some(m) => m + 0.1 * (out.latency_s - m),
            });
            self.timeline.push_back(TimelinePoint {
                t: now,
                predicted: out.gesture,
                truth: w.truth,
            });
            self.last_output = Some(out);
        }
        for e in &report.events {
            self.last_event_delay = e.delay_s.map(|delay_s| EventDelay {
                gesture: e.event.gesture,
                delay_s,
            });
            if let Some(Some(d)) = e.delay_s {
                // Another session, another profile or another model version of it (another
                // recognizer, another decider) starts its own median.
                let version = self
                    .flight
                    .pipeline()
                    .map_or(0, |pl| pl.profile.file.model_version);
                let name = self
                    .player()
                    .map(|p| format!("{} with {} v{version}", p.name, self.profile_name()));
                if self.session_delays.0 != name {
                    self.session_delays = (name, Vec::new());
                }
                self.session_delays.1.push(d);
            }
            self.events.push_back(EventPoint {
                t: now,
                gesture: e.event.gesture,
                confidence: e.event.confidence,
                applied: e.applied,
                corrects: e.event.corrects,
            });
        }
        for s in &report.imu {
            self.rate_window.push_back((now, false));
            let a = Attitude::from_quaternion(s.sample.quat);
            self.attitude = Some(a);
            self.calibrate_attitude(a);
        }
        while self
            .rate_window
            .front()
            .is_some_and(|(t, _)| now - t >= RATE_SPAN_S - 1e-9)
        {
            self.rate_window.pop_front();
        }
        let span = now.min(RATE_SPAN_S);
        let emg = self.rate_window.iter().filter(|(_, e)| *e).count();
        self.emg_rate_hz = emg as f64 / span;
        self.imu_rate_hz = (self.rate_window.len() - emg) as f64 / span;
        self.chart_point(now);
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
    }

    /// A point of the helicopter's charts every [`HISTORY_PERIOD_S`].
    fn chart_point(&mut self, now: f64) {
        let Some(view) = self.flight.platform().status().heli else {
            return;
        };
        if now < self.next_history {
            return;
        }
        self.next_history = now + HISTORY_PERIOD_S;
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
    }
}
