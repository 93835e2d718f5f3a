//! What a console component asks the console's `App` to do. A component (Calibrate with its
//! recalibration, adaptation, Replay, the pickers, Help) changes only its own state in `update`;
//! everything that touches the shared parts (the status line, the interlock, the pipeline, the
//! practice armband's cues, the recording, the profile in use, the background jobs, the
//! platform) comes back as effects, which the App applies in order. Low among the console's
//! files: it imports only what background work hands back (`job_result`), so no component
//! needs the App.

use crate::console::job_result::Worker;
use crate::gesture::Gesture;
use crate::profile::ProfileFile;
use crate::runtime::LivePipeline;
use std::path::PathBuf;

/// What changed what drives the platform (the interlock's reason).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// Another screen was shown.
    Screen,
    /// The frames come from somewhere else now (an armband picked or released, a session
    /// picked, the fall-back to the bundled demo).
    Source,
    /// The live armband's link dropped.
    ArmbandLost,
    /// The radio link to the helicopter (heli-xbee) went down or silent.
    RadioLost,
    /// Another model is in use (a profile picked, a version reverted, a recalibration
    /// accepted).
    Profile,
    /// The platform was switched.
    Platform,
    /// A text field opened: every key is text until it closes.
    TextField,
    /// A take for calibration began (a sync take): its gesture is for the model, not the
    /// platform.
    CalibrationTake,
}

impl Change {
    /// Words for the status line.
    pub fn describe(self) -> &'static str {
        match self {
            Change::Screen => "screen changed",
            Change::Source => "source changed",
            Change::ArmbandLost => "armband link lost",
            Change::RadioLost => "radio link lost",
            Change::Profile => "model changed",
            Change::Platform => "platform changed",
            Change::TextField => "typing",
            Change::CalibrationTake => "calibration take",
        }
    }
}

/// One request from a component to the App.
#[derive(Debug)]
pub enum Effect {
    /// Put this on the status line as it is (the interlock's word of this action is not
    /// joined to it).
    Notice(String),
    /// Put this on the status line (the interlock's word is joined to it).
    Say(String),
    /// The interlock: `Change` is about to alter what drives the platform (disarm, safe
    /// command held).
    Interlock(Change),
    /// The replay jumped (a seek): the pipeline forgets its half-filled windows.
    ResetPipeline,
    /// Close the open picker.
    ClosePicker,
    /// Load a profile on a worker (None: the bundled demo); `label` names it in messages.
    /// Refused while a profile is loading (the picker stays open for a later pick).
    LoadProfile {
        /// The profile's folder.
        dir: Option<PathBuf>,
        /// Its name for the status line.
        label: String,
    },
    /// Read a session on a worker (None: the bundled demo) and replay it. Refused while a
    /// session is loading (the picker stays open).
    LoadSession {
        /// The session file.
        file: Option<PathBuf>,
        /// Its name for the status line.
        label: String,
    },
    /// Use the practice (synthetic) armband as the source from now on (a live armband lets go
    /// first).
    UsePracticeArmband,
    /// Connect this armband (the one in use lets go first). Refused while an armband is being
    /// released (the picker stays open).
    ConnectArmband {
        /// The MAC (or system id) to connect to.
        id: String,
        /// Its name for the status line.
        label: String,
    },
    /// Fly heli-xbee over this serial port, disarmed.
    UsePort(String),
    /// Feedback: the last recognised event really was this gesture.
    GestureWas(Gesture),
    /// Cue the practice armband: this gesture now (None: relax).
    Cue(Option<Gesture>),
    /// Start (true) or end the practice armband's range sweep.
    CueSweep(bool),
    /// Write a note into the recording, when one runs.
    RecordNote(String),
    /// The model in use was replaced: forget what feedback learning knew of it.
    ForgetFeedbackLearning,
    /// Take a profile's command settings into use (heli and UR5 mappings, IMU pose).
    UseProfileSettings(Box<ProfileFile>),
    /// Run this worker off the loop (inline in scripted runs); its progress and result come
    /// back on the App's jobs channel to the component that asked.
    Start(Box<Worker>),
    /// A new profile is in use: its settings, its pipeline and its name (feedback learning
    /// forgotten).
    UseProfile {
        /// The profile's display name.
        name: String,
        /// Its recognition pipeline.
        pipeline: Box<LivePipeline>,
    },
}
