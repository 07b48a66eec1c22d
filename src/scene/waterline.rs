//! A sloshing container's world in two parts: the triangles its liquid's surface never reaches
//! during a sequence, whose wetting cannot change and whose BVH is built once and moved with the
//! container, and the band the waterline sweeps, split anew at each frame's surface. Each frame's
//! world holds the same triangles with the same media as [`Scene::world_at`]'s, in another
//! order and another tree (the tests compare the two).

use super::build::{assemble_world, fill_field, table_mesh, MAT_CERAMIC};
use super::Scene;
use crate::geometry::{self, FreeSurface, Mesh};
use crate::gpu_types::{MEDIUM_AIR, MEDIUM_LIQUID};
use crate::validate::Invalid;
use crate::world::{ReusableTree, World, WorldPart};
use glam::{Vec2, Vec3A};

/// Clearance between the band's edges and the highest and lowest surface they were made for,
/// metres: far above f32 rounding of heights near 0.1 m (~1e-8 m) and of the surface's
/// elevation, far below a wall ring (2 cm).
pub const BAND_MARGIN_M: f32 = 1e-4;

/// A container split once for surfaces whose height stays within a band of z.
pub struct WaterlineBand {
    /// Lowest and highest z of the band, metres (world frame; the container moves in x and y
    /// only).
    z_m: (f32, f32),
    /// Largest distance of a container vertex from its axis, metres.
    reach_m: f32,
    /// The container's triangles wholly below or above the band, at rest, with their media
    /// (the liquid in front of the inner ones below); no table.
    outside: World,
    /// The container's triangles that reach into the band, at rest.
    band: Mesh,
    /// The table, which does not move.
    table: Option<Mesh>,
    /// The last frame's BVH of the band, the surface and the table, refitted while the next
    /// frame's parts keep its shape (the waterline crosses no vertex of the wall): frames are
    /// built one after another, so it holds the previous frame's.
    tree: std::sync::Mutex<Option<ReusableTree>>,
}

impl Scene {
    /// Largest distance of a container vertex from the container's axis, metres: the radius
    /// within which [`FreeSurface::elevation_bound`] must hold.
    pub fn container_reach_m(&self) -> f32 {
        let r = self
            .container
            .mesh
            .positions
            .iter()
            .map(|p| p.truncate().length())
            .fold(0.0f32, f32::max);
        // (p + offset) − offset differs from p by rounding: a relative 1e-5 covers it.
        r * (1.0 + 1e-5)
    }

    /// The container split for free surfaces that stay between `z_lo_m` and `z_hi_m`: the
    /// triangles outside that band get their media and a BVH now (built as a still scene's),
    /// the others are split at each frame's surface by [`WaterlineBand::world_at`].
    pub fn waterline_band(&self, z_lo_m: f32, z_hi_m: f32) -> Result<WaterlineBand, Invalid> {
        let (lo, hi) = (z_lo_m - BAND_MARGIN_M, z_hi_m + BAND_MARGIN_M);
        let mesh = &self.container.mesh;
        let z_range = |i: usize| {
            let [a, b, c] = mesh.corners(i);
            (a.z.min(b.z).min(c.z), a.z.max(b.z).max(c.z))
        };
        let below = |i: usize| z_range(i).1 < lo;
        let above = |i: usize| z_range(i).0 > hi;
        let outside = mesh.part(|i| below(i) || above(i));
        let band = mesh.part(|i| !(below(i) || above(i)));
        // Below the band every vertex lies under the surface: an inner triangle there has the
        // liquid in front, as `geometry::wet` decides (all three corners at or below it).
        let front_medium = outside
            .triangles
            .iter()
            .zip(&outside.labels)
            .map(|(t, label)| {
                let under = t.iter().all(|&v| outside.positions[v as usize].z < lo);
                if under && label.is_inner() {
                    MEDIUM_LIQUID
                } else {
                    MEDIUM_AIR
                }
            })
            .collect();
        let n = outside.triangle_count();
        let parts = [WorldPart {
            mesh: &outside,
            material: vec![MAT_CERAMIC; n],
            front_medium,
            back_medium: vec![MEDIUM_AIR; n],
        }];
        let w = &self.world;
        let outside = World::build(
            &parts,
            w.materials.clone(),
            w.media.clone(),
            w.lights.clone(),
            w.environment,
        );
        Ok(WaterlineBand {
            z_m: (lo, hi),
            reach_m: self.container_reach_m(),
            outside,
            band,
            table: table_mesh(&self.desc.table)?,
            tree: std::sync::Mutex::new(None),
        })
    }
}

