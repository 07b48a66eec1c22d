// Mirrors src/sensor/{ir,connection,ideal_depth}.rs and sensor::rgb::ground_truth for the
// IR camera: one thread per IR pixel.
//
// Group 1, declared by the prelude from gpu::layout::SENSOR_FRAME: `params: SensorParams`;
// `pattern` (Projector::texels, then each texel's dot as u32 bits, NO_DOT for none, then this
// frame's speckle factor of each dot, ir::speckle); the outputs `ir_out`, `depth_out`, `gt_depth`,
// `gt_label`; `waves`, the sloshing surface (geometry::RadialWaves) when `params.wave_samples` > 0.

// Projector::sample: bilinear, 0 outside the raster.
fn pattern_sample(x: f32, y: f32) -> f32 {
    let px = (x + params.pattern_half_x) * params.pattern_scale - 0.5;
    let py = (y + params.pattern_half_y) * params.pattern_scale - 0.5;
    if !(px >= 0.0 && py >= 0.0) {
        return 0.0;
    }
    let i = u32(px);
    let j = u32(py);
    if i + 1u >= params.pattern_width || j + 1u >= params.pattern_height {
        return 0.0;
    }
    let fx = px - f32(i);
    let fy = py - f32(j);
    let w = params.pattern_width;
    let top = texel(j * w + i) * (1.0 - fx) + texel(j * w + i + 1u) * fx;
    let bottom = texel((j + 1u) * w + i) * (1.0 - fx) + texel((j + 1u) * w + i + 1u) * fx;
    return top * (1.0 - fy) + bottom * fy;
}

// Texel t of the pattern, times its dot's speckle factor when the frame is noisy
// (Pattern::sample_speckled).
fn texel(t: u32) -> f32 {
    let value = pattern[t];
    if params.noise == 0u {
        return value;
    }
    let texels = params.pattern_width * params.pattern_height;
    let dot = bitcast<u32>(pattern[texels + t]);
    if dot == NO_DOT {
        return value;
    }
    return value * pattern[2u * texels + dot];
}

struct Connection {
    found: bool,
    dir_from_source: vec3<f32>,
    transmittance: f32,
    // Ray tube's cross-section at P per unit solid angle at the source, m²/sr (d² in air).
    tube_section_m2_sr: f32,
    dir_at_p: vec3<f32>,
}

fn no_connection() -> Connection {
    var c: Connection;
    c.found = false;
    return c;
}

// connection::connect in the IR band.
fn connect(p: vec3<f32>, normal: vec3<f32>, in_liquid: bool) -> Connection {
    let source = params.projector.xyz;
    let start = p + normal * RAY_EPSILON_M;
    if !in_liquid {
        let d = source - start;
        let len = length(d);
        if any_hit(start, d / len, len) {
            return no_connection();
        }
        return Connection(true, -d / len, 1.0, len * len, -d / len);
    }
    if params.has_surface == 0u {
        return no_connection();
    }
    let n_liquid = media[MEDIUM_LIQUID].n_ir;
    var x: vec3<f32>;
    if params.wave_samples == 0u {
        x = refraction_point_flat(p, source, n_liquid, params.surface_z_m);
    } else {
        let solved = refraction_point_waves(p, source, n_liquid);
        if solved.w == 0.0 {
            return no_connection();
        }
        x = solved.xyz;
    }
    let to_x = x - source;
    let len_air = length(to_x);
    let dir = to_x / len_air;
    let hit = intersect(source, dir, len_air + 1e-3);
    if !hit.found || tri_info[hit.prim].label != LABEL_LIQUID_SURFACE || length(hit.point - x) > 1e-4 {
        return no_connection();
    }
    let inside = x - vec3<f32>(0.0, 0.0, RAY_EPSILON_M);
    let to_p = start - inside;
    let len_liquid = length(to_p);
    if any_hit(inside, to_p / len_liquid, len_liquid) {
        return no_connection();
    }
    let f = fresnel_dielectric(-dot(dir, hit.normal), 1.0 / n_liquid);
    let absorb = absorb_ir(MEDIUM_LIQUID, len_liquid);
    let section = ray_tube_section(p, normal, x, source, n_liquid);
    return Connection(true, dir, (1.0 - f) * absorb, section, to_p / len_liquid);
}

struct PixelPath {
    found: bool,
    end: ChainEnd,
    light: Connection,
}

// sensor::ideal_depth::trace_pixel.
fn trace_pixel(u: f32, v: f32) -> PixelPath {
    let cam = params.ir;
    let dir = ray_direction(cam, u, v);
    let end = specular_chain_ir(cam.position.xyz, dir, 8u);
    var path: PixelPath;
    path.found = end.found;
    if !end.found {
        return path;
    }
    path.end = end;
    let in_liquid = incoming_medium(end.hit) == MEDIUM_LIQUID;
    var light = connect(end.hit.point, end.hit.normal, in_liquid);
    if light.found && !(dot(end.hit.normal, -light.dir_at_p) > 0.0) {
        light.found = false;
    }
    path.light = light;
    return path;
}

