//! Smoke tests of every `activepose` command: run the binary on tiny inputs and check what it
//! writes and how it exits.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

mod rig;
#[cfg(feature = "viewer")]
mod viewer;

/// An `activepose` command line, built a piece at a time ([`cli`], then [`Cli::words`],
/// [`Cli::path`] and [`Cli::arg`]) and run by [`Cli::output`] or one of the checks on it.
struct Cli {
    args: Vec<OsString>,
}

/// The command line `activepose WORDS`: fixed words, split on white space.
fn cli(words: &str) -> Cli {
    Cli { args: Vec::new() }.words(words)
}

impl Cli {
    /// Adds fixed words, split on white space (none for an empty string).
    fn words(mut self, words: &str) -> Self {
        self.args.extend(words.split_whitespace().map(OsString::from));
        self
    }

    /// Adds `flag path`, the path as one argument (spaces and all).
    fn path(self, flag: &str, path: &Path) -> Self {
        self.arg(flag).arg(path)
    }

    /// Adds one argument as it is: a value with spaces in it, or one the test computes.
    fn arg(mut self, arg: impl AsRef<OsStr>) -> Self {
        self.args.push(arg.as_ref().to_owned());
        self
    }

    /// Runs the binary, whatever its exit: the one place a test starts it.
    fn output(&self) -> Output {
        let mut command = Command::new(env!("CARGO_BIN_EXE_activepose"));
        command.args(&self.args).output().expect("the binary runs")
    }

    /// [`Cli::output`]'s exit code (none when a signal ended it) and stderr, whatever the exit.
    fn exit(&self) -> (Option<i32>, String) {
        let out = self.output();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    }

    /// [`Cli::output`], asserting that it succeeded (its stderr is the failure's message).
    fn ok(&self) -> Output {
        let out = self.output();
        assert!(out.status.success(), "{:?}: {}", self.args, String::from_utf8_lossy(&out.stderr));
        out
    }

    /// [`Cli::ok`]'s standard output, parsed as JSON.
    fn json(&self) -> Value {
        serde_json::from_slice(&self.ok().stdout).expect("JSON on standard output")
    }

    /// [`Cli::exit`], asserting that it failed (any exit but 0); returns its stderr.
    fn fails(&self) -> String {
        let (code, stderr) = self.exit();
        assert_ne!(code, Some(0), "{:?} succeeded: {stderr}", self.args);
        stderr
    }

    /// [`Cli::exit`], asserting that it refused its input (exit 2); returns its stderr, the
    /// message that names the problem.
    fn refused(&self) -> String {
        let (code, stderr) = self.exit();
        assert_eq!(code, Some(2), "{:?}: {stderr}", self.args);
        stderr
    }
}

/// `activepose COMMAND --config CONFIG --out OUT`: a command that reads a config and writes a
/// directory (`eval`, `train`, `train-planesweep`).
fn configured(command: &str, config: &Path, out: &Path) -> Cli {
    cli(command).path("--config", config).path("--out", out)
}

/// `activepose ARGS`, run whatever its exit (the viewer's tests, `viewer.rs`, use it).
#[cfg(feature = "viewer")]
fn activepose(args: &[&str]) -> Output {
    Cli { args: args.iter().map(OsString::from).collect() }.output()
}

/// A fresh directory under the target dir for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The JSON file at `path`, parsed.
fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `synth`'s problem with `cameras` cameras (seed 3), written to `dir`; returns its path.
fn synth(dir: &Path, cameras: usize) -> PathBuf {
    let path = dir.join(format!("cams{cameras}.json"));
    cli(&format!("synth --cameras {cameras} --seed 3")).path("--output", &path).ok();
    path
}

