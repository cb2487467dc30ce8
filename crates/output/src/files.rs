//! Files written atomically: to a synced temporary sibling, then renamed into place, so a
//! crash or Ctrl-C never leaves a half-written file. Every output folder of activepose (a
//! sweep's, a training run's, the CLI's) is written through it.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: to `.<name>.partial` beside it, synced, then renamed
/// over it.
///
/// # Errors
/// The file system's error, for the temporary file or the rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let partial = path.with_file_name(format!(".{name}.partial"));
    let mut file = std::fs::File::create(&partial)?;
    file.write_all(bytes)?;
    file.sync_all()?;
    std::fs::rename(&partial, path)
}
