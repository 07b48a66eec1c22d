//! Estimators that read what a real sensor gives (images, depth, intrinsics, poses) and never the
//! ground truth: [`fill`] is paper 1's liquid fill level from RGB-D views.
//!
//! Nothing here imports `scene`, `trace` or the liquid library: `eval` is the only place that joins
//! an estimate with the truth.

pub mod fill;
