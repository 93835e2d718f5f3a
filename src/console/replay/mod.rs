//! The Replay screen as a component: the replayed session's transport (play, speed, seek) and
//! its label editor. [`Replay`] is its state; [`Replay::update`] applies one action to it and
//! to the shared parts lent in a [`Ctx`], and hands back what only the App can do as
//! [`Effect`]s; [`view`] draws it. Annotating without losing work (copy on the first change,
//! undo, overlap refusal) is in [`annotate`].

pub mod annotate;
pub mod view;

use super::action::Action;
use super::effect::{Change, Effect, Transport};
use crate::gesture::Gesture;
use crate::runtime::source::Player;
use crate::session::Label;
use std::path::{Path, PathBuf};

pub use annotate::{UndoStep, UNDO_DEPTH};

/// Longest note a label takes, characters.
const NOTE_MAX_CHARS: usize = 200;

/// The replay editor's state.
#[derive(Debug, Clone, Default)]
pub struct Replay {
    /// Selected label index.
    pub selected: Option<usize>,
    /// Start of a span being marked, session seconds.
    pub mark_start: Option<f64>,
    /// Gesture for new labels.
    pub gesture: Gesture,
    /// Note being typed.
    pub note_input: Option<String>,
    /// Labels changed since the last save.
    pub dirty: bool,
    /// The labels before each change, newest last (`u` undoes).
    pub undo: Vec<UndoStep>,
    /// How many undo steps deep the labels equal the saved (or loaded) ones: undoing back to
    /// that depth leaves them clean again.
    pub saved_depth: usize,
    /// The saved labels can no longer be reached by undoing (undone past them, then changed,
    /// or their step fell off the undo list).
    pub saved_lost: bool,
    /// A copy of the session was just made to annotate: the next label message keeps these
    /// words about it.
    pub copy_note: Option<String>,
    /// The labels are edited for a copy of the session not written yet (the first save
    /// writes it).
    pub pending_copy: Option<annotate::PendingCopy>,
}

/// The shared parts Replay works on, lent by the App for one update.
pub struct Ctx<'a> {
    /// The replayed session (None: nothing replayed).
    pub player: Option<&'a mut Player>,
    /// The session file the labels are saved beside (None: the bundled demo); set to the copy
    /// when one is made to annotate.
    pub session_path: &'a mut Option<PathBuf>,
    /// Where a copy to annotate is made.
    pub sessions_dir: &'a Path,
    /// The bundled demo session's bytes (copied when it is annotated).
    pub demo_session: &'a [u8],
}

