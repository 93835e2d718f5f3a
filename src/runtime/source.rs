//! The console's sources of frames, interchangeable behind [`Source`]: a replayed session played
//! on the console's clock (speed, pause, seek, loop), the synthetic practice armband, and the
//! live Myo armband ([`crate::myo::LiveArmband`]).
//!
//! Every frame and IMU sample a source hands over carries two times: `t`, its session time
//! (the replay's labels and seeks use it), and `arrived_s`, when it arrived **on the console's
//! clock** (data time: the watchdog, the commands and the recorder use it). A replay or the
//! synthetic armband "arrives" a frame when its playhead passes it, interpolated inside the
//! tick (a 10 ms tick's two frames arrive 5 ms apart); the live armband's frames arrived when
//! the Bluetooth notification did, which after a stall of the console's loop can be long
//! before the tick that hands them over.

use crate::gesture::Gesture;
use crate::session::{Label, Record, Session, TimedFrame};
use crate::signal::{Frame, ImuSample};

/// A recorded gesture event or prediction in the session, for the replay timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedEvent {
    /// Session time, seconds.
    pub t: f64,
    /// The gesture.
    pub gesture: Gesture,
}

/// A session being replayed.
#[derive(Debug, Clone)]
pub struct Player {
    /// Display name (file name).
    pub name: String,
    /// Header user, if any.
    pub user: Option<String>,
    /// True when the session has real IMU records.
    pub has_imu: bool,
    /// A note about the session (e.g. synthetic IMU), from its header.
    pub note: Option<String>,
    /// Where its IMU channels came from (header).
    pub imu_kind: crate::session::ImuKind,
    frames: Vec<TimedFrame>,
    imu: Vec<(f64, ImuSample)>,
    /// Labels (from the sidecar), session time.
    pub labels: Vec<Label>,
    /// Gesture events recorded in the session.
    pub recorded_events: Vec<RecordedEvent>,
    /// Predictions recorded in the session (window gestures).
    pub recorded_predictions: Vec<RecordedEvent>,
    /// Session length, seconds.
    pub duration_s: f64,
    /// Playhead, session seconds (moved only by the flight loop: a seek changes what drives the
    /// platform).
    position_s: f64,
    /// Playback speed (0.25 … 8).
    speed: f64,
    /// Paused.
    paused: bool,
    /// Start again at the end.
    pub looping: bool,
    next_frame: usize,
    next_imu: usize,
    /// Times the playhead jumped (seek or loop); the pipeline restarts on each.
    pub discontinuities: u64,
}

/// One EMG frame as a [`Source`] hands it to the console.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArrivedFrame {
    /// Session time, seconds (replay: the session's; synthetic: since it started; live: since
    /// the driver started). Labels and seeks use it.
    pub t: f64,
    /// When the frame arrived, seconds on the console's clock ([`Source::advance`]'s `now_s`
    /// scale): the live armband's notification arrival mapped onto that clock, or the console
    /// time at which a replay's or the synthetic armband's playhead passed it. Never after the
    /// end of the tick that hands it over; after a stall of the console's loop, possibly long
    /// before it. The frame's data time: what the watchdog and the recorder use.
    pub arrived_s: f64,
    /// The frame, IMU held onto it.
    pub frame: Frame,
}

impl ArrivedFrame {
    /// The frame with its session time only (what calibration and the sync take keep).
    pub fn timed(&self) -> TimedFrame {
        TimedFrame {
            t: self.t,
            frame: self.frame,
        }
    }
}

/// One IMU sample as a [`Source`] hands it to the console.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArrivedImu {
    /// Session time, seconds (as [`ArrivedFrame::t`]).
    pub t: f64,
    /// When it arrived, seconds on the console's clock (as [`ArrivedFrame::arrived_s`]).
    pub arrived_s: f64,
    /// The sample.
    pub sample: ImuSample,
}

