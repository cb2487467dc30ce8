//! `activepose bench`: speed of the core computations, measured here and now.

use std::time::Duration;

use activepose_bench::core::{CoreReport, CoreSettings, core_report};
use activepose_bench::estimators::{GameSource, TeamReport, error_against_time, team_report};
use activepose_bench::sim::sim_report;
use activepose_eval::plots;
use activepose_pose::shapley::ShapleyMethod;
use activepose_sim::world::MAX_CAMERAS;
use clap::{Subcommand, ValueEnum};
use serde::Serialize;

use crate::flags;

/// Measure how fast the core runs on this machine (one thread).
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub suite: Suite,
}

/// What to measure.
#[derive(Debug, Subcommand)]
pub enum Suite {
    /// Triangulation and CTCR per step (14 joints, synthetic ring of cameras).
    Core(CoreArgs),
    /// Whole simulator steps: crowd, cameras, perception, team triangulation, exact CTCR.
    Sim(SimArgs),
    /// The trainer: one PPO + WDL minibatch step on the shapes of
    /// scripts/torch_minibatch.py, one 5-agent policy step, whole iterations.
    Train(TrainArgs),
    /// One step of the whole pipeline split into its stages, as the paper's real-time table:
    /// a learned policy flies the team (detector model, ReID, triangulation, CTCR, observations,
    /// policy).
    Step(StepArgs),
    /// Shapley estimators for large teams on the simulator's own reward games: microseconds per
    /// step and relative RMSE of the CTCR values against the exact ones.
    Ctcr(CtcrArgs),
}

/// Options of `bench ctcr`.
#[derive(Debug, clap::Args)]
pub struct CtcrArgs {
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Team sizes (the exact reference takes seconds a game at 24; beyond 24 the reference
    /// is a long stratified run, its own error reported).
    #[arg(long, value_delimiter = ',', default_value = "8,12,16,24,32")]
    pub cameras: Vec<usize>,
    /// People, the target included.
    #[arg(long, default_value_t = 7)]
    pub humans: usize,
    /// Reward games per team size (steps of random flight, every 20th step kept).
    #[arg(long, default_value_t = 50)]
    pub games: usize,
    /// Independent estimates of each game per estimator.
    #[arg(long, default_value_t = 1)]
    pub repeats: usize,
    /// Antithetic orders of the stratified reference beyond 24 cameras.
    #[arg(long, default_value_t = 256)]
    pub reference_orders: usize,
    /// The scene.
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// Seed of the first episode and of the random moves.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also draw the error against the time per step (log-log, one panel per team size, one
    /// curve per estimator) as `ctcr_error_vs_time.png` and `.svg` in this folder.
    #[arg(long)]
    pub figure: Option<std::path::PathBuf>,
}

/// Options of `bench step`.
#[derive(Debug, clap::Args)]
pub struct StepArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// The policy's checkpoint (a run's `checkpoint/` folder). Observations are padded, so a
    /// policy trained with 3 cameras flies 5 with the same network.
    #[arg(long, default_value = "results/train/ctcr_wdl_3cams/checkpoint")]
    pub checkpoint: std::path::PathBuf,
    /// Cameras (the paper times its 5-camera model).
    #[arg(long, default_value_t = 5)]
    pub cameras: usize,
    /// People, the target included.
    #[arg(long, default_value_t = 6)]
    pub humans: usize,
    /// Steps timed (the paper: 2,500).
    #[arg(long, default_value_t = 2500)]
    pub steps: u64,
    /// The scene.
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// Seed of the first episode (episode k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Serialize)]
struct StepReport {
    scene: String,
    checkpoint: String,
    #[serde(flatten)]
    timing: activepose_bench::step::StepTiming,
}

/// Options of `bench train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Print one JSON object instead of lines.
    #[arg(long)]
    pub json: bool,
    /// Minibatch steps timed (after 5 warm-up steps).
    #[arg(long, default_value_t = 30)]
    pub steps: usize,
    /// Threads (the minibatch is split over them; rollouts use them too).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Whole training iterations timed (after one warm-up); 0 skips the end-to-end figure.
    #[arg(long, default_value_t = 3)]
    pub iterations: u64,
    /// Also time the minibatch step of this checkpoint's network (a 3-camera run's) against a
    /// fresh one's on the same data.
    #[arg(long)]
    pub checkpoint: Option<std::path::PathBuf>,
}

