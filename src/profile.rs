//! The profile room: a trained model joined with the user's command settings (helicopter and UR5
//! mappings, IMU calibration), above both [`crate::hgr`] and [`crate::control`].
//!
//! Per-user profiles on disk: `profile.toml` (readable, hand-editable), `model.safetensors`
//! (the Q-network's weights) and `report.json` (measured accuracy).
//!
//! Loading for inference needs only `profile.toml` and the weights: the network is built from
//! the profile's `[network]` table first, then the weights are loaded into it (candle's
//! `VarMap::load` pattern), so a file whose tensors do not fit the declared network is an error.

use crate::gesture::Gesture;
use crate::hgr::{Hyper, NetConfig, QNetwork};
use crate::signal::{ChannelSet, FeaturizerConfig};
use candle_core::{DType, Device};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` line of every profile.
pub const PROFILE_FORMAT: &str = "myopilot-profile";
/// The newest profile version this build reads and writes.
pub const PROFILE_VERSION: u32 = 1;

/// `[featurizer]`: the pipeline settings the model was trained with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeaturizerSettings {
    /// Window length in frames.
    pub window: usize,
    /// Stride in frames the model was trained with (the console may run a smaller one).
    pub stride: usize,
    /// Channels: `emg-imu` (12) or `emg` (8).
    pub channels: ChannelSet,
}

impl FeaturizerSettings {
    /// The Featurizer configuration for these settings (the paper's filter and spectrogram).
    pub fn featurizer(&self) -> FeaturizerConfig {
        FeaturizerConfig {
            window: self.window,
            stride: self.stride,
            channels: self.channels,
            ..FeaturizerConfig::default()
        }
    }
}

/// The contents of `profile.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProfileFile {
    /// Always [`PROFILE_FORMAT`].
    pub format: String,
    /// Version that wrote it.
    pub version: u32,
    /// The user's name.
    pub user: String,
    /// When it was trained (RFC 3339 UTC).
    pub created: String,
    /// The gestures in Q-network output order (must be the six EPN gestures in index order).
    pub gestures: Vec<Gesture>,
    /// Where the training data came from.
    pub trained_on: String,
    /// Pipeline settings.
    pub featurizer: FeaturizerSettings,
    /// Network shape.
    pub network: NetConfig,
    /// Training settings used.
    pub training: Hyper,
    /// The user's helicopter command settings (`[heli]`: step sizes, IMU dead band and gains);
    /// absent = the defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heli: Option<crate::control::HeliMapping>,
    /// The user's UR5 command settings (`[ur5]`: angle limit, speeds, workspace box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ur5: Option<crate::control::ur5::Ur5Mapping>,
    /// The sync gesture's reference pattern from calibration (`[sync]`), for rotation
    /// correction on another day; absent in profiles trained without a waveOut take.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sync: Option<crate::hgr::adapt::SyncReference>,
    /// The forearm's neutral pose and comfortable range from calibration (`[imu]`), for the
    /// IMU modes; absent = they take the first attitude as neutral and use the `[heli]` gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu: Option<crate::control::ImuCalibration>,
    /// Model version: 1 when trained, +1 per recalibration or kept feedback session; earlier
    /// versions are kept in `history/` for revert.
    #[serde(default = "first_model_version")]
    pub model_version: u32,
    /// Present in a general model (`[general]`): trained over many users in the canonical
    /// pod order that `sync` holds, so a user's waveOut take turns them into it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub general: Option<GeneralModel>,
    /// This user's armband turn against the model's pod order (`[rotation]`), applied to
    /// every frame from load: set in a profile made from a general model (whose pod order is
    /// the canonical one, not this user's); absent = none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<crate::hgr::adapt::Rotation>,
    /// How the model named the calibration takes it was made from (`[check]`), per gesture:
    /// the report's "how sure" and Operate's "unsure" mark. Absent in profiles older than it
    /// and in general models: then nothing is marked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check: Option<crate::hgr::check::TakeCheck>,
    /// The onset decider's model (`[onset]`): the user's rest level and the short-window
    /// classifier, fitted on the calibration takes. Events then come at the movement's onset,
    /// the network correcting them; absent in profiles older than it (and general models):
    /// the network's recognizer alone, a second later.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset: Option<crate::hgr::decider::OnsetModel>,
}

/// `[general]`: what a general model was trained on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneralModel {
    /// The users' names, in input order.
    pub users: Vec<String>,
    /// Users skipped (unreadable, or with no usable waveOut take), with why.
    #[serde(default)]
    pub skipped: Vec<String>,
    /// Rounds of the canonical mean.
    pub canonical_rounds: usize,
}

