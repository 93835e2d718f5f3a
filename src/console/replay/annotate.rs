//! Annotating a replayed session without losing work: labels (spans with a gesture and a note)
//! are edited in memory, every change can be undone, a new span may not overlap an old one,
//! and a session that cannot take a labels file beside it (the bundled demo, a read-only
//! folder) is annotated as a copy under the sessions folder from the first change. Quitting
//! with unsaved labels asks first (the App's quit question reads [`Replay::dirty`]).

use super::{Ctx, Replay};
use crate::console::effect::Effect;
use crate::console::files::{file_label, is_the_bundled_demo};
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

/// The first free name among `dir/STEM.EXT`, `dir/STEM-2.EXT`, `dir/STEM-3.EXT`, …, by
/// `taken` (whether a name is in use), so nothing already there is written over.
fn first_free(dir: &Path, stem: &str, ext: &str, taken: impl Fn(&Path) -> bool) -> PathBuf {
    std::iter::once(dir.join(format!("{stem}.{ext}")))
        .chain((2u32..).map(|n| dir.join(format!("{stem}-{n}.{ext}"))))
        .find(|p| !taken(p))
        .unwrap_or_else(|| dir.join(format!("{stem}.{ext}")))
}

/// A free name for `stem` in `dir`: `stem.jsonl`, else `stem-2.jsonl`, `stem-3.jsonl`, …
/// (neither the session nor its labels file there).
fn free_session_path(dir: &Path, stem: &str) -> PathBuf {
    first_free(dir, stem, "jsonl", |p| {
        p.exists() || labels_path(p).exists()
    })
}

/// A file as its folder's name and its own ("sessions/demo-12345.jsonl"): where to find it,
/// without the whole path (a scratch folder's in scripts).
fn in_its_folder(path: &Path) -> String {
    match path.parent().and_then(|d| d.file_name()) {
        Some(d) => format!("{}/{}", d.to_string_lossy(), file_label(path)),
        None => file_label(path),
    }
}

/// A free name for an export at `first` (`STEM.epn.json`): itself, else `STEM-2.epn.json`,
/// `STEM-3.epn.json`, …, so an earlier export (perhaps edited, perhaps tracked) is kept.
fn free_export_path(first: &Path) -> PathBuf {
    let name = first
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".epn.json").unwrap_or(&name);
    let dir = first.parent().unwrap_or(Path::new(""));
    first_free(dir, stem, "epn.json", Path::exists)
}

/// A copy of the session to annotate, written with the first save.
#[derive(Debug, Clone, PartialEq)]
pub struct PendingCopy {
    /// The copy's name before `.jsonl` (a free name is taken when it is written).
    pub stem: String,
    /// The session copied (None: the bundled demo's bytes).
    pub from: Option<PathBuf>,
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

fn say(out: &mut Vec<Effect>, text: impl Into<String>) {
    out.push(Effect::Say(text.into()));
}

impl Replay {
    /// Before a change to the labels: make sure they can be saved (else switch to a copy of
    /// the session under the sessions folder, said once) and keep the labels for undo.
    /// False (and said why) when no copy could be made: then nothing changes.
    fn begin_label_change(
        &mut self,
        what: String,
        ctx: &mut Ctx<'_>,
        out: &mut Vec<Effect>,
    ) -> bool {
        let Some(player) = ctx.player.as_deref() else {
            return false;
        };
        // The bundled demo (compiled in, or the repository's copy of it) is never changed in
        // place; nor is a session whose folder cannot take a labels file.
        let needs_copy = match ctx.session_path.as_deref() {
            None => true,
            Some(p) => !labels_writable(p) || is_the_bundled_demo(p),
        };
        if needs_copy && self.pending_copy.is_none() {
            // The copy is written with the first save, not now: edits quit unsaved leave no
            // stray copies in the sessions folder.
            let stem = player
                .name
                .split_whitespace()
                .next()
                .unwrap_or("session")
                .trim_end_matches(".jsonl")
                .to_string();
            let to = free_session_path(ctx.sessions_dir, &stem);
            let was = match ctx.session_path.as_deref() {
                None => "the bundled demo is read-only".to_string(),
                Some(p) if is_the_bundled_demo(p) => {
                    format!("{} is the bundled demo, kept as shipped", file_label(p))
                }
                Some(p) => format!("{} cannot take a labels file", file_label(p)),
            };
            let note = format!(
                "annotating a copy, {} ({was}); s writes it with its labels",
                in_its_folder(&to)
            );
            say(out, note.clone());
            self.pending_copy = Some(PendingCopy {
                stem,
                from: ctx.session_path.clone(),
            });
            self.copy_note = Some(note);
        }
        let labels = player.labels.clone();
        if self.undo.len() < self.saved_depth {
            self.saved_lost = true;
        }
        self.undo.push(UndoStep { what, labels });
        if self.undo.len() > UNDO_DEPTH {
            self.undo.remove(0);
            match self.saved_depth.checked_sub(1) {
                Some(d) => self.saved_depth = d,
                None => self.saved_lost = true,
            }
        }
        true
    }