#[derive(Debug, Serialize)]
struct TrainReport {
    #[serde(flatten)]
    network: activepose_bench::train::NetworkTimings,
    #[serde(flatten)]
    end_to_end: Option<activepose_bench::train::EndToEnd>,
    #[serde(skip_serializing_if = "Option::is_none")]
    trained_against_fresh: Option<activepose_bench::train::TrainedAgainstFresh>,
}

/// Options of `bench sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Team sizes of the table.
    #[arg(long, value_delimiter = ',', default_value = "2,3,5,8,12,16,24")]
    pub cameras: Vec<usize>,
    /// Crowd sizes of the table.
    #[arg(long, value_delimiter = ',', default_value = "1,4,7")]
    pub humans: Vec<usize>,
    /// Shortest time each measurement runs for, milliseconds.
    #[arg(long, default_value_t = 300)]
    pub min_time_ms: u64,
    /// The scene.
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// How CTCR is computed, as a TOML value of `env.world.shapley` (default: exact up to 12
    /// cameras, sampled beyond), e.g.
    /// `'{ stratified = { max_exact_players = 0, exact_below = 4, orders = 16, antithetic = true } }'`.
    #[arg(long)]
    pub shapley: Option<String>,
}

/// Options of `bench core`.
#[derive(Debug, clap::Args)]
pub struct CoreArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Team sizes whose exact CTCR is timed.
    #[arg(long, value_delimiter = ',', default_value = "3,5,8,12")]
    pub exact_cameras: Vec<usize>,
    /// Team sizes whose sampled CTCR is timed and compared with the exact value.
    #[arg(long, value_delimiter = ',', default_value = "16,24")]
    pub sampled_cameras: Vec<usize>,
    /// Sampler budgets (random orders) to measure for each sampled team size.
    #[arg(long, value_delimiter = ',', default_value = "1,4,16,64")]
    pub orders: Vec<usize>,
    /// Shortest time each measurement runs for, milliseconds.
    #[arg(long, default_value_t = 300)]
    pub min_time_ms: u64,
    /// Seed of the synthetic scenes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output format of the table (ignored with --json).
    #[arg(long, value_enum, default_value_t = TableStyle::Plain)]
    pub style: TableStyle,
}

/// Table layouts.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TableStyle {
    /// Aligned text.
    Plain,
    /// A Markdown table.
    Markdown,
}

/// Runs the command.
///
/// # Errors
/// Bad flags.
pub fn run(args: &Args) -> anyhow::Result<()> {
    match &args.suite {
        Suite::Core(core) => run_core(core),
        Suite::Sim(sim) => run_sim(sim),
        Suite::Train(train) => run_train(train),
        Suite::Step(step) => run_step(step),
        Suite::Ctcr(ctcr) => run_ctcr(ctcr),
    }
}