/// What one advance produced.
#[derive(Debug, Default)]
pub struct Emitted {
    /// Frames in order, each with its session time and its arrival on the console's clock.
    pub frames: Vec<ArrivedFrame>,
    /// IMU samples in order, likewise.
    pub imu: Vec<ArrivedImu>,
    /// The playhead jumped (loop): the stream is not continuous with what came before.
    pub restarted: bool,
    /// The session ended (not looping).
    pub ended: bool,
    /// A new battery reading (live armband).
    pub battery: Option<u8>,
    /// Connection events in words (live armband), for the status line and the recording.
    pub notes: Vec<String>,
    /// New link figures (live armband), for the recording.
    pub rates: Option<crate::myo::timing::RateReport>,
}

/// Anything the console can take frames from. The console calls `advance` on every tick with
/// the console time now and the console time passed; a replay moves its playhead by the time
/// passed, a live armband hands over what arrived (its own clock is the armband's, mapped onto
/// the console's for [`ArrivedFrame::arrived_s`]).
pub trait Source {
    /// Frames, IMU samples and events since the last call. `now_s` is the console's clock at
    /// the end of this tick and `dt_s` the tick's length (seconds): the tick covers
    /// `now_s - dt_s .. now_s`, and every arrival stamp handed over is at most `now_s`.
    fn advance(&mut self, now_s: f64, dt_s: f64) -> Emitted;
    /// One line for the status bar: what it is and how it is doing.
    fn describe(&self) -> String;
    /// Whether it gives IMU samples at all (real, or synthetic and labelled so).
    fn has_imu(&self) -> bool;
    /// Whether its IMU samples are made up (a demo session's, the practice armband's), so the
    /// screen says so.
    fn imu_is_synthetic(&self) -> bool {
        false
    }
}

impl Source for Player {
    fn advance(&mut self, now_s: f64, dt_s: f64) -> Emitted {
        Player::advance(self, now_s, dt_s)
    }

    fn describe(&self) -> String {
        format!(
            "{} {}×{}",
            self.name,
            self.speed,
            if self.paused { " paused" } else { "" }
        )
    }

    fn has_imu(&self) -> bool {
        self.has_imu
    }

    fn imu_is_synthetic(&self) -> bool {
        self.imu_kind == crate::session::ImuKind::Synthetic
    }
}

impl Source for SyntheticArmband {
    fn advance(&mut self, now_s: f64, dt_s: f64) -> Emitted {
        SyntheticArmband::advance(self, now_s, dt_s)
    }

    fn describe(&self) -> String {
        "synthetic armband".into()
    }

    fn has_imu(&self) -> bool {
        true
    }

    fn imu_is_synthetic(&self) -> bool {
        true
    }
}

impl Source for crate::myo::LiveArmband {
    /// What arrived since the last call, each frame's driver stamp mapped onto the console's
    /// clock by its age: `arrived_s = now_s - (driver time now - stamp)`. The age is measured
    /// on the driver's clock, so frames that queued while the console's loop stalled keep
    /// their real age even where the console's clock advanced less than the stall.
    fn advance(&mut self, now_s: f64, _dt_s: f64) -> Emitted {
        let b = self.drain();
        let driver_now = self.driver_now_s();
        let on_console = |t: f64| match driver_now {
            Some(d) if (d - t).is_finite() => now_s - (d - t).max(0.0),
            _ => now_s,
        };
        Emitted {
            frames: b
                .frames
                .into_iter()
                .map(|f| ArrivedFrame {
                    t: f.t,
                    arrived_s: on_console(f.t),
                    frame: f.frame,
                })
                .collect(),
            imu: b
                .imu
                .into_iter()
                .map(|(t, sample)| ArrivedImu {
                    t,
                    arrived_s: on_console(t),
                    sample,
                })
                .collect(),
            restarted: b.restarted,
            ended: false,
            battery: b.battery,
            notes: b.notes,
            rates: b.rates,
        }
    }

    fn describe(&self) -> String {
        self.summary()
    }

    fn has_imu(&self) -> bool {
        true
    }
}

