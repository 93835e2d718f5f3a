//! What the flight loop's state says, and what changes it: where the operator cannot see the
//! platform ([`Hidden`], [`Sight`]), what changed what drives it ([`Change`], the interlock's
//! reason), the one [`ArmState`], and a model offered to the loop ([`ModelUpdate`],
//! [`ModelOffer`]).

use crate::hgr::adapt::{Rotation, RotationEstimate};
use crate::hgr::QNetwork;
use crate::profile::ProfileFile;
use candle_nn::VarMap;

/// Where the operator cannot see the platform's panel (I4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hidden {
    /// The terminal is smaller than the console's layout.
    TooSmall,
    /// The help or a picker covers the screen.
    Overlay,
    /// A question waits for its answer.
    Question,
    /// The screen shown has no platform panel (Calibrate, Replay).
    NoPanel,
}

impl Hidden {
    /// Words for the status line.
    pub fn describe(self) -> &'static str {
        match self {
            Hidden::TooSmall => "terminal too small to show the platform",
            Hidden::Overlay => "platform hidden under an overlay",
            Hidden::Question => "platform hidden under a question",
            Hidden::NoPanel => "no platform panel on this screen",
        }
    }
}

/// Whether the operator sees the platform's panel now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sight {
    /// The panel is on screen.
    Shown,
    /// It is not, and why.
    Hidden(Hidden),
}

/// What changed what drives the platform (the interlock's reason, I3).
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
    /// Another profile is in use (picked, reverted, a recalibration accepted).
    Profile,
    /// The model in use changes (feedback learning in use or undone, a version kept).
    Model,
    /// The armband's rotation in use changed (a sync take applied).
    Rotation,
    /// The platform was switched.
    Platform,
    /// A text field opened: every key is text until it closes.
    TextField,
    /// A take for calibration began (a sync take): its gesture is for the model, not the
    /// platform.
    CalibrationTake,
    /// The replay's playhead jumped (a seek).
    Seek,
    /// The replay's speed changed.
    Speed,
    /// The replay was paused or resumed.
    Pause,
    /// The platform's panel went out of sight.
    OutOfSight(Hidden),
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
            Change::Model => "model changed",
            Change::Rotation => "armband rotation changed",
            Change::Platform => "platform changed",
            Change::TextField => "typing",
            Change::CalibrationTake => "calibration take",
            Change::Seek => "replay moved",
            Change::Speed => "replay speed changed",
            Change::Pause => "replay paused or resumed",
            Change::OutOfSight(h) => h.describe(),
        }
    }

    /// A word or two for the status line's arm state ("DISARMED: radio lost"): the status
    /// line is one row at 80 columns, so the message line carries the whole sentence.
    pub fn short(self) -> &'static str {
        match self {
            Change::Screen => "screen",
            Change::Source => "source",
            Change::ArmbandLost => "armband lost",
            Change::RadioLost => "radio lost",
            Change::Profile => "profile",
            Change::Model => "model",
            Change::Rotation => "rotation",
            Change::Platform => "platform",
            Change::TextField => "typing",
            Change::CalibrationTake => "sync take",
            Change::Seek => "seek",
            Change::Speed => "speed",
            Change::Pause => "pause",
            Change::OutOfSight(Hidden::TooSmall) => "too small",
            Change::OutOfSight(Hidden::Overlay) => "overlay",
            Change::OutOfSight(Hidden::Question) => "question",
            Change::OutOfSight(Hidden::NoPanel) => "no panel",
        }
    }
}

/// The arm state: one place, one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmState {
    /// Setpoints follow the operator.
    Armed,
    /// The operator's arm key: nothing leaves; the platform holds by itself (the board's hold,
    /// the UR5's stop).
    Disarmed,
    /// The stop key: the safe command left once, at the stop; then, as disarmed, nothing.
    Stopped,
    /// The interlock disarmed (a [`Change`]): as stopped, and the status line says why.
    Interlocked(Change),
}

/// A model the console offers for use (I3): new weights, a profile file after a save, a
/// rotation, or several at once.
pub struct ModelUpdate {
    /// New weights to recognise with (the network and its variables).
    pub model: Option<(QNetwork, VarMap)>,
    /// The profile's file as saved (a new version: the weights in use are the ones saved).
    pub file: Option<Box<ProfileFile>>,
    /// The armband's rotation from now on, with how it was found.
    pub rotation: Option<(Rotation, Option<RotationEstimate>)>,
    /// Why (the interlock's word when it disarms).
    pub why: Change,
    /// Learned in the background (feedback): while armed it waits for the next disarm instead
    /// of disarming the operator's flight.
    pub learned: bool,
}

impl ModelUpdate {
    /// A profile's model version (written or reverted): its network and variables with the
    /// file as saved, offered for `why` (not learned: it disarms).
    pub fn version(net: QNetwork, varmap: VarMap, file: ProfileFile, why: Change) -> ModelUpdate {
        ModelUpdate {
            model: Some((net, varmap)),
            file: Some(Box::new(file)),
            rotation: None,
            why,
            learned: false,
        }
    }
}

impl std::fmt::Debug for ModelUpdate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelUpdate")
            .field("model", &self.model.is_some())
            .field("file", &self.file.as_ref().map(|f| f.model_version))
            .field("rotation", &self.rotation.map(|r| r.0))
            .field("why", &self.why)
            .field("learned", &self.learned)
            .finish()
    }
}

/// What became of an offered model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelOffer {
    /// It is in use now.
    InUse,
    /// It waits for the next disarm (learned while armed).
    Waiting,
    /// There is no profile in use to update.
    NoProfile,
}
