//! liquidsim's integration tests, in one binary so that wgpu and the crate link once.
//!
//! `cargo test` runs the quick suite. The paper-scale tests (full-size renders, long GPU
//! comparisons) sit in a `paper_scale` submodule of their file and skip with a notice unless
//! `LIQUIDSIM_FULL_TESTS=1`: `LIQUIDSIM_FULL_TESTS=1 cargo test --test it paper_scale` runs exactly
//! them. `LIQUIDSIM_FUZZ_SECONDS=30 cargo test --test it fuzz` fuzzes longer.
//!
//! The fuzz module installs this binary's global allocator, which refuses any single allocation over
//! 1 GiB (see [`fuzz::MAX_ALLOC_BYTES`]); no other test comes near it.

#[macro_use]
mod common;

mod block_matching;
mod cli_render;
mod dataset;
mod export;
mod fill_estimate;
mod free_surface_precision;
mod fuzz;
mod gltf_container;
mod gpu_equivalence;
mod hostile_recordings;
mod hostile_scene;
mod ir_radiometry;
mod module_layers;
mod mug_ground_truth;
mod optics;
mod output_safety;
mod projector_shadows;
mod rgb_radiometry;
mod schema;
mod sensor_depth;
mod sequence;
mod sequence_static;
mod slosh_surface;
mod tracer;
mod viscosity_estimate;
mod wgsl;