impl Player {
    /// A player at the start of `session`, with its labels.
    pub fn new(name: &str, session: &Session, labels: Vec<Label>) -> Player {
        let frames = session.frames();
        let imu = session.imu_samples();
        let duration_s = frames
            .last()
            .map(|f| f.t + 1.0 / session.header.emg_rate_hz)
            .unwrap_or(0.0);
        let mut recorded_events = Vec::new();
        let mut recorded_predictions = Vec::new();
        for r in &session.records {
            match r {
                Record::Gesture { t, gesture, .. } => recorded_events.push(RecordedEvent {
                    t: *t,
                    gesture: *gesture,
                }),
                Record::Prediction { t, gesture, .. } => recorded_predictions.push(RecordedEvent {
                    t: *t,
                    gesture: *gesture,
                }),
                _ => {}
            }
        }
        let note = session
            .header
            .source
            .as_ref()
            .and_then(|s| s.get("imu_note"))
            .and_then(|v| v.as_str())
            .map(str::to_string);
        Player {
            name: name.to_string(),
            user: session.header.user.clone(),
            has_imu: !imu.is_empty(),
            note,
            imu_kind: session.header.imu,
            frames,
            imu,
            labels,
            recorded_events,
            recorded_predictions,
            duration_s,
            position_s: 0.0,
            speed: 1.0,
            paused: false,
            looping: true,
            next_frame: 0,
            next_imu: 0,
            discontinuities: 0,
        }
    }

    /// Number of frames in the session.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Advance by `dt_s` of console time (× speed, nothing while paused), the tick ending at
    /// console time `now_s` (seconds). Each frame and IMU sample arrives when the playhead
    /// passes its session time: `arrived_s` is interpolated inside the tick
    /// (`now_s - dt_s` + the console time the playhead took to reach it).
    pub fn advance(&mut self, now_s: f64, dt_s: f64) -> Emitted {
        let mut out = Emitted::default();
        if self.paused || self.frames.is_empty() || dt_s.is_nan() || dt_s <= 0.0 {
            return out;
        }
        let start_s = now_s - dt_s;
        let speed = self.speed;
        // Console time at which the playhead stands at `position_s`.
        let mut clock_s = start_s;
        let arrival = |clock_s: f64, position_s: f64, t: f64| {
            (clock_s + (t - position_s) / speed).max(start_s).min(now_s)
        };
        let mut remaining = dt_s * speed;
        while remaining > 0.0 {
            let target = self.position_s + remaining;
            let end = target.min(self.duration_s);
            while self.next_frame < self.frames.len() && self.frames[self.next_frame].t < end {
                let f = self.frames[self.next_frame];
                out.frames.push(ArrivedFrame {
                    t: f.t,
                    arrived_s: arrival(clock_s, self.position_s, f.t),
                    frame: f.frame,
                });
                self.next_frame += 1;
            }
            while self.next_imu < self.imu.len() && self.imu[self.next_imu].0 < end {
                let (t, sample) = self.imu[self.next_imu];
                out.imu.push(ArrivedImu {
                    t,
                    arrived_s: arrival(clock_s, self.position_s, t),
                    sample,
                });
                self.next_imu += 1;
            }
            remaining -= end - self.position_s;
            clock_s += (end - self.position_s) / speed;
            self.position_s = end;
            if target >= self.duration_s {
                if self.looping {
                    self.rewind_to(0.0);
                    out.restarted = true;
                } else {
                    self.paused = true;
                    out.ended = true;
                    break;
                }
            } else {
                break;
            }
        }
        out
    }

    fn rewind_to(&mut self, t: f64) {
        self.position_s = t.clamp(0.0, self.duration_s);
        self.next_frame = self.frames.partition_point(|f| f.t < self.position_s);
        self.next_imu = self.imu.partition_point(|s| s.0 < self.position_s);
        self.discontinuities += 1;
    }

    /// Move the playhead to `t` seconds (clamped). Only the flight loop moves it
    /// ([`crate::runtime::FlightLoop::seek`]), which disarms first.
    pub(in crate::runtime) fn seek(&mut self, t: f64) {
        if t.is_finite() {
            self.rewind_to(t);
        }
    }

