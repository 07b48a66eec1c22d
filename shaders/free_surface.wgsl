// Mirrors src/geometry/free_surface.rs (the heightfield) and src/sensor/connection.rs (Fermat's
// refraction point, the ray tube's section): the free surface that both the IR projector
// (sensor.wgsl) and the RGB camera's lights (rgb.wgsl) connect through.
//
// Interface: the including module declares a uniform `params` with the fields `surface_z_m`
// (f32, the mean level, metres) and `wave_samples` (u32, entries of the B(r) table, 0 for a flat
// surface), and a storage buffer `waves: array<f32>` (gpu::sensor::wave_table's layout: centre x,
// y, cos θ₀, sin θ₀, table radius (metres), three unused, then B at the table's radii from
// WAVE_TABLE = gpu::layout::WAVE_TABLE on). CURVATURE_STEP_M and MIN_TUBE_SECTION_M2_SR are
// sensor::connection's, through the generated prelude.

// Fermat's point X on the flat surface z = zs through which light from s (above, index 1)
// reaches p (below, index n): the 1-D root of n·sin θ_liquid = sin θ_air along the horizontal
// line from p to s (Newton, safeguarded by bisection). connection::refraction_point solves the
// same problem in 2-D for any heightfield.
fn refraction_point_flat(p: vec3<f32>, s: vec3<f32>, n: f32, zs: f32) -> vec3<f32> {
    let a = zs - p.z;
    let b = s.z - zs;
    let h = s.xy - p.xy;
    let dist = length(h);
    if dist < 1e-12 || a <= 0.0 || b <= 0.0 {
        return vec3<f32>(p.xy, zs);
    }
    var lo = 0.0;
    var hi = dist;
    var r = dist * a / (a + b); // where the straight segment crosses the surface
    for (var k = 0; k < 40; k++) {
        let la = sqrt(r * r + a * a);
        let lb = sqrt((dist - r) * (dist - r) + b * b);
        let f = n * r / la - (dist - r) / lb;
        if f > 0.0 {
            hi = r;
        } else {
            lo = r;
        }
        let df = n * a * a / (la * la * la) + b * b / (lb * lb * lb);
        var next = r - f / df;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if abs(next - r) < 1e-9 {
            r = next;
            break;
        }
        r = next;
    }
    return vec3<f32>(p.xy + h * (r / dist), zs);
}

// RadialWaves::b_at: (B, dB/dr) at radius r, linear between table entries.
fn wave_b(r: f32) -> vec2<f32> {
    let n = params.wave_samples;
    let radius = waves[4];
    if r > radius {
        return vec2<f32>(waves[WAVE_TABLE + n - 1u], 0.0);
    }
    let h = radius / f32(n - 1u);
    let x = clamp(r / h, 0.0, f32(n - 1u));
    let k = min(u32(x), n - 2u);
    let t = x - f32(k);
    let b0 = waves[WAVE_TABLE + k];
    let b1 = waves[WAVE_TABLE + k + 1u];
    return vec2<f32>(b0 + t * (b1 - b0), (b1 - b0) / h);
}

// FreeSurface::height_at.
fn surface_height(q: vec2<f32>) -> f32 {
    if params.wave_samples == 0u {
        return params.surface_z_m;
    }
    let d = q - vec2<f32>(waves[0], waves[1]);
    return params.surface_z_m + wave_b(length(d)).x * (d.x * waves[2] + d.y * waves[3]);
}

// FreeSurface::gradient_at.
fn surface_gradient(q: vec2<f32>) -> vec2<f32> {
    if params.wave_samples == 0u {
        return vec2<f32>(0.0);
    }
    let d = q - vec2<f32>(waves[0], waves[1]);
    let cs = vec2<f32>(waves[2], waves[3]);
    let r = length(d);
    let b = wave_b(r);
    if r <= 0.0 {
        return b.x * cs;
    }
    return b.y * d / r * dot(d, cs) + b.x * cs;
}

// ∂L/∂(x, y) of the optical path L = n|X − P| + |X − S|, X = (x, y, h(x, y)).
fn fermat_gradient(q: vec2<f32>, p: vec3<f32>, s: vec3<f32>, n: f32) -> vec2<f32> {
    let x = vec3<f32>(q, surface_height(q));
    let g = n * normalize(x - p) + normalize(x - s);
    return g.xy + g.z * surface_gradient(q);
}

