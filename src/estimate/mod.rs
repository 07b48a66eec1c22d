//! Estimators that read what a real sensor gives (images, depth, intrinsics, poses) and never the
//! ground truth: [`fill`] is paper 1's liquid fill level from RGB-D views, [`viscosity`] paper 2's
//! liquid class and viscosity from the surface motion of a depth sequence. [`sensor_files`] reads
//! and checks their inputs: a broken recording is refused with the file and the reason.
//!
//! Nothing here imports `scene`, `trace` or the liquid library: `eval` is the only place that joins
//! an estimate with the truth.

pub mod fill;
pub mod sensor_files;
pub mod viscosity;
