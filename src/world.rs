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
    /// Whether the part gets a BVH of its own, joined to the rest at the root. For a part much
    /// larger than the others (the table): in one tree with the container its two triangles
    /// would inflate every box from the root down to their leaves, and the rays that end on it
    /// (most of a frame's) would walk through the container's nodes to get there.
    pub own_tree: bool,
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
            own_tree: false,
        }
    }

    /// The part with a BVH of its own ([`WorldPart::own_tree`]).
    pub fn in_own_tree(self) -> Self {
        WorldPart {
            own_tree: true,
            ..self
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
        crate::profile::timed(crate::profile::Stage::WorldBuild, || {
            Self::build_timed(parts, materials, media, lights, environment, params)
        })
    }

    fn build_timed(
        parts: &[WorldPart],
        materials: Vec<GpuMaterial>,
        media: Vec<GpuMedium>,
        lights: Vec<GpuLight>,
        environment: [f32; 4],
        params: BvhBuildParams,
    ) -> World {
        let mut tris = Vec::new();
        let mut info = Vec::new();
        let mut normals = Vec::new();
        // The parts that share a tree first, then each part with its own: `groups` are the
        // triangle ranges that get one tree each.
        let shared: Vec<&WorldPart> = parts.iter().filter(|p| !p.own_tree).collect();
        let apart = parts.iter().filter(|p| p.own_tree).map(|p| vec![p]);
        let mut groups = Vec::new();
        for group in std::iter::once(shared).chain(apart) {
            let start = tris.len();
            for part in group {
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
            if tris.len() > start {
                groups.push(start..tris.len());
            }
        }
        let mut build_time = Duration::ZERO;
        let mut bvh = groups
            .into_iter()
            .map(|range| {
                let mut sub = build_bvh2_from_tris(&tris[range.clone()], params, &mut build_time);
                sub.primitive_indices
                    .iter_mut()
                    .for_each(|i| *i += range.start as u32);
                sub
            })
            .reduce(join_at_root)
            .unwrap_or_default();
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

/// One tree whose root's children are the roots of `a` and `b` (their primitive indices kept:
/// they index one triangle array). Node layout as obvhs': the children of an inner node are
/// `nodes[first_index]` and `nodes[first_index + 1]`, and a leaf's primitives are
/// `primitive_indices[first_index..first_index + prim_count]`.
fn join_at_root(a: Bvh2, b: Bvh2) -> Bvh2 {
    use obvhs::bvh2::node::Bvh2Node;
    let (na, pa) = (a.nodes.len() as u32, a.primitive_indices.len() as u32);
    // New places: root 0, a's root 1, b's root 2, then a's other nodes (3..na + 2), then b's.
    let place_a = |i: u32| if i == 0 { 1 } else { i + 2 };
    let place_b = |i: u32| if i == 0 { 2 } else { na + 1 + i };
    let moved = |n: &Bvh2Node, place: &dyn Fn(u32) -> u32, prim_offset: u32| Bvh2Node {
        first_index: if n.prim_count == 0 {
            place(n.first_index)
        } else {
            n.first_index + prim_offset
        },
        ..*n
    };
    let root = Bvh2Node {
        aabb: a.nodes[0].aabb.union(&b.nodes[0].aabb),
        prim_count: 0,
        first_index: 1,
        ..a.nodes[0]
    };
    let mut nodes = Vec::with_capacity(a.nodes.len() + b.nodes.len() + 1);
    nodes.push(root);
    nodes.push(moved(&a.nodes[0], &place_a, 0));
    nodes.push(moved(&b.nodes[0], &place_b, pa));
    nodes.extend(a.nodes[1..].iter().map(|n| moved(n, &place_a, 0)));
    nodes.extend(b.nodes[1..].iter().map(|n| moved(n, &place_b, pa)));
    let mut primitive_indices = a.primitive_indices;
    primitive_indices.extend(b.primitive_indices);
    let max_depth = a.max_depth.max(b.max_depth) + 1;
    Bvh2 {
        nodes,
        primitive_indices,
        max_depth,
        ..Bvh2::default()
    }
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