impl Replay {
    /// The selected label of `player`'s session.
    pub fn selected_label<'p>(&self, player: Option<&'p Player>) -> Option<&'p Label> {
        player?.labels.get(self.selected?)
    }

    /// Apply one action (transport, label editing, the note field); actions that are not
    /// Replay's do nothing.
    pub fn update(&mut self, action: Action, ctx: Ctx<'_>) -> Vec<Effect> {
        let mut out = Vec::new();
        match action {
            // The stop closes the note field without a word (the stop's own message follows).
            Action::Stop => self.note_input = None,
            Action::Back => out.extend(
                self.note_input
                    .take()
                    .map(|_| Effect::Say("note not changed".into())),
            ),
            Action::PlayPause => out.push(Effect::Transport(Transport::PlayPause)),
            Action::SpeedUp => out.push(Effect::Transport(Transport::Faster)),
            Action::SpeedDown => out.push(Effect::Transport(Transport::Slower)),
            Action::SeekBack => out.push(Effect::Transport(Transport::SeekBy(-SEEK_STEP_S))),
            Action::SeekForward => out.push(Effect::Transport(Transport::SeekBy(SEEK_STEP_S))),
            Action::NextEvent => {
                if let Some(p) = ctx.player {
                    if let Some(t) = p.next_event_after(p.position_s()) {
                        out.push(Effect::Transport(Transport::SeekTo(t)));
                    }
                }
            }
            Action::PrevLabel | Action::NextLabel => self.step_label(action, ctx, &mut out),
            Action::EditNote => {
                let note = self
                    .selected_label(ctx.player.as_deref())
                    .map(|l| l.note.clone());
                match note {
                    Some(note) => {
                        self.note_input = Some(note);
                        out.push(Effect::Interlock(Change::TextField));
                    }
                    None => out.push(Effect::Say("select a label first (up/down)".into())),
                }
            }
            Action::Char(c) => {
                if let Some(n) = &mut self.note_input {
                    if n.chars().count() < NOTE_MAX_CHARS && !c.is_control() {
                        n.push(c);
                    }
                }
            }
            Action::Backspace => {
                if let Some(n) = &mut self.note_input {
                    n.pop();
                }
            }
            Action::Enter => self.accept_note(ctx, &mut out),
            Action::MarkSpan => self.mark_span(ctx, &mut out),
            Action::CycleGesture => self.cycle_gesture(ctx, &mut out),
            Action::DeleteLabel => self.delete_label(ctx, &mut out),
            Action::UndoLabel => self.undo_label_change(ctx, &mut out),
            Action::SaveLabels => self.save_labels(ctx, &mut out),
            Action::ExportLabels => self.export_labels(ctx, &mut out),
            _ => {}
        }
        out
    }

    /// Up / down in the labels list: select the neighbour and seek to its start.
    fn step_label(&mut self, action: Action, ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let Some(p) = ctx.player else {
            return;
        };
        let n = p.labels.len();
        if n == 0 {
            return;
        }
        // Nothing selected yet: either key selects the first label.
        let cur = self.selected.unwrap_or(0);
        let next = match (self.selected, action) {
            (None, _) => 0,
            (Some(_), Action::PrevLabel) => cur.saturating_sub(1),
            (Some(_), _) => (cur + 1).min(n - 1),
        };
        self.selected = Some(next);
        // The first label is sought to even when already selected (up at the top replays it).
        if next != cur || next == 0 {
            if let Some(start) = p.labels.get(next).map(|l| l.start_s) {
                seek_to(p, start, out);
            }
        }
    }
}

/// Move the playhead to `t` (session seconds): the flight loop does (disarming first), and its
/// pipeline starts its windows afresh.
fn seek_to(_player: &mut Player, t: f64, out: &mut Vec<Effect>) {
    out.push(Effect::Transport(Transport::SeekTo(t)));
}

