//! The GPU backend: the CPU tracer's sensor passes (ground truth, IR image, `ideal` depth and
//! block matching) as WGSL compute kernels through wgpu. The CPU path is the oracle; every kernel
//! mirrors a CPU function named in its comment, and `tests/it/gpu_equivalence.rs` holds them to it.
//!
//! Adapter choice: `WGPU_BACKEND` (e.g. `vulkan`) restricts the backends wgpu enumerates and
//! `WGPU_ADAPTER_NAME` picks an adapter by a case-insensitive substring of its name; otherwise a
//! discrete GPU is preferred over an integrated, virtual, then software one. `--backend auto`
//! takes only hardware adapters (a software rasteriser such as lavapipe is slower than the CPU
//! backend), `--backend gpu` takes any.
//!
//! The submodules depend one way, bottom to top: [`layout`] (bind groups, binding by binding) →
//! [`shaders`] (the WGSL modules and their generated prelude) → [`kernels`] (layouts and
//! pipelines) → [`device`] (the open device, its kernels built once) → [`world`] (the uploaded
//! World, buffer helpers) → [`sensor`] → [`rgb`]; this file (backend choice) uses them.
//! `tests/it/wgsl.rs` fails when a submodule uses one above it.

pub mod device;
pub mod kernels;
pub mod layout;
pub mod rgb;
pub mod sensor;
pub mod shaders;
pub mod world;

pub use device::{GpuContext, GpuError};
use std::fmt;

/// Which implementation renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Backend {
    /// The CPU tracer (rayon over all cores).
    Cpu,
    /// A GPU adapter through wgpu; an error if there is none.
    Gpu,
    /// A hardware GPU when one exists, else the CPU (with a one-line notice).
    Auto,
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        })
    }
}

/// Resolves `--backend`: `Ok(None)` means the CPU. `auto` probes once and says in one notice what
/// it chose (a hardware adapter, or the CPU and why); `gpu` without any adapter is an error.
pub fn select(backend: Backend) -> Result<Option<GpuContext>, GpuError> {
    match backend {
        Backend::Cpu => Ok(None),
        Backend::Gpu => GpuContext::open(false).map(Some),
        Backend::Auto => {
            if let Some(why) = no_gpu_device() {
                eprintln!("liquidsim: {why}; rendering on the CPU");
                return Ok(None);
            }
            match GpuContext::open(true) {
                Ok(ctx) => {
                    eprintln!("liquidsim: rendering on {}", ctx.describe());
                    Ok(Some(ctx))
                }
                Err(e) => {
                    eprintln!("liquidsim: {e}; rendering on the CPU");
                    Ok(None)
                }
            }
        }
    }
}

/// Why this machine cannot have a hardware GPU, told without starting a graphics API: on Linux
/// every GPU driver (Mesa's DRM drivers, NVIDIA's) exposes a device node, so a machine with none
/// of `/dev/dri/renderD*` and `/dev/nvidia*` has none. `None` elsewhere (or with nodes present):
/// then only wgpu can tell.
pub fn no_gpu_device() -> Option<String> {
    if !cfg!(target_os = "linux") {
        return None;
    }
    let has = |dir: &str, prefix: &str| {
        std::fs::read_dir(dir).is_ok_and(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
        })
    };
    if has("/dev/dri", "renderD") || has("/dev", "nvidia") {
        return None;
    }
    Some("no GPU device on this machine (no /dev/dri/renderD* or /dev/nvidia*)".into())
}
