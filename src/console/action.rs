//! Everything the console can be asked to do: one enum, named in keymaps by its snake_case
//! serde name. Internal actions (typing into a text field, ticks) are `#[serde(skip)]`, so no
//! keymap can name them.

use serde::{Deserialize, Serialize};

/// A console action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Leave the console (the platform gets its safe command first).
    Quit,
    /// The stop: safe command to the platform at once, and disarm. Active on every screen.
    Stop,
    /// Arm (setpoints may leave) / disarm.
    ToggleArm,
    /// Start or stop recording the current session to a file.
    ToggleRecording,
    /// Open or close the help overlay.
    Help,
    /// Close an overlay or cancel the current input.
    Back,
    /// Go to the Operate screen.
    ShowOperate,
    /// Go to the Calibrate screen.
    ShowCalibrate,
    /// Go to the Replay screen.
    ShowReplay,
    /// Switch to the next platform (heli-sim → heli-xbee → …).
    NextPlatform,
    /// Connect the live Myo armband, or release it and go back to replay.
    ToggleArmband,
    /// Record a sync take (waveOut) and correct the armband's rotation from it.
    SyncTake,
    /// Feedback: the last recognised gesture was right.
    FeedbackRight,
    /// Feedback: the last recognised gesture was wrong (nothing was meant).
    FeedbackWrong,
    /// Feedback: name the gesture the last event really was (opens a picker).
    FeedbackName,
    /// Undo what feedback taught, or go back to the profile's previous model version.
    RevertModel,
    /// Keep what feedback taught as the profile's next model version.
    SaveModel,
    /// Recalibrate the profile in use from a few new takes (Calibrate screen).
    Recalibrate,
    /// Switch the helicopter between gesture and IMU mode by hand (as a fist does).
    ToggleMode,
    /// Pause or resume the replayed source.
    PlayPause,
    /// Replay faster (×2, up to 8×).
    SpeedUp,
    /// Replay slower (÷2, down to 0.25×).
    SpeedDown,
    /// Seek back 5 s.
    SeekBack,
    /// Seek forward 5 s.
    SeekForward,
    /// Jump to the next label or recorded gesture event.
    NextEvent,
    /// Start a span at the playhead; pressed again, end it and make it a label.
    MarkSpan,
    /// Cycle the gesture given to new (or the selected) label.
    CycleGesture,
    /// Select the previous label.
    PrevLabel,
    /// Select the next label.
    NextLabel,
    /// Edit the selected label's note (type, Enter to keep, Esc to cancel).
    EditNote,
    /// Delete the selected label.
    DeleteLabel,
    /// Undo the last label change (add, gesture, note, delete).
    UndoLabel,
    /// Save the labels to the session's sidecar file.
    SaveLabels,
    /// Export the labelled spans as EPN JSON (to train on).
    ExportLabels,
    /// Calibrate: start the guided protocol / the next take.
    StartTake,
    /// Calibrate: accept the current take (or the trained profile).
    Accept,
    /// Calibrate: redo the current take (or, at the report, the whole gesture).
    Redo,
    /// Calibrate: move the take's gesture span earlier.
    NudgeEarlier,
    /// Calibrate: move the take's gesture span later.
    NudgeLater,
    /// Calibrate: move the take's gesture span's start earlier (its end stays).
    SpanStartEarlier,
    /// Calibrate: move the take's gesture span's start later (its end stays).
    SpanStartLater,
    /// Calibrate: move the take's gesture span's end earlier (its start stays).
    SpanEndEarlier,
    /// Calibrate: move the take's gesture span's end later (its start stays).
    SpanEndLater,
    /// Calibrate: more repetitions per gesture.
    MoreReps,
    /// Calibrate: fewer repetitions per gesture.
    FewerReps,
    /// Pick a profile to use (profiles/ and the bundled demo).
    PickProfile,
    /// Pick a session to replay (sessions/ and the bundled demo).
    PickSession,
    /// Pick the XBee radio's serial port (then fly heli-xbee, disarmed).
    PickPort,
    /// Scan for Myo armbands and pick the one to use (then it becomes the source).
    PickArmband,
    /// Move up in a picker.
    PickerUp,
    /// Move down in a picker.
    PickerDown,
    /// Scroll the help overlay up one line.
    ScrollUp,
    /// Scroll the help overlay down one line.
    ScrollDown,
    /// Scroll the help overlay up one page.
    PageUp,
    /// Scroll the help overlay down one page.
    PageDown,
    /// A typed character (text input).
    #[serde(skip)]
    Char(char),
    /// Delete the last typed character.
    #[serde(skip)]
    Backspace,
    /// Confirm a text input.
    #[serde(skip)]
    Enter,
}

