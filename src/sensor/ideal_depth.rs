//! `ideal` depth: the disparity taken straight from the traced projector coordinates of each IR
//! pixel (quantised, no matching). Fast, and the oracle for the block matcher. It traces rays, so
//! it lives with the sensor's light [`connection`](super::connection), not with the pure image
//! algorithms of [`crate::depth`].
//!
//! Per pixel: the IR camera's ray is followed through clear interfaces to the diffuse point P it
//! sees; P is connected to the projector (explicit specular connection through the free surface);
//! the projector ray's normalised image x gives the disparity f·(x_c − x_p), as the sensor would
//! measure it by matching along the row. Pixels whose projector row differs from the camera row by
//! more than `max_row_mismatch_px`, that the projector does not light, or whose depth falls outside
//! the range read 0.

use super::connection::{connect, Connection};
use super::rig::Rig;
use crate::depth::DepthImage;
use crate::geometry::FreeSurface;
use crate::gpu_types::MEDIUM_LIQUID;
use crate::trace::{specular_chain, Band, ChainEnd};
use crate::world::World;
use glam::Vec3;
use rayon::prelude::*;

/// What the IR pixel (u, v) sees of the projector: the diffuse point and its connection.
#[derive(Clone, Copy, Debug)]
pub struct PixelPath {
    /// The camera ray's end on a diffuse surface.
    pub end: ChainEnd,
    /// The projector's light at that point, if it gets there.
    pub light: Option<Connection>,
}

/// Traces IR pixel (u, v) (continuous coordinates) to its diffuse point and the projector.
pub fn trace_pixel(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    u: f32,
    v: f32,
) -> Option<PixelPath> {
    trace_ray(world, surface, rig, rig.ir.ray_direction(u, v))
}

/// [`trace_pixel`] for the IR camera's unit ray direction `dir` (callers that trace a whole row
/// compute the row's directions first, in one vectorisable pass).
pub fn trace_ray(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    dir: Vec3,
) -> Option<PixelPath> {
    let end = specular_chain(world, rig.ir.position, dir, Band::Ir, 8)?;
    let in_liquid = end.hit.incoming_medium(world) == MEDIUM_LIQUID;
    let light = connect(
        world,
        surface,
        end.hit.point,
        end.hit.normal,
        in_liquid,
        rig.projector,
        Band::Ir,
    )
    .filter(|c| end.hit.normal.dot(-c.dir_at_p) > 0.0);
    Some(PixelPath { end, light })
}

/// The sensor's depth at pixel (u, v) from the traced projector coordinates, 0 if none.
pub fn pixel_depth(world: &World, surface: Option<&FreeSurface>, rig: &Rig, u: u32, v: u32) -> f32 {
    let light = trace_pixel(world, surface, rig, u as f32, v as f32).and_then(|p| p.light);
    light_depth(rig, u, v, light.map(|l| l.dir_from_source))
}

/// The depth pixel (u, v) reads when the projector's ray leaving along `dir_from_source` lights
/// what it sees (0 for `None`, a row mismatch or a depth out of range).
pub fn light_depth(rig: &Rig, u: u32, v: u32, dir_from_source: Option<Vec3>) -> f32 {
    let Some(dir_from_source) = dir_from_source else {
        return 0.0;
    };
    let k = rig.ir.intrinsics;
    let d = rig.ir.rotation.transpose() * dir_from_source;
    if d.z <= 0.0 {
        return 0.0;
    }
    let (xp, yp) = (d.x / d.z, d.y / d.z);
    let (xc, yc) = ((u as f32 - k.cx) / k.fx, (v as f32 - k.cy) / k.fy);
    if (k.fy * (yc - yp)).abs() > rig.params.max_row_mismatch_px {
        return 0.0; // the pattern arrives on another row: the row-wise matcher finds nothing
    }
    let disparity = k.fx * (xc - xp) - k.fx * rig.params.baseline_m / rig.params.z_ref_m;
    let z = rig.depth_from_disparity(rig.quantise(disparity));
    if (rig.params.min_range_m..=rig.params.max_range_m).contains(&z) {
        z
    } else {
        0.0
    }
}

/// The ideal depths of some pixels of a frame, known without tracing them (a sequence's static
/// pixels, `sensor::static_samples`).
pub trait KnownDepths: Sync {
    /// The depth of pixel (u, v), metres (0: none), or `None` when it must be traced.
    fn depth(&self, u: u32, v: u32) -> Option<f32>;

    /// Whether these depths are an image's of `width` x `height` pixels.
    fn fits(&self, width: u32, height: u32) -> bool;
}

/// The whole `ideal` depth image: [`pixel_depth`] of every pixel, a row at a time in three
/// passes (ray directions, traces, depths) so that the short arithmetic chains before and after
/// each trace run back to back instead of stalling it.
pub fn render(world: &World, surface: Option<&FreeSurface>, rig: &Rig) -> DepthImage {
    render_with(world, surface, rig, None)
}

/// [`render`] of a sequence's frame, taking the depths that `known` holds from it instead of
/// tracing them again (the same values).
pub fn render_with(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    known: Option<&dyn KnownDepths>,
) -> DepthImage {
    let k = rig.ir.intrinsics;
    let width = k.width as usize;
    let known = known.filter(|d| d.fits(k.width, k.height));
    let mut z = vec![0.0f32; width * k.height as usize];
    if let Some(known) = known {
        z.par_chunks_mut(width.max(1))
            .enumerate()
            .for_each(|(v, row)| {
                let v = v as u32;
                for (u, out) in row.iter_mut().enumerate() {
                    let u = u as u32;
                    *out = known
                        .depth(u, v)
                        .unwrap_or_else(|| pixel_depth(world, surface, rig, u, v));
                }
            });
        return DepthImage {
            width: k.width,
            height: k.height,
            z,
        };
    }
    z.par_chunks_mut(width.max(1)).enumerate().for_each_init(
        || (Vec::with_capacity(width), Vec::with_capacity(width)),
        |(dirs, lights), (v, row)| {
            let v = v as u32;
            dirs.clear();
            dirs.extend((0..k.width).map(|u| rig.ir.ray_direction(u as f32, v as f32)));
            lights.clear();
            lights.extend(dirs.iter().map(|&dir| {
                trace_ray(world, surface, rig, dir)
                    .and_then(|p| p.light)
                    .map(|l| l.dir_from_source)
            }));
            for (u, (out, light)) in row.iter_mut().zip(lights.iter()).enumerate() {
                *out = light_depth(rig, u as u32, v, *light);
            }
        },
    );
    DepthImage {
        width: k.width,
        height: k.height,
        z,
    }
}