impl WaterlineBand {
    /// Triangles of the container that are split at each frame's surface.
    pub fn band_triangle_count(&self) -> usize {
        self.band.triangle_count()
    }

    /// Triangles of the container whose BVH is built once.
    pub fn outside_triangle_count(&self) -> usize {
        self.outside.triangle_count()
    }

    /// A box, metres, around all that differs between two frames whose container stands at the
    /// same `offset`: the band's triangles, split anew each frame, and every surface the band
    /// holds (within the container's reach of its axis). `None` when the band is empty (each
    /// frame then gets the whole container split, [`Scene::world_at`]).
    pub fn changing_bounds(&self, offset: Vec2) -> Option<(glam::Vec3, glam::Vec3)> {
        if self.band.triangle_count() == 0 {
            return None;
        }
        let r = self.reach_m;
        let (lo, hi) = (0..self.band.triangle_count())
            .flat_map(|i| self.band.corners(i))
            .fold(
                (
                    glam::Vec3::new(-r, -r, self.z_m.0),
                    glam::Vec3::new(r, r, self.z_m.1),
                ),
                |(lo, hi), p| (lo.min(p), hi.max(p)),
            );
        let shift = offset.extend(0.0);
        Some((lo + shift, hi + shift))
    }

    /// Frames since the band's last BVH build that refitted it instead.
    pub fn refitted_frames(&self) -> u32 {
        let tree = self.tree.lock().unwrap_or_else(|p| p.into_inner());
        tree.as_ref().map_or(0, |t| t.refits)
    }

    /// Whether `surface` stays inside the band over the whole container.
    pub fn holds(&self, surface: &FreeSurface) -> bool {
        // 1e-5 m covers the f32 rounding of a height and of a vertex's signed height.
        let e = surface.elevation_bound(self.reach_m) + 1e-5;
        let z = surface.mean_z();
        e.is_finite() && z - e >= self.z_m.0 && z + e <= self.z_m.1
    }

    /// The world of `scene` with its container moved by `offset` metres and split at
    /// `surface` (centred on the moved axis): [`Scene::world_at`]'s triangles and media, with
    /// only the band split and built anew. A surface that leaves the band gets
    /// [`Scene::world_at`] itself.
    pub fn world_at(
        &self,
        scene: &Scene,
        surface: &FreeSurface,
        offset: Vec2,
    ) -> Result<World, Invalid> {
        if !self.holds(surface) || self.band.triangle_count() == 0 {
            return scene.world_at(surface, offset);
        }
        let mut moved = self.band.clone();
        for p in &mut moved.positions {
            *p += offset.extend(0.0);
        }
        let wetting = geometry::wet(&moved, surface).ok_or_else(|| {
            Invalid::new(
                fill_field(&scene.desc.liquid),
                "the free surface does not meet the container's inner wall",
            )
        })?;
        let w = &self.outside;
        let band = assemble_world(
            &moved,
            Some(&wetting),
            self.table.as_ref(),
            w.materials.clone(),
            w.media.clone(),
            w.lights.clone(),
            w.environment,
            // Built every frame, on the core the frame's sensor leaves: see Scene::world_at.
            obvhs::BvhBuildParams::very_fast_build(),
            Some(&mut self.tree.lock().unwrap_or_else(|p| p.into_inner())),
        );
        let world = self
            .outside
            .moved_and_joined(Vec3A::from(offset.extend(0.0)), band);
        // Joining adds a level at the root: where that would pass the traversal stack's limit
        // (the GPU refuses such a world), the whole split, one level shallower, is used.
        if world.bvh_depth >= crate::trace::bvh::MAX_STACK {
            return scene.world_at(surface, offset);
        }
        Ok(world)
    }
}
