use super::super::NetworkShape;
use super::*;

/// A run small enough for a debug-build test: 3 fixed cameras, 2 people, coarse sweeps.
fn tiny() -> PlanesweepConfig {
    PlanesweepConfig {
        seed: 3,
        scene: "blank".into(),
        cameras: vec![3],
        humans: vec![2],
        episodes: 1,
        held_out_episodes: 1,
        steps: 30,
        sample_every: 3,
        jitter_m: 0.2,
        sweep: SweepConfig { coarse_planes: 24, fine_planes: 16, ..SweepConfig::default() },
        network: NetworkShape { channels: 8, layers: 2, kernel: 3 },
        epochs: 2,
        batch: 4,
        learning_rate: 3e-3,
        max_grad_norm: 10.0,
        checkpoint_every: 1,
    }
}

fn blank() -> Arc<Scene> {
    Arc::new(Scene::builtin("blank").unwrap())
}

#[test]
fn the_networks_overfit_a_tiny_set() {
    let config = tiny();
    let (_, samples) = data::make(
        &blank(),
        &config.episodes(false),
        config.steps,
        config.sample_every,
        &config.sweep,
        config.jitter_m,
    )
    .unwrap();
    assert!(samples.len() >= 4, "{} samples", samples.len());
    let few: Vec<usize> = (0..4).collect();
    let device = Device::flex().autodiff();
    let mut module = SweepModule::new(JOINT_COUNT, &config.network, 1, &device);
    let mut adam = Adam::new(AdamSettings::default());
    let loss_of = |module: &SweepModule| {
        let (p, j) =
            losses(module, Batch::new(&samples, &few, &config.sweep, &device), &config.sweep);
        (p + j).into_scalar::<f32>()
    };
    let first = loss_of(&module);
    for _ in 0..150 {
        let (p, j) =
            losses(&module, Batch::new(&samples, &few, &config.sweep, &device), &config.sweep);
        let grads = GradientsParams::from_grads((p + j).backward(), &module);
        module = adam.step(&module, vec![grads], 1e-2, 10.0).unwrap().0;
    }
    let last = loss_of(&module);
    assert!(last < 0.25 * first, "loss {first} m -> {last} m");
}

#[test]
fn a_run_is_deterministic_and_continues_bit_for_bit() {
    let config = tiny();
    let root = std::env::temp_dir().join(format!("activepose-planesweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let run = |name: &str, max_epochs| {
        let options =
            PlanesweepOptions { out: root.join(name), max_epochs, command: "test".into() };
        train_planesweep(&config, blank(), &options, |_| {}).unwrap()
    };
    let whole = run("whole", None);
    assert!(whole.finished && whole.epochs == 2);
    assert!(!run("split", Some(1)).finished);
    let split = run("split", None);
    assert!(split.finished && split.epochs == 2);
    run("again", None);
    let model = |name: &str| std::fs::read(root.join(name).join("model.json")).unwrap();
    assert_eq!(model("whole"), model("split"), "continued run differs");
    assert_eq!(model("whole"), model("again"), "second run differs");
    // The model reads back through the file format, and the metrics hold both epochs.
    sweep_net::read(&root.join("whole/model.json")).unwrap();
    let csv = std::fs::read_to_string(root.join("split/metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    // The columns are the committed run's, each row holds all of them.
    let committed = include_str!("../../../../results/planesweep/metrics.csv");
    assert_eq!(csv.lines().next(), committed.lines().next());
    assert!(csv.lines().all(|line| line.split(',').count() == 11), "{csv}");
    assert!(root.join("split/curves.png").exists() && root.join("split/curves.svg").exists());
    // Another config does not continue this run.
    let other = PlanesweepConfig { seed: 4, ..config.clone() };
    let options =
        PlanesweepOptions { out: root.join("whole"), max_epochs: None, command: "test".into() };
    let error = train_planesweep(&other, blank(), &options, |_| {}).unwrap_err();
    assert!(error.to_string().contains("another config"), "{error}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_bad_config_names_its_field() {
    let text = toml::to_string(&tiny()).unwrap();
    let bad = text.replacen("sample_every = 3", "sample_every = 0", 1);
    let error = PlanesweepConfig::from_toml(&bad, "ps.toml").unwrap_err().to_string();
    assert!(error.contains("ps.toml") && error.contains("sample_every"), "{error}");
    let bad = text.replacen("kernel = 3", "kernel = 4", 1);
    let error = PlanesweepConfig::from_toml(&bad, "ps.toml").unwrap_err().to_string();
    assert!(error.contains("network.kernel"), "{error}");
    assert!(PlanesweepConfig::from_toml(&text, "ps.toml").is_ok());
}

#[test]
fn the_committed_model_beats_the_dlt_on_views_with_confident_outliers() {
    use activepose_pose::planesweep::plane_sweep_with;
    use activepose_pose::synthetic::{SyntheticNoise, ring_scene};
    use activepose_pose::triangulation::triangulate;
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../results/planesweep/model.json");
    let net = sweep_net::read(&model).unwrap();
    // Rings the model never saw, 15 % of the keypoints confident outliers up to 60 px off.
    let noise =
        SyntheticNoise { pixel_sigma: 2.0, dropout: 0.1, outlier_rate: 0.15, outlier_px: 60.0 };
    let (mut sweep_mm, mut dlt_mm) = (Vec::new(), Vec::new());
    for seed in 0..12 {
        let scene = ring_scene(3 + seed as usize % 3, 4.0, noise, 700 + seed);
        let views = scene.views();
        let mean_error = |points: Vec<Option<glam::Vec3>>| {
            let found: Vec<f32> = points
                .iter()
                .zip(&scene.truth)
                .filter_map(|(p, t)| p.map(|p| 1000.0 * p.distance(*t)))
                .collect();
            f64::from(found.iter().sum::<f32>()) / found.len().max(1) as f64
        };
        sweep_mm.push(mean_error(plane_sweep_with(&views, &net.sweep, &net).unwrap()));
        dlt_mm.push(mean_error(
            triangulate(&views, &TriangulationConfig::default()).unwrap().positions(),
        ));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (sweep, dlt) = (mean(&sweep_mm), mean(&dlt_mm));
    eprintln!("plane sweep {sweep:.1} mm, DLT {dlt:.1} mm");
    assert!(sweep < 0.8 * dlt, "PlaneSweepPose {sweep:.1} mm against the DLT's {dlt:.1} mm");
}
