//! Annotating keeps the user's work: the bundled demo (or a session beside which no labels
//! file can be written) is annotated as a copy under the sessions folder from the first mark,
//! the copy written with the first save (quitting without saving leaves none behind),
//! every label change can be undone, a span may not overlap a label, and quitting with unsaved
//! labels asks first.

mod common;

use common::{key, message};
use myopilot::console::setup::{build, ConsoleOptions, SourceSpec, DEMO_SESSION};
use myopilot::console::App;
use myopilot::session::{labels_path, read_labels, Label};
use std::path::{Path, PathBuf};

fn console(source: SourceSpec, scratch: &Path) -> App {
    let mut options = ConsoleOptions::demo().scripted();
    options.source = source;
    options.sessions_dir = scratch.join("sessions");
    options.profiles_dir = scratch.join("profiles");
    let mut app = build(&options).expect("console");
    key(&mut app, "3");
    app
}

fn labels(app: &App) -> Vec<Label> {
    app.player().expect("player").labels.clone()
}

/// Mark a span `from_s`..`to_s` with the playhead, as `m` … `m` does.
fn mark(app: &mut App, from_s: f64, to_s: f64) {
    if !app.player().expect("player").paused() {
        app.flight.toggle_pause();
    }
    app.flight.seek(from_s);
    key(app, "m");
    app.flight.seek(to_s);
    key(app, "m");
}

/// A free stretch between two labels of the demo.
fn gap(app: &App) -> (f64, f64) {
    let l = labels(app);
    let w = l
        .windows(2)
        .find(|w| w[1].start_s - w[0].end_s > 0.5)
        .expect("the demo has gaps between its labels");
    (w[0].end_s + 0.1, w[1].start_s - 0.1)
}

#[test]
fn the_bundled_demo_is_annotated_as_a_copy_from_the_first_mark() {
    let scratch = common::tmpdir("annotate-demo");
    let mut app = console(SourceSpec::Demo, &scratch);
    assert!(
        app.config.session_path.is_none(),
        "the bundled demo has no file"
    );
    let before = labels(&app).len();
    let (a, b) = gap(&app);
    mark(&mut app, a, b);
    assert_eq!(labels(&app).len(), before + 1, "{}", message(&app));
    assert!(
        message(&app).contains("annotating a copy"),
        "{}",
        message(&app)
    );
    assert!(
        app.config.session_path.is_none(),
        "the copy is written with the first save"
    );
    // Said once: the next change does not say it again.
    key(&mut app, "g");
    assert!(
        !message(&app).contains("annotating a copy"),
        "{}",
        message(&app)
    );
    key(&mut app, "s");
    let copy = app.config.session_path.clone().expect("annotating a copy");
    assert!(
        copy.starts_with(scratch.join("sessions")),
        "{}",
        copy.display()
    );
    assert_eq!(std::fs::read(&copy).expect("the copy"), DEMO_SESSION);
    let saved = read_labels(&labels_path(&copy)).expect("labels saved beside the copy");
    assert_eq!(saved.len(), before + 1);
    assert!(message(&app).contains("saved"), "{}", message(&app));
}

#[test]
fn a_session_whose_folder_cannot_take_labels_is_annotated_as_a_copy() {
    use std::os::unix::fs::PermissionsExt;
    let scratch = common::tmpdir("annotate-readonly");
    let ro = scratch.join("read-only");
    std::fs::create_dir_all(&ro).expect("dir");
    let session: PathBuf = ro.join("mine.jsonl");
    std::fs::write(&session, DEMO_SESSION).expect("session");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).expect("chmod");
    let mut app = console(
        SourceSpec::Replay {
            path: session.clone(),
            speed: 1.0,
        },
        &scratch,
    );
    mark(&mut app, 1.0, 1.5);
    let said = message(&app);
    key(&mut app, "s");
    let copy = app.config.session_path.clone().expect("a session");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).expect("chmod back");
    assert_ne!(copy, session, "{}", message(&app));
    assert!(copy.starts_with(scratch.join("sessions")));
    assert!(said.contains("cannot take a labels file"), "{said}");
}

