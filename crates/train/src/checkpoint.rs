//! Checkpoints, written atomically: each is a directory `checkpoints/iter-NNNNNN/` built under a
//! temporary name, its files synced, then renamed into place; `checkpoints/latest` names the
//! newest and is itself replaced by a rename. A crash, Ctrl-C or `kill -9` at any moment
//! leaves the previous checkpoint whole and `latest` pointing at a whole one. A run keeps its
//! newest [`MIN_KEEP`] checkpoints at least, so that there is one to fall back to.
//!
//! | file | holds |
//! |---|---|
//! | `model.bpk` | the network's parameters (burnpack) |
//! | `optimizer.bin` | Adam's moments (`adam::Adam::to_bytes`) |
//! | `policy.json` | what acting needs: the network's shape and the env settings it was trained with |
//! | `trainer.json` | iteration, env steps, KL coefficient, value statistics, random streams, the carried LSTM states and the envs' snapshot |
//! | `config.toml` | the run's resolved config |
//! | `digest.json` | every file above: its length in bytes and its SHA-256 (the `sha2` crate), written last |
//!
//! A policy for evaluation needs only `model.bpk` and `policy.json`.
//!
//! # Torn checkpoints
//!
//! A disk that fills up, a copy cut short or a bad sector can still leave a checkpoint torn
//! after it was written. Before a checkpoint is used ([`find`], [`locate`], [`load_policy`],
//! [`resume`]) [`verify`] checks every file `digest.json` lists: a file that is missing,
//! empty, shorter or longer than recorded, or whose SHA-256 differs (bytes overwritten in
//! place), makes the checkpoint torn. A checkpoint written before digests were kept (no
//! `digest.json`: the committed `results/train/*/checkpoint` folders) is only checked for a
//! `model.bpk` and a `policy.json` and for none of its files being empty, and loads as before.
//!
//! Given a run directory, a torn newest checkpoint is passed over for the newest whole one
//! before it, and stderr says which file was torn and which checkpoint is used instead;
//! resuming from it trains again, identically, the iterations after it. A run with no whole
//! checkpoint left is refused with an error naming each torn file. A checkpoint directory
//! given directly is used only when it is whole; a torn one is refused naming the file and
//! what is wrong with it.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use activepose_env::EnvConfig;
use activepose_env::vector::VecEnvSnapshot;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::TrainError;
use crate::config::TrainConfig;
use crate::learner::{Learner, Network};
use crate::rollout::CollectorState;
use crate::shape::NetShape;
use crate::trainer::{Trainer, TrainerState, adam_settings};

/// The folder of a run's checkpoints.
pub const CHECKPOINTS: &str = "checkpoints";
/// The file naming the newest checkpoint.
pub const LATEST: &str = "latest";
/// The file of a checkpoint recording its other files' lengths and SHA-256s ([`DigestFile`]),
/// written after them.
pub const DIGEST: &str = "digest.json";
/// The files of a checkpoint that `digest.json` covers, in the order they are written.
pub const FILES: [&str; 5] =
    ["model.bpk", "optimizer.bin", "policy.json", "trainer.json", "config.toml"];
/// The files acting needs; a checkpoint without one of them is torn, digest or not.
const POLICY_FILES: [&str; 2] = ["model.bpk", "policy.json"];
/// The fewest checkpoints [`save`] keeps, whatever it is asked: the newest, and a whole one
/// before it to fall back to should the newest be torn.
pub const MIN_KEEP: usize = 2;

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

/// `digest.json`: each file of a checkpoint, by name.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DigestFile {
    /// The files' lengths and SHA-256s.
    pub files: BTreeMap<String, FileDigest>,
}

/// One file's entry in `digest.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDigest {
    /// Its length.
    pub bytes: u64,
    /// Its SHA-256, 64 lowercase hex digits.
    pub sha256: String,
}

impl DigestFile {
    /// The digest of `files` (name and contents).
    pub fn of<'a>(files: impl IntoIterator<Item = (&'a str, &'a [u8])>) -> Self {
        let files = files
            .into_iter()
            .map(|(name, bytes)| {
                let entry = FileDigest { bytes: bytes.len() as u64, sha256: sha256_hex(bytes) };
                (name.to_owned(), entry)
            })
            .collect();
        Self { files }
    }
}

/// The SHA-256 of `bytes` in lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// A file of a checkpoint that is not what it should be: what makes the checkpoint torn.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Torn {
    /// The file (or the checkpoint's folder, when that is missing).
    pub file: PathBuf,
    /// What is wrong with it.
    pub problem: String,
}

impl fmt::Display for Torn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file.display(), self.problem)
    }
}

