//! `activepose view` (built with the `viewer` feature): a short 5-camera episode becomes a
//! `.rrd` that the Rerun viewer verifies and renders headless; the screenshot must show the
//! target's colour in the 3D view and in every camera's view, and the estimate's in the 3D
//! view and the plots (proportional regions of the layout, not exact pixels).
//!
//! Needs the viewer binary: `$ACTIVEPOSE_RERUN`, else the one scripts/install-viewer.sh
//! installs, else `rerun` on the PATH (the test fails with the install hint when none is
//! there), and a Vulkan driver (Debian's mesa-vulkan-drivers renders without a GPU).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::{activepose, scratch};

/// The viewer binary, as the doc above says.
fn rerun_binary() -> PathBuf {
    if let Some(path) = std::env::var_os("ACTIVEPOSE_RERUN") {
        return path.into();
    }
    let home = std::env::var_os("HOME").map(PathBuf::from).unwrap_or_default();
    let venv = home.join(".cache/activepose/rerun-0.36.3");
    // The real binary inside the package, not the Python wrapper (killing the wrapper on a
    // timeout would leave the viewer running).
    let site = venv.join("lib");
    let inside = std::fs::read_dir(&site)
        .into_iter()
        .flatten()
        .flatten()
        .map(|python| python.path().join("site-packages/rerun_sdk/rerun_cli/rerun"))
        .find(|p| p.is_file());
    inside.unwrap_or_else(|| {
        let on_path = Command::new("rerun").arg("--version").output();
        assert!(
            on_path.is_ok(),
            "no rerun viewer: run scripts/install-viewer.sh (or set ACTIVEPOSE_RERUN)"
        );
        "rerun".into()
    })
}

/// Records a 5-camera episode of `steps` steps and converts it with `view --save`.
fn episode_rrd(dir: &Path, steps: usize) -> PathBuf {
    let recording = dir.join("rec.json");
    let out = activepose(&[
        "simulate",
        "--cams",
        "5",
        "--humans",
        "4",
        "--episodes",
        "1",
        "--steps",
        &steps.to_string(),
        "--seed",
        "0",
        "--record",
        recording.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rrd = dir.join("out.rrd");
    let out = activepose(&[
        "view",
        recording.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
        "--at-end",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let size = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
    assert!(size > 10_000, "{} has {size} bytes", rrd.display());
    assert!(!dir.join(".out.rrd.partial").exists(), "the partial file was renamed");
    rrd
}

/// Runs `command` for at most `limit`, killing it (by its pid) past that; its stderr goes to
/// `log` (a file, so a talkative viewer never blocks on a full pipe) and comes back as text.
fn run_with_timeout(mut command: Command, limit: Duration, log: &Path) -> (bool, String) {
    let mut child = command
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).expect("the log file"))
        .spawn()
        .expect("the viewer starts");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let stderr = std::fs::read_to_string(log).unwrap_or_default();
    match status {
        Some(status) => (status.success(), stderr),
        None => (false, format!("killed after {limit:?}; stderr: {stderr}")),
    }
}

/// An RGBA screenshot.
struct Shot {
    width: usize,
    height: usize,
    rgba: Vec<u8>,
}

impl Shot {
    fn read(path: &Path) -> Shot {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        let mut decoder = png::Decoder::new(file);
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().unwrap();
        let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buffer).unwrap();
        let channels = info.color_type.samples();
        let rgba = buffer[..info.buffer_size()]
            .chunks(channels)
            .flat_map(|px| match channels {
                4 => [px[0], px[1], px[2], px[3]],
                3 => [px[0], px[1], px[2], 255],
                _ => [px[0], px[0], px[0], 255],
            })
            .collect();
        Shot { width: info.width as usize, height: info.height as usize, rgba }
    }

    /// Pixels within 40 per channel of `rgb` in the region given as fractions of the
    /// image, `[x0, y0, x1, y1]`.
    fn count(&self, region: [f64; 4], rgb: [u8; 3]) -> usize {
        let [x0, y0, x1, y1] = region;
        let xs = (x0 * self.width as f64) as usize..(x1 * self.width as f64) as usize;
        let ys = (y0 * self.height as f64) as usize..(y1 * self.height as f64) as usize;
        ys.flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let px = &self.rgba[(y * self.width + x) * 4..][..3];
                (0..3).all(|c| px[c].abs_diff(rgb[c]) <= 40)
            })
            .count()
    }
}

