//! The layout of the kernels' inputs: every bind group, binding by binding, in one table, and the
//! few numbers the host and the kernels agree on besides (workgroup side, the wave table's header,
//! the matcher's shift capacity; `gpu::shaders` writes them into the WGSL). The
//! wgpu bind-group layouts ([`BindGroup::layout_entries`]), the bind groups the passes build
//! ([`BindGroup::entries`]) and the WGSL `@group(g) @binding(b) var …` declarations of every
//! shader module ([`BindGroup::wgsl`], through `gpu::shaders`) are all made from it, so a binding
//! number, an access mode or a buffer's place exists once. `tests/it/wgsl.rs` parses each composed
//! module with naga and checks its globals against this table.
//!
//! | group | tracing kernels (`sensor.wgsl`) | block matcher | RGB camera |
//! | --- | --- | --- | --- |
//! | 0 | [`WORLD`] | [`MATCH`] | [`WORLD`] |
//! | 1 | [`SENSOR_FRAME`] | | [`RGB_FRAME`] |

/// Threads per workgroup side: `@workgroup_size(GROUP_SIDE, GROUP_SIDE)` of the block matcher,
/// and the tracing kernels' shape on GPUs (`gpu::kernels::TraceGroup`).
pub const GROUP_SIDE: u32 = 8;

/// Shifts the block-matching kernel holds per pixel (its score row, `array<f32, MAX_SHIFTS>`).
pub const MAX_SHIFTS: usize = 256;

/// Floats before the B(r) table in the waves buffer (`gpu::sensor::wave_table`): centre x, y,
/// cos θ₀, sin θ₀, the table's radius (metres), three unused.
pub const WAVE_TABLE: usize = 8;

/// How a kernel reads or writes a binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// A uniform block (`var<uniform>`), rewritten by the host per frame.
    Uniform,
    /// A read-only storage buffer (`var<storage, read>`).
    Read,
    /// A storage buffer the kernels write (`var<storage, read_write>`).
    ReadWrite,
}

/// One binding: its WGSL name, access and type. Its number is its place in [`BindGroup::bindings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    /// The WGSL variable's name (also the buffer's label on the host).
    pub name: &'static str,
    /// How the kernels use it.
    pub access: Access,
    /// The WGSL type of the variable (the structs are those of `shaders/types.wgsl`).
    pub wgsl_type: &'static str,
}

/// A bind group: a label and its bindings, numbered 0, 1, … in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BindGroup {
    /// The wgpu label of the layout and of the groups built from it.
    pub label: &'static str,
    /// The bindings in binding-number order.
    pub bindings: &'static [Binding],
}

const fn binding(name: &'static str, access: Access, wgsl_type: &'static str) -> Binding {
    Binding {
        name,
        access,
        wgsl_type,
    }
}

/// The World's flat arrays (`gpu::world::GpuWorld`), group [`WORLD_GROUP`] of the tracing and RGB
/// kernels. Storage buffers cannot be empty: a world without lights binds one unused light.
pub const WORLD: BindGroup = BindGroup {
    label: "world",
    bindings: &[
        binding("triangles", Access::Read, "array<Triangle>"),
        binding("tri_info", Access::Read, "array<TriInfo>"),
        binding("nodes", Access::Read, "array<BvhNode>"),
        binding("materials", Access::Read, "array<Material>"),
        binding("media", Access::Read, "array<Medium>"),
        binding("tri_normals", Access::Read, "array<TriNormals>"),
        binding("lights", Access::Read, "array<Light>"),
    ],
};

/// One sensor frame (`gpu::sensor`), group [`FRAME_GROUP`] of the tracing kernels: the
/// parameters; the pattern (texels, each texel's dot as u32 bits with `projector::NO_DOT` for
/// none, then this frame's speckle factor of each dot); the IR image, the depth, the IR camera's
/// ground-truth depth and labels; the sloshing surface's wave table (`gpu::sensor::wave_table`).
pub const SENSOR_FRAME: BindGroup = BindGroup {
    label: "frame",
    bindings: &[
        binding("params", Access::Uniform, "SensorParams"),
        binding("pattern", Access::Read, "array<f32>"),
        binding("ir_out", Access::ReadWrite, "array<f32>"),
        binding("depth_out", Access::ReadWrite, "array<f32>"),
        binding("gt_depth", Access::ReadWrite, "array<f32>"),
        binding("gt_label", Access::ReadWrite, "array<u32>"),
        binding("waves", Access::Read, "array<f32>"),
    ],
};

/// The block matcher (`shaders/block_match.wgsl`), its only group ([`MATCH_GROUP`]): the
/// parameters, the IR image and the reference image, both images' window statistics (mean,
/// standard deviation), the reference side's best shift, and the depth it writes.
pub const MATCH: BindGroup = BindGroup {
    label: "match",
    bindings: &[
        binding("params", Access::Uniform, "SensorParams"),
        binding("image", Access::Read, "array<f32>"),
        binding("reference", Access::Read, "array<f32>"),
        binding("stats_image", Access::ReadWrite, "array<vec2<f32>>"),
        binding("stats_reference", Access::ReadWrite, "array<vec2<f32>>"),
        binding("back_shift", Access::ReadWrite, "array<i32>"),
        binding("depth_out", Access::ReadWrite, "array<f32>"),
    ],
};