fn ir_albedo(h: Hit) -> f32 {
    let m = materials[tri_info[h.prim].material];
    if m.kind == MATERIAL_INTERFACE {
        return media[outgoing_medium(h)].albedo_ir;
    }
    return m.albedo_ir;
}

// sensor::ir::radiance.
fn ir_radiance(u: f32, v: f32) -> f32 {
    let path = trace_pixel(u, v);
    if !path.found {
        return 0.0;
    }
    let albedo = ir_albedo(path.end.hit);
    let t_cam = path.end.throughput;
    var value = params.ambient * albedo * t_cam;
    if path.light.found {
        let cam = params.ir;
        let l = path.light.dir_from_source;
        let d = vec3<f32>(dot(cam.right.xyz, l), dot(cam.down.xyz, l), dot(cam.forward.xyz, l));
        if d.z > 0.0 {
            let p = pattern_sample(d.x / d.z, d.y / d.z);
            let cos = max(dot(path.end.hit.normal, -path.light.dir_at_p), 0.0);
            value += params.peak_at_1m * p * path.light.transmittance * t_cam * albedo * cos
                / path.light.tube_section_m2_sr;
        }
    }
    return value;
}

@compute @workgroup_size(TRACE_GROUP_X, TRACE_GROUP_Y)
fn ir_image(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = params.ir.width;
    if id.x >= w || id.y >= params.ir.height {
        return;
    }
    let pixel = id.y * w + id.x;
    var sum = 0.0;
    for (var s = 0u; s < params.spp; s++) {
        // ir::cell_centre over the nx × ny grid.
        let cx = s % params.grid_nx;
        let cy = (s / params.grid_nx) % params.grid_ny;
        let du = (f32(cx) + 0.5) / f32(params.grid_nx);
        let dv = (f32(cy) + 0.5) / f32(params.grid_ny);
        sum += ir_radiance(f32(id.x) - 0.5 + du, f32(id.y) - 0.5 + dv);
    }
    let clean = sum / f32(params.spp);
    if params.noise != 0u {
        var rng = rng_new(params.seed, params.frame, pixel, STREAM_IR_NOISE);
        // ir::add_detector_noise (the speckle is in the pattern's texels).
        ir_out[pixel] = clamp(clean + (DETECTOR_MEAN + DETECTOR_SIGMA * rng_next_gaussian(&rng)), 0.0, 1023.0);
    } else {
        ir_out[pixel] = clamp(clean, 0.0, 1023.0);
    }
}

// sensor::ideal_depth::pixel_depth.
@compute @workgroup_size(TRACE_GROUP_X, TRACE_GROUP_Y)
fn ideal_depth(@builtin(global_invocation_id) id: vec3<u32>) {
    let cam = params.ir;
    if id.x >= cam.width || id.y >= cam.height {
        return;
    }
    let pixel = id.y * cam.width + id.x;
    depth_out[pixel] = 0.0;
    let path = trace_pixel(f32(id.x), f32(id.y));
    if !path.found || !path.light.found {
        return;
    }
    let l = path.light.dir_from_source;
    let d = vec3<f32>(dot(cam.right.xyz, l), dot(cam.down.xyz, l), dot(cam.forward.xyz, l));
    if d.z <= 0.0 {
        return;
    }
    let xp = d.x / d.z;
    let yp = d.y / d.z;
    let xc = (f32(id.x) - cam.cx) / cam.fx;
    let yc = (f32(id.y) - cam.cy) / cam.fy;
    if abs(cam.fy * (yc - yp)) > params.max_row_mismatch_px {
        return;
    }
    let disparity = cam.fx * (xc - xp) - cam.fx * params.baseline_m / params.z_ref_m;
    let z = depth_from_disparity(quantise(disparity));
    if z >= params.min_range_m && z <= params.max_range_m {
        depth_out[pixel] = z;
    }
}

// sensor::rgb::ground_truth for the IR camera: first-surface z-depth and label.
@compute @workgroup_size(TRACE_GROUP_X, TRACE_GROUP_Y)
fn ground_truth(@builtin(global_invocation_id) id: vec3<u32>) {
    let cam = params.ir;
    if id.x >= cam.width || id.y >= cam.height {
        return;
    }
    let pixel = id.y * cam.width + id.x;
    let truth = first_surface(cam, f32(id.x), f32(id.y));
    gt_depth[pixel] = truth.depth;
    gt_label[pixel] = truth.label;
}
