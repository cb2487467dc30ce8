//! Records the commit this crate is built from as `ACTIVEPOSE_BUILD_COMMIT` (12 hex digits,
//! `-dirty` when tracked files differed from it at build time, `unknown` outside a git
//! checkout), which every run's `summary.json` carries. It reruns when the checkout's HEAD,
//! branch or index changes (a commit, a checkout, a `git add`) and when a file under the
//! workspace's `crates/` changes (so `-dirty` follows edits).

use std::process::Command;

/// The trimmed output of `git ARGS` run in this crate's folder; `None` when git fails.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]);
    // No optional locks: the status must not rewrite the index, which would rerun this.
    let dirty = git(&["--no-optional-locks", "status", "--porcelain", "--untracked-files=no"])
        .is_some_and(|changes| !changes.is_empty());
    let value = match commit {
        Some(commit) if dirty => format!("{commit}-dirty"),
        Some(commit) => commit,
        None => "unknown".to_owned(),
    };
    println!("cargo:rustc-env=ACTIVEPOSE_BUILD_COMMIT={value}");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=../../crates");
    // Only paths that exist: cargo reruns a script whose watched file is missing every time.
    let watch = |path: String| {
        if std::path::Path::new(&path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    };
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        watch(format!("{dir}/HEAD"));
        watch(format!("{dir}/index"));
    }
    // Refs live in the common git dir (the same one except in a worktree).
    if let Some(common) = git(&["rev-parse", "--path-format=absolute", "--git-common-dir"]) {
        watch(format!("{common}/packed-refs"));
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch(format!("{common}/{branch}"));
        }
    }
}
