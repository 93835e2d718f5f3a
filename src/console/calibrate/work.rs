//! The work the calibration hands to the console's workers: training, saving the profile, recalibrating, starting from the general model.

use super::*;

impl Calibration {
    pub(super) fn start_training(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        if self.recalibrate {
            self.start_recalibration(ctx, fx);
            return;
        }
        if self.mode != CalibrationMode::Full {
            self.start_from_general(ctx, fx);
            return;
        }
        let job = JobId::next();
        let worker = training::training_worker(self.as_epn_user(), self.hyper, job);
        self.launch(job, worker, &ctx, fx);
    }

    /// Show the Training phase, waiting for `job`, and ask the App to run its `worker`.
    pub(super) fn launch(
        &mut self,
        job: JobId,
        worker: Worker,
        ctx: &Ctx<'_>,
        fx: &mut Vec<Effect>,
    ) {
        self.phase = Phase::Training {
            done: 0,
            curve: Vec::new(),
            started_s: ctx.clock_s,
            job,
        };
        fx.push(Effect::Start(Box::new(worker)));
    }

    /// A training or recalibration worker's progress or result (from the App's jobs channel):
    /// taken only while the Training phase waits for that job, ignored otherwise (the
    /// calibration moved on, or the job is not this calibration's).
    pub fn on_job_result(&mut self, result: JobResult) -> Vec<Effect> {
        if let Phase::Saving { job: waiting, name } = &self.phase {
            let (job, fx) = match result {
                JobResult::ModelVersion { job, outcome, .. } => (
                    job,
                    outcome.map(|(update, message)| {
                        (
                            Some(message.clone()),
                            vec![Effect::UseModel(update), notice(&message)],
                        )
                    }),
                ),
                JobResult::ProfileWritten { job, outcome } => (
                    job,
                    outcome.map(|(name, pipeline)| {
                        (None, vec![Effect::UseProfile { name, pipeline }])
                    }),
                ),
                _ => return Vec::new(),
            };
            if job != *waiting {
                return Vec::new();
            }
            return match fx {
                Ok((said, fx)) => {
                    self.phase = Phase::Saved(name.clone(), said);
                    fx
                }
                Err(e) => {
                    self.phase = Phase::Failed(format!("not saved: {e}"));
                    Vec::new()
                }
            };
        }
        let Phase::Training {
            done,
            curve,
            job: waiting,
            ..
        } = &mut self.phase
        else {
            return Vec::new();
        };
        match result {
            JobResult::TrainingProgress { job, epoch } if job == *waiting => {
                *done = epoch.epoch;
                curve.push((epoch.window_accuracy, epoch.loss));
            }
            JobResult::TrainingDone { job, outcome } if job == *waiting => {
                self.phase = match outcome {
                    Ok(outcome) => Phase::Report {
                        outcome,
                        selected: GESTURE_COUNT,
                        confirm_all: false,
                    },
                    Err(e) => Phase::Failed(format!("training failed: {e}")),
                };
            }
            JobResult::RecalibrationDone { job, result } if job == *waiting => {
                self.phase = match result {
                    Ok(res) => Phase::Recalibrated(res),
                    Err(e) => Phase::Failed(format!("recalibration failed: {e}")),
                };
            }
            _ => {}
        }
        Vec::new()
    }

    /// The report accepted: the profile and its takes are written (on a worker) and put in
    /// use when they are.
    pub(super) fn save(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Report { outcome, .. } = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let (name, dir) = self.profile_dir(&ctx);
        let new = self.new_profile(&name, self.hyper, &ctx);
        self.write_profile(name, fx, move || {
            training::save_profile(&dir, &new, &outcome)
        });
    }

    /// The new profile's name and folder.
    pub(super) fn profile_dir(&self, ctx: &Ctx<'_>) -> (String, std::path::PathBuf) {
        (self.name.clone(), ctx.profiles_dir.join(&self.name))
    }

    /// What an accepted calibration saves, trained with `hyper` (its takes copied: the
    /// worker writes them while the screen goes on).
    pub(super) fn new_profile(
        &self,
        name: &str,
        hyper: Hyper,
        ctx: &Ctx<'_>,
    ) -> training::NewProfile {
        training::NewProfile {
            name: name.to_string(),
            takes: self.takes.clone(),
            reps: self.reps,
            imu: self.imu,
            hyper,
            heli: ctx.heli_mapping,
            source_name: ctx.source_name.map(str::to_string),
        }
    }

    /// Writes a new profile on a worker (`write`: the files, returning the profile as saved);
    /// the calibration waits in [`Phase::Saving`] and puts it in use when it is written.
    pub(super) fn write_profile(
        &mut self,
        name: String,
        fx: &mut Vec<Effect>,
        write: impl FnOnce() -> Result<crate::profile::Profile, String> + Send + 'static,
    ) {
        let job = JobId::next();
        self.phase = Phase::Saving {
            job,
            name: name.clone(),
        };
        fx.push(Effect::Start(Box::new(Worker {
            kind: JobKind::ModelVersion,
            work: Box::new(move |_| JobResult::ProfileWritten {
                job,
                outcome: write().and_then(|profile| {
                    LivePipeline::new(profile)
                        .map(|pl| (name, Box::new(pl)))
                        .map_err(|e| format!("saved, but not usable here: {e}"))
                }),
            }),
            failed: JobResult::ProfileWritten {
                job,
                outcome: Err("the saving worker stopped (a bug: see the log)".into()),
            },
        })));
    }

