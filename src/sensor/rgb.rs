//! The RGB camera: a pinhole that integrates radiance over each pixel with stratified samples.
//!
//! Light transport, per camera path: specular chains through clear interfaces (Fresnel-weighted
//! choice of reflection or refraction, Beer–Lambert absorption in the liquid) up to
//! `max_bounces`; at the first diffuse or glazed surface, direct light from every light with shadow
//! rays, an environment term by one cosine-weighted ray, and a Fresnel-chosen mirror reflection
//! off glazes and opaque liquid surfaces. Lights are not seen directly. The output is 8-bit sRGB
//! with optional Poisson–Gaussian sensor noise.
//!
//! Radiometry through a clear liquid (docs/radiometry.md §6): L/n² is invariant along a
//! ray, so light shaded at a point in a medium of index n₁ reaches a camera in a medium of index
//! n₀ times (n₀/n₁)² besides Fresnel and absorption. Direct light reaches a point under the free
//! surface along the refracted path when [`render`] is given the surface (as the GPU kernel
//! is): Fermat's refraction point, the Fresnel transmittance at its true incidence and the ray
//! tube's section ([`ray_tube_section`]) in place of d². Without it shadow rays run straight,
//! attenuated but not bent. The environment ray from a point in the
//! liquid is refracted out along the mesh in both, and carries no index factor: its (n₁/n_far)²
//! of étendue cancels the camera's (n₀/n₁)².

use super::camera::PinholeCamera;
use super::connection::{ray_tube_section, refraction_point};
use super::Frame;
use crate::geometry::{FreeSurface, Label};
use crate::gpu_types::{light_kind, material_kind, MEDIUM_LIQUID};
use crate::optics::{fresnel_dielectric, reflect};
use crate::rng::{stream, SampleRng};
use crate::trace::cpu::{scatter_interface, Band, Hit, RAY_EPSILON_M};
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;
use std::f32::consts::{FRAC_1_PI, PI, TAU};
use std::sync::atomic::{AtomicU64, Ordering};

/// Roughness of a liquid's free surface for highlights of lights (a calm surface is near mirror).
pub const LIQUID_SURFACE_ROUGHNESS: f32 = 0.03;

/// Sampling and sensor settings of an RGB render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RgbSettings {
    /// Samples per pixel (≥ 1), stratified over the pixel.
    pub spp: u32,
    /// Seed of every random number.
    pub seed: u32,
    /// Longest chain of specular bounces per path.
    pub max_bounces: u32,
    /// Linear scale from radiance to sensor value.
    pub exposure: f32,
    /// Read noise, σ in linear [0, 1] units.
    pub noise_read_std: f32,
    /// Shot noise variance per unit of linear signal.
    pub noise_shot_gain: f32,
}

/// Counts ray queries (closest hits and shadow segments) for throughput figures.
#[derive(Default)]
pub struct RayCounter(AtomicU64);

