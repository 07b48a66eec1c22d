//! Plain-old-data records of the world (materials, media, lights, per-triangle attributes) and
//! of the GPU's per-frame parameters, laid out for upload to a GPU as they are. A leaf: the world
//! is built from these records, which refer to nothing above them. Each struct is mirrored field
//! for field by `shaders/types.wgsl`: vec3 + scalar pairs fill 16-byte slots, padding is
//! explicit, and the sizes are asserted below and in tests.

use bytemuck::{Pod, Zeroable};

/// Material kinds (the `kind` tag of [`GpuMaterial`]).
pub mod material_kind {
    /// Lambertian surface (the table), optionally with a checker texture.
    pub const DIFFUSE: u32 = 0;
    /// Diffuse base under a glossy dielectric coat (glazed ceramic).
    pub const COATED: u32 = 1;
    /// Smooth interface between the triangle's front and back media (the liquid's free surface).
    /// Refracts where both media are clear in the band; where the medium behind is diffuse in the
    /// band it shades as a coated diffuse surface with that medium's albedo.
    pub const INTERFACE: u32 = 2;
}

/// Light kinds (the `kind` tag of [`GpuLight`]).
pub mod light_kind {
    /// Isotropic point light; `intensity` is radiant intensity, W/sr per channel.
    pub const POINT: u32 = 0;
    /// One-sided rectangle at `position` spanned by `edge_u`, `edge_v`, emitting towards
    /// `edge_u × edge_v`; `intensity` is radiance, W/(sr·m²) per channel.
    pub const RECT: u32 = 1;
}

/// Index of the air medium in the world's media array.
pub const MEDIUM_AIR: u32 = 0;
/// Index of the liquid medium.
pub const MEDIUM_LIQUID: u32 = 1;

/// Per-triangle attributes, in BVH leaf order like the triangles themselves.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriInfo {
    /// Index into the materials array.
    pub material: u32,
    /// Ground-truth class id (the geometry's `Label` as a number).
    pub label: u32,
    /// Medium on the side the geometric normal points to.
    pub front_medium: u32,
    /// Medium on the other side.
    pub back_medium: u32,
}

/// Smooth-shading normals at the three corners (xyz, w unused).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriNormals {
    /// Corner normals `[x, y, z, 0]`.
    pub n: [[f32; 4]; 3],
}

/// A surface material. Albedos are per RGB channel plus one value at 830 nm.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// One of [`material_kind`].
    pub kind: u32,
    /// GGX roughness (alpha) of the coat's highlight.
    pub roughness: f32,
    /// Refractive index of the coat (glaze).
    pub coat_ior: f32,
    /// Checker square size, metres; 0 disables the checker.
    pub checker_size_m: f32,
    /// Diffuse albedo, linear RGB.
    pub albedo_rgb: [f32; 3],
    /// Diffuse albedo at 830 nm.
    pub albedo_ir: f32,
    /// Albedo of the second checker colour, linear RGB.
    pub albedo2_rgb: [f32; 3],
    /// Albedo of the second checker colour at 830 nm.
    pub albedo2_ir: f32,
}

/// An optical medium (air or the liquid) in both bands.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMedium {
    /// Refractive index in visible light.
    pub n_rgb: f32,
    /// Refractive index at 830 nm.
    pub n_ir: f32,
    /// 1 if the medium is a diffuse scatterer in visible light (milk), else 0.
    pub diffuse_rgb: u32,
    /// 1 if it is diffuse at 830 nm.
    pub diffuse_ir: u32,
    /// Absorption coefficient, 1/m, per RGB channel.
    pub sigma_a_rgb: [f32; 3],
    /// Absorption coefficient at 830 nm, 1/m.
    pub sigma_a_ir: f32,
    /// Diffuse albedo where diffuse, linear RGB.
    pub albedo_rgb: [f32; 3],
    /// Diffuse albedo at 830 nm where diffuse.
    pub albedo_ir: f32,
}