fn first_model_version() -> u32 {
    1
}

/// Errors of profiles: every one names the file.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The OS refused.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file's contents are wrong.
    #[error("{}: {msg}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

fn invalid(path: &Path, msg: impl Into<String>) -> ProfileError {
    ProfileError::Invalid {
        path: path.to_path_buf(),
        msg: msg.into(),
    }
}

/// A loaded profile: its settings and a ready network.
pub struct Profile {
    /// The folder.
    pub dir: PathBuf,
    /// `profile.toml`.
    pub file: ProfileFile,
    /// The network with its weights.
    pub net: QNetwork,
    /// Its variables.
    pub varmap: VarMap,
}

impl ProfileFile {
    /// The profile of a network just trained for `user`: the six gestures in order, the
    /// paper's windows (300 frames every 40), version 1, created now, no command settings (set
    /// `heli` / `ur5` after) and the sync reference if the data had waveOut takes.
    pub fn trained(
        user: &str,
        trained_on: String,
        channels: ChannelSet,
        network: NetConfig,
        training: Hyper,
        sync: Option<crate::hgr::adapt::SyncReference>,
    ) -> ProfileFile {
        ProfileFile {
            format: PROFILE_FORMAT.into(),
            version: PROFILE_VERSION,
            user: user.to_string(),
            created: crate::session::rfc3339_utc_now(),
            gestures: Gesture::ALL.to_vec(),
            trained_on,
            featurizer: FeaturizerSettings {
                window: 300,
                stride: 40,
                channels,
            },
            network,
            training,
            heli: None,
            ur5: None,
            sync,
            imu: None,
            model_version: 1,
            general: None,
            rotation: None,
            check: None,
            onset: None,
        }
    }

    fn validate(&self, path: &Path) -> Result<(), ProfileError> {
        if self.format != PROFILE_FORMAT {
            return Err(invalid(
                path,
                format!("format is {:?}, not {PROFILE_FORMAT:?}", self.format),
            ));
        }
        if self.version > PROFILE_VERSION {
            return Err(invalid(
                path,
                format!(
                    "made by a newer myopilot (profile version {}, this build reads up to {PROFILE_VERSION}): update myopilot",
                    self.version
                ),
            ));
        }
        if self.gestures != Gesture::ALL {
            return Err(invalid(
                path,
                "its gesture list is not the six gestures in myopilot's order (noGesture, waveIn, waveOut, fist, open, pinch)",
            ));
        }
        if self.network.in_channels != self.featurizer.channels.count() {
            return Err(invalid(
                path,
                format!(
                    "network takes {} channels but the featurizer gives {}",
                    self.network.in_channels,
                    self.featurizer.channels.count()
                ),
            ));
        }
        if let Some(h) = &self.heli {
            h.validate()
                .map_err(|m| invalid(path, format!("[heli] {m}")))?;
        }
        if let Some(u) = &self.ur5 {
            u.validate()
                .map_err(|m| invalid(path, format!("[ur5] {m}")))?;
        }
        if let Some(c) = &self.imu {
            c.validate()
                .map_err(|m| invalid(path, format!("[imu] {m}")))?;
        }
        if let Some(o) = &self.onset {
            o.validate()
                .map_err(|m| invalid(path, format!("[onset] {m}")))?;
        }
        if let Some(r) = &self.rotation {
            if usize::from(r.shift) >= crate::signal::EMG_CHANNELS {
                return Err(invalid(
                    path,
                    format!("[rotation] shift is {}, not 0..7 pods", r.shift),
                ));
            }
        }
        let (bins, frames, _) = self.featurizer.featurizer().observation_shape();
        if self.network.bins != bins
            || self.network.frames != frames
            || self.network.filters == 0
            || self.network.filters > 64
        {
            return Err(invalid(
                path,
                "network shape does not match the featurizer's observation",
            ));
        }
        Ok(())
    }
}

