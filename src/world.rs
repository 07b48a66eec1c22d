//! The compiled scene: flat arrays of triangles, BVH nodes, materials, media and lights that the
//! CPU tracer reads directly and a GPU can take as they are (all `#[repr(C)]` Pod).

use crate::geometry::{Label, Mesh};
use crate::gpu_types::{GpuLight, GpuMaterial, GpuMedium, GpuTriInfo, GpuTriNormals};
use glam::Vec3A;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use std::time::Duration;

/// One mesh's contribution to the world: geometry plus the material and media of each triangle.
pub struct WorldPart<'a> {
    /// The triangles (labels come from the mesh).
    pub mesh: &'a Mesh,
    /// Material index of each triangle (or one for all, see [`WorldPart::uniform`]).
    pub material: Vec<u32>,
    /// Medium in front of each triangle (the side its normal points to).
    pub front_medium: Vec<u32>,
    /// Medium behind each triangle.
    pub back_medium: Vec<u32>,
}

impl<'a> WorldPart<'a> {
    /// A part whose triangles all share one material and one pair of media.
    pub fn uniform(mesh: &'a Mesh, material: u32, front: u32, back: u32) -> Self {
        let n = mesh.triangle_count();
        WorldPart {
            mesh,
            material: vec![material; n],
            front_medium: vec![front; n],
            back_medium: vec![back; n],
        }
    }
}

/// The flat, GPU-ready scene.
pub struct World {
    /// Triangles in BVH leaf order: `bvh.nodes` leaves index this array directly.
    pub triangles: Vec<Triangle>,
    /// Attributes of each triangle, same order.
    pub tri_info: Vec<GpuTriInfo>,
    /// Shading normals of each triangle, same order.
    pub tri_normals: Vec<GpuTriNormals>,
    /// Geometric unit normal of each triangle, same order (CPU only: computed once at build
    /// instead of a cross product and a square root per hit; the GPU computes its own).
    pub geo_normals: Vec<Vec3A>,
    /// Per triangle, whether light passes its surface: bit 0 in the IR band, bit 1 in the RGB
    /// band (an interface between two media that are clear there; see
    /// [`World::is_clear_interface`]). Derived from `tri_info`, `materials` and `media` at build,
    /// so one load replaces three dependent ones per hit.
    pub clear_bands: Vec<u8>,
    /// The BVH over `triangles` (its `primitive_indices` are the identity after reordering).
    pub bvh: Bvh2,
    /// Materials, indexed by `GpuTriInfo::material`.
    pub materials: Vec<GpuMaterial>,
    /// Media, indexed by `GpuTriInfo::{front,back}_medium`; 0 is air.
    pub media: Vec<GpuMedium>,
    /// Light sources.
    pub lights: Vec<GpuLight>,
    /// Environment radiance, linear RGB; element 3 is the IR ambient (unused by the RGB camera).
    pub environment: [f32; 4],
    /// Depth of the BVH (root = 1); a stack of this many entries suffices for traversal.
    pub bvh_depth: usize,
}

impl World {
    /// Compiles parts into flat arrays and builds the BVH.
    pub fn build(
        parts: &[WorldPart],
        materials: Vec<GpuMaterial>,
        media: Vec<GpuMedium>,
        lights: Vec<GpuLight>,
        environment: [f32; 4],
    ) -> World {
        Self::build_with(
            parts,
            materials,
            media,
            lights,
            environment,
            BvhBuildParams::medium_build(),
        )
    }

