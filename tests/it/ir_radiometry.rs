//! Brute-force oracles for the IR radiometry through the liquid's free surface (issue 24). None
//! of them re-types the simulator's formula:
//! - photons shot from the projector point through the analytic free surface (flat, tilted,
//!   sloshing), refracted by the test's own Snell at the surface's normal and binned where they
//!   land (horizontal and tilted receivers), against E = I·cos θ_P / `ray_tube_section` per bin,
//!   with Poisson tolerances;
//! - the IR image of a mug of flat water under a uniform pattern against the test's own trace of
//!   the camera and projector rays (Snell, a bisection for the refraction point, textbook
//!   Fresnel, Beer–Lambert) and a finite-difference Jacobian dω/dA of its own photon map,
//!   E = I·T·dω/dA, camera side T·L/n²; the table against I·cos/d² (CPU and GPU);
//! - the camera side alone: the bottom's own (ambient) radiance seen straight down through the
//!   layer against T·L/n², and a photon estimate of the radiance that leaves a Lambertian bottom;
//! - the dry pixels (table, empty mug) bit-identical to the former inverse-square formula, in
//!   the former code's f32 order.

use crate::common;

use glam::{DVec3, Vec3};
use liquidsim::depth::IrImage;
use liquidsim::geometry::free_surface::RadialWaves;
use liquidsim::geometry::{FreeSurface, Label};
use liquidsim::rng::SampleRng;
use liquidsim::scene::liquids::Optics;
use liquidsim::scene::Scene;
use liquidsim::sensor::connection::{ray_tube_section, refraction_point};
use liquidsim::sensor::ir;
use liquidsim::trace::{specular_chain, Band};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Arc;

/// Water's refractive index at 830 nm (the simulator's library value, Daimon & Masumura).
const N_WATER: f64 = 1.3281;

// ---------------------------------------------------------------------------------------------
// The test's own optics, in f64.

/// Snell refraction of unit travel direction `i` at unit normal `nrm` (on the incoming side,
/// `nrm · i < 0`), `eta` = n_incident / n_transmitted: the tangential component scales by eta,
/// the normal one follows from |t| = 1. None under total internal reflection.
fn snell(i: DVec3, nrm: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = -nrm.dot(i);
    let tangential = (i + nrm * cos_i) * eta;
    let sin2_t = tangential.length_squared();
    (sin2_t < 1.0).then(|| tangential - nrm * (1.0 - sin2_t).sqrt())
}

/// Unpolarised Fresnel transmittance between air and a medium of index `n` for the angle
/// whose cosine in air is `cos_air`: 1 − (r_s² + r_p²)/2 with the amplitude coefficients
/// r_s = (cos_a − n cos_m)/(cos_a + n cos_m), r_p = (n cos_a − cos_m)/(n cos_a + cos_m).
/// Reciprocal: the same for light that enters and for light that leaves along that path.
fn fresnel_transmittance(cos_air: f64, n: f64) -> f64 {
    let sin2_m = (1.0 - cos_air * cos_air) / (n * n);
    let cos_m = (1.0 - sin2_m).sqrt();
    let rs = (cos_air - n * cos_m) / (cos_air + n * cos_m);
    let rp = (n * cos_air - cos_m) / (n * cos_air + cos_m);
    1.0 - 0.5 * (rs * rs + rp * rp)
}

/// Where the ray from `s` along unit `w` (going down) meets the free surface: Newton on
/// z(t) − h(x(t), y(t)) from the mean level. None if it does not settle to 0.1 µm.
fn meet_surface(surface: &FreeSurface, s: DVec3, w: DVec3) -> Option<DVec3> {
    let above = |t: f64| {
        let p = s + w * t;
        p.z - surface.height_at(p.x as f32, p.y as f32) as f64
    };
    let mut t = (surface.mean_z() as f64 - s.z) / w.z;
    for _ in 0..12 {
        let p = s + w * t;
        let (hx, hy) = surface.gradient_at(p.x as f32, p.y as f32);
        let slope = w.z - hx as f64 * w.x - hy as f64 * w.y;
        t -= above(t) / slope;
    }
    (above(t).abs() < 1e-7).then(|| s + w * t)
}

/// Unit upward normal of the free surface at the analytic point `x`.
fn surface_normal(surface: &FreeSurface, x: DVec3) -> DVec3 {
    surface.normal_at(x.x as f32, x.y as f32).as_dvec3()
}

/// A photon's flight from the source `s` along unit `w`: through the free surface into the
/// liquid of index `n`, to the receiver plane through `c` with unit normal `m`.
fn land(surface: &FreeSurface, s: DVec3, w: DVec3, n: f64, c: DVec3, m: DVec3) -> Option<DVec3> {
    let x = meet_surface(surface, s, w)?;
    let d = snell(w, surface_normal(surface, x), 1.0 / n)?;
    let t = (c - x).dot(m) / d.dot(m);
    (t > 0.0).then(|| x + d * t)
}

/// A unit direction drawn uniformly in solid angle inside the cone of half-angle with cosine
/// `cos_max` about unit `axis` (frame `b1`, `b2`).
fn in_cone(axis: DVec3, b1: DVec3, b2: DVec3, cos_max: f64, rng: &mut SampleRng) -> DVec3 {
    let cos = 1.0 - rng.next_f32() as f64 * (1.0 - cos_max);
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let phi = 2.0 * PI * rng.next_f32() as f64;
    axis * cos + (b1 * phi.cos() + b2 * phi.sin()) * sin
}

