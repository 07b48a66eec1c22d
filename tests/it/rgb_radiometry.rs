//! The RGB camera's radiometry through clear liquids against independent oracles: closed forms
//! for a Lambertian bottom under a flat layer (the n² law of radiance, the Snell window), a
//! brute-force photon shoot for the ray-tube Jacobian of a point light seen through a flat
//! surface, and the old code's output for dry scenes (bit-identical).
//!
//! Derivations and the measured figures: docs/radiometry.md §6.

use crate::common;

use glam::{DVec2, DVec3, Vec3};
use liquidsim::geometry::FreeSurface;
use liquidsim::geometry::{Label, Mesh};
use liquidsim::gpu_types::{
    light_kind, material_kind, GpuLight, GpuMaterial, GpuMedium, MEDIUM_LIQUID,
};
use liquidsim::optics::fresnel_dielectric;
use liquidsim::rng::SampleRng;
use liquidsim::sensor::connection::{ray_tube_section, refraction_point};
use liquidsim::sensor::rgb::{self, RayCounter, RgbSettings, Stratum};
use liquidsim::trace::Band;
use liquidsim::world::{World, WorldPart};

/// Fresnel reflectance of unpolarised light from the textbook s and p amplitudes (the oracle's
/// own copy, independent of `optics`): incidence cosine `cos_i` in the medium of index `n1`.
fn fresnel_textbook(cos_i: f64, n1: f64, n2: f64) -> f64 {
    let sin_t = n1 / n2 * (1.0 - cos_i * cos_i).max(0.0).sqrt();
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// The exact path from a point light S above the flat surface z = `zs` to P below it.
struct FlatPath {
    /// Refraction point.
    x: DVec3,
    /// Cosine of incidence in air at X.
    cos_air: f64,
    /// Ray-tube Jacobian dω/dA at P for the receiver normal given, sr/m².
    j: f64,
    /// Unit direction of the light in the liquid (X → P).
    dir_liquid: DVec3,
}

/// Snell's law in the plane of incidence, solved by bisection (sin θ_air − n sin θ_liquid grows
/// monotonically with the refraction point's distance from S's foot), and the tube Jacobian from
/// r(θ) = b tan θ_air + a tan θ_liquid: for a horizontal receiver dω/dA = sin θ dθ/(r dr)
/// (→ 1/(b + a/n)² on the axis), then the receiver's tilt by the beam's cosine.
fn flat_path(s: DVec3, p: DVec3, normal: DVec3, zs: f64, n: f64) -> FlatPath {
    let (b, a) = (s.z - zs, zs - p.z);
    let d = (s - p).truncate();
    let r = d.length();
    let f = |x: f64| x / (x * x + b * b).sqrt() - n * (r - x) / ((r - x).powi(2) + a * a).sqrt();
    let (mut lo, mut hi) = (0.0, r);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let xd = 0.5 * (lo + hi); // horizontal distance S' → X
    let u = if r > 0.0 { d / r } else { DVec2::X }; // horizontal unit P → S
    let xy = s.truncate() - u * xd;
    let x = DVec3::new(xy.x, xy.y, zs);
    let (ha, hw) = ((xd * xd + b * b).sqrt(), ((r - xd).powi(2) + a * a).sqrt());
    let (sin_a, cos_a, cos_w) = (xd / ha, b / ha, a / hw);
    let dr = b / (cos_a * cos_a) + a / (cos_w * cos_w) * cos_a / (n * cos_w);
    let j_h = if r > 1e-12 {
        sin_a / (r * dr)
    } else {
        1.0 / (dr * dr)
    };
    let dir_liquid = (p - x).normalize();
    FlatPath {
        x,
        cos_air: cos_a,
        j: j_h * normal.dot(-dir_liquid).max(0.0) / cos_w,
        dir_liquid,
    }
}

#[test]
fn the_flat_surface_tube_jacobian_matches_a_photon_shoot() {
    // Point light 0.5 m above water (n = 1.333), bottom 0.06 m below the surface. Photons leave S
    // uniformly in solid angle within 40° of the nadir, refract (Snell), land on the bottom; the
    // count per annulus is N/Ω · ∫ J dA. Deterministic low-discrepancy directions (a Fibonacci
    // lattice in (cos θ, φ)) would hide nothing: the photon count's Poisson σ = √count bounds it.
    let (zs, b, a, n) = (0.06, 0.5, 0.06, 1.333);
    let s = DVec3::new(0.0, 0.0, zs + b);
    let cos_max = 40f64.to_radians().cos();
    let omega = std::f64::consts::TAU * (1.0 - cos_max);
    let count = 2_000_000u64;
    let edges: Vec<f64> = (0..=8).map(|k| 0.05 * k as f64).collect(); // m; the cone lands within 0.46 m
    let mut bins = vec![0u64; edges.len() - 1];
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..count {
        let c = 1.0 - uniform() * (1.0 - cos_max);
        let phi = std::f64::consts::TAU * uniform();
        let sn = (1.0 - c * c).sqrt();
        let w = DVec3::new(sn * phi.cos(), sn * phi.sin(), -c);
        let x = s + w * (b / c);
        // Snell: the horizontal part of the direction shrinks by 1/n.
        let h = w.truncate() / n;
        let wl = DVec3::new(h.x, h.y, -(1.0 - h.length_squared()).sqrt());
        let land = x + wl * (a / -wl.z);
        let r = land.truncate().length();
        if let Some(k) = edges.windows(2).position(|e| r >= e[0] && r < e[1]) {
            bins[k] += 1;
        }
    }
    for (k, e) in edges.windows(2).enumerate() {
        // ∫ J dA over the annulus by the midpoint rule on 400 rings.
        let rings = 400;
        let expected: f64 = (0..rings)
            .map(|i| {
                let r = e[0] + (e[1] - e[0]) * (i as f64 + 0.5) / rings as f64;
                let p = DVec3::new(r, 0.0, zs - a);
                let j = flat_path(s, p, DVec3::Z, zs, n).j;
                j * std::f64::consts::TAU * r * (e[1] - e[0]) / rings as f64
            })
            .sum::<f64>()
            * count as f64
            / omega;
        let got = bins[k] as f64;
        let sigma = expected.sqrt();
        eprintln!(
            "annulus {:.2}–{:.2} m: {got} photons, J predicts {expected:.0} (ratio {:.4}, 4σ = {:.4})",
            e[0],
            e[1],
            got / expected,
            4.0 * sigma / expected
        );
        assert!(
            (got - expected).abs() <= 4.0 * sigma + 1e-4 * expected,
            "annulus {k}: {got} vs {expected}"
        );
    }
}

/// Direct irradiance at P from one light (W/m² per channel), two ways.
#[derive(Default, Clone, Copy)]
struct Direct {
    /// The shipped shadow ray: straight line, cos/d², Fresnel at the straight ray's angle.
    straight: Vec3,
    /// The exact refracted path: I · T · J · absorption, visibility of both segments.
    exact: Vec3,
}

/// Direct irradiance at P (on the wetted bottom, normal `normal`) from a point of a light at `q`
/// with intensity `intensity(dir_leaving)` (W/sr), straight and exact.
fn direct_from_point(
    world: &World,
    p: Vec3,
    normal: Vec3,
    q: Vec3,
    zs: f32,
    intensity: &dyn Fn(Vec3) -> Vec3,
) -> Direct {
    let n = world.ior(MEDIUM_LIQUID, Band::Rgb);
    let start = p + normal * 1e-5;
    // Straight, exactly as the renderer's shadow ray (World::transmittance).
    let d = q - start;
    let wi = d.normalize();
    let straight = if normal.dot(wi) > 0.0 {
        intensity(-wi) * world.transmittance(start, q, Band::Rgb) * normal.dot(wi)
            / d.length_squared()
    } else {
        Vec3::ZERO
    };
    // Exact.
    let path = flat_path(
        q.as_dvec3(),
        p.as_dvec3(),
        normal.as_dvec3(),
        zs as f64,
        n as f64,
    );
    let x = path.x.as_vec3();
    let below = x - Vec3::Z * 1e-5;
    let to_x = below - start;
    let blocked_liquid = world
        .intersect(start, to_x.normalize(), to_x.length())
        .is_some();
    let air = world.transmittance(x + Vec3::Z * 1e-5, q, Band::Rgb);
    let exact = if blocked_liquid || path.j <= 0.0 {
        Vec3::ZERO
    } else {
        let t = 1.0 - fresnel_dielectric(path.cos_air as f32, 1.0 / n);
        let absorb = world.absorb(MEDIUM_LIQUID, (x - p).length(), Band::Rgb);
        let leaving = (x - q).normalize();
        intensity(leaving) * air * absorb * t * path.j as f32
    };
    // The renderer's connection (connection::refraction_point, ray_tube_section) against the
    // oracle: the same refraction point and J.
    if !blocked_liquid && path.j > 1e-3 {
        let xr = refraction_point(&FreeSurface::Flat { z_m: zs }, start, q, n).unwrap();
        let section = ray_tube_section(&FreeSurface::Flat { z_m: zs }, start, normal, xr, q, n);
        let path = flat_path(
            q.as_dvec3(),
            start.as_dvec3(),
            normal.as_dvec3(),
            zs as f64,
            n as f64,
        );
        assert!(
            (xr.as_dvec3() - path.x).length() < 1e-6,
            "X {xr} vs {}",
            path.x
        );
        // The section is the tube's cross-section per solid angle: J = |cos θ_P| / section.
        let cos_p = path.dir_liquid.dot(-normal.as_dvec3()).abs();
        let ratio = path.j * section as f64 / cos_p;
        assert!(
            (ratio - 1.0).abs() < 1e-3,
            "J · section / cos {ratio} at {p}"
        );
    }
    Direct { straight, exact }
}

/// Direct irradiance from light `light` at P, both models (area lights on an 8 × 8 grid).
fn direct(world: &World, light: &GpuLight, p: Vec3, normal: Vec3, zs: f32) -> Direct {
    let pos = Vec3::from(light.position);
    if light.kind == light_kind::POINT {
        let i = Vec3::from(light.intensity);
        return direct_from_point(world, p, normal, pos, zs, &|_| i);
    }
    let (eu, ev) = (Vec3::from(light.edge_u), Vec3::from(light.edge_v));
    let nl = eu.cross(ev);
    let area = nl.length();
    let nl = nl / area;
    let grid = 8;
    let da = area / (grid * grid) as f32;
    let radiance = Vec3::from(light.intensity);
    let mut sum = Direct::default();
    for i in 0..grid {
        for k in 0..grid {
            let q =
                pos + eu * ((i as f32 + 0.5) / grid as f32) + ev * ((k as f32 + 0.5) / grid as f32);
            // A patch of a one-sided Lambertian emitter: I(w) = L · cos · dA on its front side.
            let intensity = |w: Vec3| radiance * nl.dot(w).max(0.0) * da;
            let d = direct_from_point(world, p, normal, q, zs, &intensity);
            sum.straight += d.straight;
            sum.exact += d.exact;
        }
    }
    sum
}

/// Straight-line shadow rays against the exact refracted connection over the wetted bottom of
/// the shipped clear-liquid scenes (mug_cola left out: its bottom gets < e⁻²⁵ of the light): per light, over points that both models light, the mean and
/// largest relative error of the direct irradiance; the fraction of points lit by only one of
/// them (the straight line's shadow of the mug wall falls elsewhere); and the error of the
/// irradiance summed over the bottom.
#[test]
fn straight_shadow_rays_against_the_refracted_connection_on_the_shipped_scenes() {
    let root = common::root();
    for name in [
        "mug_water.toml",
        "kinect_mug_water.toml",
        "gltf_mug_water.toml",
        "mug_olive_oil.toml",
    ] {
        let scene = common::load(&root.join("scenes").join(name), 16, 12, 1);
        let world = &scene.world;
        let zs = scene.fill.surface_z_m;
        let radius = scene.fill.surface_radius_m;
        let points = wetted_points(world, zs, radius, 16);
        for (li, light) in world.lights.iter().enumerate() {
            let (mut both, mut one, mut sum_rel, mut max_rel) = (0usize, 0usize, 0.0f64, 0.0f64);
            let (mut at, mut total_s, mut total_e) = (Vec3::ZERO, 0.0f64, 0.0f64);
            for &(p, normal) in &points {
                let d = direct(world, light, p, normal, zs);
                let (s, e) = (d.straight.y as f64, d.exact.y as f64);
                total_s += s;
                total_e += e;
                if s > 0.0 && e > 0.0 {
                    both += 1;
                    let rel = (s / e - 1.0).abs();
                    sum_rel += rel;
                    if rel > max_rel {
                        max_rel = rel;
                        at = p;
                    }
                } else if s > 0.0 || e > 0.0 {
                    one += 1;
                }
            }
            eprintln!(
                "{name} light {li} (n {:.4}, surface {:.4} m, {} points): lit by both {both}: mean |err| {:.4}, max {:.4} at ({:.4}, {:.4}, {:.4}); lit by one only {:.4}; bottom total {:.4}",
                world.ior(MEDIUM_LIQUID, Band::Rgb),
                zs,
                points.len(),
                sum_rel / both.max(1) as f64,
                max_rel,
                at.x,
                at.y,
                at.z,
                one as f64 / points.len() as f64,
                total_s / total_e - 1.0
            );
        }
    }
}

/// Half the side of the test pool, metres (f32 keeps hits on its 40 m triangles within
/// ~2.4e-6 m, under the 1e-5 m ray offset).
const POOL_HALF_WIDTH_M: f32 = 20.0;

/// A horizontal square of half-width `half_m` at height `z`, normal +z.
fn square(z: f32, half_m: f32, label: Label) -> Mesh {
    let h = half_m;
    Mesh {
        positions: vec![
            Vec3::new(-h, -h, z),
            Vec3::new(h, -h, z),
            Vec3::new(h, h, z),
            Vec3::new(-h, h, z),
        ],
        normals: vec![Vec3::Z; 4],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        labels: vec![label; 2],
    }
}

/// A wide pool: a Lambertian bottom (albedo `albedo`) at z = 0 under a flat clear layer of index
/// `n` (no absorption) whose surface is at `zs`, 40 m across: an environment ray totally
/// reflected at the surface meets the bottom unless it leaves at > 89.7° from the vertical
/// (< 10⁻⁴ of the cosine-weighted directions; 4 m across let 0.3 % escape past the edge);
/// `lights` and a uniform sky of radiance `sky`.
fn pool(n: f32, zs: f32, albedo: f32, lights: Vec<GpuLight>, sky: f32) -> World {
    let bottom = square(0.0, POOL_HALF_WIDTH_M, Label::InnerBottom);
    let surface = square(zs, POOL_HALF_WIDTH_M, Label::LiquidSurface);
    let diffuse = GpuMaterial {
        kind: material_kind::DIFFUSE,
        roughness: 1.0,
        coat_ior: 1.0,
        albedo_rgb: [albedo; 3],
        albedo_ir: albedo,
        albedo2_rgb: [albedo; 3],
        albedo2_ir: albedo,
        ..Default::default()
    };
    let interface = GpuMaterial {
        kind: material_kind::INTERFACE,
        roughness: rgb::LIQUID_SURFACE_ROUGHNESS,
        coat_ior: 1.0,
        ..Default::default()
    };
    let air = GpuMedium {
        n_rgb: 1.0,
        n_ir: 1.0,
        ..Default::default()
    };
    let liquid = GpuMedium {
        n_rgb: n,
        n_ir: n,
        ..Default::default()
    };
    World::build(
        &[
            // The bottom faces up into the liquid; the surface has air above, liquid below.
            WorldPart::uniform(&bottom, 0, MEDIUM_LIQUID, 0),
            WorldPart::uniform(&surface, 1, 0, MEDIUM_LIQUID),
        ],
        vec![diffuse, interface],
        vec![air, liquid],
        lights,
        [sky, sky, sky, 0.0],
    )
}

fn point_light(position: Vec3, intensity: f32) -> GpuLight {
    GpuLight {
        kind: light_kind::POINT,
        samples: 1,
        position: position.to_array(),
        intensity: [intensity; 3],
        ..Default::default()
    }
}

fn settings(spp: u32) -> RgbSettings {
    RgbSettings {
        spp,
        seed: 7,
        max_bounces: 8,
        exposure: 1.0,
        noise_read_std: 0.0,
        noise_shot_gain: 0.0,
    }
}

/// Radiance of one camera ray, sample `index` of `count`.
fn sample(
    world: &World,
    surface: Option<&FreeSurface>,
    origin: Vec3,
    dir: Vec3,
    index: u32,
    count: u32,
) -> Vec3 {
    let mut rng = SampleRng::new(7, 0, 0, index);
    let mut rays = 0;
    rgb::radiance(
        world,
        surface,
        origin,
        dir,
        &settings(count),
        Stratum { index, count },
        &mut rng,
        &mut rays,
    )
}

#[test]
fn a_bottom_under_water_lit_by_a_point_light_reads_the_ray_tube_irradiance_over_n_squared() {
    // Point light b = 0.6 m above water (n = 1.333), bottom a = 0.05 m below the surface, albedo
    // 0.5, no sky; camera rays straight down onto P at 0–0.6 m from the light's foot (incidence
    // 0–45° in air). Closed form: L = T(0) · (1/n²) · ρ/π · I · T(θ_air) · J with J from the
    // bisection oracle (photon-checked above), on axis J = 1/(b + a/n)². The camera ray's
    // reflected branch sees the black sky. Deterministic (no random choice on this path): the
    // bound covers f32 rounding and the 1e-5 m ray offsets (≲ 3e-5 relative).
    let (n, zs, b, rho, intensity) = (1.333f32, 0.05f32, 0.6f32, 0.5f32, 2.0f32);
    let light = Vec3::new(0.0, 0.0, zs + b);
    let world = pool(n, zs, rho, vec![point_light(light, intensity)], 0.0);
    let surface = FreeSurface::Flat { z_m: zs };
    let t0 = 1.0 - fresnel_textbook(1.0, 1.0, n as f64);
    for r in [0.0f32, 0.05, 0.2, 0.4, 0.6] {
        let p = Vec3::new(r, 0.3 * r, 0.0);
        let origin = p + Vec3::Z * 0.4;
        let got = sample(&world, Some(&surface), origin, -Vec3::Z, 0, 1).y as f64;
        let path = flat_path(
            light.as_dvec3(),
            p.as_dvec3(),
            DVec3::Z,
            zs as f64,
            n as f64,
        );
        if r == 0.0 {
            let paraxial = 1.0 / (b as f64 + zs as f64 / n as f64).powi(2);
            assert!(
                (path.j / paraxial - 1.0).abs() < 1e-6,
                "on-axis J {}",
                path.j
            );
        }
        let t_air = 1.0 - fresnel_textbook(path.cos_air, 1.0, n as f64);
        let expected = t0 / (n as f64).powi(2) * rho as f64 / std::f64::consts::PI
            * intensity as f64
            * t_air
            * path.j;
        // The straight shadow ray (rgb::render without the surface) for comparison: cos/d², Fresnel at its angle.
        let straight = sample(&world, None, origin, -Vec3::Z, 0, 1).y as f64;
        eprintln!(
            "r {r:.2} m: {got:.6e} vs closed form {expected:.6e} (ratio {:.6}); straight shadow ray {:.4}",
            got / expected,
            straight / expected
        );
        assert!(
            (got / expected - 1.0).abs() < 1e-4,
            "r {r}: {got} vs {expected}"
        );
    }
}

#[test]
fn a_bottom_under_water_lit_by_an_area_light_reads_the_refracted_irradiance() {
    // A 0.2 m square softbox 0.5 m above water (n = 1.333), 0.25 m off to the side and facing
    // the pool's centre, radiance 3; bottom 0.05 m down, albedo 0.5, no sky. Oracle: the
    // softbox on a 48 × 48 grid of patches, each a point source of intensity L · cos · dA
    // towards its refraction point, through the bisection path: E = Σ L cos dA T J. The renderer
    // samples the softbox 4 times per camera sample (stratified); bound: 4 standard errors of the
    // mean of 2048 samples plus the oracle's midpoint-rule error (< 1e-3 relative).
    let (n, zs, rho, radiance) = (1.333f32, 0.05f32, 0.5f32, 3.0f32);
    let centre = Vec3::new(0.25, 0.0, zs + 0.5);
    let nl = (Vec3::ZERO - centre).normalize();
    let eu = nl.cross(Vec3::Y).normalize() * 0.2;
    let ev = nl.cross(eu).normalize() * 0.2;
    let ev = if eu.cross(ev).dot(nl) > 0.0 { ev } else { -ev };
    let light = GpuLight {
        kind: light_kind::RECT,
        samples: 4,
        position: (centre - 0.5 * eu - 0.5 * ev).to_array(),
        intensity: [radiance; 3],
        edge_u: eu.to_array(),
        edge_v: ev.to_array(),
        ..Default::default()
    };
    let world = pool(n, zs, rho, vec![light], 0.0);
    let surface = FreeSurface::Flat { z_m: zs };
    let t0 = 1.0 - fresnel_textbook(1.0, 1.0, n as f64);
    for p in [Vec3::ZERO, Vec3::new(0.12, -0.05, 0.0)] {
        let grid = 48;
        let da = (eu.length() * ev.length()) as f64 / (grid * grid) as f64;
        let mut e = 0.0f64;
        for i in 0..grid {
            for k in 0..grid {
                let q = (Vec3::from(light.position)
                    + eu * ((i as f32 + 0.5) / grid as f32)
                    + ev * ((k as f32 + 0.5) / grid as f32))
                    .as_dvec3();
                let path = flat_path(q, p.as_dvec3(), DVec3::Z, zs as f64, n as f64);
                let cos_light = nl.as_dvec3().dot((path.x - q).normalize()).max(0.0);
                let t = 1.0 - fresnel_textbook(path.cos_air, 1.0, n as f64);
                e += radiance as f64 * cos_light * da * t * path.j;
            }
        }
        let expected = t0 / (n as f64).powi(2) * rho as f64 / std::f64::consts::PI * e;
        let origin = p + Vec3::Z * 0.4;
        let count = 2048;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for i in 0..count {
            let v = sample(&world, Some(&surface), origin, -Vec3::Z, i, count).y as f64;
            sum += v;
            sum2 += v * v;
        }
        let mean = sum / count as f64;
        let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
        eprintln!(
            "P {p}: pixel {mean:.6} ± {sigma:.6} vs oracle {expected:.6} (ratio {:.5})",
            mean / expected
        );
        assert!(
            (mean - expected).abs() <= 4.0 * sigma + 1e-3 * expected,
            "P {p}: {mean} vs {expected}"
        );
    }
}

/// Hemispherical (cosine-weighted) Fresnel reflectance from air into index `n`, by the midpoint
/// rule: R̄ = ∫₀¹ R(μ) 2μ dμ.
fn hemispherical_reflectance(n: f64) -> f64 {
    let steps = 100_000;
    (0..steps)
        .map(|i| {
            let mu = (i as f64 + 0.5) / steps as f64;
            fresnel_textbook(mu, 1.0, n) * 2.0 * mu / steps as f64
        })
        .sum()
}

#[test]
fn a_bottom_under_water_in_a_uniform_sky_sees_the_snell_window() {
    // Uniform sky L = 1, no lights, bottom 0.05 m under water (n = 1.333) and under oil
    // (n = 1.47), albedo 0.6, camera ray straight down. Exact: the sky's light in the liquid fills
    // the Snell window with radiance n² L T; by étendue (n² cos θ dω conserved) the bottom's
    // irradiance is E = π L (1 − R̄), R̄ the hemispherical reflectance seen from air (0.066 for
    // water), so the pixel reads R(0) · L (the camera ray's reflection off the surface)
    // + T(0) · ρ L (1 − R̄) / n². The renderer's straight cosine-weighted ray from the bottom
    // gives E/n² (TIR beyond the critical angle), and no n² factor is applied to it: exact in
    // expectation. Bound: 4 standard errors of the mean of 16384 samples (taken as independent;
    // stratification only narrows it).
    for n in [1.333f32, 1.47] {
        let (zs, rho) = (0.05f32, 0.6f32);
        let world = pool(n, zs, rho, vec![], 1.0);
        let surface = FreeSurface::Flat { z_m: zs };
        let origin = Vec3::new(0.01, 0.02, zs + 0.3);
        let count = 16384;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for i in 0..count {
            let v = sample(&world, Some(&surface), origin, -Vec3::Z, i, count).y as f64;
            sum += v;
            sum2 += v * v;
        }
        let mean = sum / count as f64;
        let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
        let r0 = fresnel_textbook(1.0, 1.0, n as f64);
        let r_hemi = hemispherical_reflectance(n as f64);
        let expected = r0 + (1.0 - r0) * rho as f64 * (1.0 - r_hemi) / (n as f64).powi(2);
        eprintln!(
            "n {n}: R̄ {r_hemi:.5}, pixel {mean:.5} ± {sigma:.5} vs Snell window {expected:.5} (ratio {:.4})",
            mean / expected
        );
        assert!(
            (mean - expected).abs() <= 4.0 * sigma,
            "n {n}: {mean} vs {expected} (σ {sigma})"
        );
    }
    // The textbook figure for water: R̄ = 0.066.
    assert!((hemispherical_reflectance(1.333) - 0.066).abs() < 0.001);
}

#[test]
fn a_bottom_under_water_sees_the_sky_through_a_hole_along_refracted_rays() {
    // The pool of the Snell-window test under an opaque plate H = 0.04 m above the surface with a
    // round hole of radius R = 0.04 m (512 facets), bottom a = 0.05 m down (n = 1.333). From the
    // bottom's centre the sky shows along the refracted rays with a tan θ_w + H tan θ_a < R, i.e.
    // θ_w < θ* ≈ 20.5° (a straight ray would see it out to atan(R / (a + H)) ≈ 24°, 35 % more
    // light). Closed form: pixel = R(0) L + T(0) ρ L ∫₀^θ* T(θ) sin 2θ dθ (the camera's 1/n² and
    // the étendue's n² cancel). Bound: 4 standard errors of 16384 samples.
    let (n, zs, rho, a, h, r) = (1.333f64, 0.05f32, 0.6f32, 0.05f64, 0.04f64, 0.04f64);
    let mut plate = Mesh {
        positions: vec![],
        normals: vec![],
        triangles: vec![],
        labels: vec![],
    };
    let facets = 512;
    let z_plate = zs + h as f32;
    for i in 0..facets {
        let phi = std::f32::consts::TAU * i as f32 / facets as f32;
        let (c, s) = (phi.cos(), phi.sin());
        plate
            .positions
            .push(Vec3::new(r as f32 * c, r as f32 * s, z_plate));
        plate.positions.push(Vec3::new(30.0 * c, 30.0 * s, z_plate));
    }
    plate.normals = vec![Vec3::Z; plate.positions.len()];
    for i in 0..facets as u32 {
        let j = (i + 1) % facets as u32;
        let (a0, b0, a1, b1) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
        plate.triangles.push([a0, b0, b1]);
        plate.triangles.push([a0, b1, a1]);
    }
    plate.labels = vec![Label::Table; plate.triangles.len()];
    let base = pool(n as f32, zs, rho, vec![], 1.0);
    let bottom = square(0.0, POOL_HALF_WIDTH_M, Label::InnerBottom);
    let surface_mesh = square(zs, POOL_HALF_WIDTH_M, Label::LiquidSurface);
    let world = World::build(
        &[
            WorldPart::uniform(&bottom, 0, MEDIUM_LIQUID, 0),
            WorldPart::uniform(&surface_mesh, 1, 0, MEDIUM_LIQUID),
            WorldPart::uniform(&plate, 0, 0, 0),
        ],
        base.materials.clone(),
        base.media.clone(),
        vec![],
        [1.0, 1.0, 1.0, 0.0],
    );
    // θ* by bisection on a tan θ_w + H tan θ_a = R.
    let reach = |t: f64| a * t.tan() + h * (n * t.sin()).asin().tan() - r;
    let (mut lo, mut hi) = (0.0f64, (1.0 / n).asin());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if reach(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let theta = 0.5 * (lo + hi);
    let steps = 100_000;
    let window: f64 = (0..steps)
        .map(|i| {
            let t = theta * (i as f64 + 0.5) / steps as f64;
            (1.0 - fresnel_textbook(t.cos(), n, 1.0)) * (2.0 * t).sin() * theta / steps as f64
        })
        .sum();
    let r0 = fresnel_textbook(1.0, 1.0, n);
    let expected = r0 + (1.0 - r0) * rho as f64 * window;
    let surface = FreeSurface::Flat { z_m: zs };
    let origin = Vec3::new(0.0, 0.0, zs + 0.3);
    let count = 16384;
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for i in 0..count {
        let v = sample(&world, Some(&surface), origin, -Vec3::Z, i, count).y as f64;
        sum += v;
        sum2 += v * v;
    }
    let mean = sum / count as f64;
    let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
    eprintln!(
        "θ* {:.3}°: pixel {mean:.5} ± {sigma:.5} vs closed form {expected:.5} (ratio {:.4})",
        theta.to_degrees(),
        mean / expected
    );
    assert!(
        (mean - expected).abs() <= 4.0 * sigma,
        "{mean} vs {expected}"
    );
}

/// Points on the wetted bottom and wall of a scene: a grid of vertical rays from just under the
/// free surface, (point, normal facing the liquid).
fn wetted_points(world: &World, zs: f32, radius: f32, steps: i32) -> Vec<(Vec3, Vec3)> {
    let mut points = Vec::new();
    for i in -steps..=steps {
        for k in -steps..=steps {
            let xy = glam::Vec2::new(i as f32, k as f32) * (radius / steps as f32);
            let o = Vec3::new(xy.x, xy.y, zs - 1e-4);
            if let Some(hit) = world.intersect(o, -Vec3::Z, 1.0) {
                let label = world.label(hit.prim);
                if label == Label::InnerBottom || label == Label::InnerWall {
                    points.push((hit.point, hit.normal));
                }
            }
        }
    }
    points
}

#[test]
fn straight_environment_rays_against_refracted_ones_in_the_shipped_mugs() {
    // Why the environment ray from the liquid is bent: the straight ray (the old model) sees the
    // sky where the bent one meets the wall above the liquid. For each point of the wetted
    // bottom and wall, 32 × 32 stratified cosine-weighted directions (the renderer's sampling),
    // each followed straight (World::transmittance_to_infinity, as the renderer does) and bent
    // (to the free surface, Snell into the air, then to infinity); both carry the same Fresnel
    // and absorption, so their ratio is the visibility error alone. Deterministic.
    let root = common::root();
    for name in [
        "mug_water.toml",
        "kinect_mug_water.toml",
        "mug_olive_oil.toml",
    ] {
        let scene = common::load(&root.join("scenes").join(name), 16, 12, 1);
        let world = &scene.world;
        let (zs, radius) = (scene.fill.surface_z_m, scene.fill.surface_radius_m);
        let n = world.ior(MEDIUM_LIQUID, Band::Rgb);
        let points = wetted_points(world, zs, radius, 10);
        let (mut sum_s, mut sum_b, mut max_rel, mut sum_rel) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for &(p, normal) in &points {
            let start = p + normal * 1e-5;
            let (mut straight, mut bent) = (0.0f64, 0.0f64);
            let m = 32;
            for i in 0..m * m {
                let (u1, u2) = (
                    ((i % m) as f32 + 0.5) / m as f32,
                    ((i / m) as f32 + 0.5) / m as f32,
                );
                let w = rgb::cosine_sample(normal, u1, u2);
                straight += world.transmittance_to_infinity(start, w, Band::Rgb).x as f64;
                let Some(hit) = world.intersect(start, w, 1.0) else {
                    continue;
                };
                if world.label(hit.prim) != Label::LiquidSurface {
                    continue;
                }
                let Some(out) = liquidsim::optics::refract(w, hit.normal, n) else {
                    continue; // total internal reflection
                };
                let f = fresnel_dielectric(-w.dot(hit.normal), n);
                let absorb = world.absorb(MEDIUM_LIQUID, hit.t, Band::Rgb).x;
                let air = world
                    .transmittance_to_infinity(hit.point - hit.normal * 1e-5, out, Band::Rgb)
                    .x;
                bent += ((1.0 - f) * absorb * air) as f64;
            }
            sum_s += straight;
            sum_b += bent;
            if bent > 0.0 {
                let rel = (straight / bent - 1.0).abs();
                sum_rel += rel;
                max_rel = max_rel.max(rel);
            }
        }
        let total = sum_s / sum_b - 1.0;
        eprintln!(
            "{name}: {} points, environment irradiance straight/bent − 1: summed {total:.4}, mean |err| {:.4}, max {max_rel:.4}",
            points.len(),
            sum_rel / points.len() as f64
        );
        // The bent ray leaves the surface flatter (θ_air > θ_liquid), so the wall above the
        // liquid hides more of the sky from it: the straight ray must over-count, and does so
        // well beyond the few percent a straight approximation could stand for.
        assert!(total > 0.1, "{name}: {total}");
    }
}

/// FNV-1a of an 8-bit image.
fn image_hash(rgb: &[[u8; 3]]) -> u64 {
    rgb.iter()
        .flatten()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
}

#[test]
fn a_dry_mug_renders_bit_identically_to_the_code_before_the_n2_law() {
    // The mug of mug_water.toml emptied, 64 × 48 at 4 spp: every shaded point is in air, so the
    // index ratio is 1 and never multiplied, and no shadow ray meets a liquid. The hash is of the
    // image rendered by the code before issue 24 (commit 75e3309) on this machine's libm; with
    // and without the surface argument alike.
    let root = common::root();
    let text = common::edit(
        &std::fs::read_to_string(root.join("scenes/mug_water.toml")).unwrap(),
        "fill_fraction = 0.75",
        "fill_height_m = 0.0",
    );
    let scene = common::load_text(&text, 64, 48, 4);
    assert!(scene.surface.is_none());
    let frame = rgb::render(
        &liquidsim::sensor::SceneFrame {
            surface: None,
            ..scene.rest_frame()
        },
        &scene.camera,
        &scene.rgb,
        &RayCounter::default(),
        &|| {},
    );
    assert_eq!(image_hash(&frame.rgb), 0x8682_db87_f17a_55cd);
}

#[test]
fn table_pixels_of_a_wet_mug_are_unchanged_by_the_refracted_connection() {
    // mug_water at 64 × 48, 4 spp, rendered with straight shadow rays and with the refracted
    // connection: only pixels whose path shades a point in the liquid may differ, and those
    // must (the mug's wetted bottom is in view).
    let root = common::root();
    let scene = common::load(&root.join("scenes/mug_water.toml"), 64, 48, 4);
    let straight = rgb::render(
        &liquidsim::sensor::SceneFrame {
            surface: None,
            ..scene.rest_frame()
        },
        &scene.camera,
        &scene.rgb,
        &RayCounter::default(),
        &|| {},
    );
    let through = rgb::render(
        &scene.rest_frame(),
        &scene.camera,
        &scene.rgb,
        &RayCounter::default(),
        &|| {},
    );
    let (mut table_equal, mut table, mut surface_differ, mut surface) = (0, 0, 0, 0);
    for (i, label) in straight.labels.iter().enumerate() {
        let same = straight.rgb[i] == through.rgb[i];
        if *label == Label::Table as u8 || *label == Label::Background as u8 {
            table += 1;
            table_equal += same as usize;
        } else if *label == Label::LiquidSurface as u8 {
            surface += 1;
            surface_differ += (!same) as usize;
        }
    }
    eprintln!("table/background {table_equal} of {table} equal; liquid surface pixels {surface_differ} of {surface} differ");
    assert_eq!(table_equal, table);
    assert!(surface > 20 && surface_differ * 2 > surface);
}

#[test]
fn the_refracted_connection_follows_a_sloshing_surface_continuously() {
    // mug_water with its surface tilted by the m = 1 sloshing mode (a linear profile, 0.2 mm and
    // 3 mm high at the wall) against the flat surface, rendered with the refracted connection:
    // the light must still reach the wetted bottom through the heightfield (Newton on the waves,
    // the mesh within 0.1 mm of it) and change continuously, so the mean of the pixels that see
    // the liquid moves by less than 1 % at 0.2 mm and stays within 10 % at 3 mm (a 4° tilt
    // moves the wall's shadow), and no such pixel that the flat surface lights goes black.
    // No sky: the liquid pixels read direct light alone, so a failed connection would show.
    let text = std::fs::read_to_string(common::root().join("scenes/mug_water.toml")).unwrap()
        + "\n[environment]\nradiance_rgb = [0.0, 0.0, 0.0]\n";
    let flat = common::load_text(&text, 96, 72, 4);
    let render = |scene: &liquidsim::scene::Scene| {
        rgb::render(
            &scene.rest_frame(),
            &scene.camera,
            &scene.rgb,
            &RayCounter::default(),
            &|| {},
        )
    };
    let reference = render(&flat);
    let liquid: Vec<usize> = (0..reference.labels.len())
        .filter(|&i| reference.labels[i] == Label::LiquidSurface as u8)
        .collect();
    let mean = |f: &liquidsim::sensor::Frame| {
        liquid
            .iter()
            .map(|&i| f.rgb[i].iter().map(|&c| c as f64).sum::<f64>())
            .sum::<f64>()
            / liquid.len() as f64
    };
    for (wall_mm, bound) in [(0.2f64, 0.01f64), (3.0, 0.10)] {
        let scene = common::load_text(&text, 96, 72, 4);
        let (z, radius) = (scene.fill.surface_z_m, scene.fill.surface_radius_m as f64);
        let amplitude = move |r: f64| 1e-3 * wall_mm * r / radius;
        let waves = liquidsim::geometry::free_surface::RadialWaves::from_profile(
            amplitude,
            (radius * 1.05) as f32,
            0.5,
            512,
        );
        let scene = scene
            .with_surface(FreeSurface::Waves {
                z_m: z,
                waves: std::sync::Arc::new(waves),
            })
            .unwrap();
        let frame = render(&scene);
        let dark = liquid
            .iter()
            .filter(|&&i| {
                frame.labels[i] == Label::LiquidSurface as u8
                    && frame.rgb[i] == [0, 0, 0]
                    && reference.rgb[i] != [0, 0, 0]
            })
            .count();
        let change = mean(&frame) / mean(&reference) - 1.0;
        eprintln!(
            "slosh {wall_mm} mm: mean of {} liquid pixels moves {change:+.4}, {dark} go black",
            liquid.len()
        );
        assert!(change.abs() < bound, "{wall_mm} mm: {change}");
        assert_eq!(dark, 0);
    }
}
