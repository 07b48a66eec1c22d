//! The IR camera's image of the projected pattern.
//!
//! Per IR pixel and sub-pixel sample: the camera ray is followed through clear interfaces to the
//! diffuse point P it sees, P is connected to the projector explicitly (through the free surface
//! where P is under the liquid), and the pixel value is
//! `peak · pattern(x_p, y_p) · T_projector · T_camera · albedo · cos θ_P / A_tube  +  ambient · albedo · T_camera`,
//! where A_tube is the projector's ray-tube cross-section at P per steradian (d² in air, narrowed
//! or stretched by refraction through the surface: [`super::connection::ray_tube_section`]) and
//! T_camera includes the n² law of radiance leaving the liquid (docs/radiometry.md), with Landau,
//! Choo & Beling's (2016) noise: each projected dot's light is scaled by one factor (their
//! simulator does the same; a factor per camera pixel would also deform the dots) whose
//! spread is Landau's Gamma(4.54, 0.196), and detector noise ~ N(−0.126, 10.4) is added per
//! pixel. Ambient light is incoherent and carries no speckle. Values are 10-bit units (0–1023)
//! as floats.
//!
//! ## Which part of the dot-brightness spread the matcher sees
//! Landau fitted the Gamma to the dot brightness of a real IR image, so it holds two parts:
//! - the projector's own, fixed dot-to-dot spread (the diffractive element's efficiency per
//!   order, the laser's profile): a property of the device, recorded in the factory reference
//!   image as well, so that it never reaches the matcher as noise ([`projector_dot_factors`]);
//! - what changes from frame to frame and from the reference to the scene (the speckle of the
//!   surface a dot lands on, the laser's power), of contrast `speckle_contrast`
//!   ([`frame_dot_factors`]).
//!
//! The product keeps Landau's mean and variance: (1 + C²_Landau) = (1 + C²_projector)·(1 + C²_frame),
//! C²_Landau = 1/4.54. Nothing we have measures the split; `speckle_contrast` (default 0.25) is
//! calibrated so that the block-matched depth of a white wall at 0.6–3 m has Nguyen, Izadi &
//! Lovell's (2012) axial noise (geometric mean of the ratio ≈ 1; `tests/it/block_matching.rs`).
//! With all of Landau's spread per frame (0.469) the simulated depth is about twice as noisy as
//! the device at 2–3 m.
//!
//! The reference image carries the projector's dot factors and no frame noise: the device stores
//! it once, averaged at calibration.
//!
//! The sub-pixel samples sit at the centres of a `rgb::grid` of cells (a midpoint rule, not
//! jittered): a sensor pixel integrates its light without Monte Carlo noise, and the matcher
//! would read such noise as image noise.

use super::ideal_depth::{trace_ray, PixelPath};
use super::kept::Kept;
use super::projector::Pattern;
use super::rgb::grid;
use super::rig::Rig;
use crate::depth::IrImage;
use crate::geometry::FreeSurface;
use crate::gpu_types::material_kind;
use crate::rng::{stream, SampleRng};
use crate::trace::Hit;
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::Arc;

/// Radiometry and noise of the IR camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrSettings {
    /// Samples per IR pixel (stratified over the pixel).
    pub spp: u32,
    /// Seed of the noise.
    pub seed: u32,
    /// Value, 10-bit units, of a full-intensity dot on a white (albedo 1) surface facing the
    /// projector at 1 m.
    pub peak_at_1m: f32,
    /// Ambient IR on a white surface, 10-bit units.
    pub ambient: f32,
    /// Apply the dot-brightness spread and detector noise.
    pub noise: bool,
    /// Seed of the projector's fixed dot factors (the pattern's seed: a property of the device).
    pub pattern_seed: u32,
    /// Contrast (std/mean) of the per-frame part of a dot's brightness factor, in
    /// [0, [`landau_contrast`]]; the rest of Landau's spread is the projector's.
    pub speckle_contrast: f32,
}

/// IR albedo of the diffuse surface at `hit`.
pub fn ir_albedo(world: &World, hit: &Hit) -> f32 {
    let info = world.tri_info[hit.prim];
    let m = &world.materials[info.material as usize];
    if m.kind == material_kind::INTERFACE {
        world.media[hit.outgoing_medium(world) as usize].albedo_ir
    } else {
        m.albedo_ir
    }
}

