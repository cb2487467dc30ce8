//! Errors of the simulator.

use thiserror::Error;

/// What went wrong building or running the simulated world.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A scene file could not be read or parsed.
    #[error("{source_name}: {message}")]
    SceneParse {
        /// The file (or built-in scene) it came from.
        source_name: String,
        /// The parser's message, with the line and the field.
        message: String,
    },
    /// A scene or config field holds a value outside its allowed range.
    #[error("{source_name}: `{field}` = {value} is outside the allowed range {allowed}")]
    InvalidField {
        /// The file, built-in scene or config it came from.
        source_name: String,
        /// The field, e.g. `obstacles[2].size`.
        field: String,
        /// The value given, as written.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// An unknown built-in scene name.
    #[error("unknown scene `{name}`; built-in scenes: {known}")]
    UnknownScene {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: String,
    },
}

impl SimError {
    /// [`SimError::InvalidField`]: `field` of `source_name` is `value`, outside `allowed`.
    pub fn invalid_field(
        source_name: impl Into<String>,
        field: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidField {
            source_name: source_name.into(),
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
