// Mirrors src/sensor/rgb.rs: the RGB camera's light transport, one thread per pixel. Specular
// chains split at clear interfaces into a refracted path and a Fresnel-weighted reflected branch
// (a stack of MAX_BRANCHES in function memory, LIFO as the CPU's SmallVec); diffuse and glazed surfaces get
// direct light (through the free surface by Fermat's refraction point for points in the liquid,
// free_surface.wgsl; attenuated straight shadow rays elsewhere), one cosine-weighted environment ray
// (refracted out of the liquid from points in it) and the glaze's mirror reflection; light shaded
// in a medium of another index than the camera's carries (n_camera/n_here)², the n² law of
// radiance. Also the RGB camera's ground truth.
//
// Group 1, declared by the prelude from gpu::layout::RGB_FRAME: `params: RgbParams`, the outputs
// `rgb_out`, `rgb_depth`, `rgb_label`, and `waves`, the sloshing surface (free_surface.wgsl,
// gpu::sensor::wave_table) when `params.wave_samples` > 0; group 0 (the World) with
// `tri_normals` and `lights`. LIQUID_SURFACE_ROUGHNESS, MIN_THROUGHPUT, MAX_BRANCHES and
// MAX_ENVIRONMENT_INTERFACES are sensor::rgb's, PI and TAU std's, through the prelude.

struct Branch {
    origin: vec3<f32>,
    dir: vec3<f32>,
    throughput: vec3<f32>,
    bounces: u32,
}

alias BranchStack = array<Branch, MAX_BRANCHES>;

fn max3(v: vec3<f32>) -> f32 {
    return max(max(v.x, v.y), v.z);
}

// glam's normalize_or_zero.
fn normalize_or_zero(v: vec3<f32>) -> vec3<f32> {
    let len = length(v);
    if len > 0.0 && len < INF {
        return v * (1.0 / len);
    }
    return vec3<f32>(0.0);
}

// Rust's f32::signum: ±1 by the sign bit (0.0 → 1, −0.0 → −1).
fn signum(x: f32) -> f32 {
    return select(1.0, -1.0, (bitcast<u32>(x) & 0x80000000u) != 0u);
}

// Hit::shading_normal: interpolated corner normals (trace::bvh::barycentric), flipped to the
// incoming side; the geometric normal where they cancel.
fn shading_normal(h: Hit, dir: vec3<f32>) -> vec3<f32> {
    let tri = triangles[h.prim];
    let origin = h.point - dir * h.t;
    let e1 = tri.v1 - tri.v0;
    let e2 = tri.v2 - tri.v0;
    let p = cross(dir, e2);
    let det = dot(e1, p);
    var u = 0.0;
    var v = 0.0;
    if det != 0.0 {
        let inv = 1.0 / det;
        let s = origin - tri.v0;
        u = dot(s, p) * inv;
        v = dot(dir, cross(s, e1)) * inv;
    }
    let n = tri_normals[h.prim].n;
    let ns = normalize_or_zero(n[0].xyz * (1.0 - u - v) + n[1].xyz * u + n[2].xyz * v);
    if all(ns == vec3<f32>(0.0)) {
        return h.normal;
    }
    if dot(ns, h.normal) < 0.0 {
        return -ns;
    }
    return ns;
}

fn absorb_rgb(medium: u32, distance: f32) -> vec3<f32> {
    if medium == MEDIUM_AIR {
        return vec3<f32>(1.0);
    }
    return exp(-media[medium].sigma_a_rgb * distance);
}

fn is_clear_interface_rgb(h: Hit) -> bool {
    let info = tri_info[h.prim];
    if materials[info.material].kind != MATERIAL_INTERFACE {
        return false;
    }
    return media[info.front_medium].diffuse_rgb == 0u && media[info.back_medium].diffuse_rgb == 0u;
}