    pub(super) fn start_recalibration(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Some(pl) = ctx.pipeline else {
            self.phase = Phase::Failed("no profile in use to recalibrate".into());
            return;
        };
        if let Some(why) = self.other_profile(pl) {
            self.phase = Phase::Failed(why);
            return;
        }
        let work = recalibrate::job(pl, self.samples("new"), ctx.bundled_takes);
        self.launch_adaptation(work, "recalibration", ctx, fx);
    }

    /// Why the recalibration cannot go to the profile in use `pl`: another profile came into
    /// use since it began (its takes are for that one). None: the same profile.
    pub(super) fn other_profile(&self, pl: &LivePipeline) -> Option<String> {
        let dir = self.recal_dir.as_ref()?;
        (&pl.profile.dir != dir).then(|| {
            format!(
                "these takes are for {}, and another profile is in use now: pick {} again (o) to recalibrate it",
                self.name, self.name
            )
        })
    }

    /// Drops the takes and starts again from the setup (the operator chose to lose them).
    pub fn discard(&mut self) {
        let (mode, hyper) = (self.mode, self.hyper);
        *self = Calibration::new(hyper);
        self.mode = mode;
        if mode != CalibrationMode::Full {
            self.reps = 1;
        }
    }

    /// The accepted takes as training samples, ids `PREFIX_N`.
    pub(super) fn samples(&self, prefix: &str) -> Vec<EpnSample> {
        self.takes
            .iter()
            .enumerate()
            .map(|(i, t)| take_as_sample(t, &format!("{prefix}_{}", i + 1), Split::Training))
            .collect()
    }

    /// Runs an adaptation `work` (a recalibration, or a new user's from the general model) on a
    /// worker, its result awaited in the Training phase; `what` names it in failures.
    pub(super) fn launch_adaptation(
        &mut self,
        work: Result<impl FnOnce() -> Result<Box<RecalResult>, String> + Send + 'static, String>,
        what: &str,
        ctx: Ctx<'_>,
        fx: &mut Vec<Effect>,
    ) {
        let work = match work {
            Ok(w) => w,
            Err(e) => {
                self.phase = Phase::Failed(format!("{what} failed: {e}"));
                return;
            }
        };
        let job = JobId::next();
        let worker = Worker {
            kind: JobKind::Recalibration,
            work: Box::new(move |_| JobResult::RecalibrationDone {
                job,
                result: work(),
            }),
            failed: JobResult::RecalibrationDone {
                job,
                result: Err(format!("the {what} worker stopped (a bug: see the log)")),
            },
        };
        self.launch(job, worker, &ctx, fx);
    }

    /// Quick and none: the general model turned to this user by the waveOut take (and, quick,
    /// fine-tuned on the takes), on a worker; its result waits in the Recalibrated phase.
    pub(super) fn start_from_general(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Some(general) = ctx.general else {
            self.phase = Phase::Failed("no general model in this build".into());
            return;
        };
        let fine_tune = self.mode == CalibrationMode::Quick;
        let work =
            recalibrate::adaptation_job(general, self.samples("idx"), Vec::new, fine_tune, true);
        self.launch_adaptation(work, "calibration", ctx, fx);
    }

    /// Quick and none accepted: a new profile (the general model's settings and this user's
    /// weights, turn, takes and command settings) is written and put in use.
    pub(super) fn save_from_general(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Recalibrated(res) = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let Some(general) = ctx.general else {
            self.phase = Phase::Failed("not saved: no general model in this build".into());
            return;
        };
        let (name, dir) = self.profile_dir(&ctx);
        let new = self.new_profile(&name, general.file.training, &ctx);
        // Handles on the general model's weights (nothing writes to them) for the worker.
        let general = crate::profile::Profile {
            dir: general.dir.clone(),
            file: general.file.clone(),
            net: general.net.clone(),
            varmap: general.varmap.clone(),
        };
        let mode = self.mode;
        self.write_profile(name, fx, move || {
            training::save_from_general(&dir, &new, &general, &res, mode)
        });
    }

    pub(super) fn accept_recalibration(&mut self, ctx: Ctx<'_>, fx: &mut Vec<Effect>) {
        let Phase::Recalibrated(res) = std::mem::replace(&mut self.phase, Phase::Setup) else {
            return;
        };
        let Some(pl) = ctx.pipeline else { return };
        if let Some(why) = self.other_profile(pl) {
            self.phase = Phase::Failed(format!("not saved: {why}"));
            return;
        }
        fx.push(Effect::Interlock(Change::Profile));
        fx.push(Effect::ForgetFeedbackLearning);
        let name = ctx.profile_name.to_string();
        let new = self.new_profile(&name, self.hyper, &ctx);
        let work = recalibrate::accept_job(&res, pl, self.imu, new, ctx.bundled_takes);
        let job = JobId::next();
        self.phase = Phase::Saving { job, name };
        fx.push(Effect::Start(Box::new(Worker {
            kind: JobKind::ModelVersion,
            work: Box::new(move |_| JobResult::ModelVersion {
                job,
                from: VersionFor::Calibration,
                outcome: work(),
            }),
            failed: JobResult::ModelVersion {
                job,
                from: VersionFor::Calibration,
                outcome: Err("the saving worker stopped (a bug: see the log)".into()),
            },
        })));
        self.recalibrate = false;
    }
}