fn torn(file: &Path, problem: impl Into<String>) -> Torn {
    Torn { file: file.to_owned(), problem: problem.into() }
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
/// of every output folder, [`activepose_output::files::write_atomically`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    activepose_output::files::write_atomically(path, bytes).map_err(io(path))
}

/// The directory name of iteration `iteration`'s checkpoint.
pub fn name_of(iteration: u64) -> String {
    format!("iter-{iteration:06}")
}

/// Saves `trainer` under `run_dir/checkpoints/` (its [`FILES`], then their [`DIGEST`]), points
/// `latest` at it and keeps the newest `keep` checkpoints, [`MIN_KEEP`] at least. Returns the
/// checkpoint's directory.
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
    let files = checkpoint_files(trainer)?;
    for (name, bytes) in &files {
        write_synced(&partial.join(name), bytes)?;
    }
    let digest = DigestFile::of(files.iter().map(|(name, bytes)| (*name, bytes.as_slice())));
    write_synced(&partial.join(DIGEST), &to_json(&digest)?)?;
    let dir = root.join(&name);
    if dir.exists() {
        fs::remove_dir_all(&dir).map_err(io(&dir))?;
    }
    fs::rename(&partial, &dir).map_err(io(&dir))?;
    write_atomically(&root.join(LATEST), format!("{name}\n").as_bytes())?;
    prune(&root, &name, keep)?;
    Ok(dir)
}

/// The files of `trainer`'s checkpoint, named as [`FILES`] names them, in its order.
fn checkpoint_files(trainer: &Trainer) -> Result<[(&'static str, Vec<u8>); 5], TrainError> {
    let learner = trainer.learner();
    let config = trainer.config();
    let info = PolicyInfo {
        shape: *learner.shape(),
        env: config.env.clone(),
        scene: config.scene.clone(),
        iteration: trainer.iteration(),
        env_steps: trainer.env_steps(),
        seed: config.seed,
    };
    let file = TrainerFile {
        trainer: trainer.state(),
        collector: trainer.collector().state(),
        envs: trainer.collector().envs().snapshot(),
    };
    let toml = toml::to_string(config).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    let [model, optimizer, policy, trainer_json, config_toml] = FILES;
    Ok([
        (model, learner.model_bytes()?),
        (optimizer, learner.optimizer_bytes()?),
        (policy, to_json(&info)?),
        (trainer_json, to_json(&file)?),
        (config_toml, toml.into_bytes()),
    ])
}

/// The names of the checkpoints under `root`, oldest first (none when `root` cannot be read).
fn checkpoint_names(root: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(root)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("iter-"))
        .collect();
    names.sort();
    names
}

/// Removes the checkpoints after `current` (a resumed run's torn newest, made again) and all
/// but the newest `keep` (at least [`MIN_KEEP`]) of the others; never `current`.
fn prune(root: &Path, current: &str, keep: usize) -> Result<(), TrainError> {
    let (kept, later): (Vec<String>, Vec<String>) =
        checkpoint_names(root).into_iter().partition(|n| n.as_str() <= current);
    let excess = kept.len().saturating_sub(keep.max(MIN_KEEP));
    for name in kept.into_iter().take(excess).chain(later) {
        if name != current {
            let dir = root.join(&name);
            fs::remove_dir_all(&dir).map_err(io(&dir))?;
        }
    }
    Ok(())
}

/// Checks the checkpoint `dir` against its `digest.json` (see the module docs): the first
/// file found torn, if any.
///
/// # Errors
/// The torn file and what is wrong with it.
pub fn verify(dir: &Path) -> Result<(), Torn> {
    if !dir.is_dir() {
        return Err(torn(dir, "no such checkpoint folder"));
    }
    let digest_path = dir.join(DIGEST);
    if !digest_path.exists() {
        return verify_undigested(dir);
    }
    let digest: DigestFile = fs::read_to_string(&digest_path)
        .map_err(|e| e.to_string())
        .and_then(|text| serde_json::from_str(&text).map_err(|e| e.to_string()))
        .map_err(|e| torn(&digest_path, format!("not a readable digest ({e})")))?;
    if let Some(name) = POLICY_FILES.iter().find(|n| !digest.files.contains_key(**n)) {
        return Err(torn(&digest_path, format!("lists no {name}")));
    }
    for (name, entry) in &digest.files {
        verify_file(&dir.join(name), entry)?;
    }
    Ok(())
}

