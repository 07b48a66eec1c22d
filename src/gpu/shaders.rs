//! WGSL sources of the kernels, and the CPU ↔ WGSL contract. WGSL has no includes: each module
//! is a generated prelude followed by its files concatenated, shared parts first (`types.wgsl`
//! mirrors `gpu_types.rs`, `rng.wgsl` mirrors `rng.rs`, `optics.wgsl` mirrors `optics.rs`,
//! `free_surface.wgsl` the heightfield and Fermat's connection through it, shared by the IR
//! projector and the RGB camera's lights).
//!
//! # The contract
//!
//! Everything both languages must agree on is written once, on the Rust side, and the prelude
//! writes it into each module:
//!
//! - the **struct layouts**: `gpu_types.rs` and `shaders/types.wgsl`, field for field (WGSL
//!   cannot be generated from `#[repr(C)]`; sizes and offsets are checked by `tests/it/wgsl.rs`);
//! - the **bindings**: every `@group(g) @binding(b) var …` comes from the table of
//!   [`super::layout`] (the `shaders/` files declare none);
//! - the **constants** of [`SHARED_CONSTANTS`], by the same name on both sides:
//!
//! | WGSL `const` | Rust | used in |
//! | --- | --- | --- |
//! | `MATERIAL_DIFFUSE`, `MATERIAL_COATED`, `MATERIAL_INTERFACE` | `gpu_types::material_kind` | trace, sensor, rgb |
//! | `LIGHT_POINT`, `LIGHT_RECT` | `gpu_types::light_kind` | rgb |
//! | `MEDIUM_AIR`, `MEDIUM_LIQUID` | `gpu_types::MEDIUM_*` | trace, sensor, rgb |
//! | `LABEL_LIQUID_SURFACE` | `geometry::Label::LiquidSurface` | sensor, rgb |
//! | `STREAM_IR_NOISE`, `STREAM_RGB_NOISE` | `rng::stream::{IR_NOISE, RGB_NOISE}` | sensor, rgb |
//! | `TAU`, `PI` | `std::f32::consts` | rng, rgb |
//! | `RAY_EPSILON_M` | `trace::cpu::RAY_EPSILON_M` | trace, sensor, rgb |
//! | `MAX_STACK` | `trace::bvh::MAX_STACK` | trace |
//! | `CURVATURE_STEP_M`, `MIN_TUBE_SECTION_M2_SR` | `sensor::connection` | free_surface |
//! | `NO_DOT` | `sensor::projector::NO_DOT` | sensor |
//! | `DETECTOR_MEAN`, `DETECTOR_SIGMA` | `sensor::ir` | sensor |
//! | `LIQUID_SURFACE_ROUGHNESS`, `MIN_THROUGHPUT`, `MAX_BRANCHES`, `MAX_ENVIRONMENT_INTERFACES` | `sensor::rgb` | rgb |
//! | `GROUP_SIDE`, `MAX_SHIFTS`, `WAVE_TABLE` | `gpu::layout` | block_match, free_surface |
//!
//! - the **workgroup overrides** `TRACE_GROUP_X/Y` of the tracing modules (default
//!   [`GROUP_SIDE`]; the host sets them per adapter, `gpu::kernels::TraceGroup`).
//!
//! Not in the contract, on purpose: the WGSL-only constants `INF` (f32::MAX, WGSL has no
//! infinity), `NO_HIT` (no triangle) and `NO_SCORE` (block matching's "no score", −2, inline in
//! `depth::block_match`); and the literals of a mirrored formula that the Rust side writes inline
//! too (the PCG multipliers, 2⁻²⁴, the 10-bit full scale 1023, the solvers' iteration counts and
//! tolerances, the stratification primes, the 8 interfaces of `sensor::ideal_depth`, the sRGB curve):
//! they are the mirrored code itself, held to the CPU by `tests/it/gpu_equivalence.rs`. The GPU's
//! Fermat solver has its own f32 step and tolerances (`free_surface.wgsl`), not the CPU's f64
//! ones.
//!
//! `tests/it/wgsl.rs` parses every composed module with naga and checks each constant's value and
//! each global's group, binding and access against these tables, and that no `shaders/` file
//! declares a constant or binding of the contract by hand.