impl Profile {
    /// Loads `dir/profile.toml` and `dir/model.safetensors` for inference.
    pub fn load(dir: &Path) -> Result<Profile, ProfileError> {
        let toml_path = dir.join("profile.toml");
        let text = std::fs::read_to_string(&toml_path).map_err(|source| ProfileError::Io {
            path: toml_path.clone(),
            source,
        })?;
        let model = dir.join("model.safetensors");
        let bytes = std::fs::read(&model).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                invalid(&model, "missing: the profile has no trained model")
            } else {
                ProfileError::Io {
                    path: model.clone(),
                    source: e,
                }
            }
        })?;
        Profile::from_parts(dir, &text, &bytes)
    }

    /// A profile from the text of its `profile.toml` and the bytes of its `model.safetensors`
    /// (the bundled demo profile is compiled into the binary this way); `dir` names it in
    /// errors and is where it would be saved.
    pub fn from_parts(dir: &Path, toml_text: &str, model: &[u8]) -> Result<Profile, ProfileError> {
        let toml_path = dir.join("profile.toml");
        let model_path = dir.join("model.safetensors");
        let file: ProfileFile = toml::from_str(toml_text)
            .map_err(|e| invalid(&toml_path, e.to_string().replace('\n', " ")))?;
        file.validate(&toml_path)?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let net =
            QNetwork::new(file.network, vb).map_err(|e| invalid(&toml_path, e.to_string()))?;
        let tensors = candle_core::safetensors::load_buffer(model, &Device::Cpu)
            .map_err(|e| invalid(&model_path, format!("cannot load the weights: {e}")))?;
        {
            let vars = varmap.data().lock().unwrap_or_else(|p| p.into_inner());
            for (name, var) in vars.iter() {
                let t = tensors.get(name).ok_or_else(|| {
                    invalid(
                        &model_path,
                        format!("cannot load the weights: no tensor {name}"),
                    )
                })?;
                var.set(t).map_err(|e| {
                    invalid(&model_path, format!("cannot load the weights: {name}: {e}"))
                })?;
            }
        }
        Ok(Profile {
            dir: dir.to_path_buf(),
            file,
            net,
            varmap,
        })
    }

    /// Writes a profile folder: `profile.toml`, `model.safetensors` and `report.json`, each
    /// through a temporary file renamed into place.
    pub fn save(
        dir: &Path,
        file: &ProfileFile,
        varmap: &VarMap,
        report: &serde_json::Value,
    ) -> Result<(), ProfileError> {
        std::fs::create_dir_all(dir).map_err(|source| ProfileError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let model = dir.join("model.safetensors");
        save_weights(varmap, &model)?;
        write_profile_toml(dir, file)?;
        let report_text = serde_json::to_vec_pretty(report)
            .map_err(|e| invalid(&dir.join("report.json"), e.to_string()))?;
        write_file(&dir.join("report.json"), &report_text)
    }
}

impl Profile {
    /// Replaces the profile in `dir` (whose `profile.toml` is `old`, at version N) with a
    /// newly trained one, keeping the old: its `model.safetensors`, `profile.toml` and
    /// `report.json` are copied to `history/` as `model-vN.safetensors`, `profile-vN.toml` and
    /// `report-vN.json` first; then the new model is saved as version N + 1 (`file`'s own
    /// version is replaced). Returns the new version.
    pub fn save_as_next_version(
        dir: &Path,
        old: &ProfileFile,
        mut file: ProfileFile,
        varmap: &VarMap,
        report: &serde_json::Value,
    ) -> Result<u32, ProfileError> {
        let history = dir.join("history");
        std::fs::create_dir_all(&history).map_err(|source| ProfileError::Io {
            path: history.clone(),
            source,
        })?;
        let v = old.model_version;
        for (name, kept) in [
            ("model.safetensors", format!("model-v{v}.safetensors")),
            ("profile.toml", format!("profile-v{v}.toml")),
            ("report.json", format!("report-v{v}.json")),
        ] {
            let from = dir.join(name);
            if let Ok(bytes) = std::fs::read(&from) {
                write_file(&history.join(kept), &bytes)?;
            }
        }
        file.model_version = v + 1;
        Profile::save(dir, &file, varmap, report)?;
        Ok(file.model_version)
    }

    /// Saves an adapted model as the profile's next version: the current `model.safetensors`
    /// is kept as `history/model-v<N>.safetensors`, the new weights become the model and
    /// `model_version` becomes N + 1 (each file through a temporary file renamed into place).
    /// The profile in memory is updated to match. Returns the new version.
    pub fn save_new_version(&mut self, varmap: &VarMap, note: &str) -> Result<u32, ProfileError> {
        let file = write_new_version(&self.dir, &self.file, varmap, note)?;
        let current = self.dir.join("model.safetensors");
        crate::hgr::copy_vars(varmap, &self.varmap, 1.0)
            .map_err(|e| invalid(&current, e.to_string()))?;
        self.file = file;
        Ok(self.file.model_version)
    }

