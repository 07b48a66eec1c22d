//! The CPU tracer: closest-hit and transmittance queries over the [`World`], and the specular
//! interface logic shared by every camera. This is the readable oracle the GPU path mirrors.

use super::bvh;
use crate::gpu_types::{material_kind, GpuMedium};
use crate::optics::{beer_lambert, fresnel_dielectric, reflect, refract};
use crate::world::World;
use glam::{Vec3, Vec3A};
use obvhs::ray::{Ray, RayHit};

/// Offset of secondary ray origins along the geometric normal, metres. Scenes are ~0.1–4 m across;
/// 1e-5 m is far above f32 rounding there (~6e-8 m at 1 m) and far below any feature size.
pub const RAY_EPSILON_M: f32 = 1e-5;

/// Which light the query is about: visible light for the RGB camera, 830 nm for the IR sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Band {
    /// Visible light, three channels (linear RGB).
    Rgb,
    /// 830 nm; the three channels carry the same value.
    Ir,
}

/// A ray–surface intersection.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray, metres.
    pub t: f32,
    /// Triangle index (leaf order).
    pub prim: usize,
    /// Hit point, metres.
    pub point: Vec3,
    /// Unit geometric normal facing the incoming ray.
    pub normal: Vec3,
    /// True when the ray arrived on the triangle's front side (the side its normal points to).
    pub front: bool,
}

impl Hit {
    /// Medium the ray travelled through to reach this hit.
    pub fn incoming_medium(&self, world: &World) -> u32 {
        let info = world.tri_info[self.prim];
        if self.front {
            info.front_medium
        } else {
            info.back_medium
        }
    }

    /// Medium on the far side of the surface.
    pub fn outgoing_medium(&self, world: &World) -> u32 {
        let info = world.tri_info[self.prim];
        if self.front {
            info.back_medium
        } else {
            info.front_medium
        }
    }

    /// Interpolated shading normal, flipped to the incoming side.
    pub fn shading_normal(&self, world: &World, dir: Vec3) -> Vec3 {
        let tri = &world.triangles[self.prim];
        let (u, v) = bvh::barycentric(tri, Vec3A::from(self.point - dir * self.t), dir.into());
        let n = world.tri_normals[self.prim].n;
        let [n0, n1, n2] = n.map(|c| Vec3::new(c[0], c[1], c[2]));
        let ns = (n0 * (1.0 - u - v) + n1 * u + n2 * v).normalize_or_zero();
        if ns == Vec3::ZERO {
            return self.normal;
        }
        if ns.dot(self.normal) < 0.0 {
            -ns
        } else {
            ns
        }
    }
}

