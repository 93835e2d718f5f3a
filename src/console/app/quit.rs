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
    /// Another profile was picked while a recalibration's takes (made for the profile in use)
    /// are unsaved: y drops them and loads it, n or Esc stays (the pick waits in
    /// [`App::pending_profile`]).
    TakesBeforeProfile,
    /// The model learned from feedback is in use and not kept: y quits without it, n or Esc
    /// stays (W keeps it).
    Learned,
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
        match self.next_question(None) {
            Some(q) => self.ask_quit(q),
            None => self.quit_now(),
        }
    }

    /// The question a quit asks after `answered` (None: the first), in turn: the takes, the
    /// labels, the learned model; None when nothing is left unsaved.
    fn next_question(&self, answered: Option<QuitQuestion>) -> Option<QuitQuestion> {
        let order = [
            (QuitQuestion::Takes, self.calibration_unsaved()),
            (QuitQuestion::Labels, self.replay.dirty),
            (QuitQuestion::Learned, self.learned_unkept()),
        ];
        let from = answered
            .and_then(|a| order.iter().position(|(q, _)| *q == a))
            .map_or(0, |i| i + 1);
        order[from.min(order.len())..]
            .iter()
            .find(|(_, unsaved)| *unsaved)
            .map(|(q, _)| *q)
    }

    /// The model learned from feedback is in use (or waiting for the disarm) and not kept in
    /// a profile that could keep it.
    pub fn learned_unkept(&self) -> bool {
        self.adapt.kept > 0 && self.adapt.learned_in_use && !self.profile_is_bundled()
    }

    /// Another profile was picked while a recalibration's takes are unsaved: ask before they
    /// are dropped.
    pub(crate) fn ask_before_profile(&mut self, dir: Option<std::path::PathBuf>, label: String) {
        self.pending_profile = Some((dir, label));
        self.ask_quit(QuitQuestion::TakesBeforeProfile);
    }

    /// Another session was picked while this one's labels are unsaved: ask before it replaces
    /// them.
    pub(crate) fn ask_before_session(&mut self, file: Option<std::path::PathBuf>, label: String) {
        self.pending_session = Some((file, label));
        self.ask_quit(QuitQuestion::LabelsBeforeSession);
    }

    /// `answered` was answered to quit: the next question, or quit.
    fn quit_after(&mut self, answered: QuitQuestion) {
        match self.next_question(Some(answered)) {
            Some(q) => self.ask_quit(q),
            None => self.quit_now(),
        }
    }

    fn ask_quit(&mut self, question: QuitQuestion) {
        self.quit_asked = Some(question);
        let text = match question {
            QuitQuestion::Takes => {
                let n = self.calibration.takes.len();
                let then = match self.next_question(Some(QuitQuestion::Takes)) {
                    Some(QuitQuestion::Labels) => "lose them (the unsaved labels are asked next)",
                    Some(_) => "lose them (the learned model is asked next)",
                    None => "quit and lose them",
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
            QuitQuestion::TakesBeforeProfile => {
                let n = self.calibration.takes.len();
                let label = self
                    .pending_profile
                    .as_ref()
                    .map_or("another profile", |(_, l)| l.as_str());
                format!(
                    "load {label}? the recalibration's {n} take(s) are for {} and not saved: y drop them and load it │ n or esc stay",
                    self.calibration.name
                )
            }
            QuitQuestion::Learned => format!(
                "quit? the model learned from your feedback ({} update(s)) is not kept: y quit without it │ n or esc stay (W keeps it)",
                self.adapt.kept
            ),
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
            (QuitQuestion::Takes, Some(true)) => self.quit_after(question),
            (QuitQuestion::Takes, _) => self.say("not quitting: the calibration goes on"),
            (QuitQuestion::Labels, Some(true)) => {
                self.replay_update(Action::SaveLabels);
                if self.replay.dirty {
                    // Not saved: stay, the message says why.
                    return;
                }
                self.quit_after(question);
            }
            (QuitQuestion::Labels, Some(false)) => self.quit_after(question),
            (QuitQuestion::Learned, Some(true)) => self.quit_now(),
            (QuitQuestion::Learned, _) => {
                self.say("not quitting: W keeps the learned model as the profile's next version")
            }
            (QuitQuestion::TakesBeforeProfile, Some(true)) => {
                let Some((dir, label)) = self.pending_profile.take() else {
                    return;
                };
                self.calibration.discard();
                self.load_profile(dir, label);
            }
            (QuitQuestion::TakesBeforeProfile, _) => {
                self.pending_profile = None;
                self.say("profile not changed: the recalibration's takes are kept")
            }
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
