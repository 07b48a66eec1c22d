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
        Self::build_reusing(parts, materials, media, lights, environment, params, None)
    }

    /// [`World::build_with`] that refits `tree`'s BVH instead of building one when `tree` was
    /// built from parts of the same shape (the same triangles, by vertex index, each moved a
    /// little: a sloshing surface from one frame to the next), and keeps the new tree in `tree`
    /// otherwise. A refitted tree holds the same triangles in valid boxes, so every ray meets
    /// the same surfaces; only the traversal's speed depends on how well the old tree's grouping
    /// suits the new positions.
    pub fn build_reusing(
        parts: &[WorldPart],
        materials: Vec<GpuMaterial>,
        media: Vec<GpuMedium>,
        lights: Vec<GpuLight>,
        environment: [f32; 4],
        params: BvhBuildParams,
        tree: Option<&mut Option<ReusableTree>>,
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
        let shape = tree.as_ref().map(|_| shape_of(parts));
        let (bvh, order) = match tree {
            Some(Some(kept)) if shape.as_ref() == Some(&kept.shape) && !tris.is_empty() => {
                kept.refits += 1;
                (kept.refit(&tris), kept.order.clone())
            }
            slot => {
                let mut build_time = Duration::ZERO;
                let mut bvh = if tris.is_empty() {
                    Bvh2::default()
                } else {
                    build_bvh2_from_tris(&tris, params, &mut build_time)
                };
                let order = std::mem::take(&mut bvh.primitive_indices);
                if let (Some(slot), Some(shape)) = (slot, shape) {
                    *slot = Some(ReusableTree {
                        shape,
                        nodes: bvh.nodes.clone(),
                        order: order.clone(),
                        max_depth: bvh.max_depth,
                        refits: 0,
                    });
                }
                (bvh, order)
            }
        };
        Self::from_tree(
            tris,
            info,
            normals,
            bvh,
            order,
            materials,
            media,
            lights,
            environment,
        )
    }

    /// The world of `bvh` over `tris` (with their attributes), whose leaves list `order`: the
    /// arrays reordered into leaf order so that leaves index them directly (GPU-friendly).
    #[allow(clippy::too_many_arguments)] // the world's arrays, each a plain value
    fn from_tree(
        tris: Vec<Triangle>,
        info: Vec<GpuTriInfo>,
        normals: Vec<GpuTriNormals>,
        mut bvh: Bvh2,
        order: Vec<u32>,
        materials: Vec<GpuMaterial>,
        media: Vec<GpuMedium>,
        lights: Vec<GpuLight>,
        environment: [f32; 4],
    ) -> World {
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

    /// This world moved rigidly by `offset` metres, joined with `fixed` (which stays where it
    /// is) into one world whose BVH root has the two worlds' trees as its children. A sequence's
    /// container only translates, so the part of it that its liquid never reaches keeps the BVH
    /// built once, moved box by box (rounding is monotone, so a moved box is exactly the box of
    /// the moved triangles); only `fixed` is built anew each frame. Materials, media, lights and
    /// environment are `fixed`'s: both worlds must come from the same scene.
    pub fn moved_and_joined(&self, offset: Vec3A, fixed: World) -> World {
        if self.triangles.is_empty() {
            return fixed;
        }
        let triangles: Vec<Triangle> = self
            .triangles
            .iter()
            .map(|t| Triangle {
                v0: t.v0 + offset,
                v1: t.v1 + offset,
                v2: t.v2 + offset,
            })
            .collect();
        let mut moved_bvh = Bvh2 {
            nodes: self.bvh.nodes.clone(),
            primitive_indices: self.bvh.primitive_indices.clone(),
            max_depth: self.bvh.max_depth,
            ..Bvh2::default()
        };
        for node in &mut moved_bvh.nodes {
            node.aabb.min += offset;
            node.aabb.max += offset;
        }
        if fixed.triangles.is_empty() {
            return World {
                geo_normals: triangles.iter().map(triangle_normal).collect(),
                triangles,
                tri_info: self.tri_info.clone(),
                tri_normals: self.tri_normals.clone(),
                clear_bands: self.clear_bands.clone(),
                bvh: moved_bvh,
                bvh_depth: self.bvh_depth,
                ..fixed
            };
        }
        let count = triangles.len() + fixed.triangles.len();
        let mut bvh = join_at_root(moved_bvh, fixed.bvh);
        bvh.primitive_indices = (0..count as u32).collect();
        let mut geo_normals: Vec<Vec3A> = Vec::with_capacity(count);
        geo_normals.extend(triangles.iter().map(triangle_normal));
        geo_normals.extend(fixed.geo_normals);
        World {
            triangles: chain(&triangles, fixed.triangles),
            tri_info: chain(&self.tri_info, fixed.tri_info),
            tri_normals: chain(&self.tri_normals, fixed.tri_normals),
            geo_normals,
            clear_bands: chain(&self.clear_bands, fixed.clear_bands),
            bvh,
            materials: fixed.materials,
            media: fixed.media,
            lights: fixed.lights,
            environment: fixed.environment,
            bvh_depth: self.bvh_depth.max(fixed.bvh_depth) + 1,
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

/// A BVH kept from one build to refit for the next ([`World::build_reusing`]).
pub struct ReusableTree {
    /// What it was built from: [`shape_of`] of the parts.
    shape: Vec<u32>,
    /// Its nodes; leaves index `order`.
    nodes: Vec<obvhs::bvh2::node::Bvh2Node>,
    /// Leaf slot → index of the triangle in the parts' order.
    order: Vec<u32>,
    /// The built tree's `max_depth` (the stack obvhs' own traversal sizes for it).
    max_depth: usize,
    /// Builds that refitted this tree instead of building one.
    pub refits: u32,
}

impl ReusableTree {
    /// The kept tree with every box fitted anew to `tris` (in the parts' order): each leaf's box
    /// is its triangles' box, each inner node's the union of its children's.
    fn refit(&self, tris: &[Triangle]) -> Bvh2 {
        let mut nodes = self.nodes.clone();
        // Children come after their parents in obvhs' layout only sometimes: walk the tree once
        // to list every node after its parent, then fit in the reverse of that order.
        let mut listed = Vec::with_capacity(nodes.len());
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            listed.push(i);
            let n = &nodes[i as usize];
            if n.prim_count == 0 {
                stack.push(n.first_index);
                stack.push(n.first_index + 1);
            }
        }
        for &i in listed.iter().rev() {
            let n = nodes[i as usize];
            let aabb = if n.prim_count > 0 {
                let slots = n.first_index..n.first_index + n.prim_count;
                slots.fold(obvhs::aabb::Aabb::empty(), |b, slot| {
                    b.union(&tris[self.order[slot as usize] as usize].aabb())
                })
            } else {
                let (a, b) = (
                    &nodes[n.first_index as usize],
                    &nodes[n.first_index as usize + 1],
                );
                a.aabb.union(&b.aabb)
            };
            nodes[i as usize].aabb = aabb;
        }
        Bvh2 {
            nodes,
            max_depth: self.max_depth,
            ..Bvh2::default()
        }
    }
}

/// The parts' triangles by vertex index, part after part (each part's count first): equal for
/// two builds of the same meshes with moved vertices.
fn shape_of(parts: &[WorldPart]) -> Vec<u32> {
    let total: usize = parts.iter().map(|p| 1 + 3 * p.mesh.triangle_count()).sum();
    let mut shape = Vec::with_capacity(total);
    for part in parts {
        shape.push(part.mesh.triangle_count() as u32);
        shape.extend(part.mesh.triangles.iter().flatten());
    }
    shape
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

/// `a` followed by `b`, in one allocation.
fn chain<T: Clone>(a: &[T], b: Vec<T>) -> Vec<T> {
    let mut v = Vec::with_capacity(a.len() + b.len());
    v.extend_from_slice(a);
    v.extend(b);
    v
}

/// One tree whose root's children are the roots of `a` and `b`, over one primitive array that
/// holds `a`'s primitives and then `b`'s: `b`'s leaves are shifted past `a`'s primitives (the
/// caller sets `primitive_indices`). Node layout as obvhs': the children of an inner node are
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
    Bvh2 {
        nodes,
        max_depth: a.max_depth.max(b.max_depth) + 1,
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