    /// The playhead, session seconds.
    pub fn position_s(&self) -> f64 {
        self.position_s
    }

    /// Playback speed (0.25 … 8×).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Paused (or ended).
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// This player at `speed` (clamped to 0.25 … 8×), before it plays.
    pub fn with_speed(mut self, speed: f64) -> Player {
        self.set_speed(speed);
        self
    }

    /// This player started paused at `t_s` (session seconds), before it plays.
    pub fn paused_at(mut self, t_s: f64) -> Player {
        self.paused = true;
        self.seek(t_s);
        self
    }

    /// This player with its playhead at `t_s` (session seconds), before it plays.
    pub fn starting_at(mut self, t_s: f64) -> Player {
        self.seek(t_s);
        self
    }

    /// Only the flight loop changes the speed ([`crate::runtime::FlightLoop::set_speed`]).
    pub(in crate::runtime) fn set_speed(&mut self, speed: f64) {
        if speed.is_finite() {
            self.speed = speed.clamp(0.25, 8.0);
        }
    }

    /// Only the flight loop pauses ([`crate::runtime::FlightLoop::toggle_pause`]).
    pub(in crate::runtime) fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
    }

    /// The label under the playhead, if any.
    pub fn label_at(&self, t: f64) -> Option<&Label> {
        self.labels.iter().find(|l| l.start_s <= t && t < l.end_s)
    }

    /// The next label start or recorded event after `t`.
    pub fn next_event_after(&self, t: f64) -> Option<f64> {
        self.labels
            .iter()
            .map(|l| l.start_s)
            .chain(self.recorded_events.iter().map(|e| e.t))
            .filter(|&s| s > t + 1e-6)
            .min_by(|a, b| a.total_cmp(b))
    }

    /// The frames between two session times (for exports and calibration takes).
    pub fn frames_between(&self, start_s: f64, end_s: f64) -> &[TimedFrame] {
        let a = self.frames.partition_point(|f| f.t < start_s);
        let b = self.frames.partition_point(|f| f.t < end_s);
        &self.frames[a..b.max(a)]
    }
}

/// A practice armband made of synthetic EMG (clearly labelled so): it rests until a cue asks
/// for a gesture, then its simulated wearer performs it 0.3 s later for 2.5 s, with the
/// synthetic per-gesture pod pattern of [`crate::synth`]. It lets a new operator (and the
/// snapshot tests) walk through calibration with no armband; nothing measured on it is reported
/// as accuracy. Its IMU (50 Hz, synthetic) holds the forearm still at
/// [`SYNTHETIC_NEUTRAL_DEG`] with a slight tremor, and sweeps pitch and roll when asked to
/// show its range.
#[derive(Debug, Clone)]
pub struct SyntheticArmband {
    rng: crate::synth::Rng,
    imu_rng: crate::synth::Rng,
    t_s: f64,
    emitted: u64,
    imu_emitted: u64,
    cue: Option<(Gesture, f64)>,
    sweep_from_s: Option<f64>,
    /// The practice round is on: with no explicit cue, the wearer makes each gesture in turn.
    pub practice: bool,
}

/// The practice wearer's round in Operate: these gestures in turn, one every
/// [`PRACTICE_PERIOD_S`], so a freshly trained profile can be seen flying the simulated
/// helicopter without an armband.
pub const PRACTICE_ROUND: [Gesture; 5] = [
    Gesture::Open,
    Gesture::WaveOut,
    Gesture::WaveIn,
    Gesture::Pinch,
    Gesture::Fist,
];
/// Seconds per gesture of the practice round: relaxed, then the gesture for
/// [`PRACTICE_HOLD_S`] from [`PRACTICE_ONSET_S`] into the period.
pub const PRACTICE_PERIOD_S: f64 = 5.0;
/// When the gesture starts inside its period, seconds.
pub const PRACTICE_ONSET_S: f64 = 2.0;
/// How long the practice wearer holds each gesture, seconds.
pub const PRACTICE_HOLD_S: f64 = 2.0;

