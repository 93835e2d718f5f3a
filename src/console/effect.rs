//! What a console component asks the console's `App` to do. A component (Calibrate with its
//! recalibration, adaptation, Replay, the pickers, Help) changes only its own state in `update`;
//! everything that touches the shared parts (the status line, the interlock, the pipeline, the
//! practice armband's cues, the recording, the profile in use, the background jobs, the
//! platform) comes back as effects, which the App applies in order. Low among the console's
//! files: it imports only what background work hands back (`job_result`), so no component
//! needs the App.

use crate::console::job_result::Worker;
use crate::gesture::Gesture;
use crate::runtime::LivePipeline;
use std::path::PathBuf;

pub use crate::runtime::flight::{Change, ModelUpdate};

/// A replay transport request: the flight loop moves the replay (and disarms first, since the
/// data that drives the platform changes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transport {
    /// Pause or resume.
    PlayPause,
    /// Twice as fast (at most 8×).
    Faster,
    /// Half as fast (at least 0.25×).
    Slower,
    /// The playhead by this many seconds (negative: back).
    SeekBy(f64),
    /// The playhead to this session time, seconds.
    SeekTo(f64),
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
    /// Move the replay (the flight loop does, disarming first).
    Transport(Transport),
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
    /// New weights, a saved profile file or a rotation for the profile in use, offered to the
    /// flight loop (it disarms first; a learned model waits while armed).
    UseModel(Box<ModelUpdate>),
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
