//! Subcommands of the `myopilot` binary, one module per area (parsing lives beside each).

pub mod adapt;
pub mod console;
pub mod myo;
pub mod platform;

use anyhow::Result;
use std::path::PathBuf;

/// Runs `work` on every file with `jobs` threads (each file on one thread, taken in order as
/// threads free up) and returns the results in file order; the first error, in file order,
/// is the answer. Used by `eval --train-each` and its adaptation experiments.
pub fn for_each_file<T: Send>(
    files: &[PathBuf],
    jobs: usize,
    work: impl Fn(&PathBuf) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<(usize, Result<T>)>> = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(path) = files.get(i) else { break };
                let r = work(path);
                if let Ok(mut v) = results.lock() {
                    v.push((i, r));
                }
            });
        }
    });
    let mut results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker thread panicked"))?;
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}