    /// A status message for a label change, keeping the one-time word about the copy.
    fn say_label(&mut self, text: String, out: &mut Vec<Effect>) {
        match self.copy_note.take() {
            Some(m) => say(out, format!("{text} · {m}")),
            None => say(out, text),
        }
    }

    /// `m`: start a span at the playhead, or end it and add the label (refused when it would
    /// overlap a label already there: delete or shorten that one first).
    pub(super) fn mark_span(&mut self, mut ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let Some(p) = ctx.player.as_deref() else {
            return;
        };
        let now = p.position_s();
        let Some(start) = self.mark_start.take() else {
            self.mark_start = Some(now);
            say(
                out,
                format!("span starts at {now:.2} s; mark again to end it"),
            );
            return;
        };
        let (a, b) = if start <= now {
            (start, now)
        } else {
            (now, start)
        };
        if b - a < 0.05 {
            say(out, "span too short (under 50 ms): not added");
            return;
        }
        if let Some(o) = p.labels.iter().find(|l| l.start_s < b && a < l.end_s) {
            let msg = format!(
                "{a:.2}–{b:.2} s overlaps the {} label at {:.2}–{:.2} s: refused (delete that label or mark outside it)",
                o.gesture.label(),
                o.start_s,
                o.end_s
            );
            say(out, msg);
            return;
        }
        let g = self.gesture;
        if !self.begin_label_change(
            format!("added {} {a:.2}–{b:.2} s", g.label()),
            &mut ctx,
            out,
        ) {
            return;
        }
        let Some(p) = ctx.player else {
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
        self.selected = Some(at);
        self.dirty = true;
        self.say_label(
            format!(
                "label {} {a:.2}–{b:.2} s added (s saves, u undoes)",
                g.label()
            ),
            out,
        );
    }

    /// `g`: the next gesture for new labels, and for the selected label (when no span is
    /// being marked).
    pub(super) fn cycle_gesture(&mut self, mut ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let selected = self
            .selected
            .filter(|_| self.mark_start.is_none())
            .and_then(|i| Some((i, ctx.player.as_deref()?.labels.get(i)?.clone())));
        // A selected label turns to the gesture after its own (an undo may have put it back
        // behind the one for new labels); otherwise the one for new labels moves on.
        let from = selected.as_ref().map_or(self.gesture, |(_, l)| l.gesture);
        let next = Gesture::from_index((from.index() + 1) % 6).unwrap_or(Gesture::NoGesture);
        self.gesture = next;
        let Some((i, old)) = selected else {
            say(
                out,
                format!(
                    "g: labels marked from now are {} ({})",
                    next.label(),
                    if self.mark_start.is_some() {
                        "the span being marked too"
                    } else {
                        "no label selected to retag: ↑/↓ selects one"
                    }
                ),
            );
            return;
        };
        let what = format!(
            "label at {:.2} s {} → {}",
            old.start_s,
            old.gesture.label(),
            next.label()
        );
        if !self.begin_label_change(what.clone(), &mut ctx, out) {
            return;
        }
        if let Some(l) = ctx.player.and_then(|p| p.labels.get_mut(i)) {
            l.gesture = next;
            self.dirty = true;
        }
        self.say_label(format!("{what} (u undoes)"), out);
    }

    /// Enter on the note field: the note becomes the selected label's.
    pub(super) fn accept_note(&mut self, mut ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let (Some(note), Some(i)) = (self.note_input.take(), self.selected) else {
            return;
        };
        let Some(old) = ctx.player.as_deref().and_then(|p| p.labels.get(i)).cloned() else {
            return;
        };
        if old.note == note {
            say(out, "note not changed");
            return;
        }
        if !self.begin_label_change(
            format!("note of the label at {:.2} s", old.start_s),
            &mut ctx,
            out,
        ) {
            return;
        }
        if let Some(l) = ctx.player.and_then(|p| p.labels.get_mut(i)) {
            l.note = note;
            self.dirty = true;
        }
        self.say_label("note kept (s saves, u undoes)".into(), out);
    }

    /// Delete: remove the selected label (u brings it back).
    pub(super) fn delete_label(&mut self, mut ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let Some(i) = self.selected else {
            say(out, "select a label first (up/down)");
            return;
        };
        let Some(l) = ctx.player.as_deref().and_then(|p| p.labels.get(i)).cloned() else {
            return;
        };
        let what = format!(
            "deleted label {} {:.2}–{:.2} s",
            l.gesture.label(),
            l.start_s,
            l.end_s
        );
        if !self.begin_label_change(what.clone(), &mut ctx, out) {
            return;
        }
        if let Some(p) = ctx.player {
            p.labels.remove(i);
            self.selected = if p.labels.is_empty() {
                None
            } else {
                Some(i.min(p.labels.len() - 1))
            };
            self.dirty = true;
        }
        self.say_label(format!("{what} (u undoes)"), out);
    }

    /// `u` on Replay: undo the last label change.
    pub(super) fn undo_label_change(&mut self, ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let Some(step) = self.undo.pop() else {
            say(out, "nothing to undo");
            return;
        };
        if let Some(p) = ctx.player {
            p.labels = step.labels;
            let n = p.labels.len();
            self.selected =
                self.selected
                    .filter(|&i| i < n)
                    .or(if n > 0 { Some(n - 1) } else { None });
            // Back where the labels were saved (or loaded): nothing left to lose.
            self.dirty = self.saved_lost || self.undo.len() != self.saved_depth;
        }
        let left = self.undo.len();
        say(out, format!("undone: {} ({left} more to undo)", step.what));
    }

    /// Write the copy the labels go with (the first save after a change to a session that
    /// cannot take them); the session path becomes the copy's. False (and said why) when it
    /// cannot be written.
    fn write_pending_copy(&mut self, ctx: &mut Ctx<'_>, out: &mut Vec<Effect>) -> bool {
        let Some(pending) = self.pending_copy.as_ref() else {
            return true;
        };
        let dir = ctx.sessions_dir;
        let to = free_session_path(dir, &pending.stem);
        let copied = std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))
            .and_then(|_| match pending.from.as_deref() {
                Some(from) => std::fs::read(from)
                    .map_err(|e| format!("{}: {e}", from.display()))
                    .and_then(|bytes| write_atomically(&to, &bytes).map_err(|e| e.to_string())),
                None => write_atomically(&to, ctx.demo_session).map_err(|e| e.to_string()),
            });
        match copied {
            Ok(()) => {
                // The replay is the copy from now on: its name says so.
                if let Some(p) = ctx.player.as_deref_mut() {
                    p.name = crate::console::files::file_label(&to);
                }
                *ctx.session_path = Some(to);
                self.pending_copy = None;
                true
            }
            Err(e) => {
                say(
                    out,
                    format!("not saved: cannot write the copy to annotate ({e})"),
                );
                false
            }
        }
    }

