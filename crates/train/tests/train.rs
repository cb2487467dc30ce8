//! End-to-end tests of the trainer on a tiny run: the files it writes, finite losses,
//! determinism, resume (from a torn checkpoint's predecessor too), and a checkpoint driving
//! the env as a policy.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use activepose_baselines::Policy;
use activepose_env::{CrowdPoseEnv, RewardKind};
use activepose_sim::scene::Scene;
use activepose_train::checkpoint::{self, DigestFile};
use activepose_train::config::TrainConfig;
use activepose_train::policy::{ActionChoice, LearnedPolicy};
use activepose_train::run::{RunOptions, train, train_until};
use activepose_train::wdl_head::WdlHead;

fn tiny(seed: u64) -> TrainConfig {
    let mut c = TrainConfig {
        seed,
        hidden: 16,
        threads: 2,
        total_env_steps: 3 * 2 * 5, // 3 iterations of 2 instances x 5 steps
        checkpoint_every: 1,
        ..TrainConfig::default()
    };
    c.env.world.cameras = 2;
    c.env.max_episode_steps = 7; // episodes end inside the run
    c.env.reward = RewardKind::Ctcr;
    c.ppo.instances = 2;
    c.ppo.fragment_steps = 5;
    c.ppo.minibatch_sequences = 2;
    c.ppo.epochs = 2;
    c
}

fn scene() -> Arc<Scene> {
    Arc::new(Scene::builtin("blank").unwrap())
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("activepose-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn options(out: &Path, resume: bool, max_iterations: Option<u64>) -> RunOptions {
    RunOptions { out: out.to_owned(), resume, command: "test".into(), max_iterations }
}

/// metrics.csv without its wall-time columns (SPS and the timings).
fn metrics_without_times(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let timing: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.contains("SPS") || h.starts_with("time/"))
        .map(|(i, _)| i)
        .collect();
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| !timing.contains(i))
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

fn final_model(dir: &Path) -> Vec<u8> {
    let latest = std::fs::read_to_string(dir.join("checkpoints/latest")).unwrap();
    std::fs::read(dir.join("checkpoints").join(latest.trim()).join("model.bpk")).unwrap()
}

