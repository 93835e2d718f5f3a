//! What background work hands back to the console's loop, on the App's one jobs channel
//! ([`crate::console::jobs`]): the kinds of job, their results, and the [`Worker`] a component
//! asks the App to run ([`crate::console::effect::Effect::Start`]). Below the components and the
//! App (it imports only the replay's `Player`), so a component's worker can report on the
//! channel without the component knowing the App.

use crate::hgr::feedback::{FeedbackLearner, FeedbackUpdate};
use crate::hgr::{self, EpochStats, UserOutcome};
use crate::runtime::source::Player;
use crate::runtime::LivePipeline;
use candle_nn::VarMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

/// What a job does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// Loads a profile and builds its pipeline.
    Profile,
    /// Reads a session file (and its labels) into a replay.
    Session,
    /// Stops the live armband's driver (and, when the console would have no source left, reads
    /// the bundled demo to replay instead).
    ArmbandStop,
    /// Scans for armbands in range (about 3 s of Bluetooth).
    ArmbandScan,
    /// Trains a new user's model on the calibration's takes (Calibrate).
    Training,
    /// Recalibrates the profile in use from a few takes (Calibrate, Tab).
    Recalibration,
    /// One bounded update of the learning model from the operator's feedback (Operate).
    FeedbackLearning,
    /// Writes a model version into the profile in use, or goes back to the previous one (the
    /// learned model kept, a version reverted, a recalibration accepted): files off the loop.
    ModelVersion,
}

/// Which run of a component's job a result belongs to: unique in the process, so a result of a
/// job that was abandoned or superseded (its component moved on, or forgot it) never matches
/// the job the component waits for now, and is ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobId(u64);

impl JobId {
    /// A fresh id, never handed out before in this process.
    pub fn next() -> JobId {
        static NEXT: AtomicU64 = AtomicU64::new(1);
        JobId(NEXT.fetch_add(1, Ordering::Relaxed))
    }
}

/// What a scan for armbands reports: the armbands found, or why Bluetooth cannot scan.
pub type ScanReport = Result<Vec<crate::myo::DeviceReport>, crate::myo::TransportError>;

/// What a finished (or progressing) job hands back to the console's loop.
pub enum JobResult {
    /// A profile: its display name and pipeline, or why it cannot be used.
    Profile(Result<(String, Box<LivePipeline>), String>),
    /// A session to replay and its file (None: the bundled demo), or why it cannot be opened.
    Session(Result<(Box<Player>, Option<PathBuf>), String>),
    /// The live armband is released; `fallback` is the bundled demo replay when the console had
    /// no other source when the armband was let go (None when it had one, or the demo failed).
    ArmbandStopped {
        /// The replay to go on with, if one was needed.
        fallback: Option<Box<Player>>,
    },
    /// A scan for armbands finished.
    ArmbandScan(ScanReport),
    /// An epoch of a calibration's training finished (the Calibrate screen's progress).
    TrainingProgress {
        /// The training job.
        job: JobId,
        /// The epoch's figures.
        epoch: EpochStats,
    },
    /// A calibration's training finished: the model with its held-out report, or why not.
    TrainingDone {
        /// The training job.
        job: JobId,
        /// What it produced.
        outcome: Result<Box<UserOutcome>, String>,
    },
    /// A recalibration finished: its figures and weights, or why not.
    RecalibrationDone {
        /// The recalibration job.
        job: JobId,
        /// What it produced.
        result: Result<Box<RecalResult>, String>,
    },
    /// A feedback update finished: the learning model after it, or why not.
    FeedbackLearned {
        /// The update's job.
        job: JobId,
        /// What it produced.
        result: Result<Box<LearnResult>, String>,
    },
    /// A model version was written or reverted on disk: the model to put in use with what
    /// to say, or why not. `from` says which component asked.
    ModelVersion {
        /// The job.
        job: JobId,
        /// Which component waits for it.
        from: VersionFor,
        /// The update for the flight loop and the status line's words, or why it failed.
        outcome: Result<(Box<crate::runtime::flight::ModelUpdate>, String), String>,
    },
    /// A new profile was written (a calibration accepted): its name and pipeline, or why not.
    ProfileWritten {
        /// The job.
        job: JobId,
        /// The profile's name and pipeline, or why it was not saved.
        outcome: Result<(String, Box<LivePipeline>), String>,
    },
    /// The worker of this kind panicked: no result (the panic is in the log).
    Panicked(JobKind),
}