/// Landau's speckle: Gamma shape and scale of a dot's brightness factor.
pub const SPECKLE_SHAPE: f32 = 4.54;
/// See [`SPECKLE_SHAPE`].
pub const SPECKLE_SCALE: f32 = 0.196;
/// Landau's detector noise: mean, 10-bit units.
pub const DETECTOR_MEAN: f32 = -0.126;
/// Landau's detector noise: standard deviation, 10-bit units.
pub const DETECTOR_SIGMA: f32 = 10.4;

/// Contrast (std/mean) of Landau's dot-brightness factor: 1/√4.54 ≈ 0.469.
pub fn landau_contrast() -> f32 {
    SPECKLE_SHAPE.sqrt().recip()
}

/// Squared contrast of the projector's fixed dot factors once `frame_contrast` of Landau's spread
/// is per frame: (1 + 1/4.54)/(1 + C²_frame) − 1 (0 when the frame takes it all).
fn projector_contrast_sq(frame_contrast: f32) -> f32 {
    ((1.0 + 1.0 / SPECKLE_SHAPE) / (1.0 + frame_contrast * frame_contrast) - 1.0).max(0.0)
}

/// A Gamma variate of mean `mean` and contrast² `contrast_sq` (exactly `mean` for contrast 0).
fn gamma_with(mean: f32, contrast_sq: f32, rng: &mut SampleRng) -> f32 {
    if contrast_sq <= 1e-6 {
        return mean;
    }
    let shape = 1.0 / contrast_sq;
    gamma(shape, rng) * mean / shape
}

/// The projector's fixed brightness factor of each of `dots` dots: Gamma with Landau's mean
/// (0.890) and the part of his variance that `settings.speckle_contrast` leaves to the device,
/// drawn from the stream (pattern seed, 0, dot, PROJECTOR_DOT). The same in the reference image
/// and in every frame.
pub fn projector_dot_factors(dots: u32, settings: &IrSettings) -> Vec<f32> {
    let mean = SPECKLE_SHAPE * SPECKLE_SCALE;
    let c2 = projector_contrast_sq(settings.speckle_contrast);
    (0..dots)
        .into_par_iter()
        .map(|dot| {
            let mut rng = SampleRng::new(settings.pattern_seed, 0, dot, stream::PROJECTOR_DOT);
            gamma_with(mean, c2, &mut rng)
        })
        .collect()
}

/// [`projector_dot_factors`], made once per process for each (dots, pattern seed, contrast): they
/// are the device's, the same in every frame (drawing them again took a third of the per-frame
/// factors' time). The last [`KEPT_DOT_FACTORS`] are kept.
fn kept_projector_dot_factors(dots: u32, settings: &IrSettings) -> Arc<Vec<f32>> {
    static MADE: Kept<(u32, u32, u32), Vec<f32>> = Kept::new(KEPT_DOT_FACTORS);
    let key = (
        dots,
        settings.pattern_seed,
        settings.speckle_contrast.to_bits(),
    );
    MADE.get_or_make(key, || projector_dot_factors(dots, settings))
}

/// Projector dot factors kept per process (one per sensor configuration in use).
const KEPT_DOT_FACTORS: usize = 4;

/// The brightness factors of `dots` dots in frame `frame`: the projector's fixed factor times a
/// per-frame Gamma of mean 1 and contrast `settings.speckle_contrast`, drawn from the stream
/// (seed, frame, dot, SPECKLE). Their mean and variance are Landau's.
pub fn frame_dot_factors(dots: u32, settings: &IrSettings, frame: u32) -> Vec<f32> {
    let c2 = settings.speckle_contrast * settings.speckle_contrast;
    kept_projector_dot_factors(dots, settings)
        .par_iter()
        .enumerate()
        .map(|(dot, &fixed)| {
            let mut rng = SampleRng::new(settings.seed, frame, dot as u32, stream::SPECKLE);
            fixed * gamma_with(1.0, c2, &mut rng)
        })
        .collect()
}

/// Value of the IR ray through continuous pixel position (u, v) before detector noise; the
/// dots are scaled by `speckle` (per-dot factors) when given.
#[allow(clippy::too_many_arguments)]
pub fn radiance(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
    speckle: Option<&[f32]>,
    u: f32,
    v: f32,
) -> f32 {
    let dir = rig.ir.ray_direction(u, v);
    radiance_along(world, surface, rig, pattern, settings, speckle, dir)
}

