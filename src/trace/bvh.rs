//! Stack traversal of obvhs' binary BVH (`Bvh2`) over the world's flat node array: the loop the
//! WGSL traversal mirrors. Nodes are visited near child first; the stack is a fixed array that
//! is never cleared (obvhs' own traversal zero-fills a 96-entry stack per ray).

use obvhs::bvh2::node::Bvh2Node;
use obvhs::ray::Ray;
use obvhs::triangle::Triangle;
use std::mem::MaybeUninit;

/// Deepest tree this traversal handles; deeper trees use obvhs' own traversal.
pub const MAX_STACK: usize = 64;

/// Per-axis 1/d for the slab test. obvhs' `Ray::new` maps |d| ≤ f32::EPSILON to ±1/EPSILON
/// (8.4e6), which makes an axis-aligned ray leave a thin box early: a ray up the z axis at
/// x = 0 "exits" a box ending at x = 2e-9 after 1.7 cm and misses the triangle inside. ±1e30
/// keeps the exit far away while avoiding the NaN of 0·∞.
#[inline(always)]
pub fn robust_inverse(d: glam::Vec3A) -> glam::Vec3A {
    let fix = |x: f32| {
        if x == 0.0 {
            1e30f32.copysign(x)
        } else {
            1.0 / x
        }
    };
    glam::Vec3A::new(fix(d.x), fix(d.y), fix(d.z))
}

/// A ray from `origin` along unit `direction` over `t ∈ (tmin, tmax)` for [`traverse`], which
/// sets its own robust 1/d: obvhs' `Ray::new` would compute a second one (three divisions per
/// ray, on the critical path of every primary and shadow ray).
#[inline(always)]
pub fn ray(origin: glam::Vec3A, direction: glam::Vec3A, tmin: f32, tmax: f32) -> Ray {
    Ray {
        origin,
        direction,
        inv_direction: glam::Vec3A::ZERO,
        tmin,
        tmax,
    }
}

/// Entry distance of `ray` into `node`'s box, or +∞ if it misses (slab test).
#[inline(always)]
fn enter(node: &Bvh2Node, ray: &Ray) -> f32 {
    let t1 = (node.aabb.min - ray.origin) * ray.inv_direction;
    let t2 = (node.aabb.max - ray.origin) * ray.inv_direction;
    let t_near = t1.min(t2).max_element();
    let t_far = t1.max(t2).min_element();
    if t_far >= t_near && t_far >= 0.0 {
        t_near
    } else {
        f32::INFINITY
    }
}

/// Walks the tree. `hit(ray, i)` tests primitive `i` and returns its distance (+∞ on a miss);
/// a closer hit shortens `ray.tmax`. With `any`, the walk stops at the first hit. Returns the
/// index of the closest (or first) primitive hit.
#[inline(always)]
pub fn traverse<F: FnMut(&Ray, usize) -> f32>(
    nodes: &[Bvh2Node],
    ray: &mut Ray,
    any: bool,
    mut hit: F,
) -> Option<usize> {
    ray.inv_direction = robust_inverse(ray.direction);
    let root = nodes.first()?;
    if enter(root, ray) >= ray.tmax {
        return None;
    }
    let mut best = None;
    let mut leaf = |node: &Bvh2Node, ray: &mut Ray| -> bool {
        for i in node.first_index..node.first_index + node.prim_count {
            let t = hit(ray, i as usize);
            if t < ray.tmax {
                ray.tmax = t;
                best = Some(i as usize);
                if any {
                    return true;
                }
            }
        }
        false
    };
    if root.prim_count > 0 {
        leaf(root, ray);
        return best;
    }
    let mut stack = [MaybeUninit::<u32>::uninit(); MAX_STACK];
    let mut depth = 0usize;
    let mut current = root.first_index as usize;
    loop {
        let (mut near, mut far) = (&nodes[current], &nodes[current + 1]);
        let (mut t_near, mut t_far) = (enter(near, ray), enter(far, ray));
        if t_near > t_far {
            std::mem::swap(&mut near, &mut far);
            std::mem::swap(&mut t_near, &mut t_far);
        }
        let mut go_near = t_near < ray.tmax;
        if go_near && near.prim_count > 0 {
            if leaf(near, ray) {
                return best;
            }
            go_near = false;
        }
        let mut go_far = t_far < ray.tmax;
        if go_far && far.prim_count > 0 {
            if leaf(far, ray) {
                return best;
            }
            go_far = false;
        }
        current = match (go_near, go_far) {
            (true, true) => {
                stack[depth] = MaybeUninit::new(far.first_index);
                depth += 1;
                near.first_index as usize
            }
            (true, false) => near.first_index as usize,
            (false, true) => far.first_index as usize,
            (false, false) => {
                if depth == 0 {
                    return best;
                }
                depth -= 1;
                // SAFETY: entries below `depth` were written by the push above.
                unsafe { stack[depth].assume_init() as usize }
            }
        };
    }
}