#[test]
fn a_smoke_run_writes_its_files_with_finite_losses() {
    let dir = fresh_dir("smoke");
    let mut seen = Vec::new();
    let summary =
        train(tiny(1), scene(), &options(&dir, false, None), |m| seen.push(m.clone())).unwrap();
    assert_eq!(summary.iterations, 3);
    assert_eq!(summary.env_steps, 30);
    assert!(summary.finished);
    // The record names the trainer's commit: 12 hex digits (and -dirty), or unknown.
    let commit = summary.binary_commit.trim_end_matches("-dirty");
    let hex = commit.len() == 12 && commit.chars().all(|c| c.is_ascii_hexdigit());
    assert!(hex || commit == "unknown", "{}", summary.binary_commit);
    let written = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(written.contains(&format!("\"binary_commit\": \"{}\"", summary.binary_commit)));
    for m in &seen {
        let l = &m.losses;
        for v in [l.total, l.policy, l.value, l.kl, l.entropy] {
            assert!(v.is_finite(), "{m:?}");
        }
        assert!(
            l.wdl.iter().all(|(_, w)| w.is_finite() && *w != 0.0),
            "every head trains: {:?}",
            l.wdl
        );
        assert!(m.grad_norm.is_finite() && m.grad_norm > 0.0);
    }
    assert!(seen.iter().any(|m| m.episodes > 0), "episodes of 7 steps end within 15");
    for file in
        ["config.toml", "command.txt", "metrics.csv", "curves.png", "curves.svg", "summary.json"]
    {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let header = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    for key in [
        "charts/episodic_return",
        "charts/SPS",
        "losses/policy_loss",
        "losses/value_loss",
        "losses/entropy",
        "losses/approx_kl",
        "losses/clipfrac",
        "losses/explained_variance",
        "pose/mpjpe_mm",
        "pose/success_rate",
        "losses/kl_coeff",
        "losses/grad_norm",
        "losses/wdl_own",
        "losses/wdl_pedestrians",
    ] {
        assert!(header.lines().next().unwrap().split(',').any(|h| h == key), "{key}");
    }
    assert_eq!(header.lines().count(), 4, "a header and 3 rows");
    let checkpoints: Vec<_> = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        checkpoints.contains(&"iter-000003".to_string())
            && checkpoints.contains(&"iter-000002".to_string())
            && !checkpoints.contains(&"iter-000001".to_string()),
        "{checkpoints:?}"
    );
    // The run refuses to overwrite itself.
    assert!(train(tiny(1), scene(), &options(&dir, false, None), |_| {}).is_err());

    // The checkpoint drives the env as a policy, with its LSTM state through the episode.
    let mut policy = LearnedPolicy::load(&dir, "learned", ActionChoice::Greedy).unwrap();
    let mut env = CrowdPoseEnv::new(scene(), tiny(1).env, 3).unwrap();
    policy.check_fits(&env).unwrap();
    let (mut obs, _) = env.reset(Some(4), None).unwrap();
    policy.reset(4);
    for _ in 0..5 {
        let actions = policy.act(&env, &obs);
        assert_eq!(actions.len(), 2);
        obs = env.step(&actions).unwrap().observations;
    }
    assert_eq!(policy.target_predictions().len(), 2);
    // The same predictions in metres, for the viewer: one per camera, finite, the inverse of
    // the state's normalisation over the walking area.
    let area = &env.world().scene().config.area;
    let metres = policy.predicted_target().expect("a learned policy predicts");
    assert_eq!(metres.len(), 2);
    for (m, p) in metres.iter().zip(policy.target_predictions()) {
        for axis in 0..2 {
            let (lo, hi) = (area.min[axis], area.max[axis]);
            let back = (m[axis] - lo) / ((hi - lo) / 2.0) - 1.0;
            assert!(m[axis].is_finite() && (back - p[axis]).abs() < 1e-4, "{m:?} vs {p:?}");
        }
    }
    policy.reset(5);
    assert!(policy.predicted_target().is_none(), "a reset forgets the last prediction");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// FNV-1a over bytes.
fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes
        .into_iter()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The digest of a tiny run (`tiny(2)`: 2 cameras, CTCR, WDL, 3 iterations): its final model's
/// bytes and its metrics without the wall-time columns.
const GOLDEN_TRAINING: u64 = 0xa9f0_e194_7060_8e1c;

/// A golden digest of a tiny training run: it changes whenever anything alters what training
/// computes (the env, the network, the losses, the optimizer, the metrics), which must then be
/// a deliberate change; a refactor must leave it as it is. Regenerate with
/// `GOLDEN_PRINT=1 cargo test -p activepose-train --test train golden -- --nocapture` and paste
/// the printed value. It holds on any x86-64 machine: the products give the same bits on
/// every instruction set (`activepose_train::products`), and `.ci/run` runs this test on the
/// portable path too (`ACTIVEPOSE_PORTABLE_LANES=1`), which gives this value as well.
#[test]
fn golden_training_digest() {
    let dir = fresh_dir("golden");
    train(tiny(2), scene(), &options(&dir, false, None), |_| {}).unwrap();
    let metrics = metrics_without_times(&dir).join("\n");
    let digest = fnv(final_model(&dir).into_iter().chain(metrics.into_bytes()));
    std::fs::remove_dir_all(&dir).unwrap();
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("golden training digest: {digest:#018x}");
    }
    assert_eq!(
        digest, GOLDEN_TRAINING,
        "training changed; if on purpose, regenerate (see the doc comment)"
    );
}