/// [`radiance`] of the IR camera's ray along unit `dir`.
#[allow(clippy::too_many_arguments)]
pub fn radiance_along(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
    speckle: Option<&[f32]>,
    dir: Vec3,
) -> f32 {
    seen_along(world, surface, rig, dir).map_or(0.0, |s| s.value(pattern, settings, speckle))
}

/// What the IR camera's ray along unit `dir` sees, or `None` when it escapes: the geometry of its
/// light, which a frame's pattern and noise then turn into a value ([`Seen::value`]).
pub fn seen_along(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    dir: Vec3,
) -> Option<Seen> {
    let path = trace_ray(world, surface, rig, dir)?;
    Some(seen_on(world, rig, &path))
}

/// [`Seen`] of a traced IR path.
pub fn seen_on(world: &World, rig: &Rig, path: &PixelPath) -> Seen {
    let dot = path.light.and_then(|light| {
        let d = rig.ir.rotation.transpose() * light.dir_from_source;
        (d.z > 0.0).then(|| DotLight {
            x: d.x / d.z,
            y: d.y / d.z,
            transmittance: light.transmittance,
            cos: path.end.hit.normal.dot(-light.dir_at_p).max(0.0),
            tube_section_m2_sr: light.tube_section_m2_sr,
        })
    });
    Seen {
        albedo: ir_albedo(world, &path.end.hit),
        t_cam: path.end.throughput.x,
        dot,
    }
}

/// The diffuse point an IR sample sees, as far as its value needs it: everything but the
/// pattern's dot factors and the detector noise, which change from frame to frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// IR albedo of the diffuse surface.
    pub albedo: f32,
    /// Radiance throughput from the point back to the camera (Fresnel, absorption, n² law).
    pub t_cam: f32,
    /// The projector's light at the point, when it gets there from in front of the projector.
    pub dot: Option<DotLight>,
}

/// The projector's light at a diffuse point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DotLight {
    /// Normalised projector image coordinates of the ray that lights the point.
    pub x: f32,
    /// See `x`.
    pub y: f32,
    /// Fresnel transmission and absorption from the projector to the point.
    pub transmittance: f32,
    /// Cosine of the light's incidence at the point.
    pub cos: f32,
    /// Ray-tube cross-section at the point per steradian at the projector, m²/sr.
    pub tube_section_m2_sr: f32,
}

impl Seen {
    /// The sample's value before detector noise, 10-bit units: ambient plus the pattern's light,
    /// its dots scaled by `speckle` (per-dot factors) when given.
    pub fn value(&self, pattern: &Pattern, settings: &IrSettings, speckle: Option<&[f32]>) -> f32 {
        let (albedo, t_cam) = (self.albedo, self.t_cam);
        let mut value = settings.ambient * albedo * t_cam;
        if let Some(dot) = self.dot {
            let p = match speckle {
                Some(f) => pattern.sample_speckled(dot.x, dot.y, f),
                None => pattern.sample(dot.x, dot.y),
            };
            value += settings.peak_at_1m * p * dot.transmittance * t_cam * albedo * dot.cos
                / dot.tube_section_m2_sr;
        }
        value
    }
}

/// Centre of sample cell `s` of the `spp` cells of a pixel (the `rgb::grid` layout), as a
/// fraction of the pixel: the midpoint rule over dots that are smooth at the pixel scale.
pub fn cell_centre(s: u32, spp: u32) -> (f32, f32) {
    let (nx, ny) = grid(spp);
    let (cx, cy) = (s % nx, (s / nx) % ny);
    ((cx as f32 + 0.5) / nx as f32, (cy as f32 + 0.5) / ny as f32)
}

/// Unit direction of the IR camera's sample at `cell` (a [`cell_centre`]) of pixel (u, v).
#[inline]
pub fn sample_direction(rig: &Rig, (du, dv): (f32, f32), u: u32, v: u32) -> Vec3 {
    rig.ir
        .ray_direction(u as f32 - 0.5 + du, v as f32 - 0.5 + dv)
}

/// Renders the IR image of frame `frame` (the frame index is part of the noise key).
pub fn render(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
    frame: u32,
) -> IrImage {
    render_frame(world, surface, rig, pattern, settings, frame, None)
}

/// What some IR samples of a frame see, known without tracing them (a sequence's static samples,
/// `sensor::static_samples`).
pub trait KnownSamples: Sync {
    /// What sample `s` of pixel (u, v) sees (`Some(None)`: its ray escapes), or `None` when it
    /// must be traced.
    fn seen(&self, u: u32, v: u32, s: u32) -> Option<Option<Seen>>;

