// Mirrors src/trace/bvh.rs and src/trace/cpu.rs (IR band): the World's flat arrays, the Bvh2
// stack traversal, edge-inclusive Möller–Trumbore, and the refraction-only specular chain.
//
// The World's arrays are group 0 (triangles, tri_info, nodes, materials, media, tri_normals,
// lights), declared by the prelude from gpu::layout::WORLD, as are RAY_EPSILON_M (trace::cpu) and
// MAX_STACK (trace::bvh). The workgroup of the tracing kernels, the overrides TRACE_GROUP_X/Y, is
// chosen per adapter by the host (gpu::kernels::TraceGroup): 8x8 on GPUs; 1x1 on software
// rasterisers, where Mesa 22's llvmpipe mishandles the per-lane traversal stacks of diverging rays.

// f32::MAX: "no limit" along a ray (WGSL has no infinity literal).
const INF: f32 = 3.4028235e38;
const NO_HIT: u32 = 0xFFFFFFFFu;

struct Ray {
    origin: vec3<f32>,
    dir: vec3<f32>,
    inv_dir: vec3<f32>,
    tmax: f32,
}

fn robust_inverse(d: vec3<f32>) -> vec3<f32> {
    var r: vec3<f32>;
    for (var i = 0; i < 3; i++) {
        if d[i] == 0.0 {
            // ±1e30 with the sign of the (possibly negative) zero, as bvh::robust_inverse.
            r[i] = select(1e30, -1e30, (bitcast<u32>(d[i]) & 0x80000000u) != 0u);
        } else {
            r[i] = 1.0 / d[i];
        }
    }
    return r;
}

fn make_ray(origin: vec3<f32>, dir: vec3<f32>, tmax: f32) -> Ray {
    return Ray(origin, dir, robust_inverse(dir), tmax);
}

// Entry distance into the node's box, INF on a miss.
fn enter(node: BvhNode, ray: Ray) -> f32 {
    let t1 = (node.min - ray.origin) * ray.inv_dir;
    let t2 = (node.max - ray.origin) * ray.inv_dir;
    let lo = min(t1, t2);
    let hi = max(t1, t2);
    let t_near = max(max(lo.x, lo.y), lo.z);
    let t_far = min(min(hi.x, hi.y), hi.z);
    if t_far >= t_near && t_far >= 0.0 {
        return t_near;
    }
    return INF;
}