#[test]
fn one_seed_gives_identical_runs_and_resume_equals_uninterrupted() {
    let whole = fresh_dir("whole");
    let again = fresh_dir("again");
    let pieces = fresh_dir("pieces");
    train(tiny(2), scene(), &options(&whole, false, None), |_| {}).unwrap();
    train(tiny(2), scene(), &options(&again, false, None), |_| {}).unwrap();
    assert_eq!(metrics_without_times(&whole), metrics_without_times(&again));
    assert!(final_model(&whole) == final_model(&again), "same seed, same network");

    // Stop after 1 iteration, then after one more; rows written after the last checkpoint
    // (none here) would be dropped; resume runs to the end.
    train(tiny(2), scene(), &options(&pieces, false, Some(1)), |_| {}).unwrap();
    train(tiny(2), scene(), &options(&pieces, true, Some(1)), |_| {}).unwrap();
    let summary = train(tiny(2), scene(), &options(&pieces, true, None), |_| {}).unwrap();
    assert_eq!(summary.iterations, 3);
    assert_eq!(metrics_without_times(&pieces), metrics_without_times(&whole));
    assert!(final_model(&pieces) == final_model(&whole), "resumed = uninterrupted, bit for bit");

    // A callback that stops the run after its first iteration (a Ctrl-C in Python) leaves a
    // checkpoint there, and resuming from it ends as the uninterrupted run does.
    let stopped = fresh_dir("stopped");
    let stop = |_: &_| std::ops::ControlFlow::Break(());
    let first = train_until(tiny(2), scene(), &options(&stopped, false, None), stop).unwrap();
    assert!(first.iterations == 1 && !first.finished);
    train(tiny(2), scene(), &options(&stopped, true, None), |_| {}).unwrap();
    assert!(final_model(&stopped) == final_model(&whole), "stopped and resumed = uninterrupted");

    // Another seed differs.
    let other = fresh_dir("other");
    train(tiny(3), scene(), &options(&other, false, None), |_| {}).unwrap();
    assert!(final_model(&other) != final_model(&whole));

    // Resuming with another config is refused, naming the checkpoint.
    let mut changed = tiny(2);
    changed.ppo.epochs = 3;
    let err = train(changed, scene(), &options(&pieces, true, None), |_| {}).unwrap_err();
    assert!(err.to_string().contains("another config"), "{err}");

    // A checkpoint of the burn-optimizer era (optimizer.bpk, and no digest.json then) is
    // refused with the reason.
    let newest = std::fs::read_to_string(pieces.join("checkpoints/latest")).unwrap();
    let newest = pieces.join("checkpoints").join(newest.trim());
    std::fs::rename(newest.join("optimizer.bin"), newest.join("optimizer.bpk")).unwrap();
    std::fs::remove_file(newest.join("digest.json")).unwrap();
    let err = train(tiny(2), scene(), &options(&pieces, true, None), |_| {}).unwrap_err();
    assert!(err.to_string().contains("optimizer.bpk"), "{err}");
    for d in [whole, again, pieces, other] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn every_committed_config_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/train");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let config = TrainConfig::from_toml(&text, &path.display().to_string())
                .unwrap_or_else(|e| panic!("{e}"));
            activepose_env::CrowdPoseEnv::new(scene(), config.env.clone(), 0)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 12, "{count} configs");
}

