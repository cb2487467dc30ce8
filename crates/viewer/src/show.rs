//! One episode of a recording shown: converted to a `.rrd` file and opened in the external
//! `rerun` viewer (native or web), or only saved.

use std::path::PathBuf;

use activepose_formats::recording::Recording;
use rerun::blueprint::components::PlayState;

use crate::{launch, rrd};

/// How to show a recording.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ShowOptions {
    /// Write the Rerun file here and open no native viewer (with `web`, serve this file).
    pub save: Option<PathBuf>,
    /// Serve the web viewer on 127.0.0.1 instead of opening the native viewer.
    pub web: bool,
    /// The web viewer's port (9090 when `None`).
    pub web_port: Option<u16>,
    /// Start at the last step with the plots complete (instead of paused at the first).
    pub at_end: bool,
    /// The `rerun` viewer binary (see [`launch::find`] for where it is looked for otherwise).
    pub rerun: Option<PathBuf>,
}

/// Converts episode `episode` of `recording` and shows it as `options` say; prints the path
/// of a saved file.
///
/// # Errors
/// A missing viewer binary or display, or a failure writing the file.
pub fn show(recording: &Recording, episode: usize, options: &ShowOptions) -> anyhow::Result<()> {
    let opens = options.web || options.save.is_none();
    // Find the viewer before converting, so that a missing one fails at once.
    let rerun = if opens {
        if !options.web {
            launch::check_display()?;
        }
        let rerun = launch::find(options.rerun.as_deref())?;
        launch::check_version(&rerun)?;
        Some(rerun)
    } else {
        None
    };
    let (path, temporary) = match &options.save {
        Some(path) => (path.clone(), false),
        None => {
            (std::env::temp_dir().join(format!("activepose-view-{}.rrd", std::process::id())), true)
        }
    };
    let play = if options.at_end { PlayState::Following } else { PlayState::Paused };
    rrd::write(recording, episode, &path, play)?;
    if !temporary {
        println!("wrote {}", path.display());
    }
    let result = match rerun {
        None => Ok(()),
        Some(rerun) => launch::disable_analytics(&rerun).and_then(|()| {
            if options.web {
                launch::serve_web(&rerun, &path, options.web_port.unwrap_or(9090))
            } else {
                launch::open_native(&rerun, &path)
            }
        }),
    };
    if temporary {
        // Best effort: the file is ours and no longer needed.
        let _ = std::fs::remove_file(&path);
    }
    result
}