fn run_step(args: &StepArgs) -> anyhow::Result<()> {
    use activepose_train::policy::{ActionChoice, LearnedPolicy};
    flags::check_range("cameras", [args.cameras], 1..=8)?;
    flags::check_range("humans", [args.humans], 1..=7)?;
    flags::check_at_least("steps", [args.steps as usize], 1)?;
    // Acting runs on rayon's global pool: one thread, as every other stage.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    let scene = std::sync::Arc::new(flags::scene(&args.scene)?);
    let mut policy = LearnedPolicy::load(&args.checkpoint, "learned", ActionChoice::Greedy)
        .map_err(|e| anyhow::anyhow!("--checkpoint {}: {e}", args.checkpoint.display()))?;
    let timing = activepose_bench::step::time_steps(
        &mut policy,
        scene.clone(),
        args.cameras,
        args.humans,
        args.steps,
        args.seed,
    )?;
    let report = StepReport {
        scene: scene.config.name.clone(),
        checkpoint: args.checkpoint.display().to_string(),
        timing,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let t = &report.timing;
    println!(
        "scene {}, {} cameras, {} people: {} steps over {} episodes, one thread (ms per step)",
        report.scene, t.cameras, t.humans, t.steps, t.episodes
    );
    println!("| stage | here | the paper |");
    println!("|---|---:|---:|");
    let rows = t.stages();
    for (stage, ms, paper) in rows {
        println!("| {stage} | {ms:.3} | {paper} |");
    }
    println!(
        "| **total** | **{:.3}** | **{}** |",
        t.total_ms,
        activepose_bench::step::PAPER_TOTAL_MS
    );
    Ok(())
}

fn run_train(args: &TrainArgs) -> anyhow::Result<()> {
    flags::check_at_least("steps", [args.steps], 1)?;
    flags::check_range("threads", [args.threads], 1..=256)?;
    // The split minibatch and the rollouts run on rayon's global pool.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build_global();
    let network = activepose_bench::train::minibatch_and_inference(args.steps, args.threads)?;
    let end_to_end = (args.iterations > 0)
        .then(|| activepose_bench::train::end_to_end(args.iterations, args.threads))
        .transpose()?;
    let trained_against_fresh = args
        .checkpoint
        .as_ref()
        .map(|c| activepose_bench::train::trained_against_fresh(c, args.steps, args.threads))
        .transpose()?;
    let report = TrainReport { network, end_to_end, trained_against_fresh };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        let n = &report.network;
        println!(
            "minibatch step (14 x 25 samples, {} threads): {:.2} ms median of {}",
            n.threads, n.minibatch_step_ms, n.minibatch_steps_timed
        );
        println!("policy step for 5 agents: {:.1} us", n.inference_5_agents_us);
        println!("parameters: {}", n.parameters);
        if let Some(e) = &report.end_to_end {
            println!(
                "end to end (3 cameras, the paper's batch): {:.0} env steps/s, {:.1} minutes for 700k steps",
                e.end_to_end_env_steps_per_s, e.projected_minutes_700k
            );
        }
        if let Some(t) = &report.trained_against_fresh {
            println!(
                "minibatch step, same data: fresh network {:.2} ms, trained {:.2} ms ({:.2} with a fresh Adam state)",
                t.fresh_step_ms, t.trained_step_ms, t.trained_fresh_adam_step_ms
            );
        }
    }
    Ok(())
}

fn run_core(args: &CoreArgs) -> anyhow::Result<()> {
    flags::check_range("exact-cameras", args.exact_cameras.iter().copied(), 2..=24)?;
    flags::check_range("sampled-cameras", args.sampled_cameras.iter().copied(), 2..=24)?;
    flags::check_at_least("orders", args.orders.iter().copied(), 1)?;
    let report = core_report(&CoreSettings {
        exact_cameras: args.exact_cameras.clone(),
        sampled_cameras: args.sampled_cameras.clone(),
        orders: args.orders.clone(),
        min_time: Duration::from_millis(args.min_time_ms),
        seed: args.seed,
    })?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report, args.style);
    }
    Ok(())
}

fn run_ctcr(args: &CtcrArgs) -> anyhow::Result<()> {
    flags::check_range("cameras", args.cameras.iter().copied(), 4..=MAX_CAMERAS)?;
    flags::check_range("humans", [args.humans], 1..=7)?;
    flags::check_range("games", [args.games], 1..=100_000)?;
    let scene = std::sync::Arc::new(flags::scene(&args.scene)?);
    let mut teams = Vec::new();
    for &cameras in &args.cameras {
        let source = GameSource {
            cameras,
            humans: args.humans,
            games: args.games,
            seed: args.seed,
            ..GameSource::default()
        };
        let team = team_report(&scene, &source, args.reference_orders, args.repeats)?;
        if !args.json {
            print_ctcr_team(&team, args, &scene.config.name);
        }
        teams.push(team);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&teams)?);
    }
    if let Some(dir) = &args.figure {
        std::fs::create_dir_all(dir)?;
        let panels: Vec<_> = teams.iter().map(error_against_time).collect();
        for file in plots::write_curves(dir, "ctcr_error_vs_time", &panels)? {
            eprintln!("wrote {}", file.display());
        }
    }
    Ok(())
}

