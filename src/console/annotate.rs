//! Annotating a replayed session without losing work: labels (spans with a gesture and a note)
//! are edited in memory, every change can be undone, a new span may not overlap an old one,
//! and a session that cannot take a labels file beside it (the bundled demo, a read-only
//! folder) is annotated as a copy under the sessions folder from the first change. Quitting
//! with unsaved labels asks first ([`App::request_quit`]).

use super::app::{file_label, App};
use crate::gesture::Gesture;
use crate::session::{labels_path, write_atomically, write_labels, Label};
use std::path::{Path, PathBuf};

/// Undo steps kept (each a copy of the labels before a change).
pub const UNDO_DEPTH: usize = 100;

/// The label list before one change, and the change in words.
#[derive(Debug, Clone, PartialEq)]
pub struct UndoStep {
    /// What the change did ("added waveIn 3.10–4.20 s").
    pub what: String,
    /// The labels as they were before it.
    pub labels: Vec<Label>,
}

/// A free name for `stem` in `dir`: `stem.jsonl`, else `stem-2.jsonl`, `stem-3.jsonl`, ….
fn free_session_path(dir: &Path, stem: &str) -> PathBuf {
    let first = dir.join(format!("{stem}.jsonl"));
    if !first.exists() && !labels_path(&first).exists() {
        return first;
    }
    (2u32..)
        .map(|n| dir.join(format!("{stem}-{n}.jsonl")))
        .find(|p| !p.exists() && !labels_path(p).exists())
        .unwrap_or(first)
}

/// Whether a labels file can be written beside `session` (its folder is writable).
fn labels_writable(session: &Path) -> bool {
    let dir = match session.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let lp = labels_path(session);
    let file_ok = std::fs::metadata(&lp).map_or(true, |m| !m.permissions().readonly());
    let dir_ok = std::fs::metadata(&dir).is_ok_and(|m| m.is_dir() && !m.permissions().readonly());
    file_ok && dir_ok
}