    /// `s` on Replay: write the labels beside the session (with the first save after a change
    /// to the bundled demo, its copy first).
    pub(super) fn save_labels(&mut self, mut ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        if !self.write_pending_copy(&mut ctx, out) {
            return;
        }
        let Some(path) = ctx.session_path.clone() else {
            say(out, "nothing to save: the bundled demo is annotated as a copy from the first change (m marks a span)");
            return;
        };
        let labels = ctx
            .player
            .as_deref()
            .map(|p| p.labels.clone())
            .unwrap_or_default();
        let lp = labels_path(&path);
        match write_labels(&lp, &labels) {
            Ok(()) => {
                self.dirty = false;
                self.saved_depth = self.undo.len();
                self.saved_lost = false;
                let name = file_label(&lp);
                say(out, format!("saved {} label(s) to {name}", labels.len()));
            }
            Err(e) => say(out, format!("not saved: {e}")),
        }
    }

    /// `x` on Replay: save the labels when changed, then export the labelled spans as EPN
    /// JSON beside the session, under a free name (an earlier export is never overwritten),
    /// and say both in one line.
    pub(super) fn export_labels(&mut self, ctx: Ctx<'_>, out: &mut Vec<Effect>) {
        let mut path = ctx.session_path.clone();
        let mut saved = None;
        if self.dirty || self.pending_copy.is_some() {
            let Ctx {
                player,
                session_path,
                sessions_dir,
                demo_session,
            } = ctx;
            let mut saved_to = session_path.clone();
            // The save's own words go into the export's line (its other effects pass on).
            let mut save_fx = Vec::new();
            self.save_labels(
                Ctx {
                    player,
                    session_path: &mut saved_to,
                    sessions_dir,
                    demo_session,
                },
                &mut save_fx,
            );
            *session_path = saved_to.clone();
            path = saved_to;
            if self.dirty {
                out.extend(save_fx);
                return;
            }
            for e in save_fx {
                match e {
                    Effect::Say(t) => saved = Some(t),
                    other => out.push(other),
                }
            }
        }
        let Some(path) = path else {
            say(
                out,
                "the bundled demo cannot be exported: replay a session file",
            );
            return;
        };
        let first = path.with_extension("epn.json");
        let target = free_export_path(&first);
        let kept = if target != first {
            format!(" ({} kept)", file_label(&first))
        } else {
            String::new()
        };
        let saved = saved.map(|t| format!("{t}; ")).unwrap_or_default();
        match crate::session::export_epn(std::slice::from_ref(&path), &target, None) {
            Ok(n) => {
                // The folder too: the export is a file to find and train on.
                let name = in_its_folder(&target);
                say(
                    out,
                    format!("{saved}exported {n} sample(s) as EPN JSON to {name}{kept}"),
                )
            }
            Err(e) => say(out, format!("{saved}not exported: {e}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_export_never_overwrites_an_earlier_one() {
        let dir = tempfile::tempdir().unwrap();
        let first = dir.path().join("s.epn.json");
        assert_eq!(free_export_path(&first), first);
        std::fs::write(&first, "kept").unwrap();
        let second = free_export_path(&first);
        assert_eq!(second, dir.path().join("s-2.epn.json"));
        std::fs::write(&second, "kept too").unwrap();
        assert_eq!(free_export_path(&first), dir.path().join("s-3.epn.json"));
    }
}
