//! Specular connections: how light from a point source (the IR projector) reaches a diffuse
//! point P, possibly through the liquid's free surface.
//!
//! A path tracer that only traces from the camera can never carry a point source's light through
//! a smooth dielectric onto a diffuse surface, so the connection is solved explicitly (docs/physics.md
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
    /// Cross-section of the ray tube at P per unit solid angle at the source, m²/sr
    /// ([`ray_tube_section`]): the squared distance in air, narrowed by refraction.
    pub tube_section_m2_sr: f32,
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
    let mut last = DVec2::ZERO;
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
        while path(q + delta * step) > here + PATH_NOISE_M && step > 1e-12 {
            step *= 0.5;
        }
        let moved = delta * step;
        q += moved;
        if moved.length() < CONVERGED_STEP_M {
            return Some(point(q).as_vec3());
        }
        // A sloshing surface's B(r) is linear between table entries, so its slope jumps at each
        // entry's radius; where Fermat's point sits on such a kink ∇L has no root and Newton
        // bounces across it by microns. The kink is the minimum: take the bounce's midpoint
        // (as the GPU does).
        if moved.length() < 1e-5 && (moved + last).length() < 0.1 * moved.length() {
            return Some(point(q - moved * 0.5).as_vec3());
        }
        last = moved;
    }
    None
}

/// Optical-path noise of [`refraction_point`]'s line search, metres: the surface's heights are
/// f32 (rounding ~4 nm at 0.07 m), so a strict decrease test cannot see the last nanometres of
/// descent and would stall microns short of the root on a sloshing surface.
const PATH_NOISE_M: f64 = 1e-8;

/// Newton has converged when its step is below this, metres: the f32 heights make steps of a few
/// nanometres noise, and X is then exact far beyond any use (the GPU stops at 0.1 µm).
const CONVERGED_STEP_M: f64 = 1e-8;

/// Step of the central differences that give the surface's curvature for [`ray_tube_section`],
/// metres: about four of the sloshing surface's radial table spacings (~0.08 mm), where its slope,
/// linear between entries, jumps: the section jumps by ≤ 0.3 % as a difference point crosses an
/// entry (0.25–0.8 % at 0.1 mm; the jump falls as 1/step). The truncation error is
/// (k·step)²/6 ≤ 0.07 % for the shortest m = 1 wave of a 4 cm cup (k = 8.54/R).
pub const CURVATURE_STEP_M: f64 = 3e-4;

/// The cross-section of the source's ray tube where it meets P, per unit solid angle at the
/// source, m²/sr: the irradiance at P from a point source of intensity I is
/// E = I · T · cos θ_P / section, with θ_P the arrival angle at P. In air the section is d² (the
/// inverse-square law); through the free surface refraction narrows the tube, e.g. to
/// (d_air + d_liquid/n)² for paraxial light under a flat surface.
///
/// `x` is the refraction point ([`refraction_point`]) through which light from `source` reaches
/// `p` (unit normal `normal`, either side) in the liquid of index `n`. The map from P to the
/// source direction w comes from Fermat's condition G(q; P) = ∇_q L = 0, L = n|X − P| + |X − S|,
/// X = (q, h(q)), by the implicit function theorem: dq/dP = H⁻¹ J_Xᵀ n(I − û ûᵀ)/|X − P|, with H
/// the Hessian of L in q and û = (X − P)/|X − P|; then dw/dP = (I − w wᵀ) J_X dq/dP / |X − S|.
/// The solid angle per unit area of P's tangent plane is J = |w · (dw/dt₁ × dw/dt₂)| and the
/// section is |cos θ_P| / J (docs/radiometry.md derives it). Never below [`MIN_TUBE_SECTION_M2_SR`]
/// (on a caustic, H singular, the tube closes and a point source's irradiance diverges; a pixel
/// sees it saturate), +∞ where J = 0 (no light arrives).
pub fn ray_tube_section(
    surface: &FreeSurface,
    p: Vec3,
    normal: Vec3,
    x: Vec3,
    source: Vec3,
    n: f32,
) -> f32 {
    let (p, x, s, n) = (p.as_dvec3(), x.as_dvec3(), source.as_dvec3(), n as f64);
    let (a, b) = (x - p, x - s);
    let (la, lb) = (a.length(), b.length());
    let (u, w) = (a / la, b / lb);
    let slope = |q: DVec2| {
        let (hx, hy) = surface.gradient_at(q.x as f32, q.y as f32);
        DVec2::new(hx as f64, hy as f64)
    };
    let q = x.truncate();
    let h1 = slope(q);
    // The surface's tangents (the columns of J_X) and its height Hessian (central differences
    // of the slope; zero for a flat surface).
    let (e1, e2) = (DVec3::new(1.0, 0.0, h1.x), DVec3::new(0.0, 1.0, h1.y));
    let curvature = match surface {
        FreeSurface::Flat { .. } => [DVec2::ZERO, DVec2::ZERO],
        FreeSurface::Waves { .. } => {
            let dx = DVec2::X * CURVATURE_STEP_M;
            let dy = DVec2::Y * CURVATURE_STEP_M;
            [
                (slope(q + dx) - slope(q - dx)) / (2.0 * CURVATURE_STEP_M),
                (slope(q + dy) - slope(q - dy)) / (2.0 * CURVATURE_STEP_M),
            ]
        }
    };
    // ∂²L/∂X² = n(I − û ûᵀ)/|X − P| + (I − w wᵀ)/|X − S|, applied to a vector.
    let liquid = |v: DVec3| (v - u * u.dot(v)) * (n / la);
    let air = |v: DVec3| (v - w * w.dot(v)) / lb;
    let g_z = n * u.z + w.z;
    let m = |v: DVec3| liquid(v) + air(v);
    let (m1, m2) = (m(e1), m(e2));
    let h = [
        [
            e1.dot(m1) + g_z * curvature[0].x,
            e1.dot(m2) + g_z * curvature[1].x,
        ],
        [
            e2.dot(m1) + g_z * curvature[0].y,
            e2.dot(m2) + g_z * curvature[1].y,
        ],
    ];
    let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
    if !det.is_finite() || det == 0.0 {
        return MIN_TUBE_SECTION_M2_SR;
    }
    // dw for a step t of P: dq = H⁻¹ (e1·K t, e2·K t) with K = n(I − û ûᵀ)/|X − P|.
    let dw = |t: DVec3| {
        let kt = liquid(t);
        let r = DVec2::new(e1.dot(kt), e2.dot(kt));
        let dq = DVec2::new(
            (h[1][1] * r.x - h[0][1] * r.y) / det,
            (h[0][0] * r.y - h[1][0] * r.x) / det,
        );
        air(e1 * dq.x + e2 * dq.y)
    };
    let nrm = normal.as_dvec3();
    let (t1, t2) = nrm.any_orthonormal_pair();
    let jacobian = w.dot(dw(t1).cross(dw(t2))).abs();
    ((nrm.dot(u).abs() / jacobian) as f32).max(MIN_TUBE_SECTION_M2_SR)
}

