//! Every WGSL module parses and validates with naga (no GPU needed); every struct the kernels
//! share with Rust has the size and member offsets of its `#[repr(C)]` twin; and the rest of the
//! CPU ↔ WGSL contract (`gpu::shaders`): every shared constant has its Rust value and every
//! binding its number and access in `gpu::layout`, and no shader file writes one by hand.

use liquidsim::gpu::layout::{Access, BindGroup};
use liquidsim::gpu::shaders::{self, WgslValue, SHARED_CONSTANTS, TRACE_GROUP_OVERRIDES};
use liquidsim::gpu_types::*;
use naga::{AddressSpace, Expression, Literal, Module, StorageAccess, TypeInner};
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
    for (name, source, _) in shaders::all_modules() {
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

/// What in `module` breaks the contract: a shared constant missing or with another value than
/// the Rust side's, a binding that is not the table's (group g is `groups[g]`), or a table entry
/// the module does not declare.
fn contract_errors(module: &Module, groups: &[BindGroup]) -> Vec<String> {
    let mut errors = Vec::new();
    for shared in SHARED_CONSTANTS {
        let Some(c) = module
            .constants
            .iter()
            .map(|(_, c)| c)
            .find(|c| c.name.as_deref() == Some(shared.name))
        else {
            errors.push(format!("const {} is not declared", shared.name));
            continue;
        };
        let same = match (&module.global_expressions[c.init], shared.value) {
            (Expression::Literal(Literal::U32(w)), WgslValue::U32(r)) => *w == r,
            (Expression::Literal(Literal::F32(w)), WgslValue::F32(r)) => w.to_bits() == r.to_bits(),
            _ => false,
        };
        if !same {
            errors.push(format!(
                "const {} is {:?}, the Rust side {:?}",
                shared.name, module.global_expressions[c.init], shared.value
            ));
        }
    }
    let mut declared = 0;
    for (_, var) in module.global_variables.iter() {
        let Some(rb) = &var.binding else { continue };
        declared += 1;
        let name = var.name.as_deref().unwrap_or("?");
        let Some(entry) = groups
            .get(rb.group as usize)
            .and_then(|g| g.bindings.get(rb.binding as usize))
        else {
            errors.push(format!(
                "{name} at @group({}) @binding({}) is not in the layout",
                rb.group, rb.binding
            ));
            continue;
        };
        if entry.name != name {
            errors.push(format!(
                "@group({}) @binding({}) is {name}, the layout's {}",
                rb.group, rb.binding, entry.name
            ));
        }
        let access = match var.space {
            AddressSpace::Uniform => Some(Access::Uniform),
            AddressSpace::Storage { access } if access == StorageAccess::LOAD => Some(Access::Read),
            AddressSpace::Storage { access }
                if access == StorageAccess::LOAD | StorageAccess::STORE =>
            {
                Some(Access::ReadWrite)
            }
            _ => None,
        };
        if access != Some(entry.access) {
            errors.push(format!(
                "{name} is {:?}, the layout's {:?}",
                var.space, entry.access
            ));
        }
    }
    let table: usize = groups.iter().map(|g| g.bindings.len()).sum();
    if declared != table {
        errors.push(format!(
            "{declared} bindings declared, the layout has {table}"
        ));
    }
    errors
}

#[test]
fn every_module_keeps_the_contract() {
    for (name, source, groups) in shaders::all_modules() {
        let module = parse(name, &source);
        assert_eq!(
            contract_errors(&module, groups),
            Vec::<String>::new(),
            "{name}"
        );
        for o in TRACE_GROUP_OVERRIDES {
            let declared = module
                .overrides
                .iter()
                .any(|(_, v)| v.name.as_deref() == Some(o));
            assert_eq!(declared, name != "block_match", "{name}: override {o}");
        }
    }
}

/// `source` with `from` (which must occur) replaced by `to`.
fn doctored(source: &str, from: &str, to: &str) -> String {
    assert!(source.contains(from), "{from:?} is not in the source");
    source.replacen(from, to, 1)
}

#[test]
fn the_contract_check_catches_a_doctored_module() {
    let (name, source, groups) = shaders::all_modules().swap_remove(0);
    assert_eq!(name, "sensor");
    let errors =
        |from: &str, to: &str| contract_errors(&parse(name, &doctored(&source, from, to)), groups);
    let value = errors(
        "const RAY_EPSILON_M: f32 = 1e-5f;",
        "const RAY_EPSILON_M: f32 = 2e-5f;",
    );
    assert!(
        value.iter().any(|e| e.contains("RAY_EPSILON_M")),
        "{value:?}"
    );
    let kind = errors(
        "const MATERIAL_INTERFACE: u32 = 2u;",
        "const MATERIAL_INTERFACE: u32 = 3u;",
    );
    assert!(
        kind.iter().any(|e| e.contains("MATERIAL_INTERFACE")),
        "{kind:?}"
    );
    let number = errors(
        "@group(1) @binding(6) var<storage, read> waves",
        "@group(1) @binding(7) var<storage, read> waves",
    );
    assert!(number.iter().any(|e| e.contains("waves")), "{number:?}");
    // Two buffers trading places.
    let traded = doctored(
        &doctored(
            &source,
            "@binding(2) var<storage, read_write> ir_out",
            "@binding(3) var<storage, read_write> ir_out",
        ),
        "@binding(3) var<storage, read_write> depth_out",
        "@binding(2) var<storage, read_write> depth_out",
    );
    let swapped = contract_errors(&parse(name, &traded), groups);
    assert!(swapped.iter().any(|e| e.contains("ir_out")), "{swapped:?}");
    let access = errors(
        "var<storage, read> pattern",
        "var<storage, read_write> pattern",
    );
    assert!(access.iter().any(|e| e.contains("pattern")), "{access:?}");
}

/// Constants the shader files may declare themselves: WGSL-only, or mirroring a literal the Rust
/// side writes inline (see `gpu::shaders`' module comment).
const WGSL_ONLY: [&str; 3] = ["INF", "NO_HIT", "NO_SCORE"];

/// Declarations in a hand-written shader file that belong to the generated prelude: any
/// binding, any override of the contract, and any module-scope constant that is not WGSL-only.
fn hand_written(source: &str) -> Vec<String> {
    let mut found = Vec::new();
    for line in source.lines() {
        let code = line.split("//").next().unwrap_or("").trim();
        if code.contains("@binding") || code.contains("@group") {
            found.push(code.to_string());
        }
        for keyword in ["const ", "override "] {
            if let Some(rest) = code.strip_prefix(keyword) {
                let name = rest.split(':').next().unwrap_or("").trim();
                if !WGSL_ONLY.contains(&name) {
                    found.push(name.to_string());
                }
            }
        }
    }
    found
}

#[test]
fn no_shader_file_writes_the_contract_by_hand() {
    for (file, source) in shaders::sources() {
        assert_eq!(hand_written(source), Vec::<String>::new(), "{file}");
    }
    // The check sees a constant or a binding written back by hand.
    let (file, rgb) = shaders::sources()[7];
    assert_eq!(file, "rgb.wgsl");
    let constant = format!("{rgb}\nconst MAX_BRANCHES: u32 = 8u;\n");
    assert_eq!(hand_written(&constant), ["MAX_BRANCHES"]);
    let bound = format!("{rgb}\n@group(1) @binding(5) var<storage, read> extra: array<f32>;\n");
    assert_eq!(hand_written(&bound).len(), 1);
}

/// The submodules of `gpu`, bottom to top: each may use only those before it.
const GPU_LAYERS: [(&str, &str); 7] = [
    ("layout", include_str!("../../src/gpu/layout.rs")),
    ("shaders", include_str!("../../src/gpu/shaders.rs")),
    ("kernels", include_str!("../../src/gpu/kernels.rs")),
    ("device", include_str!("../../src/gpu/device.rs")),
    ("world", include_str!("../../src/gpu/world.rs")),
    ("sensor", include_str!("../../src/gpu/sensor.rs")),
    ("rgb", include_str!("../../src/gpu/rgb.rs")),
];

/// The sibling modules `source` uses (`super::x` or `crate::gpu::x` outside comments).
fn siblings_used(source: &str) -> Vec<&'static str> {
    let code: String = source
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    GPU_LAYERS
        .iter()
        .map(|(name, _)| *name)
        .filter(|name| {
            [format!("super::{name}"), format!("crate::gpu::{name}")]
                .iter()
                .any(|path| {
                    code.match_indices(path.as_str()).any(|(i, _)| {
                        !code[i + path.len()..]
                            .starts_with(|c: char| c.is_alphanumeric() || c == '_')
                    })
                })
        })
        .collect()
}

#[test]
fn gpu_submodules_depend_one_way() {
    for (k, (name, source)) in GPU_LAYERS.iter().enumerate() {
        let below: Vec<&str> = GPU_LAYERS[..k].iter().map(|(n, _)| *n).collect();
        for used in siblings_used(source) {
            assert!(
                below.contains(&used),
                "gpu::{name} uses gpu::{used}, which is not below it"
            );
        }
    }
    // The check sees an upward use.
    assert_eq!(siblings_used("use super::kernels::Kernels;"), ["kernels"]);
    assert!(siblings_used("// see super::kernels").is_empty());
}