/// The colours of `crates/viewer/src/palette.rs`.
const TARGET: [u8; 3] = [255, 190, 0];
const ESTIMATE: [u8; 3] = [230, 40, 230];

/// The layout's regions as fractions of the screenshot, `[x0, y0, x1, y1]`, from the shares
/// of `crates/viewer/src/layout.rs` (3D : plots = 1.6 : 1 across; for 5 cameras the top
/// row and the camera strip split the height between the menu bar and the time panel about
/// 0.7 : 0.3), each shrunk inwards so that the borders do not matter.
struct Regions {
    view_3d: [f64; 4],
    plots: [f64; 4],
    cameras: Vec<[f64; 4]>,
}

fn regions(cameras: usize) -> Regions {
    // Menu bar on top, collapsed time panel at the bottom (fractions of a 1280x800 window).
    let (top, bottom) = (0.04, 0.95);
    let split = top + (bottom - top) * 0.70;
    let split_x = 1.6 / 2.6;
    let shrink = |[x0, y0, x1, y1]: [f64; 4]| {
        let (dx, dy) = (0.1 * (x1 - x0), 0.1 * (y1 - y0));
        [x0 + dx, y0 + dy, x1 - dx, y1 - dy]
    };
    Regions {
        view_3d: shrink([0.0, top, split_x, split]),
        plots: shrink([split_x, top, 1.0, split]),
        cameras: (0..cameras)
            .map(|i| {
                let w = 1.0 / cameras as f64;
                shrink([i as f64 * w, split, (i + 1) as f64 * w, bottom])
            })
            .collect(),
    }
}

/// What the screenshot lacks, empty when it shows everything.
fn missing(shot: &Shot) -> Vec<String> {
    let regions = regions(5);
    // Thresholds scale with the pixel density (the viewer may render at 2x).
    let scale = (shot.width as f64 / 1280.0).powi(2);
    let at_least = |n: f64| (n * scale) as usize;
    let mut missing = Vec::new();
    let mut want = |what: String, region: [f64; 4], rgb: [u8; 3], n: f64| {
        let got = shot.count(region, rgb);
        if got < at_least(n) {
            missing.push(format!("{what}: {got} px of {rgb:?}, want {}", at_least(n)));
        }
    };
    want("3D view, target".into(), regions.view_3d, TARGET, 30.0);
    want("3D view, estimate".into(), regions.view_3d, ESTIMATE, 10.0);
    want("plots, MPJPE line".into(), regions.plots, ESTIMATE, 10.0);
    for (i, region) in regions.cameras.iter().enumerate() {
        want(format!("cam {i}, target"), *region, TARGET, 10.0);
    }
    // And the colours stay where they belong (so the regions above are the right views): no
    // target in the plots, no 3D estimate in the camera images.
    let mut unwanted = |what: String, region: [f64; 4], rgb: [u8; 3]| {
        let got = shot.count(region, rgb);
        if got > at_least(3.0) {
            missing.push(format!("{what}: {got} px of {rgb:?}, want none"));
        }
    };
    unwanted("plots, target".into(), regions.plots, TARGET);
    for (i, region) in regions.cameras.iter().enumerate() {
        unwanted(format!("cam {i}, estimate"), *region, ESTIMATE);
    }
    missing
}

