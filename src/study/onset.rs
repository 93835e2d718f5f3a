//! The onset decider's figures (issue 30): takes replayed through [`OnsetDecider`] (alone, or
//! with the network's events as [`OnsetFirst`] merges them live), against each take's movement
//! onset; `tools/onset_sweep.rs` reports them. The decider itself is in [`crate::hgr::decider`].

use crate::gesture::Gesture;
use crate::hgr::decider::{OnsetDecider, OnsetEvent, OnsetFirst, OnsetModel};
use crate::hgr::event_figures::TakeEvents;
use crate::hgr::onset::RestLevel;
use crate::session::EpnSample;

/// The two recognizers together on one take, as [`OnsetFirst`] orders them live: `decider`'s
/// events and the network's (`network`: gesture, 0-based point), both in time order; at equal
/// points the decider's first.
pub fn merge_events(decider: &[OnsetEvent], network: &[(Gesture, u64)]) -> Vec<OnsetEvent> {
    let mut first = OnsetFirst::default();
    let mut out: Vec<OnsetEvent> = Vec::new();
    let (mut d, mut n) = (decider.iter().peekable(), network.iter().peekable());
    loop {
        let from_decider = match (d.peek(), n.peek()) {
            (Some(a), Some(b)) => a.point <= b.1,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => break,
        };
        if from_decider {
            if let Some(e) = d.next() {
                first.decider(e.gesture, e.point);
                out.push(*e);
            }
        } else if let Some(&(gesture, point)) = n.next() {
            if first.network(gesture, point) != crate::hgr::decider::NetworkEvent::Confirms {
                out.push(OnsetEvent {
                    gesture,
                    confidence: 1.0,
                    point,
                    onset_point: point,
                });
            }
        }
    }
    out
}

/// Replays `sample` from rest through a decider on `model`; `rest` is the level its movement
/// onset is measured against (the user's, from their calibration takes).
pub fn replay(model: &OnsetModel, sample: &EpnSample, rest: &RestLevel) -> TakeEvents {
    let mut d = OnsetDecider::new(model.clone());
    let events: Vec<OnsetEvent> = sample.emg.iter().filter_map(|f| d.push(f)).collect();
    TakeEvents::from_decider(sample, events, d.decisions(), rest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hgr::decider::OnsetSettings;
    use crate::hgr::event_figures::EventFigures;
    use crate::hgr::onset::tests::rest;
    use crate::signal::EMG_CHANNELS;

    #[test]
    fn the_decider_fires_once_a_fixed_time_after_the_onset_and_rests_after() {
        let quiet = rest(300);
        let moving = |a: f32| -> Vec<[f32; EMG_CHANNELS]> {
            (0..200)
                .map(|i| {
                    let mut f = [0.01f32; EMG_CHANNELS];
                    f[0] = if i % 2 == 0 { a } else { -a };
                    f
                })
                .collect()
        };
        let sample = |g: Gesture, emg: Vec<[f32; EMG_CHANNELS]>, onset: Option<usize>| EpnSample {
            id: "t".into(),
            split: crate::session::Split::Training,
            gesture: Some(g),
            ground_truth: onset.map(|o| (0..emg.len()).map(|i| i >= o).collect()),
            emg,
            imu: Vec::new(),
            ground_truth_index: None,
            start_point: None,
        };
        let take = |a: f32| {
            let mut e = quiet.clone();
            e.extend(moving(a));
            e
        };
        let takes = [
            sample(Gesture::NoGesture, rest(500), None),
            sample(Gesture::Fist, take(0.4), Some(300)),
            sample(Gesture::Fist, take(0.45), Some(300)),
            sample(Gesture::Open, take(0.15), Some(300)),
            sample(Gesture::Open, take(0.17), Some(300)),
        ];
        let refs: Vec<&EpnSample> = takes.iter().collect();
        let model = OnsetModel::fit(&refs, OnsetSettings::default()).expect("fits");
        let level = model.rest;
        let t = replay(
            &model,
            &sample(Gesture::Fist, take(0.42), Some(300)),
            &level,
        );
        assert_eq!(t.events.len(), 1, "{t:?}");
        let e = t.events[0];
        assert_eq!(e.gesture, Gesture::Fist);
        assert_eq!(e.onset_point, 300);
        assert_eq!(e.point, 300 + OnsetSettings::default().delta_points as u64);
        let mut figures = EventFigures::default();
        figures.add(&t);
        assert_eq!(
            (figures.takes, figures.first_right, figures.no_right),
            (1, 1, 0)
        );
        let delta_s = OnsetSettings::default().delta_points as f64 / 200.0;
        assert!((figures.delays_s[0] - delta_s).abs() < 1e-12);
        let r = replay(
            &model,
            &sample(Gesture::NoGesture, rest(1000), None),
            &level,
        );
        assert!(r.events.is_empty(), "rest fires nothing: {r:?}");
    }
}