/// Ray–triangle distance (Möller–Trumbore), +∞ on a miss. Edges and corners count as inside
/// (`u, v, w ≥ 0` with IEEE comparisons, so −0 passes): a ray through an edge shared by two
/// triangles hits at least one of them. (obvhs' version rejects a barycentric of −0, which lets
/// axis-aligned rays through lathe seams.)
#[inline(always)]
pub fn intersect_triangle(tri: &Triangle, ray: &Ray) -> f32 {
    let e1 = tri.v1 - tri.v0;
    let e2 = tri.v2 - tri.v0;
    let p = ray.direction.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return f32::INFINITY; // parallel to the plane
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri.v0;
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = ray.direction.dot(q) * inv;
    if !(u >= 0.0 && v >= 0.0 && u + v <= 1.0) {
        return f32::INFINITY;
    }
    let t = e2.dot(q) * inv;
    if t > ray.tmin && t <= ray.tmax {
        t
    } else {
        f32::INFINITY
    }
}

/// Barycentric weights (u, v) of corners v1 and v2 where the line `origin + t·dir` meets the
/// triangle's plane (Möller–Trumbore; the corner v0 gets 1 − u − v). obvhs'
/// `Triangle::compute_barycentric` divides by the *normalised* normal and so returns u, v scaled
/// by twice the triangle's area (≈ 0 for millimetre triangles), which would pin every shading
/// normal to its first corner.
#[inline(always)]
pub fn barycentric(tri: &Triangle, origin: glam::Vec3A, dir: glam::Vec3A) -> (f32, f32) {
    let e1 = tri.v1 - tri.v0;
    let e2 = tri.v2 - tri.v0;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return (0.0, 0.0);
    }
    let inv = 1.0 / det;
    let s = origin - tri.v0;
    (s.dot(p) * inv, dir.dot(s.cross(e1)) * inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn barycentric_weights_recover_the_hit_point() {
        let tri = Triangle {
            v0: Vec3A::new(0.0, 0.0, 0.0),
            v1: Vec3A::new(0.01, 0.0, 0.0),
            v2: Vec3A::new(0.0, 0.01, 0.0),
        };
        let (u, v) = barycentric(
            &tri,
            Vec3A::new(0.005, 0.0025, 1.0),
            Vec3A::new(0.0, 0.0, -1.0),
        );
        assert!((u - 0.5).abs() < 1e-6 && (v - 0.25).abs() < 1e-6, "{u} {v}");
        // Oblique ray to the same point.
        let target = Vec3A::new(0.002, 0.007, 0.0);
        let origin = Vec3A::new(0.3, -0.2, 0.5);
        let (u, v) = barycentric(&tri, origin, (target - origin).normalize());
        assert!((u - 0.2).abs() < 1e-4 && (v - 0.7).abs() < 1e-4, "{u} {v}");
    }
}
