//! Output folders: every file written atomically (a synced temporary sibling renamed into
//! place, so a crash or Ctrl-C never leaves a half-written file), and a sweep's own set of
//! files. The trainer's run folders use the same writer.

use std::path::{Path, PathBuf};

use crate::plots::write_figures;
use crate::{
    EpisodeRow, EvalConfig, EvalError, SummaryRow, episodes_csv, histograms_csv, pooled_behaviour,
    summarize, summary_csv, summary_markdown,
};

pub use activepose_output::files::write_atomically;

/// What [`write_sweep`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFiles {
    /// The summary rows (also in `summary.csv`).
    pub summary: Vec<SummaryRow>,
    /// The figures (PNG and SVG).
    pub figures: Vec<PathBuf>,
}

/// Writes a sweep's files into `out` (created if needed): `episodes.csv`, `summary.csv`,
/// `summary.md` (titled by the config's `name`, naming the `command` that made it),
/// `histograms.csv`, the resolved `config.toml`, `command.txt` and the figures.
///
/// # Errors
/// [`EvalError::Io`] for a file that cannot be written, [`EvalError::Plot`] for a figure.
pub fn write_sweep(
    out: &Path,
    name: &str,
    command: &str,
    config: &EvalConfig,
    rows: &[EpisodeRow],
) -> Result<SweepFiles, EvalError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| EvalError::Io { path, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let summary = summarize(rows);
    let pooled = pooled_behaviour(rows);
    let resolved = toml::to_string(config).map_err(|e| EvalError::Parse {
        source_name: name.into(),
        message: format!("the resolved config cannot be written as TOML: {e}"),
    })?;
    let files = [
        ("episodes.csv", episodes_csv(rows)),
        ("summary.csv", summary_csv(&summary)),
        (
            "summary.md",
            format!(
                "# Evaluation: {name}\n\nMade by `{command}`. Mean ± standard deviation over {} episodes of {} steps per setting (seeds {} to {}). {}\n\n{}",
                config.episodes,
                config.steps,
                config.seed,
                config.seed + config.episodes as u64 - 1,
                config.protocol_line(),
                summary_markdown(&summary, &pooled, config)
            ),
        ),
        ("histograms.csv", histograms_csv(&pooled)),
        ("config.toml", resolved),
        ("command.txt", format!("{command}\n")),
    ];
    for (file, content) in files {
        let path = out.join(file);
        write_atomically(&path, content.as_bytes()).map_err(io(&path))?;
    }
    let figures = write_figures(out, rows, config)?;
    Ok(SweepFiles { summary, figures })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Method, run_sweep};

    #[test]
    fn a_sweep_writes_its_files_and_no_partial_one_stays() {
        let config = EvalConfig {
            methods: vec![Method::Fixed],
            scenes: vec!["blank".into()],
            cameras: vec![3],
            humans: vec![2],
            episodes: 1,
            steps: 3,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        let out = std::env::temp_dir().join(format!("activepose-sweep-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let written = write_sweep(&out, "test.toml", "activepose eval", &config, &rows).unwrap();
        assert_eq!(written.summary.len(), 1);
        assert!(!written.figures.is_empty());
        let names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        for file in ["episodes.csv", "summary.csv", "summary.md", "config.toml"] {
            assert!(names.iter().any(|n| n == file), "{file} in {names:?}");
        }
        assert!(!names.iter().any(|n| n.ends_with(".partial")), "{names:?}");
        let command = std::fs::read_to_string(out.join("command.txt")).unwrap();
        assert_eq!(command, "activepose eval\n");
        // A folder that cannot be made names itself.
        let blocked = out.join("summary.csv").join("below");
        let error = write_sweep(&blocked, "test.toml", "x", &config, &rows).unwrap_err();
        assert!(error.to_string().contains("below"), "{error}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
