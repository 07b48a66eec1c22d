// Mirrors src/gpu_types.rs field for field: every struct has the same size and member offsets as
// its #[repr(C)] twin (checked by tests/it/wgsl.rs through naga's layouter). The material and light
// kinds, the media's indices and the label ids (MATERIAL_*, LIGHT_*, MEDIUM_*, LABEL_*) come from
// gpu_types.rs and geometry::Label through the prelude that gpu::shaders generates.

// obvhs::triangle::Triangle: three Vec3A corners (48 B).
struct Triangle {
    v0: vec3<f32>,
    v1: vec3<f32>,
    v2: vec3<f32>,
}

// obvhs::bvh2::node::Bvh2Node (48 B): uploaded as obvhs builds it.
// Vec3A is 16 bytes: the explicit pads keep prim_count from packing into max's last lane.
struct BvhNode {
    min: vec3<f32>,
    _pad_min: u32,
    max: vec3<f32>,
    _pad_max: u32,
    prim_count: u32,
    first_index: u32,
    _meta: vec2<u32>,
}

// GpuTriInfo (16 B).
struct TriInfo {
    material: u32,
    label: u32,
    front_medium: u32,
    back_medium: u32,
}

// GpuTriNormals (48 B): per-corner shading normals.
struct TriNormals {
    n: array<vec4<f32>, 3>,
}

// GpuMaterial (48 B).
struct Material {
    kind: u32,
    roughness: f32,
    coat_ior: f32,
    checker_size_m: f32,
    albedo_rgb: vec3<f32>,
    albedo_ir: f32,
    albedo2_rgb: vec3<f32>,
    albedo2_ir: f32,
}

// GpuMedium (48 B).
struct Medium {
    n_rgb: f32,
    n_ir: f32,
    diffuse_rgb: u32,
    diffuse_ir: u32,
    sigma_a_rgb: vec3<f32>,
    sigma_a_ir: f32,
    albedo_rgb: vec3<f32>,
    albedo_ir: f32,
}

// GpuCamera (96 B): a posed pinhole camera.
struct Camera {
    right: vec4<f32>,
    down: vec4<f32>,
    forward: vec4<f32>,
    position: vec4<f32>,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width: u32,
    height: u32,
    _pad: vec2<u32>,
}

// GpuSensorParams (240 B): everything one sensor frame needs besides the world.
struct SensorParams {
    ir: Camera,
    projector: vec4<f32>,
    baseline_m: f32,
    z_ref_m: f32,
    disparity_step_px: f32,
    min_range_m: f32,
    max_range_m: f32,
    max_row_mismatch_px: f32,
    surface_z_m: f32,
    has_surface: u32,
    peak_at_1m: f32,
    ambient: f32,
    spp: u32,
    seed: u32,
    frame: u32,
    noise: u32,
    pattern_width: u32,
    pattern_height: u32,
    pattern_scale: f32,
    pattern_half_x: f32,
    pattern_half_y: f32,
    window_px: u32,
    d_min: i32,
    shifts: u32,
    min_correlation: f32,
    min_texture: f32,
    uniqueness_margin: f32,
    uniqueness_exclusion_px: u32,
    left_right_px: f32,
    grid_nx: u32,
    grid_ny: u32,
    wave_samples: u32,
    _pad1: u32,
    _pad2: u32,
}

// GpuLight (80 B): a point light or a rectangle (position = corner, edges u and v).
struct Light {
    kind: u32,
    samples: u32,
    _pad0: vec2<u32>,
    position: vec3<f32>,
    _pad1: f32,
    intensity: vec3<f32>,
    _pad2: f32,
    edge_u: vec3<f32>,
    _pad3: f32,
    edge_v: vec3<f32>,
    _pad4: f32,
}

// GpuRgbParams (160 B): the RGB camera's render settings.
struct RgbParams {
    camera: Camera,
    environment: vec4<f32>,
    spp: u32,
    seed: u32,
    frame: u32,
    max_bounces: u32,
    exposure: f32,
    noise_read_std: f32,
    noise_shot_gain: f32,
    light_count: u32,
    row_offset: u32,
    // The liquid's free surface (free_surface.wgsl): mean level, metres; 1 when there is one;
    // entries of the sloshing surface's B(r) table (0: flat).
    surface_z_m: f32,
    has_surface: u32,
    wave_samples: u32,
}