#[test]
fn a_recorded_episode_verifies_and_renders_in_every_view() {
    let dir = scratch("viewer");
    let rrd = episode_rrd(&dir, 15);
    let rerun = rerun_binary();
    let version = Command::new(&rerun).arg("--version").output().unwrap();
    let version = String::from_utf8_lossy(&version.stdout).into_owned();
    assert!(version.contains("0.36.3"), "{}: {version}", rerun.display());
    // Whichever binary this is, its usage analytics go off before it shows anything.
    let analytics = Command::new(&rerun).args(["analytics", "disable"]).output().unwrap();
    assert!(analytics.status.success(), "rerun analytics disable failed");

    let verify = Command::new(&rerun).args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    let report = String::from_utf8_lossy(&verify.stderr);
    assert!(
        verify.status.success() && report.contains("verified without error"),
        "rerun rrd verify: {report}"
    );

    // On a loaded machine the shot (taken a few frames after start) may come before the data
    // is in: one retry.
    let shot_path = dir.join("shot.png");
    let mut failures = Vec::new();
    for attempt in 0..2 {
        let _ = std::fs::remove_file(&shot_path);
        let mut command = Command::new(&rerun);
        command
            .args(["--port", "auto", "--bind", "127.0.0.1", "--headless"])
            .args(["--window-size", "1280x800", "--screenshot-to"])
            .arg(&shot_path)
            .arg(&rrd)
            // The viewer's saved state (window layout, recent files) stays in the scratch dir;
            // no log notifications over the views.
            .env("XDG_DATA_HOME", dir.join("xdg-data"))
            .env("RUST_LOG", "error");
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
            // The viewer wants one; a private one where the environment has none.
            command.env("XDG_RUNTIME_DIR", &dir);
        }
        let log = dir.join(format!("viewer-{attempt}.log"));
        let (ok, stderr) = run_with_timeout(command, Duration::from_secs(120), &log);
        assert!(ok && shot_path.is_file(), "headless screenshot (attempt {attempt}): {stderr}");
        let shot = Shot::read(&shot_path);
        assert!(shot.width >= 1280 && shot.height >= 800, "{}x{}", shot.width, shot.height);
        failures = missing(&shot);
        if failures.is_empty() {
            return;
        }
    }
    let keep = Path::new(env!("CARGO_TARGET_TMPDIR")).join("viewer-failed-shot.png");
    let _ = std::fs::copy(&shot_path, &keep);
    panic!("the screenshot ({}) lacks: {failures:#?}", keep.display());
}

#[test]
fn bad_requests_name_the_problem() {
    let dir = scratch("viewer-errors");
    let missing = dir.join("missing.json");
    let out = activepose(&["view", missing.to_str().unwrap(), "--save", "x.rrd"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("missing.json") && stderr.contains("cannot read"), "{stderr}");

    let recording = dir.join("rec.json");
    let out = activepose(&[
        "simulate",
        "--cams",
        "2",
        "--humans",
        "1",
        "--episodes",
        "2",
        "--steps",
        "3",
        "--record",
        recording.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rrd = dir.join("e.rrd");
    let out = activepose(&[
        "view",
        recording.to_str().unwrap(),
        "--episode",
        "2",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--episode") && stderr.contains("0..=1"), "{stderr}");
    // Episode 1 converts.
    let out = activepose(&[
        "view",
        recording.to_str().unwrap(),
        "--episode",
        "1",
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(out.status.success() && rrd.is_file(), "{}", String::from_utf8_lossy(&out.stderr));

    let broken = dir.join("broken.json");
    let text = std::fs::read_to_string(&recording).unwrap();
    std::fs::write(&broken, text.replacen("\"people\":[[", "\"people\":[[[9,9,9],", 1)).unwrap();
    let out = activepose(&["view", broken.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("episodes[0].steps[0].people[0]"), "{stderr}");

    // Viewing (no --save) needs the viewer binary; a wrong one is named with the fix.
    let out = Command::new(env!("CARGO_BIN_EXE_activepose"))
        .args(["view", recording.to_str().unwrap(), "--web"])
        .env("ACTIVEPOSE_RERUN", dir.join("no-rerun-here"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("no-rerun-here"), "{stderr}");
    // The native viewer needs a display: without one it fails before converting anything.
    let out = Command::new(env!("CARGO_BIN_EXE_activepose"))
        .args(["view", recording.to_str().unwrap()])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("DISPLAY") && stderr.contains("--web"),
        "{stderr}"
    );
    let out = activepose(&["simulate", "--steps", "1", "--episodes", "1", "--web"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--web") && stderr.contains("--view"), "{stderr}");
}