#[test]
fn synth_then_triangulate_reconstructs_every_joint() {
    let dir = scratch("triangulate");
    let input = synth(&dir, 5);
    let result = dir.join("out.json");
    let out = cli("triangulate --ransac").path("--input", &input).path("--output", &result).ok();
    assert!(out.stdout.is_empty(), "with --output nothing goes to stdout");
    let value = read_json(&result);
    let truth = read_json(&input);
    let joints = value["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 14);
    let errors: Vec<f64> = joints
        .iter()
        .zip(truth["ground_truth"].as_array().unwrap())
        .map(|(joint, true_joint)| {
            (0..3)
                .map(|k| (joint[k].as_f64().unwrap() - true_joint[k].as_f64().unwrap()).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    // 2 px noise from 4 m with 5 % confident outliers: a few centimetres on average.
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(mean < 0.15, "mean error {mean} m: {errors:?}");
    assert_eq!(value["reprojection_error_px"].as_array().unwrap().len(), 14);
    assert!(value["views_used"][0].as_array().unwrap().len() >= 2);
    let leftovers: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter_map(Result::ok).map(|e| e.file_name()).collect();
    assert!(leftovers.iter().all(|n| !n.to_string_lossy().ends_with(".partial")), "{leftovers:?}");
}

#[test]
fn ctcr_scores_add_up_to_the_team_reward() {
    let dir = scratch("ctcr");
    let input = synth(&dir, 4);
    let value = cli("ctcr").path("--input", &input).json();
    let team = value["team_reward"].as_f64().unwrap();
    let shapley: Vec<f64> =
        value["shapley"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let ctcr: Vec<f64> =
        value["ctcr"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(shapley.len(), 4);
    assert!((shapley.iter().sum::<f64>() - team).abs() < 1e-9);
    for (c, phi) in ctcr.iter().zip(&shapley) {
        assert!((c - 4.0 * phi).abs() < 1e-9);
    }
    assert!(value["mpjpe_mm"].as_f64().unwrap() > 0.0);
    assert_eq!(value["method"], "exact");
    // A team past --max-exact is sampled, with standard errors.
    let big = synth(&dir, 14);
    let sampled = cli("ctcr --max-exact 8 --orders 2").path("--input", &big).json();
    assert_eq!(sampled["method"], "sampled");
    let errors: Vec<f64> =
        sampled["standard_error"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(errors.len(), 14);
    let phi_sum: f64 =
        sampled["shapley"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).sum();
    let spread: f64 = errors.iter().map(|e| e * e).sum::<f64>().sqrt();
    let team = sampled["team_reward"].as_f64().unwrap();
    assert!(
        (phi_sum - team).abs() < 5.0 * spread + 1e-9,
        "sum {phi_sum} vs r(N) {team} (se {spread})"
    );
    // A tolerance stops early, within the order budget.
    let early = cli("ctcr --max-exact 8 --orders 300 --tolerance 0.3").path("--input", &big).json();
    assert!(early["orders"].as_u64().unwrap() < 300, "{early}");
}

#[test]
fn bad_input_names_the_field_and_exits_2() {
    let dir = scratch("bad");
    let input = synth(&dir, 3);
    let text = std::fs::read_to_string(&input).unwrap();
    let mut value: Value = serde_json::from_str(&text).unwrap();
    value["cameras"][1]["R"][0][0] = Value::from(3.0);
    let bad = dir.join("bad_rotation.json");
    std::fs::write(&bad, value.to_string()).unwrap();
    let message = cli("triangulate").path("--input", &bad).refused();
    assert!(message.contains("bad_rotation.json: cameras[1].R"), "{message}");

    let mut no_truth: Value = serde_json::from_str(&text).unwrap();
    no_truth.as_object_mut().unwrap().remove("ground_truth");
    let path = dir.join("no_truth.json");
    std::fs::write(&path, no_truth.to_string()).unwrap();
    assert!(cli("ctcr").path("--input", &path).refused().contains("ground_truth"));

    cli("triangulate").path("--input", &dir.join("missing.json")).refused();
    assert!(cli("ctcr --gm-scale-mm=-1").path("--input", &input).refused().contains("gm_scale_mm"));
    cli("synth --cameras 1").refused();

    // A bad config is named once, with its field.
    let config = dir.join("bad_eval.toml");
    std::fs::write(&config, "episodes = 0\n").unwrap();
    let out = dir.join("bad_eval");
    let message = configured("eval", &config, &out).refused();
    assert_eq!(message.matches("bad_eval.toml").count(), 1, "{message}");
    assert!(message.contains("episodes"), "{message}");
}

#[test]
fn bench_core_reports_every_key() {
    let value = cli("bench core --json --exact-cameras 3,5 --sampled-cameras 6")
        .words("--orders 1,2 --min-time-ms 5")
        .json();
    assert!(value["triangulate_14j_5views_us"].as_f64().unwrap() > 0.0);
    assert!(value["triangulate_14j_5views_ransac_us"].as_f64().unwrap() > 0.0);
    assert!(value["plane_sweep_14j_5views_us"].as_f64().unwrap() > 0.0);
    assert!(value["plane_sweep_net_14j_5views_us"].as_f64().unwrap() > 0.0);
    assert!(value["ctcr_exact_us"]["5"].as_f64().unwrap() > 0.0);
    assert!(value["ctcr_exact_linear_ls_us"]["5"].as_f64().unwrap() > 0.0);
    let sampled = &value["ctcr_sampled"]["6"];
    assert!(sampled["exact_us"].as_f64().unwrap() > 0.0);
    let budgets = sampled["budgets"].as_array().unwrap();
    assert_eq!(budgets.len(), 2);
    assert!(budgets.iter().all(|b| b["max_rel_error"].as_f64().unwrap() < 1.0));
    cli("bench core --exact-cameras 1").refused();
}

#[test]
fn bench_ctcr_scores_every_estimator_against_the_exact_value_on_world_games() {
    let teams = cli("bench ctcr --json --cameras 8 --games 3 --humans 4").json();
    let team = &teams.as_array().unwrap()[0];
    assert_eq!(team["cameras"], 8);
    assert_eq!(team["reference"]["method"], "exact");
    let estimators = team["estimators"].as_array().unwrap();
    let error_of = |name: &str| {
        estimators
            .iter()
            .find(|e| e["name"] == name)
            .unwrap_or_else(|| panic!("no {name} in {estimators:?}"))["relative_rmse"]
            .as_f64()
            .unwrap()
    };
    for estimator in estimators {
        let error = estimator["relative_rmse"].as_f64().unwrap();
        assert!((0.0..1.0).contains(&error), "{estimator}");
        assert!(estimator["us_per_step"].as_f64().unwrap() > 0.0);
    }
    assert!(error_of("permutation x64") < error_of("permutation x1"));
    assert!(
        error_of("kernel (pairs and triples enumerated, sampled matrix) x512 pairs")
            < error_of("permutation x1")
    );
    assert!(cli("bench ctcr --cameras 40").refused().contains("4..=32"));
}

/// `simulate` runs its episodes through `eval`'s episode runner: a scripted episode is the
/// one `eval` scores for the same seed and settings.
#[test]
fn a_simulated_episode_is_the_one_eval_scores() {
    let dir = scratch("simulate-is-eval");
    let config = dir.join("eval.toml");
    std::fs::write(
        &config,
        "methods = [\"fixed\", \"random\"]\nscenes = [\"blank\"]\ncameras = [3]\nhumans = [4]\nepisodes = 1\nsteps = 40\nseed = 7\n",
    )
    .unwrap();
    configured("eval", &config, &dir.join("out")).ok();
    let episodes = std::fs::read_to_string(dir.join("out/episodes.csv")).unwrap();
    for (line, policy) in episodes.lines().skip(1).zip(["fixed", "random"]) {
        let sweep_mpjpe: f64 = line.split(',').nth(7).unwrap().parse().unwrap();
        let simulated = cli(&format!("simulate --cams 3 --humans 4 --policy {policy}"))
            .words("--episodes 1 --steps 40 --seed 7 --json")
            .json();
        let mpjpe = simulated["mpjpe_mm"].as_f64().unwrap();
        assert!(
            (mpjpe - sweep_mpjpe).abs() < 5e-4,
            "{policy}: simulate {mpjpe} mm, eval {sweep_mpjpe} mm"
        );
    }
}

/// Flags naming a variant of the crates' enums take its serde name with dashes, and a bad one
/// is refused (exit 2) with the names allowed.
#[test]
fn enum_flags_take_their_names_and_list_them() {
    for (flag, value, allowed) in [
        ("simulate --topology", "ring9", "three-rings24"),
        ("simulate --detector-model", "v9", "crowd-pose-v2"),
        ("eval --learned-actions", "best", "sampled"),
    ] {
        let stderr = cli(flag).arg(value).refused();
        assert!(stderr.contains(value) && stderr.contains(allowed), "{flag} {value}: {stderr}");
    }
}

#[test]
fn simulate_reports_the_paper_metrics() {
    let run = |cams: &str, policy: &str| {
        cli(&format!("simulate --scene blank --cams {cams} --humans 4 --policy {policy}"))
            .words("--episodes 2 --steps 60 --seed 3 --json")
            .json()
    };
    let fixed = run("4", "fixed");
    for key in [
        "mpjpe_mm",
        "success_rate_200mm",
        "pck3d_150mm",
        "lost_joint_ratio",
        "min_camera_human_distance_m",
    ] {
        assert!(fixed[key].as_f64().is_some(), "missing {key}: {fixed}");
    }
    assert_eq!(fixed["steps"], 120);
    let success = fixed["success_rate_200mm"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&success));
    assert_eq!(run("4", "fixed"), fixed, "the same seed gives the same numbers");
    let random = run("3", "random");
    assert_ne!(random["mpjpe_mm"], fixed["mpjpe_mm"]);
    assert!(cli("simulate --scene moon").refused().contains("blank"), "lists the known scenes");
    // Bad flags are named with their value and what is allowed.
    for (flags, expected) in [
        ("--cams 40", "--cams: 40 is outside the allowed range 1..=32"),
        (
            "--cams 6 --topology octagon8",
            "--cams: 6 is outside the allowed range 8, the size of --topology octagon8",
        ),
        ("--formation-scale 5", "--formation-scale: 5 is outside the allowed range (0, 3]"),
        ("--scene missing.toml", "--scene: missing.toml: "),
    ] {
        let stderr = cli("simulate --steps 1").words(flags).refused();
        assert!(stderr.contains(expected), "{flags}: {stderr}");
    }
}

#[test]
fn bench_sim_reports_steps_per_second() {
    let value = cli("bench sim --json --cameras 2 --humans 1 --min-time-ms 5").json();
    assert!(value["env_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(value["table"]["2"]["1"].as_f64().unwrap() > 0.0);
    // With the stratified estimator chosen on the command line, at 16 cameras.
    let stratified = "{ stratified = { max_exact_players = 0, orders = 1, antithetic = true } }";
    let value = cli("bench sim --json --cameras 16 --humans 2 --min-time-ms 5 --shapley")
        .arg(stratified)
        .json();
    assert_eq!(value["shapley"]["stratified"]["antithetic"], true);
    assert!(value["table"]["16"]["2"].as_f64().unwrap() > 0.0);
    let shapley = |setting: &str| cli("bench sim --shapley").arg(setting);
    assert!(shapley("{ stratified = { orders = 0 } }").fails().contains("orders"));
    assert!(shapley("{ kernel = { pairs = 0 } }").fails().contains("kernel.pairs"));
    let (_, stderr) = shapley("\"guess\"").exit();
    assert!(stderr.contains("--shapley"));
}

#[test]
fn recording_rechecks_with_ctcr() {
    let dir = scratch("record");
    let path = dir.join("run.json");
    cli("simulate --cams 3 --humans 4 --episodes 1 --steps 6 --seed 5")
        .path("--record", &path)
        .ok();
    let recording = read_json(&path);
    assert_eq!(recording["format"], "activepose-recording/1");
    assert_eq!(recording["scene_config"]["name"], "blank");
    assert_eq!(recording["image_sizes"][2], serde_json::json!([320, 240]));
    assert_eq!(recording["policy"], "fixed");
    let steps = recording["episodes"][0]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 6);
    assert!(steps[0]["min_camera_human_distance_m"].as_f64().unwrap() > 0.0);
    assert!(steps[0].get("predicted_target").is_none(), "fixed cameras predict nothing");
    for step in steps {
        // Rebuild the target's views from the recording and score them with `ctcr`.
        let views: Vec<Value> = step["detections"]
            .as_array()
            .unwrap()
            .iter()
            .map(|list| {
                let target = list.as_array().unwrap().iter().find(|d| d["identity"] == 0);
                let keypoints = target.map_or_else(
                    || Value::from(vec![vec![0.0; 3]; 14]),
                    |d| d["keypoints"].clone(),
                );
                serde_json::json!({ "keypoints": keypoints })
            })
            .collect();
        let input = serde_json::json!({ "cameras": step["cameras"], "views": views, "ground_truth": step["people"][0] });
        let file = dir.join("step.json");
        std::fs::write(&file, input.to_string()).unwrap();
        let scored = cli("ctcr").path("--input", &file).json();
        let (a, b) =
            (scored["team_reward"].as_f64().unwrap(), step["team_reward"].as_f64().unwrap());
        assert!((a - b).abs() < 1e-6, "step {}: ctcr says {a}, the recording {b}", step["step"]);
        for (x, y) in
            scored["ctcr"].as_array().unwrap().iter().zip(step["ctcr"].as_array().unwrap())
        {
            assert!((x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 1e-6);
        }
    }
}

#[test]
fn calibrate_reports_each_height_band_beside_its_published_ranges() {
    let value = cli("calibrate --views 30").json();
    let rows = value.as_array().unwrap();
    let labels: Vec<&str> = rows.iter().map(|r| r["band"]["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["<32", "32-64", "64-128", ">128"]);
    let field =
        |name: &str| -> Vec<f64> { rows.iter().map(|r| r[name].as_f64().unwrap()).collect() };
    let (ap, miss) = (field("keypoint_ap"), field("miss_rate"));
    assert!(ap.windows(2).all(|w| w[0] < w[1]), "AP grows with size: {ap:?}");
    assert!(miss.windows(2).all(|w| w[0] >= w[1]), "misses fall with size: {miss:?}");
    for row in rows {
        let published = row["band"]["published_keypoint_ap"].as_array().unwrap();
        assert_eq!(published.len(), 2);
        assert!(row["median_error_px"].as_f64().unwrap() > 0.0);
        // The ReID column: views with a second person beside the first, their error rate,
        // and no published range (none exists).
        assert!(row["reid_views"].as_u64().unwrap() > 0);
        assert!((0.0..=1.0).contains(&row["reid_error_rate"].as_f64().unwrap()));
        assert!(row["band"]["published_reid_error_rate"].is_null());
    }
    // crowd_pose_v2's detector, issue 12's fit, misses fewer of the people between 64 and
    // 128 px tall than the refit (its miss curve was steeper).
    let v2 = cli("calibrate --views 30 --detector-model crowd-pose-v2").json();
    assert!(v2[2]["miss_rate"].as_f64().unwrap() < miss[2]);
    let before = cli("calibrate --views 30 --detector-model size-independent").json();
    assert!(before.as_array().unwrap().iter().all(|r| r["miss_rate"].as_f64().unwrap() == 0.0));
    cli("calibrate --distances-m 0").refused();
}

#[test]
fn simulate_runs_the_larger_topologies() {
    let value =
        cli("simulate --topology octagon8 --humans 3 --episodes 1 --steps 10 --json").json();
    assert_eq!(value["cams"], 8);
    assert_eq!(value["steps"], 10);
}

#[test]
fn eval_writes_every_table() {
    let dir = scratch("eval");
    let config = dir.join("sweep.toml");
    std::fs::write(&config, "methods = [\"fixed\", \"rule_based\"]\nscenes = [\"blank\"]\ncameras = [2, 3]\nhumans = [3]\nepisodes = 2\nsteps = 8\n").unwrap();
    let out = dir.join("out");
    configured("eval", &config, &out).words("--quiet --keep-recordings 1").ok();
    // Each method's best and worst of its 4 episodes, recorded.
    let mut kept: Vec<String> = std::fs::read_dir(out.join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    kept.sort();
    assert_eq!(kept.len(), 4, "{kept:?}");
    assert!(kept[0].starts_with("fixed-best-blank-") && kept[0].ends_with(".json"), "{kept:?}");
    assert!(kept.iter().any(|k| k.starts_with("rule-based-worst-blank-")), "{kept:?}");
    let recording = read_json(&out.join("recordings").join(&kept[0]));
    assert_eq!(recording["policy"], "Fixed");
    assert_eq!(recording["episodes"][0]["steps"].as_array().unwrap().len(), 8);
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 1 + 2 * 2 * 2, "header and one row per episode");
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| cameras | Fixed | Rule-based |"), "{summary}");
    assert!(
        std::fs::read_to_string(out.join("command.txt"))
            .unwrap()
            .starts_with("activepose eval --config")
    );
    let resolved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(resolved.contains("episodes = 2"));
    for figure in [
        "figure4_blank.png",
        "figure4_blank.svg",
        "behaviour_min_camera_human_distance_m.png",
        "behaviour_camera_target_distance_m.svg",
    ] {
        let bytes = std::fs::read(out.join(figure)).unwrap();
        assert!(bytes.len() > 1000, "{figure} has content");
    }
    let histograms = std::fs::read_to_string(out.join("histograms.csv")).unwrap();
    assert!(histograms.starts_with("method,team,metric,bin_low,bin_high,count\n"));
    std::fs::write(&config, "cameras = [99]\n").unwrap();
    assert!(configured("eval", &config, &out).refused().contains("cameras"));
}

/// A run of 2 iterations of 2 instances x 4 steps, 2 cameras, a small network.
/// An eval config of 2 cameras flying the policy at `checkpoint` as `name`, after the methods
/// `scripted` (TOML, each followed by `, `), with `[humans, episodes, steps]`.
fn learned_sweep(scripted: &str, name: &str, checkpoint: &Path, sizes: [usize; 3]) -> String {
    let [humans, episodes, steps] = sizes;
    format!(
        "methods = [{scripted}{{ learned = {{ name = \"{name}\", checkpoint = \"{}\" }} }}]\ncameras = [2]\nhumans = [{humans}]\nepisodes = {episodes}\nsteps = {steps}\n",
        checkpoint.display()
    )
}

const TINY_TRAIN: &str = r#"
seed = 5
total_env_steps = 16
checkpoint_every = 1
hidden = 16
[env]
max_episode_steps = 6
[env.world]
cameras = 2
[ppo]
instances = 2
fragment_steps = 4
minibatch_sequences = 2
epochs = 1
"#;

#[test]
fn train_planesweep_writes_a_model_eval_reads_and_names_bad_configs() {
    let dir = scratch("train-planesweep");
    let config = dir.join("ps.toml");
    let text = "scene = \"blank\"\ncameras = [3]\nhumans = [1]\nepisodes = 1\nheld_out_episodes = 1\nsteps = 30\nsample_every = 3\njitter_m = 0.2\nepochs = 2\nbatch = 8\nlearning_rate = 1e-3\nmax_grad_norm = 10.0\ncheckpoint_every = 1\n[sweep]\ncoarse_planes = 16\nfine_planes = 16\n[network]\nchannels = 4\nlayers = 2\nkernel = 3\n";
    std::fs::write(&config, text).unwrap();
    let run = dir.join("run");
    let out = configured("train-planesweep", &config, &run).words("--quiet").ok();
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(printed.contains("2 of 2 epochs (finished)"), "{printed}");
    let model = run.join("model.json");
    let eval = dir.join("eval.toml");
    std::fs::write(
        &eval,
        format!(
            "methods = [{{ fixed_planesweep = {{ model = {:?} }} }}]\ncameras = [3]\nhumans = [1]\nepisodes = 1\nsteps = 5\n",
            model.to_str().unwrap()
        ),
    )
    .unwrap();
    configured("eval", &eval, &dir.join("eval")).words("--quiet").ok();
    let summary = std::fs::read_to_string(dir.join("eval/summary.csv")).unwrap();
    assert!(summary.contains("Fixed+PlaneSweep"), "{summary}");
    // A bad field is named, and exits 2.
    std::fs::write(&config, text.replace("epochs = 2", "epochs = 0")).unwrap();
    assert!(configured("train-planesweep", &config, &dir.join("bad")).refused().contains("epochs"));
}

#[test]
fn train_then_fly_and_evaluate_the_checkpoint() {
    let dir = scratch("train");
    let config = dir.join("tiny.toml");
    std::fs::write(&config, TINY_TRAIN).unwrap();
    let run = dir.join("run");
    let train = || configured("train", &config, &run).words("--quiet");
    train().ok();
    for file in [
        "metrics.csv",
        "curves.png",
        "curves.svg",
        "config.toml",
        "command.txt",
        "summary.json",
        "checkpoints/latest",
    ] {
        assert!(run.join(file).is_file(), "{file}");
    }
    // An existing run is not overwritten (exit 2), and the message names --resume.
    assert!(train().refused().contains("--resume"));
    // A finished run resumes to its end at once.
    train().words("--resume").ok();

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[ppo]\nclip = 2.0\n").unwrap();
    let err = configured("train", &bad, &dir.join("x")).refused();
    assert!(
        err.contains("bad.toml") && err.contains("ppo.clip") && err.contains("(0, 1)"),
        "{err}"
    );

    let fly = |words: &str| cli("simulate").path("--policy", &run).words(words);
    let flown = fly("--cams 2 --humans 3 --episodes 1 --steps 8 --seed 1 --json").json();
    assert_eq!(flown["steps"], 8);
    assert_eq!(flown["cams"], 2);
    let recorded = dir.join("learned.json");
    fly("--cams 2 --steps 3 --episodes 1").path("--record", &recorded).ok();
    // The learned policy's target-MDN predictions, in metres near the walking area.
    let recording = read_json(&recorded);
    for step in recording["episodes"][0]["steps"].as_array().unwrap() {
        let predicted = step["predicted_target"].as_array().unwrap();
        assert_eq!(predicted.len(), 2);
        for xy in predicted {
            let [x, y] = [0, 1].map(|a| xy[a].as_f64().unwrap());
            assert!(x.abs() < 50.0 && y.abs() < 50.0, "{xy}");
        }
    }

    let eval = dir.join("eval.toml");
    std::fs::write(&eval, learned_sweep("\"fixed\", ", "Tiny", &run, [2, 1, 10])).unwrap();
    let out = configured("eval", &eval, &dir.join("eval")).words("--quiet").ok();
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(printed.contains("Tiny") && printed.contains("MPJPE"), "{printed}");
}

/// A torn newest checkpoint (4 bytes in the middle of its model.bpk overwritten) is passed
/// over: `simulate --policy RUN`, `eval` and `train --resume` say on stderr which file is torn
/// and which checkpoint they use instead; the torn checkpoint given directly is refused (exit
/// 2) naming the file and what is wrong; the resumed run's remade checkpoint is whole.
#[test]
fn a_torn_checkpoint_is_passed_over_saying_so() {
    let dir = scratch("torn");
    let config = dir.join("tiny.toml");
    std::fs::write(&config, TINY_TRAIN).unwrap();
    let run = dir.join("run");
    configured("train", &config, &run).words("--quiet").ok();
    let newest = run.join("checkpoints/iter-000002");
    let model = newest.join("model.bpk");
    let mut bytes = std::fs::read(&model).unwrap();
    let middle = bytes.len() / 2;
    for b in &mut bytes[middle..middle + 4] {
        *b = !*b;
    }
    std::fs::write(&model, bytes).unwrap();
    let stderr = |out: Output| String::from_utf8_lossy(&out.stderr).into_owned();
    let names_the_fallback = |said: &str| {
        said.contains(&model.display().to_string())
            && said.contains("SHA-256")
            && said.contains(&run.join("checkpoints/iter-000001").display().to_string())
    };
    let fly = || cli("simulate --cams 2 --humans 1 --episodes 1 --steps 3 --json");
    let said = stderr(fly().path("--policy", &run).ok());
    assert!(names_the_fallback(&said), "{said}");
    let said = fly().path("--policy", &newest).refused();
    assert!(said.contains(&model.display().to_string()) && said.contains("SHA-256"), "{said}");

    let eval = dir.join("eval.toml");
    std::fs::write(&eval, learned_sweep("", "Tiny", &run, [1, 2, 3])).unwrap();
    let said = stderr(configured("eval", &eval, &dir.join("eval")).words("--quiet").ok());
    assert!(names_the_fallback(&said), "{said}");
    assert_eq!(said.matches("passed over").count(), 1, "said once, not per episode: {said}");

    let said = stderr(configured("train", &config, &run).words("--quiet --resume").ok());
    assert!(names_the_fallback(&said) && said.contains("trained again"), "{said}");
    let said = stderr(fly().path("--policy", &newest).ok());
    assert!(!said.contains("passed over"), "the remade checkpoint is whole: {said}");
}

#[test]
fn train_seed_flag_overrides_the_configs_seed_and_is_recorded() {
    let dir = scratch("train-seed");
    let config = dir.join("tiny.toml");
    std::fs::write(&config, TINY_TRAIN).unwrap();
    let train = |run: &str, extra: &str| {
        let run = dir.join(run);
        configured("train", &config, &run).words("--quiet").words(extra).ok();
        let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
        let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        (resolved, metrics)
    };
    let (config_5, metrics_5) = train("from-config", "");
    let (config_7, metrics_7) = train("seed-7", "--seed 7");
    assert!(config_5.lines().any(|l| l == "seed = 5"), "{config_5}");
    assert!(config_7.lines().any(|l| l == "seed = 7"), "{config_7}");
    // The columns before the timings (SPS and the time/ columns differ run to run).
    let learned = |metrics: &str| -> Vec<String> {
        metrics
            .lines()
            .skip(1)
            .map(|row| {
                let cells: Vec<&str> = row.split(',').collect();
                format!("{},{}", cells[2], cells[11])
            })
            .collect()
    };
    assert_ne!(
        learned(&metrics_5),
        learned(&metrics_7),
        "another seed gives another run (return, loss)"
    );
    let (again_7, _) = train("seed-7-again", "--seed 7");
    assert_eq!(config_7, again_7);

    // The two seeds as one method's learning curves, beside a second method.
    let runs = |names: &[&str]| {
        names.iter().map(|n| dir.join(n).display().to_string()).collect::<Vec<_>>().join(",")
    };
    let figure = dir.join("figure");
    cli("curves --method")
        .arg(format!("Tiny={}", runs(&["from-config", "seed-7"])))
        .words("--method")
        .arg(format!("Again={}", runs(&["seed-7-again"])))
        .path("--out", &figure)
        .ok();
    let svg = std::fs::read_to_string(figure.join("learning_curves.svg")).unwrap();
    assert!(svg.contains("Tiny (2 seeds)") && svg.contains("Again (1 seed)"));
    assert!(
        cli("curves --method no-runs").path("--out", &figure).refused().contains("NAME=RUN_DIR")
    );

    // A run's own curves, drawn again from its metrics.csv, are the run's drawing.
    let run = dir.join("seed-7");
    let drawn = std::fs::read(run.join("curves.svg")).unwrap();
    std::fs::remove_file(run.join("curves.svg")).unwrap();
    cli("curves").path("--redraw", &run).ok();
    assert_eq!(std::fs::read(run.join("curves.svg")).unwrap(), drawn);
    assert!(cli("curves").path("--redraw", &dir.join("nothing")).fails().contains("metrics.csv"));
}

#[test]
fn bench_train_reports_the_trainer_figures() {
    let report = cli("bench train --steps 1 --iterations 0 --json").json();
    for key in ["minibatch_step_ms", "inference_5_agents_us", "parameters"] {
        assert!(report[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {report}");
    }
}

#[test]
fn bench_step_splits_a_step_into_its_stages() {
    let checkpoint = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../results/train/ctcr_wdl_3cams/checkpoint"
    ));
    let report = cli("bench step --json --steps 40").path("--checkpoint", checkpoint).json();
    assert_eq!(report["cameras"], 5, "{report}");
    assert_eq!(report["steps"], 40, "{report}");
    let stages = [
        "motion_ms",
        "detection_ms",
        "reid_ms",
        "triangulation_ms",
        "reward_ms",
        "env_ms",
        "policy_ms",
    ];
    let mut sum = 0.0;
    for key in stages {
        let ms = report[key].as_f64().unwrap_or(-1.0);
        assert!(ms > 0.0, "{key}: {report}");
        sum += ms;
    }
    let total = report["total_ms"].as_f64().unwrap();
    assert!((sum - total).abs() < 1e-6 * total.max(1.0), "{sum} against {total}");
    let stderr = cli("bench step --checkpoint no/such/checkpoint").fails();
    assert!(stderr.contains("no/such/checkpoint"));
}

#[cfg(not(feature = "viewer"))]
#[test]
fn view_says_how_to_build_the_viewer() {
    let dir = scratch("no-viewer");
    let (code, stderr) = cli("view").arg(dir.join("rec.json")).exit();
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("without the `viewer` feature") && stderr.contains("--features viewer"),
        "{stderr}"
    );
    let stderr = cli("simulate --steps 1 --episodes 1 --view").fails();
    assert!(stderr.contains("`viewer` feature"), "{stderr}");
    let stderr = cli("simulate --steps 1 --episodes 1 --at-end").refused();
    assert!(stderr.contains("--at-end") && stderr.contains("--view"), "{stderr}");
}

/// `COMMAND --help` shows the command's whole description (what it writes, where its example
/// configs are), while `activepose --help` lists every command by its one-line summary.
#[test]
fn each_command_help_shows_its_long_description() {
    // The help is wrapped to the terminal's width: compare with white space folded.
    let help = |words: &str| {
        let text = String::from_utf8(cli(words).ok().stdout).unwrap();
        text.split_whitespace().collect::<Vec<_>>().join(" ")
    };
    for (command, long_part) in [
        ("eval", "Configs: `configs/eval/`"),
        ("train", "Configs: `configs/train/`"),
        ("train-planesweep", "Configs: `configs/planesweep/`"),
        ("synth", "The file holds the ground truth too"),
        ("curves", "panels for MPJPE"),
        ("calibrate", "ReID error rate"),
    ] {
        let text = help(&format!("{command} --help"));
        assert!(text.contains(long_part), "{command} --help lacks {long_part:?}:\n{text}");
    }
    let list = help("--help");
    assert!(list.contains("Draw learning curves of several methods over their training seeds"));
    assert!(!list.contains("panels for MPJPE"), "the list shows summaries only:\n{list}");
}

/// Every policy flies in the env version it was trained in: a checkpoint written before
/// versions were recorded is crowd_pose_v4's (simulate flies it there), and `eval` refuses to
/// fly it in crowd_pose_v6 with a message naming the setting that would; scripted cameras fly
/// in crowd_pose_v6 unless told otherwise.
#[test]
fn a_policy_flies_only_in_the_env_version_it_was_trained_in() {
    let checkpoint = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../results/train/mappo_ctcr_2cams/checkpoint"
    ));
    let flown = cli("simulate --cams 2 --humans 1 --episodes 1 --steps 5 --json")
        .path("--policy", checkpoint)
        .json();
    assert_eq!(flown["env"], "crowd_pose_v4");
    let scripted =
        cli("simulate --cams 2 --humans 1 --episodes 1 --steps 5 --json --policy rule-based");
    assert_eq!(scripted.json()["env"], "crowd_pose_v6");
    let v4 = cli("simulate --cams 2 --humans 1 --episodes 1 --steps 5 --json --policy rule-based")
        .words("--env-version crowd-pose-v4");
    assert_eq!(v4.json()["env"], "crowd_pose_v4");
    let dir = scratch("env-versions");
    let eval = dir.join("eval.toml");
    let methods = learned_sweep("", "Old", checkpoint, [1, 1, 5]);
    std::fs::write(&eval, &methods).unwrap();
    let stderr = configured("eval", &eval, &dir.join("v5")).words("--quiet").fails();
    assert!(stderr.contains("crowd_pose_v4") && stderr.contains("env_version"), "{stderr}");
    std::fs::write(&eval, format!("env_version = \"crowd_pose_v4\"\n{methods}")).unwrap();
    configured("eval", &eval, &dir.join("v4")).words("--quiet").ok();
    let summary = std::fs::read_to_string(dir.join("v4/summary.md")).unwrap();
    assert!(summary.contains("Env crowd_pose_v4") && summary.contains("masking off"), "{summary}");
}

/// A policy flies in its own env version unless `--env-version` names one that observes the
/// same: a crowd_pose_v5 policy flies in v6's world (the aiming is all they differ in), not in
/// crowd_pose_v4's, and the refusal names the flag.
#[test]
fn a_v5_policy_can_fly_in_v6s_world_and_not_in_v4s() {
    let dir = scratch("fly-in-v6");
    let config = dir.join("tiny-v5.toml");
    let text = TINY_TRAIN.replace("[env]\n", "[env]\nversion = \"crowd_pose_v5\"\n");
    std::fs::write(&config, text).unwrap();
    let run = dir.join("run");
    configured("train", &config, &run).words("--quiet").ok();
    let fly =
        || cli("simulate --cams 2 --humans 1 --episodes 1 --steps 5 --json").path("--policy", &run);
    assert_eq!(fly().json()["env"], "crowd_pose_v5");
    assert_eq!(fly().words("--env-version crowd-pose-v6").json()["env"], "crowd_pose_v6");
    let refused = fly().words("--env-version crowd-pose-v4").fails();
    assert!(refused.contains("--env-version") && refused.contains("crowd_pose_v5"), "{refused}");
}

/// A policy trained with the 0/1 "reconstructed" value in its observation is flown by `eval`
/// and `simulate` with that value (its observation is 7 values longer than the default).
#[test]
fn a_policy_trained_with_the_reconstructed_value_is_evaluated_with_it() {
    let dir = scratch("reconstructed-value");
    let config = dir.join("tiny.toml");
    let text = TINY_TRAIN.replace("[env]\n", "[env]\nobserve_reconstructed = true\n");
    std::fs::write(&config, text).unwrap();
    let run = dir.join("run");
    configured("train", &config, &run).words("--quiet").ok();
    let eval = dir.join("eval.toml");
    std::fs::write(&eval, learned_sweep("", "Flagged", &run, [2, 1, 5])).unwrap();
    let out = configured("eval", &eval, &dir.join("eval")).words("--quiet").ok();
    assert!(String::from_utf8_lossy(&out.stdout).contains("Flagged"));
    let flown =
        cli("simulate --cams 2 --humans 2 --episodes 1 --steps 5 --json").path("--policy", &run);
    assert_eq!(flown.json()["env"], "crowd_pose_v6");
}