#[test]
fn overlapping_spans_are_refused_and_every_change_undoes() {
    let scratch = common::tmpdir("annotate-undo");
    let mut app = console(SourceSpec::Demo, &scratch);
    let original = labels(&app);
    let first = original[0].clone();
    // Over the first label: refused, nothing changes.
    mark(&mut app, first.start_s - 0.2, first.start_s + 0.2);
    assert_eq!(labels(&app), original);
    assert!(message(&app).contains("overlaps"), "{}", message(&app));
    // Delete, retag, add: each undoes, newest first, back to the labels as loaded.
    key(&mut app, "down");
    key(&mut app, "delete");
    assert_eq!(labels(&app).len(), original.len() - 1);
    key(&mut app, "g");
    let (a, b) = gap(&app);
    mark(&mut app, a, b);
    assert_eq!(labels(&app).len(), original.len());
    for _ in 0..3 {
        key(&mut app, "u");
    }
    assert_eq!(labels(&app), original, "{}", message(&app));
    key(&mut app, "u");
    assert!(
        message(&app).contains("nothing to undo"),
        "{}",
        message(&app)
    );
}

#[test]
fn quitting_with_unsaved_labels_asks() {
    let scratch = common::tmpdir("annotate-quit");
    let mut app = console(SourceSpec::Demo, &scratch);
    let (a, b) = gap(&app);
    mark(&mut app, a, b);
    key(&mut app, "q");
    assert!(!app.quit, "q with unsaved labels must ask");
    assert!(message(&app).contains("not saved"), "{}", message(&app));
    key(&mut app, "esc");
    assert!(!app.quit);
    key(&mut app, "q");
    key(&mut app, "y");
    assert!(app.quit, "{}", message(&app));
    let copy = app.config.session_path.clone().expect("copy");
    let saved = read_labels(&labels_path(&copy)).expect("saved on the way out");
    assert_eq!(saved.len(), labels(&app).len());

    let scratch = common::tmpdir("annotate-quit-n");
    let mut app = console(SourceSpec::Demo, &scratch);
    let (a, b) = gap(&app);
    mark(&mut app, a, b);
    key(&mut app, "q");
    key(&mut app, "n");
    assert!(app.quit, "n quits without saving");
    // Nothing was written: no copy of the demo is left behind for the next run to number.
    let left: Vec<_> = std::fs::read_dir(scratch.join("sessions"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");

    // Nothing unsaved: q quits at once.
    let scratch = common::tmpdir("annotate-quit-clean");
    let mut app = console(SourceSpec::Demo, &scratch);
    key(&mut app, "q");
    assert!(app.quit);
}

#[test]
fn the_shipped_demo_file_is_annotated_as_a_copy_and_listed_once() {
    let scratch = common::tmpdir("annotate-shipped");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/demo-12345.jsonl");
    let before = std::fs::read(labels_path(&shipped)).expect("the shipped labels");
    let mut app = console(
        SourceSpec::Replay {
            path: shipped.clone(),
            speed: 1.0,
        },
        &scratch,
    );
    let (a, b) = gap(&app);
    mark(&mut app, a, b);
    assert!(
        message(&app).contains("kept as shipped"),
        "{}",
        message(&app)
    );
    key(&mut app, "s");
    let copy = app.config.session_path.clone().expect("a session");
    assert_ne!(copy, shipped, "{}", message(&app));
    assert_eq!(
        std::fs::read(labels_path(&shipped)).expect("labels"),
        before,
        "the shipped labels are unchanged"
    );
    assert!(myopilot::console::files::is_the_bundled_demo(&shipped));
}

#[test]
fn retagging_after_an_undo_goes_to_the_next_gesture_and_the_copy_is_named_as_it() {
    let scratch = common::tmpdir("annotate-retag");
    let mut app = console(SourceSpec::Demo, &scratch);
    key(&mut app, "down");
    let i = app.replay.selected.expect("a label selected");
    let first = labels(&app)[i].gesture;
    let next = |g: myopilot::gesture::Gesture| {
        myopilot::gesture::Gesture::from_index((g.index() + 1) % 6).expect("a gesture")
    };
    key(&mut app, "g");
    assert_eq!(labels(&app)[i].gesture, next(first), "{}", message(&app));
    key(&mut app, "u");
    assert_eq!(labels(&app)[i].gesture, first, "undone");
    // The label goes on from its own gesture, not from the one the undone retag left.
    key(&mut app, "g");
    assert_eq!(labels(&app)[i].gesture, next(first), "{}", message(&app));
    // Saved: the replay is the copy, and its name says so.
    key(&mut app, "s");
    let name = app.player().expect("player").name.clone();
    assert!(!name.contains("(bundled)"), "{name}");
    assert!(name.starts_with("demo-12345"), "{name}");
}