#[test]
fn the_full_action_space_value_normalisation_and_switched_off_heads_train() {
    let dir = fresh_dir("variants");
    let mut c = tiny(4);
    c.env.world.action_space = activepose_sim::drone::ActionSpace::Full;
    c.ppo.value_normalization = true;
    c.wdl.own = 0.0;
    c.wdl.pedestrians = 0.0;
    c.env.action_masking = true;
    let mut seen = Vec::new();
    train(c, scene(), &options(&dir, false, None), |m| seen.push(m.clone())).unwrap();
    for m in &seen {
        assert!(m.losses.total.is_finite() && m.losses.value.is_finite());
        assert_eq!(m.losses.wdl[WdlHead::Own], 0.0, "the own head is off");
        assert_eq!(m.losses.wdl[WdlHead::Pedestrians], 0.0, "the pedestrians head is off");
        assert!(
            m.losses.wdl[WdlHead::Peers] != 0.0 && m.losses.wdl[WdlHead::Target] != 0.0,
            "the others train"
        );
    }
    // The 5-head policy drives the full action space.
    let mut policy = LearnedPolicy::load(&dir, "full", ActionChoice::Sampled).unwrap();
    assert_eq!(policy.info().shape.components, 5);
    let mut env = CrowdPoseEnv::new(scene(), policy.info().env.clone(), 1).unwrap();
    let (obs, _) = env.reset(Some(2), None).unwrap();
    policy.reset(2);
    let actions = policy.act(&env, &obs);
    assert!(actions.iter().all(|a| a.len() == 5));
    env.step(&actions).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_sixteen_camera_team_trains_with_its_padding_and_sampled_ctcr() {
    let dir = fresh_dir("sixteen");
    let mut c = tiny(6);
    c.env.world.cameras = 16;
    c.env.max_cameras = 16;
    // CTCR by the stratified estimator, as a config file would ask for it.
    c.env.world.shapley = toml::from_str("[stratified]\norders = 1").unwrap();
    let mut seen = Vec::new();
    train(c, scene(), &options(&dir, false, None), |m| seen.push(m.clone())).unwrap();
    assert_eq!(seen.len(), 3);
    assert!(seen.iter().all(|m| m.losses.total.is_finite()));
    // The policy's network is sized for 16 padded cameras and flies the team.
    let mut policy = LearnedPolicy::load(&dir, "sixteen", ActionChoice::Greedy).unwrap();
    assert_eq!(policy.info().shape.observation, activepose_env::observation::observation_len(16));
    let mut env = CrowdPoseEnv::new(scene(), policy.info().env.clone(), 1).unwrap();
    let (obs, _) = env.reset(Some(2), None).unwrap();
    policy.reset(2);
    let actions = policy.act(&env, &obs);
    assert_eq!(actions.len(), 16);
    env.step(&actions).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_env_error_keeps_its_source_chain() {
    use std::error::Error;
    let mut config = activepose_env::EnvConfig::default();
    config.world.humans = 9;
    let env_error = CrowdPoseEnv::new(scene(), config, 0).unwrap_err();
    let message = env_error.to_string();
    let error = activepose_train::TrainError::from(env_error);
    assert_eq!(error.to_string(), format!("environment: {message}"));
    let source = error.source().expect("the env's error is the source");
    assert_eq!(source.to_string(), message);
}

#[test]
fn file_errors_keep_the_systems_error_as_their_source() {
    use std::error::Error;
    let dir = fresh_dir("io-source");
    // A metrics.csv that is a folder: it exists but cannot be read.
    std::fs::create_dir_all(dir.join("metrics.csv")).unwrap();
    let error = activepose_train::run::redraw_training_curves(&dir).unwrap_err();
    assert!(matches!(error, activepose_train::TrainError::Io { .. }), "{error:?}");
    assert!(error.to_string().contains("metrics.csv"), "{error}");
    let source = error.source().expect("the system's error is the source");
    assert!(source.downcast_ref::<std::io::Error>().is_some());
    // A folder without metrics.csv says what a run folder holds.
    let empty = fresh_dir("io-missing");
    std::fs::create_dir_all(&empty).unwrap();
    let error = activepose_train::run::redraw_training_curves(&empty).unwrap_err();
    assert!(error.to_string().contains("a run folder holds its metrics.csv"), "{error}");
    for d in [dir, empty] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// Copies the folder `from` to `to` (made afresh), recursively.
fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// The checkpoint of iteration `iteration` in the run `run`.
fn checkpoint_of(run: &Path, iteration: u64) -> PathBuf {
    run.join("checkpoints").join(format!("iter-{iteration:06}"))
}

/// Cuts `file` to `bytes` long.
fn cut(file: &Path, bytes: u64) {
    std::fs::OpenOptions::new().write(true).open(file).unwrap().set_len(bytes).unwrap();
}

/// Overwrites 4 bytes in the middle of `file` with their complements (the length stays).
fn flip_middle(file: &Path) {
    let mut bytes = std::fs::read(file).unwrap();
    let middle = bytes.len() / 2;
    for b in &mut bytes[middle..middle + 4] {
        *b = !*b;
    }
    std::fs::write(file, bytes).unwrap();
}

/// A way to tear a checkpoint: its name, what it does to the checkpoint's folder, the file it
/// tears and a word of what the error says is wrong.
type Tear = (&'static str, fn(&Path), &'static str, &'static str);

const TEARS: [Tear; 5] = [
    (
        "truncated",
        |dir| {
            let file = dir.join("model.bpk");
            cut(&file, std::fs::metadata(&file).unwrap().len() / 2);
        },
        "model.bpk",
        "truncated",
    ),
    ("zero-length", |dir| cut(&dir.join("model.bpk"), 0), "model.bpk", "empty"),
    ("flipped", |dir| flip_middle(&dir.join("model.bpk")), "model.bpk", "SHA-256"),
    (
        "deleted",
        |dir| std::fs::remove_file(dir.join("optimizer.bin")).unwrap(),
        "optimizer.bin",
        "missing",
    ),
    ("trainer", |dir| flip_middle(&dir.join("trainer.json")), "trainer.json", "SHA-256"),
];

/// A checkpoint records every file's length and SHA-256; with its newest checkpoint torn in
/// any of five ways, a run falls back to the one before: `find` names the torn file and the
/// checkpoint used, the policy comes from it, the torn checkpoint given directly is refused
/// naming the file, and `resume` trains again from it to a run bit-identical to the
/// uninterrupted one (metrics rows after it dropped), its remade newest checkpoint whole.
#[test]
fn a_torn_newest_checkpoint_falls_back_to_the_previous_one() {
    let whole = fresh_dir("torn-whole");
    train(tiny(2), scene(), &options(&whole, false, None), |_| {}).unwrap();
    let digest: DigestFile = serde_json::from_str(
        &std::fs::read_to_string(checkpoint_of(&whole, 3).join("digest.json")).unwrap(),
    )
    .unwrap();
    let listed: Vec<&str> = digest.files.keys().map(String::as_str).collect();
    assert_eq!(
        listed,
        ["config.toml", "model.bpk", "optimizer.bin", "policy.json", "trainer.json"]
    );
    let model = std::fs::read(checkpoint_of(&whole, 3).join("model.bpk")).unwrap();
    assert_eq!(digest.files["model.bpk"].bytes, model.len() as u64);
    assert_eq!(digest.files["model.bpk"].sha256, checkpoint::sha256_hex(&model));
    for (name, tear, file, problem) in TEARS {
        let run = fresh_dir(&format!("torn-{name}"));
        copy_dir(&whole, &run);
        let (newest, previous) = (checkpoint_of(&run, 3), checkpoint_of(&run, 2));
        tear(&newest);
        let found = checkpoint::find(&run).unwrap();
        assert_eq!(found.dir, previous, "{name}");
        assert_eq!(found.passed_over.len(), 1, "{name}");
        assert_eq!(found.passed_over[0].file, newest.join(file), "{name}");
        let note = found.fallback_note().unwrap();
        for said in [file, problem, "iter-000003", "iter-000002"] {
            assert!(note.contains(said), "{name}: {note} names {said}");
        }
        let policy = LearnedPolicy::load(&run, "fallback", ActionChoice::Greedy).unwrap();
        assert_eq!(policy.info().iteration, 2, "{name}");
        let err = LearnedPolicy::load(&newest, "torn", ActionChoice::Greedy).unwrap_err();
        let message = err.to_string();
        assert!(message.contains(file) && message.contains(problem), "{name}: {message}");

        let summary = train(tiny(2), scene(), &options(&run, true, None), |_| {}).unwrap();
        assert_eq!(summary.iterations, 3, "{name}");
        assert_eq!(metrics_without_times(&run), metrics_without_times(&whole), "{name}");
        assert!(final_model(&run) == final_model(&whole), "{name}: resumed = uninterrupted");
        checkpoint::verify(&newest).unwrap();
        std::fs::remove_dir_all(run).unwrap();
    }
    std::fs::remove_dir_all(whole).unwrap();
}

/// A run whose checkpoints are all torn is refused by `resume` and as a policy, naming every
/// torn file; a `latest` naming a missing checkpoint counts as torn.
#[test]
fn a_run_with_every_checkpoint_torn_is_refused_naming_the_files() {
    let run = fresh_dir("torn-both");
    train(tiny(2), scene(), &options(&run, false, Some(2)), |_| {}).unwrap();
    cut(&checkpoint_of(&run, 2).join("model.bpk"), 10);
    std::fs::remove_file(checkpoint_of(&run, 1).join("policy.json")).unwrap();
    let err = train(tiny(2), scene(), &options(&run, true, None), |_| {}).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("no whole checkpoint"), "{message}");
    for file in
        [checkpoint_of(&run, 2).join("model.bpk"), checkpoint_of(&run, 1).join("policy.json")]
    {
        assert!(message.contains(&file.display().to_string()), "{message} names {file:?}");
    }
    let err = LearnedPolicy::load(&run, "torn", ActionChoice::Greedy).unwrap_err();
    assert!(err.to_string().contains("no whole checkpoint"), "{err}");
    std::fs::remove_dir_all(checkpoint_of(&run, 2)).unwrap();
    let err = checkpoint::find(&run).unwrap_err().to_string();
    assert!(err.contains("iter-000002: no such checkpoint folder"), "{err}");
    std::fs::remove_dir_all(run).unwrap();
}

/// A committed checkpoint (written before digests: model.bpk, policy.json and config.toml
/// only) is whole and loads as before; a copy of it with an empty model.bpk is refused naming
/// the file.
#[test]
fn a_committed_checkpoint_without_a_digest_still_loads() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../results/train/mappo_ctcr_2cams/checkpoint");
    assert!(!committed.join("digest.json").exists());
    checkpoint::verify(&committed).unwrap();
    let found = checkpoint::find(&committed).unwrap();
    assert_eq!(found.dir, committed);
    assert!(found.fallback_note().is_none());
    let (_, info) = checkpoint::load_policy(&committed).unwrap();
    let policy = LearnedPolicy::load(&committed, "old", ActionChoice::Greedy).unwrap();
    assert_eq!(policy.info(), &info);
    assert_eq!(info.env.version, activepose_env::EnvVersion::CrowdPoseV4);

    let copy = fresh_dir("torn-committed");
    copy_dir(&committed, &copy);
    cut(&copy.join("model.bpk"), 0);
    let err = LearnedPolicy::load(&copy, "old", ActionChoice::Greedy).unwrap_err().to_string();
    assert!(err.contains("model.bpk") && err.contains("empty"), "{err}");
    std::fs::remove_dir_all(copy).unwrap();
}