fn optical_path(q: vec2<f32>, p: vec3<f32>, s: vec3<f32>, n: f32) -> f32 {
    let x = vec3<f32>(q, surface_height(q));
    return n * length(x - p) + length(x - s);
}

// connection::refraction_point on the sloshing heightfield: Newton on the surface coordinates
// of X with a finite-difference Hessian and a backtracking line search, from the same start.
// In f32: the Hessian's step is 0.1 mm (the gradient is good to ~1e-7), the line search
// tolerates 1 µm of optical path (rounding; an overshoot costs millimetres) and convergence is
// a step under 0.1 µm, or a step that undoes the last one (a kink, below). w = 1 when it
// converged.
fn refraction_point_waves(p: vec3<f32>, s: vec3<f32>, n: f32) -> vec4<f32> {
    let z0 = surface_height(p.xy);
    let t = clamp((z0 - p.z) / (s.z - p.z), 0.0, 1.0);
    var q = (p + (s - p) * t).xy;
    let hstep = 1e-4;
    var last = vec2<f32>(0.0);
    for (var k = 0; k < 64; k++) {
        let g = fermat_gradient(q, p, s, n);
        let gx = (fermat_gradient(q + vec2<f32>(hstep, 0.0), p, s, n)
            - fermat_gradient(q - vec2<f32>(hstep, 0.0), p, s, n)) / (2.0 * hstep);
        let gy = (fermat_gradient(q + vec2<f32>(0.0, hstep), p, s, n)
            - fermat_gradient(q - vec2<f32>(0.0, hstep), p, s, n)) / (2.0 * hstep);
        let det = gx.x * gy.y - gy.x * gx.y;
        if !(abs(det) > 1e-30) {
            return vec4<f32>(0.0);
        }
        var delta = vec2<f32>((-g.x * gy.y + gy.x * g.y) / det, (-gx.x * g.y + gx.y * g.x) / det);
        if dot(delta, g) > 0.0 {
            delta = -g * 1e-3;
        }
        let here = optical_path(q, p, s, n);
        var step = 1.0;
        while optical_path(q + delta * step, p, s, n) > here + 1e-6 && step > 1e-12 {
            step *= 0.5;
        }
        let moved = delta * step;
        q += moved;
        if length(moved) < 1e-7 {
            return vec4<f32>(q, surface_height(q), 1.0);
        }
        // B(r) is linear between table entries, so the slope jumps at each entry's radius; where
        // Fermat's point sits on such a kink ∇L has no root and Newton bounces across it by
        // microns for ever (the CPU's line search stops there in f64). The kink is the minimum:
        // take the midpoint of the bounce (within ~1 µm).
        if length(moved) < 1e-5 && length(moved + last) < 0.1 * length(moved) {
            let mid = q - moved * 0.5;
            return vec4<f32>(mid, surface_height(mid), 1.0);
        }
        last = moved;
    }
    return vec4<f32>(0.0);
}

// Projection of v off the unit vector d, scaled by k: k(I − d dᵀ)v, one term of ∂²L/∂X².
fn transverse(v: vec3<f32>, d: vec3<f32>, k: f32) -> vec3<f32> {
    return (v - d * dot(d, v)) * k;
}

