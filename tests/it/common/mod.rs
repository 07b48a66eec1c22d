//! Helpers shared by the integration tests: scene files, the CLI, checked edits of scene text,
//! and the visible skips of paper-scale tests and of GPU tests without an adapter.

#[macro_use]
mod skip;
mod edit;

pub use edit::edit;
pub use skip::{full_tests, gpu, notice, test_name};

use liquidsim::scene::{self, Overrides, Scene};
use std::path::{Path, PathBuf};

/// Writes `text` as `name` in a fresh temporary folder and returns (folder guard, path).
pub fn scene_file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// Loads a scene from TOML text at the given size and spp.
pub fn load_text(text: &str, w: u32, h: u32, spp: u32) -> Scene {
    let (_dir, path) = scene_file("scene.toml", text);
    load(&path, w, h, spp)
}

/// Loads a scene file at the given size and spp.
pub fn load(path: &Path, w: u32, h: u32, spp: u32) -> Scene {
    let ov = Overrides {
        width_px: Some(w),
        height_px: Some(h),
        spp: Some(spp),
        seed: None,
    };
    scene::load(path, &ov).unwrap_or_else(|e| panic!("{e}"))
}

/// The repository root (for shipped scenes).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `liquidsim` binary with `args` and collects its output.
pub fn run_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_liquidsim"))
        .args(args)
        .output()
        .unwrap()
}

/// Asserts that a command succeeded (printing its stdout and stderr otherwise) and returns its
/// stdout.
pub fn expect_ok(o: &std::process::Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}
