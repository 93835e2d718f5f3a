//! What a console component asks the console's `App` to do. A component (Replay, the pickers,
//! Help) changes only its own state in `update`; everything that touches the shared parts (the
//! status line, the interlock, the pipeline, the background jobs, the platform) comes back as
//! effects, which the App applies in order. Lowest of the console's files: it imports none.

use crate::gesture::Gesture;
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
            Change::Profile => "model changed",
            Change::Platform => "platform changed",
            Change::TextField => "typing",
            Change::CalibrationTake => "calibration take",
        }
    }
}

/// One request from a component to the App.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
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
}
