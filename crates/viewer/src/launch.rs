//! Running the external Rerun viewer (the `rerun` binary of the `rerun-sdk==0.36.3` Python
//! package, see scripts/install-viewer.sh): finding it, switching its usage analytics off,
//! opening a file natively or serving it to a browser, always bound to 127.0.0.1.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;

/// The viewer version the `.rrd` files are written for.
pub const VERSION: &str = "0.36.3";

/// Where scripts/install-viewer.sh puts the viewer, under `$HOME`.
const INSTALLED: &str = ".cache/activepose/rerun-0.36.3/bin/rerun";

/// The viewer binary: `explicit` (`--rerun`), else `$ACTIVEPOSE_RERUN`, else the one
/// scripts/install-viewer.sh installs (the pinned version), else `rerun` on the `PATH`.
///
/// # Errors
/// None of them exists; the message says how to install it.
pub fn find(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(path) = explicit {
        return runnable(path).with_context(|| {
            format!(
                "--rerun {}: no such viewer binary (scripts/install-viewer.sh installs rerun {VERSION})",
                path.display()
            )
        });
    }
    if let Some(path) = std::env::var_os("ACTIVEPOSE_RERUN") {
        let path = PathBuf::from(path);
        return runnable(&path).with_context(|| {
            format!(
                "ACTIVEPOSE_RERUN={}: no such viewer binary (scripts/install-viewer.sh installs rerun {VERSION})",
                path.display()
            )
        });
    }
    let on_path = std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).map(|p| p.join("rerun")).collect::<Vec<_>>())
        .unwrap_or_default();
    let installed = std::env::var_os("HOME").map(|home| PathBuf::from(home).join(INSTALLED));
    installed
        .into_iter()
        .chain(on_path)
        .find(|p| p.is_file())
        .with_context(|| {
            format!(
                "no `rerun` viewer found (tried --rerun, $ACTIVEPOSE_RERUN, ~/{INSTALLED} and the PATH): run scripts/install-viewer.sh (it installs rerun-sdk=={VERSION}), or pass --rerun PATH"
            )
        })
}

fn runnable(path: &Path) -> anyhow::Result<PathBuf> {
    anyhow::ensure!(path.is_file(), "not a file");
    Ok(path.to_owned())
}

/// Checks the viewer's version: warns when it is not [`VERSION`] (other versions may not
/// read the file).
///
/// # Errors
/// The binary does not run.
pub fn check_version(rerun: &Path) -> anyhow::Result<()> {
    let output = Command::new(rerun)
        .arg("--version")
        .output()
        .with_context(|| format!("running {} --version", rerun.display()))?;
    let version = String::from_utf8_lossy(&output.stdout);
    if !version.contains(VERSION) {
        eprintln!(
            "warning: {} is `{}`, the files are written for rerun {VERSION} (scripts/install-viewer.sh installs it)",
            rerun.display(),
            version.trim()
        );
    }
    Ok(())
}

/// Switches the viewer's usage analytics off (`rerun analytics disable`, which writes its
/// config file; it is on by default) and says so.
///
/// # Errors
/// The command fails.
pub fn disable_analytics(rerun: &Path) -> anyhow::Result<()> {
    let status = Command::new(rerun)
        .args(["analytics", "disable"])
        .stdout(std::process::Stdio::null())
        .status()
        .with_context(|| format!("running {} analytics disable", rerun.display()))?;
    anyhow::ensure!(status.success(), "`{} analytics disable` failed ({status})", rerun.display());
    eprintln!("rerun's usage analytics: disabled (`rerun analytics disable`; see README.md)");
    Ok(())
}

/// Checks that there is a display for the native viewer.
///
/// # Errors
/// Neither `DISPLAY` nor `WAYLAND_DISPLAY` is set; the message names the alternatives.
pub fn check_display() -> anyhow::Result<()> {
    let display = ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()));
    anyhow::ensure!(
        display,
        "no display to open the viewer on (neither DISPLAY nor WAYLAND_DISPLAY is set): use --web to view it in a browser, or --save OUT.rrd and open the file elsewhere with `rerun OUT.rrd`"
    );
    Ok(())
}

/// Opens `file` in the native viewer and waits until it is closed.
///
/// # Errors
/// No display to open a window on, or the viewer fails.
pub fn open_native(rerun: &Path, file: &Path) -> anyhow::Result<()> {
    check_display()?;
    let status = Command::new(rerun)
        .args(["--port", "auto", "--bind", "127.0.0.1"])
        .arg(file)
        .status()
        .with_context(|| format!("starting {}", rerun.display()))?;
    anyhow::ensure!(status.success(), "the viewer exited with {status}");
    Ok(())
}

/// Serves `file` and the web viewer on 127.0.0.1 (the web viewer on `web_port`), prints the
/// address to open, and waits until the viewer is stopped (Ctrl-C).
///
/// # Errors
/// No free port, or the viewer fails.
pub fn serve_web(rerun: &Path, file: &Path, web_port: u16) -> anyhow::Result<()> {
    let grpc_port = std::net::TcpListener::bind(("127.0.0.1", 0))
        .and_then(|l| l.local_addr())
        .context("finding a free port for the viewer's data server")?
        .port();
    println!(
        "serving the web viewer: open http://127.0.0.1:{web_port}/?url=rerun%2Bhttp://localhost:{grpc_port}/proxy (Ctrl-C stops it)"
    );
    let status = Command::new(rerun)
        .args(["--serve-web", "--bind", "127.0.0.1"])
        .args(["--port", &grpc_port.to_string()])
        .args(["--web-viewer-port", &web_port.to_string()])
        .arg(file)
        .status()
        .with_context(|| format!("starting {}", rerun.display()))?;
    anyhow::ensure!(status.success(), "the viewer exited with {status}");
    Ok(())
}