/// Which component a [`JobResult::ModelVersion`] goes back to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VersionFor {
    /// Adaptation (the learned model kept, a version reverted).
    Adapt,
    /// The calibration (a recalibration accepted).
    Calibration,
}

impl JobResult {
    /// The kind of job that produced this result.
    pub fn kind(&self) -> JobKind {
        match self {
            JobResult::Profile(_) => JobKind::Profile,
            JobResult::Session(_) => JobKind::Session,
            JobResult::ArmbandStopped { .. } => JobKind::ArmbandStop,
            JobResult::ArmbandScan(_) => JobKind::ArmbandScan,
            JobResult::TrainingProgress { .. } | JobResult::TrainingDone { .. } => {
                JobKind::Training
            }
            JobResult::RecalibrationDone { .. } => JobKind::Recalibration,
            JobResult::FeedbackLearned { .. } => JobKind::FeedbackLearning,
            JobResult::ModelVersion { .. } | JobResult::ProfileWritten { .. } => {
                JobKind::ModelVersion
            }
            JobResult::Panicked(k) => *k,
        }
    }
}

/// A worker's work: given the channel for its progress, it returns its final result.
pub type Work = Box<dyn FnOnce(&mpsc::Sender<JobResult>) -> JobResult + Send>;

/// The work a component hands the App to run off the loop: on a worker thread, or in place in
/// scripted runs (so their screens are reproducible). It may report progress on the channel
/// it is given and returns its final result; `failed` is what reaches the component instead
/// when the work panics (the same job's failure, so the component does not wait for ever).
pub struct Worker {
    /// What it does (names the thread).
    pub kind: JobKind,
    /// The work.
    pub work: Work,
    /// The result that stands for the work when it panics.
    pub failed: JobResult,
}

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Worker({:?})", self.kind)
    }
}

/// What a recalibration produced.
pub struct RecalResult {
    /// The adapted weights (the profile in use is untouched until accepted).
    pub varmap: candle_nn::VarMap,
    /// The network on them.
    pub net: crate::hgr::QNetwork,
    /// The rotation the waveOut take shows. When clear ([`hgr::adapt::RotationEstimate::is_clear`])
    /// it was applied to the takes before the fine-tune, and accepting applies it to the frames:
    /// the network stays in its calibration's frame of pods.
    pub rotation: Option<hgr::adapt::RotationEstimate>,
    /// Why there is no rotation, when there is none.
    pub rotation_note: Option<String>,
    /// The rotation was applied to the takes (and is applied to the frames once accepted):
    /// when clear, or always from a general model (it knows only its canonical pod order, so
    /// an unturned user is further from it than a doubtful turn, as `eval --base` measures).
    pub rotation_applied: bool,
    /// Window accuracy on the new takes before and after (the takes it trained on, so this
    /// shows it learned them, not how it generalises).
    pub before: f64,
    /// After.
    pub after: f64,
    /// Seconds it took.
    pub secs: f64,
    /// Old calibration takes replayed.
    pub replayed: usize,
    /// How the adapted model names each gesture's windows of the new takes (the profile's
    /// `[check]` once accepted).
    pub check: hgr::check::TakeCheck,
}

/// Result of a background feedback update.
pub struct LearnResult {
    /// What the update did (kept, reverted by the guard, or reset to the model as loaded).
    pub update: FeedbackUpdate,
    /// The learning model after it (its weights: updated when kept, as before when reverted,
    /// the model as loaded when reset).
    pub varmap: VarMap,
    /// The network on those weights.
    pub net: crate::hgr::QNetwork,
    /// The learner (its feedback so far), handed back.
    pub learner: FeedbackLearner,
    /// The profile's calibration takes as episodes (read once, kept for the next update).
    pub calibration: std::sync::Arc<Vec<crate::hgr::Episode>>,
}
