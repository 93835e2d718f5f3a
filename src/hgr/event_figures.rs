//! The figures of a recognizer's events on recorded takes, measured from each take's movement
//! onset ([`super::onset::movement_onset`], against the user's rest level): the delay to the
//! first right event, the share of takes whose first event is right, the takes with none, and
//! the events fired at rest. `eval` prints them of the console's events; the onset decider's
//! study (`crate::study::onset`) of each recognizer apart.

use super::decider::OnsetEvent;
use super::onset::{labelled_onset, movement_onset, RestLevel};
use crate::gesture::Gesture;
use crate::session::EpnSample;

/// What a take's replay through a decider gave, against its movement onset.
#[derive(Debug, Clone, PartialEq)]
pub struct TakeEvents {
    /// The take's gesture.
    pub gesture: Gesture,
    /// Its movement onset (None: a rest take).
    pub onset: Option<usize>,
    /// Its labelled onset (None: a rest take).
    pub labelled: Option<usize>,
    /// Points in it at rest (a rest take whole, else before the movement onset).
    pub rest_points: usize,
    /// Every event, in order.
    pub events: Vec<OnsetEvent>,
    /// Decisions made (rest named included).
    pub decisions: u64,
}

impl TakeEvents {
    /// A take's `events` (gesture, 1-based point, as `eval --events` writes them) against its
    /// movement onset, measured against `rest`.
    pub fn of(sample: &EpnSample, events: &[(Gesture, usize)], rest: &RestLevel) -> TakeEvents {
        let events = events
            .iter()
            .map(|&(gesture, point)| {
                let point = point.saturating_sub(1) as u64;
                OnsetEvent {
                    gesture,
                    confidence: 1.0,
                    point,
                    onset_point: point,
                }
            })
            .collect();
        TakeEvents::from_decider(sample, events, 0, rest)
    }

    /// A take's events as a decider fired them (0-based points), with its `decisions`,
    /// against its movement onset, measured against `rest`.
    pub fn from_decider(
        sample: &EpnSample,
        events: Vec<OnsetEvent>,
        decisions: u64,
        rest: &RestLevel,
    ) -> TakeEvents {
        let gesture = sample.gesture.unwrap_or(Gesture::NoGesture);
        let labelled = labelled_onset(sample).filter(|_| gesture != Gesture::NoGesture);
        let onset = labelled.map(|l| movement_onset(&sample.emg, l, rest));
        TakeEvents {
            gesture,
            onset,
            labelled,
            rest_points: onset.unwrap_or(sample.emg.len()),
            events,
            decisions,
        }
    }
}

/// The figures of many replayed takes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EventFigures {
    /// Gesture takes.
    pub takes: usize,
    /// Of them, those whose first event at or after the movement onset is the right gesture.
    pub first_right: usize,
    /// Those with no right event at or after the onset.
    pub no_right: usize,
    /// Movement onset → first right event, seconds, one per take that has one.
    pub delays_s: Vec<f64>,
    /// The same from the labelled onset.
    pub delays_from_label_s: Vec<f64>,
    /// Events fired at rest (rest takes, and before each gesture's movement onset).
    pub rest_events: usize,
    /// Seconds at rest those came from.
    pub rest_s: f64,
}

impl EventFigures {
    /// Adds one take's replay.
    pub fn add(&mut self, t: &TakeEvents) {
        let rest_events = t
            .events
            .iter()
            .filter(|e| (e.point as usize) < t.rest_points)
            .count();
        self.rest_events += rest_events;
        self.rest_s += t.rest_points as f64 / 200.0;
        let (Some(onset), Some(labelled)) = (t.onset, t.labelled) else {
            return;
        };
        self.takes += 1;
        let after: Vec<&OnsetEvent> = t
            .events
            .iter()
            .filter(|e| e.point as usize >= onset)
            .collect();
        if after.first().is_some_and(|e| e.gesture == t.gesture) {
            self.first_right += 1;
        }
        match after.iter().find(|e| e.gesture == t.gesture) {
            Some(e) => {
                self.delays_s.push((e.point as f64 - onset as f64) / 200.0);
                self.delays_from_label_s
                    .push((e.point as f64 - labelled as f64) / 200.0);
            }
            None => self.no_right += 1,
        }
    }

    /// The figures of `answers`' events, each on the take of the same key in `samples`
    /// (answers with no such take left out), movement onsets against `rest`.
    pub fn of_answers<'a, 'b>(
        samples: impl IntoIterator<Item = &'a EpnSample>,
        answers: impl IntoIterator<Item = &'b crate::hgr::Answer>,
        rest: &RestLevel,
    ) -> EventFigures {
        let by_id: std::collections::HashMap<&str, &EpnSample> =
            samples.into_iter().map(|s| (s.id.as_str(), s)).collect();
        let mut figures = EventFigures::default();
        for a in answers {
            if let Some(s) = by_id.get(a.id.as_str()) {
                let events: Vec<(Gesture, usize)> =
                    a.events.iter().map(|e| (e.gesture, e.point)).collect();
                figures.add(&TakeEvents::of(s, &events, rest));
            }
        }
        figures
    }

    /// Pools another set.
    pub fn merge(&mut self, o: &EventFigures) {
        self.takes += o.takes;
        self.first_right += o.first_right;
        self.no_right += o.no_right;
        self.delays_s.extend(&o.delays_s);
        self.delays_from_label_s.extend(&o.delays_from_label_s);
        self.rest_events += o.rest_events;
        self.rest_s += o.rest_s;
    }

    /// Events per minute of rest.
    pub fn rest_per_minute(&self) -> f64 {
        if self.rest_s > 0.0 {
            self.rest_events as f64 / (self.rest_s / 60.0)
        } else {
            0.0
        }
    }

    /// One line: median and p90 delay, the first-right share, no-right takes, rest events.
    pub fn line(&self) -> String {
        let q = crate::hgr::median_p90(&self.delays_s);
        let ql = crate::hgr::median_p90(&self.delays_from_label_s);
        let pct = |a: usize| 100.0 * a as f64 / self.takes.max(1) as f64;
        format!(
            "{} takes: onset → first right event median {} / p90 {} (from the label {} / {}); first event right {:.1} %; no right event {} ({:.1} %); {:.2} events per minute of rest ({} in {:.1} min)",
            self.takes,
            q.map_or("—".into(), |q| format!("{:.3} s", q.0)),
            q.map_or("—".into(), |q| format!("{:.3} s", q.1)),
            ql.map_or("—".into(), |q| format!("{:.3} s", q.0)),
            ql.map_or("—".into(), |q| format!("{:.3} s", q.1)),
            pct(self.first_right),
            self.no_right,
            pct(self.no_right),
            self.rest_per_minute(),
            self.rest_events,
            self.rest_s / 60.0
        )
    }
}