/// Checks one file against its entry in `digest.json`.
fn verify_file(path: &Path, entry: &FileDigest) -> Result<(), Torn> {
    let bytes = match fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(torn(path, format!("missing (digest.json lists {} bytes)", entry.bytes)));
        }
        Err(e) => return Err(torn(path, format!("unreadable ({e})"))),
    };
    let (have, want) = (bytes.len() as u64, entry.bytes);
    if have == 0 && want > 0 {
        return Err(torn(path, format!("empty (digest.json lists {want} bytes)")));
    }
    if have < want {
        return Err(torn(path, format!("truncated: {have} of the {want} bytes digest.json lists")));
    }
    if have != want {
        return Err(torn(path, format!("{have} bytes, but digest.json lists {want}")));
    }
    if sha256_hex(&bytes) != entry.sha256 {
        return Err(torn(
            path,
            "its bytes differ from those written (its SHA-256 is not the one digest.json lists)",
        ));
    }
    Ok(())
}

/// Checks a checkpoint written before digests were kept: its policy's files are there and no
/// file is empty.
fn verify_undigested(dir: &Path) -> Result<(), Torn> {
    for name in FILES {
        let path = dir.join(name);
        match fs::metadata(&path) {
            Ok(meta) if meta.len() == 0 => return Err(torn(&path, "empty (zero bytes)")),
            Ok(_) => {}
            Err(_) if POLICY_FILES.contains(&name) => return Err(torn(&path, "missing")),
            Err(_) => {}
        }
    }
    Ok(())
}

/// The checkpoint to use, found by [`find`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// The whole checkpoint.
    pub dir: PathBuf,
    /// What was passed over as torn, newest first: the run's newer checkpoints (and its
    /// `latest` when unreadable); empty when the newest is whole.
    pub passed_over: Vec<Torn>,
}

impl Found {
    /// What stderr says when torn checkpoints were passed over: each torn file and the
    /// checkpoint used instead (`None` when none was passed over).
    pub fn fallback_note(&self) -> Option<String> {
        (!self.passed_over.is_empty()).then(|| {
            format!(
                "activepose-train: torn checkpoint passed over ({}); using {} instead",
                list(&self.passed_over),
                self.dir.display()
            )
        })
    }

    /// Says [`Found::fallback_note`] and `then` on stderr, once per process for each note
    /// (evaluation loads a policy per episode).
    fn say_fallback(&self, then: &str) {
        static SAID: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
        if let Some(note) = self.fallback_note().map(|note| note + then) {
            let mut said = SAID.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            if said.insert(note.clone()) {
                eprintln!("{note}");
            }
        }
    }
}

/// Torn files, `; `-separated.
fn list(torn: &[Torn]) -> String {
    torn.iter().map(Torn::to_string).collect::<Vec<_>>().join("; ")
}

/// Whether `path` is a checkpoint's folder rather than a run's.
fn is_checkpoint(path: &Path) -> bool {
    [POLICY_FILES[0], POLICY_FILES[1], DIGEST].iter().any(|name| path.join(name).exists())
}

/// The newest whole checkpoint of a run directory, passing over torn ones; or `path` itself
/// when it is a whole checkpoint. Says nothing ([`locate`] and [`resume`] say what was passed
/// over).
///
/// # Errors
/// No checkpoint there, a torn checkpoint given directly (naming the file and what is wrong),
/// or a run whose checkpoints are all torn (naming each torn file).
pub fn find(path: &Path) -> Result<Found, TrainError> {
    if is_checkpoint(path) {
        verify(path).map_err(|torn| {
            TrainError::Checkpoint(format!("{} is torn: {torn}", path.display()))
        })?;
        return Ok(Found { dir: path.to_owned(), passed_over: Vec::new() });
    }
    let (candidates, mut passed_over) = candidates(path)?;
    for dir in candidates {
        match verify(&dir) {
            Ok(()) => return Ok(Found { dir, passed_over }),
            Err(torn) => passed_over.push(torn),
        }
    }
    Err(TrainError::Checkpoint(format!(
        "{} has no whole checkpoint left: {}",
        path.display(),
        list(&passed_over)
    )))
}

/// A run's checkpoints to try, newest first: the one `latest` names, then those before it;
/// every one, newest first, when `latest` is unreadable or empty (and that noted as torn).
fn candidates(run_dir: &Path) -> Result<(Vec<PathBuf>, Vec<Torn>), TrainError> {
    let root = run_dir.join(CHECKPOINTS);
    let latest = root.join(LATEST);
    let names = checkpoint_names(&root);
    let (newest, passed_over) = match fs::read_to_string(&latest) {
        Ok(name) if !name.trim().is_empty() => (Some(name.trim().to_owned()), Vec::new()),
        Ok(_) if !names.is_empty() => (None, vec![torn(&latest, "empty")]),
        Err(e) if !names.is_empty() => (None, vec![torn(&latest, format!("unreadable ({e})"))]),
        read => {
            let why = read.map_or_else(|e| e.to_string(), |_| "empty".to_owned());
            return Err(TrainError::Checkpoint(format!(
                "{} holds no checkpoint (no model.bpk, and {}: {why})",
                run_dir.display(),
                latest.display()
            )));
        }
    };
    let older: Vec<String> =
        names.into_iter().rev().filter(|n| newest.as_ref().is_none_or(|m| n < m)).collect();
    let dirs = newest.into_iter().chain(older).map(|n| root.join(n)).collect();
    Ok((dirs, passed_over))
}

