//! The calibration's background work and what it writes: the training worker (run by the App
//! on a thread, or in place in scripts so the same script gives the same screens) reporting
//! epochs and its result on the App's jobs channel, and the accepted profile written with its
//! calibration takes.

use super::takes::{take_as_sample, Take};
use crate::console::job_result::{JobId, JobKind, JobResult, Worker};
use crate::control::{HeliMapping, ImuCalibration};
use crate::gesture::Gesture;
use crate::hgr::{self, Hyper, TimePoint, UserOutcome};
use crate::session::{EpnUser, Split};
use std::path::Path;

/// The training of a new user's model on `user`'s takes, as the worker of job `job`: each
/// epoch reported as [`JobResult::TrainingProgress`], the held-out report (or why not) as
/// [`JobResult::TrainingDone`].
pub fn training_worker(user: EpnUser, hyper: Hyper, job: JobId) -> Worker {
    Worker {
        kind: JobKind::Training,
        work: Box::new(move |tx| {
            let outcome = hgr::train_and_score(&user, &hyper, TimePoint::First, |s| {
                let _ = tx.send(JobResult::TrainingProgress { job, epoch: *s });
            })
            .map(Box::new)
            .map_err(|e| e.to_string());
            JobResult::TrainingDone { job, outcome }
        }),
        failed: JobResult::TrainingDone {
            job,
            outcome: Err("the training worker stopped (a bug: see the log)".into()),
        },
    }
}

/// The waveOut takes' pattern, stored for rotation correction on another day.
pub fn sync_reference(takes: &[Take]) -> Option<hgr::adapt::SyncReference> {
    let samples: Vec<crate::session::EpnSample> = takes
        .iter()
        .filter(|t| t.gesture == Gesture::WaveOut)
        .map(|t| take_as_sample(t, "sync", Split::Training))
        .collect();
    hgr::adapt::reference_from(&samples.iter().collect::<Vec<_>>(), Gesture::WaveOut).ok()
}

/// What an accepted calibration saves: who, the takes, and the settings that go with them.
pub struct NewProfile {
    /// The user's name (the profile folder's name).
    pub name: String,
    /// The accepted takes.
    pub takes: Vec<Take>,
    /// Repetitions of each gesture.
    pub reps: usize,
    /// The IMU neutral pose and range, when measured.
    pub imu: Option<ImuCalibration>,
    /// The training settings used.
    pub hyper: Hyper,
    /// The helicopter command settings in use (they go with the profile).
    pub heli: HeliMapping,
    /// The source the takes came from, for the takes' headers.
    pub source_name: Option<String>,
}

/// Writes the profile (`dir/profile.toml`, the weights, the report) and its takes
/// (`dir/calibration/`), returning the profile as saved.
pub fn save_profile(
    dir: &Path,
    p: &NewProfile,
    outcome: &UserOutcome,
) -> Result<crate::profile::Profile, String> {
    let file = crate::profile::ProfileFile {
        heli: Some(p.heli),
        ur5: Some(crate::control::ur5::Ur5Mapping::default()),
        imu: p.imu,
        // The held-out takes as EPN classified them: how sure it is of each gesture.
        check: Some(hgr::check::TakeCheck::new(
            hgr::check::CheckUnit::Takes,
            true,
            &outcome.score.confusion,
        )),
        onset: outcome.onset.clone(),
        ..crate::profile::ProfileFile::trained(
            &p.name,
            "calibration/ (recorded in the console)".into(),
            crate::signal::ChannelSet::Emg,
            outcome.trained.net.config(),
            p.hyper,
            sync_reference(&p.takes),
        )
    };
    let report = serde_json::json!({
        "user": p.name,
        "held_out": outcome.score,
        "train_seconds": outcome.train_s,
        "curve": outcome.trained.curve,
        "takes": p.takes.len(),
        "repetitions": p.reps,
    });
    crate::profile::Profile::save(dir, &file, &outcome.trained.varmap, &report)
        .map_err(|e| e.to_string())?;
    save_takes(&dir.join("calibration"), p)?;
    Ok(crate::profile::Profile {
        dir: dir.to_path_buf(),
        file,
        net: outcome.trained.net.clone(),
        varmap: outcome.trained.varmap.clone(),
    })
}

