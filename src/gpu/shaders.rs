//! WGSL sources of the kernels. WGSL has no includes: each module is its files concatenated,
//! shared parts first (`types.wgsl` mirrors `gpu_types.rs`, `rng.wgsl` mirrors `rng.rs`,
//! `optics.wgsl` mirrors `optics.rs`, `free_surface.wgsl` the heightfield and Fermat's connection
//! through it, shared by the IR projector and the RGB camera's lights).

const TYPES: &str = include_str!("../../shaders/types.wgsl");
const RNG: &str = include_str!("../../shaders/rng.wgsl");
const OPTICS: &str = include_str!("../../shaders/optics.wgsl");
const TRACE: &str = include_str!("../../shaders/trace.wgsl");
const FREE_SURFACE: &str = include_str!("../../shaders/free_surface.wgsl");
const DISPARITY: &str = include_str!("../../shaders/disparity.wgsl");
const SENSOR: &str = include_str!("../../shaders/sensor.wgsl");
const RGB: &str = include_str!("../../shaders/rgb.wgsl");
const BLOCK_MATCH: &str = include_str!("../../shaders/block_match.wgsl");

/// The tracing module: ground truth, IR image and `ideal` depth entry points.
pub fn sensor_module() -> String {
    [TYPES, RNG, OPTICS, TRACE, FREE_SURFACE, SENSOR, DISPARITY].join("\n")
}

/// The RGB camera module.
pub fn rgb_module() -> String {
    [TYPES, RNG, OPTICS, TRACE, FREE_SURFACE, RGB].join("\n")
}

/// The block-matching module.
pub fn block_match_module() -> String {
    [TYPES, OPTICS, BLOCK_MATCH, DISPARITY].join("\n")
}

/// Every module with its name, for validation.
pub fn all_modules() -> Vec<(&'static str, String)> {
    vec![
        ("sensor", sensor_module()),
        ("rgb", rgb_module()),
        ("block_match", block_match_module()),
    ]
}