    /// Goes back to the previous model version (from `history/`), on disk and in memory; the
    /// model replaced is kept as `history/model-v<N>-reverted.safetensors`. An error, with
    /// nothing changed, when there is no earlier version.
    pub fn revert(&mut self) -> Result<u32, ProfileError> {
        let (file, _, varmap) = revert_version(&self.dir, &self.file)?;
        let current = self.dir.join("model.safetensors");
        crate::hgr::copy_vars(&varmap, &self.varmap, 1.0)
            .map_err(|e| invalid(&current, e.to_string()))?;
        self.file = file;
        Ok(self.file.model_version)
    }
}

/// Goes back on disk from the profile in `dir` (whose `profile.toml` is `file`, at version N)
/// to version N − 1 from `history/`: its weights, and its `profile-v(N−1).toml` where kept
/// (with `file`'s command settings, `[heli]` and `[ur5]`); the model replaced is kept as
/// `history/model-vN-reverted.safetensors`. Returns the file and the earlier network, built
/// and loaded, for the caller to put in use; touches nothing in memory, so it runs on a
/// worker. An error, with nothing changed, when there is no earlier version.
pub fn revert_version(
    dir: &Path,
    file: &ProfileFile,
) -> Result<(ProfileFile, QNetwork, VarMap), ProfileError> {
    let v = file.model_version;
    let history = dir.join("history");
    let previous = history.join(format!("model-v{}.safetensors", v.saturating_sub(1)));
    if v <= 1 || !previous.is_file() {
        return Err(invalid(
            &dir.join("profile.toml"),
            format!("model version {v} has no earlier version to revert to"),
        ));
    }
    let bytes = std::fs::read(&previous).map_err(|source| ProfileError::Io {
        path: previous.clone(),
        source,
    })?;
    // The earlier version's own profile.toml where it was kept (everything that went with its
    // model: its decider, its calibration check, its turn, its IMU pose), with the user's
    // command settings as they are now (hand edits since are not the model's).
    let previous_toml = history.join(format!("profile-v{}.toml", v - 1));
    let base = match std::fs::read_to_string(&previous_toml) {
        Ok(text) => {
            let mut f: ProfileFile = toml::from_str(&text)
                .map_err(|e| invalid(&previous_toml, e.to_string().replace('\n', " ")))?;
            f.heli = file.heli;
            f.ur5 = file.ur5;
            f
        }
        Err(_) => file.clone(),
    };
    let earlier = Profile::from_parts(
        dir,
        &toml::to_string_pretty(&base).unwrap_or_default(),
        &bytes,
    )?;
    let current = dir.join("model.safetensors");
    if let Ok(now) = std::fs::read(&current) {
        write_file(
            &history.join(format!("model-v{v}-reverted.safetensors")),
            &now,
        )?;
    }
    write_file(&current, &bytes)?;
    let mut reverted = base;
    reverted.model_version = v - 1;
    write_profile_toml(dir, &reverted)?;
    let _ = std::fs::remove_file(&previous);
    let _ = std::fs::remove_file(&previous_toml);
    Ok((reverted, earlier.net, earlier.varmap))
}

/// Writes `file` as `dir`'s `profile.toml`, atomically, with the comment lines of the file it
/// replaces kept before the same table or key ([`keep_comments`]): the user's notes survive
/// a new model version, a revert or a retrain.
fn write_profile_toml(dir: &Path, file: &ProfileFile) -> Result<(), ProfileError> {
    let path = dir.join("profile.toml");
    let text = toml::to_string_pretty(file).map_err(|e| invalid(&path, e.to_string()))?;
    let text = match std::fs::read_to_string(&path) {
        Ok(old) => keep_comments(&old, &text),
        Err(_) => text,
    };
    write_file(&path, text.as_bytes())
}

/// The table a TOML header line names (`[heli]`, `[[x]]`, `[onset.rest]`), None for any
/// other line (an array's row such as `[0.1, 0.2],` included).
fn table_header(line: &str) -> Option<&str> {
    let t = line.trim_start();
    let header = t.strip_prefix("[[").or_else(|| t.strip_prefix('['))?;
    let end = header.find(']')?;
    let name = header[..end].trim();
    let rest = header[end..].trim_start_matches(']').trim();
    let key_chars = |c: char| c.is_ascii_alphanumeric() || "_-.\" ".contains(c);
    (!name.is_empty() && name.chars().all(key_chars) && (rest.is_empty() || rest.starts_with('#')))
        .then_some(name)
}

