//! Leaving without losing work: quitting with a calibration's unsaved takes or the replay's
//! unsaved labels asks about each kind in turn (takes first, then labels), and so does picking
//! another session while the labels are unsaved; each question says what every key does, the
//! next key answers. Nothing unsaved is lost without its own answer (the flight loop's I6).

use super::App;
use crate::console::action::Action;

/// The question a quit is waiting on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuitQuestion {
    /// The calibration's takes are not saved (they cannot be saved from here: a profile is
    /// written when the calibration finishes): y loses them, n or Esc stays.
    Takes,
    /// The replay's labels changed and are not saved: y saves and quits, n quits without
    /// saving, Esc stays.
    Labels,
    /// Another session was picked while the replay's labels are unsaved: y saves them and
    /// opens it, n opens it without saving, Esc stays on this session (the pick waits in
    /// [`App::pending_session`]).
    LabelsBeforeSession,
}

impl App {
    /// Quit, unless work is unsaved: then ask about the first kind of it. Keys never get here
    /// while a question is open (they answer it); a second request then is a signal's
    /// (SIGTERM, SIGHUP, the terminal gone), which insists: it quits.
    pub(crate) fn request_quit(&mut self) {
        if self.quit_asked.is_some() {
            self.quit_now();
            return;
        }
        if self.calibration_unsaved() {
            self.ask_quit(QuitQuestion::Takes);
        } else if self.replay.dirty {
            self.ask_quit(QuitQuestion::Labels);
        } else {
            self.quit_now();
        }
    }

    /// Another session was picked while this one's labels are unsaved: ask before it replaces
    /// them.
    pub(crate) fn ask_before_session(&mut self, file: Option<std::path::PathBuf>, label: String) {
        self.pending_session = Some((file, label));
        self.ask_quit(QuitQuestion::LabelsBeforeSession);
    }

    fn ask_quit(&mut self, question: QuitQuestion) {
        self.quit_asked = Some(question);
        let text = match question {
            QuitQuestion::Takes => {
                let n = self.calibration.takes.len();
                let then = if self.replay.dirty {
                    "lose them (the unsaved labels are asked next)"
                } else {
                    "quit and lose them"
                };
                format!(
                    "quit? the calibration's {n} take(s) are not saved: y {then} │ n or esc stay"
                )
            }
            QuitQuestion::Labels => {
                let n = self.player().map_or(0, |p| p.labels.len());
                format!(
                    "quit? labels changed and not saved ({n} in the list): y save labels and quit │ n quit without saving │ esc stay"
                )
            }
            QuitQuestion::LabelsBeforeSession => {
                let n = self.player().map_or(0, |p| p.labels.len());
                let label = self
                    .pending_session
                    .as_ref()
                    .map_or("another session", |(_, l)| l.as_str());
                format!(
                    "open {label}? this session's labels changed and are not saved ({n} in the list): y save them and open │ n open without saving │ esc stay"
                )
            }
        };
        self.say(text);
    }

    /// The answer to the open quit question: `Some(true)` is y, `Some(false)` n, `None` any
    /// other key (stay).
    pub(crate) fn answer_quit(&mut self, yes: Option<bool>) {
        let Some(question) = self.quit_asked.take() else {
            return;
        };
        match (question, yes) {
            (QuitQuestion::Takes, Some(true)) => {
                if self.replay.dirty {
                    self.ask_quit(QuitQuestion::Labels);
                } else {
                    self.quit_now();
                }
            }
            (QuitQuestion::Takes, _) => self.say("not quitting: the calibration goes on"),
            (QuitQuestion::Labels, Some(true)) => {
                self.replay_update(Action::SaveLabels);
                if self.replay.dirty {
                    // Not saved: stay, the message says why.
                    return;
                }
                self.quit_now();
            }
            (QuitQuestion::Labels, Some(false)) => self.quit_now(),
            (QuitQuestion::Labels, None) => {
                self.say("not quitting: the labels are still unsaved (s saves)")
            }
            (QuitQuestion::LabelsBeforeSession, Some(save)) => {
                let Some((file, label)) = self.pending_session.take() else {
                    return;
                };
                if save {
                    self.replay_update(Action::SaveLabels);
                    if self.replay.dirty {
                        // Not saved: stay on this session, the message says why.
                        return;
                    }
                }
                self.load_session(file, label);
            }
            (QuitQuestion::LabelsBeforeSession, None) => {
                self.pending_session = None;
                self.say("session not changed: the labels are still unsaved (s saves)")
            }
        }
    }
}