    /// Whether these samples are an IR image's of `width` x `height` pixels at `spp`.
    fn fits(&self, width: u32, height: u32, spp: u32) -> bool;
}

/// [`render`] of a sequence's frame, taking what its `still` samples see from them instead of
/// tracing it again (the same values).
pub fn render_frame(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
    frame: u32,
    still: Option<&dyn KnownSamples>,
) -> IrImage {
    let factors = settings
        .noise
        .then(|| frame_dot_factors(pattern.dots(), settings, frame));
    render_with(
        world,
        surface,
        rig,
        pattern,
        settings,
        factors.as_deref(),
        settings.noise.then_some(frame),
        still,
    )
}

/// Renders the sensor's reference image of `world` (the calibration plane): the projector's fixed
/// dot factors when `settings.noise` is on, and no frame noise.
pub fn render_reference(
    world: &World,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
) -> IrImage {
    let factors = settings
        .noise
        .then(|| kept_projector_dot_factors(pattern.dots(), settings));
    render_with(
        world,
        None,
        rig,
        pattern,
        settings,
        factors.as_ref().map(|f| f.as_slice()),
        None,
        None,
    )
}

/// The IR image with each dot scaled by `factors` (none: every dot whole) and, with
/// `detector_noise_frame`, Landau's detector noise keyed by that frame index; the `still`
/// samples are not traced again.
#[allow(clippy::too_many_arguments)]
fn render_with(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
    factors: Option<&[f32]>,
    detector_noise_frame: Option<u32>,
    still: Option<&dyn KnownSamples>,
) -> IrImage {
    let k = rig.ir.intrinsics;
    let (width, spp) = (k.width as usize, settings.spp as usize);
    let cells: Vec<(f32, f32)> = (0..settings.spp)
        .map(|s| cell_centre(s, settings.spp))
        .collect();
    let still = still.filter(|st| st.fits(k.width, k.height, settings.spp));
    let mut values = vec![0.0f32; width * k.height as usize];
    // A row at a time: first every sample's ray direction (one vectorisable pass), then the
    // traces, so that the arithmetic before each trace does not stall it. The sum over a pixel's
    // samples runs in the same order as [`radiance`] pixel by pixel: the result is the same.
    // With `still`, only the samples it does not hold get a direction, one by one (the same
    // arithmetic per sample as the row's pass).
    values
        .par_chunks_mut(width.max(1))
        .enumerate()
        .for_each_init(
            || Vec::with_capacity(width * spp),
            |dirs, (v, row)| {
                let v = v as u32;
                dirs.clear();
                if still.is_none() {
                    dirs.extend((0..k.width).flat_map(|u| {
                        cells
                            .iter()
                            .map(move |&cell| sample_direction(rig, cell, u, v))
                    }));
                }
                for (u, out) in row.iter_mut().enumerate() {
                    let u = u as u32;
                    let pixel = v * k.width + u;
                    let mut sum = 0.0;
                    for (s, &cell) in cells.iter().enumerate() {
                        let seen = match still {
                            Some(st) => st.seen(u, v, s as u32).unwrap_or_else(|| {
                                seen_along(world, surface, rig, sample_direction(rig, cell, u, v))
                            }),
                            None => seen_along(world, surface, rig, dirs[u as usize * spp + s]),
                        };
                        sum += seen.map_or(0.0, |seen| seen.value(pattern, settings, factors));
                    }
                    let clean = sum / settings.spp as f32;
                    *out = if let Some(frame) = detector_noise_frame {
                        let mut rng = SampleRng::new(settings.seed, frame, pixel, stream::IR_NOISE);
                        add_detector_noise(clean, &mut rng)
                    } else {
                        clean.clamp(0.0, 1023.0)
                    };
                }
            },
        );
    IrImage {
        width: k.width,
        height: k.height,
        values,
    }
}

/// Detector noise N(−0.126, 10.4) (10-bit units) on a pixel value, clipped to 10 bits.
pub fn add_detector_noise(value: f32, rng: &mut SampleRng) -> f32 {
    (value + (DETECTOR_MEAN + DETECTOR_SIGMA * rng.next_gaussian())).clamp(0.0, 1023.0)
}

