//! Specular connections: how light from a point source (the IR projector) reaches a diffuse
//! point P, possibly through the liquid's free surface.
//!
//! A path tracer that only traces from the camera can never carry a point source's light through
//! a smooth dielectric onto a diffuse surface, so the connection is solved explicitly (physics.md
//! §1): the refraction point X on the surface minimises the optical path n·|P − X| + |X − S|
//! (Fermat). For a flat surface this is a 1-D problem in the plane of incidence; the solver below
//! runs Newton on the surface coordinates (x, y) of X, which is exact in one step family for flat
//! surfaces and serves a sloshing heightfield started from the flat solution.

use crate::geometry::{FreeSurface, Label};
use crate::optics::fresnel_dielectric;
use crate::trace::bvh;
use crate::trace::cpu::{Band, RAY_EPSILON_M};
use crate::world::World;
use glam::{DVec2, DVec3, Vec3};

/// Light arriving at P from a point source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Connection {
    /// Unit direction of the source's ray as it leaves the source.
    pub dir_from_source: Vec3,
    /// Fresnel transmission and absorption along the path.
    pub transmittance: f32,
    /// Length of the path, metres (source to X to P); the falloff uses it.
    pub path_m: f32,
    /// Unit direction the light arrives at P with.
    pub dir_at_p: Vec3,
    /// Where the path crosses the free surface, if it does.
    pub refraction_point: Option<Vec3>,
}

/// Solves Fermat's principle for the point X on `surface` through which light from `source`
/// (in the medium of index 1 above) reaches `p` (in the liquid of index `n` below).
/// Returns `None` if Newton does not converge (e.g. the heightfield folds).
pub fn refraction_point(surface: &FreeSurface, p: Vec3, source: Vec3, n: f32) -> Option<Vec3> {
    let (p, s, n) = (p.as_dvec3(), source.as_dvec3(), n as f64);
    let point = |q: DVec2| DVec3::new(q.x, q.y, surface.height_at(q.x as f32, q.y as f32) as f64);
    // ∂L/∂(x, y) of L = n|X − P| + |X − S| with X = (x, y, h(x, y)).
    let gradient = |q: DVec2| {
        let x = point(q);
        let (hx, hy) = surface.gradient_at(q.x as f32, q.y as f32);
        let g = n * (x - p).normalize() + (x - s).normalize();
        DVec2::new(g.x + g.z * hx as f64, g.y + g.z * hy as f64)
    };
    let path = |q: DVec2| {
        let x = point(q);
        n * (x - p).length() + (x - s).length()
    };
    // Start where the straight segment P–S crosses the mean surface height.
    let z0 = surface.height_at(p.x as f32, p.y as f32) as f64;
    let t = ((z0 - p.z) / (s.z - p.z)).clamp(0.0, 1.0);
    let mut q = (p + (s - p) * t).truncate();
    const H: f64 = 1e-6; // metres: finite-difference step for the Hessian
    for _ in 0..64 {
        let g = gradient(q);
        let gx = (gradient(q + DVec2::X * H) - gradient(q - DVec2::X * H)) / (2.0 * H);
        let gy = (gradient(q + DVec2::Y * H) - gradient(q - DVec2::Y * H)) / (2.0 * H);
        let det = gx.x * gy.y - gy.x * gx.y;
        if !det.is_finite() || det.abs() < 1e-30 {
            return None;
        }
        // Solve [gx gy] Δ = −g, then halve the step until the optical path gets shorter: plain
        // Newton overshoots and diverges at steep incidence (beyond ~65°).
        let mut delta = DVec2::new(
            (-g.x * gy.y + gy.x * g.y) / det,
            (-gx.x * g.y + gx.y * g.x) / det,
        );
        if delta.dot(g) > 0.0 {
            delta = -g * 1e-3; // not a descent direction: fall back to a small gradient step
        }
        let here = path(q);
        let mut step = 1.0;
        while path(q + delta * step) > here && step > 1e-12 {
            step *= 0.5;
        }
        let moved = delta * step;
        q += moved;
        if moved.length() < 1e-10 {
            return Some(point(q).as_vec3());
        }
    }
    None
}