impl World {
    /// Closest hit along `origin + t·dir`, `t ∈ (0, t_max)`; `dir` must be a unit vector.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        let ray = bvh::ray(origin.into(), dir.into(), 0.0, t_max);
        let (t, prim) = self.closest_hit(ray)?;
        let ng: Vec3 = self.geometric_normal(prim).into();
        let front = ng.dot(dir) < 0.0;
        Some(Hit {
            t,
            prim,
            point: origin + dir * t,
            normal: if front { ng } else { -ng },
            front,
        })
    }

    /// The closest triangle along `ray`: (t, triangle index).
    pub fn closest_hit(&self, ray: Ray) -> Option<(f32, usize)> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.closest_hit_avx2(ray) };
        }
        self.closest_hit_portable(ray)
    }

    /// Some triangle along `ray` (the first one the traversal meets, not the closest), if any.
    pub fn any_hit(&self, ray: Ray) -> Option<usize> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.any_hit_avx2(ray) };
        }
        self.any_hit_portable(ray)
    }

    #[inline(always)]
    fn closest_hit_portable(&self, mut ray: Ray) -> Option<(f32, usize)> {
        if self.bvh_depth >= bvh::MAX_STACK {
            ray.inv_direction = bvh::robust_inverse(ray.direction); // `bvh::ray` leaves it unset
            let mut hit = RayHit::none();
            return self
                .bvh
                .ray_traverse(ray, &mut hit, |ray, id| {
                    bvh::intersect_triangle(&self.triangles[id], ray)
                })
                .then_some((hit.t, hit.primitive_id as usize));
        }
        let id = bvh::traverse(&self.bvh.nodes, &mut ray, false, |ray, id| {
            bvh::intersect_triangle(&self.triangles[id], ray)
        })?;
        Some((ray.tmax, id))
    }

    #[inline(always)]
    fn any_hit_portable(&self, mut ray: Ray) -> Option<usize> {
        if self.bvh_depth >= bvh::MAX_STACK {
            ray.inv_direction = bvh::robust_inverse(ray.direction); // `bvh::ray` leaves it unset
            let mut blocker = None;
            self.bvh.ray_traverse_miss(ray, |ray, id| {
                let t = bvh::intersect_triangle(&self.triangles[id], ray);
                if t < ray.tmax {
                    blocker = Some(id);
                }
                t
            });
            return blocker;
        }
        bvh::traverse(&self.bvh.nodes, &mut ray, true, |ray, id| {
            bvh::intersect_triangle(&self.triangles[id], ray)
        })
    }

    // The same traversal compiled for AVX2: obvhs' box tests need fewer instructions with VEX
    // encoding. Rust never contracts a·b + c into FMA, so results are bit-identical.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn closest_hit_avx2(&self, ray: Ray) -> Option<(f32, usize)> {
        self.closest_hit_portable(ray)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn any_hit_avx2(&self, ray: Ray) -> Option<usize> {
        self.any_hit_portable(ray)
    }

    /// Refractive index of `medium` in `band`.
    pub fn ior(&self, medium: u32, band: Band) -> f32 {
        let m = &self.media[medium as usize];
        match band {
            Band::Rgb => m.n_rgb,
            Band::Ir => m.n_ir,
        }
    }

    /// Beer–Lambert transmittance of `distance` metres of `medium` in `band`.
    pub fn absorb(&self, medium: u32, distance: f32, band: Band) -> Vec3 {
        let m: &GpuMedium = &self.media[medium as usize];
        if medium == crate::gpu_types::MEDIUM_AIR {
            return Vec3::ONE; // air does not absorb over a few metres
        }
        match band {
            Band::Rgb => Vec3::from(m.sigma_a_rgb).map(|s| beer_lambert(s, distance)),
            Band::Ir => Vec3::splat(beer_lambert(m.sigma_a_ir, distance)),
        }
    }

    /// Whether the surface of `hit` lets light through in `band`: a refracting interface whose
    /// two media are clear there (precomputed per triangle in `clear_bands`).
    #[inline]
    pub fn is_clear_interface(&self, hit: &Hit, band: Band) -> bool {
        let bit = match band {
            Band::Ir => 1,
            Band::Rgb => 2,
        };
        self.clear_bands[hit.prim] & bit != 0
    }

    /// Fraction of light that travels from `from` to `to` along the straight segment: 0 behind
    /// anything opaque, attenuated (not bent) by Fresnel transmission through clear interfaces
    /// and by absorption in the media between them. Used for shadow rays to lights.
    pub fn transmittance(&self, from: Vec3, to: Vec3, band: Band) -> Vec3 {
        let delta = to - from;
        let mut remaining = delta.length();
        let dir = delta / remaining;
        // Most shadow rays meet nothing or something opaque: an any-hit query settles those
        // without the ordered walk through interfaces below.
        let ray = bvh::ray(from.into(), dir.into(), 0.0, remaining);
        let Some(blocker) = self.any_hit(ray) else {
            return Vec3::ONE;
        };
        let kind = self.materials[self.tri_info[blocker].material as usize].kind;
        if kind != material_kind::INTERFACE {
            return Vec3::ZERO;
        }
        let mut origin = from;
        let mut t = Vec3::ONE;
        for _ in 0..16 {
            let Some(hit) = self.intersect(origin, dir, remaining) else {
                return t;
            };
            if !self.is_clear_interface(&hit, band) {
                return Vec3::ZERO;
            }
            t *= self.absorb(hit.incoming_medium(self), hit.t, band);
            let eta = self.ior(hit.incoming_medium(self), band)
                / self.ior(hit.outgoing_medium(self), band);
            t *= 1.0 - fresnel_dielectric(-dir.dot(hit.normal), eta);
            origin = hit.point + dir * RAY_EPSILON_M;
            remaining -= hit.t + RAY_EPSILON_M;
            if remaining <= 0.0 {
                return t;
            }
        }
        t
    }

    /// Transmittance towards infinity along `dir` (environment light), as [`World::transmittance`].
    pub fn transmittance_to_infinity(&self, from: Vec3, dir: Vec3, band: Band) -> Vec3 {
        self.transmittance(from, from + dir * 1.0e3, band)
    }
}