fn print_ctcr_team(team: &TeamReport, args: &CtcrArgs, scene: &str) {
    println!(
        "{} cameras, {} people, {scene}: {} reward games of random flight (seed {}), {} estimate(s) each",
        team.cameras, args.humans, args.games, args.seed, args.repeats
    );
    println!(
        "reference: {} ({:.0} us a game{})",
        team.reference.method,
        team.reference.us_per_game,
        if team.reference.relative_rmse > 0.0 {
            format!(", its own relative RMSE {:.3} %", 100.0 * team.reference.relative_rmse)
        } else {
            String::new()
        }
    );
    println!("| estimator | us per step | relative RMSE |");
    println!("|---|---:|---:|");
    for m in &team.estimators {
        println!("| {} | {:.1} | {:.2} % |", m.name, m.us_per_step, 100.0 * m.relative_rmse);
    }
    println!();
}

/// A `--shapley` value: a TOML value of `env.world.shapley`.
fn shapley_method(text: &str) -> anyhow::Result<ShapleyMethod> {
    #[derive(serde::Deserialize)]
    struct Wrapper {
        shapley: ShapleyMethod,
    }
    let method = toml::from_str::<Wrapper>(&format!("shapley = {text}"))
        .map_err(|e| anyhow::anyhow!("--shapley: {text} is not a CTCR method: {e}"))?
        .shapley;
    method.validate()?;
    Ok(method)
}

fn run_sim(args: &SimArgs) -> anyhow::Result<()> {
    flags::check_range("cameras", args.cameras.iter().copied(), 1..=MAX_CAMERAS)?;
    flags::check_range("humans", args.humans.iter().copied(), 1..=7)?;
    let scene = std::sync::Arc::new(flags::scene(&args.scene)?);
    let min_time = Duration::from_millis(args.min_time_ms);
    let shapley = match &args.shapley {
        Some(text) => shapley_method(text)?,
        None => ShapleyMethod::default(),
    };
    let report = sim_report(&scene, &args.cameras, &args.humans, shapley, min_time)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "scene {}: {:.0} env steps/s (one thread, 5 cameras, 7 people, random actions)",
            report.scene, report.env_steps_per_s
        );
        println!("CTCR: {}", serde_json::to_string(&report.shapley)?);
        let humans: Vec<String> = args.humans.iter().map(|h| format!("{h} people")).collect();
        println!("| cameras | {} |", humans.join(" | "));
        println!("|---:|{}", "---:|".repeat(args.humans.len()));
        for (cameras, row) in &report.table {
            let cells: Vec<String> = row.values().map(|v| format!("{v:.0}")).collect();
            println!("| {cameras} | {} |", cells.join(" | "));
        }
    }
    Ok(())
}

fn print_table(report: &CoreReport, style: TableStyle) {
    let rows = report.rows();
    let header = ["measurement (one thread)", "us per step", "max rel. error"];
    match style {
        TableStyle::Markdown => {
            println!("| {} | {} | {} |", header[0], header[1], header[2]);
            println!("|---|---:|---:|");
            for row in rows {
                println!("| {} | {} | {} |", row[0], row[1], row[2]);
            }
        }
        TableStyle::Plain => {
            let width = rows.iter().map(|r| r[0].len()).max().unwrap_or(0).max(header[0].len());
            println!("{:width$}  {:>12}  {:>14}", header[0], header[1], header[2]);
            for row in rows {
                println!("{:width$}  {:>12}  {:>14}", row[0], row[1], row[2]);
            }
        }
    }
    println!("scene: {}", report.scene);
}
