//! One atomic write for every file the program saves (sessions' labels, EPN exports, profiles,
//! their weights, evaluator responses): a temporary file beside the target, synced to disk,
//! renamed over the target, then the folder synced. A crash leaves the old file or the new
//! one, never half of one, and no temporary file is left behind by a failed write.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// A write that did not happen: the target file and what the OS said. The old file, if any, is
/// untouched.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct AtomicWriteError {
    /// The file that was to be written.
    pub path: PathBuf,
    /// What the OS (or the writer filling the temporary file) said.
    #[source]
    pub source: io::Error,
}

/// Writes `bytes` to `path` atomically (see the module's doc).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), AtomicWriteError> {
    write_atomically_with(path, |tmp| File::create(tmp)?.write_all(bytes))
}

/// Writes `path` atomically with `fill`, which creates and writes the temporary file at the
/// path it is given (for writers that open their own file, as candle's weights writer does).
/// The temporary file is `.<name>.tmp-<pid>` in the same folder, so the rename never crosses
/// file systems; it is removed when anything fails.
pub fn write_atomically_with(
    path: &Path,
    fill: impl FnOnce(&Path) -> io::Result<()>,
) -> Result<(), AtomicWriteError> {
    let fail = |source| AtomicWriteError {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| {
        fail(io::Error::new(
            io::ErrorKind::InvalidInput,
            "has no file name",
        ))
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = fill(&tmp)
        .and_then(|()| File::open(&tmp)?.sync_all())
        .and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(fail(e));
    }
    sync_dir(dir);
    Ok(())
}

/// Syncs a folder's entries (the rename) to disk where the platform can: best effort, since
/// some file systems refuse to sync a folder and the file is in place either way.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .expect("folder")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().expect("folder");
        let path = dir.path().join("labels.json");
        write_atomically(&path, b"old").expect("first");
        write_atomically(&path, b"new").expect("second");
        assert_eq!(std::fs::read(&path).expect("read"), b"new");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_removes_its_temporary_and_names_the_path() {
        let dir = tempfile::tempdir().expect("folder");
        let path = dir.path().join("profile.toml");
        write_atomically(&path, b"old").expect("first");
        let e = write_atomically_with(&path, |tmp| {
            File::create(tmp)?.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .expect_err("fails");
        assert_eq!(e.path, path);
        assert!(e.to_string().contains("profile.toml: disk full"), "{e}");
        assert_eq!(std::fs::read(&path).expect("read"), b"old");
        assert!(leftovers(dir.path()).is_empty());
        // A folder that does not exist: nothing written, the path named.
        let missing = dir.path().join("no-such-folder").join("x.json");
        let e = write_atomically(&missing, b"x").expect_err("no folder");
        assert!(e.to_string().starts_with(&missing.display().to_string()));
    }
}
