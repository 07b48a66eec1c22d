//! The IR camera's image of the projected pattern.
//!
//! Per IR pixel and sub-pixel sample: the camera ray is followed through clear interfaces to the
//! diffuse point P it sees, P is connected to the projector explicitly (through the free surface
//! where P is under the liquid), and the pixel value is
//! `peak · pattern(x_p, y_p) · T_projector · T_camera · albedo · cos θ_P / d²  +  ambient · albedo · T_camera`,
//! then multiplicative speckle ~ Gamma(4.54, 0.196) and detector noise ~ N(−0.126, 10.4) in
//! 10-bit units (Landau, Choo & Beling 2016). Values are 10-bit units (0–1023) as floats.

use super::projector::Pattern;
use super::rgb::stratified;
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

/// Noise-free value of the IR ray through continuous pixel position (u, v).
pub fn radiance(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    pattern: &Pattern,
    settings: &IrSettings,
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
            let p = pattern.sample(d.x / d.z, d.y / d.z);
            let cos = path.end.hit.normal.dot(-light.dir_at_p).max(0.0);
            value += settings.peak_at_1m * p * light.transmittance * t_cam * albedo * cos
                / (light.path_m * light.path_m);
        }
    }
    value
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
    let values = (0..k.height)
        .into_par_iter()
        .flat_map_iter(|v| {
            (0..k.width).map(move |u| {
                let pixel = v * k.width + u;
                let mut sum = 0.0;
                for s in 0..settings.spp {
                    let mut rng = SampleRng::new(settings.seed, settings.frame, pixel, s);
                    let (du, dv) = stratified(s, settings.spp, &mut rng);
                    sum += radiance(
                        world,
                        surface,
                        rig,
                        pattern,
                        settings,
                        u as f32 - 0.5 + du,
                        v as f32 - 0.5 + dv,
                    );
                }
                let clean = sum / settings.spp as f32;
                if settings.noise {
                    let mut rng =
                        SampleRng::new(settings.seed, settings.frame, pixel, stream::IR_NOISE);
                    add_noise(clean, &mut rng)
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

/// Speckle (multiplicative, Gamma(4.54, 0.196)) and detector noise (N(−0.126, 10.4)), 10-bit.
pub fn add_noise(value: f32, rng: &mut SampleRng) -> f32 {
    let speckle = gamma(4.54, rng) * 0.196;
    (value * speckle + (-0.126 + 10.4 * rng.next_gaussian())).clamp(0.0, 1023.0)
}

/// A Gamma(shape, 1) variate (Marsaglia & Tsang 2000), shape ≥ 1, drawn from the counter-based
/// stream so that CPU and GPU agree (rand_distr draws from its own generators).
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