// World::transmittance in visible light: 0 behind anything opaque, Fresnel- and
// absorption-attenuated (not bent) through clear interfaces.
fn transmittance_rgb(start: vec3<f32>, to: vec3<f32>) -> vec3<f32> {
    let delta = to - start;
    var remaining = length(delta);
    let dir = delta / remaining;
    let blocker = traverse(make_ray(start, dir, remaining), true);
    if blocker.prim == NO_HIT {
        return vec3<f32>(1.0);
    }
    if materials[tri_info[blocker.prim].material].kind != MATERIAL_INTERFACE {
        return vec3<f32>(0.0);
    }
    // One exit at the end of the walk (structured control flow: no return inside the loop).
    var origin = start;
    var t = vec3<f32>(1.0);
    var walking = true;
    for (var k = 0; k < 16 && walking; k++) {
        let hit = intersect(origin, dir, remaining);
        if !hit.found {
            walking = false;
        } else if !is_clear_interface_rgb(hit) {
            t = vec3<f32>(0.0);
            walking = false;
        } else {
            t *= absorb_rgb(incoming_medium(hit), hit.t);
            let eta = media[incoming_medium(hit)].n_rgb / media[outgoing_medium(hit)].n_rgb;
            t *= 1.0 - fresnel_dielectric(-dot(dir, hit.normal), eta);
            origin = hit.point + dir * RAY_EPSILON_M;
            remaining -= hit.t + RAY_EPSILON_M;
            walking = remaining > 0.0;
        }
    }
    return t;
}

struct Scatter {
    origin: vec3<f32>,
    dir: vec3<f32>,
}

// trace::scatter_interface in visible light: refract with probability 1 − F (u ≥ F).
fn scatter_interface_rgb(h: Hit, dir: vec3<f32>, u: f32) -> Scatter {
    let eta = media[incoming_medium(h)].n_rgb / media[outgoing_medium(h)].n_rgb;
    let f = fresnel_dielectric(-dot(dir, h.normal), eta);
    var t = vec3<f32>(0.0);
    if u >= f {
        t = refract_dir(dir, h.normal, eta);
    }
    if any(t != vec3<f32>(0.0)) {
        return Scatter(h.point - h.normal * RAY_EPSILON_M, t);
    }
    return Scatter(h.point + h.normal * RAY_EPSILON_M, reflect_dir(dir, h.normal));
}

// rgb::environment_through_liquid: the environment ray from a point in the liquid, refracted at
// clear interfaces (mirrored under TIR) to infinity; 0 on anything opaque or when trapped.
fn environment_through_liquid(start: vec3<f32>, dir_in: vec3<f32>) -> vec3<f32> {
    var origin = start;
    var dir = dir_in;
    var t = vec3<f32>(1.0);
    var result = vec3<f32>(0.0);
    var walking = true;
    for (var k = 0u; k < MAX_ENVIRONMENT_INTERFACES && walking; k++) {
        let hit = intersect(origin, dir, INF);
        if !hit.found {
            result = t;
            walking = false;
        } else if !is_clear_interface_rgb(hit) {
            walking = false;
        } else {
            t *= absorb_rgb(incoming_medium(hit), hit.t);
            let eta = media[incoming_medium(hit)].n_rgb / media[outgoing_medium(hit)].n_rgb;
            let s = scatter_interface_rgb(hit, dir, 1.0);
            if dot(s.dir, hit.normal) < 0.0 {
                t *= 1.0 - fresnel_dielectric(-dot(dir, hit.normal), eta); // refracted
            }
            origin = s.origin;
            dir = s.dir;
        }
    }
    return result;
}

// Stratum::cell: cell k of per_sample cells of this sample, a permuted index over all of the
// pixel's cells (u32 is exact: index · prime stays far below 2³² for any spp × samples).
fn stratum_cell(index: u32, count: u32, k: u32, per_sample: u32, prime: u32, rng: ptr<function, SampleRng>) -> vec2<f32> {
    let total = count * per_sample;
    var p = 1u;
    let primes = array<u32, 5>(prime, 31u, 37u, 41u, 43u);
    for (var j = 0; j < 5; j++) {
        if total % primes[j] != 0u {
            p = primes[j];
            break;
        }
    }
    let i = ((index * per_sample + k) * p) % total;
    return stratified(i, total, rng);
}