fn intersect_triangle(i: u32, ray: Ray) -> f32 {
    let tri = triangles[i];
    let e1 = tri.v1 - tri.v0;
    let e2 = tri.v2 - tri.v0;
    let p = cross(ray.dir, e2);
    let det = dot(e1, p);
    if det == 0.0 {
        return INF;
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri.v0;
    let u = dot(s, p) * inv;
    let q = cross(s, e1);
    let v = dot(ray.dir, q) * inv;
    if !(u >= 0.0 && v >= 0.0 && u + v <= 1.0) {
        return INF;
    }
    let t = dot(e2, q) * inv;
    if t > 0.0 && t <= ray.tmax {
        return t;
    }
    return INF;
}

struct TraceResult {
    prim: u32,
    t: f32,
}

// Tests the triangles of `leaf`; a closer hit shortens the ray and becomes `best`. With `any`,
// returns true at the first hit (the walk is over).
fn visit_leaf(leaf: BvhNode, ray: ptr<function, Ray>, best: ptr<function, u32>, any: bool) -> bool {
    for (var i = leaf.first_index; i < leaf.first_index + leaf.prim_count; i++) {
        let t = intersect_triangle(i, *ray);
        if t < (*ray).tmax {
            (*ray).tmax = t;
            *best = i;
            if any {
                return true;
            }
        }
    }
    return false;
}

// Closest (any = false) or first (any = true) triangle along the ray, as bvh::traverse.
fn traverse(ray_in: Ray, any: bool) -> TraceResult {
    var ray = ray_in;
    var best = NO_HIT;
    if arrayLength(&nodes) == 0u {
        return TraceResult(NO_HIT, ray.tmax);
    }
    let root = nodes[0];
    if enter(root, ray) >= ray.tmax {
        return TraceResult(NO_HIT, ray.tmax);
    }
    if root.prim_count > 0u {
        visit_leaf(root, &ray, &best, any);
        return TraceResult(best, ray.tmax);
    }
    var stack: array<u32, MAX_STACK>;
    var depth = 0u;
    var current = root.first_index;
    // Structured control flow: the walk ends through `done`, never by a return inside the loop.
    var done = false;
    loop {
        if done {
            break;
        }
        var near = nodes[current];
        var far = nodes[current + 1u];
        var t_near = enter(near, ray);
        var t_far = enter(far, ray);
        if t_near > t_far {
            let n = near;
            near = far;
            far = n;
            let t = t_near;
            t_near = t_far;
            t_far = t;
        }
        var go_near = t_near < ray.tmax;
        if go_near && near.prim_count > 0u {
            done = visit_leaf(near, &ray, &best, any);
            go_near = false;
        }
        var go_far = t_far < ray.tmax;
        if !done && go_far && far.prim_count > 0u {
            done = visit_leaf(far, &ray, &best, any);
            go_far = false;
        }
        if done {
            break;
        }
        if go_near && go_far {
            if depth >= MAX_STACK {
                break; // deeper than the host checked for: cannot happen (World::bvh_depth)
            }
            stack[depth] = far.first_index;
            depth += 1u;
            current = near.first_index;
        } else if go_near {
            current = near.first_index;
        } else if go_far {
            current = far.first_index;
        } else {
            if depth == 0u {
                break;
            }
            depth -= 1u;
            current = stack[depth];
        }
    }
    return TraceResult(best, ray.tmax);
}

struct Hit {
    found: bool,
    t: f32,
    prim: u32,
    point: vec3<f32>,
    // Unit geometric normal facing the incoming ray.
    normal: vec3<f32>,
    front: bool,
}

fn geometric_normal(i: u32) -> vec3<f32> {
    let t = triangles[i];
    return normalize(cross(t.v1 - t.v0, t.v2 - t.v0));
}

// World::intersect: closest hit along origin + t·dir, t in (0, tmax).
fn intersect(origin: vec3<f32>, dir: vec3<f32>, tmax: f32) -> Hit {
    let r = traverse(make_ray(origin, dir, tmax), false);
    if r.prim == NO_HIT {
        return Hit(false, 0.0, NO_HIT, vec3<f32>(0.0), vec3<f32>(0.0), false);
    }
    let ng = geometric_normal(r.prim);
    let front = dot(ng, dir) < 0.0;
    return Hit(true, r.t, r.prim, origin + dir * r.t, select(-ng, ng, front), front);
}

fn any_hit(origin: vec3<f32>, dir: vec3<f32>, tmax: f32) -> bool {
    return traverse(make_ray(origin, dir, tmax), true).prim != NO_HIT;
}

fn incoming_medium(h: Hit) -> u32 {
    let info = tri_info[h.prim];
    return select(info.back_medium, info.front_medium, h.front);
}

fn outgoing_medium(h: Hit) -> u32 {
    let info = tri_info[h.prim];
    return select(info.front_medium, info.back_medium, h.front);
}

// World::absorb in the IR band.
fn absorb_ir(medium: u32, distance: f32) -> f32 {
    if medium == MEDIUM_AIR {
        return 1.0;
    }
    return exp(-media[medium].sigma_a_ir * distance);
}

fn is_clear_interface_ir(h: Hit) -> bool {
    let info = tri_info[h.prim];
    if materials[info.material].kind != MATERIAL_INTERFACE {
        return false;
    }
    return media[info.front_medium].diffuse_ir == 0u && media[info.back_medium].diffuse_ir == 0u;
}

struct ChainEnd {
    found: bool,
    hit: Hit,
    dir: vec3<f32>,
    throughput: f32,
}

// trace::specular_chain in the IR band: refract through clear interfaces (reflect only under
// total internal reflection) up to the first surface that is not one.
fn specular_chain_ir(origin_in: vec3<f32>, dir_in: vec3<f32>, max_interfaces: u32) -> ChainEnd {
    var origin = origin_in;
    var dir = dir_in;
    var throughput = 1.0;
    var n_start = 0.0;
    for (var k = 0u; k <= max_interfaces; k++) {
        let hit = intersect(origin, dir, INF);
        if !hit.found {
            break;
        }
        let medium = incoming_medium(hit);
        throughput *= absorb_ir(medium, hit.t);
        let n_here = media[medium].n_ir;
        if k == 0u {
            n_start = n_here;
        }
        if !is_clear_interface_ir(hit) {
            // The n² law (L/n² is invariant along a ray), only where the chain ends in a medium
            // of another index than it started in: dry pixels keep their value bit for bit.
            if n_here != n_start {
                let ratio = n_start / n_here;
                throughput *= ratio * ratio;
            }
            return ChainEnd(true, hit, dir, throughput);
        }
        let eta = media[incoming_medium(hit)].n_ir / media[outgoing_medium(hit)].n_ir;
        let f = fresnel_dielectric(-dot(dir, hit.normal), eta);
        var t = vec3<f32>(0.0);
        if 1.0 >= f {
            t = refract_dir(dir, hit.normal, eta);
        }
        if any(t != vec3<f32>(0.0)) {
            throughput *= 1.0 - fresnel_dielectric(-dot(dir, hit.normal), eta);
            origin = hit.point - hit.normal * RAY_EPSILON_M;
            dir = t;
        } else {
            origin = hit.point + hit.normal * RAY_EPSILON_M;
            dir = reflect_dir(dir, hit.normal);
        }
    }
    var none: ChainEnd;
    none.found = false;
    return none;
}

// PinholeCamera::ray_direction: unit direction through continuous pixel position (u, v).
fn ray_direction(cam: Camera, u: f32, v: f32) -> vec3<f32> {
    let d = vec3<f32>((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    return normalize(cam.right.xyz * d.x + cam.down.xyz * d.y + cam.forward.xyz * d.z);
}

struct FirstSurface {
    depth: f32,
    label: u32,
}

// sensor::rgb::ground_truth: first-surface z-depth along the optical axis (0 for none) and label
// of the ray through pixel (u, v).
fn first_surface(cam: Camera, u: f32, v: f32) -> FirstSurface {
    let dir = ray_direction(cam, u, v);
    let hit = intersect(cam.position.xyz, dir, INF);
    if hit.found {
        return FirstSurface(hit.t * dot(dir, cam.forward.xyz), tri_info[hit.prim].label);
    }
    return FirstSurface(0.0, 0u);
}

// sensor::rgb::grid: the most nearly square factorisation nx × ny = n, nx ≤ ny (exact integer
// square root: the GPU's sqrt need not be correctly rounded).
fn grid(n_in: u32) -> vec2<u32> {
    let n = max(n_in, 1u);
    var s = u32(sqrt(f32(n)));
    while (s + 1u) * (s + 1u) <= n {
        s += 1u;
    }
    while s * s > n {
        s -= 1u;
    }
    var nx = 1u;
    for (var d = s; d >= 1u; d--) {
        if n % d == 0u {
            nx = d;
            break;
        }
    }
    return vec2<u32>(nx, n / nx);
}

// sensor::rgb::stratified: sample s of n, one jittered point per cell of the grid.
fn stratified(s: u32, n: u32, rng: ptr<function, SampleRng>) -> vec2<f32> {
    let g = grid(n);
    let cx = s % g.x;
    let cy = (s / g.x) % g.y;
    let x = (f32(cx) + rng_next_f32(rng)) / f32(g.x);
    let y = (f32(cy) + rng_next_f32(rng)) / f32(g.y);
    return vec2<f32>(x, y);
}