/// Whether `session` is the repository's own `sessions/demo-12345.jsonl`, the file the bundled
/// demo is compiled from: it is kept as shipped (annotated as a copy, listed once by the
/// session picker).
pub fn is_the_bundled_demo(session: &Path) -> bool {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo-12345.jsonl");
    match (session.canonicalize(), shipped.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

impl App {
    /// Before a change to the labels: make sure they can be saved (else switch to a copy of
    /// the session under the sessions folder, said once) and keep the labels for undo.
    /// False (and said why) when no copy could be made: then nothing changes.
    fn begin_label_change(&mut self, what: String) -> bool {
        let Some(player) = &self.player else {
            return false;
        };
        // The bundled demo (compiled in, or the repository's copy of it) is never changed in
        // place; nor is a session whose folder cannot take a labels file.
        let needs_copy = match &self.config.session_path {
            None => true,
            Some(p) => !labels_writable(p) || is_the_bundled_demo(p),
        };
        if needs_copy {
            let dir = self.config.sessions_dir.clone();
            let stem = player
                .name
                .split_whitespace()
                .next()
                .unwrap_or("session")
                .trim_end_matches(".jsonl")
                .to_string();
            let to = free_session_path(&dir, &stem);
            let copied = std::fs::create_dir_all(&dir)
                .map_err(|e| format!("{}: {e}", dir.display()))
                .and_then(|_| match &self.config.session_path {
                    Some(from) => std::fs::read(from)
                        .map_err(|e| format!("{}: {e}", from.display()))
                        .and_then(|bytes| write_atomically(&to, &bytes).map_err(|e| e.to_string())),
                    None => {
                        write_atomically(&to, super::setup::DEMO_SESSION).map_err(|e| e.to_string())
                    }
                });
            if let Err(e) = copied {
                self.say(format!(
                    "labels not changed: cannot make a copy to annotate ({e})"
                ));
                return false;
            }
            let was = match &self.config.session_path {
                None => "the bundled demo is read-only".to_string(),
                Some(p) if is_the_bundled_demo(p) => {
                    format!("{} is the bundled demo, kept as shipped", file_label(p))
                }
                Some(p) => format!("{} cannot take a labels file", file_label(p)),
            };
            self.say(format!(
                "annotating a copy, {} ({was}); s saves its labels",
                to.display()
            ));
            self.config.session_path = Some(to);
            self.replay.copy_note = true;
        }
        let labels = self
            .player
            .as_ref()
            .map(|p| p.labels.clone())
            .unwrap_or_default();
        self.replay.undo.push(UndoStep { what, labels });
        if self.replay.undo.len() > UNDO_DEPTH {
            self.replay.undo.remove(0);
        }
        true
    }

    /// A status message for a label change, keeping the one-time word about the copy.
    fn say_label(&mut self, text: String) {
        if std::mem::take(&mut self.replay.copy_note) {
            if let Some((_, m)) = &self.message {
                let m = m.clone();
                self.say(format!("{text} · {m}"));
                return;
            }
        }
        self.say(text);
    }

    /// `m`: start a span at the playhead, or end it and add the label (refused when it would
    /// overlap a label already there: delete or shorten that one first).
    pub(crate) fn mark_span(&mut self) {
        let Some(p) = &self.player else {
            return;
        };
        let now = p.position_s;
        let Some(start) = self.replay.mark_start.take() else {
            self.replay.mark_start = Some(now);
            self.say(format!("span starts at {now:.2} s; mark again to end it"));
            return;
        };
        let (a, b) = if start <= now {
            (start, now)
        } else {
            (now, start)
        };
        if b - a < 0.05 {
            self.say("span too short (under 50 ms): not added");
            return;
        }
        if let Some(o) = p.labels.iter().find(|l| l.start_s < b && a < l.end_s) {
            let msg = format!(
                "{a:.2}–{b:.2} s overlaps the {} label at {:.2}–{:.2} s: refused (delete that label or mark outside it)",
                o.gesture.name(),
                o.start_s,
                o.end_s
            );
            self.say(msg);
            return;
        }
        let g = self.replay.gesture;
        if !self.begin_label_change(format!("added {} {a:.2}–{b:.2} s", g.name())) {
            return;
        }
        let Some(p) = &mut self.player else {
            return;
        };
        let label = Label {
            start_s: a,
            end_s: b,
            gesture: g,
            note: String::new(),
        };
        let at = p.labels.partition_point(|l| l.start_s <= a);
        p.labels.insert(at, label);
        self.replay.selected = Some(at);
        self.replay.dirty = true;
        self.say_label(format!(
            "label {} {a:.2}–{b:.2} s added (s saves, u undoes)",
            g.name()
        ));
    }

    /// `g`: the next gesture for new labels, and for the selected label (when no span is
    /// being marked).
    pub(crate) fn cycle_gesture(&mut self) {
        let next = Gesture::from_index((self.replay.gesture.index() + 1) % 6)
            .unwrap_or(Gesture::NoGesture);
        self.replay.gesture = next;
        let selected = self
            .replay
            .selected
            .filter(|_| self.replay.mark_start.is_none())
            .and_then(|i| Some((i, self.player.as_ref()?.labels.get(i)?.clone())));
        let Some((i, old)) = selected else {
            self.say(format!("new labels: {}", next.name()));
            return;
        };
        let what = format!(
            "label at {:.2} s {} → {}",
            old.start_s,
            old.gesture.name(),
            next.name()
        );
        if !self.begin_label_change(what.clone()) {
            return;
        }
        if let Some(l) = self.player.as_mut().and_then(|p| p.labels.get_mut(i)) {
            l.gesture = next;
            self.replay.dirty = true;
        }
        self.say_label(format!("{what} (u undoes)"));
    }

    /// Enter on the note field: the note becomes the selected label's.
    pub(crate) fn accept_note(&mut self) {
        let (Some(note), Some(i)) = (self.replay.note_input.take(), self.replay.selected) else {
            return;
        };
        let Some(old) = self.player.as_ref().and_then(|p| p.labels.get(i)).cloned() else {
            return;
        };
        if old.note == note {
            self.say("note not changed");
            return;
        }
        if !self.begin_label_change(format!("note of the label at {:.2} s", old.start_s)) {
            return;
        }
        if let Some(l) = self.player.as_mut().and_then(|p| p.labels.get_mut(i)) {
            l.note = note;
            self.replay.dirty = true;
        }
        self.say_label("note kept (s saves, u undoes)".into());
    }

    /// Delete: remove the selected label (u brings it back).
    pub(crate) fn delete_label(&mut self) {
        let Some(i) = self.replay.selected else {
            self.say("select a label first (up/down)");
            return;
        };
        let Some(l) = self.player.as_ref().and_then(|p| p.labels.get(i)).cloned() else {
            return;
        };
        let what = format!(
            "deleted label {} {:.2}–{:.2} s",
            l.gesture.name(),
            l.start_s,
            l.end_s
        );
        if !self.begin_label_change(what.clone()) {
            return;
        }
        if let Some(p) = self.player.as_mut() {
            p.labels.remove(i);
            self.replay.selected = if p.labels.is_empty() {
                None
            } else {
                Some(i.min(p.labels.len() - 1))
            };
            self.replay.dirty = true;
        }
        self.say_label(format!("{what} (u undoes)"));
    }

    /// `u` on Replay: undo the last label change.
    pub(crate) fn undo_label_change(&mut self) {
        let Some(step) = self.replay.undo.pop() else {
            self.say("nothing to undo");
            return;
        };
        if let Some(p) = self.player.as_mut() {
            p.labels = step.labels;
            let n = p.labels.len();
            self.replay.selected =
                self.replay
                    .selected
                    .filter(|&i| i < n)
                    .or(if n > 0 { Some(n - 1) } else { None });
            self.replay.dirty = true;
        }
        let left = self.replay.undo.len();
        self.say(format!("undone: {} ({left} more to undo)", step.what));
    }

    /// `s` on Replay: write the labels beside the session (a copy for the bundled demo).
    pub(crate) fn save_labels(&mut self) {
        let Some(path) = self.config.session_path.clone() else {
            self.say("nothing to save: the bundled demo is annotated as a copy from the first change (m marks a span)");
            return;
        };
        let labels = self
            .player
            .as_ref()
            .map(|p| p.labels.clone())
            .unwrap_or_default();
        let lp = labels_path(&path);
        match write_labels(&lp, &labels) {
            Ok(()) => {
                self.replay.dirty = false;
                let name = file_label(&lp);
                self.say(format!("saved {} label(s) to {name}", labels.len()));
            }
            Err(e) => self.say(format!("not saved: {e}")),
        }
    }

    /// Quit, unless labels are unsaved: then ask (y saves and quits, n quits without saving,
    /// Esc stays).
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
                self.save_labels();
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
