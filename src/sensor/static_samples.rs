//! The IR samples, and the ideal depths, of a sequence's frame that see what the frame before
//! saw.
//!
//! Once the push has ended, only the liquid's surface moves: the container stands still, and of
//! its triangles only the band the waterline sweeps is split anew each frame. An IR sample whose
//! camera ray reaches a diffuse point without crossing a clear interface, and whose segments
//! from the camera to that point and from there to the projector both stay clear of the box
//! around what changes ([`ChangingBox`]), sees the same point, lit by the same projector ray, in
//! every frame with that box. Such samples are traced once ([`StaticSamples::trace`]); each
//! frame then only looks up their dot factors and adds its noise ([`super::ir::Seen::value`]),
//! which gives the very numbers the traced path would: the same operations on the same values
//! (`tests/it/sequence_static.rs` compares whole frames bit for bit, and shows that a box which
//! misses what moves makes them differ). In the sequence benchmark (`slosh_bench_qvga.toml`)
//! 92 % of a frame's samples are static, and the IR image takes half the time
//! (docs/performance.md). The ideal depth of a pixel whose light stays clear of the box is the
//! same in every such frame too ([`StaticDepths`]).

use super::ideal_depth::{light_depth, trace_ray, KnownDepths, PixelPath};
use super::ir::{cell_centre, sample_direction, seen_on, KnownSamples, Seen};
use super::rig::Rig;
use crate::geometry::FreeSurface;
use crate::world::World;
use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::ray::Ray;
use rayon::prelude::*;

/// A box, metres, around everything that may differ between a sequence's frames that share it
/// (the waterline's band of the standing container and the surfaces it holds), with a margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChangingBox(Aabb);

/// Margin added on every side of a [`ChangingBox`], metres: far above the rounding of the moved
/// vertices and of the box test itself, far below a container's size.
const MARGIN_M: f32 = 1e-3;

impl ChangingBox {
    /// The box from `min` to `max` (metres), grown by the margin.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        let m = Vec3A::splat(MARGIN_M);
        ChangingBox(Aabb::new(Vec3A::from(min) - m, Vec3A::from(max) + m))
    }

    /// Whether the segment from `a` to `b` comes into the box (a slab test with the ray's
    /// inverse direction; a start inside the box counts).
    pub fn meets_segment(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let len = d.length();
        if len <= 0.0 {
            return self.0.contains_point(a.into());
        }
        let ray = Ray::new(a.into(), (d / len).into(), 0.0, len);
        self.0.intersect_ray(&ray) <= len
    }

    /// Whether the ray from `origin` along unit `dir` comes into the box anywhere.
    pub fn meets_ray(&self, origin: Vec3, dir: Vec3) -> bool {
        let ray = Ray::new_inf(origin.into(), dir.into());
        self.0.intersect_ray(&ray) < f32::INFINITY
    }
}

/// What one IR sample of a sequence needs each frame.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sample {
    /// Its light may meet what changes: traced every frame.
    Changing,
    /// It sees the same thing in every frame (`None`: the camera ray escapes).
    Still(Option<Seen>),
}

/// Every IR sample of the frames that share a [`ChangingBox`] (row-major pixels, `spp` samples
/// each, in the order the IR image sums them), with what the static ones see.
pub struct StaticSamples {
    width: u32,
    spp: u32,
    samples: Vec<Sample>,
}

impl StaticSamples {
    /// Traces every sample of the IR camera of `rig` (at `spp` per pixel, at the IR image's
    /// [`cell_centre`]s) in one frame (`world`, `surface`) of those that share `changing`, and
    /// keeps what the static ones see: those whose camera ray ends on a diffuse point without
    /// crossing a clear interface, lit (or shadowed) along a straight line from the projector,
    /// both segments outside `changing`; and those whose camera ray escapes without coming near
    /// it.
    pub fn trace(
        world: &World,
        surface: Option<&FreeSurface>,
        rig: &Rig,
        spp: u32,
        changing: &ChangingBox,
    ) -> Self {
        let k = rig.ir.intrinsics;
        let cells: Vec<(f32, f32)> = (0..spp).map(|s| cell_centre(s, spp)).collect();
        let cells = &cells;
        let samples = (0..k.height)
            .into_par_iter()
            .flat_map_iter(|v| {
                (0..k.width).flat_map(move |u| {
                    cells.iter().map(move |&cell| {
                        still(
                            world,
                            surface,
                            rig,
                            changing,
                            sample_direction(rig, cell, u, v),
                        )
                    })
                })
            })
            .collect();
        StaticSamples {
            width: k.width,
            spp,
            samples,
        }
    }

    /// Fraction of the samples that are static.
    pub fn static_fraction(&self) -> f64 {
        let n = self
            .samples
            .iter()
            .filter(|s| matches!(s, Sample::Still(_)))
            .count();
        n as f64 / self.samples.len().max(1) as f64
    }
}

