//! The onset decider's figures (issue 30): takes replayed through [`OnsetDecider`] alone,
//! against each take's movement onset; `tools/onset_sweep.rs` reports them, and the decider
//! with the network's events as the console merges them
//! ([`crate::hgr::decider::onset_first_events`]). The decider itself is in
//! [`crate::hgr::decider`].

use crate::hgr::decider::{OnsetDecider, OnsetEvent, OnsetModel};
use crate::hgr::event_figures::TakeEvents;
use crate::hgr::onset::RestLevel;
use crate::session::EpnSample;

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
    use crate::gesture::Gesture;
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