struct Surface {
    albedo: vec3<f32>,
    has_coat: bool,
    coat_ior: f32,
    roughness: f32,
    ns: vec3<f32>,
}

fn surface_at(h: Hit, dir: vec3<f32>) -> Surface {
    let info = tri_info[h.prim];
    let mat = materials[info.material];
    let ns = shading_normal(h, dir);
    let n_outside = media[incoming_medium(h)].n_rgb;
    if mat.kind == MATERIAL_INTERFACE {
        let m = media[outgoing_medium(h)];
        return Surface(m.albedo_rgb, true, m.n_rgb / n_outside, LIQUID_SURFACE_ROUGHNESS, h.normal);
    }
    if mat.kind == MATERIAL_COATED {
        return Surface(mat.albedo_rgb, true, mat.coat_ior / n_outside, mat.roughness, ns);
    }
    var albedo = mat.albedo_rgb;
    if mat.checker_size_m > 0.0 {
        let q = floor(h.point / mat.checker_size_m);
        let s = i32(q.x) + i32(q.y);
        if ((s % 2) + 2) % 2 == 1 {
            albedo = mat.albedo2_rgb;
        }
    }
    return Surface(albedo, false, 1.0, 1.0, ns);
}

// rgb::ggx_specular.
fn ggx_specular(n: vec3<f32>, wo: vec3<f32>, wi: vec3<f32>, alpha: f32, ior: f32) -> f32 {
    let h = normalize_or_zero(wo + wi);
    let nv = dot(n, wo);
    let nl = dot(n, wi);
    let nh = dot(n, h);
    if nv <= 0.0 || nl <= 0.0 || nh <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let q = nh * nh * (a2 - 1.0) + 1.0;
    let d = a2 / (PI * (q * q));
    let g1v = 2.0 * nv / (nv + sqrt(a2 + (1.0 - a2) * nv * nv));
    let g1l = 2.0 * nl / (nl + sqrt(a2 + (1.0 - a2) * nl * nl));
    let f = fresnel_dielectric(dot(h, wi), 1.0 / ior);
    return d * g1v * g1l * f / (4.0 * nv * nl);
}