/// A light source.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// One of [`light_kind`].
    pub kind: u32,
    /// Samples per shading point (area lights), ≥ 1.
    pub samples: u32,
    /// Padding.
    pub _pad0: [u32; 2],
    /// Position (point) or corner (rectangle), metres.
    pub position: [f32; 3],
    /// Padding.
    pub _pad1: f32,
    /// Intensity (point, W/sr) or radiance (rectangle, W/(sr·m²)), linear RGB.
    pub intensity: [f32; 3],
    /// Padding.
    pub _pad2: f32,
    /// First edge of the rectangle, metres.
    pub edge_u: [f32; 3],
    /// Padding.
    pub _pad3: f32,
    /// Second edge of the rectangle, metres.
    pub edge_v: [f32; 3],
    /// Padding.
    pub _pad4: f32,
}

/// A posed pinhole camera for the GPU (96 B): rotation columns and position padded to vec4.
/// Mirrored by `Camera` in `shaders/types.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCamera {
    /// Camera x axis (image right) in the world; w unused.
    pub right: [f32; 4],
    /// Camera y axis (image down) in the world; w unused.
    pub down: [f32; 4],
    /// Camera z axis (optical axis) in the world; w unused.
    pub forward: [f32; 4],
    /// Camera centre, metres; w unused.
    pub position: [f32; 4],
    /// Focal lengths and principal point, pixels.
    pub fx: f32,
    /// See `fx`.
    pub fy: f32,
    /// See `fx`.
    pub cx: f32,
    /// See `fx`.
    pub cy: f32,
    /// Image size, pixels.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Padding to a multiple of 16 bytes.
    pub _pad: [u32; 2],
}

/// Everything a GPU sensor frame needs besides the world (240 B, a uniform buffer): the IR
/// camera, rig, IR radiometry and noise, pattern raster and matcher settings. Mirrored by
/// `SensorParams` in `shaders/types.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSensorParams {
    /// The IR camera.
    pub ir: GpuCamera,
    /// Projector centre, metres; w unused.
    pub projector: [f32; 4],
    /// Projector–camera baseline, metres.
    pub baseline_m: f32,
    /// Reference plane distance, metres.
    pub z_ref_m: f32,
    /// Disparity quantisation step, pixels.
    pub disparity_step_px: f32,
    /// Nearest reported depth, metres.
    pub min_range_m: f32,
    /// Farthest reported depth, metres.
    pub max_range_m: f32,
    /// Largest camera/projector row offset that still matches, pixels.
    pub max_row_mismatch_px: f32,
    /// Height of the flat free surface, metres (if `has_surface`).
    pub surface_z_m: f32,
    /// 1 when the scene has a liquid free surface.
    pub has_surface: u32,
    /// IR value of a full dot on white at 1 m, 10-bit units.
    pub peak_at_1m: f32,
    /// Ambient IR on white, 10-bit units.
    pub ambient: f32,
    /// IR samples per pixel.
    pub spp: u32,
    /// Noise seed.
    pub seed: u32,
    /// Frame index (noise key).
    pub frame: u32,
    /// 1 to apply speckle and detector noise.
    pub noise: u32,
    /// Pattern raster width, texels.
    pub pattern_width: u32,
    /// Pattern raster height, texels.
    pub pattern_height: u32,
    /// Pattern texels per normalised unit.
    pub pattern_scale: f32,
    /// Half extent of the pattern in normalised x.
    pub pattern_half_x: f32,
    /// Half extent of the pattern in normalised y.
    pub pattern_half_y: f32,
    /// Matching window side, pixels (odd).
    pub window_px: u32,
    /// Smallest shift searched, pixels.
    pub d_min: i32,
    /// Number of shifts searched.
    pub shifts: u32,
    /// Lowest accepted correlation.
    pub min_correlation: f32,
    /// Lowest accepted window standard deviation, 10-bit units.
    pub min_texture: f32,
    /// Uniqueness margin (correlation).
    pub uniqueness_margin: f32,
    /// Shifts within this of the best belong to its peak.
    pub uniqueness_exclusion_px: u32,
    /// Largest left-right disagreement, shifts.
    pub left_right_px: f32,
    /// Stratification grid of the IR samples (`rgb::grid(spp)`).
    pub grid_nx: u32,
    /// See `grid_nx`.
    pub grid_ny: u32,
    /// Entries of the sloshing surface's B(r) table in the waves buffer (0: flat surface).
    pub wave_samples: u32,
    /// Padding to a multiple of 16 bytes (separate fields: uniform arrays have a 16-byte stride).
    pub _pad1: u32,
    /// See `_pad1`.
    pub _pad2: u32,
}