use super::layout::{
    BindGroup, GROUP_SIDE, MATCHING_GROUPS, MAX_SHIFTS, RGB_GROUPS, TRACING_GROUPS, WAVE_TABLE,
};
use crate::geometry::Label;
use crate::gpu_types::{light_kind, material_kind, MEDIUM_AIR, MEDIUM_LIQUID};
use crate::rng::stream;
use crate::sensor::{connection, ir, projector, rgb};
use crate::trace::{bvh, cpu};

const TYPES: &str = include_str!("../../shaders/types.wgsl");
const RNG: &str = include_str!("../../shaders/rng.wgsl");
const OPTICS: &str = include_str!("../../shaders/optics.wgsl");
const TRACE: &str = include_str!("../../shaders/trace.wgsl");
const FREE_SURFACE: &str = include_str!("../../shaders/free_surface.wgsl");
const DISPARITY: &str = include_str!("../../shaders/disparity.wgsl");
const SENSOR: &str = include_str!("../../shaders/sensor.wgsl");
const RGB: &str = include_str!("../../shaders/rgb.wgsl");
const BLOCK_MATCH: &str = include_str!("../../shaders/block_match.wgsl");

/// A constant's value and WGSL type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WgslValue {
    /// `u32`.
    U32(u32),
    /// `f32` (finite).
    F32(f32),
}

impl WgslValue {
    /// The WGSL type's name.
    pub fn wgsl_type(self) -> &'static str {
        match self {
            WgslValue::U32(_) => "u32",
            WgslValue::F32(_) => "f32",
        }
    }

    /// The WGSL literal. An `f32` is written as the shortest decimal that reads back as the
    /// same bits, with the `f` suffix, which naga reads as an f32 directly (no f64 rounding
    /// first): the kernels get the Rust value bit for bit.
    pub fn wgsl_literal(self) -> String {
        match self {
            WgslValue::U32(v) => format!("{v}u"),
            WgslValue::F32(v) => format!("{v:?}f"),
        }
    }
}

/// A constant both sides use, by its WGSL name (the Rust constant's name, prefixed where WGSL
/// has no modules).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SharedConstant {
    /// The WGSL name.
    pub name: &'static str,
    /// The value, read from the Rust constant.
    pub value: WgslValue,
}

const fn u32_const(name: &'static str, value: u32) -> SharedConstant {
    SharedConstant {
        name,
        value: WgslValue::U32(value),
    }
}

const fn f32_const(name: &'static str, value: f32) -> SharedConstant {
    SharedConstant {
        name,
        value: WgslValue::F32(value),
    }
}

/// Every constant of the contract (see the module's table), written into every module.
pub const SHARED_CONSTANTS: &[SharedConstant] = &[
    u32_const("MATERIAL_DIFFUSE", material_kind::DIFFUSE),
    u32_const("MATERIAL_COATED", material_kind::COATED),
    u32_const("MATERIAL_INTERFACE", material_kind::INTERFACE),
    u32_const("LIGHT_POINT", light_kind::POINT),
    u32_const("LIGHT_RECT", light_kind::RECT),
    u32_const("MEDIUM_AIR", MEDIUM_AIR),
    u32_const("MEDIUM_LIQUID", MEDIUM_LIQUID),
    u32_const("LABEL_LIQUID_SURFACE", Label::LiquidSurface as u32),
    u32_const("STREAM_IR_NOISE", stream::IR_NOISE),
    u32_const("STREAM_RGB_NOISE", stream::RGB_NOISE),
    f32_const("TAU", std::f32::consts::TAU),
    f32_const("PI", std::f32::consts::PI),
    f32_const("RAY_EPSILON_M", cpu::RAY_EPSILON_M),
    u32_const("MAX_STACK", bvh::MAX_STACK as u32),
    f32_const("CURVATURE_STEP_M", connection::CURVATURE_STEP_M as f32),
    f32_const("MIN_TUBE_SECTION_M2_SR", connection::MIN_TUBE_SECTION_M2_SR),
    u32_const("NO_DOT", projector::NO_DOT),
    f32_const("DETECTOR_MEAN", ir::DETECTOR_MEAN),
    f32_const("DETECTOR_SIGMA", ir::DETECTOR_SIGMA),
    f32_const("LIQUID_SURFACE_ROUGHNESS", rgb::LIQUID_SURFACE_ROUGHNESS),
    f32_const("MIN_THROUGHPUT", rgb::MIN_THROUGHPUT),
    u32_const("MAX_BRANCHES", rgb::MAX_BRANCHES as u32),
    u32_const(
        "MAX_ENVIRONMENT_INTERFACES",
        rgb::MAX_ENVIRONMENT_INTERFACES,
    ),
    u32_const("GROUP_SIDE", GROUP_SIDE),
    u32_const("MAX_SHIFTS", MAX_SHIFTS as u32),
    u32_const("WAVE_TABLE", WAVE_TABLE as u32),
];

