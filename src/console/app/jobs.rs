//! Slow work off the console's loop, all reporting through one channel owned by the [`App`]
//! ([`App::jobs`]): loading a session or a profile picked in a picker, stopping the live armband
//! (its driver takes up to 3 s to let go) and scanning for armbands (the App's own jobs), and
//! the components' workers — a calibration's training (with its epochs as progress), a
//! recalibration, a feedback update — which a component hands over as an
//! [`Effect::Start`](crate::console::effect::Effect::Start). `advance` drains the channel once
//! per tick (`try_recv`, never blocking) and routes each result: the App's own to
//! `finish_job`, a component's to that component's handler, whose effects the App applies. So
//! the screen keeps drawing and the watchdog keeps running while a job works.
//!
//! Rules:
//! - The interlock runs when the operator makes the pick (the intent to change what drives the
//!   platform), before the job starts; the platform stays disarmed on the old source or profile
//!   until the result arrives, and the interlock runs again then (a platform armed while the job
//!   worked is disarmed before the new source or model takes over).
//! - A failed job says why on the status line and leaves the old source or profile in place,
//!   still disarmed: re-arming is the operator's arm key.
//! - One job of each kind at a time: a second pick of the same kind while one runs is refused
//!   with "still loading …" (the picker stays open, so the operator picks again once it is done).
//! - A component's result carries its job's [`JobId`]: the component takes it only while it
//!   waits for that job (a calibration still on its Training phase, a feedback update not
//!   forgotten since), so a result of an abandoned or superseded job is ignored.
//! - In scripted runs (`ConsoleConfig::deterministic`: scripts and tests) a job runs inline and its
//!   results are applied at once, so screens are reproducible and read as before.

use super::interlock::Change;
use super::App;
pub use crate::console::job_result::{JobId, JobKind, JobResult, ScanReport, VersionFor, Worker};
use crate::runtime::source::Player;
use crate::runtime::LivePipeline;
use std::path::PathBuf;
use std::sync::mpsc;

/// A job in flight, as the console's loop remembers it.
#[derive(Debug, Clone)]
pub struct Running {
    /// What it does.
    pub kind: JobKind,
    /// What the status line says while it runs, e.g. "loading demo-12345.jsonl".
    pub what: String,
    /// The picked entry's label, for the message when it is done.
    pub label: String,
    /// Console time when it started, seconds (the status line's spinner turns on it).
    pub started_s: f64,
    /// The interlock's word from the pick, said again with the result.
    pub(crate) note: Option<String>,
    /// An armband to connect to (MAC or system id, its label) once the old one is released.
    pub(crate) then_connect: Option<(String, String)>,
}

impl Running {
    /// A job of `kind`, named `what` on the status line, for the picked entry `label`, started
    /// at console time `started_s`.
    pub fn new(kind: JobKind, what: impl Into<String>, label: &str, started_s: f64) -> Running {
        Running {
            kind,
            what: what.into(),
            label: label.to_string(),
            started_s,
            note: None,
            then_connect: None,
        }
    }
}

/// The console's jobs: the one channel every worker reports on, and what is in flight.
pub struct Jobs {
    tx: mpsc::Sender<JobResult>,
    rx: mpsc::Receiver<JobResult>,
    running: Vec<Running>,
}

impl Default for Jobs {
    fn default() -> Jobs {
        Jobs::new()
    }
}

impl Jobs {
    /// No job in flight.
    pub fn new() -> Jobs {
        let (tx, rx) = mpsc::channel();
        Jobs {
            tx,
            rx,
            running: Vec::new(),
        }
    }

    /// The jobs in flight, oldest first.
    pub fn running(&self) -> &[Running] {
        &self.running
    }

    /// The job of `kind` in flight, if one is.
    pub fn get(&self, kind: JobKind) -> Option<&Running> {
        self.running.iter().find(|r| r.kind == kind)
    }

    /// True while any job runs.
    pub fn busy(&self) -> bool {
        !self.running.is_empty()
    }

    /// A sender on the jobs' channel, for results produced elsewhere (tests hand results in
    /// this way). A result whose kind is not in flight is applied all the same.
    pub fn sender(&self) -> mpsc::Sender<JobResult> {
        self.tx.clone()
    }

