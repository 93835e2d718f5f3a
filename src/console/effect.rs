//! What a console component asks the `App` to do. A component (Calibrate, the recalibration,
//! adaptation) changes only its own state; whatever touches the shared parts (the status line,
//! the platform's interlock, the practice armband's cues, the recording, the profile in use)
//! it returns as effects, and the App applies them in order. So no component needs the App.

use crate::gesture::Gesture;
use crate::profile::ProfileFile;
use crate::runtime::LivePipeline;

/// Why a component asks for the interlock (the App's own [`crate::console::interlock::Change`]
/// names it on the status line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Disarm {
    /// Another model is in use (a recalibration accepted, a version reverted).
    Profile,
    /// A take for calibration began (a sync take): its gesture is for the model.
    CalibrationTake,
}

/// One thing a component asks the App to do.
pub enum Effect {
    /// Put this on the status line as it is (the interlock's word of this action is not
    /// joined to it).
    Notice(String),
    /// Put this on the status line, the interlock's word of this action joined to it.
    Say(String),
    /// Run the interlock: when armed, the platform gets its safe command and is disarmed.
    Interlock(Disarm),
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
    /// A new profile is in use: its settings, its pipeline and its name (feedback learning
    /// forgotten).
    UseProfile {
        /// The profile's display name.
        name: String,
        /// Its recognition pipeline.
        pipeline: Box<LivePipeline>,
    },
}
