//! Writing results: to standard output, or atomically to a file.

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;

/// Writes `value` as pretty JSON to `path`, or to standard output when `path` is `None`.
/// A file is written to a temporary sibling first and renamed into place, so an interrupted
/// run never leaves a half-written result.
pub fn write_json(value: &impl Serialize, path: Option<&Path>) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    match path {
        None => std::io::stdout()
            .lock()
            .write_all(text.as_bytes())
            .context("writing to standard output"),
        Some(path) => write_atomically(path, text),
    }
}

/// Writes `content` to a temporary sibling of `path` and renames it into place, so an
/// interrupted run never leaves a half-written file.
pub fn write_atomically(path: &Path, content: impl AsRef<[u8]>) -> anyhow::Result<()> {
    activepose_eval::output::write_atomically(path, content.as_ref())
        .with_context(|| format!("writing {}", path.display()))
}
