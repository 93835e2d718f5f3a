//! Recalibrating the profile in use from a few new takes (the Calibrate screen's Tab): the
//! worker (the rotation the waveOut take shows, taken out of the takes when clear, then a short
//! fine-tune with the profile's old takes replayed), accepting its result into the pipeline as
//! the profile's next model version, and the result's panel. The takes and the phases are the
//! Calibrate screen's ([`crate::console::calibrate`]); this module knows nothing of them.

use crate::control::ImuCalibration;
use crate::gesture::Gesture;
use crate::hgr;
use crate::runtime::flight::{Change, ModelUpdate};
use crate::runtime::LivePipeline;
use crate::session::EpnSample;
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;

pub use super::job_result::RecalResult;

/// The recalibration of `pl`'s model on the new takes `samples` (`bundled`: the demo profile's
/// bundled excerpt, whose training samples are its old takes), as a job for a worker; the
/// profile in use is only read (the job works on a copy).
pub fn job(
    pl: &LivePipeline,
    samples: Vec<EpnSample>,
    bundled: Option<&[u8]>,
) -> Result<impl FnOnce() -> Result<Box<RecalResult>, String> + Send + 'static, String> {
    // The old takes are read on the worker (files never on the loop).
    let dir = pl.profile.dir.clone();
    let bundled = bundled.map(<[u8]>::to_vec);
    let old_samples =
        move || super::adapt::calibration_samples(&dir, bundled.as_deref()).unwrap_or_default();
    adaptation_job(&pl.profile, samples, old_samples, true, false)
}

/// A copy of `profile`'s model adapted to the takes `samples`, as a job for a worker: the
/// rotation the waveOut take shows against the profile's `[sync]` reference, taken out of the
/// takes when clear, then (`fine_tune`) a short fine-tune with `old_samples` replayed. Without
/// `fine_tune` the weights are the profile's (a general model turned to a user by one take).
/// From a `general` model any rotation found is taken out, clear or not.
pub fn adaptation_job(
    profile: &crate::profile::Profile,
    samples: Vec<EpnSample>,
    old_samples: impl FnOnce() -> Vec<EpnSample> + Send + 'static,
    fine_tune: bool,
    general: bool,
) -> Result<impl FnOnce() -> Result<Box<RecalResult>, String> + Send + 'static, String> {
    let reference = profile.file.sync.clone();
    let featurizer = profile.file.featurizer.featurizer();
    // Handles on the weights in use (nothing writes to them): the copy is made on the worker.
    let (from_net, from_vars) = (profile.net.clone(), profile.varmap.clone());
    let hyper = profile.file.training;
    Ok(move || {
        let started = std::time::Instant::now();
        let (net, varmap) =
            hgr::feedback::clone_model(&from_net, &from_vars).map_err(|e| e.to_string())?;
        let old_samples = old_samples();
        use hgr::adapt::{estimate_rotation, take_pattern};
        let (rotation, rotation_note) = match (
            &reference,
            samples.iter().find(|s| s.gesture == Some(Gesture::WaveOut)),
        ) {
            (Some(r), Some(s)) => {
                match take_pattern(&s.id, &s.emg, s.ground_truth.as_deref(), r.gesture)
                    .and_then(|p| estimate_rotation(r, &[p], false))
                {
                    Ok(e) => (Some(e), None),
                    Err(e) => (None, Some(e.to_string())),
                }
            }
            (None, _) => (
                None,
                Some("the profile has no sync reference: rotation not corrected".into()),
            ),
            (Some(_), None) => (
                None,
                Some("no wave-out take: rotation not corrected".into()),
            ),
        };
        // A clear turn is taken out of the takes first (as the sync take would), so the
        // fine-tune only learns what the turn does not explain (measured on the shared
        // data: README → Adaptation); the old takes are in the calibration's frame.
        let applied = rotation.filter(|e| general || e.is_clear());
        let turn = applied.map_or(hgr::adapt::Rotation::IDENTITY, |e| e.rotation);
        let mut f = crate::signal::Featurizer::new(featurizer).map_err(|e| e.to_string())?;
        let new: Vec<hgr::Episode> = samples
            .iter()
            .map(|s| turn.apply_sample(s))
            .filter_map(|s| hgr::Episode::from_sample(&s, &mut f))
            .collect();
        let old: Vec<hgr::Episode> = old_samples
            .iter()
            .filter_map(|s| hgr::Episode::from_sample(s, &mut f))
            .collect();
        let before = hgr::feedback::window_accuracy(&net, &new).map_err(|e| e.to_string())?;
        if fine_tune {
            hgr::adapt::recalibrate(
                &net,
                &varmap,
                &hyper,
                &new,
                &old,
                &if general {
                    hgr::adapt::Recalibration::from_general()
                } else {
                    hgr::adapt::Recalibration::default()
                },
                |_| {},
            )
            .map_err(|e| e.to_string())?;
        }
        let after = hgr::feedback::window_accuracy(&net, &new).map_err(|e| e.to_string())?;
        let check = hgr::check::TakeCheck::new(
            hgr::check::CheckUnit::Windows,
            false,
            &hgr::feedback::window_confusion(&net, &new).map_err(|e| e.to_string())?,
        );
        Ok(Box::new(RecalResult {
            check,
            varmap,
            net,
            rotation,
            rotation_note,
            rotation_applied: applied.is_some(),
            before,
            after,
            secs: started.elapsed().as_secs_f64(),
            replayed: old.len(),
        }))
    })
}