/// Seconds the seek keys move the playhead.
pub const SEEK_STEP_S: f64 = 5.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::console::bundled::{demo_player, DEMO_SESSION};

    /// Apply `action` to `r` over `player` (annotated from the bundled demo, copies in `dir`).
    fn run(
        r: &mut Replay,
        action: Action,
        player: &mut Player,
        path: &mut Option<PathBuf>,
        dir: &Path,
    ) -> Vec<Effect> {
        r.update(
            action,
            Ctx {
                player: Some(player),
                session_path: path,
                sessions_dir: dir,
                demo_session: DEMO_SESSION,
            },
        )
    }

    #[test]
    fn seeking_asks_the_flight_loop_and_a_note_field_asks_for_the_interlock() {
        let mut p = demo_player().expect("demo");
        let (mut path, dir) = (None, std::env::temp_dir());
        let mut r = Replay::default();
        let fx = run(&mut r, Action::SeekForward, &mut p, &mut path, &dir);
        assert!(
            matches!(fx.as_slice(), [Effect::Transport(Transport::SeekBy(d))] if *d == SEEK_STEP_S)
        );
        assert_eq!(
            p.position_s(),
            0.0,
            "the flight loop moves the playhead, not Replay"
        );
        let fx = run(&mut r, Action::EditNote, &mut p, &mut path, &dir);
        assert!(matches!(&fx[..], [Effect::Say(m)] if m.starts_with("select a label")));
        run(&mut r, Action::NextLabel, &mut p, &mut path, &dir);
        assert_eq!(
            r.selected,
            Some(0),
            "the first down selects the first label"
        );
        run(&mut r, Action::NextLabel, &mut p, &mut path, &dir);
        assert_eq!(r.selected, Some(1));
        let fx = run(&mut r, Action::EditNote, &mut p, &mut path, &dir);
        assert!(matches!(
            fx.as_slice(),
            [Effect::Interlock(Change::TextField)]
        ));
        assert!(r.note_input.is_some());
        let fx = run(&mut r, Action::Back, &mut p, &mut path, &dir);
        assert!(matches!(fx.as_slice(), [Effect::Say(m)] if m == "note not changed"));
        assert!(r.note_input.is_none());
    }

    #[test]
    fn the_first_change_to_the_bundled_demo_annotates_a_copy_and_says_so_once() {
        let dir = std::env::temp_dir().join(format!("myopilot-replay-{}", std::process::id()));
        let mut p = demo_player().expect("demo");
        p.labels.clear();
        let mut path = None;
        let mut r = Replay::default();
        run(&mut r, Action::MarkSpan, &mut p, &mut path, &dir);
        p = p.clone().starting_at(1.0);
        let fx = run(&mut r, Action::MarkSpan, &mut p, &mut path, &dir);
        // Nothing is written before the save: the copy goes with the labels.
        assert!(path.is_none());
        assert!(r.pending_copy.is_some());
        assert!(!dir.join("demo-12345.jsonl").exists());
        // The copy's word, then the label's message keeping it.
        match &fx[..] {
            [Effect::Say(a), Effect::Say(b)] => {
                assert!(a.starts_with("annotating a copy"), "{a}");
                assert!(b.starts_with("label ") && b.ends_with(a.as_str()), "{b}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(p.labels.len(), 1);
        assert!(r.dirty && r.copy_note.is_none());
        let fx = run(&mut r, Action::UndoLabel, &mut p, &mut path, &dir);
        assert!(matches!(&fx[..], [Effect::Say(m)] if m.starts_with("undone: added")));
        assert!(p.labels.is_empty());
        run(&mut r, Action::SaveLabels, &mut p, &mut path, &dir);
        let copy = path.clone();
        let written = copy.as_ref().is_some_and(|c| c.is_file());
        let _ = std::fs::remove_dir_all(&dir);
        let copy = copy.expect("the save writes the copy");
        assert!(copy.starts_with(&dir) && written, "{}", copy.display());
        assert!(r.pending_copy.is_none());
    }

    #[test]
    fn undoing_back_to_the_saved_labels_leaves_them_clean() {
        let dir =
            std::env::temp_dir().join(format!("myopilot-replay-clean-{}", std::process::id()));
        let mut p = demo_player().expect("demo");
        p.labels.clear();
        let mut path = None;
        let mut r = Replay::default();
        let span = |r: &mut Replay, p: &mut Player, path: &mut Option<PathBuf>, at: f64| {
            *p = p.clone().starting_at(at);
            run(r, Action::MarkSpan, p, path, &dir);
            *p = p.clone().starting_at(at + 1.0);
            run(r, Action::MarkSpan, p, path, &dir);
        };
        span(&mut r, &mut p, &mut path, 0.0);
        run(&mut r, Action::SaveLabels, &mut p, &mut path, &dir);
        assert!(!r.dirty);
        span(&mut r, &mut p, &mut path, 3.0);
        span(&mut r, &mut p, &mut path, 6.0);
        assert!(r.dirty);
        run(&mut r, Action::UndoLabel, &mut p, &mut path, &dir);
        assert!(r.dirty, "one change since the save is left");
        run(&mut r, Action::UndoLabel, &mut p, &mut path, &dir);
        assert!(!r.dirty, "back at the saved labels");
        run(&mut r, Action::UndoLabel, &mut p, &mut path, &dir);
        assert!(r.dirty, "undone past the save");
        // Undone past the save and changed again: the saved labels cannot come back.
        span(&mut r, &mut p, &mut path, 9.0);
        run(&mut r, Action::UndoLabel, &mut p, &mut path, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(r.dirty);
    }
}