    /// Runs `work` on a worker thread named after the job; its result (or
    /// [`JobResult::Panicked`]) comes back on the channel. Err: the thread could not start.
    pub(crate) fn spawn(
        &mut self,
        job: Running,
        work: impl FnOnce() -> JobResult + Send + 'static,
    ) -> Result<(), String> {
        let kind = job.kind;
        self.spawn_thread(kind, move |_| work(), JobResult::Panicked(kind))?;
        self.running.push(job);
        Ok(())
    }

    /// Runs a component's worker on a thread: its progress and its result (or its `failed`
    /// result, when it panics) come back on the channel. The status line's spinner is for the
    /// App's own jobs only (a component shows its own progress). Err: the thread could not
    /// start.
    pub(crate) fn spawn_worker(&self, worker: Worker) -> Result<(), String> {
        let Worker { kind, work, failed } = worker;
        self.spawn_thread(kind, work, failed)
    }

    fn spawn_thread(
        &self,
        kind: JobKind,
        work: impl FnOnce(&mpsc::Sender<JobResult>) -> JobResult + Send + 'static,
        failed: JobResult,
    ) -> Result<(), String> {
        let tx = self.tx.clone();
        std::thread::Builder::new()
            .name(format!("job-{kind:?}").to_lowercase())
            .spawn(move || {
                let result = run_caught(kind, || work(&tx), failed);
                let _ = tx.send(result);
            })
            .map(drop)
            .map_err(|e| e.to_string())
    }

    /// Waits (up to `timeout`) until no job of `kind` is in flight, dropping the results that
    /// arrive meanwhile: for leaving, where the armband's release must finish before the
    /// process ends. True when none is left.
    pub fn wait_for(&mut self, kind: JobKind, timeout: std::time::Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while self.get(kind).is_some() {
            let left = end.saturating_duration_since(std::time::Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(r) => {
                    let k = r.kind();
                    if let Some(i) = self.running.iter().position(|j| j.kind == k) {
                        self.running.remove(i);
                    }
                }
                Err(_) => return false,
            }
        }
        true
    }

    /// The next result that has arrived (never waits), with the job it finishes (None when no
    /// job of its kind was in flight).
    pub(crate) fn try_next(&mut self) -> Option<(Option<Running>, JobResult)> {
        let result = self.rx.try_recv().ok()?;
        let kind = result.kind();
        let job = self
            .running
            .iter()
            .position(|r| r.kind == kind)
            .map(|i| self.running.remove(i));
        Some((job, result))
    }
}

/// An error's words on one line (the status line has one): its lines joined, blanks dropped.
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Drops `value` on a thread of its own (freeing a big replay takes milliseconds the loop
/// does not have); inline when no thread can start.
pub(crate) fn drop_elsewhere<T: Send + 'static>(value: T) {
    let _ = std::thread::Builder::new()
        .name("job-drop".into())
        .spawn(move || drop(value));
}

/// `work`, with a panic turned into `failed` (logged).
fn run_caught(kind: JobKind, work: impl FnOnce() -> JobResult, failed: JobResult) -> JobResult {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)) {
        Ok(r) => r,
        Err(_) => {
            tracing::error!("job {kind:?} panicked");
            failed
        }
    }
}

/// Loads a profile (`spec`: a folder, None: the bundled demo) and builds its pipeline.
pub fn load_profile_job(spec: Option<String>, profiles_dir: PathBuf) -> JobResult {
    JobResult::Profile(
        crate::console::bundled::load_profile(&spec, &profiles_dir)
            .map_err(|e| e.to_string())
            .and_then(|(name, prof)| {
                LivePipeline::new(prof)
                    .map(|pl| (name, Box::new(pl)))
                    .map_err(|e| e.to_string())
            }),
    )
}

/// Reads a session file (None: the bundled demo) and its labels into a replay named `label`.
pub fn load_session_job(file: Option<PathBuf>, label: String) -> JobResult {
    JobResult::Session(match file {
        Some(f) => crate::session::read_session(&f)
            .map_err(|e| e.to_string())
            .and_then(|s| {
                let lp = crate::session::labels_path(&f);
                let labels = if lp.is_file() {
                    crate::session::read_labels(&lp).map_err(|e| e.to_string())?
                } else {
                    Vec::new()
                };
                Ok((Box::new(Player::new(&label, &s, labels)), Some(f)))
            }),
        None => crate::console::bundled::demo_player()
            .map(|p| (Box::new(p), None))
            .map_err(|e| e.to_string()),
    })
}