/// Connects diffuse point `p` to the point source `source`. `in_liquid` says whether P lies
/// under the free surface. Returns `None` where the source cannot light P (a projector shadow).
pub fn connect(
    world: &World,
    surface: Option<&FreeSurface>,
    p: Vec3,
    normal: Vec3,
    in_liquid: bool,
    source: Vec3,
    band: Band,
) -> Option<Connection> {
    let start = p + normal * RAY_EPSILON_M;
    if !in_liquid {
        let d = source - start;
        let len = d.length();
        let ray = bvh::ray(start.into(), (d / len).into(), 0.0, len);
        if world.any_hit(ray).is_some() {
            return None;
        }
        return Some(Connection {
            dir_from_source: -d / len,
            transmittance: 1.0,
            path_m: len,
            dir_at_p: -d / len,
            refraction_point: None,
        });
    }
    let surface = surface?;
    let n_liquid = world.ior(crate::gpu_types::MEDIUM_LIQUID, band);
    let x = refraction_point(surface, p, source, n_liquid)?;
    // The source must see X on the free surface, unobstructed ...
    let to_x = x - source;
    let len_air = to_x.length();
    let dir = to_x / len_air;
    let hit = world.intersect(source, dir, len_air + 1e-3)?;
    if world.label(hit.prim) != Label::LiquidSurface || (hit.point - x).length() > 1e-4 {
        return None;
    }
    // ... and X must see P through the liquid.
    let inside = x - Vec3::Z * RAY_EPSILON_M;
    let to_p = start - inside;
    let len_liquid = to_p.length();
    let ray = bvh::ray(inside.into(), (to_p / len_liquid).into(), 0.0, len_liquid);
    if world.any_hit(ray).is_some() {
        return None;
    }
    let eta = 1.0 / n_liquid;
    let f = fresnel_dielectric(-dir.dot(hit.normal), eta);
    let absorb = world
        .absorb(crate::gpu_types::MEDIUM_LIQUID, len_liquid, band)
        .x;
    Some(Connection {
        dir_from_source: dir,
        transmittance: (1.0 - f) * absorb,
        path_m: len_air + len_liquid,
        dir_at_p: to_p / len_liquid,
        refraction_point: Some(x),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refraction_point_converges_at_steep_incidence() {
        // Projector 0.7 m away, P 5–66 mm under the surface, incidence up to 89°.
        let surface = FreeSurface::Flat { z_m: 0.07 };
        let n = 1.3281;
        for deg in [0.0f32, 30.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 89.0] {
            for depth in [0.005f32, 0.02, 0.066] {
                let a = deg.to_radians();
                let s = Vec3::new(0.7 * a.sin(), 0.0, 0.07 + 0.7 * a.cos());
                let p = Vec3::new(0.01, 0.005, 0.07 - depth);
                let x = refraction_point(&surface, p, s, n)
                    .unwrap_or_else(|| panic!("no convergence at {deg}°, depth {depth}"));
                let sin_in = (x - s).normalize().truncate().length();
                let sin_out = (p - x).normalize().truncate().length();
                assert!((sin_in - n * sin_out).abs() < 1e-4, "{deg}° {depth}");
            }
        }
    }

    #[test]
    fn refraction_point_obeys_snell_in_the_plane_of_incidence() {
        let surface = FreeSurface::Flat { z_m: 0.05 };
        let p = Vec3::new(0.01, -0.02, 0.01);
        let s = Vec3::new(0.3, 0.2, 0.7);
        let n = 1.3281;
        let x = refraction_point(&surface, p, s, n).unwrap();
        assert!((x.z - 0.05).abs() < 1e-7);
        let down = (p - x).normalize(); // refracted ray in the liquid
        let incoming = (x - s).normalize(); // ray from the source
        let sin_in = incoming.truncate().length();
        let sin_out = down.truncate().length();
        assert!(
            (sin_in - n * sin_out).abs() < 1e-5,
            "{sin_in} vs {}",
            n * sin_out
        );
        // Coplanar: the horizontal parts point the same way.
        let cross = incoming.truncate().perp_dot(down.truncate());
        assert!(cross.abs() < 1e-5);
    }
}