/// What a TOML line anchors a comment to: a table header (`[heli]`), or a key within the
/// table it is in (`heli.travel_step_deg`); None for other lines (array items, blanks).
fn toml_anchor(line: &str, table: &mut String) -> Option<String> {
    let t = line.trim();
    if let Some(name) = table_header(line) {
        *table = name.to_string();
        return Some(format!("[{name}]"));
    }
    let key = t.split('=').next().filter(|_| t.contains('='))?.trim();
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '"');
    bare.then(|| format!("{table}.{key}"))
}

/// `new` (a serialised `profile.toml`) with the comment lines of `old` put back: each block of
/// comment lines before the same table header or key as in `old`; blocks whose anchor is gone,
/// and those at the end, at the end. Only whole `#` lines are inserted, so `new` reads the same.
pub fn keep_comments(old: &str, new: &str) -> String {
    let mut blocks: Vec<(Option<String>, Vec<&str>)> = Vec::new();
    let mut pending: Vec<&str> = Vec::new();
    let mut table = String::new();
    for line in old.lines() {
        if line.trim_start().starts_with('#') {
            pending.push(line);
            continue;
        }
        let anchor = toml_anchor(line, &mut table);
        if anchor.is_some() && !pending.is_empty() {
            blocks.push((anchor, std::mem::take(&mut pending)));
        }
    }
    if !pending.is_empty() {
        blocks.push((None, pending));
    }
    if blocks.is_empty() {
        return new.to_string();
    }
    let mut out = String::with_capacity(new.len() + old.len() / 4);
    let mut table = String::new();
    for line in new.lines() {
        if let Some(anchor) = toml_anchor(line, &mut table) {
            if let Some(i) = blocks
                .iter()
                .position(|(a, _)| a.as_deref() == Some(&anchor))
            {
                for c in blocks.remove(i).1 {
                    out.push_str(c);
                    out.push('\n');
                }
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    for (_, lines) in blocks {
        for c in lines {
            out.push_str(c);
            out.push('\n');
        }
    }
    out
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ProfileError> {
    use crate::session::SessionError;
    crate::session::write_atomically(path, bytes).map_err(|e| match e {
        SessionError::Io { path, source } => ProfileError::Io { path, source },
        // The other variants already carry the path in their message.
        other => invalid(
            path,
            other
                .to_string()
                .replacen(&format!("{}: ", path.display()), "", 1),
        ),
    })
}

/// Writes `varmap` as the next model version of the profile in `dir` whose `profile.toml`
/// is `file` (as it should be saved, at its present `model_version` N): the weights in use go
/// to `history/model-vN.safetensors` and the `profile.toml` on disk to
/// `history/profile-vN.toml`, the new ones become `model.safetensors` and the file says
/// version N + 1, each written through a temporary file. Touches nothing in memory, so it
/// runs on a worker; the caller puts the returned file (and the weights) in use.
pub fn write_new_version(
    dir: &Path,
    file: &ProfileFile,
    varmap: &VarMap,
    note: &str,
) -> Result<ProfileFile, ProfileError> {
    let history = dir.join("history");
    std::fs::create_dir_all(&history).map_err(|source| ProfileError::Io {
        path: history.clone(),
        source,
    })?;
    let current = dir.join("model.safetensors");
    let kept = history.join(format!("model-v{}.safetensors", file.model_version));
    let old = std::fs::read(&current).map_err(|source| ProfileError::Io {
        path: current.clone(),
        source,
    })?;
    write_file(&kept, &old)?;
    // The file that went with those weights, as written (a revert puts it back).
    if let Ok(text) = std::fs::read(dir.join("profile.toml")) {
        write_file(
            &history.join(format!("profile-v{}.toml", file.model_version)),
            &text,
        )?;
    }
    save_weights(varmap, &current)?;
    let mut next = file.clone();
    next.model_version += 1;
    next.trained_on = format!("{} + v{}: {note}", file.trained_on, next.model_version);
    write_profile_toml(dir, &next)?;
    Ok(next)
}

/// Writes `varmap` to `path` atomically ([`crate::atomic::write_atomically_with`]), readable as
/// any other profile file (candle's writer makes its temporary file owner-only: 0600).
fn save_weights(varmap: &VarMap, path: &Path) -> Result<(), ProfileError> {
    crate::atomic::write_atomically_with(path, |tmp| {
        varmap
            .save(tmp)
            .map_err(|e| std::io::Error::other(format!("cannot save the weights: {e}")))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(tmp, std::fs::Permissions::from_mode(0o644))?;
        }
        Ok(())
    })
    .map_err(|e| ProfileError::Io {
        path: e.path,
        source: e.source,
    })
}

/// `profile.toml`'s text with its `[NAME]` table (and `[NAME.…]` subtables) replaced by
/// `value`'s, everything else kept as written: the user's comments and hand edits survive a
/// `profile sync` or `profile onset`. The new table goes at the end (tables may come in any
/// order); the result must read back as `expected`, the file with the new table, or nothing is
/// returned. `path` names the file in the error.
pub fn with_table<T: Serialize>(
    path: &Path,
    text: &str,
    name: &str,
    value: &T,
    expected: &ProfileFile,
) -> Result<String, ProfileError> {
    #[derive(Serialize)]
    struct One<'a, T: Serialize> {
        #[serde(flatten)]
        table: std::collections::BTreeMap<&'a str, &'a T>,
    }
    let ours = |line: &str| -> Option<bool> {
        let h = table_header(line)?;
        Some(h == name || h.starts_with(&format!("{name}.")))
    };
    let mut kept = String::with_capacity(text.len());
    let mut inside = false;
    for line in text.split_inclusive('\n') {
        if let Some(is_ours) = ours(line) {
            inside = is_ours;
        }
        if !inside {
            kept.push_str(line);
        }
    }
    let table = toml::to_string_pretty(&One {
        table: std::iter::once((name, value)).collect(),
    })
    .map_err(|e| invalid(path, e.to_string()))?;
    let mut out = kept.trim_end().to_string();
    out.push_str("\n\n");
    out.push_str(&table);
    let back: ProfileFile = toml::from_str(&out).map_err(|e| invalid(path, e.to_string()))?;
    if &back != expected {
        return Err(invalid(
            path,
            format!("[{name}] could not be replaced without changing the rest of the file"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rewritten_profile_keeps_its_comments_before_the_same_table_and_key() {
        let old = "# top note\nuser = \"a\"\n\n# the helicopter\n[heli]\n# steps\ntravel_step_deg = 30.0\n# at the end\n";
        let file = crate::console::bundled::DEMO_PROFILE_TOML;
        let parsed: ProfileFile = toml::from_str(file).expect("demo");
        let new = toml::to_string_pretty(&parsed).expect("TOML");
        assert!(!new.contains('#'), "the serialiser writes no comments");
        let kept = keep_comments(old, &new);
        let back: ProfileFile = toml::from_str(&kept).expect("still TOML");
        assert_eq!(back, parsed, "comments change nothing");
        for c in ["# top note", "# the helicopter", "# steps", "# at the end"] {
            assert!(kept.contains(c), "{c}: {kept}");
        }
        let at = |needle: &str| kept.find(needle).expect(needle);
        assert!(at("# the helicopter") < at("[heli]"));
        assert!(at("# steps") < at("travel_step_deg") && at("[heli]") < at("# steps"));
        assert!(at("# top note") < at("user ="));
        // The demo's own comments survive its own rewrite.
        let again = keep_comments(file, &new);
        for line in file.lines().filter(|l| l.trim_start().starts_with('#')) {
            assert!(again.contains(line), "{line}");
        }
    }

    #[test]
    fn a_replaced_table_keeps_the_comments_and_the_rest_as_written() {
        let text = crate::console::bundled::DEMO_PROFILE_TOML;
        let file: ProfileFile = toml::from_str(text).expect("the demo profile");
        let mut expected = file.clone();
        // A table that is there (ur5) is replaced; the comment above [heli] survives.
        let ur5 = crate::control::ur5::Ur5Mapping {
            angle_limit_deg: 5.0,
            ..Default::default()
        };
        expected.ur5 = Some(ur5);
        let out = with_table(Path::new("p.toml"), text, "ur5", &ur5, &expected).expect("replaced");
        assert!(out.contains("# The user's command settings"), "{out}");
        assert_eq!(out.matches("[ur5]").count(), 1);
        let back: ProfileFile = toml::from_str(&out).expect("reads back");
        assert_eq!(back, expected);
        // An array's rows are not headers.
        assert_eq!(table_header("    [0.1, 0.2],"), None);
        assert_eq!(table_header("[onset.rest] # level"), Some("onset.rest"));
        // Asked to store something other than the file it should become: refused.
        assert!(with_table(Path::new("p.toml"), text, "ur5", &ur5, &file).is_err());
    }
}