impl KnownSamples for StaticSamples {
    #[inline]
    fn seen(&self, u: u32, v: u32, s: u32) -> Option<Option<Seen>> {
        let i = (v as usize * self.width as usize + u as usize) * self.spp as usize + s as usize;
        match self.samples.get(i)? {
            Sample::Changing => None,
            Sample::Still(seen) => Some(*seen),
        }
    }

    fn fits(&self, width: u32, height: u32, spp: u32) -> bool {
        self.width == width
            && self.spp == spp
            && self.samples.len() == width as usize * height as usize * spp as usize
    }
}

/// The path of the camera ray along `dir` when it is the same in every frame that shares
/// `changing` (`Some(None)`: it escapes), or `None` when it may change.
fn static_path(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    changing: &ChangingBox,
    dir: Vec3,
) -> Option<Option<PixelPath>> {
    let camera = rig.ir.position;
    let Some(path) = trace_ray(world, surface, rig, dir) else {
        return (!changing.meets_ray(camera, dir)).then_some(None);
    };
    let p = path.end.hit.point;
    let straight = path.end.interfaces == 0
        && path.light.is_none_or(|l| l.refraction_point.is_none())
        && !changing.meets_segment(camera, p)
        && !changing.meets_segment(p, rig.projector);
    straight.then_some(Some(path))
}

/// Whether the IR sample along `dir` sees the same in every frame, and what.
fn still(
    world: &World,
    surface: Option<&FreeSurface>,
    rig: &Rig,
    changing: &ChangingBox,
    dir: Vec3,
) -> Sample {
    match static_path(world, surface, rig, changing, dir) {
        Some(path) => Sample::Still(path.map(|path| seen_on(world, rig, &path))),
        None => Sample::Changing,
    }
}

/// The ideal depth of every pixel of the frames that share a [`ChangingBox`] (row-major), for
/// the pixels whose camera ray and projector light stay clear of it (as [`StaticSamples`], at
/// the pixel centres that `ideal_depth::render` traces).
pub struct StaticDepths {
    width: u32,
    z: Vec<Option<f32>>,
}

impl StaticDepths {
    /// Traces every pixel of the IR camera of `rig` in one frame (`world`, `surface`) of those
    /// that share `changing`, and keeps the ideal depth of the static ones.
    pub fn trace(
        world: &World,
        surface: Option<&FreeSurface>,
        rig: &Rig,
        changing: &ChangingBox,
    ) -> Self {
        let k = rig.ir.intrinsics;
        let z = (0..k.height)
            .into_par_iter()
            .flat_map_iter(|v| {
                (0..k.width).map(move |u| {
                    let dir = rig.ir.ray_direction(u as f32, v as f32);
                    static_path(world, surface, rig, changing, dir).map(|path| {
                        let light = path.and_then(|p| p.light).map(|l| l.dir_from_source);
                        light_depth(rig, u, v, light)
                    })
                })
            })
            .collect();
        StaticDepths { width: k.width, z }
    }

    /// Fraction of the pixels that are static.
    pub fn static_fraction(&self) -> f64 {
        let n = self.z.iter().filter(|z| z.is_some()).count();
        n as f64 / self.z.len().max(1) as f64
    }
}

impl KnownDepths for StaticDepths {
    #[inline]
    fn depth(&self, u: u32, v: u32) -> Option<f32> {
        *self.z.get(v as usize * self.width as usize + u as usize)?
    }

    fn fits(&self, width: u32, height: u32) -> bool {
        self.width == width && self.z.len() == width as usize * height as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_meets_the_segments_and_rays_that_cross_it_and_no_others() {
        let b = ChangingBox::new(Vec3::new(-0.1, -0.1, 0.0), Vec3::new(0.1, 0.1, 0.2));
        // Through the middle; ending short of it; passing beside it; starting inside.
        assert!(b.meets_segment(Vec3::new(-1.0, 0.0, 0.1), Vec3::new(1.0, 0.0, 0.1)));
        assert!(!b.meets_segment(Vec3::new(-1.0, 0.0, 0.1), Vec3::new(-0.2, 0.0, 0.1)));
        assert!(!b.meets_segment(Vec3::new(-1.0, 0.2, 0.1), Vec3::new(1.0, 0.2, 0.1)));
        assert!(b.meets_segment(Vec3::new(0.0, 0.0, 0.1), Vec3::new(0.0, 0.0, 5.0)));
        // The margin: 0.5 mm beside the box still meets it, 2 mm does not.
        assert!(b.meets_segment(Vec3::new(-1.0, 0.1005, 0.1), Vec3::new(1.0, 0.1005, 0.1)));
        assert!(!b.meets_segment(Vec3::new(-1.0, 0.102, 0.1), Vec3::new(1.0, 0.102, 0.1)));
        // Axis-parallel rays, on the table's side of the box and above it.
        assert!(b.meets_ray(Vec3::new(0.0, 0.0, 1.0), Vec3::NEG_Z));
        assert!(!b.meets_ray(Vec3::new(0.0, 0.0, 1.0), Vec3::Z));
        assert!(!b.meets_ray(Vec3::new(0.5, 0.0, 1.0), Vec3::NEG_Z));
    }
}