/// Where the practice round stands at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PracticeCue {
    /// The gesture being made, or the next one.
    pub gesture: Gesture,
    /// Being made now (else the wearer is relaxed, about to make it or just done).
    pub active: bool,
    /// Seconds until it starts (0 while it is being made).
    pub starts_in_s: f64,
}

/// The practice round at wearer time `t` (seconds).
pub fn practice_cue_at(t: f64) -> PracticeCue {
    let k = (t / PRACTICE_PERIOD_S).floor().max(0.0);
    let phase = t - k * PRACTICE_PERIOD_S;
    let nth = |k: f64| PRACTICE_ROUND[(k as usize) % PRACTICE_ROUND.len()];
    if phase >= PRACTICE_ONSET_S + PRACTICE_HOLD_S {
        // Done with this one: the next period's gesture is what comes.
        return PracticeCue {
            gesture: nth(k + 1.0),
            active: false,
            starts_in_s: PRACTICE_PERIOD_S - phase + PRACTICE_ONSET_S,
        };
    }
    PracticeCue {
        gesture: nth(k),
        active: phase >= PRACTICE_ONSET_S,
        starts_in_s: (PRACTICE_ONSET_S - phase).max(0.0),
    }
}

/// The practice armband's gesture level, a share of `synth::activation`'s: low enough that a
/// gesture's EMG does not reach the 8-bit full scale (a saturation warning a practice user
/// could not act on), far above the rest noise.
pub const PRACTICE_LEVEL: f64 = 0.5;

/// The synthetic wearer's forearm at rest, degrees (roll, pitch, yaw).
pub const SYNTHETIC_NEUTRAL_DEG: [f64; 3] = [4.0, -6.0, 35.0];
/// How far the synthetic wearer sweeps when asked (pitch, roll amplitude), degrees.
pub const SYNTHETIC_SWEEP_DEG: [f64; 2] = [35.0, 40.0];

impl SyntheticArmband {
    /// A synthetic armband with a seed (the same seed, the same signals).
    pub fn new(seed: u64) -> SyntheticArmband {
        SyntheticArmband {
            rng: crate::synth::Rng::new(seed),
            imu_rng: crate::synth::Rng::new(seed ^ 0x1u64.rotate_right(1)),
            t_s: 0.0,
            emitted: 0,
            imu_emitted: 0,
            cue: None,
            sweep_from_s: None,
            practice: false,
        }
    }

    /// The practice round now, when it is on and no explicit cue overrides it.
    pub fn practice_cue(&self) -> Option<PracticeCue> {
        (self.practice && self.cue.is_none()).then(|| practice_cue_at(self.t_s))
    }

    /// Ask the wearer to sweep the forearm through its range (true, from 0.3 s after now) or to
    /// hold it still at rest (false).
    pub fn cue_sweep(&mut self, sweep: bool) {
        self.sweep_from_s = sweep.then_some(self.t_s + 0.3);
    }

    fn attitude_at(&mut self, t: f64) -> crate::control::Attitude {
        let [r, p, y] = SYNTHETIC_NEUTRAL_DEG;
        let (mut dp, mut dr) = (0.0, 0.0);
        if let Some(from) = self.sweep_from_s.filter(|&f| t >= f) {
            let u = std::f64::consts::TAU * (t - from);
            dp = SYNTHETIC_SWEEP_DEG[0] * (u / 4.0).sin();
            dr = SYNTHETIC_SWEEP_DEG[1] * (u / 2.7).sin();
        }
        let rng = &mut self.imu_rng;
        crate::control::Attitude {
            roll_deg: r + dr + 0.4 * rng.normal(),
            pitch_deg: p + dp + 0.4 * rng.normal(),
            yaw_deg: y + 0.4 * rng.normal(),
        }
    }

    /// Ask the wearer for `gesture` from now (None: relax).
    pub fn cue(&mut self, gesture: Option<Gesture>) {
        self.cue = gesture.map(|g| (g, self.t_s));
    }

