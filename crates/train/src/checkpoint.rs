//! Checkpoints, written atomically: each is a directory `checkpoints/iter-NNNNNN/` built under a
//! temporary name, its files synced, then renamed into place; `checkpoints/latest` names the
//! newest and is itself replaced by a rename. A crash, Ctrl-C or `kill -9` at any moment
//! leaves the previous checkpoint whole and `latest` pointing at a whole one.
//!
//! | file | holds |
//! |---|---|
//! | `model.bpk` | the network's parameters (burnpack) |
//! | `optimizer.bin` | Adam's moments (`adam::Adam::to_bytes`) |
//! | `policy.json` | what acting needs: the network's shape and the env settings it was trained with |
//! | `trainer.json` | iteration, env steps, KL coefficient, value statistics, random streams, the carried LSTM states and the envs' snapshot |
//! | `config.toml` | the run's resolved config |
//!
//! A policy for evaluation needs only `model.bpk` and `policy.json`.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use activepose_env::EnvConfig;
use activepose_env::vector::VecEnvSnapshot;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::config::TrainConfig;
use crate::learner::{Learner, Network};
use crate::model::NetShape;
use crate::rollout::CollectorState;
use crate::trainer::{Trainer, TrainerState, adam_settings};

/// The folder of a run's checkpoints.
pub const CHECKPOINTS: &str = "checkpoints";
/// The file naming the newest checkpoint.
pub const LATEST: &str = "latest";

/// What acting with a checkpoint needs besides the parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyInfo {
    /// The network's sizes.
    pub shape: NetShape,
    /// The env settings of training (padding, action space, masking, reward).
    pub env: EnvConfig,
    /// The training scene.
    pub scene: String,
    /// Iterations trained.
    pub iteration: u64,
    /// Env steps trained.
    pub env_steps: u64,
    /// The training seed.
    pub seed: u64,
}

/// `trainer.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerFile {
    /// The trainer's counters and streams.
    pub trainer: TrainerState,
    /// The collector's carried state.
    pub collector: CollectorState,
    /// The envs.
    pub envs: VecEnvSnapshot,
}

/// Turns an I/O error on `path` into a [`TrainError::Io`] naming the file.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> TrainError + '_ {
    move |source| TrainError::Io { path: path.display().to_string(), source }
}

/// Writes `bytes` to `path` and syncs it (the files of a checkpoint's partial folder, which is
/// renamed into place once they are all written).
fn write_synced(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let mut file = fs::File::create(path).map_err(io(path))?;
    file.write_all(bytes).map_err(io(path))?;
    file.sync_all().map_err(io(path))
}

/// Writes `bytes` to `path` atomically (a synced temporary file renamed over it: the writer
/// of every output folder, [`activepose_eval::output::write_atomically`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    activepose_eval::output::write_atomically(path, bytes).map_err(io(path))
}

/// The directory name of iteration `iteration`'s checkpoint.
pub fn name_of(iteration: u64) -> String {
    format!("iter-{iteration:06}")
}

/// Saves `trainer` under `run_dir/checkpoints/`, points `latest` at it and keeps the newest
/// `keep` checkpoints. Returns the checkpoint's directory.
///
/// # Errors
/// File errors, or a burn record error.
pub fn save(run_dir: &Path, trainer: &Trainer, keep: usize) -> Result<PathBuf, TrainError> {
    let root = run_dir.join(CHECKPOINTS);
    fs::create_dir_all(&root).map_err(io(&root))?;
    let name = name_of(trainer.iteration());
    let partial = root.join(format!(".{name}.partial"));
    if partial.exists() {
        fs::remove_dir_all(&partial).map_err(io(&partial))?;
    }
    fs::create_dir(&partial).map_err(io(&partial))?;
    let learner = trainer.learner();
    let config = trainer.config();
    write_synced(&partial.join("model.bpk"), &learner.model_bytes()?)?;
    write_synced(&partial.join("optimizer.bin"), &learner.optimizer_bytes()?)?;
    let info = PolicyInfo {
        shape: *learner.shape(),
        env: config.env.clone(),
        scene: config.scene.clone(),
        iteration: trainer.iteration(),
        env_steps: trainer.env_steps(),
        seed: config.seed,
    };
    write_synced(&partial.join("policy.json"), &to_json(&info)?)?;
    let file = TrainerFile {
        trainer: trainer.state(),
        collector: trainer.collector().state(),
        envs: trainer.collector().envs().snapshot(),
    };
    write_synced(&partial.join("trainer.json"), &to_json(&file)?)?;
    let toml = toml::to_string(config).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    write_synced(&partial.join("config.toml"), toml.as_bytes())?;
    let dir = root.join(&name);
    if dir.exists() {
        fs::remove_dir_all(&dir).map_err(io(&dir))?;
    }
    fs::rename(&partial, &dir).map_err(io(&dir))?;
    write_atomically(&root.join(LATEST), format!("{name}\n").as_bytes())?;
    prune(&root, &name, keep)?;
    Ok(dir)
}