// rgb::cosine_sample with glam's any_orthonormal_pair (Duff et al. 2017).
fn cosine_sample(n: vec3<f32>, u1: f32, u2: f32) -> vec3<f32> {
    let r = sqrt(u1);
    let phi = TAU * u2;
    let sign = signum(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = vec3<f32>(b, sign + n.y * n.y * a, -n.y);
    return normalize(t * (r * cos(phi)) + bt * (r * sin(phi)) + n * sqrt(max(1.0 - u1, 0.0)));
}

// shade_diffuse's `brdf_times`: radiance leaving towards wo for irradiance e (at the surface)
// arriving from wi.
fn brdf_times(s: Surface, wo: vec3<f32>, f_view: f32, wi: vec3<f32>, cos_l: f32, e: vec3<f32>) -> vec3<f32> {
    var f = s.albedo * (1.0 / PI);
    if s.has_coat {
        f *= 1.0 - fresnel_dielectric(cos_l, 1.0 / s.coat_ior);
        f *= 1.0 - f_view;
        f += vec3<f32>(ggx_specular(s.ns, wo, wi, s.roughness, s.coat_ior));
    }
    return f * e;
}

// One light sample of shade_diffuse's `add_light` (the straight shadow ray).
fn light_term(h: Hit, s: Surface, p: vec3<f32>, wo: vec3<f32>, f_view: f32, to: vec3<f32>, e0: vec3<f32>) -> vec3<f32> {
    let wi = normalize(to - p);
    let cos_l = dot(s.ns, wi);
    if cos_l <= 0.0 || dot(h.normal, wi) <= 0.0 {
        return vec3<f32>(0.0);
    }
    let t = transmittance_rgb(p, to);
    if all(t == vec3<f32>(0.0)) {
        return vec3<f32>(0.0);
    }
    return brdf_times(s, wo, f_view, wi, cos_l, e0 * t * cos_l);
}

// rgb::LightConnection.
struct LightConnection {
    found: bool,
    wi: vec3<f32>,
    cos_l: f32,
    dir_from_light: vec3<f32>,
    // Irradiance at P per unit radiant intensity, 1/m² per channel.
    gain: vec3<f32>,
}

fn no_light_connection() -> LightConnection {
    var c: LightConnection;
    c.found = false;
    return c;
}

// rgb::connected_light: the light point q (in air) reaches p (in the liquid, shading normal ns)
// through the free surface at Fermat's refraction point, with the Fresnel transmittance at its
// true incidence, absorption and the ray tube's section in place of d².
fn connected_light(h: Hit, p: vec3<f32>, ns: vec3<f32>, q: vec3<f32>) -> LightConnection {
    let n_liquid = media[MEDIUM_LIQUID].n_rgb;
    let solved = refraction_point(p, q, n_liquid);
    if solved.w == 0.0 {
        return no_light_connection();
    }
    let x = solved.xyz;
    let to_x = x - p;
    let len_liquid = length(to_x);
    let wi = to_x / len_liquid;
    let cos_l = dot(ns, wi);
    if cos_l <= 0.0 || dot(h.normal, wi) <= 0.0 {
        return no_light_connection();
    }
    // P must see X through the liquid (the mesh within 0.1 mm of the analytic heightfield) ...
    let at = intersect(p, wi, len_liquid + 1e-3);
    if !at.found || tri_info[at.prim].label != LABEL_LIQUID_SURFACE || length(at.point - x) > 1e-4 {
        return no_light_connection();
    }
    // ... and X the light through the air (`at.normal` faces P: step to the other side).
    let air = transmittance_rgb(at.point - at.normal * RAY_EPSILON_M, q);
    if all(air == vec3<f32>(0.0)) {
        return no_light_connection();
    }
    let dir_from_light = normalize(x - q);
    let up = surface_normal(x.xy);
    let fresnel = 1.0 - fresnel_dielectric(-dot(dir_from_light, up), 1.0 / n_liquid);
    let absorb = absorb_rgb(MEDIUM_LIQUID, len_liquid);
    let section = ray_tube_section(p, ns, x, q, n_liquid);
    return LightConnection(true, wi, cos_l, dir_from_light, air * absorb * (fresnel * cos_l / section));
}

// shade_diffuse's (direct, environment) pair.
struct Shading {
    direct: vec3<f32>,
    environment: vec3<f32>,
}

// rgb::shade_diffuse: direct light through the free surface (connected_light) at points in the
// liquid when the scene has one, along straight shadow rays elsewhere; the environment ray.
fn shade_diffuse(h: Hit, s: Surface, wo: vec3<f32>, f_view: f32, index: u32, count: u32, rng: ptr<function, SampleRng>) -> Shading {
    let p = h.point + h.normal * RAY_EPSILON_M;
    let through = params.has_surface != 0u && incoming_medium(h) == MEDIUM_LIQUID;
    var l_out = vec3<f32>(0.0);
    for (var li = 0u; li < params.light_count; li++) {
        let light = lights[li];
        if light.kind == LIGHT_POINT {
            if through {
                let c = connected_light(h, p, s.ns, light.position);
                if c.found {
                    l_out += brdf_times(s, wo, f_view, c.wi, c.cos_l, light.intensity * c.gain);
                }
            } else {
                let d = light.position - p;
                let d2 = dot(d, d);
                l_out += light_term(h, s, p, wo, f_view, light.position, light.intensity / d2);
            }
        } else {
            let eu = light.edge_u;
            let ev = light.edge_v;
            let nl_raw = cross(eu, ev);
            let area = length(nl_raw);
            let nl = nl_raw / area;
            let n = max(light.samples, 1u);
            for (var k = 0u; k < n; k++) {
                let ab = stratum_cell(index, count, k, n, 29u, rng);
                let q = light.position + ab.x * eu + ab.y * ev;
                if through {
                    // The patch's intensity towards the refraction point: L · cos · dA.
                    let c = connected_light(h, p, s.ns, q);
                    if c.found {
                        let cos_light = dot(nl, c.dir_from_light);
                        if cos_light > 0.0 {
                            let i = light.intensity * cos_light * area / f32(n);
                            l_out += brdf_times(s, wo, f_view, c.wi, c.cos_l, i * c.gain);
                        }
                    }
                } else {
                    let d = q - p;
                    let d2 = dot(d, d);
                    let cos_light = -dot(nl, d) / sqrt(d2);
                    if cos_light > 0.0 {
                        let e = light.intensity * cos_light * area / (d2 * f32(n));
                        l_out += light_term(h, s, p, wo, f_view, q, e);
                    }
                }
            }
        }
    }
    // The environment term carries no index ratio: see rgb::shade_diffuse.
    let uv = stratum_cell(index, count, 0u, 1u, 23u, rng);
    let wi = cosine_sample(s.ns, uv.x, uv.y);
    var environment = vec3<f32>(0.0);
    if dot(wi, h.normal) > 0.0 {
        var t = vec3<f32>(0.0);
        if incoming_medium(h) == MEDIUM_LIQUID {
            t = environment_through_liquid(p, wi);
        } else {
            t = transmittance_rgb(p, p + wi * 1.0e3);
        }
        var coat = 1.0;
        if s.has_coat {
            coat = 1.0 - fresnel_dielectric(dot(s.ns, wi), 1.0 / s.coat_ior);
        }
        environment = s.albedo * params.environment.xyz * t * coat * (1.0 - f_view);
    }
    return Shading(l_out, environment);
}

// rgb::trace_branch. Structured control flow only (no `continue`, no return inside the loop):
// Mesa 22's llvmpipe miscompiles divergent `continue` in this loop.
// `n_camera`: the index of the camera's medium, set at the first hit (0 until then).
fn trace_branch(b: Branch, index: u32, count: u32, rng: ptr<function, SampleRng>, stack: ptr<function, BranchStack>, stack_len: ptr<function, u32>, n_camera: ptr<function, f32>) -> vec3<f32> {
    let env = params.environment.xyz;
    var origin = b.origin;
    var dir = b.dir;
    var throughput = b.throughput;
    var radiance = vec3<f32>(0.0);
    var alive = true;
    for (var bounce = b.bounces; bounce <= params.max_bounces && alive; bounce++) {
        let hit = intersect(origin, dir, INF);
        if !hit.found {
            radiance += throughput * env;
            alive = false;
        } else {
            let medium = incoming_medium(hit);
            throughput *= absorb_rgb(medium, hit.t);
            let n_here = media[medium].n_rgb;
            if *n_camera == 0.0 {
                *n_camera = n_here;
            }
            if is_clear_interface_rgb(hit) {
                let eta = media[incoming_medium(hit)].n_rgb / media[outgoing_medium(hit)].n_rgb;
                let f = fresnel_dielectric(-dot(dir, hit.normal), eta);
                let reflected = Branch(
                    hit.point + hit.normal * RAY_EPSILON_M,
                    reflect_dir(dir, hit.normal),
                    throughput * f,
                    bounce + 1u,
                );
                if f >= 1.0 {
                    origin = reflected.origin; // total internal reflection
                    dir = reflected.dir;
                } else if *stack_len < MAX_BRANCHES {
                    if max3(reflected.throughput) >= MIN_THROUGHPUT {
                        (*stack)[*stack_len] = reflected;
                        *stack_len += 1u;
                    }
                    let s = scatter_interface_rgb(hit, dir, 1.0);
                    throughput *= 1.0 - f;
                    origin = s.origin;
                    dir = s.dir;
                } else {
                    let s = scatter_interface_rgb(hit, dir, rng_next_f32(rng));
                    origin = s.origin;
                    dir = s.dir;
                }
            } else {
                let surface = surface_at(hit, dir);
                let wo = -dir;
                var f_view = 0.0;
                if surface.has_coat {
                    f_view = fresnel_dielectric(dot(surface.ns, wo), 1.0 / surface.coat_ior);
                }
                let shading = shade_diffuse(hit, surface, wo, f_view, index, count, rng);
                // The n² law of radiance (rgb::trace_branch).
                var direct = shading.direct;
                if n_here != *n_camera {
                    let ratio = *n_camera / n_here;
                    direct *= ratio * ratio;
                }
                radiance += throughput * (direct + shading.environment);
                throughput *= f_view;
                if max3(throughput) < MIN_THROUGHPUT {
                    alive = false;
                } else {
                    var r = reflect_dir(dir, surface.ns);
                    if dot(r, hit.normal) <= 0.0 {
                        r = reflect_dir(dir, hit.normal);
                    }
                    origin = hit.point + hit.normal * RAY_EPSILON_M;
                    dir = r;
                }
            }
        }
    }
    return radiance;
}

// rgb::radiance: the camera path and every branch it spawns.
fn radiance(origin: vec3<f32>, dir: vec3<f32>, index: u32, count: u32, rng: ptr<function, SampleRng>) -> vec3<f32> {
    var stack: BranchStack;
    stack[0] = Branch(origin, dir, vec3<f32>(1.0), 0u);
    var stack_len = 1u;
    var n_camera = 0.0;
    var l = vec3<f32>(0.0);
    while stack_len > 0u {
        stack_len -= 1u;
        let b = stack[stack_len];
        l += trace_branch(b, index, count, rng, &stack, &stack_len, &n_camera);
    }
    return l;
}

fn srgb_encode(x_in: f32) -> f32 {
    let x = clamp(x_in, 0.0, 1.0);
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// rgb::encode_pixel: optional Poisson–Gaussian noise, sRGB, 8 bits; packed r | g << 8 | b << 16.
fn encode_pixel(linear: vec3<f32>, pixel: u32) -> u32 {
    var c = linear;
    if params.noise_read_std > 0.0 || params.noise_shot_gain > 0.0 {
        var rng = rng_new(params.seed, params.frame, pixel, STREAM_RGB_NOISE);
        for (var i = 0; i < 3; i++) {
            let var_i = params.noise_read_std * params.noise_read_std + params.noise_shot_gain * max(c[i], 0.0);
            c[i] = c[i] + sqrt(var_i) * rng_next_gaussian(&rng);
        }
    }
    var packed = 0u;
    for (var i = 0; i < 3; i++) {
        packed |= u32(min(srgb_encode(c[i]) * 255.0 + 0.5, 255.0)) << (8u * u32(i));
    }
    return packed;
}

@compute @workgroup_size(TRACE_GROUP_X, TRACE_GROUP_Y)
fn rgb_image(@builtin(global_invocation_id) id: vec3<u32>) {
    let cam = params.camera;
    let y = id.y + params.row_offset;
    if id.x >= cam.width || y >= cam.height {
        return;
    }
    let pixel = y * cam.width + id.x;
    var sum = vec3<f32>(0.0);
    for (var s = 0u; s < params.spp; s++) {
        var rng = rng_new(params.seed, params.frame, pixel, s);
        let d = stratified(s, params.spp, &rng);
        let dir = ray_direction(cam, f32(id.x) - 0.5 + d.x, f32(y) - 0.5 + d.y);
        sum += radiance(cam.position.xyz, dir, s, params.spp, &rng);
    }
    rgb_out[pixel] = encode_pixel(sum / f32(params.spp) * params.exposure, pixel);
    let truth = first_surface(cam, f32(id.x), f32(y));
    rgb_depth[pixel] = truth.depth;
    rgb_label[pixel] = truth.label;
}