// connection::ray_tube_section in f32: the cross-section of the projector's ray tube at p per
// unit solid angle at the source, m²/sr, for light refracted at x into the liquid of index n
// (implicit-function Jacobian of Fermat's condition; the height Hessian by central differences
// of surface_gradient on the sloshing surface, zero on the flat one). The light at p is
// E = I · T · cos θ_P / section.
fn ray_tube_section(p: vec3<f32>, normal: vec3<f32>, x: vec3<f32>, s: vec3<f32>, n: f32) -> f32 {
    let a = x - p;
    let b = x - s;
    let la = length(a);
    let lb = length(b);
    let u = a / la;
    let w = b / lb;
    let q = x.xy;
    let h1 = surface_gradient(q);
    let e1 = vec3<f32>(1.0, 0.0, h1.x);
    let e2 = vec3<f32>(0.0, 1.0, h1.y);
    var cx = vec2<f32>(0.0);
    var cy = vec2<f32>(0.0);
    if params.wave_samples != 0u {
        let dx = vec2<f32>(CURVATURE_STEP_M, 0.0);
        let dy = vec2<f32>(0.0, CURVATURE_STEP_M);
        cx = (surface_gradient(q + dx) - surface_gradient(q - dx)) / (2.0 * CURVATURE_STEP_M);
        cy = (surface_gradient(q + dy) - surface_gradient(q - dy)) / (2.0 * CURVATURE_STEP_M);
    }
    // ∂²L/∂X² = n(I − û ûᵀ)/|X − P| + (I − w wᵀ)/|X − S| on the tangents.
    let kl = n / la;
    let ka = 1.0 / lb;
    let g_z = n * u.z + w.z;
    let m1 = transverse(e1, u, kl) + transverse(e1, w, ka);
    let m2 = transverse(e2, u, kl) + transverse(e2, w, ka);
    let h00 = dot(e1, m1) + g_z * cx.x;
    let h01 = dot(e1, m2) + g_z * cy.x;
    let h10 = dot(e2, m1) + g_z * cx.y;
    let h11 = dot(e2, m2) + g_z * cy.y;
    let det = h00 * h11 - h01 * h10;
    if !(abs(det) > 0.0 && abs(det) < INF) {
        return MIN_TUBE_SECTION_M2_SR;
    }
    // The tangent frame of P (glam's any_orthonormal_pair; the Jacobian does not depend on it).
    let sgn = select(-1.0, 1.0, normal.z >= 0.0);
    let c = -1.0 / (sgn + normal.z);
    let d = normal.x * normal.y * c;
    let t1 = vec3<f32>(1.0 + sgn * normal.x * normal.x * c, sgn * d, -sgn * normal.x);
    let t2 = vec3<f32>(d, sgn + normal.y * normal.y * c, -normal.y);
    let dw1 = tube_direction_step(t1, u, kl, e1, e2, vec4<f32>(h00, h01, h10, h11), det, w, ka);
    let dw2 = tube_direction_step(t2, u, kl, e1, e2, vec4<f32>(h00, h01, h10, h11), det, w, ka);
    let jacobian = abs(dot(w, cross(dw1, dw2)));
    return max(abs(dot(normal, u)) / jacobian, MIN_TUBE_SECTION_M2_SR);
}

// dw/dP · t of ray_tube_section: dq = H⁻¹ (e1·Kt, e2·Kt) with K = n(I − û ûᵀ)/|X − P|, then
// dw = (I − w wᵀ)(e1 dq.x + e2 dq.y)/|X − S|. `h` is H row by row.
fn tube_direction_step(
    t: vec3<f32>,
    u: vec3<f32>,
    kl: f32,
    e1: vec3<f32>,
    e2: vec3<f32>,
    h: vec4<f32>,
    det: f32,
    w: vec3<f32>,
    ka: f32,
) -> vec3<f32> {
    let kt = transverse(t, u, kl);
    let r = vec2<f32>(dot(e1, kt), dot(e2, kt));
    let dq = vec2<f32>((h.w * r.x - h.y * r.y) / det, (h.x * r.y - h.z * r.x) / det);
    return transverse(e1 * dq.x + e2 * dq.y, w, ka);
}

// FreeSurface::normal_at: the unit upward normal at q.
fn surface_normal(q: vec2<f32>) -> vec3<f32> {
    let g = surface_gradient(q);
    return normalize(vec3<f32>(-g.x, -g.y, 1.0));
}

// connection::refraction_point from p (in the liquid, index n) to s (in the air) on the flat or
// the sloshing surface: (X, 1), or w = 0 where Newton did not converge.
fn refraction_point(p: vec3<f32>, s: vec3<f32>, n: f32) -> vec4<f32> {
    if params.wave_samples == 0u {
        return vec4<f32>(refraction_point_flat(p, s, n, params.surface_z_m), 1.0);
    }
    return refraction_point_waves(p, s, n);
}
