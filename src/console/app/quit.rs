//! Leaving without losing work: quitting with a calibration's unsaved takes or the replay's
//! unsaved labels asks first (y / n / esc); the next key answers.

use super::App;
use crate::console::action::Action;

impl App {
    /// Quit, unless work is unsaved: then ask (for labels: y saves and quits, n quits without
    /// saving, Esc stays).
    pub(crate) fn request_quit(&mut self) {
        if self.calibration_unsaved() && !self.quit_asked {
            self.quit_asked = true;
            let n = self.calibration.takes.len();
            self.say(format!(
                "the calibration's {n} take(s) are not saved yet: y or n quits (they are lost) · esc stays"
            ));
            return;
        }
        if self.replay.dirty && !self.quit_asked {
            self.quit_asked = true;
            let n = self.player.as_ref().map_or(0, |p| p.labels.len());
            self.say(format!(
                "labels changed and not saved ({n} in the list): y saves and quits · n quits without saving · esc stays"
            ));
            return;
        }
        self.quit_now();
    }

    /// The answer to [`App::request_quit`]'s question: `Some(true)` save and quit,
    /// `Some(false)` quit without saving, `None` stay.
    pub(crate) fn answer_quit(&mut self, save: Option<bool>) {
        self.quit_asked = false;
        if self.calibration_unsaved() {
            match save {
                Some(_) => self.quit_now(),
                None => self.say("not quitting: the calibration goes on"),
            }
            return;
        }
        match save {
            Some(true) => {
                self.replay_update(Action::SaveLabels);
                if self.replay.dirty {
                    // Not saved: stay, the message says why.
                    return;
                }
                self.quit_now();
            }
            Some(false) => self.quit_now(),
            None => self.say("not quitting: the labels are still unsaved (s saves)"),
        }
    }
}