/// The RGB camera's render settings for the GPU (160 B, a uniform buffer). Mirrored by
/// `RgbParams` in `shaders/types.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuRgbParams {
    /// The RGB camera.
    pub camera: GpuCamera,
    /// Environment radiance (linear RGB); w unused.
    pub environment: [f32; 4],
    /// Samples per pixel.
    pub spp: u32,
    /// Seed.
    pub seed: u32,
    /// Frame index (random stream key).
    pub frame: u32,
    /// Longest specular chain.
    pub max_bounces: u32,
    /// Radiance to sensor value.
    pub exposure: f32,
    /// Read noise σ, linear units.
    pub noise_read_std: f32,
    /// Shot-noise variance per unit signal.
    pub noise_shot_gain: f32,
    /// Lights in the light buffer (which holds at least one entry).
    pub light_count: u32,
    /// First image row of this dispatch (frames render in bands of rows).
    pub row_offset: u32,
    /// Mean level of the liquid's free surface, metres (`shaders/free_surface.wgsl`).
    pub surface_z_m: f32,
    /// 1 when the scene has a free surface: lights reach points in the liquid through it.
    pub has_surface: u32,
    /// Entries of the sloshing surface's B(r) table (0: flat), as in [`GpuSensorParams`].
    pub wave_samples: u32,
}

const _: () = assert!(std::mem::size_of::<GpuCamera>() == 96);
const _: () = assert!(std::mem::size_of::<GpuRgbParams>() == 160);
const _: () = assert!(std::mem::size_of::<GpuSensorParams>() == 240);

const _: () = assert!(std::mem::size_of::<GpuTriInfo>() == 16);
const _: () = assert!(std::mem::size_of::<GpuTriNormals>() == 48);
const _: () = assert!(std::mem::size_of::<GpuMaterial>() == 48);
const _: () = assert!(std::mem::size_of::<GpuMedium>() == 48);
const _: () = assert!(std::mem::size_of::<GpuLight>() == 80);
const _: () = assert!(std::mem::size_of::<obvhs::bvh2::node::Bvh2Node>() == 48);
const _: () = assert!(std::mem::size_of::<obvhs::triangle::Triangle>() == 48);

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    /// The offsets `shaders/types.wgsl` relies on (vec3 + scalar share a 16-byte slot).
    #[test]
    fn layouts_match_the_wgsl_mirror() {
        assert_eq!(offset_of!(GpuTriInfo, back_medium), 12);
        assert_eq!(offset_of!(GpuMaterial, albedo_rgb), 16);
        assert_eq!(offset_of!(GpuMaterial, albedo_ir), 28);
        assert_eq!(offset_of!(GpuMaterial, albedo2_rgb), 32);
        assert_eq!(offset_of!(GpuMaterial, albedo2_ir), 44);
        assert_eq!(offset_of!(GpuMedium, sigma_a_rgb), 16);
        assert_eq!(offset_of!(GpuMedium, sigma_a_ir), 28);
        assert_eq!(offset_of!(GpuMedium, albedo_rgb), 32);
        assert_eq!(offset_of!(GpuMedium, albedo_ir), 44);
        assert_eq!(offset_of!(GpuLight, position), 16);
        assert_eq!(offset_of!(GpuLight, intensity), 32);
        assert_eq!(offset_of!(GpuLight, edge_u), 48);
        assert_eq!(offset_of!(GpuLight, edge_v), 64);
        assert_eq!(std::mem::align_of::<obvhs::bvh2::node::Bvh2Node>(), 16);
        // The free surface's fields sit where free_surface.wgsl's users expect them.
        assert_eq!(offset_of!(GpuRgbParams, surface_z_m), 148);
        assert_eq!(offset_of!(GpuRgbParams, wave_samples), 156);
    }
}
