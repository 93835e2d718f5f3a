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
    /// The interlock: `change` is about to alter what drives the platform. The flight loop
    /// disarms when armed (the safe command once, now; nothing until the operator arms again), and the
    /// status line says so. Disarmed already: nothing to do.
    pub fn interlock(&mut self, change: Change) {
        self.flight.disarm(change);
        if let Some(said) = self.flight.take_unsaid() {
            self.say_disarmed(said);
        }
    }

    /// The status line says the loop disarmed for `change`, and the words stay beside
    /// whatever else this action or tick says.
    pub(crate) fn say_disarmed(&mut self, change: Change) {
        let note = format!(
            "DISARMED ({}): safe command sent, {} to {}",
            change.describe(),
            arm_hint_short(self),
            self.flight.platform().kind().verb
        );
        // A question just asked stays readable: the disarm's words go after it.
        let text = match (&self.quit_asked, &self.message) {
            (Some(_), Some((_, asked))) if !asked.contains("DISARMED") => {
                format!("{asked} — {note}")
            }
            _ => note.clone(),
        };
        self.message = Some((self.clock_s, text));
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
}

/// "arm again (a)" in the keymap's own key.
fn arm_hint_short(app: &App) -> String {
    use crate::console::keymap::Scope;
    match app
        .config
        .keymap
        .key_for(Scope::Operate, crate::console::Action::ToggleArm)
    {
        Some(k) => format!("arm again ({k})"),
        None => "arm again (no key arms: the keymap binds no toggle_arm)".into(),
    }
}
