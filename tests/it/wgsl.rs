//! Every WGSL module parses and validates with naga (no GPU needed), and every struct the
//! kernels share with Rust has the size and member offsets of its `#[repr(C)]` twin.

use liquidsim::gpu::shaders;
use liquidsim::gpu_types::*;
use naga::{Module, TypeInner};
use obvhs::bvh2::node::Bvh2Node;
use obvhs::triangle::Triangle;
use std::mem::{offset_of, size_of};

fn parse(name: &str, source: &str) -> Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    module
}

/// (size, member name → offset) of WGSL struct `name`.
fn layout(module: &Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no WGSL struct {name}"));
    let TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name} is not a struct");
    };
    let members = members
        .iter()
        .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
        .collect();
    (*span, members)
}

fn check(module: &Module, name: &str, size: usize, offsets: &[(&str, usize)]) {
    let (span, members) = layout(module, name);
    assert_eq!(span as usize, size, "size of {name}");
    assert_eq!(members.len(), offsets.len(), "member count of {name}");
    for ((wgsl_name, wgsl_offset), (rust_name, rust_offset)) in members.iter().zip(offsets) {
        assert_eq!(wgsl_name, rust_name, "member order of {name}");
        assert_eq!(*wgsl_offset as usize, *rust_offset, "{name}.{rust_name}");
    }
}

macro_rules! fields {
    ($t:ty; $($f:ident),*) => { &[$((stringify!($f), offset_of!($t, $f))),*] };
}

#[test]
fn every_module_validates() {
    for (name, source) in shaders::all_modules() {
        let module = parse(name, &source);
        assert!(
            !module.entry_points.is_empty(),
            "{name} has no entry points"
        );
    }
}

#[test]
fn shared_structs_match_their_rust_twins() {
    let module = parse("sensor", &shaders::sensor_module());
    check(
        &module,
        "TriInfo",
        size_of::<GpuTriInfo>(),
        fields!(GpuTriInfo; material, label, front_medium, back_medium),
    );
    check(
        &module,
        "TriNormals",
        size_of::<GpuTriNormals>(),
        fields!(GpuTriNormals; n),
    );
    check(
        &module,
        "Material",
        size_of::<GpuMaterial>(),
        fields!(GpuMaterial; kind, roughness, coat_ior, checker_size_m, albedo_rgb, albedo_ir, albedo2_rgb, albedo2_ir),
    );
    check(
        &module,
        "Medium",
        size_of::<GpuMedium>(),
        fields!(GpuMedium; n_rgb, n_ir, diffuse_rgb, diffuse_ir, sigma_a_rgb, sigma_a_ir, albedo_rgb, albedo_ir),
    );
    check(
        &module,
        "Camera",
        size_of::<GpuCamera>(),
        fields!(GpuCamera; right, down, forward, position, fx, fy, cx, cy, width, height, _pad),
    );
    check(
        &module,
        "SensorParams",
        size_of::<GpuSensorParams>(),
        fields!(GpuSensorParams; ir, projector, baseline_m, z_ref_m, disparity_step_px, min_range_m,
            max_range_m, max_row_mismatch_px, surface_z_m, has_surface, peak_at_1m, ambient, spp,
            seed, frame, noise, pattern_width, pattern_height, pattern_scale, pattern_half_x,
            pattern_half_y, window_px, d_min, shifts, min_correlation, min_texture,
            uniqueness_margin, uniqueness_exclusion_px, left_right_px, grid_nx, grid_ny, wave_samples,
            _pad1, _pad2),
    );
    check(
        &module,
        "Triangle",
        size_of::<Triangle>(),
        fields!(Triangle; v0, v1, v2),
    );
    check(
        &module,
        "BvhNode",
        size_of::<Bvh2Node>(),
        &[
            ("min", offset_of!(Bvh2Node, aabb.min)),
            ("_pad_min", offset_of!(Bvh2Node, aabb.min) + 12),
            ("max", offset_of!(Bvh2Node, aabb.max)),
            ("_pad_max", offset_of!(Bvh2Node, aabb.max) + 12),
            ("prim_count", offset_of!(Bvh2Node, prim_count)),
            ("first_index", offset_of!(Bvh2Node, first_index)),
            ("_meta", offset_of!(Bvh2Node, first_index) + 4),
        ],
    );
}

#[test]
fn rgb_structs_match_their_rust_twins() {
    let module = parse("rgb", &shaders::rgb_module());
    check(
        &module,
        "Light",
        size_of::<GpuLight>(),
        fields!(GpuLight; kind, samples, _pad0, position, _pad1, intensity, _pad2, edge_u, _pad3, edge_v, _pad4),
    );
    check(
        &module,
        "RgbParams",
        size_of::<GpuRgbParams>(),
        fields!(GpuRgbParams; camera, environment, spp, seed, frame, max_bounces, exposure,
            noise_read_std, noise_shot_gain, light_count, row_offset, surface_z_m, has_surface,
            wave_samples),
    );
}

#[test]
fn wgsl_rng_constants_match_the_rust_stream_ids() {
    // The IR noise stream id is spelled in both languages; a drift would decorrelate nothing
    // visibly but break CPU/GPU equality of every noisy IR image.
    let source = shaders::sensor_module();
    let id = format!("0x{:X}u", liquidsim::rng::stream::IR_NOISE);
    assert!(
        source.contains(&format!("const STREAM_IR_NOISE: u32 = {id};")),
        "{id}"
    );
}
