//! The IR camera's image of the projected pattern.
//!
//! Per IR pixel and sub-pixel sample: the camera ray is followed through clear interfaces to the
//! diffuse point P it sees, P is connected to the projector explicitly (through the free surface
//! where P is under the liquid), and the pixel value is
//! `peak · pattern(x_p, y_p) · T_projector · T_camera · albedo · cos θ_P / d²  +  ambient · albedo · T_camera`,
//! with Landau, Choo & Beling's (2016) noise: multiplicative speckle ~ Gamma(4.54, 0.196) drawn
//! once per projected dot per frame (their simulator scales each dot's light by one factor; a
//! factor per camera pixel would also deform the dots), and detector noise ~ N(−0.126, 10.4)
//! per pixel. Ambient light is incoherent and carries no speckle. The reference image has
//! neither. Values are 10-bit units (0–1023) as floats.
//!
//! The sub-pixel samples sit at the centres of a `rgb::grid` of cells (a midpoint rule, not
//! jittered): a sensor pixel integrates its light without Monte Carlo noise, and the matcher
//! would read such noise as image noise.

use super::projector::Pattern;
use super::rgb::grid;
use super::rig::Rig;
use crate::depth::ideal::trace_pixel;
use crate::geometry::FreeSurface;
use crate::gpu_types::material_kind;
use crate::rng::{stream, SampleRng};
use crate::trace::Hit;
use crate::world::World;
use rayon::prelude::*;

/// Radiometry and noise of the IR camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrSettings {
    /// Samples per IR pixel (stratified over the pixel).
    pub spp: u32,
    /// Seed of the noise.
    pub seed: u32,
    /// Frame index (part of the noise key).
    pub frame: u32,
    /// Value, 10-bit units, of a full-intensity dot on a white (albedo 1) surface facing the
    /// projector at 1 m.
    pub peak_at_1m: f32,
    /// Ambient IR on a white surface, 10-bit units.
    pub ambient: f32,
    /// Apply speckle and detector noise.
    pub noise: bool,
}

/// An IR image, row-major, 10-bit units as floats.
#[derive(Clone, Debug, PartialEq)]
pub struct IrImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixel values, 10-bit units (0–1023).
    pub values: Vec<f32>,
}

impl IrImage {
    /// The image as 16-bit values (10-bit units × 64, the full 16-bit range) for `ir.png`.
    pub fn to_u16(&self) -> Vec<u16> {
        self.values
            .iter()
            .map(|v| (v * 64.0).round().clamp(0.0, 65535.0) as u16)
            .collect()
    }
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

/// The speckle factors of `dots` dots in frame `frame` of a render seeded `seed`: dot k's
/// factor is Gamma(4.54, 0.196) drawn from the stream (seed, frame, k, SPECKLE).
pub fn speckle(dots: u32, seed: u32, frame: u32) -> Vec<f32> {
    (0..dots)
        .into_par_iter()
        .map(|dot| {
            let mut rng = SampleRng::new(seed, frame, dot, stream::SPECKLE);
            gamma(SPECKLE_SHAPE, &mut rng) * SPECKLE_SCALE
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
    let Some(path) = trace_pixel(world, surface, rig, u, v) else {
        return 0.0;
    };
    let albedo = ir_albedo(world, &path.end.hit);
    let t_cam = path.end.throughput.x;
    let mut value = settings.ambient * albedo * t_cam;
    if let Some(light) = path.light {
        let d = rig.ir.rotation.transpose() * light.dir_from_source;
        if d.z > 0.0 {
            let (x, y) = (d.x / d.z, d.y / d.z);
            let p = match speckle {
                Some(f) => pattern.sample_speckled(x, y, f),
                None => pattern.sample(x, y),
            };
            let cos = path.end.hit.normal.dot(-light.dir_at_p).max(0.0);
            value += settings.peak_at_1m * p * light.transmittance * t_cam * albedo * cos
                / (light.path_m * light.path_m);
        }
    }
    value
}

/// Centre of sample cell `s` of the `spp` cells of a pixel (the `rgb::grid` layout), as a
/// fraction of the pixel: the midpoint rule over dots that are smooth at the pixel scale.
pub fn cell_centre(s: u32, spp: u32) -> (f32, f32) {
    let (nx, ny) = grid(spp);
    let (cx, cy) = (s % nx, (s / nx) % ny);
    ((cx as f32 + 0.5) / nx as f32, (cy as f32 + 0.5) / ny as f32)
}

/// Renders the IR image.
pub fn render(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
) -> IrImage {
    let k = rig.ir.intrinsics;
    let factors = settings
        .noise
        .then(|| speckle(pattern.dots(), settings.seed, settings.frame));
    let factors = factors.as_deref();
    let values = (0..k.height)
        .into_par_iter()
        .flat_map_iter(|v| {
            (0..k.width).map(move |u| {
                let pixel = v * k.width + u;
                let mut sum = 0.0;
                for s in 0..settings.spp {
                    let (du, dv) = cell_centre(s, settings.spp);
                    sum += radiance(
                        world,
                        surface,
                        rig,
                        pattern,
                        settings,
                        factors,
                        u as f32 - 0.5 + du,
                        v as f32 - 0.5 + dv,
                    );
                }
                let clean = sum / settings.spp as f32;
                if settings.noise {
                    let mut rng =
                        SampleRng::new(settings.seed, settings.frame, pixel, stream::IR_NOISE);
                    add_detector_noise(clean, &mut rng)
                } else {
                    clean.clamp(0.0, 1023.0)
                }
            })
        })
        .collect();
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

    #[test]
    fn the_speckle_factors_follow_landaus_gamma_and_are_keyed_by_frame() {
        let f = speckle(30_000, 7, 2);
        let n = f.len() as f64;
        let mean = f.iter().map(|&x| x as f64).sum::<f64>() / n;
        let var = f.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
        let (k, theta) = (SPECKLE_SHAPE as f64, SPECKLE_SCALE as f64);
        assert!((mean / (k * theta) - 1.0).abs() < 0.01, "mean {mean}");
        assert!(
            (var / (k * theta * theta) - 1.0).abs() < 0.04,
            "variance {var}"
        );
        assert_eq!(f, speckle(30_000, 7, 2));
        let other = speckle(30_000, 7, 3);
        let same = f.iter().zip(&other).filter(|(a, b)| a == b).count();
        assert!(same < 10, "{same} equal factors in another frame");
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
