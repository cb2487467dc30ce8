//! Errors of the pose crate.

use thiserror::Error;

/// What was wrong with the input of a triangulation, metric or reward.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PoseError {
    /// A view has a different number of joints than the first view (or the ground truth).
    #[error("{what} has {got} joints, expected {expected} (every view needs the same joints)")]
    JointCountMismatch {
        /// Which input, e.g. `"view 2"` or `"ground truth"`.
        what: String,
        /// Joint count of the first view.
        expected: usize,
        /// Joint count found.
        got: usize,
    },
    /// More views or players than the bit sets can hold, or than an exact method allows.
    #[error("{what}: got {got}, at most {max} allowed")]
    TooMany {
        /// What was counted (`"views"`, `"players for the exact Shapley value"`).
        what: &'static str,
        /// How many were given.
        got: usize,
        /// The limit.
        max: usize,
    },
    /// A configuration value outside its allowed range.
    #[error("config field `{field}` = {value} is outside the allowed range {allowed}")]
    InvalidConfig {
        /// Field name, as in the config file.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// Fewer items than an operation needs.
    #[error("{what}: got {got}, need at least {min}")]
    TooFew {
        /// What was counted.
        what: &'static str,
        /// How many were given.
        got: usize,
        /// The minimum.
        min: usize,
    },
    /// A combination of settings this operation does not support.
    #[error("not supported: {what}")]
    Unsupported {
        /// What was asked for.
        what: &'static str,
    },
    /// A trained model whose parts do not fit (wrong format, layer sizes, values).
    #[error("invalid model: {message}")]
    InvalidModel {
        /// What does not fit.
        message: String,
    },
    /// A number that must be finite was NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which value.
        what: String,
    },
}

/// `Ok` when `ok` holds, else [`PoseError::InvalidConfig`] for `field` = `value` with the
/// `allowed` range in words: one line per field in a config's `validate`, which stops at the
/// first bad field.
pub(crate) fn check(
    ok: bool,
    field: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<(), PoseError> {
    if ok { Ok(()) } else { Err(PoseError::InvalidConfig { field, value, allowed }) }
}