/// Accepting `res` for the profile in use (`pl`, recalibrated from the takes in `new`, named
/// as it), as work for a worker: the frames get the clear rotation the network learned the
/// takes under, today's IMU pose and range (`imu`, when measured) go with the new model
/// version, written to the profile's folder with the takes added to its `calibration/` (the
/// bundled demo profile, `bundled` its takes, only changes for this session); the onset
/// decider is refitted on the old takes and the new. The work returns the update for the
/// flight loop with the status line's words, or why it was not saved.
pub fn accept_job(
    res: &RecalResult,
    pl: &LivePipeline,
    imu: Option<ImuCalibration>,
    new: super::calibrate::training::NewProfile,
    bundled: Option<&'static [u8]>,
) -> impl FnOnce() -> Result<(Box<ModelUpdate>, String), String> + Send + 'static {
    let earlier_rotation = pl.profile.file.rotation;
    let takes = new.takes.len();
    let name = new.name.clone();
    // The network learned the takes turned by their clear rotation (raw when none was
    // clear): the frames get the same from now on.
    let clear = res.rotation.filter(|_| res.rotation_applied);
    let rotation = clear.map_or(hgr::adapt::Rotation::IDENTITY, |e| e.rotation);
    let mut file = pl.profile.file.clone();
    // A profile made from a general model keeps its user's turn with the model it goes with.
    if file.rotation.is_some() {
        file.rotation = Some(rotation);
    }
    file.imu = imu.or(file.imu);
    // How sure the new version is of each gesture, from the takes it was recalibrated on.
    file.check = Some(res.check.clone());
    let dir = pl.profile.dir.clone();
    let (net, varmap) = (res.net.clone(), res.varmap.clone());
    move || {
        // The onset decider refitted on the profile's own calibration takes (turned as its
        // frames were) and today's, turned as the frames will be: today's rest level and skin
        // join the old takes (eval --recalibrate measured this ahead of keeping the old decider
        // and of today's takes alone, docs/results.md). A profile with no calibration takes
        // left keeps its decider (today's few takes alone fired three times as often at
        // rest, and one bad relax take would set its level); one without gets one from them.
        let earlier: Vec<_> = super::adapt::calibration_samples(&dir, bundled)
            .unwrap_or_default()
            .iter()
            .map(|s| earlier_rotation.map_or_else(|| s.clone(), |r| r.apply_sample(s)))
            .collect();
        if !earlier.is_empty() || file.onset.is_none() {
            if let Some(onset) =
                super::calibrate::training::onset_model(&new.takes, Some(rotation), earlier)
            {
                file.onset = Some(onset);
            }
        }
        let (file, message) = if bundled.is_some() {
            (
                file,
                format!(
                    "{name}: recalibrated for this session (the bundled demo profile is not saved)"
                ),
            )
        } else {
            let saved = crate::profile::write_new_version(
                &dir,
                &file,
                &varmap,
                &format!("recalibrated from {takes} takes"),
            )
            .map_err(|e| e.to_string())?;
            // The new takes join the profile's calibration takes (feedback learning and later
            // recalibrations replay them).
            super::calibrate::training::save_takes(&dir.join("calibration"), &new)?;
            let v = saved.model_version;
            (
                saved,
                format!("{name}: recalibrated, saved as model v{v} (u in Operate goes back)"),
            )
        };
        Ok((
            Box::new(ModelUpdate {
                model: Some((net, varmap)),
                file: Some(Box::new(file)),
                rotation: Some((rotation, clear)),
                why: Change::Profile,
                learned: false,
            }),
            message,
        ))
    }
}

/// The result's panel: the rotation found, the accuracy before and after, the keys.
/// `deterministic` (scripts) leaves the seconds out.
pub fn result_lines(r: &RecalResult, name: &str, deterministic: bool) -> Vec<Line<'static>> {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let mut lines = vec![
        Line::styled(format!("recalibration of {name}"), bold),
        Line::from(rotation_line(r)),
        Line::from(format!(
            "window accuracy on the new takes: {} before, {} after ({} old takes replayed{})",
            share(r.before, deterministic),
            share(r.after, deterministic),
            r.replayed,
            if deterministic {
                String::new()
            } else {
                format!(", {:.1} s", r.secs)
            }
        )),
        Line::from("(the takes it trained on: this shows it took them in, not how it generalises)"),
        Line::from(""),
    ];
    lines.extend(check_lines(&r.check, deterministic));
    lines.extend([
        Line::from(""),
        Line::styled(
            "y accept (a new model version; u in Operate goes back) · n redo the takes",
            bold,
        ),
    ]);
    lines
}

