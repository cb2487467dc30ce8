//! `activepose curves`: learning curves of several methods over their training seeds.

use std::path::PathBuf;

use activepose_train::seed_curves::{MethodRuns, write_seed_curves};

use crate::input::InputError;

/// Draw learning curves of several methods over their training seeds.
///
/// Draw the learning curves of several methods into one figure: per method the mean over its
/// seeds' runs (each a running median of 10 iterations) with the band from the lowest to the
/// highest seed, against env steps; panels for MPJPE, success rate, return, value loss, KL
/// and the WDL losses, from each run's `metrics.csv`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A method and its runs, one per seed: `NAME=RUN_DIR[,RUN_DIR...]` (repeat for each
    /// method; a run folder is a training run's `--out` or its published `results/train/`
    /// folder).
    #[arg(
        long = "method",
        required_unless_present = "redraw",
        requires = "out",
        value_name = "NAME=RUN_DIR[,RUN_DIR...]"
    )]
    pub methods: Vec<String>,
    /// Folder to write the figure into (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instead: draw a run folder's own `curves.png` / `curves.svg` again from its
    /// `metrics.csv` (repeat for several runs), e.g. after a plotting fix.
    #[arg(long, value_name = "RUN_DIR", conflicts_with = "methods")]
    pub redraw: Vec<PathBuf>,
    /// File name of the figure, without extension (`.png` and `.svg` are written).
    #[arg(long, default_value = "learning_curves")]
    pub figure: String,
}

/// Parses one `--method` value.
fn method_runs(spec: &str) -> Result<MethodRuns, InputError> {
    let bad = |message: &str| InputError {
        location: format!("--method {spec}"),
        message: format!("{message}; expected NAME=RUN_DIR[,RUN_DIR...]"),
    };
    let (name, runs) = spec.split_once('=').ok_or_else(|| bad("no `=`"))?;
    let runs: Vec<PathBuf> = runs.split(',').filter(|r| !r.is_empty()).map(PathBuf::from).collect();
    if name.trim().is_empty() || runs.is_empty() {
        return Err(bad("an empty name or no run folder"));
    }
    Ok(MethodRuns { name: name.trim().to_owned(), runs })
}

/// Runs the command.
///
/// # Errors
/// A malformed `--method` (exit 2), or a run without a readable `metrics.csv`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    for dir in &args.redraw {
        activepose_train::run::redraw_training_curves(dir)?;
        println!("redrew {}", dir.join("curves.png").display());
    }
    let Some(out) = &args.out else {
        return Ok(());
    };
    let methods = args.methods.iter().map(|m| method_runs(m)).collect::<Result<Vec<_>, _>>()?;
    for file in write_seed_curves(out, &args.figure, &methods)? {
        println!("wrote {}", file.display());
    }
    Ok(())
}