/// A Gamma(shape, 1) variate (Marsaglia & Tsang 2000), shape ≥ 1, drawn from the counter-based
/// stream so that every draw is keyed like the rest of the noise (rand_distr draws from its own
/// generators).
pub fn gamma(shape: f32, rng: &mut SampleRng) -> f32 {
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = rng.next_gaussian();
        let v = (1.0 + c * x).powi(3);
        if v <= 0.0 {
            continue;
        }
        let u = rng.next_f32().max(1e-12);
        // Marsaglia & Tsang's squeeze accepts ~98 % of draws without the logarithms; the full
        // test decides the rest (the same draws, the same decisions).
        let x2 = x * x;
        if u < 1.0 - 0.0331 * x2 * x2 || u.ln() < 0.5 * x2 + d - d * v + d * v.ln() {
            return d * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(speckle_contrast: f32) -> IrSettings {
        IrSettings {
            spp: 1,
            seed: 7,
            peak_at_1m: 2000.0,
            ambient: 20.0,
            noise: true,
            pattern_seed: 3,
            speckle_contrast,
        }
    }

    /// (mean, variance) of `x`.
    fn moments(x: &[f32]) -> (f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
        let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
        (mean, var)
    }

    #[test]
    fn the_dot_factors_keep_landaus_gamma_whatever_the_split() {
        let (k, theta) = (SPECKLE_SHAPE as f64, SPECKLE_SCALE as f64);
        for c in [0.0, 0.25, landau_contrast()] {
            let s = settings(c);
            let (mean, var) = moments(&frame_dot_factors(30_000, &s, 2));
            assert!((mean / (k * theta) - 1.0).abs() < 0.01, "{c}: mean {mean}");
            assert!(
                (var / (k * theta * theta) - 1.0).abs() < 0.05,
                "{c}: variance {var}"
            );
        }
        // All of it per frame: the projector's factors are Landau's mean, each the same.
        let fixed = projector_dot_factors(1000, &settings(landau_contrast()));
        assert!(
            fixed.iter().all(|&f| (f - 0.889_84).abs() < 1e-4),
            "{}",
            fixed[0]
        );
    }

    #[test]
    fn the_projector_part_is_fixed_and_the_frame_part_has_the_set_contrast() {
        let s = settings(0.25);
        let fixed = projector_dot_factors(30_000, &s);
        // The device's: the same for every frame and render seed, another pattern seed changes it.
        assert_eq!(
            fixed,
            projector_dot_factors(30_000, &IrSettings { seed: 99, ..s })
        );
        let other = projector_dot_factors(
            30_000,
            &IrSettings {
                pattern_seed: 4,
                ..s
            },
        );
        assert!(fixed.iter().zip(&other).filter(|(a, b)| a == b).count() < 10);
        // Its contrast²: (1 + 1/4.54)/(1 + 0.25²) − 1 = 0.1491.
        let (m, v) = moments(&fixed);
        assert!((v / (m * m) / 0.1491 - 1.0).abs() < 0.05, "{}", v / (m * m));
        // Per frame: the ratio to the fixed factor has mean 1 and contrast 0.25, and changes with
        // the frame; the same frame draws the same factors.
        let f2 = frame_dot_factors(30_000, &s, 2);
        let ratio: Vec<f32> = f2.iter().zip(&fixed).map(|(a, b)| a / b).collect();
        let (m, v) = moments(&ratio);
        assert!(
            (m - 1.0).abs() < 0.01 && (v.sqrt() / 0.25 - 1.0).abs() < 0.03,
            "{m} {v}"
        );
        assert_eq!(f2, frame_dot_factors(30_000, &s, 2));
        let f3 = frame_dot_factors(30_000, &s, 3);
        assert!(f2.iter().zip(&f3).filter(|(a, b)| a == b).count() < 10);
        // No per-frame part: every frame is the projector's pattern.
        let s0 = settings(0.0);
        assert_eq!(
            frame_dot_factors(500, &s0, 9),
            projector_dot_factors(500, &s0)
        );
    }

    #[test]
    fn the_samples_sit_at_the_centres_of_the_grid_cells() {
        let cells: Vec<_> = (0..4).map(|s| cell_centre(s, 4)).collect();
        assert_eq!(
            cells,
            [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)]
        );
        assert_eq!(cell_centre(0, 1), (0.5, 0.5));
        let mean = (0..6)
            .map(|s| cell_centre(s, 6))
            .fold((0.0, 0.0), |a, c| (a.0 + c.0 / 6.0, a.1 + c.1 / 6.0));
        assert!((mean.0 - 0.5f32).abs() < 1e-6 && (mean.1 - 0.5f32).abs() < 1e-6);
    }
}