impl Action {
    /// The action's keymap name.
    pub fn name(self) -> String {
        match serde_json::to_value(self) {
            Ok(serde_json::Value::String(s)) => s,
            _ => format!("{self:?}"),
        }
    }

    /// The action named `name` in a keymap; internal actions have no name.
    pub fn from_name(name: &str) -> Option<Action> {
        serde_json::from_value(serde_json::Value::String(name.to_string())).ok()
    }

    /// A short description for the help overlay.
    pub fn describe(self) -> &'static str {
        match self {
            Action::Quit => "quit (platform made safe first)",
            Action::Stop => "STOP: safe command now, disarm",
            Action::ToggleArm => "arm / disarm",
            Action::ToggleRecording => "record on / off",
            Action::Help => "this help",
            Action::Back => "close / cancel",
            Action::ShowOperate => "Operate screen",
            Action::ShowCalibrate => "Calibrate screen",
            Action::ShowReplay => "Replay screen",
            Action::NextPlatform => "next platform",
            Action::ToggleArmband => "armband on / off (Bluetooth)",
            Action::SyncTake => "sync take (armband rotation)",
            Action::FeedbackRight => "last gesture right",
            Action::FeedbackWrong => "last gesture wrong",
            Action::FeedbackName => "last gesture was…",
            Action::RevertModel => "undo learning / previous model",
            Action::SaveModel => "keep what was learned (new model version)",
            Action::Recalibrate => "recalibrate the profile in use",
            Action::ToggleMode => "helicopter: gesture ↔ IMU mode",
            Action::PlayPause => "play / pause",
            Action::SpeedUp => "faster",
            Action::SpeedDown => "slower",
            Action::SeekBack => "back 5 s",
            Action::SeekForward => "forward 5 s",
            Action::NextEvent => "next event",
            Action::MarkSpan => "mark span start / end",
            Action::CycleGesture => "cycle gesture",
            Action::PrevLabel => "previous label",
            Action::NextLabel => "next label",
            Action::EditNote => "edit note",
            Action::DeleteLabel => "delete label",
            Action::UndoLabel => "undo label change",
            Action::SaveLabels => "save labels",
            Action::ExportLabels => "export EPN JSON",
            Action::StartTake => "start / next take",
            Action::Accept => "accept",
            Action::Redo => "redo",
            Action::NudgeEarlier => "span earlier (setup: previous mode)",
            Action::NudgeLater => "span later (setup: next mode)",
            Action::SpanStartEarlier => "span start earlier",
            Action::SpanStartLater => "span start later",
            Action::SpanEndEarlier => "span end earlier",
            Action::SpanEndLater => "span end later",
            Action::MoreReps => "more repetitions",
            Action::FewerReps => "fewer repetitions",
            Action::PickProfile => "pick a profile",
            Action::PickSession => "pick a session to replay",
            Action::PickPort => "pick the radio's serial port",
            Action::PickArmband => "scan for armbands and pick one",
            Action::PickerUp => "picker: up",
            Action::PickerDown => "picker: down",
            Action::ScrollUp => "scroll up a line",
            Action::ScrollDown => "scroll down a line",
            Action::PageUp => "scroll up a page",
            Action::PageDown => "scroll down a page",
            Action::Char(_) | Action::Backspace | Action::Enter => "text input",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_internal_actions_have_none() {
        for a in [
            Action::Quit,
            Action::Stop,
            Action::PlayPause,
            Action::ExportLabels,
        ] {
            assert_eq!(Action::from_name(&a.name()), Some(a));
        }
        assert_eq!(Action::Stop.name(), "stop");
        assert_eq!(Action::from_name("char"), None);
        assert_eq!(Action::from_name("enter"), None);
        assert_eq!(Action::from_name("backspace"), None);
        assert_eq!(Action::from_name("no_such"), None);
    }
}
