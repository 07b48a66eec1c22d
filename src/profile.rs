//! Where a run's time goes, stage by stage: wall-clock seconds and calls per pipeline stage,
//! summed over the whole process (`liquidsim bench --dataset` and `--sequence` print them;
//! docs/performance.md records them).
//!
//! The counters are process-wide atomics, so timing costs two clock reads per stage call and no
//! lock. Stages that run beside each other (a sequence builds frame k + 1's world while frame k
//! renders) are each counted in full, so their sum can exceed the wall time. Nested stages (the
//! pattern inside the scene compile) are counted in both.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A stage of rendering a sample or a frame: the closed set the profile reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Loading and compiling a scene file: geometry, materials, sensor, world (everything
    /// below it that runs at load).
    SceneCompile,
    /// Generating the projector's dot pattern (inside the scene compile, unless reused).
    Pattern,
    /// Rendering the sensor's reference image (inside the scene compile, unless reused).
    ReferenceImage,
    /// Building worlds: flat arrays and BVH (inside the scene compile; per frame in a sequence).
    WorldBuild,
    /// A sequence frame's moving parts: the moved container, its free surface and their world.
    FrameMotion,
    /// The RGB camera (its image and its ground truth at pixel centres).
    Rgb,
    /// The IR image.
    Ir,
    /// Block matching of the IR image against the reference.
    Matching,
    /// Ideal-mode depth (triangulation along the traced path, no IR image).
    IdealDepth,
    /// The IR camera's ground truth (first-surface depth and labels).
    SensorTruth,
    /// Encoding and writing a sample's or frame's files.
    Write,
}

impl Stage {
    /// Every stage, in report order.
    pub const ALL: [Stage; 11] = [
        Stage::SceneCompile,
        Stage::Pattern,
        Stage::ReferenceImage,
        Stage::WorldBuild,
        Stage::FrameMotion,
        Stage::Rgb,
        Stage::Ir,
        Stage::Matching,
        Stage::IdealDepth,
        Stage::SensorTruth,
        Stage::Write,
    ];

    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::SceneCompile => "scene compile (all of it)",
            Stage::Pattern => "  of which projector pattern",
            Stage::ReferenceImage => "  of which reference image",
            Stage::WorldBuild => "world build (arrays + BVH)",
            Stage::FrameMotion => "frame motion (container, surface, world)",
            Stage::Rgb => "RGB camera (image + truth)",
            Stage::Ir => "IR image",
            Stage::Matching => "block matching",
            Stage::IdealDepth => "ideal depth",
            Stage::SensorTruth => "IR camera truth (depth, labels)",
            Stage::Write => "encode + write files",
        }
    }
}

const STAGES: usize = Stage::ALL.len();

#[allow(clippy::declare_interior_mutable_const)]
const ZERO: AtomicU64 = AtomicU64::new(0);
static NANOS: [AtomicU64; STAGES] = [ZERO; STAGES];
static CALLS: [AtomicU64; STAGES] = [ZERO; STAGES];

/// Runs `f`, adding its wall time to `stage`.
#[inline]
pub fn timed<T>(stage: Stage, f: impl FnOnce() -> T) -> T {
    let _timer = start(stage);
    f()
}

/// Times `stage` from now until the returned guard is dropped (the end of a function's scope,
/// early returns and `?` included).
#[inline]
pub fn start(stage: Stage) -> StageTimer {
    StageTimer {
        stage,
        start: Instant::now(),
    }
}

/// A running [`start`] of a stage: adds its wall time when dropped.
#[must_use = "the stage is timed until this guard is dropped"]
pub struct StageTimer {
    stage: Stage,
    start: Instant,
}

impl Drop for StageTimer {
    fn drop(&mut self) {
        let nanos = self.start.elapsed().as_nanos().min(u64::MAX as u128) as u64;
        NANOS[self.stage as usize].fetch_add(nanos, Ordering::Relaxed);
        CALLS[self.stage as usize].fetch_add(1, Ordering::Relaxed);
    }
}

/// One stage's totals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageTotal {
    /// The stage.
    pub stage: Stage,
    /// Wall-clock seconds summed over its calls.
    pub seconds: f64,
    /// Calls.
    pub calls: u64,
}

/// The totals of every stage since the process started.
pub fn snapshot() -> Vec<StageTotal> {
    Stage::ALL
        .iter()
        .map(|&stage| StageTotal {
            stage,
            seconds: NANOS[stage as usize].load(Ordering::Relaxed) as f64 * 1e-9,
            calls: CALLS[stage as usize].load(Ordering::Relaxed),
        })
        .collect()
}

/// What was added to each stage since `before` (an earlier [`snapshot`]): the profile of the
/// work in between, even while other work in the process is timed too.
pub fn since(before: &[StageTotal]) -> Vec<StageTotal> {
    snapshot()
        .into_iter()
        .zip(before)
        .map(|(now, then)| StageTotal {
            stage: now.stage,
            seconds: (now.seconds - then.seconds).max(0.0),
            calls: now.calls.saturating_sub(then.calls),
        })
        .collect()
}

/// A table of `totals` per unit of work (`per`: samples or frames, named `unit`): stage,
/// milliseconds per unit, calls per unit. Stages never called are left out.
pub fn table(totals: &[StageTotal], per: u64, unit: &str) -> String {
    let per = per.max(1) as f64;
    let mut out = format!(
        "  {:<42} {:>10} {:>9}\n",
        "stage",
        format!("ms/{unit}"),
        format!("calls/{unit}")
    );
    for t in totals.iter().filter(|t| t.calls > 0) {
        out += &format!(
            "  {:<42} {:>10.1} {:>9.2}\n",
            t.stage.name(),
            1e3 * t.seconds / per,
            t.calls as f64 / per
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timed_call_adds_its_time_and_one_call() {
        let before = snapshot();
        timed(Stage::Write, || {
            std::thread::sleep(std::time::Duration::from_millis(20))
        });
        let added = since(&before)[Stage::Write as usize];
        // Other tests may time writes at once: at least our call and our 20 ms were added.
        assert!(added.calls >= 1, "{added:?}");
        assert!(added.seconds >= 0.019, "{added:?}");
        assert!(added.seconds < 60.0, "{added:?}");
    }
}
