//! The interlock: one rule, in one place, for everything that changes what drives the platform.
//!
//! A screen change, a source change (an armband picked, released or lost, a session picked, the
//! fall-back to the bundled demo), a profile change (picked, reverted, a recalibration
//! accepted), a platform switch and an open text field all call [`App::interlock`] first: the
//! platform gets its safe command at once, the console disarms and holds the safe command, and
//! the status line says why. Re-arming is always the operator's arm key, and it is refused
//! while arming could not be meant ([`App::arming_refused`]): on the Calibrate screen (its
//! takes must never reach the Commander) and while a text field owns the keyboard.

use super::jobs::JobKind;
use super::{App, Screen};

pub use crate::console::effect::Change;

impl App {
    /// The interlock: `change` is about to alter what drives the platform. When armed, the
    /// platform gets its safe command now and keeps getting it (disarmed, stopped) until the
    /// operator arms again; the status line says so. Disarmed already: nothing to do.
    pub fn interlock(&mut self, change: Change) {
        if !self.armed {
            return;
        }
        self.make_safe_now();
        self.armed = false;
        self.stopped = true;
        self.interlocked = true;
        let note = format!(
            "DISARMED ({}): safe command held, arm again (a) to {}",
            change.describe(),
            if self.platform_name().starts_with("ur5") {
                "move the arm"
            } else {
                "fly"
            }
        );
        self.message = Some((self.clock_s, note.clone()));
        self.interlock_note = Some(note);
    }

    /// Why arming is refused now, if it is: the Calibrate screen (takes never reach the
    /// platform) and an open text field (keys are text there).
    pub fn arming_refused(&self) -> Option<&'static str> {
        if self.screen == Screen::Calibrate {
            Some("not on the Calibrate screen: go to Operate (1) to fly")
        } else if self.adapt.sync_take.is_some() {
            Some("not during the sync take: it ends in a few seconds")
        } else if self.text_field_open() {
            Some("not while typing: Enter or Esc closes the field")
        } else if [JobKind::Profile, JobKind::Session, JobKind::ArmbandStop]
            .into_iter()
            .any(|k| self.jobs.get(k).is_some())
        {
            Some("not while a profile, a session or the armband is changing: it takes a moment")
        } else {
            None
        }
    }

    /// A text field owns the keyboard (a label's note, the calibration's name).
    pub fn text_field_open(&self) -> bool {
        self.replay.note_input.is_some() || self.calibrate_typing()
    }

    /// Watches the radio link (called by `advance`): a link that was connected and went down
    /// or silent disarms, so setpoints do not resume by themselves when it comes back (the
    /// operator arms again).
    pub(crate) fn watch_radio_link(&mut self) {
        use crate::platform::link::LinkState;
        match self.platform.status().link.map(|s| s.state) {
            Some(LinkState::Connected) => self.radio_connected = true,
            Some(LinkState::Down | LinkState::Silent) => {
                if std::mem::take(&mut self.radio_connected) {
                    self.interlock(Change::RadioLost);
                }
            }
            Some(LinkState::Connecting) => {}
            None => self.radio_connected = false,
        }
    }

    /// Watches the live armband's link (called by `advance`): a link that was streaming and
    /// dropped is a source change the operator did not make.
    pub(crate) fn watch_armband_link(&mut self) {
        use crate::myo::LinkState;
        let Some(state) = self.live.as_ref().map(|l| l.state) else {
            self.armband_streaming = false;
            return;
        };
        match state {
            LinkState::Streaming | LinkState::Stalled => self.armband_streaming = true,
            LinkState::Reconnecting
            | LinkState::Scanning
            | LinkState::Connecting
            | LinkState::Stopped
            | LinkState::Failed => {
                if std::mem::take(&mut self.armband_streaming) {
                    self.interlock(Change::ArmbandLost);
                }
            }
        }
    }
}
