//! The one session recorder: what the flight loop taps (raw frames, IMU, predictions, gesture
//! events, commands, telemetry, modes and notes) and what `myopilot record` writes from the
//! armband alone, appended to a session file as it happens.
//!
//! Records are stamped with the recording's clock: the source's own seconds since the
//! recording started ([`Recorder::set_rate`] of them per second of the caller's clock: a
//! replay's speed), plus a shift that keeps the file's clock from running backwards. The
//! caller's clock is the console's (the flight loop: data records take their data's arrival,
//! [`crate::runtime::source::ArrivedFrame::arrived_s`], the rest the console's clock when they
//! happen) or the armband driver's (`myopilot record`); in the console's case, so a recording made across a stall of the console's loop
//! keeps the frames' real spacing instead of piling them onto one tick, and one made while a
//! replay runs at 4× stores the session's own 1× spacing, not a sped-up stream.

use super::{Record, SessionError, SessionHeader, SessionWriter};
use std::path::{Path, PathBuf};

/// A slip of the recording's clock behind what was written that is clock jitter, not a stall
/// (seconds): stamped at the last time written instead of moving the clock on.
const RECORDING_SLIP_S: f64 = 0.05;

/// Where a record that slipped back by a stall lands after the last one written (seconds): the
/// stream's own spacing, one EMG record (two frames at 200 Hz), so a stream that ran on
/// through the stall stays evenly spaced in the file.
const RECORDING_RESUME_S: f64 = 2.0 / crate::signal::EMG_RATE_HZ;

/// A recording in progress.
pub struct Recorder {
    writer: SessionWriter,
    /// Console time the recording's clock was last re-anchored at (its start, or a change of
    /// rate), seconds.
    anchor_clock: f64,
    /// The recording's time at `anchor_clock` (before `shift_s`), seconds.
    anchor_t: f64,
    /// Source seconds per console second since `anchor_clock`: a playing replay's speed, else 1.
    rate: f64,
    /// Seconds added to console times so the file's clock never runs backwards: where the
    /// console's clock advanced less than a stall lasted (the terminal clamps a tick to
    /// 0.1 s), data that arrived during the stall is stamped before what was already written;
    /// the recording's clock then moves on by the difference (the record landing one EMG
    /// record after the last, [`RECORDING_RESUME_S`]), keeping the data's spacing.
    shift_s: f64,
    /// The latest time written, recording seconds.
    last_t: f64,
    /// The latest EMG record's time, recording seconds (a stall resumes one record after it).
    last_emg_t: f64,
    /// The first frame of an EMG pair and its arrival (console seconds), until its second.
    pending_frame: Option<([i8; 8], f64)>,
    /// The caller's clock time of its next periodic records (the flight loop's command and
    /// telemetry), seconds.
    pub next_periodic_s: f64,
}

impl Recorder {
    /// A new session file at `path` (refused when it exists: a recording never overwrites),
    /// its clock starting at console time `clock_s` and running at `rate` source seconds per
    /// console second.
    pub fn create(
        path: &Path,
        header: &SessionHeader,
        clock_s: f64,
        rate: f64,
    ) -> Result<Recorder, SessionError> {
        let writer = SessionWriter::create(path, header)?;
        Ok(Recorder {
            writer,
            anchor_clock: clock_s,
            anchor_t: 0.0,
            rate: if rate.is_finite() && rate > 0.0 {
                rate
            } else {
                1.0
            },
            shift_s: 0.0,
            last_t: 0.0,
            last_emg_t: 0.0,
            pending_frame: None,
            next_periodic_s: 0.0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        self.writer.path()
    }

    /// The latest time written, recording seconds.
    pub fn last_t(&self) -> f64 {
        self.last_t
    }

    /// Append `record` at the latest time written (a note or a figure about what was just
    /// recorded; its own `t` is replaced).
    pub fn write_at_last(&mut self, mut record: Record) -> Result<(), SessionError> {
        record.set_t(self.last_t);
        self.writer.append(&record)
    }

    /// The recording's time, seconds, for console time `console_s`: never before the last
    /// time written (see [`Recorder::shift_s`]), never negative.
    fn stamp(&mut self, console_s: f64) -> f64 {
        let mut t = self.source_time(console_s) + self.shift_s;
        if !t.is_finite() {
            t = self.last_t;
        }
        if t < self.last_t {
            let behind = self.last_t - t;
            if behind > RECORDING_SLIP_S {
                // The stream resumes one EMG record after its last one (never before anything
                // written since, such as a telemetry record at the stalled tick's end).
                let resume = (self.last_emg_t + RECORDING_RESUME_S).max(self.last_t);
                self.shift_s += resume - t;
                t = resume;
            } else {
                t = self.last_t;
            }
        }
        self.last_t = t.max(0.0);
        self.last_t
    }

    /// The recording's time at console time `console_s`, before `shift_s`.
    fn source_time(&self, console_s: f64) -> f64 {
        self.anchor_t + (console_s - self.anchor_clock) * self.rate
    }

    /// From console time `console_s` on, `rate` source seconds pass per console second.
    pub fn set_rate(&mut self, console_s: f64, rate: f64) {
        let rate = if rate.is_finite() && rate > 0.0 {
            rate
        } else {
            1.0
        };
        if rate != self.rate {
            self.anchor_t = self.source_time(console_s);
            self.anchor_clock = console_s;
            self.rate = rate;
        }
    }

    /// One raw EMG frame that arrived at console time `arrived_s`: frames go out in pairs (one
    /// BLE notification's worth), so this returns the pair's record once its second frame
    /// comes, stamped with that frame's arrival.
    pub fn pair_frame(&mut self, raw: [i8; 8], arrived_s: f64) -> Option<(f64, Record)> {
        match self.pending_frame.take() {
            None => {
                self.pending_frame = Some((raw, arrived_s));
                None
            }
            // A record's time is its newest frame's (the reader spaces the others before it
            // at the EMG rate).
            Some((first, _)) => Some((
                arrived_s,
                Record::Emg {
                    t: 0.0,
                    frames: vec![first, raw],
                },
            )),
        }
    }

    /// Append `record` stamped at console time `console_s` (its own `t` is replaced).
    pub fn write_at(&mut self, console_s: f64, mut record: Record) -> Result<(), SessionError> {
        let t = self.stamp(console_s);
        if matches!(record, Record::Emg { .. }) {
            self.last_emg_t = t;
        }
        if matches!(record, Record::Unknown) {
            return Ok(());
        }
        record.set_t(t);
        self.writer.append(&record)
    }

    /// The writer's periodic flush (at least every 100 ms of wall time).
    pub fn tick(&mut self) -> Result<(), SessionError> {
        self.writer.tick()
    }

    /// Writes a frame left without its pair and closes the file: its path and how many
    /// records it holds.
    pub fn finish(mut self) -> Result<(PathBuf, u64), SessionError> {
        if let Some((f, arrived_s)) = self.pending_frame.take() {
            let _ = self.write_at(
                arrived_s,
                Record::Emg {
                    t: 0.0,
                    frames: vec![f],
                },
            );
        }
        let n = self.writer.records_written();
        self.writer.finish().map(|p| (p, n))
    }
}
