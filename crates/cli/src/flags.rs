//! Flags shared by several commands, and checks of command-line flags: every error names the
//! flag, the value given and what is allowed (`error: --cams: 30 is outside the allowed range
//! 1..=24`).

use std::fmt::Display;
use std::ops::RangeInclusive;
use std::sync::Arc;

use activepose_sim::scene::Scene;
use activepose_train::TrainError;

use crate::input::InputError;

/// The `--config` file and `--out` folder of the commands a config drives (`eval`, `train`,
/// `train-planesweep`).
#[derive(Debug, clap::Args)]
pub struct ConfigAndOut {
    /// The config (TOML). Examples: `configs/eval/` (eval), `configs/train/` (train),
    /// `configs/planesweep/` (train-planesweep); every field is described in the docs of its
    /// config type (`EvalConfig`, `TrainConfig`, `PlanesweepConfig`).
    #[arg(long)]
    pub config: std::path::PathBuf,
    /// The output folder (created if missing). `train-planesweep` continues a run it finds
    /// there, `train` does with `--resume`.
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Reads the config file at `path` and parses it with `parse(text, file name)`; a config that
/// does not parse is an [`InputError`] naming the file (exit 2).
///
/// # Errors
/// A file that cannot be read, or `parse`'s error.
pub fn config<T, E: Display>(
    path: &std::path::Path,
    parse: impl FnOnce(&str, &str) -> Result<T, E>,
) -> anyhow::Result<T> {
    let name = path.display().to_string();
    let text = activepose_formats::read_text(path)?;
    Ok(parse(&text, &name).map_err(|e| {
        // Most parsers name the file themselves: it is said once.
        let message = e.to_string();
        InputError {
            message: message
                .strip_prefix(&format!("{name}: "))
                .map_or_else(|| message.clone(), str::to_owned),
            location: name.clone(),
        }
    })?)
}

/// The command line as typed, the program named `activepose` (not the path it ran from), so a
/// recorded command reads the same on every machine.
pub fn command_line() -> String {
    std::iter::once("activepose".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The error for flag `--name` holding `value`, which lies outside `allowed` (in words).
pub fn out_of_range(name: &str, value: impl Display, allowed: impl Display) -> InputError {
    InputError {
        location: format!("--{name}"),
        message: format!("{value} is outside the allowed range {allowed}"),
    }
}

/// Checks that every value of the flag `--name` lies in `allowed`.
///
/// # Errors
/// [`out_of_range`] for the first value outside.
pub fn check_range<T: PartialOrd + Display>(
    name: &str,
    values: impl IntoIterator<Item = T>,
    allowed: RangeInclusive<T>,
) -> Result<(), InputError> {
    match values.into_iter().find(|v| !allowed.contains(v)) {
        Some(value) => {
            Err(out_of_range(name, value, format_args!("{}..={}", allowed.start(), allowed.end())))
        }
        None => Ok(()),
    }
}

/// Checks that every value of the flag `--name` is at least `min`.
///
/// # Errors
/// [`out_of_range`] for the first value below.
pub fn check_at_least(
    name: &str,
    values: impl IntoIterator<Item = usize>,
    min: usize,
) -> Result<(), InputError> {
    match values.into_iter().find(|&v| v < min) {
        Some(value) => Err(out_of_range(name, value, format_args!(">= {min}"))),
        None => Ok(()),
    }
}

/// Checks that the flag `--name` holds a number in `(0, max]`.
///
/// # Errors
/// [`out_of_range`] when it does not (NaN included).
pub fn check_positive_at_most(name: &str, value: f32, max: f32) -> Result<(), InputError> {
    if value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(out_of_range(name, value, format_args!("(0, {max}]")))
    }
}

/// The scene a `--scene` flag names: a built-in scene or a TOML file.
///
/// # Errors
/// An [`InputError`] located at `--scene` whose message names the file and field at fault,
/// or lists the built-in scenes.
pub fn scene(value: &str) -> Result<Scene, InputError> {
    Scene::by_name_or_path(value)
        .map_err(|e| InputError { location: "--scene".into(), message: e.to_string() })
}

/// The scene a config file names in its `scene` field (a built-in scene or a TOML file).
///
/// # Errors
/// An [`InputError`] located at the config's `scene` field.
pub fn config_scene(config: &std::path::Path, value: &str) -> Result<Arc<Scene>, InputError> {
    let scene = scene(value).map_err(|e| InputError {
        location: format!("{}: field `scene`", config.display()),
        message: e.message,
    })?;
    Ok(Arc::new(scene))
}

/// A training run's error as the CLI reports it: the user's to fix when `users` (a folder
/// holding another run, a checkpoint that does not fit the config: an [`InputError`] located
/// at the run's folder `out`, exit 2), otherwise a failure while training `config` (exit 1).
pub fn training_error(
    error: TrainError,
    users: bool,
    out: &std::path::Path,
    config: &std::path::Path,
) -> anyhow::Error {
    if users {
        InputError { location: out.display().to_string(), message: error.to_string() }.into()
    } else {
        anyhow::Error::new(error).context(format!("training {}", config.display()))
    }
}

/// A flag value naming a variant of `T` by its serde name, `-` for `_` (`two-rings6` for
/// `Topology::TwoRings6`): a clap value parser for the crates' own enums.
///
/// # Errors
/// The serde message, which lists the names `T` accepts.
pub fn serde_name<T: serde::de::DeserializeOwned>(value: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(value.replace('-', "_")))
        .map_err(|e| e.to_string().replace('_', "-"))
}

/// The flag name of `value`, a variant of one of the crates' enums: its serde name, `_`
/// written `-`.
pub fn flag_name(value: &impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(|name| name.replace('_', "-")))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enum_flags_are_serde_names_with_dashes() {
        use activepose_sim::drone::Topology;
        assert_eq!(serde_name::<Topology>("two-rings6"), Ok(Topology::TwoRings6));
        let error = serde_name::<Topology>("ring9").unwrap_err();
        assert!(error.contains("ring9") && error.contains("three-rings24"), "{error}");
        assert_eq!(flag_name(&Topology::HighOuterRing16), "high-outer-ring16");
    }

    #[test]
    fn errors_name_the_flag_the_value_and_the_range() {
        let error = check_range("cams", [3, 30], 1..=24).unwrap_err();
        assert_eq!(error.to_string(), "--cams: 30 is outside the allowed range 1..=24");
        assert!(check_range("cams", [1, 24], 1..=24).is_ok());
        let error = check_at_least("steps", [0], 1).unwrap_err();
        assert_eq!(error.to_string(), "--steps: 0 is outside the allowed range >= 1");
        let error = check_positive_at_most("formation-scale", f32::NAN, 3.0).unwrap_err();
        assert_eq!(error.to_string(), "--formation-scale: NaN is outside the allowed range (0, 3]");
        assert!(check_positive_at_most("formation-scale", 3.0, 3.0).is_ok());
        assert!(check_positive_at_most("formation-scale", 0.0, 3.0).is_err());
    }

    #[test]
    fn a_missing_scene_file_is_named_with_the_flag() {
        let error = scene("/nonexistent/gym.toml").unwrap_err();
        assert_eq!(error.location, "--scene");
        assert!(error.message.contains("/nonexistent/gym.toml"), "{error}");
        let error = scene("moon").unwrap_err();
        assert!(error.message.contains("blank"), "{error}");
    }
}