    /// [`World::build`] with obvhs build settings `params`: a sequence rebuilds its world every
    /// frame and trades some traversal speed for a much faster build.
    pub fn build_with(
        parts: &[WorldPart],
        materials: Vec<GpuMaterial>,
        media: Vec<GpuMedium>,
        lights: Vec<GpuLight>,
        environment: [f32; 4],
        params: BvhBuildParams,
    ) -> World {
        let _timer = crate::profile::start(crate::profile::Stage::WorldBuild);
        let mut tris = Vec::new();
        let mut info = Vec::new();
        let mut normals = Vec::new();
        for part in parts {
            let m = part.mesh;
            for i in 0..m.triangle_count() {
                let [a, b, c] = m.corners(i);
                tris.push(Triangle {
                    v0: a.into(),
                    v1: b.into(),
                    v2: c.into(),
                });
                info.push(GpuTriInfo {
                    material: part.material[i],
                    label: m.labels[i] as u32,
                    front_medium: part.front_medium[i],
                    back_medium: part.back_medium[i],
                });
                let n = m.triangles[i].map(|v| {
                    let n = m.normals[v as usize];
                    [n.x, n.y, n.z, 0.0]
                });
                normals.push(GpuTriNormals { n });
            }
        }
        let mut build_time = Duration::ZERO;
        let mut bvh = if tris.is_empty() {
            Bvh2::default()
        } else {
            build_bvh2_from_tris(&tris, params, &mut build_time)
        };
        // Reorder the triangle arrays into leaf order so leaves index them directly (GPU-friendly).
        let order = std::mem::take(&mut bvh.primitive_indices);
        let triangles: Vec<Triangle> = order.iter().map(|&i| tris[i as usize]).collect();
        let tri_info: Vec<GpuTriInfo> = order.iter().map(|&i| info[i as usize]).collect();
        let tri_normals = order.iter().map(|&i| normals[i as usize]).collect();
        let geo_normals = triangles.iter().map(triangle_normal).collect();
        let clear_bands = tri_info
            .iter()
            .map(|info| clear_bands(info, &materials, &media))
            .collect();
        bvh.primitive_indices = (0..order.len() as u32).collect();
        let bvh_depth = tree_depth(&bvh.nodes);
        World {
            triangles,
            tri_info,
            tri_normals,
            geo_normals,
            clear_bands,
            bvh,
            materials,
            media,
            lights,
            environment,
            bvh_depth,
        }
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Label of triangle `i` (leaf order).
    pub fn label(&self, i: usize) -> Label {
        Label::from_id(self.tri_info[i].label).unwrap_or(Label::Background)
    }

    /// Geometric unit normal of triangle `i` (counter-clockwise winding).
    #[inline]
    pub fn geometric_normal(&self, i: usize) -> Vec3A {
        self.geo_normals[i]
    }
}

/// Bit 0: `info`'s surface lets IR through; bit 1: it lets visible light through. A surface
/// does in a band when it is a refracting interface and neither medium beside it is diffuse there.
fn clear_bands(info: &GpuTriInfo, materials: &[GpuMaterial], media: &[GpuMedium]) -> u8 {
    if materials[info.material as usize].kind != crate::gpu_types::material_kind::INTERFACE {
        return 0;
    }
    let (front, back) = (
        &media[info.front_medium as usize],
        &media[info.back_medium as usize],
    );
    let ir = front.diffuse_ir == 0 && back.diffuse_ir == 0;
    let rgb = front.diffuse_rgb == 0 && back.diffuse_rgb == 0;
    ir as u8 | (rgb as u8) << 1
}

/// Unit normal of `t` by its counter-clockwise winding.
fn triangle_normal(t: &Triangle) -> Vec3A {
    (t.v1 - t.v0).cross(t.v2 - t.v0).normalize()
}

/// Depth of a Bvh2 node array (inner nodes have their two children at `first_index`, +1).
fn tree_depth(nodes: &[obvhs::bvh2::node::Bvh2Node]) -> usize {
    if nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    let mut stack = vec![(0usize, 1usize)];
    while let Some((i, d)) = stack.pop() {
        deepest = deepest.max(d);
        let n = &nodes[i];
        if n.prim_count == 0 {
            stack.push((n.first_index as usize, d + 1));
            stack.push((n.first_index as usize + 1, d + 1));
        }
    }
    deepest
}
