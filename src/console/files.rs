//! File names as the console shows them, and the repository's shipped demo session (kept as
//! shipped: annotated as a copy, listed once by the session picker).

use std::path::Path;

/// A file's name for a status message (the folder is left out so messages stay short).
pub fn file_label(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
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
