// Mirrors src/depth/block_match.rs: ZNCC block matching of the IR image against the reference
// image along rows. The CPU slides f64 running sums; here every window sum is taken directly and
// the means are subtracted before multiplying (Σ(I − μI)(R − μR)), which keeps f32 exact enough.
// Passes: window statistics of both images, the reference side's best shift (left-right check),
// then the per-pixel pick.
//
// Group 0, declared by the prelude from gpu::layout::MATCH: `params: SensorParams`, `image`,
// `reference`, `stats_image`, `stats_reference`, `back_shift`, `depth_out`; MAX_SHIFTS (the score
// row's capacity) and GROUP_SIDE (the workgroup side) are gpu::layout's.

// No score (block_match's inline −2: below any ZNCC).
const NO_SCORE: f32 = -2.0;

fn window_radius() -> u32 {
    return params.window_px / 2u;
}

fn inside(u: u32, v: u32) -> bool {
    let r = window_radius();
    return u >= r && u + r < params.ir.width && v >= r && v + r < params.ir.height;
}

// (mean, standard deviation) of the window centred on (u, v); (0, 0) where it leaves the image.
fn window_stats(u: u32, v: u32, of_reference: bool) -> vec2<f32> {
    if !inside(u, v) {
        return vec2<f32>(0.0);
    }
    let r = window_radius();
    let w = params.ir.width;
    var sum = 0.0;
    for (var y = v - r; y <= v + r; y++) {
        for (var x = u - r; x <= u + r; x++) {
            sum += select(image[y * w + x], reference[y * w + x], of_reference);
        }
    }
    let n = f32(params.window_px * params.window_px);
    let mean = sum / n;
    var sq = 0.0;
    for (var y = v - r; y <= v + r; y++) {
        for (var x = u - r; x <= u + r; x++) {
            let d = select(image[y * w + x], reference[y * w + x], of_reference) - mean;
            sq += d * d;
        }
    }
    return vec2<f32>(mean, sqrt(sq / n));
}

@compute @workgroup_size(GROUP_SIDE, GROUP_SIDE)
fn image_stats(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < params.ir.width && id.y < params.ir.height {
        stats_image[id.y * params.ir.width + id.x] = window_stats(id.x, id.y, false);
    }
}

@compute @workgroup_size(GROUP_SIDE, GROUP_SIDE)
fn reference_stats(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < params.ir.width && id.y < params.ir.height {
        stats_reference[id.y * params.ir.width + id.x] = window_stats(id.x, id.y, true);
    }
}

// ZNCC of image pixel (u, v) at shift index k (shift d_min + k), NO_SCORE where undefined.
fn score(u: i32, v: u32, k: u32) -> f32 {
    let w = i32(params.ir.width);
    let r = i32(window_radius());
    if u < r || u + r >= w || v < u32(r) || v + u32(r) >= params.ir.height {
        return NO_SCORE;
    }
    let ur = u + params.d_min + i32(k);
    if ur < r || ur + r >= w {
        return NO_SCORE;
    }
    let si = stats_image[v * u32(w) + u32(u)];
    let sr = stats_reference[v * u32(w) + u32(ur)];
    if si.y <= 0.0 || sr.y <= 0.0 {
        return NO_SCORE;
    }
    var acc = 0.0;
    for (var y = v - u32(r); y <= v + u32(r); y++) {
        let row = y * u32(w);
        for (var dx = -r; dx <= r; dx++) {
            acc += (image[row + u32(u + dx)] - si.x) * (reference[row + u32(ur + dx)] - sr.x);
        }
    }
    let n = f32(params.window_px * params.window_px);
    return acc / (n * si.y * sr.y);
}

// Best shift index of reference pixel (x, v) over the image pixels that can land on it (ties:
// the last, as Iterator::max_by), −1 if none.
@compute @workgroup_size(GROUP_SIDE, GROUP_SIDE)
fn back_match(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = params.ir.width;
    if id.x >= w || id.y >= params.ir.height {
        return;
    }
    var best_k = -1;
    var best = 0.0;
    for (var k = 0u; k < params.shifts; k++) {
        let ui = i32(id.x) - (params.d_min + i32(k));
        if ui < 0 || ui >= i32(w) {
            continue;
        }
        let s = score(ui, id.y, k);
        if best_k < 0 || s >= best {
            best = s;
            best_k = i32(k);
        }
    }
    back_shift[id.y * w + id.x] = best_k;
}

// block_match::pick and the disparity-to-depth step.
@compute @workgroup_size(GROUP_SIDE, GROUP_SIDE)
fn pick_depth(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = params.ir.width;
    if id.x >= w || id.y >= params.ir.height {
        return;
    }
    let pixel = id.y * w + id.x;
    depth_out[pixel] = 0.0;
    if !inside(id.x, id.y) || stats_image[pixel].y < params.min_texture {
        return;
    }
    var row: array<f32, MAX_SHIFTS>;
    var best_k = 0u;
    var best = -3.0;
    for (var k = 0u; k < params.shifts; k++) {
        row[k] = score(i32(id.x), id.y, k);
        if row[k] >= best {
            best = row[k];
            best_k = k;
        }
    }
    if best < params.min_correlation {
        return;
    }
    var second = NO_SCORE;
    for (var k = 0u; k < params.shifts; k++) {
        let apart = select(best_k - k, k - best_k, k > best_k);
        if apart > params.uniqueness_exclusion_px {
            second = max(second, row[k]);
        }
    }
    if second > best - params.uniqueness_margin {
        return;
    }
    let delta = params.d_min + i32(best_k);
    let ur = i32(id.x) + delta;
    if ur < 0 || ur >= i32(w) {
        return;
    }
    let back = back_shift[id.y * w + u32(ur)];
    if back < 0 || abs(f32(back) - f32(best_k)) > params.left_right_px {
        return;
    }
    var sub = 0.0;
    if best_k > 0u && best_k + 1u < params.shifts {
        let a = row[best_k - 1u];
        let c = row[best_k + 1u];
        let denom = a - 2.0 * best + c;
        if a > NO_SCORE && c > NO_SCORE && denom < 0.0 {
            sub = clamp(0.5 * (a - c) / denom, -0.5, 0.5);
        }
    }
    let z = depth_from_disparity(quantise(-(f32(delta) + sub)));
    if z >= params.min_range_m && z <= params.max_range_m {
        depth_out[pixel] = z;
    }
}