impl RayCounter {
    /// Adds `n` rays.
    pub fn add(&self, n: u64) {
        self.0.fetch_add(n, Ordering::Relaxed);
    }
    /// Rays counted so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// One finished image row: colour, ground-truth depth, labels.
type Row = (Vec<[u8; 3]>, Vec<f32>, Vec<u8>);

/// Renders the RGB image and its ground truth (first-surface depth and labels at pixel centres).
/// With the liquid's free `surface`, direct light reaches points under it along the refracted
/// path (specular connection); without one (a dry scene, or to compare), along straight shadow
/// rays. `on_row` is called once per finished row (for progress bars). The scene's `frame` (its
/// world, surface and index: the noise key) is the one rendered.
pub fn render(
    frame: &super::SceneFrame,
    camera: &PinholeCamera,
    settings: &RgbSettings,
    rays: &RayCounter,
    on_row: &(dyn Fn() + Sync),
) -> Frame {
    let (world, surface) = (frame.world, frame.surface);
    let k = camera.intrinsics;
    let (w, h) = (k.width as usize, k.height as usize);
    let rows: Vec<Row> = (0..h)
        .into_par_iter()
        .map(|v| {
            let mut local_rays = 0u64;
            let mut rgb = Vec::with_capacity(w);
            let mut depth = Vec::with_capacity(w);
            let mut labels = Vec::with_capacity(w);
            for u in 0..w {
                let pixel = (v * w + u) as u32;
                let mut sum = Vec3::ZERO;
                for s in 0..settings.spp {
                    let mut rng = SampleRng::new(settings.seed, frame.index, pixel, s);
                    let (du, dv) = stratified(s, settings.spp, &mut rng);
                    let dir = camera.ray_direction(u as f32 - 0.5 + du, v as f32 - 0.5 + dv);
                    let stratum = Stratum {
                        index: s,
                        count: settings.spp,
                    };
                    sum += radiance(
                        world,
                        surface,
                        camera.position,
                        dir,
                        settings,
                        stratum,
                        &mut rng,
                        &mut local_rays,
                    );
                }
                let linear = sum / settings.spp as f32 * settings.exposure;
                rgb.push(encode_pixel(linear, settings, frame.index, pixel));
                let (z, label) = ground_truth(world, camera, u as f32, v as f32);
                local_rays += 1;
                depth.push(z);
                labels.push(label);
            }
            rays.add(local_rays);
            on_row();
            (rgb, depth, labels)
        })
        .collect();
    let mut frame = Frame::new(k.width, k.height);
    for (rgb, depth, labels) in rows {
        frame.rgb.extend(rgb);
        frame.depth_gt.extend(depth);
        frame.labels.extend(labels);
    }
    frame
}

/// First-surface z-depth (metres along the optical axis, 0 for none) and label at pixel (u, v).
pub fn ground_truth(world: &World, camera: &PinholeCamera, u: f32, v: f32) -> (f32, u8) {
    let dir = camera.ray_direction(u, v);
    match world.intersect(camera.position, dir, f32::INFINITY) {
        Some(hit) => (
            hit.t * dir.dot(camera.forward()),
            world.tri_info[hit.prim].label as u8,
        ),
        None => (0.0, 0),
    }
}

/// Sub-pixel offset in [0, 1)² of sample `s` of `n`: one jittered sample in each cell of an
/// `a × b = n` grid (`a` the largest divisor of `n` not above √n), so every cell is visited
/// exactly once and the estimate stays unbiased for any `n`.
pub fn stratified(s: u32, n: u32, rng: &mut SampleRng) -> (f32, f32) {
    let (nx, ny) = grid(n);
    let (cx, cy) = (s % nx, (s / nx) % ny);
    (
        (cx as f32 + rng.next_f32()) / nx as f32,
        (cy as f32 + rng.next_f32()) / ny as f32,
    )
}

/// The most nearly square factorisation `nx × ny = n`, `nx ≤ ny`.
pub fn grid(n: u32) -> (u32, u32) {
    // Every camera sample asks (for its sub-pixel cell and its environment cell): the small
    // counts come from a table, the same numbers without the square root and the divisor search.
    if let Some(&g) = GRIDS.get(n as usize) {
        return g;
    }
    grid_searched(n)
}

/// [`grid`] of every count below 4096 (`GRIDS[0]` is `grid(1)`, as `grid` takes 0 for 1).
static GRIDS: [(u32, u32); 4096] = grids();

const fn grids() -> [(u32, u32); 4096] {
    let mut table = [(1, 1); 4096];
    let mut n = 1;
    while n < 4096 {
        // The largest divisor of n not above √n (n < 4096: the integer square root is exact
        // where f32's is, so this equals `grid_searched`).
        let mut d = 1;
        let mut k = 1;
        while k * k <= n {
            if n % k == 0 {
                d = k;
            }
            k += 1;
        }
        table[n as usize] = (d, n / d);
        n += 1;
    }
    table
}

/// [`grid`] by search: the largest divisor of `n` not above √n.
fn grid_searched(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let nx = (1..=(n as f32).sqrt() as u32)
        .rev()
        .find(|d| n.is_multiple_of(*d))
        .unwrap_or(1);
    (nx, n / nx)
}

/// Which of a pixel's samples this is: shading decisions (environment direction, area-light
/// points) are stratified across the pixel's samples as well as the sub-pixel position.
#[derive(Clone, Copy, Debug)]
pub struct Stratum {
    /// Sample index in `0..count`.
    pub index: u32,
    /// Samples per pixel.
    pub count: u32,
}

impl Stratum {
    /// Cell `k` of `per_sample` cells of this sample, as a permuted index over all
    /// `count · per_sample` cells (multiplication by a prime coprime to the total decorrelates
    /// the shading strata from the sub-pixel strata), jittered into [0, 1)².
    fn cell(&self, k: u32, per_sample: u32, prime: u32, rng: &mut SampleRng) -> (f32, f32) {
        let total = self.count * per_sample;
        let p = [prime, 31, 37, 41, 43]
            .into_iter()
            .find(|p| !total.is_multiple_of(*p))
            .unwrap_or(1);
        let i = ((self.index * per_sample + k) as u64 * p as u64 % total as u64) as u32;
        stratified(i, total, rng)
    }
}

/// A pending branch of a camera path (the reflected part at a clear interface).
#[derive(Clone, Copy)]
struct Branch {
    origin: Vec3,
    dir: Vec3,
    throughput: Vec3,
    bounces: u32,
}

/// Reflected branches kept per camera sample; beyond this, interfaces choose stochastically.
pub(crate) const MAX_BRANCHES: usize = 8;

/// Pending branches, stored inline (no allocation, no initialisation of unused slots).
type Branches = smallvec::SmallVec<[Branch; MAX_BRANCHES]>;

/// Radiance arriving at `origin` from direction `-dir`, linear RGB. With `surface`, direct light
/// reaches points under the liquid's free surface along the refracted path.
///
/// At clear interfaces the path splits: the refracted part goes on and the reflected part
/// (Fresnel weight) is traced as its own branch, so calm liquid surfaces show no speckle.
#[allow(clippy::too_many_arguments)]
pub fn radiance(
    world: &World,
    surface: Option<&FreeSurface>,
    origin: Vec3,
    dir: Vec3,
    settings: &RgbSettings,
    stratum: Stratum,
    rng: &mut SampleRng,
    rays: &mut u64,
) -> Vec3 {
    let mut stack = Branches::new();
    stack.push(Branch {
        origin,
        dir,
        throughput: Vec3::ONE,
        bounces: 0,
    });
    let mut radiance = Vec3::ZERO;
    // Index of the medium the camera sits in: the one the first ray travels through (every
    // branch starts on that ray's side of the first interface).
    let mut n_camera = None;
    while let Some(b) = stack.pop() {
        radiance += trace_branch(
            world,
            surface,
            b,
            settings,
            stratum,
            rng,
            rays,
            &mut stack,
            &mut n_camera,
        );
    }
    radiance
}

#[allow(clippy::too_many_arguments)]
fn trace_branch(
    world: &World,
    liquid_surface: Option<&FreeSurface>,
    b: Branch,
    settings: &RgbSettings,
    stratum: Stratum,
    rng: &mut SampleRng,
    rays: &mut u64,
    stack: &mut Branches,
    n_camera: &mut Option<f32>,
) -> Vec3 {
    let env = Vec3::new(
        world.environment[0],
        world.environment[1],
        world.environment[2],
    );
    let Branch {
        mut origin,
        mut dir,
        mut throughput,
        bounces,
    } = b;
    let mut radiance = Vec3::ZERO;
    for bounce in bounces..=settings.max_bounces {
        *rays += 1;
        let Some(hit) = world.intersect(origin, dir, f32::INFINITY) else {
            return radiance + throughput * env;
        };
        let medium = hit.incoming_medium(world);
        throughput *= world.absorb(medium, hit.t, Band::Rgb);
        let n_here = world.ior(medium, Band::Rgb);
        let n_camera = *n_camera.get_or_insert(n_here);
        if world.is_clear_interface(&hit, Band::Rgb) {
            let eta = world.ior(hit.incoming_medium(world), Band::Rgb)
                / world.ior(hit.outgoing_medium(world), Band::Rgb);
            let f = fresnel_dielectric(-dir.dot(hit.normal), eta);
            let reflected = Branch {
                origin: hit.point + hit.normal * RAY_EPSILON_M,
                dir: reflect(dir, hit.normal),
                throughput: throughput * f,
                bounces: bounce + 1,
            };
            if f >= 1.0 {
                (origin, dir) = (reflected.origin, reflected.dir); // total internal reflection
                continue;
            }
            if stack.len() < MAX_BRANCHES {
                if reflected.throughput.max_element() >= MIN_THROUGHPUT {
                    stack.push(reflected);
                }
                let s = scatter_interface(world, &hit, dir, Band::Rgb, 1.0);
                throughput *= 1.0 - f;
                (origin, dir) = (s.origin, s.dir);
            } else {
                let s = scatter_interface(world, &hit, dir, Band::Rgb, rng.next_f32());
                (origin, dir) = (s.origin, s.dir);
            }
            continue;
        }
        let surface = Surface::at(world, &hit, dir);
        let wo = -dir;
        let f_view = surface
            .coat_ior
            .map_or(0.0, |n| fresnel_dielectric(surface.ns.dot(wo), 1.0 / n));
        let (mut direct, environment) = shade_diffuse(
            world,
            liquid_surface,
            &hit,
            &surface,
            wo,
            f_view,
            stratum,
            rng,
            rays,
        );
        // L/n² is invariant along the camera path: light shaded in a medium of another index
        // than the camera's reaches it times (n_camera/n_here)² (1/n² out of water into air).
        // Not applied to the environment term, whose straight ray carries (n_here/n_far)² as
        // well (shade_diffuse): the two cancel, the camera and the far field being in air.
        if n_here != n_camera {
            let ratio = n_camera / n_here;
            direct *= ratio * ratio;
        }
        radiance += throughput * (direct + environment);
        // The glossy coat's mirror reflection carries the rest (weight F), traced deterministically:
        // a stochastic choice would speckle glazes at low spp.
        throughput *= f_view;
        if throughput.max_element() < MIN_THROUGHPUT {
            break;
        }
        let mut r = reflect(dir, surface.ns);
        if r.dot(hit.normal) <= 0.0 {
            r = reflect(dir, hit.normal);
        }
        origin = hit.point + hit.normal * RAY_EPSILON_M;
        dir = r;
    }
    radiance
}

/// Paths whose remaining weight falls below this are ended (their contribution is invisible in
/// 8-bit output).
pub(crate) const MIN_THROUGHPUT: f32 = 1e-3;

/// Shading parameters of a non-clear surface at a hit.
struct Surface {
    /// Diffuse albedo, linear RGB.
    albedo: Vec3,
    /// Refractive index of a glossy coat over the diffuse base relative to the medium the ray
    /// arrives through (glaze under water reflects far less than glaze in air), if any.
    coat_ior: Option<f32>,
    /// GGX alpha of the coat.
    roughness: f32,
    /// Shading normal facing the incoming ray.
    ns: Vec3,
}

impl Surface {
    fn at(world: &World, hit: &Hit, dir: Vec3) -> Surface {
        let info = world.tri_info[hit.prim];
        let mat = &world.materials[info.material as usize];
        let ns = hit.shading_normal(world, dir);
        let n_outside = world.ior(hit.incoming_medium(world), Band::Rgb);
        match mat.kind {
            material_kind::INTERFACE => {
                // An opaque liquid: the diffuse medium behind a smooth Fresnel surface.
                let m = &world.media[hit.outgoing_medium(world) as usize];
                Surface {
                    albedo: m.albedo_rgb.into(),
                    coat_ior: Some(m.n_rgb / n_outside),
                    roughness: LIQUID_SURFACE_ROUGHNESS,
                    ns: hit.normal,
                }
            }
            material_kind::COATED => Surface {
                albedo: mat.albedo_rgb.into(),
                coat_ior: Some(mat.coat_ior / n_outside),
                roughness: mat.roughness,
                ns,
            },
            _ => {
                let mut albedo: Vec3 = mat.albedo_rgb.into();
                if mat.checker_size_m > 0.0 {
                    let q = (hit.point / mat.checker_size_m).floor();
                    if (q.x as i64 + q.y as i64).rem_euclid(2) == 1 {
                        albedo = mat.albedo2_rgb.into();
                    }
                }
                Surface {
                    albedo,
                    coat_ior: None,
                    roughness: 1.0,
                    ns,
                }
            }
        }
    }
}

/// Direct light and environment at a diffuse (possibly coated) point, returned apart (radiance
/// leaving the point, linear RGB): the diffuse base seen through the coat (weight 1 − `f_view`)
/// and the coat's glossy highlights of the lights.
///
/// With `liquid_surface` and the point in the liquid, each light point reaches it along the
/// refracted path ([`connected_light`]); otherwise along the straight shadow ray, attenuated by
/// Fresnel and absorption but not bent.
#[allow(clippy::too_many_arguments)]
fn shade_diffuse(
    world: &World,
    liquid_surface: Option<&FreeSurface>,
    hit: &Hit,
    s: &Surface,
    wo: Vec3,
    f_view: f32,
    stratum: Stratum,
    rng: &mut SampleRng,
    rays: &mut u64,
) -> (Vec3, Vec3) {
    let p = hit.point + hit.normal * RAY_EPSILON_M;
    let through = liquid_surface.filter(|_| hit.incoming_medium(world) == MEDIUM_LIQUID);
    let mut l_out = Vec3::ZERO;
    // Radiance leaving towards `wo` for irradiance `e` (W/m², at the surface) arriving from `wi`.
    let brdf_times = |wi: Vec3, cos_l: f32, e: Vec3| {
        let mut f = s.albedo * FRAC_1_PI;
        if let Some(n) = s.coat_ior {
            f *= 1.0 - fresnel_dielectric(cos_l, 1.0 / n);
            f *= 1.0 - f_view;
            f += Vec3::splat(ggx_specular(s.ns, wo, wi, s.roughness, n));
        }
        f * e
    };
    let add_light = |to: Vec3, irradiance_at_normal_incidence: Vec3, rays: &mut u64| {
        let wi = (to - p).normalize();
        let cos_l = s.ns.dot(wi);
        if cos_l <= 0.0 || hit.normal.dot(wi) <= 0.0 {
            return Vec3::ZERO;
        }
        *rays += 1;
        let t = world.transmittance(p, to, Band::Rgb);
        if t == Vec3::ZERO {
            return Vec3::ZERO;
        }
        let e = irradiance_at_normal_incidence * t * cos_l;
        brdf_times(wi, cos_l, e)
    };
    for light in &world.lights {
        match light.kind {
            light_kind::POINT => {
                let pos = Vec3::from(light.position);
                let intensity = Vec3::from(light.intensity);
                if let Some(surface) = through {
                    if let Some(c) = connected_light(world, surface, hit, p, s.ns, pos, rays) {
                        l_out += brdf_times(c.wi, c.cos_l, intensity * c.gain);
                    }
                    continue;
                }
                let d2 = (pos - p).length_squared();
                l_out += add_light(pos, intensity / d2, rays);
            }
            _ => {
                let (eu, ev) = (Vec3::from(light.edge_u), Vec3::from(light.edge_v));
                let nl = eu.cross(ev);
                let area = nl.length();
                let nl = nl / area;
                let n = light.samples.max(1);
                for k in 0..n {
                    let (a, b) = stratum.cell(k, n, 29, rng);
                    let q = Vec3::from(light.position) + a * eu + b * ev;
                    if let Some(surface) = through {
                        // The patch's intensity towards the refraction point: L · cos · dA.
                        if let Some(c) = connected_light(world, surface, hit, p, s.ns, q, rays) {
                            let cos_light = nl.dot(c.dir_from_light);
                            if cos_light > 0.0 {
                                let i = Vec3::from(light.intensity) * cos_light * area / n as f32;
                                l_out += brdf_times(c.wi, c.cos_l, i * c.gain);
                            }
                        }
                        continue;
                    }
                    let d = q - p;
                    let d2 = d.length_squared();
                    let cos_light = -nl.dot(d) / d2.sqrt();
                    if cos_light > 0.0 {
                        let e = Vec3::from(light.intensity) * cos_light * area / (d2 * n as f32);
                        l_out += add_light(q, e, rays);
                    }
                }
            }
        }
    }
    // Environment: one cosine-weighted direction; the estimator is albedo · L_env · T. From a
    // point in the liquid the ray is followed as the light comes, refracted at the free surface
    // ([`environment_through_liquid`]): a straight one would see the sky where the mug's wall
    // above the liquid hides it. By étendue (n² cos θ dω is conserved) the radiance in the liquid
    // is (n_here/n_far)² times the sky's, which the caller's (n_camera/n_here)² cancels exactly:
    // neither is applied. Under a flat surface and a uniform sky this gives the Snell window's
    // π L (1 − R̄) (tests/it/rgb_radiometry.rs).
    let (u1, u2) = stratum.cell(0, 1, 23, rng);
    let wi = cosine_sample(s.ns, u1, u2);
    let mut environment = Vec3::ZERO;
    if wi.dot(hit.normal) > 0.0 {
        *rays += 1;
        let t = if hit.incoming_medium(world) == MEDIUM_LIQUID {
            environment_through_liquid(world, p, wi, rays)
        } else {
            world.transmittance_to_infinity(p, wi, Band::Rgb)
        };
        let env = Vec3::new(
            world.environment[0],
            world.environment[1],
            world.environment[2],
        );
        let coat = s
            .coat_ior
            .map_or(1.0, |n| 1.0 - fresnel_dielectric(s.ns.dot(wi), 1.0 / n));
        environment = s.albedo * env * t * coat * (1.0 - f_view);
    }
    (l_out, environment)
}

/// Most clear interfaces an environment ray from the liquid crosses before it counts as trapped.
pub(crate) const MAX_ENVIRONMENT_INTERFACES: u32 = 8;

/// Transmittance of the environment ray from `from` (in the liquid) along `dir`: refracted at
/// clear interfaces (mirrored under total internal reflection), with Fresnel transmittance at
/// each refraction and absorption along the way, to infinity; 0 if it meets anything opaque (no
/// interreflection: the bottom, the wall) or stays trapped. The reflected parts are dropped.
fn environment_through_liquid(world: &World, from: Vec3, dir: Vec3, rays: &mut u64) -> Vec3 {
    let (mut origin, mut dir, mut t) = (from, dir, Vec3::ONE);
    for k in 0..MAX_ENVIRONMENT_INTERFACES {
        if k > 0 {
            *rays += 1;
        }
        let Some(hit) = world.intersect(origin, dir, f32::INFINITY) else {
            return t;
        };
        if !world.is_clear_interface(&hit, Band::Rgb) {
            return Vec3::ZERO;
        }
        t *= world.absorb(hit.incoming_medium(world), hit.t, Band::Rgb);
        let s = scatter_interface(world, &hit, dir, Band::Rgb, 1.0);
        if s.transmitted {
            let eta = world.ior(hit.incoming_medium(world), Band::Rgb)
                / world.ior(hit.outgoing_medium(world), Band::Rgb);
            t *= 1.0 - fresnel_dielectric(-dir.dot(hit.normal), eta);
        }
        (origin, dir) = (s.origin, s.dir);
    }
    Vec3::ZERO
}

/// A light point's connection to a point in the liquid through the free surface.
struct LightConnection {
    /// Unit direction from P towards the refraction point (the light arrives along −wi).
    wi: Vec3,
    /// Cosine between the shading normal and `wi`.
    cos_l: f32,
    /// Unit direction the light leaves its point with (towards the refraction point).
    dir_from_light: Vec3,
    /// Irradiance at P per unit radiant intensity, 1/m² per channel: Fresnel transmittance at
    /// the refraction point, absorption in the liquid and anything in the air, times
    /// cos θ_P over the ray tube's section (its cross-section per solid angle, d² in air).
    gain: Vec3,
}

/// Connects the light point `q` (in air) to `p` (in the liquid, shading normal `ns`) through
/// `surface` by Fermat's refraction point (docs/physics.md §1): `None` where no path exists or the
/// wall, the bottom or anything opaque in the air blocks it.
fn connected_light(
    world: &World,
    surface: &FreeSurface,
    hit: &Hit,
    p: Vec3,
    ns: Vec3,
    q: Vec3,
    rays: &mut u64,
) -> Option<LightConnection> {
    let n_liquid = world.ior(MEDIUM_LIQUID, Band::Rgb);
    let x = refraction_point(surface, p, q, n_liquid)?;
    let to_x = x - p;
    let len_liquid = to_x.length();
    let wi = to_x / len_liquid;
    let cos_l = ns.dot(wi);
    if cos_l <= 0.0 || hit.normal.dot(wi) <= 0.0 {
        return None;
    }
    // P must see X through the liquid: the first surface along P → X is the free surface, at X
    // (within 0.1 mm: the mesh against the analytic heightfield).
    *rays += 1;
    let at = world.intersect(p, wi, len_liquid + 1e-3)?;
    if world.label(at.prim) != Label::LiquidSurface || (at.point - x).length() > 1e-4 {
        return None;
    }
    // ... and X must see the light through the air (`at.normal` faces P: step to the other side).
    *rays += 1;
    let air = world.transmittance(at.point - at.normal * RAY_EPSILON_M, q, Band::Rgb);
    if air == Vec3::ZERO {
        return None;
    }
    let dir_from_light = (x - q).normalize();
    let up = surface.normal_at(x.x, x.y);
    let fresnel = 1.0 - fresnel_dielectric(-dir_from_light.dot(up), 1.0 / n_liquid);
    let absorb = world.absorb(MEDIUM_LIQUID, len_liquid, Band::Rgb);
    let section = ray_tube_section(surface, p, ns, x, q, n_liquid);
    Some(LightConnection {
        wi,
        cos_l,
        dir_from_light,
        gain: air * absorb * (fresnel * cos_l / section),
    })
}

/// GGX (Trowbridge–Reitz) microfacet BRDF value with Smith shadowing and exact Fresnel.
pub fn ggx_specular(n: Vec3, wo: Vec3, wi: Vec3, alpha: f32, ior: f32) -> f32 {
    let h = (wo + wi).normalize_or_zero();
    let (nv, nl, nh) = (n.dot(wo), n.dot(wi), n.dot(h));
    if nv <= 0.0 || nl <= 0.0 || nh <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let d = a2 / (PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let g1 = |c: f32| 2.0 * c / (c + (a2 + (1.0 - a2) * c * c).sqrt());
    let f = fresnel_dielectric(h.dot(wi), 1.0 / ior);
    d * g1(nv) * g1(nl) * f / (4.0 * nv * nl)
}

/// Cosine-weighted direction about unit normal `n` from two uniform numbers.
pub fn cosine_sample(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let phi = TAU * u2;
    let (t, b) = n.any_orthonormal_pair();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// Applies exposure-scaled sensor noise (keyed by `frame` and `pixel`) and the sRGB curve to a
/// linear pixel value.
fn encode_pixel(linear: Vec3, settings: &RgbSettings, frame: u32, pixel: u32) -> [u8; 3] {
    let mut c = linear;
    if settings.noise_read_std > 0.0 || settings.noise_shot_gain > 0.0 {
        let mut rng = SampleRng::new(settings.seed, frame, pixel, stream::RGB_NOISE);
        c = c.map(|x| {
            let var = settings.noise_read_std.powi(2) + settings.noise_shot_gain * x.max(0.0);
            x + var.sqrt() * rng.next_gaussian()
        });
    }
    c.to_array().map(|x| (srgb_encode(x) * 255.0 + 0.5) as u8)
}

/// The sRGB transfer curve (IEC 61966-2-1) of a linear value, clamped to [0, 1].
pub fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stratification_visits_every_cell_once_for_any_count() {
        for n in 1..=64u32 {
            let (nx, ny) = grid(n);
            assert_eq!(nx * ny, n);
            let mut seen = vec![false; n as usize];
            let mut rng = SampleRng::new(0, 0, 0, 0);
            for s in 0..n {
                let (x, y) = stratified(s, n, &mut rng);
                let cell = (y * ny as f32) as u32 * nx + (x * nx as f32) as u32;
                assert!(!seen[cell as usize], "n {n}: cell {cell} twice");
                seen[cell as usize] = true;
            }
            assert!(seen.iter().all(|c| *c));
        }
    }

    #[test]
    fn the_grid_table_equals_the_search() {
        for n in 0..5000u32 {
            assert_eq!(grid(n), grid_searched(n), "n = {n}");
        }
    }

    #[test]
    fn srgb_curve_matches_the_standard() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        // Linear 0.2140 ↔ sRGB 0.5 (IEC 61966-2-1).
        assert!((srgb_encode(0.214_041) - 0.5).abs() < 1e-4);
        assert!((srgb_encode(0.002) - 0.02584).abs() < 1e-5);
    }
}