// ---------------------------------------------------------------------------------------------
// 1. Photons from the projector point, binned on a receiver under the surface.

/// One photon experiment: a point source over a free surface, a square of `bins`² bins of
/// `bin_m` on a receiver plane in the liquid.
struct PhotonCase {
    name: &'static str,
    surface: FreeSurface,
    source: DVec3,
    /// Centre of the binned square, on the receiver plane, metres.
    centre: DVec3,
    /// Unit normal of the receiver, towards the light.
    normal: DVec3,
    bins: usize,
    bin_m: f64,
    /// Mean photons per bin to aim for (sets N).
    per_bin: f64,
}

/// What a photon case measures.
struct PhotonResult {
    observed: Vec<f64>,
    expected: Vec<f64>,
    /// The expected counts of the former path-length model, 1/(L_air + L_liquid)².
    path_model: Vec<f64>,
    photons: u64,
}

impl PhotonCase {
    /// In-plane axes of the receiver.
    fn axes(&self) -> (DVec3, DVec3) {
        self.normal.any_orthonormal_pair()
    }

    /// Point (i, j) ∈ [0, 1]² of the binned square.
    fn at(&self, i: f64, j: f64) -> DVec3 {
        let (e1, e2) = self.axes();
        let side = self.bins as f64 * self.bin_m;
        self.centre + e1 * ((i - 0.5) * side) + e2 * ((j - 0.5) * side)
    }

    /// The code's refraction point for receiver point `p` (Newton on Fermat's principle).
    fn refraction(&self, p: DVec3) -> DVec3 {
        refraction_point(
            &self.surface,
            p.as_vec3(),
            self.source.as_vec3(),
            N_WATER as f32,
        )
        .expect("refraction point")
        .as_dvec3()
    }

    /// Irradiance per unit source intensity at `p` from the code's ray tube, 1/m², and from the
    /// former path-length model.
    fn formula(&self, p: DVec3) -> (f64, f64) {
        let x = self.refraction(p);
        let section = ray_tube_section(
            &self.surface,
            p.as_vec3(),
            self.normal.as_vec3(),
            x.as_vec3(),
            self.source.as_vec3(),
            N_WATER as f32,
        ) as f64;
        let cos = (self.normal.dot(x - p) / (x - p).length()).abs();
        let path = (x - p).length() + (x - self.source).length();
        (cos / section, cos / (path * path))
    }

    fn run(&self, seed: u32) -> PhotonResult {
        // The cone of source directions that covers the square: about the direction to the
        // centre's refraction point, 3 % wider than the farthest border point's.
        let axis = (self.refraction(self.centre) - self.source).normalize();
        let mut cos_max = 1.0f64;
        for k in 0..=32 {
            let t = k as f64 / 32.0;
            for (i, j) in [(t, 0.0), (t, 1.0), (0.0, t), (1.0, t)] {
                let w = (self.refraction(self.at(i, j)) - self.source).normalize();
                cos_max = cos_max.min(w.dot(axis));
            }
        }
        let cos_max = (1.03 * cos_max.acos()).cos();
        let omega = 2.0 * PI * (1.0 - cos_max);
        // Expected photons per bin over N/Ω: the midpoint rule on 4x4 cells of each bin.
        const SUB: usize = 4;
        let nb = self.bins;
        let cell = self.bin_m / SUB as f64;
        let mut integral = vec![(0.0, 0.0); nb * nb];
        for (b, slot) in integral.iter_mut().enumerate() {
            let (bi, bj) = (b % nb, b / nb);
            for s in 0..SUB * SUB {
                let i = (bi * SUB + s % SUB) as f64 + 0.5;
                let j = (bj * SUB + s / SUB) as f64 + 0.5;
                let p = self.at(i / (nb * SUB) as f64, j / (nb * SUB) as f64);
                let (e, old) = self.formula(p);
                slot.0 += e * cell * cell;
                slot.1 += old * cell * cell;
            }
        }
        let total: f64 = integral.iter().map(|v| v.0).sum();
        let photons = (self.per_bin * (nb * nb) as f64 * omega / total).ceil() as u64;
        let (b1, b2) = axis.any_orthonormal_pair();
        let (e1, e2) = self.axes();
        let side = nb as f64 * self.bin_m;
        let corner = self.at(0.0, 0.0);
        const CHUNK: u64 = 1 << 14;
        let observed = (0..photons.div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let mut counts = vec![0.0f64; nb * nb];
                for k in chunk * CHUNK..((chunk + 1) * CHUNK).min(photons) {
                    let mut rng = SampleRng::new(seed, (k >> 32) as u32, k as u32, 0);
                    let w = in_cone(axis, b1, b2, cos_max, &mut rng);
                    let Some(p) = land(&self.surface, self.source, w, N_WATER, corner, self.normal)
                    else {
                        continue;
                    };
                    let (x, y) = ((p - corner).dot(e1), (p - corner).dot(e2));
                    if (0.0..side).contains(&x) && (0.0..side).contains(&y) {
                        let (i, j) = ((x / self.bin_m) as usize, (y / self.bin_m) as usize);
                        counts[j.min(nb - 1) * nb + i.min(nb - 1)] += 1.0;
                    }
                }
                counts
            })
            .reduce(
                || vec![0.0; nb * nb],
                |a, b| a.iter().zip(&b).map(|(x, y)| x + y).collect(),
            );
        let scale = photons as f64 / omega;
        PhotonResult {
            observed,
            expected: integral.iter().map(|v| v.0 * scale).collect(),
            path_model: integral.iter().map(|v| v.1 * scale).collect(),
            photons,
        }
    }
}