/// Stops `live` (waits for its driver, up to 3 s) and, when `need_fallback`, reads the bundled
/// demo to replay instead.
pub fn stop_armband_job(mut live: crate::myo::LiveArmband, need_fallback: bool) -> JobResult {
    live.stop();
    drop(live);
    let fallback = if need_fallback {
        crate::console::bundled::demo_player().ok().map(Box::new)
    } else {
        None
    };
    JobResult::ArmbandStopped { fallback }
}

impl App {
    /// Starts `work` as `job`: on a worker thread, or inline and applied at once in scripted
    /// runs (so their screens are reproducible). Says so on the status line.
    pub(crate) fn start_job(
        &mut self,
        mut job: Running,
        work: impl FnOnce() -> JobResult + Send + 'static,
    ) {
        if self.config.deterministic {
            let result = run_caught(job.kind, work, JobResult::Panicked(job.kind));
            self.finish_job(Some(job), result);
            return;
        }
        // The interlock's word (from the pick) goes with the "loading" line now and with the
        // result's line later.
        job.note = self.interlock_note.clone();
        let what = job.what.clone();
        match self.jobs.spawn(job, work) {
            Ok(()) => self.say(format!("{what} …")),
            Err(e) => self.say(format!("cannot start {what}: {e}")),
        }
    }

    /// Runs a component's worker (an [`Effect::Start`](crate::console::effect::Effect::Start)):
    /// on a thread, or inline in scripted runs, its progress and result then routed at once
    /// (in the order the worker sent them), as a threaded worker's are by the next tick.
    pub(crate) fn start_worker(&mut self, worker: Worker) {
        if self.config.deterministic {
            let Worker { kind, work, failed } = worker;
            // Its progress gathered apart and routed at once: results already waiting on the
            // App's channel keep their turn (the next tick).
            let (tx, rx) = mpsc::channel();
            let result = run_caught(kind, || work(&tx), failed);
            drop(tx);
            for progress in rx.try_iter() {
                self.route_result(None, progress);
            }
            self.route_result(None, result);
            return;
        }
        let kind = worker.kind;
        if let Err(e) = self.jobs.spawn_worker(worker) {
            self.say(format!("cannot start the {kind:?} worker: {e}"));
        }
    }

    /// Applies every job result that has arrived (called by `advance` once per tick; never
    /// waits).
    pub(crate) fn poll_jobs(&mut self) {
        while let Some((job, result)) = self.jobs.try_next() {
            self.route_result(job, result);
        }
    }

    /// One result to where it belongs: a component's to that component's handler (whose
    /// effects are applied), the App's own to [`App::finish_job`].
    fn route_result(&mut self, job: Option<Running>, result: JobResult) {
        match result {
            r @ (JobResult::TrainingProgress { .. }
            | JobResult::TrainingDone { .. }
            | JobResult::RecalibrationDone { .. }) => self.calibration_result(r),
            JobResult::FeedbackLearned { job, result } => self.feedback_learned(job, result),
            JobResult::ModelVersion {
                job,
                from: VersionFor::Adapt,
                outcome,
            } => self.model_version_done(job, outcome),
            r @ (JobResult::ModelVersion {
                from: VersionFor::Calibration,
                ..
            }
            | JobResult::ProfileWritten { .. }) => self.calibration_result(r),
            r => self.finish_job(job, r),
        }
    }