/// What a ray does at a clear interface: the new direction, its weight, and whether it was
/// transmitted.
#[derive(Clone, Copy, Debug)]
pub struct Scatter {
    /// New unit direction.
    pub dir: Vec3,
    /// New origin, offset off the surface to the side the ray leaves on.
    pub origin: Vec3,
    /// True for refraction into the other medium, false for reflection.
    pub transmitted: bool,
}

/// Reflects or refracts at a clear interface. `u` picks reflection with probability equal to the
/// Fresnel reflectance (so the estimator's weight stays 1); `u = 1.0` always refracts (unless the
/// ray is totally internally reflected).
pub fn scatter_interface(world: &World, hit: &Hit, dir: Vec3, band: Band, u: f32) -> Scatter {
    let n1 = world.ior(hit.incoming_medium(world), band);
    let n2 = world.ior(hit.outgoing_medium(world), band);
    let eta = n1 / n2;
    let cos_i = -dir.dot(hit.normal);
    let f = fresnel_dielectric(cos_i, eta);
    let refracted = if u >= f {
        refract(dir, hit.normal, eta)
    } else {
        None
    };
    match refracted {
        Some(t) => Scatter {
            dir: t,
            origin: hit.point - hit.normal * RAY_EPSILON_M,
            transmitted: true,
        },
        None => Scatter {
            dir: reflect(dir, hit.normal),
            origin: hit.point + hit.normal * RAY_EPSILON_M,
            transmitted: false,
        },
    }
}

/// The end of a refraction-only chain: the first surface that is not a clear interface.
#[derive(Clone, Copy, Debug)]
pub struct ChainEnd {
    /// The hit on the non-clear surface.
    pub hit: Hit,
    /// Direction of the last segment.
    pub dir: Vec3,
    /// Radiance throughput of the chain: Beer–Lambert and Fresnel transmittance, times
    /// (n_start/n_end)² when the chain ends in a medium of another index than it started in
    /// (L/n² is invariant along a ray: radiance leaving water into air is divided by n²).
    pub throughput: Vec3,
    /// Number of clear interfaces crossed (or reflected off under TIR).
    pub interfaces: u32,
}

/// Follows a ray through clear interfaces, always refracting (reflecting only under total
/// internal reflection), until it meets a surface that is not a clear interface. This is the
/// deterministic path a sensor's ray takes to the diffuse point it sees.
pub fn specular_chain(
    world: &World,
    mut origin: Vec3,
    mut dir: Vec3,
    band: Band,
    max_interfaces: u32,
) -> Option<ChainEnd> {
    let mut throughput = Vec3::ONE;
    let mut n_start = None;
    for interfaces in 0..=max_interfaces {
        let hit = world.intersect(origin, dir, f32::INFINITY)?;
        let medium = hit.incoming_medium(world);
        throughput *= world.absorb(medium, hit.t, band);
        let n_here = world.ior(medium, band);
        let n_start = *n_start.get_or_insert(n_here);
        if !world.is_clear_interface(&hit, band) {
            if n_here != n_start {
                let ratio = n_start / n_here;
                throughput *= ratio * ratio;
            }
            return Some(ChainEnd {
                hit,
                dir,
                throughput,
                interfaces,
            });
        }
        let s = scatter_interface(world, &hit, dir, band, 1.0);
        if s.transmitted {
            let eta = world.ior(hit.incoming_medium(world), band)
                / world.ior(hit.outgoing_medium(world), band);
            throughput *= 1.0 - fresnel_dielectric(-dir.dot(hit.normal), eta);
        }
        origin = s.origin;
        dir = s.dir;
    }
    None
}
