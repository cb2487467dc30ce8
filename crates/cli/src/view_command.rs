//! `activepose view`: a recording in the Rerun viewer (docs/viewer.md).

use std::path::PathBuf;

use crate::input::InputError;
use activepose_formats::recording::Recording;

/// Long help of `activepose view`.
pub const LONG_ABOUT: &str = "Convert one episode of a recording (`activepose simulate --record FILE.json`, or `activepose eval --keep-recordings N`; format docs/recording.md) into Rerun data with a fixed layout and open it: a 3D view of the scene, cameras, people, the team's reconstruction and the policy's prediction; one image view per camera with its detections; plots of target MPJPE, team reward, each camera's CTCR and the closest camera-person distance; a timeline to scrub and play.

By default it opens the native viewer (needs a display); --web serves the web viewer on 127.0.0.1 instead; --save OUT.rrd writes the Rerun file and opens nothing (unless --web). The viewer is the `rerun` binary of rerun-sdk==0.36.3 (scripts/install-viewer.sh installs it); before starting it, `activepose view` runs `rerun analytics disable`. Needs a build with the `viewer` feature: cargo build --release --features viewer -p activepose-cli.";

/// Show one episode of a recording in the Rerun viewer.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording (JSON, docs/recording.md).
    pub recording: PathBuf,
    /// The episode to show, counting from 0.
    #[arg(long, default_value_t = 0)]
    pub episode: usize,
    /// How to show it.
    #[command(flatten)]
    pub viewer: ViewerFlags,
}

/// How to show a recording (`view`, and `simulate --view`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ViewerFlags {
    /// Write the Rerun file here and open no native viewer (with --web, serve this file).
    #[arg(long, value_name = "OUT.rrd")]
    pub save: Option<PathBuf>,
    /// Serve the web viewer on 127.0.0.1 (port --web-port) instead of opening the native
    /// viewer; Ctrl-C stops it.
    #[arg(long)]
    pub web: bool,
    /// The web viewer's port, with --web [default: 9090].
    #[arg(long, value_name = "PORT")]
    pub web_port: Option<u16>,
    /// Start at the last step with the plots complete (instead of paused at the first).
    #[arg(long)]
    pub at_end: bool,
    /// The `rerun` viewer binary [default: $ACTIVEPOSE_RERUN, else the one
    /// scripts/install-viewer.sh installs, else `rerun` on the PATH].
    #[arg(long, value_name = "PATH")]
    pub rerun: Option<PathBuf>,
}

impl ViewerFlags {
    /// Refuses viewer flags given without `needed` (the flag that turns viewing on).
    ///
    /// # Errors
    /// An [`InputError`] naming the first such flag.
    pub fn check_unused(&self, needed: &str) -> Result<(), InputError> {
        let given = [
            ("--save", self.save.is_some()),
            ("--web", self.web),
            ("--web-port", self.web_port.is_some()),
            ("--at-end", self.at_end),
            ("--rerun", self.rerun.is_some()),
        ];
        match given.iter().find(|(_, given)| *given) {
            Some((flag, _)) => Err(InputError {
                location: (*flag).into(),
                message: format!("only applies with {needed}"),
            }),
            None => Ok(()),
        }
    }
}

/// Fails when this binary was built without the `viewer` feature.
///
/// # Errors
/// The message says how to build it with the feature.
pub fn check_available() -> anyhow::Result<()> {
    if cfg!(feature = "viewer") {
        Ok(())
    } else {
        anyhow::bail!(
            "this activepose was built without the `viewer` feature: build it with `cargo build --release --locked -p activepose-cli --features viewer` (about 400 more crates; see docs/viewer.md)"
        )
    }
}

/// Runs the command.
///
/// # Errors
/// A build without the viewer, a missing or malformed recording or an episode out of range
/// (exit 2), a missing viewer binary, or a failure writing the file.
pub fn run(args: &Args) -> anyhow::Result<()> {
    check_available()?;
    let recording = activepose_formats::recording::read(&args.recording)?;
    let episodes = recording.episodes.len();
    if args.episode >= episodes {
        return Err(InputError {
            location: "--episode".into(),
            message: format!(
                "{} is out of range: {} has {episodes} episode{} (0..={})",
                args.episode,
                args.recording.display(),
                if episodes == 1 { "" } else { "s" },
                episodes - 1
            ),
        }
        .into());
    }
    show(&recording, args.episode, &args.viewer)
}

/// Converts episode `episode` of `recording` and shows it as `flags` say
/// ([`activepose_viewer::show`]).
///
/// # Errors
/// A missing viewer binary or display, or a failure writing the file.
#[cfg(feature = "viewer")]
pub fn show(recording: &Recording, episode: usize, flags: &ViewerFlags) -> anyhow::Result<()> {
    let options = activepose_viewer::ShowOptions {
        save: flags.save.clone(),
        web: flags.web,
        web_port: flags.web_port,
        at_end: flags.at_end,
        rerun: flags.rerun.clone(),
    };
    activepose_viewer::show(recording, episode, &options)
}

/// Without the `viewer` feature: the error of [`check_available`].
///
/// # Errors
/// Always.
#[cfg(not(feature = "viewer"))]
pub fn show(_recording: &Recording, _episode: usize, flags: &ViewerFlags) -> anyhow::Result<()> {
    // Read the flags so that they count as used in this build too.
    flags.check_unused("a build with the `viewer` feature")?;
    check_available()
}