    /// Frames for the next `dt_s` seconds (200 Hz, session time from 0), the tick ending at
    /// console time `now_s` (seconds). Each frame arrives when the wearer's clock passes it:
    /// `arrived_s` is interpolated inside the tick.
    pub fn advance(&mut self, now_s: f64, dt_s: f64) -> Emitted {
        let mut out = Emitted::default();
        if dt_s.is_nan() || dt_s <= 0.0 {
            return out;
        }
        let start_s = now_s - dt_s;
        let from_s = self.t_s;
        let arrival = |t: f64| (start_s + (t - from_s)).max(start_s).min(now_s);
        self.t_s += dt_s;
        while (self.emitted as f64) / 200.0 < self.t_s {
            let t = self.emitted as f64 / 200.0;
            let active = match self.cue {
                Some((g, at)) if t >= at + 0.3 && t < at + 2.8 && g != Gesture::NoGesture => {
                    Some(g)
                }
                Some(_) => None,
                None if self.practice => {
                    let c = practice_cue_at(t);
                    c.active.then_some(c.gesture)
                }
                None => None,
            };
            let amp = active.map(crate::synth::activation).unwrap_or([0.0; 8]);
            let rng = &mut self.rng;
            let emg: [i8; 8] = std::array::from_fn(|c| {
                let v = 0.012 * rng.normal() + PRACTICE_LEVEL * amp[c] * rng.normal();
                (v * 128.0).round().clamp(-128.0, 127.0) as i8
            });
            out.frames.push(ArrivedFrame {
                t,
                arrived_s: arrival(t),
                frame: Frame::from_raw_emg(emg),
            });
            self.emitted += 1;
        }
        while (self.imu_emitted as f64) / 50.0 < self.t_s {
            let t = self.imu_emitted as f64 / 50.0;
            let quat = self.attitude_at(t).to_quaternion();
            out.imu.push(ArrivedImu {
                t,
                arrived_s: arrival(t),
                sample: ImuSample {
                    quat,
                    accel_g: [0.0, 0.0, 1.0],
                    gyro_dps: [0.0; 3],
                },
            });
            self.imu_emitted += 1;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Player {
        crate::console::bundled::demo_player().expect("bundled demo")
    }

    #[test]
    fn the_practice_round_makes_each_gesture_in_turn_and_cues_take_over() {
        let c = practice_cue_at(0.5);
        assert_eq!((c.gesture, c.active), (PRACTICE_ROUND[0], false));
        assert!((c.starts_in_s - 1.5).abs() < 1e-9);
        assert!(practice_cue_at(PRACTICE_ONSET_S + 0.1).active);
        let after = practice_cue_at(PRACTICE_ONSET_S + PRACTICE_HOLD_S + 0.5);
        assert_eq!((after.gesture, after.active), (PRACTICE_ROUND[1], false));
        let mut a = SyntheticArmband::new(1);
        assert_eq!(a.practice_cue(), None, "off until Operate turns it on");
        let energy = |a: &mut SyntheticArmband, s: f64| {
            let out = a.advance(a.t_s + s, s);
            out.frames
                .iter()
                .map(|f| f.frame.emg.iter().map(|v| v * v).sum::<f32>())
                .sum::<f32>()
                / out.frames.len() as f32
        };
        a.practice = true;
        let rest = energy(&mut a, PRACTICE_ONSET_S);
        let gesture = energy(&mut a, PRACTICE_HOLD_S);
        assert!(gesture > 10.0 * rest, "{rest} {gesture}");
        // An explicit cue (a calibration take's relax) overrides the round.
        a.cue(Some(Gesture::NoGesture));
        assert_eq!(a.practice_cue(), None);
        let _ = energy(
            &mut a,
            PRACTICE_PERIOD_S - PRACTICE_ONSET_S - PRACTICE_HOLD_S,
        );
        let cued = energy(&mut a, PRACTICE_PERIOD_S);
        assert!(cued < 2.0 * rest, "{rest} {cued}");
    }

    #[test]
    fn the_practice_armbands_cued_takes_do_not_saturate() {
        use crate::console::calibrate::{analyse_take, CUE_S, LEAD_IN_S, TAKE_S};
        let mut a = SyntheticArmband::new(1);
        for round in 0..3 {
            for g in Gesture::ALL {
                let mut emg = Vec::new();
                let ticks = |s: f64| (s * 100.0).round() as usize;
                a.cue(None);
                for i in 0..ticks(TAKE_S) {
                    if i == ticks(LEAD_IN_S) {
                        a.cue(Some(g));
                    }
                    if i == ticks(LEAD_IN_S + CUE_S) {
                        a.cue(None);
                    }
                    let out = a.advance(a.t_s + 0.01, 0.01);
                    emg.extend(out.frames.iter().map(|f| f.frame.emg));
                }
                let (span, advice, _) = analyse_take(g, &emg);
                assert!(
                    !advice.iter().any(|m| m.contains("saturates")),
                    "round {round} {g:?}: {advice:?}"
                );
                assert!(
                    g == Gesture::NoGesture || span.is_some(),
                    "round {round} {g:?}: {advice:?}"
                );
            }
        }
    }

    #[test]
    fn a_replay_tick_spreads_its_frames_over_the_tick() {
        let mut p = demo();
        p.seek(2.0);
        let out = p.advance(5.01, 0.01);
        // Two frames (three where float rounding puts one just inside), 5 ms apart, each
        // arriving when the playhead passed it.
        assert!(
            (2..=3).contains(&out.frames.len()),
            "{:?}",
            out.frames.len()
        );
        for f in &out.frames {
            assert!((f.arrived_s - (5.0 + (f.t - 2.0))).abs() < 1e-9, "{f:?}");
            assert!((5.0..=5.01).contains(&f.arrived_s));
        }
        assert!((out.frames[1].arrived_s - out.frames[0].arrived_s - 0.005).abs() < 1e-6);
        // Twice the speed: four frames 2.5 ms apart, still inside the tick.
        p.speed = 2.0;
        let p0 = p.position_s;
        let out = p.advance(5.02, 0.01);
        assert!(
            (4..=5).contains(&out.frames.len()),
            "{:?}",
            out.frames.len()
        );
        for f in &out.frames {
            assert!(
                (f.arrived_s - (5.01 + (f.t - p0) / 2.0)).abs() < 1e-9,
                "{f:?}"
            );
            assert!((5.01..=5.02).contains(&f.arrived_s));
        }
        assert!(out.imu.iter().all(|s| (5.01..=5.02).contains(&s.arrived_s)));
    }

    #[test]
    fn a_looping_replay_keeps_arrival_in_order_across_the_loop() {
        let mut p = demo();
        p.seek(p.duration_s - 0.02);
        let out = p.advance(1.05, 0.05);
        assert!(out.restarted);
        let arrived: Vec<f64> = out.frames.iter().map(|f| f.arrived_s).collect();
        assert!((9..=11).contains(&arrived.len()), "{arrived:?}");
        assert!(arrived.windows(2).all(|w| w[1] > w[0]), "{arrived:?}");
        assert!(arrived.iter().all(|a| (1.0..=1.05).contains(a)));
        assert!(
            out.frames.windows(2).any(|w| w[1].t < w[0].t),
            "the session time jumped"
        );
    }

    #[test]
    fn the_synthetic_armband_stamps_arrival_inside_the_tick() {
        let mut s = SyntheticArmband::new(1);
        let out = s.advance(0.02, 0.02);
        let arrived: Vec<f64> = out.frames.iter().map(|f| f.arrived_s).collect();
        assert_eq!(arrived, vec![0.0, 0.005, 0.01, 0.015]);
        assert_eq!(out.imu.len(), 1);
        let out = s.advance(7.03, 0.01);
        let arrived: Vec<f64> = out.frames.iter().map(|f| f.arrived_s).collect();
        assert_eq!(arrived.len(), 2);
        assert!((arrived[0] - 7.02).abs() < 1e-9 && (arrived[1] - 7.025).abs() < 1e-9);
        assert_eq!(out.frames[0].timed().t, 0.02);
    }
}