    /// A job's result reaches the console: the new profile or source takes over (the interlock
    /// again first: a platform armed meanwhile is disarmed now), or the old stays and the
    /// status line says why.
    fn finish_job(&mut self, job: Option<Running>, result: JobResult) {
        let (what, label, note, then_connect) = match job {
            Some(j) => (j.what, j.label, j.note, j.then_connect),
            None => (
                format!("{:?} job", result.kind()),
                String::new(),
                None,
                None,
            ),
        };
        // The pick's interlock word goes with the result's line (as when loading was inline).
        let restore_note = |app: &mut App| {
            if app.interlock_note.is_none() {
                app.interlock_note = note;
            }
        };
        match result {
            JobResult::Profile(Ok((name, pl))) => {
                self.interlock(Change::Profile);
                restore_note(self);
                self.forget_feedback_learning();
                if let Some(old) = self.flight.use_profile(name, *pl) {
                    drop_elsewhere(old);
                }
                self.say(format!("profile {label} in use"));
            }
            JobResult::Profile(Err(e)) => {
                restore_note(self);
                self.say(format!("profile not changed: {}", one_line(&e)));
            }
            JobResult::Session(Ok((player, path))) => {
                self.interlock(Change::Source);
                restore_note(self);
                // A replaced replay can hold a gigabyte's frames: freed off the loop.
                if let Some(old) = self.flight.use_player(*player) {
                    drop_elsewhere(old);
                }
                self.config.session_path = path;
                self.replay = Default::default();
                self.say(format!("replaying {label}"));
            }
            JobResult::Session(Err(e)) => {
                restore_note(self);
                self.say(format!("session not opened: {}", one_line(&e)));
            }
            JobResult::ArmbandStopped { fallback } => {
                if let Some(p) = fallback {
                    if self.source().is_none() {
                        self.interlock(Change::Source);
                    }
                    self.flight.fall_back_to(*p);
                }
                restore_note(self);
                match then_connect {
                    Some((id, label)) => self.connect_armband(id, &label),
                    None => self.say("armband released; back to replay"),
                }
            }
            JobResult::ArmbandScan(report) => self.armband_scan_done(report),
            // Routed to their components before (`route_result`).
            JobResult::TrainingProgress { .. }
            | JobResult::TrainingDone { .. }
            | JobResult::RecalibrationDone { .. }
            | JobResult::FeedbackLearned { .. }
            | JobResult::ModelVersion { .. }
            | JobResult::ProfileWritten { .. } => {}
            JobResult::Panicked(_) => {
                restore_note(self);
                self.say(format!("{what} failed (a bug: see the log)"));
            }
        }
        // Nothing of this result's word is left for the next message.
        self.interlock_note = None;
    }

    /// Connects to the armband `id` (MAC or system id; `label` names it on the status line);
    /// the interlock runs (a source change) and the choice is kept for reconnects.
    pub(crate) fn connect_armband(&mut self, id: String, label: &str) {
        self.config.device = Some(id.clone());
        let config = crate::myo::DriverConfig {
            device: Some(id),
            ..Default::default()
        };
        self.use_live(crate::myo::LiveArmband::start_ble(config));
        self.say(format!("armband {label}: connecting"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_worker_reports_its_failure_not_nothing() {
        let jobs = Jobs::new();
        let job = JobId::next();
        jobs.spawn_worker(Worker {
            kind: JobKind::Training,
            work: Box::new(|_| panic!("a bug in the worker")),
            failed: JobResult::TrainingDone {
                job,
                outcome: Err("stopped".into()),
            },
        })
        .expect("thread");
        // A generous bound, not a timing: the result is there long before.
        let got = jobs.rx.recv_timeout(std::time::Duration::from_secs(60));
        assert!(
            matches!(got, Ok(JobResult::TrainingDone { job: j, outcome: Err(e) }) if j == job && e == "stopped")
        );
    }

    #[test]
    fn a_worker_reports_progress_then_its_result_on_the_one_channel() {
        let jobs = Jobs::new();
        let job = JobId::next();
        let epoch = |n| crate::hgr::EpochStats {
            epoch: n,
            mean_reward: 0.0,
            window_accuracy: 0.25,
            epsilon: 0.0,
            loss: 0.0,
        };
        jobs.spawn_worker(Worker {
            kind: JobKind::Training,
            work: Box::new(move |tx| {
                for n in 1..=2 {
                    let _ = tx.send(JobResult::TrainingProgress {
                        job,
                        epoch: epoch(n),
                    });
                }
                JobResult::TrainingDone {
                    job,
                    outcome: Err("done".into()),
                }
            }),
            failed: JobResult::Panicked(JobKind::Training),
        })
        .expect("thread");
        let wait = std::time::Duration::from_secs(60);
        let mut seen = Vec::new();
        for _ in 0..3 {
            match jobs.rx.recv_timeout(wait) {
                Ok(JobResult::TrainingProgress { epoch, .. }) => seen.push(epoch.epoch),
                Ok(JobResult::TrainingDone { .. }) => seen.push(0),
                _ => break,
            }
        }
        assert_eq!(seen, vec![1, 2, 0]);
    }
}