/// Removes all but the newest `keep` checkpoints (never `current`).
fn prune(root: &Path, current: &str, keep: usize) -> Result<(), TrainError> {
    let mut names: Vec<String> = fs::read_dir(root)
        .map_err(io(root))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("iter-"))
        .collect();
    names.sort();
    let excess = names.len().saturating_sub(keep.max(1));
    for name in names.into_iter().take(excess) {
        if name != current {
            let dir = root.join(&name);
            fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
    }
    Ok(())
}

/// The newest checkpoint of a run directory, or `path` itself when it is a checkpoint.
///
/// # Errors
/// No checkpoint there.
pub fn locate(path: &Path) -> Result<PathBuf, TrainError> {
    if path.join("model.bpk").is_file() {
        return Ok(path.to_owned());
    }
    let latest = path.join(CHECKPOINTS).join(LATEST);
    let name = fs::read_to_string(&latest).map_err(|e| {
        TrainError::Checkpoint(format!(
            "{} holds no checkpoint (no model.bpk, and {}: {e})",
            path.display(),
            latest.display()
        ))
    })?;
    Ok(path.join(CHECKPOINTS).join(name.trim()))
}

fn read(path: &Path) -> Result<Vec<u8>, TrainError> {
    fs::read(path).map_err(io(path))
}

fn parse<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, TrainError> {
    let text = fs::read_to_string(path).map_err(io(path))?;
    serde_json::from_str(&text)
        .map_err(|e| TrainError::Checkpoint(format!("{}: {e}", path.display())))
}

/// A checkpoint's `policy.json`. One written before env versions were recorded (its env
/// settings have no `version`) was trained on crowd_pose_v4 and is read as such.
fn read_policy_info(path: &Path) -> Result<PolicyInfo, TrainError> {
    let mut info: PolicyInfo = parse(path)?;
    let text = fs::read_to_string(path).map_err(io(path))?;
    let raw: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| TrainError::Checkpoint(format!("{}: {e}", path.display())))?;
    if raw.pointer("/env/version").is_none() {
        info.env = info.env.crowd_pose_v4();
    }
    Ok(info)
}

/// Reads a checkpoint's policy: its network (without optimizer state) and [`PolicyInfo`].
///
/// # Errors
/// Missing or unreadable files.
pub fn load_policy(checkpoint: &Path) -> Result<(Learner, PolicyInfo), TrainError> {
    let info = read_policy_info(&checkpoint.join("policy.json"))?;
    let model = read(&checkpoint.join("model.bpk"))?;
    let learner = Learner::from_bytes(info.shape, Default::default(), &model, None)?;
    Ok((learner, info))
}

/// Puts the newest checkpoint of `run_dir` into `trainer` (built from the same config).
///
/// # Errors
/// No checkpoint, a checkpoint of another config, or unreadable files.
pub fn resume(run_dir: &Path, trainer: &mut Trainer) -> Result<PathBuf, TrainError> {
    let dir = locate(run_dir)?;
    let saved =
        fs::read_to_string(dir.join("config.toml")).map_err(io(&dir.join("config.toml")))?;
    let saved_table: toml::Table = toml::from_str(&saved).map_err(|e| {
        TrainError::Checkpoint(format!("{}: {e}", dir.join("config.toml").display()))
    })?;
    if saved_table.get("env").and_then(|env| env.get("version")).is_none() {
        return Err(TrainError::Checkpoint(format!(
            "{} was made on crowd_pose_v4, before env versions were recorded; this version \
             resumes only runs that name theirs (evaluate its policy with env_version = \
             \"crowd_pose_v4\", or start the run afresh)",
            dir.display()
        )));
    }
    let saved: TrainConfig = toml::from_str(&saved).map_err(|e| {
        TrainError::Checkpoint(format!("{}: {e}", dir.join("config.toml").display()))
    })?;
    if saved != *trainer.config() {
        return Err(TrainError::Checkpoint(format!(
            "{} was made with another config; resume with the config it was made with",
            dir.display()
        )));
    }
    if !dir.join("optimizer.bin").exists() && dir.join("optimizer.bpk").exists() {
        return Err(TrainError::Checkpoint(format!(
            "{} holds burn's optimizer.bpk, written before activepose kept Adam's moments in \
             optimizer.bin: its run cannot be resumed by this version (its policy still \
             evaluates); start the run afresh",
            dir.display()
        )));
    }
    let file: TrainerFile = parse(&dir.join("trainer.json"))?;
    let info = read_policy_info(&dir.join("policy.json"))?;
    let learner = Learner::from_bytes(
        info.shape,
        adam_settings(trainer.config()),
        &read(&dir.join("model.bpk"))?,
        Some(&read(&dir.join("optimizer.bin"))?),
    )?;
    trainer.restore(learner, file.trainer, file.collector, &file.envs)?;
    Ok(dir)
}

fn to_json<T: Serialize>(value: &T) -> Result<Vec<u8>, TrainError> {
    serde_json::to_vec(value).map_err(|e| TrainError::Checkpoint(e.to_string()))
}