/// Writes the profile a quick (or sync-only) calibration made from the general model
/// `general`: its network shape, featurizer and `[sync]` (the canonical pod order), this
/// user's weights from `res` and turn (`[rotation]`, when the waveOut take showed a clear one),
/// command settings, IMU calibration and takes. Returns the profile as saved.
pub fn save_from_general(
    dir: &Path,
    p: &NewProfile,
    general: &crate::profile::Profile,
    res: &crate::console::job_result::RecalResult,
    mode: super::CalibrationMode,
) -> Result<crate::profile::Profile, String> {
    let rotation = res
        .rotation
        .filter(|_| res.rotation_applied)
        .map(|e| e.rotation);
    let users = general.file.general.as_ref().map_or(0, |g| g.users.len());
    let file = crate::profile::ProfileFile {
        user: p.name.to_string(),
        created: crate::session::rfc3339_utc_now(),
        trained_on: format!(
            "the general model ({users} users) + calibration/ ({} take(s), {} calibration in the console)",
            p.takes.len(),
            mode.name()
        ),
        heli: Some(p.heli),
        ur5: Some(crate::control::ur5::Ur5Mapping::default()),
        imu: p.imu,
        model_version: 1,
        general: None,
        rotation,
        check: Some(res.check.clone()),
        onset: onset_model(&p.takes, rotation, Vec::new()),
        ..general.file.clone()
    };
    let report = serde_json::json!({
        "user": p.name,
        "calibration": mode.name(),
        "rotation": res.rotation.map(|e| e.describe()),
        "rotation_note": res.rotation_note,
        "window_accuracy_before": res.before,
        "window_accuracy_after": res.after,
        "seconds": res.secs,
        "takes": p.takes.len(),
    });
    crate::profile::Profile::save(dir, &file, &res.varmap, &report).map_err(|e| e.to_string())?;
    save_takes(&dir.join("calibration"), p)?;
    crate::profile::Profile::load(dir).map_err(|e| e.to_string())
}

/// The onset decider fitted on the takes, turned as the pipeline turns the frames it sees
/// (`rotation`, a general model's profile), with `earlier` (a recalibrated profile's own
/// calibration takes, already turned as its frames were); None when they give too few windows.
pub(crate) fn onset_model(
    takes: &[Take],
    rotation: Option<hgr::adapt::Rotation>,
    earlier: Vec<crate::session::EpnSample>,
) -> Option<hgr::decider::OnsetModel> {
    let samples: Vec<crate::session::EpnSample> = earlier
        .into_iter()
        .chain(takes.iter().map(|t| {
            let s = take_as_sample(t, "onset", Split::Training);
            match rotation {
                Some(r) => r.apply_sample(&s),
                None => s,
            }
        }))
        .collect();
    hgr::decider::OnsetModel::fit(
        &samples.iter().collect::<Vec<_>>(),
        hgr::decider::OnsetSettings::default(),
    )
    .ok()
}

/// Each take as a session file with its span as a label (what feedback learning and a later
/// recalibration replay).
pub(crate) fn save_takes(dir: &Path, p: &NewProfile) -> Result<(), String> {
    use crate::session::{
        labels_path, write_labels, ImuKind, Label, Record, SessionHeader, SessionWriter,
    };
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let now = crate::session::rfc3339_utc_now().replace(':', "-");
    let file = |stamp: &str, t: &Take| {
        dir.join(format!("{stamp}-{}-{}.jsonl", t.gesture.name(), t.rep + 1))
    };
    // Two calibrations saved within one second (a recalibration right after the first) get
    // their own names: the files are never written over, and the second save never fails.
    let stamp = (1..)
        .map(|k| {
            if k == 1 {
                now.clone()
            } else {
                format!("{now}-{k}")
            }
        })
        .find(|s| p.takes.iter().all(|t| !file(s, t).exists()))
        .unwrap_or(now);
    for t in &p.takes {
        let path = file(&stamp, t);
        let mut header = SessionHeader::new_myo(Some(p.name.to_string()), ImuKind::None);
        header.source = Some(serde_json::json!({
            "kind": "calibration",
            "gesture": t.gesture.name(),
            "repetition": t.rep + 1,
            "source": p.source_name,
        }));
        let mut w = SessionWriter::create(&path, &header).map_err(|e| e.to_string())?;
        for (i, pair) in t.emg.chunks(2).enumerate() {
            let frames = pair.iter().map(|f| f.map(crate::signal::raw_of)).collect();
            let tt = (i * 2 + pair.len() - 1) as f64 / 200.0;
            w.append(&Record::Emg { t: tt, frames })
                .map_err(|e| e.to_string())?;
        }
        let p = w.finish().map_err(|e| e.to_string())?;
        if let Some((a, b)) = t.span {
            write_labels(
                &labels_path(&p),
                &[Label {
                    start_s: a as f64 / 200.0,
                    end_s: b as f64 / 200.0,
                    gesture: t.gesture,
                    note: "calibration span".into(),
                }],
            )
            .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_saves_within_a_second_keep_both_sets_of_takes() {
        let dir = std::env::temp_dir().join(format!("myopilot-takes-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let take = |gesture| Take {
            gesture,
            rep: 0,
            emg: vec![[0.01; crate::signal::EMG_CHANNELS]; 40],
            span: None,
            advice: Vec::new(),
            energy: Vec::new(),
        };
        let p = NewProfile {
            name: "t".into(),
            takes: vec![take(Gesture::NoGesture), take(Gesture::Fist)],
            reps: 1,
            imu: None,
            hyper: Hyper::default(),
            heli: HeliMapping::default(),
            source_name: None,
        };
        save_takes(&dir, &p).expect("first save");
        save_takes(&dir, &p).expect("a second save in the same second");
        let files = std::fs::read_dir(&dir)
            .expect("folder")
            .filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "jsonl"))
            })
            .count();
        assert_eq!(files, 4, "both saves' takes are kept");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