/// The newest whole checkpoint of a run directory, or `path` itself when it is a whole
/// checkpoint ([`find`]); stderr says which torn checkpoints were passed over.
///
/// # Errors
/// As [`find`].
pub fn locate(path: &Path) -> Result<PathBuf, TrainError> {
    let found = find(path)?;
    found.say_fallback("");
    Ok(found.dir)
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

/// What the policy of the checkpoint at `path` (a checkpoint, or a run's newest whole one,
/// [`find`]) was trained with, without reading its network.
///
/// # Errors
/// As [`find`], or an unreadable `policy.json`.
pub fn policy_info(path: &Path) -> Result<PolicyInfo, TrainError> {
    read_policy_info(&find(path)?.dir.join("policy.json"))
}

/// Reads a checkpoint's policy: its network (without optimizer state) and [`PolicyInfo`].
///
/// # Errors
/// A torn checkpoint (naming the file and what is wrong, [`verify`]), or unreadable files.
pub fn load_policy(checkpoint: &Path) -> Result<(Learner, PolicyInfo), TrainError> {
    verify(checkpoint).map_err(|torn| {
        TrainError::Checkpoint(format!("{} is torn: {torn}", checkpoint.display()))
    })?;
    read_policy(checkpoint)
}

/// [`load_policy`] of a checkpoint already verified.
pub(crate) fn read_policy(checkpoint: &Path) -> Result<(Learner, PolicyInfo), TrainError> {
    let info = read_policy_info(&checkpoint.join("policy.json"))?;
    let model = read(&checkpoint.join("model.bpk"))?;
    let learner = Learner::from_bytes(info.shape, Default::default(), &model, None)?;
    Ok((learner, info))
}

/// Puts the newest whole checkpoint of `run_dir` into `trainer` (built from the same config):
/// a torn newest one is passed over, saying so on stderr ([`find`]). Returns the checkpoint
/// used.
///
/// # Errors
/// No whole checkpoint, a checkpoint of another config, or unreadable files.
pub fn resume(run_dir: &Path, trainer: &mut Trainer) -> Result<PathBuf, TrainError> {
    let found = find(run_dir)?;
    found.say_fallback(" (the iterations after it are trained again)");
    let dir = found.dir;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_is_the_standards() {
        // FIPS 180-2's example "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn prune_keeps_two_at_least_and_drops_checkpoints_after_the_current_one() {
        let root = std::env::temp_dir().join(format!("activepose-prune-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        for i in 1..=4 {
            fs::create_dir_all(root.join(name_of(i))).unwrap();
        }
        fs::create_dir_all(root.join(".iter-000005.partial")).unwrap();
        prune(&root, &name_of(3), 1).unwrap();
        let mut left: Vec<String> = fs::read_dir(&root)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [".iter-000005.partial", "iter-000002", "iter-000003"]);
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_digest_names_what_is_wrong_with_each_file() {
        let dir = std::env::temp_dir().join(format!("activepose-verify-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let (model, policy) = (b"0123456789".as_slice(), b"{}".as_slice());
        fs::write(dir.join("model.bpk"), model).unwrap();
        fs::write(dir.join("policy.json"), policy).unwrap();
        let digest = DigestFile::of([("model.bpk", model), ("policy.json", policy)]);
        fs::write(dir.join(DIGEST), to_json(&digest).unwrap()).unwrap();
        verify(&dir).unwrap();
        let problem = |bytes: &[u8]| {
            fs::write(dir.join("model.bpk"), bytes).unwrap();
            let torn = verify(&dir).unwrap_err();
            assert_eq!(torn.file, dir.join("model.bpk"));
            torn.problem
        };
        assert_eq!(problem(b""), "empty (digest.json lists 10 bytes)");
        assert_eq!(problem(b"0123"), "truncated: 4 of the 10 bytes digest.json lists");
        assert_eq!(problem(b"0123456789ab"), "12 bytes, but digest.json lists 10");
        assert!(problem(b"0123x56789").contains("SHA-256"));
        fs::remove_file(dir.join("model.bpk")).unwrap();
        assert_eq!(verify(&dir).unwrap_err().problem, "missing (digest.json lists 10 bytes)");
        fs::write(dir.join(DIGEST), b"{\"files\":").unwrap();
        let torn = verify(&dir).unwrap_err();
        assert_eq!(torn.file, dir.join(DIGEST));
        assert!(torn.problem.starts_with("not a readable digest"), "{torn}");
        fs::remove_dir_all(&dir).unwrap();
    }
}