/// One RGB frame (`gpu::rgb`), group [`FRAME_GROUP`] of the RGB kernel: the parameters, the
/// packed colour, the ground-truth depth and labels, and the sloshing surface's wave table.
pub const RGB_FRAME: BindGroup = BindGroup {
    label: "rgb",
    bindings: &[
        binding("params", Access::Uniform, "RgbParams"),
        binding("rgb_out", Access::ReadWrite, "array<u32>"),
        binding("rgb_depth", Access::ReadWrite, "array<f32>"),
        binding("rgb_label", Access::ReadWrite, "array<u32>"),
        binding("waves", Access::Read, "array<f32>"),
    ],
};

/// Group number of [`WORLD`] in the tracing and RGB kernels.
pub const WORLD_GROUP: u32 = 0;
/// Group number of the frame's group ([`SENSOR_FRAME`], [`RGB_FRAME`]) in those kernels.
pub const FRAME_GROUP: u32 = 1;
/// Group number of [`MATCH`] in the block matcher.
pub const MATCH_GROUP: u32 = 0;

/// The groups of the tracing kernels (`sensor.wgsl`), indexed by group number.
pub const TRACING_GROUPS: [BindGroup; 2] = [WORLD, SENSOR_FRAME];
/// The groups of the block matcher, indexed by group number.
pub const MATCHING_GROUPS: [BindGroup; 1] = [MATCH];
/// The groups of the RGB kernel, indexed by group number.
pub const RGB_GROUPS: [BindGroup; 2] = [WORLD, RGB_FRAME];

impl BindGroup {
    /// The wgpu layout entries, all visible to compute.
    pub fn layout_entries(&self) -> Vec<wgpu::BindGroupLayoutEntry> {
        self.bindings
            .iter()
            .zip(0u32..)
            .map(|(b, number)| wgpu::BindGroupLayoutEntry {
                binding: number,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match b.access {
                        Access::Uniform => wgpu::BufferBindingType::Uniform,
                        Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect()
    }

    /// Bind-group entries for `buffers`, given by binding name in binding order (the names are
    /// checked against the table in debug builds: a buffer in the wrong place is a bug).
    pub fn entries<'a>(
        &self,
        buffers: &[(&str, &'a wgpu::Buffer)],
    ) -> Vec<wgpu::BindGroupEntry<'a>> {
        debug_assert_eq!(
            buffers.iter().map(|(name, _)| *name).collect::<Vec<_>>(),
            self.bindings.iter().map(|b| b.name).collect::<Vec<_>>(),
            "the buffers of bind group {:?}",
            self.label
        );
        buffers
            .iter()
            .zip(0u32..)
            .map(|((_, buffer), number)| wgpu::BindGroupEntry {
                binding: number,
                resource: buffer.as_entire_binding(),
            })
            .collect()
    }

    /// The WGSL declarations of this group as group `group`, one line per binding.
    pub fn wgsl(&self, group: u32) -> String {
        self.bindings
            .iter()
            .zip(0u32..)
            .map(|(b, number)| {
                let space = match b.access {
                    Access::Uniform => "uniform",
                    Access::Read => "storage, read",
                    Access::ReadWrite => "storage, read_write",
                };
                format!(
                    "@group({group}) @binding({number}) var<{space}> {}: {};\n",
                    b.name, b.wgsl_type
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_within_each_module() {
        for groups in [&TRACING_GROUPS[..], &MATCHING_GROUPS, &RGB_GROUPS] {
            let mut names: Vec<&str> = groups
                .iter()
                .flat_map(|g| g.bindings.iter().map(|b| b.name))
                .collect();
            let all = names.len();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), all, "{groups:?}");
        }
    }

    #[test]
    fn group_numbers_index_the_module_tables() {
        assert_eq!(TRACING_GROUPS[WORLD_GROUP as usize], WORLD);
        assert_eq!(TRACING_GROUPS[FRAME_GROUP as usize], SENSOR_FRAME);
        assert_eq!(RGB_GROUPS[WORLD_GROUP as usize], WORLD);
        assert_eq!(RGB_GROUPS[FRAME_GROUP as usize], RGB_FRAME);
        assert_eq!(MATCHING_GROUPS[MATCH_GROUP as usize], MATCH);
    }

    #[test]
    fn declarations_number_the_bindings_in_order() {
        assert_eq!(
            RGB_FRAME.wgsl(FRAME_GROUP).lines().nth(4),
            Some("@group(1) @binding(4) var<storage, read> waves: array<f32>;")
        );
        assert_eq!(
            WORLD.wgsl(WORLD_GROUP).lines().next(),
            Some("@group(0) @binding(0) var<storage, read> triangles: array<Triangle>;")
        );
    }
}