/// Smallest ray-tube section, m²/sr: a source 1 mm away, a million times the irradiance at 1 m,
/// which saturates any sensor pixel. Keeps the light finite on caustics.
pub const MIN_TUBE_SECTION_M2_SR: f32 = 1e-6;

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
            tube_section_m2_sr: len * len,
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
        tube_section_m2_sr: ray_tube_section(surface, p, normal, x, source, n_liquid),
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
    fn the_tube_under_a_flat_surface_has_the_closed_form_of_the_snell_map() {
        // Source at height b over the surface z = 0, horizontal bottom at depth a. By symmetry
        // about the vertical through S, dω/dA = sin θ_a dθ_a / (ρ dρ) with
        // ρ = b tan θ_a + a tan θ_w, sin θ_a = n sin θ_w (a different route from the implicit
        // function theorem of `ray_tube_section`).
        let (b, a, n) = (0.65f64, 0.05f64, 1.3281f64);
        let surface = FreeSurface::Flat { z_m: 0.0 };
        let source = Vec3::new(0.0, 0.0, b as f32);
        for deg in [0.5f64, 5.0, 20.0, 40.0, 60.0, 75.0] {
            let ta = deg.to_radians();
            let tw = (ta.sin() / n).asin();
            let rho = b * ta.tan() + a * tw.tan();
            let drho = b / ta.cos().powi(2) + a / tw.cos().powi(2) * ta.cos() / (n * tw.cos());
            let j = ta.sin() / (rho * drho);
            let expected = tw.cos() / j;
            let phi = 0.7f64;
            let p = Vec3::new(
                (rho * phi.cos()) as f32,
                (rho * phi.sin()) as f32,
                -a as f32,
            );
            let x = refraction_point(&surface, p, source, n as f32).unwrap();
            let section = ray_tube_section(&surface, p, Vec3::Z, x, source, n as f32) as f64;
            assert!(
                (section / expected - 1.0).abs() < 1e-4,
                "{deg}°: {section} vs {expected}"
            );
        }
        // Paraxial: (b + a/n)²; the path-length model (b + a)² is 9 % off here.
        let p = Vec3::new(1e-4, 0.0, -a as f32);
        let x = refraction_point(&surface, p, source, n as f32).unwrap();
        let section = ray_tube_section(&surface, p, Vec3::Z, x, source, n as f32) as f64;
        assert!(
            ((section / (b + a / n).powi(2)) - 1.0).abs() < 1e-5,
            "{section}"
        );
    }

    #[test]
    fn without_refraction_the_tube_is_the_inverse_square_law_for_any_receiver() {
        // n = 1: the path is straight and the section is d² whatever the receiver's tilt.
        let surface = FreeSurface::Flat { z_m: 0.07 };
        let source = Vec3::new(0.1, -0.05, 0.8);
        for (p, normal) in [
            (Vec3::new(0.02, 0.01, 0.03), Vec3::Z),
            (
                Vec3::new(-0.03, 0.02, 0.01),
                Vec3::new(0.3, -0.2, 0.9).normalize(),
            ),
            (
                Vec3::new(0.04, -0.03, 0.05),
                Vec3::new(-0.8, 0.1, 0.2).normalize(),
            ),
        ] {
            let x = refraction_point(&surface, p, source, 1.0).unwrap();
            let section = ray_tube_section(&surface, p, normal, x, source, 1.0);
            let d2 = (source - p).length_squared();
            assert!((section / d2 - 1.0).abs() < 1e-5, "{section} vs {d2}");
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