/// A share as "81.3 %"; `masked` (scripts) as "··.· %": which side of a window's answer a
/// near value falls depends on the float path, and a snapshot must hold on any CPU.
fn share(v: f64, masked: bool) -> String {
    if masked {
        "··.· %".into()
    } else {
        format!("{:.1} %", 100.0 * v)
    }
}

/// The check's lines: how sure the model is of each gesture, from the takes.
pub fn check_lines(check: &hgr::check::TakeCheck, masked: bool) -> Vec<Line<'static>> {
    let what = match (check.unit, check.held_out) {
        (hgr::check::CheckUnit::Takes, true) => "of the held-out takes",
        (hgr::check::CheckUnit::Takes, false) => "of your takes",
        (hgr::check::CheckUnit::Windows, true) => "of the held-out takes' windows",
        (hgr::check::CheckUnit::Windows, false) => "of your takes' windows",
    };
    let mut lines = vec![Line::from(format!(
        "how sure, per gesture ({what} named right; Operate marks an unsure one):"
    ))];
    lines.extend(
        check
            .describe(masked)
            .into_iter()
            .map(|w| Line::from(format!("  {w}"))),
    );
    lines
}

/// The panel of a new user's quick (or none) calibration from the general model: the mode,
/// the rotation found, the accuracy on the takes before and after, the keys. `deterministic`
/// (scripts) leaves the seconds out.
pub fn general_result_lines(
    r: &RecalResult,
    name: &str,
    mode: super::calibrate::CalibrationMode,
    deterministic: bool,
) -> Vec<Line<'static>> {
    let bold = Style::new().add_modifier(Modifier::BOLD);
    let secs = |lead: &str| {
        if deterministic {
            String::new()
        } else {
            format!("{lead}{:.1} s", r.secs)
        }
    };
    let what = if mode == super::calibrate::CalibrationMode::Quick {
        format!("{} calibration of {name}: the general model turned to you, then fine-tuned on your takes{}", mode.name(), secs(" in "))
    } else {
        format!("{} calibration of {name}: the general model turned to you by the wave-out take (no training{})", mode.name(), secs(", "))
    };
    let accuracy = if mode == super::calibrate::CalibrationMode::Quick {
        format!(
            "window accuracy on your takes: {} turned, before the fine-tune; {} after",
            share(r.before, deterministic),
            share(r.after, deterministic)
        )
    } else {
        format!(
            "window accuracy on the wave-out take (its relax lead-in and the wave out): {}",
            share(r.after, deterministic)
        )
    };
    let mut lines = vec![
        Line::styled(what, bold),
        Line::from(rotation_line(r)),
        Line::from(accuracy),
        Line::from("(no take is held out: this shows the takes were understood, not how it generalises; try it in Operate)"),
        Line::from(""),
    ];
    lines.extend(check_lines(&r.check, deterministic));
    // Unsure gestures are said before the keys: a profile that misreads them still saves.
    let doubtful = r.check.not_sure().len();
    if doubtful > 0 {
        lines.push(Line::styled(
            format!("{doubtful} of 6 gestures unsure or untried: n redoes the takes; a full calibration (←/→ on the setup) learns them from more takes"),
            bold,
        ));
    }
    lines.extend([
        Line::from(""),
        Line::styled(
            format!("y save as profile {name} and use it · n redo the takes"),
            bold,
        ),
    ]);
    lines
}

/// What the waveOut take showed of the armband's rotation, in a line.
fn rotation_line(r: &RecalResult) -> String {
    match (&r.rotation, &r.rotation_note) {
        (Some(e), _) if r.rotation_applied && !e.is_clear() => format!(
            "the wave-out take shows a rotation of {} (unclear: confidence {:.2}, correlation {:.2}): applied all the same, a general model knows only its own pod order",
            e.describe(),
            e.confidence(),
            e.similarity
        ),
        (Some(e), _) if r.rotation_applied => format!(
            "the wave-out take shows a rotation of {} (confidence {:.2}, correlation {:.2}): applied to the takes, and to the frames once accepted",
            e.describe(),
            e.confidence(),
            e.similarity
        ),
        (Some(e), _) => format!(
            "the wave-out take shows a rotation of {} but unclearly (confidence {:.2}, correlation {:.2}): not applied, the fine-tune learns the placement",
            e.describe(),
            e.confidence(),
            e.similarity
        ),
        (None, Some(n)) => n.clone(),
        (None, None) => "rotation not estimated".into(),
    }
}