/// B(r) of the first antisymmetric sloshing mode of a cylinder of radius `r_m`,
/// A(r) = amplitude · J₁(k r)/J₁(k R) with k R = 1.8412 (the first zero of J₁').
fn first_mode(amplitude_m: f64, r_m: f64) -> impl Fn(f64) -> f64 {
    let k = 1.841_18 / r_m;
    // J₁ by its power series (x ≤ 1.85: 12 terms reach 1e-16).
    let j1 = |x: f64| {
        let (mut term, mut sum) = (x / 2.0, 0.0);
        for m in 0..12 {
            sum += term;
            let m = m as f64;
            term *= -(x * x / 4.0) / ((m + 1.0) * (m + 2.0));
        }
        sum
    };
    let norm = j1(k * r_m);
    move |r| amplitude_m * j1(k * r) / norm
}

#[test]
fn projector_photons_through_the_surface_land_where_the_ray_tube_says() {
    let flat = FreeSurface::Flat { z_m: 0.0 };
    // A plane tilted by atan 0.15 = 8.5°: B(r) constant.
    let tilted = FreeSurface::Waves {
        z_m: 0.0,
        waves: Arc::new(RadialWaves::from_profile(|r| 0.15 * r, 0.1, 0.4, 11)),
    };
    // The first sloshing mode of a 4 cm cup, 4 mm at the wall (curvature up to ~8 /m: the
    // tube's focusing changes the irradiance by ~10 % across the square); the simulator's
    // table spacing (0.1 mm).
    let sloshing = FreeSurface::Waves {
        z_m: 0.0,
        waves: Arc::new(RadialWaves::from_profile(
            first_mode(0.004, 0.04),
            0.04,
            -0.3,
            401,
        )),
    };
    let horizontal = DVec3::Z;
    let cases = [
        PhotonCase {
            name: "flat, source overhead (normal incidence)",
            surface: flat.clone(),
            source: DVec3::new(0.0, 0.0, 0.65),
            centre: DVec3::new(0.0, 0.0, -0.05),
            normal: horizontal,
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "flat, source 7.5 cm aside (the Kinect's baseline)",
            surface: flat.clone(),
            source: DVec3::new(0.075, 0.0, 0.65),
            centre: DVec3::new(0.0, 0.0, -0.05),
            normal: horizontal,
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "flat, oblique (46° incidence)",
            surface: flat.clone(),
            source: DVec3::new(0.45, 0.2, 0.48),
            centre: DVec3::new(0.01, -0.01, -0.04),
            normal: horizontal,
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "flat, oblique, tilted receiver",
            surface: flat,
            source: DVec3::new(0.45, 0.2, 0.48),
            centre: DVec3::new(0.01, -0.01, -0.04),
            normal: DVec3::new(0.5, 0.15, 1.0).normalize(),
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "tilted plane (8.5°), source 30 cm aside",
            surface: tilted,
            source: DVec3::new(0.3, -0.05, 0.6),
            centre: DVec3::new(0.0, 0.0, -0.05),
            normal: horizontal,
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "sloshing first mode, Kinect baseline",
            surface: sloshing.clone(),
            source: DVec3::new(0.075, 0.0, 0.65),
            centre: DVec3::new(0.004, -0.003, -0.06),
            normal: horizontal,
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
        PhotonCase {
            name: "sloshing first mode, oblique, tilted receiver",
            surface: sloshing,
            source: DVec3::new(0.35, 0.1, 0.55),
            centre: DVec3::new(-0.004, 0.002, -0.05),
            normal: DVec3::new(0.3, 0.1, 1.0).normalize(),
            bins: 5,
            bin_m: 0.004,
            per_bin: 1e4,
        },
    ];
    let mut results = vec![];
    for (c, case) in cases.iter().enumerate() {
        let r = case.run(1000 + c as u32);
        let (obs, exp): (f64, f64) = (r.observed.iter().sum(), r.expected.iter().sum());
        let old: f64 = r.path_model.iter().sum();
        // Poisson: each bin's count has variance ≈ its mean (multinomial: slightly less).
        let z: Vec<f64> = r
            .observed
            .iter()
            .zip(&r.expected)
            .map(|(o, e)| (o - e) / e.sqrt())
            .collect();
        let chi2 = z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64;
        let z_max = z.iter().fold(0.0f64, |m, z| m.max(z.abs()));
        let ratios: Vec<f64> = r
            .observed
            .iter()
            .zip(&r.expected)
            .map(|(o, e)| o / e)
            .collect();
        let (lo, hi) = ratios
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        let spread = r.expected.iter().fold(0.0f64, |m, &e| m.max(e))
            / r.expected.iter().fold(f64::MAX, |m, &e| m.min(e));
        eprintln!(
            "{}: {} photons, {obs:.0} landed vs {exp:.0} expected (ratio {:.5} ± {:.5}); per bin observed/expected {lo:.4}–{hi:.4}, χ²/bin {chi2:.2}, max |z| {z_max:.2}; irradiance spread across the square ×{spread:.3}; path-length model {:.4} of the photons",
            case.name,
            r.photons,
            obs / exp,
            exp.sqrt() / exp,
            old / obs,
        );
        // 4σ per bin (25 bins: a 4σ excursion somewhere has probability 0.16 %), and on the
        // total (σ ≈ 0.2 %); the midpoint rule's error (1 mm cells, irradiance varying on
        // centimetres) is below 1e-3 of a bin.
        assert!(z_max < 4.0, "{}: a bin is {z_max:.2}σ off", case.name);
        assert!(
            (obs - exp).abs() < 4.0 * exp.sqrt(),
            "{}: {obs} photons landed, {exp:.0} expected",
            case.name
        );
        results.push(r);
    }
    // The photons tell the former model apart: 1/(L_air + L_liquid)² gives 0.964 of the light
    // at normal incidence here ((b + a/n)²/(b + a)²) and 1.134 at 46°, 17σ and 50σ off.
    for c in [0, 2] {
        let (r, case) = (&results[c], &cases[c]);
        let (obs, old): (f64, f64) = (r.observed.iter().sum(), r.path_model.iter().sum());
        assert!(
            (old - obs).abs() > 10.0 * obs.sqrt(),
            "{}: path-length model {old:.0} vs {obs:.0} photons",
            case.name
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. The IR image of a mug of flat water, uniform pattern, no noise, no ambient.

/// Peak of the IR scenes, 10-bit units: the nearest pixels stay below the 1023 clip.
const PEAK: f64 = 300.0;
/// The mug's glaze and the table, IR albedo.
const MUG_ALBEDO: f64 = 0.8;
const TABLE_ALBEDO: f64 = 0.5;
/// IR image of the end-to-end scenes: a 96x72 crop of the Kinect's 640x480 (f = 580 px) about
/// its centre, where the mug is.
const IR_W: u32 = 96;
const IR_H: u32 = 72;
const IR_F: f32 = 580.0;

/// Writes a uniform white 8-bit grey PNG of the projector's field (the aspect
/// `StructuredLight::new` gives it for an IR image of IR_W x IR_H at f = IR_F, baseline 7.5 cm,
/// near range 0.5 m).
fn write_uniform_pattern(dir: &std::path::Path) {
    let far_x = (IR_W as f32 - 1.0) * 0.5 + 0.5;
    let far_y = (IR_H as f32 - 1.0) * 0.5 + 0.5;
    let hx = 1.1 * (far_x / IR_F + 0.075 / 0.5);
    let hy = 1.1 * far_y / IR_F;
    let w = 256u32;
    let h = (w as f32 * hy / hx).round() as u32;
    image::GrayImage::from_pixel(w, h, image::Luma([255u8]))
        .save(dir.join("uniform.png"))
        .unwrap();
}

/// The Kinect mug scene (`scenes/kinect_mug_water.toml`'s pose) with `liquid` filled to
/// `fill`, a uniform pattern, no noise and no ambient light, in IR_W x IR_H.
fn kinect_mug(liquid: &str, fill: &str, camera: &str, sensor: &str) -> Scene {
    let text = format!(
        r#"
[container]
kind = "mug"
[container.glaze]
albedo_ir = {MUG_ALBEDO}
[table]
albedo_ir = {TABLE_ALBEDO}
[liquid]
name = "{liquid}"
{fill}
[camera]
{camera}
[sensor]
profile = "kinect_v1"
depth_mode = "ideal"
ir_width_px = {IR_W}
ir_height_px = {IR_H}
ir_fx_px = {IR_F}
ir_spp = 1
pattern_png = "uniform.png"
ir_noise = false
{sensor}
"#
    );
    let (dir, path) = common::scene_file("scene.toml", &text);
    write_uniform_pattern(dir.path());
    common::load(&path, 32, 24, 1)
}

/// The Kinect mug scene's pose: 0.7 m, 30° off vertical, the baseline's midpoint aimed at the
/// surface centre.
const KINECT_POSE: &str = r#"angle_from_vertical_deg = 30
distance_m = 0.7
target_m = [-0.0375, 0.0, 0.075]"#;

/// The CPU IR image of a scene.
fn cpu_ir(scene: &Scene) -> IrImage {
    let sl = scene.sensor.as_ref().unwrap();
    ir::render(
        &scene.world,
        scene.surface.as_ref(),
        &sl.rig,
        &sl.pattern,
        &sl.ir,
        0,
    )
}

/// IR absorption coefficient of the scene's liquid, 1/m.
fn ir_sigma(scene: &Scene) -> f64 {
    match scene.liquid.ir {
        Optics::Clear { sigma_a_per_m, .. } => sigma_a_per_m[0] as f64,
        Optics::Diffuse { .. } => panic!("a clear liquid"),
    }
}

/// Radius of the flat inner bottom of the default mug less 1 mm (as `tests/sensor_depth.rs`).
fn flat_bottom_radius() -> f64 {
    let straight = 0.095 - 0.00225 - 0.007 - 0.008;
    (0.04 - 0.0045 - 3f64.to_radians().tan() * straight - 0.008 - 0.001) * 0.98
}

/// The test's own prediction of one IR pixel.
#[derive(Clone, Copy, Debug)]
enum Predicted {
    /// The flat inner bottom through the water: the physical value and, for the record, the
    /// former model's (path-length falloff, no n²).
    Bottom {
        value: f64,
        path_model: f64,
        point: DVec3,
    },
    /// The table, dry.
    Table { value: f64, point: DVec3 },
}

/// The oracle of the mug of flat water: the test's own geometry and radiometry.
struct FlatWaterOracle<'a> {
    scene: &'a Scene,
    z_s: f64,
    z_b: f64,
    n: f64,
    sigma: f64,
    source: DVec3,
}

impl<'a> FlatWaterOracle<'a> {
    fn new(scene: &'a Scene) -> Self {
        let sl = scene.sensor.as_ref().unwrap();
        FlatWaterOracle {
            scene,
            z_s: scene.fill.surface_z_m as f64,
            z_b: scene.container.inner_bottom_z_m as f64,
            n: scene.liquid.n_830nm as f64,
            sigma: ir_sigma(scene),
            source: sl.rig.projector.as_dvec3(),
        }
    }

    /// Where the ray from `o` along unit `d` (downwards) crosses height z.
    fn at_height(o: DVec3, d: DVec3, z: f64) -> DVec3 {
        o + d * ((z - o.z) / d.z)
    }

    /// The source's photon along unit `w` on the bottom plane: Snell at the flat surface.
    fn photon_on_bottom(&self, w: DVec3) -> DVec3 {
        let x = Self::at_height(self.source, w, self.z_s);
        let d = snell(w, DVec3::Z, 1.0 / self.n).unwrap();
        Self::at_height(x, d, self.z_b)
    }

    /// The refraction point through which the source lights bottom point `p`: Snell in the
    /// vertical plane through S and P, by bisection on the horizontal offset of X from P.
    fn refraction_point(&self, p: DVec3) -> DVec3 {
        let (a, b) = (self.z_s - p.z, self.source.z - self.z_s);
        let along = (self.source - p).truncate();
        let dist = along.length();
        let (mut lo, mut hi) = (0.0, dist);
        for _ in 0..100 {
            let r = 0.5 * (lo + hi);
            let sin_liquid = r / r.hypot(a);
            let sin_air = (dist - r) / (dist - r).hypot(b);
            if self.n * sin_liquid < sin_air {
                lo = r;
            } else {
                hi = r;
            }
        }
        let q = p.truncate() + along / dist * (0.5 * (lo + hi));
        DVec3::new(q.x, q.y, self.z_s)
    }

    /// dω/dA at bottom point `p` lit through refraction point `x`, sr/m²: the inverse of the area
    /// the photon map sweeps per unit solid angle, from central differences of the map.
    fn jacobian(&self, x: DVec3) -> f64 {
        let w0 = (x - self.source).normalize();
        let (e1, e2) = w0.any_orthonormal_pair();
        const H: f64 = 1e-5; // radians
        let map = |a: f64, b: f64| self.photon_on_bottom((w0 + e1 * a + e2 * b).normalize());
        let da = (map(H, 0.0) - map(-H, 0.0)) / (2.0 * H);
        let db = (map(0.0, H) - map(0.0, -H)) / (2.0 * H);
        // At the axis, dω = dα dβ for w = normalize(w0 + α e1 + β e2).
        1.0 / da.cross(db).length()
    }

    /// Is the straight segment from `a` to `b` free of the scene's triangles (but for `b`'s)?
    fn clear(&self, a: DVec3, b: DVec3) -> bool {
        let d = b - a;
        let len = d.length();
        let dir = (d / len).as_vec3();
        let from = (a + d / len * 2e-5).as_vec3();
        match self.scene.world.intersect(from, dir, f32::INFINITY) {
            None => true,
            Some(hit) => hit.t as f64 > len - 2e-4,
        }
    }

    /// The prediction for IR pixel (u, v) (its centre: one sample per pixel), or None where the
    /// pixel sees neither the flat bottom through the surface nor the lit table, or where the
    /// code's trace and the test's disagree on what it sees (counted by the caller).
    fn predict(&self, u: u32, v: u32) -> Option<Predicted> {
        let sl = self.scene.sensor.as_ref().unwrap();
        let cam = &sl.rig.ir;
        let d = cam.ray_direction(u as f32, v as f32).as_dvec3();
        let o = cam.position.as_dvec3();
        let world = &self.scene.world;
        let first = world.intersect(cam.position, d.as_vec3(), f32::INFINITY)?;
        match world.label(first.prim) {
            Label::Table => {
                let p = Self::at_height(o, d, 0.0);
                if (first.point.as_dvec3() - p).length() > 1e-5 {
                    return None;
                }
                let to_s = self.source - p;
                let dist = to_s.length();
                if !self.clear(p, self.source) {
                    return None; // the mug's projector shadow
                }
                Some(Predicted::Table {
                    value: PEAK * TABLE_ALBEDO * (to_s.z / dist) / (dist * dist),
                    point: p,
                })
            }
            Label::LiquidSurface => {
                let xc = Self::at_height(o, d, self.z_s);
                let dw = snell(d, DVec3::Z, 1.0 / self.n)?;
                let p = Self::at_height(xc, dw, self.z_b);
                if p.truncate().length() > flat_bottom_radius() {
                    return None;
                }
                // The camera sees P: nothing between the surface and P.
                if !self.clear(xc - DVec3::Z * 1e-5, p) {
                    return None;
                }
                let xp = self.refraction_point(p);
                if !self.clear(self.source, xp) || !self.clear(xp - DVec3::Z * 1e-5, p) {
                    return None;
                }
                let w = (xp - self.source).normalize();
                let t_in = fresnel_transmittance(-w.z, self.n);
                let t_out = fresnel_transmittance(-d.z, self.n);
                let (l_in, l_out) = ((p - xp).length(), (p - xc).length());
                let absorb = (-self.sigma * (l_in + l_out)).exp();
                let value = PEAK * MUG_ALBEDO * t_in * t_out * absorb * self.jacobian(xp)
                    / (self.n * self.n);
                let cos_p = (xp - p).normalize().z;
                let path = l_in + (xp - self.source).length();
                let path_model = PEAK * MUG_ALBEDO * t_in * t_out * absorb * cos_p / (path * path);
                Some(Predicted::Bottom {
                    value,
                    path_model,
                    point: p,
                })
            }
            _ => None,
        }
    }
}

/// min, max, mean of `x`.
fn stats(x: &[f64]) -> (f64, f64, f64) {
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    (lo, hi, x.iter().sum::<f64>() / x.len() as f64)
}

/// Ratios image/oracle on the bottom under water, on the table, and the former model's
/// ratio to the oracle on the bottom; the count of pixels where the code and the test disagree
/// about what the pixel sees.
struct Comparison {
    bottom: Vec<f64>,
    table: Vec<f64>,
    path_model: Vec<f64>,
    disagree: usize,
}

fn compare_with_oracle(scene: &Scene, ir: &IrImage) -> Comparison {
    let oracle = FlatWaterOracle::new(scene);
    let sl = scene.sensor.as_ref().unwrap();
    let mut c = Comparison {
        bottom: vec![],
        table: vec![],
        path_model: vec![],
        disagree: 0,
    };
    for v in 0..IR_H {
        for u in 0..IR_W {
            let got = ir.values[(v * IR_W + u) as usize] as f64;
            let Some(predicted) = oracle.predict(u, v) else {
                continue;
            };
            // The code's own trace must end on the same surface (else a grazing ray or a shadow
            // edge that the two traces resolve differently: counted, not compared).
            let dir = sl.rig.ir.ray_direction(u as f32, v as f32);
            let end = specular_chain(&scene.world, sl.rig.ir.position, dir, Band::Ir, 8).unwrap();
            let label = scene.world.label(end.hit.prim);
            let off = |p: DVec3| (end.hit.point.as_dvec3() - p).length() > 1e-5;
            match predicted {
                Predicted::Bottom {
                    value,
                    path_model,
                    point,
                } => {
                    if label != Label::InnerBottom || off(point) || got == 0.0 {
                        c.disagree += 1;
                        continue;
                    }
                    c.bottom.push(got / value);
                    c.path_model.push(path_model / value);
                }
                Predicted::Table { value, point } => {
                    if label != Label::Table || off(point) || got == 0.0 {
                        c.disagree += 1;
                        continue;
                    }
                    c.table.push(got / value);
                }
            }
        }
    }
    c
}

fn check_against_oracle(what: &str, c: &Comparison) {
    let (lo, hi, mean) = stats(&c.bottom);
    let (olo, ohi, omean) = stats(&c.path_model);
    let (tlo, thi, tmean) = stats(&c.table);
    eprintln!(
        "{what}: bottom through water, image/oracle over {} pixels: min {lo:.5}, max {hi:.5}, mean {mean:.5} (the former model: {olo:.4}–{ohi:.4}, mean {omean:.4}); table over {} pixels: {tlo:.6}–{thi:.6}, mean {tmean:.6}; {} pixels seen differently",
        c.bottom.len(),
        c.table.len(),
        c.disagree
    );
    assert!(c.bottom.len() > 50, "{what}: {}", c.bottom.len());
    assert!(c.table.len() > 300, "{what}: {}", c.table.len());
    assert!(c.disagree * 100 < c.bottom.len(), "{what}: {}", c.disagree);
    // Issue 24's criterion is 2 % on every pixel; the CPU is within 1.2e-4 (f32 arithmetic, the
    // 10 µm ray offsets in the absorption, the fan mesh's µm off the plane), so 1e-3 here.
    assert!(
        lo > 1.0 - 1e-3 && hi < 1.0 + 1e-3,
        "{what}: bottom image/oracle {lo}–{hi}"
    );
    // The table: f32 arithmetic and the 10 µm ray offset (a few 1e-5 of d²).
    assert!(
        tlo > 1.0 - 1e-4 && thi < 1.0 + 1e-4,
        "{what}: table {tlo}–{thi}"
    );
}

/// Poses of the end-to-end scenes (the rig's baseline midpoint aimed at the surface centre):
/// the former path-length falloff (no n²) was 0.6 % too bright, 4.6 % too dark and 5.8 % too
/// bright there (its ratio to the oracle over n² = 1.764: 1.774, 1.682, 1.867).
const POSES: [(&str, &str); 3] = [
    ("the Kinect mug scene (30°, 0.7 m)", KINECT_POSE),
    (
        "near overhead (8°, 0.6 m)",
        "angle_from_vertical_deg = 8\ndistance_m = 0.6\ntarget_m = [-0.0375, 0.0, 0.075]",
    ),
    (
        "steep (40°, 0.7 m)",
        "angle_from_vertical_deg = 40\ndistance_m = 0.7\ntarget_m = [-0.0375, 0.0, 0.075]",
    ),
];

/// A full mug of water in `pose`, projector peak [`PEAK`], no ambient light.
fn full_mug(pose: &str) -> Scene {
    kinect_mug(
        "water",
        "fill_fraction = 1.0",
        pose,
        &format!("peak_at_1m = {PEAK}\nambient_ir = 0"),
    )
}

#[test]
fn ir_pixels_under_flat_water_equal_the_ray_tube_irradiance_times_fresnel_over_n_squared() {
    for (name, pose) in POSES {
        let scene = full_mug(pose);
        let ir = cpu_ir(&scene);
        check_against_oracle(&format!("CPU, {name}"), &compare_with_oracle(&scene, &ir));
    }
}

#[test]
fn gpu_ir_pixels_under_flat_water_equal_the_oracle() {
    let ctx = gpu_or_skip!();
    for (name, pose) in POSES {
        let scene = full_mug(pose);
        let sl = scene.sensor.as_ref().unwrap();
        let mut gpu =
            liquidsim::gpu::sensor::GpuSensor::new(&ctx, &scene.world, sl, scene.surface.as_ref())
                .unwrap();
        let ir = gpu.capture(0).unwrap().frame.ir;
        check_against_oracle(&format!("GPU, {name}"), &compare_with_oracle(&scene, &ir));
    }
}

// ---------------------------------------------------------------------------------------------
// 3. The camera side alone: radiance leaving the liquid is T·L/n².

/// A mug of `liquid` seen straight down from 0.6 m, its IR pixel (48, 36) on the optical axis;
/// no projector light (peak 0) and ambient IR 100, which the simulator takes as the bottom's
/// own radiance: the pixel reads it through the layer.
fn top_down(liquid: &str, fill: &str) -> (Scene, f64) {
    let scene = kinect_mug(
        liquid,
        fill,
        "position_m = [0.0, 0.0, 0.6]\nlook_at_m = [0.0, 0.0, 0.0]",
        "peak_at_1m = 0\nambient_ir = 100\nir_cx_px = 48.0\nir_cy_px = 36.0",
    );
    let sl = scene.sensor.as_ref().unwrap();
    assert_eq!(sl.rig.ir.ray_direction(48.0, 36.0), Vec3::NEG_Z);
    let value = cpu_ir(&scene).values[(36 * IR_W + 48) as usize] as f64;
    (scene, value)
}

/// Photon estimate of the radiance that leaves a uniform Lambertian bottom of radiance 1 under
/// a flat layer of index `n`, straight up within `cone_deg`, per unit radiance: photons
/// emitted with the cosine law from an (effectively infinite: the layer is uniform) bottom,
/// each weighted by its Fresnel transmittance, are counted where they leave within the cone.
/// The flux per unit area in the cone over ∫cos dω = π sin² δ is the radiance there. Returns
/// (estimate, standard error).
fn leaving_radiance(n: f64, cone_deg: f64, photons: u32) -> (f64, f64) {
    let sin2 = cone_deg.to_radians().sin().powi(2);
    let (sum, sum2) = (0..photons)
        .into_par_iter()
        .map(|k| {
            let mut rng = SampleRng::new(77, 0, k, 1);
            // Cosine-weighted direction in the liquid: sin²θ uniform.
            let s2 = rng.next_f32() as f64;
            let phi = 2.0 * PI * rng.next_f32() as f64;
            let sin = s2.sqrt();
            let d = DVec3::new(sin * phi.cos(), sin * phi.sin(), (1.0 - s2).sqrt());
            match snell(d, -DVec3::Z, n) {
                Some(out) if out.z * out.z > 1.0 - sin2 => {
                    let t = fresnel_transmittance(out.z, n);
                    (t, t * t)
                }
                _ => (0.0, 0.0),
            }
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    // The bottom's exitance is π L; photons carry π L / N each.
    let norm = photons as f64 * sin2;
    (sum / norm, sum2.sqrt() / norm)
}

#[test]
fn radiance_leaving_the_liquid_is_fresnel_times_radiance_over_n_squared() {
    let (dry_scene, dry) = top_down("water", "fill_height_m = 0.0");
    assert!(dry_scene.surface.is_none());
    // Dry: the ambient term alone, 100 · albedo.
    assert!((dry / (100.0 * MUG_ALBEDO) - 1.0).abs() < 1e-6, "{dry}");
    for liquid in ["water", "olive_oil"] {
        let (scene, wet) = top_down(liquid, "fill_height_m = 0.05");
        let n = scene.liquid.n_830nm as f64;
        let depth = (scene.fill.surface_z_m - scene.container.inner_bottom_z_m) as f64;
        let absorb = (-ir_sigma(&scene) * depth).exp();
        // Closed form at normal incidence: T = 4n/(n + 1)².
        let closed = 4.0 * n / ((n + 1.0) * (n + 1.0)) / (n * n);
        let (photon, err) = leaving_radiance(n, 20.0, 2_000_000);
        let measured = wet / dry / absorb;
        eprintln!(
            "{liquid} (n = {n}): wet/dry at normal incidence, absorption removed, {measured:.6}; T/n² = {closed:.6}; photon estimate {photon:.5} ± {err:.5}; T alone would be {:.4}",
            closed * n * n
        );
        // The code's path in the liquid starts 10 µm (the ray offset) below the surface: its
        // absorption is σ·10 µm = 3e-5 (water) weaker than over the whole depth.
        assert!(
            (measured / closed - 1.0).abs() < 1e-4,
            "{measured} vs {closed}"
        );
        // The photon estimate: 4σ, plus the Fresnel variation over the 20° cone (the
        // transmittance at 20° is 4e-4 (water) to 6e-4 (oil) below normal incidence's).
        assert!(
            (photon / closed - 1.0).abs() < 4.0 * err / closed + 1e-3,
            "{photon} ± {err}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Without water, the dry pixels are what the former inverse-square formula gave, bit for bit.

/// The former formula of one dry pixel, in the former code's arithmetic (f32, its order):
/// peak · pattern · T_projector · T_camera · albedo · cos / len², with len the distance from
/// the projector to the point lifted by the ray offset along its normal.
fn former_dry_value(scene: &Scene, u: u32, v: u32) -> Option<f32> {
    let sl = scene.sensor.as_ref().unwrap();
    let path = liquidsim::sensor::ideal_depth::trace_pixel(
        &scene.world,
        scene.surface.as_ref(),
        &sl.rig,
        u as f32,
        v as f32,
    )?;
    let light = path.light?;
    assert!(light.refraction_point.is_none());
    let hit = path.end.hit;
    let start = hit.point + hit.normal * liquidsim::trace::cpu::RAY_EPSILON_M;
    let len = (sl.rig.projector - start).length();
    let to_p = -(sl.rig.projector - start) / len;
    let d = sl.rig.ir.rotation.transpose() * to_p;
    let p = sl.pattern.sample(d.x / d.z, d.y / d.z);
    let albedo = ir::ir_albedo(&scene.world, &hit);
    let t_cam = path.end.throughput.x;
    let cos = hit.normal.dot(-to_p).max(0.0);
    Some((sl.ir.peak_at_1m * p * 1.0 * t_cam * albedo * cos / (len * len)).clamp(0.0, 1023.0))
}

/// FNV-1a over the bits of the image's values.
fn digest(values: &[f32]) -> u64 {
    values.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
        v.to_bits()
            .to_le_bytes()
            .iter()
            .fold(h, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
    })
}

#[test]
fn without_water_the_dry_pixels_are_bit_identical_to_the_inverse_square_law() {
    let scene = kinect_mug(
        "water",
        "fill_height_m = 0.0",
        KINECT_POSE,
        &format!("peak_at_1m = {PEAK}\nambient_ir = 0"),
    );
    assert!(scene.surface.is_none());
    let ir = cpu_ir(&scene);
    let (mut lit, mut bottom) = (0, 0);
    for v in 0..IR_H {
        for u in 0..IR_W {
            let got = ir.values[(v * IR_W + u) as usize];
            match former_dry_value(&scene, u, v) {
                Some(old) => {
                    assert_eq!(got.to_bits(), old.to_bits(), "({u}, {v}): {got} vs {old}");
                    lit += 1;
                    let sl = scene.sensor.as_ref().unwrap();
                    let end = specular_chain(
                        &scene.world,
                        sl.rig.ir.position,
                        sl.rig.ir.ray_direction(u as f32, v as f32),
                        Band::Ir,
                        8,
                    )
                    .unwrap();
                    // Air to the point: no interface, no n² factor, throughput exactly 1.
                    assert_eq!(end.throughput, Vec3::ONE);
                    bottom += (scene.world.label(end.hit.prim) == Label::InnerBottom) as usize;
                }
                None => assert_eq!(got, 0.0, "({u}, {v})"),
            }
        }
    }
    eprintln!(
        "empty mug: {lit} lit pixels ({bottom} on the dry bottom) equal the former formula bit for bit; image digest {:#018x}",
        digest(&ir.values)
    );
    assert!(lit > 3000 && bottom > 300, "{lit} {bottom}");
    // The digest printed above was 0x1e3bb9430c6a0feb here, as main rendered the same scene at
    // fdd431a (before issue 24). It is not asserted: builds differ in the last bits of some IR
    // values across profiles and CPU feature paths (README, Performance), and the per-pixel
    // check against the former formula above is what the change must keep.
}

#[test]
fn with_water_the_table_pixels_are_bit_identical_to_the_inverse_square_law() {
    let scene = kinect_mug(
        "water",
        "fill_fraction = 1.0",
        KINECT_POSE,
        &format!("peak_at_1m = {PEAK}\nambient_ir = 0"),
    );
    let ir = cpu_ir(&scene);
    let sl = scene.sensor.as_ref().unwrap();
    let mut table = 0;
    for v in 0..IR_H {
        for u in 0..IR_W {
            let dir = sl.rig.ir.ray_direction(u as f32, v as f32);
            let end = specular_chain(&scene.world, sl.rig.ir.position, dir, Band::Ir, 8).unwrap();
            if end.interfaces > 0 || scene.world.label(end.hit.prim) != Label::Table {
                continue;
            }
            let got = ir.values[(v * IR_W + u) as usize];
            if let Some(old) = former_dry_value(&scene, u, v) {
                assert_eq!(got.to_bits(), old.to_bits(), "({u}, {v}): {got} vs {old}");
                table += 1;
            }
        }
    }
    eprintln!("mug of water: {table} table pixels equal the former formula bit for bit");
    assert!(table > 300, "{table}");
}