/// The workgroup overrides of the tracing kernels (`@workgroup_size(TRACE_GROUP_X,
/// TRACE_GROUP_Y)`), set per adapter by `gpu::kernels::TraceGroup`.
pub const TRACE_GROUP_OVERRIDES: [&str; 2] = ["TRACE_GROUP_X", "TRACE_GROUP_Y"];

/// The generated head of a module: the constants, the overrides of a tracing module, and the
/// binding declarations of `groups` (group g at index g).
fn prelude(groups: &[BindGroup], tracing: bool) -> String {
    let mut s = String::from(
        "// Generated by gpu::shaders from the Rust side (the CPU <-> WGSL contract).\n",
    );
    for c in SHARED_CONSTANTS {
        s += &format!(
            "const {}: {} = {};\n",
            c.name,
            c.value.wgsl_type(),
            c.value.wgsl_literal()
        );
    }
    if tracing {
        for name in TRACE_GROUP_OVERRIDES {
            s += &format!("override {name}: u32 = {GROUP_SIDE}u;\n");
        }
    }
    for (group, bindings) in (0u32..).zip(groups) {
        s += &bindings.wgsl(group);
    }
    s
}

fn compose(groups: &[BindGroup], tracing: bool, files: &[&str]) -> String {
    let mut parts = vec![prelude(groups, tracing)];
    parts.extend(files.iter().map(|f| f.to_string()));
    parts.join("\n")
}

/// The tracing module: ground truth, IR image and `ideal` depth entry points.
pub fn sensor_module() -> String {
    compose(
        &TRACING_GROUPS,
        true,
        &[TYPES, RNG, OPTICS, TRACE, FREE_SURFACE, SENSOR, DISPARITY],
    )
}

/// The RGB camera module.
pub fn rgb_module() -> String {
    compose(
        &RGB_GROUPS,
        true,
        &[TYPES, RNG, OPTICS, TRACE, FREE_SURFACE, RGB],
    )
}

/// The block-matching module.
pub fn block_match_module() -> String {
    compose(
        &MATCHING_GROUPS,
        false,
        &[TYPES, OPTICS, BLOCK_MATCH, DISPARITY],
    )
}

/// Every module with its name and bind groups (group g at index g), for validation.
pub fn all_modules() -> Vec<(&'static str, String, &'static [BindGroup])> {
    vec![
        ("sensor", sensor_module(), &TRACING_GROUPS),
        ("rgb", rgb_module(), &RGB_GROUPS),
        ("block_match", block_match_module(), &MATCHING_GROUPS),
    ]
}

/// The hand-written files with their names (the contract's names must not be declared in them).
pub fn sources() -> [(&'static str, &'static str); 9] {
    [
        ("types.wgsl", TYPES),
        ("rng.wgsl", RNG),
        ("optics.wgsl", OPTICS),
        ("trace.wgsl", TRACE),
        ("free_surface.wgsl", FREE_SURFACE),
        ("disparity.wgsl", DISPARITY),
        ("sensor.wgsl", SENSOR),
        ("rgb.wgsl", RGB),
        ("block_match.wgsl", BLOCK_MATCH),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_literals_read_back_as_the_same_bits() {
        for c in SHARED_CONSTANTS {
            if let WgslValue::F32(v) = c.value {
                assert!(v.is_finite(), "{}", c.name);
                let text = c.value.wgsl_literal();
                let back: f32 = text.trim_end_matches('f').parse().unwrap();
                assert_eq!(back.to_bits(), v.to_bits(), "{}: {text}", c.name);
            }
        }
    }

    #[test]
    fn names_are_unique() {
        let mut names: Vec<&str> = SHARED_CONSTANTS.iter().map(|c| c.name).collect();
        names.extend(TRACE_GROUP_OVERRIDES);
        let all = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all);
    }
}
