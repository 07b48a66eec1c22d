//! RANSAC fits of the table plane and the cup's outer cylinder to an oriented point cloud
//! (paper 1, III-A: "we locate the cup by detecting a cylinder in the point cloud using RANSAC").
//!
//! The cylinder model is the one of PCL's `SACMODEL_CYLINDER`: two points with normals fix the
//! axis direction (n₁ × n₂) and the axis line (where the two normal lines meet). Points with
//! normals make a table (all normals parallel) a degenerate sample, so the fit is not drawn to it.

use crate::rng::SampleRng;
use glam::Vec3;

/// Points with unit normals, in the depth camera's frame (m).
#[derive(Clone, Debug, Default)]
pub struct OrientedCloud {
    /// Positions.
    pub points: Vec<Vec3>,
    /// Unit normals, facing the camera.
    pub normals: Vec<Vec3>,
}

impl OrientedCloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The subset at `idx`.
    pub fn select(&self, idx: &[usize]) -> OrientedCloud {
        OrientedCloud {
            points: idx.iter().map(|&i| self.points[i]).collect(),
            normals: idx.iter().map(|&i| self.normals[i]).collect(),
        }
    }
}

/// A plane n·p + d = 0 with unit n.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vec3,
    /// Offset (m).
    pub d: f32,
}

impl Plane {
    /// Signed distance of `p` (m), positive on the normal's side.
    pub fn distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) + self.d
    }
}

/// An infinite cylinder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// A point on the axis.
    pub point: Vec3,
    /// Unit axis direction.
    pub axis: Vec3,
    /// Radius (m).
    pub radius: f32,
}

impl Cylinder {
    /// The component of `p − point` perpendicular to the axis.
    pub fn radial(&self, p: Vec3) -> Vec3 {
        let q = p - self.point;
        q - self.axis * q.dot(self.axis)
    }
}

/// Tolerances of the fits.
#[derive(Clone, Copy, Debug)]
pub struct RansacParams {
    /// Hypotheses drawn.
    pub iterations: u32,
    /// Inlier distance (m).
    pub distance_m: f32,
    /// Largest angle between a point's normal and the model's (degrees).
    pub normal_deg: f32,
    /// Accepted cylinder radii (m).
    pub radius_range_m: [f32; 2],
    /// Seed of the hypothesis stream (fits are deterministic).
    pub seed: u32,
}

impl Default for RansacParams {
    fn default() -> Self {
        RansacParams {
            iterations: 600,
            distance_m: 0.003,
            normal_deg: 30.0,
            radius_range_m: [0.015, 0.15],
            seed: 1,
        }
    }
}

fn pick(rng: &mut SampleRng, n: usize) -> usize {
    ((rng.next_u32() as u64 * n as u64) >> 32) as usize
}

/// Fits the dominant plane; returns it (normal facing the camera at the origin) and its inliers.
pub fn fit_plane(cloud: &OrientedCloud, p: &RansacParams) -> Option<(Plane, Vec<usize>)> {
    let n = cloud.len();
    if n < 3 {
        return None;
    }
    let cos_tol = p.normal_deg.to_radians().cos();
    let mut rng = SampleRng::new(p.seed, 0, 0, 0);
    // Score hypotheses on a fixed subset; count the winner's inliers on all points.
    let stride = (n / 4000).max(1);
    let score = |pl: &Plane, step: usize| {
        (0..n)
            .step_by(step)
            .filter(|&i| is_plane_inlier(pl, cloud, i, p.distance_m, cos_tol))
            .count()
    };
    let mut best: Option<(Plane, usize)> = None;
    for _ in 0..p.iterations {
        let (a, b, c) = (pick(&mut rng, n), pick(&mut rng, n), pick(&mut rng, n));
        let (pa, pb, pc) = (cloud.points[a], cloud.points[b], cloud.points[c]);
        let normal = (pb - pa).cross(pc - pa);
        if normal.length() < 1e-7 {
            continue;
        }
        let mut normal = normal.normalize();
        if normal.dot(pa) > 0.0 {
            normal = -normal; // face the camera at the origin
        }
        let pl = Plane {
            normal,
            d: -normal.dot(pa),
        };
        let s = score(&pl, stride);
        if best.is_none_or(|(_, bs)| s > bs) {
            best = Some((pl, s));
        }
    }
    let (mut pl, _) = best?;
    // Refine: least-squares plane of the inliers (smallest principal direction).
    for _ in 0..2 {
        let inl: Vec<usize> = (0..n)
            .filter(|&i| is_plane_inlier(&pl, cloud, i, p.distance_m, cos_tol))
            .collect();
        if inl.len() < 3 {
            return None;
        }
        if let Some(refined) =
            least_squares_plane(&inl.iter().map(|&i| cloud.points[i]).collect::<Vec<_>>())
        {
            pl = if refined.normal.dot(pl.normal) < 0.0 {
                Plane {
                    normal: -refined.normal,
                    d: -refined.d,
                }
            } else {
                refined
            };
        }
    }
    let inl: Vec<usize> = (0..n)
        .filter(|&i| is_plane_inlier(&pl, cloud, i, p.distance_m, cos_tol))
        .collect();
    Some((pl, inl))
}

fn is_plane_inlier(pl: &Plane, c: &OrientedCloud, i: usize, dist: f32, cos_tol: f32) -> bool {
    pl.distance(c.points[i]).abs() < dist && c.normals[i].dot(pl.normal).abs() > cos_tol
}

/// The least-squares plane through `pts` (eigenvector of the smallest covariance eigenvalue).
pub fn least_squares_plane(pts: &[Vec3]) -> Option<Plane> {
    if pts.len() < 3 {
        return None;
    }
    let mean = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for p in pts {
        let q = (*p - mean).as_dvec3();
        let v = nalgebra::Vector3::new(q.x, q.y, q.z);
        cov += v * v.transpose();
    }
    let eig = cov.symmetric_eigen();
    let k = (0..3)
        .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap();
    let e = eig.eigenvectors.column(k);
    let normal = Vec3::new(e[0] as f32, e[1] as f32, e[2] as f32).normalize();
    Some(Plane {
        normal,
        d: -normal.dot(mean),
    })
}

/// The cylinder through two oriented points, or `None` for a degenerate pair (parallel normals).
/// `outward` asks for normals that point away from the axis (an outer wall seen from outside).
pub fn cylinder_from_two(
    p1: Vec3,
    n1: Vec3,
    p2: Vec3,
    n2: Vec3,
    outward: bool,
) -> Option<Cylinder> {
    let c = n1.cross(n2);
    let s2 = c.length_squared();
    if s2 < 0.05 {
        return None; // normals within ~13° of each other: no stable axis
    }
    let axis = c / s2.sqrt();
    // p1 + t n1 meets the line p2 + s n2 (both ⊥ axis after projection).
    let t = (p2 - p1).cross(n2).dot(c) / s2;
    if outward && t > 0.0 {
        return None;
    }
    let centre = p1 + n1 * t;
    let cyl = Cylinder {
        point: centre,
        axis,
        radius: 0.0,
    };
    let r1 = cyl.radial(p1).length();
    let r2 = cyl.radial(p2).length();
    Some(Cylinder {
        radius: 0.5 * (r1 + r2),
        ..cyl
    })
}

/// Whether point `i` lies on the cylinder's outer surface with its normal along the radial
/// direction.
pub fn is_cylinder_inlier(
    cyl: &Cylinder,
    c: &OrientedCloud,
    i: usize,
    dist: f32,
    cos_tol: f32,
) -> bool {
    let r = cyl.radial(c.points[i]);
    let len = r.length();
    (len - cyl.radius).abs() < dist && len > 1e-6 && c.normals[i].dot(r / len) > cos_tol
}

/// Fits the outer cylinder (normals pointing away from the axis); returns it and its inliers.
pub fn fit_cylinder(cloud: &OrientedCloud, p: &RansacParams) -> Option<(Cylinder, Vec<usize>)> {
    let n = cloud.len();
    if n < 2 {
        return None;
    }
    let cos_tol = p.normal_deg.to_radians().cos();
    let mut rng = SampleRng::new(p.seed, 1, 0, 0);
    let stride = (n / 3000).max(1);
    let mut best: Option<(Cylinder, usize)> = None;
    for _ in 0..p.iterations {
        let (a, b) = (pick(&mut rng, n), pick(&mut rng, n));
        let Some(cyl) = cylinder_from_two(
            cloud.points[a],
            cloud.normals[a],
            cloud.points[b],
            cloud.normals[b],
            true,
        ) else {
            continue;
        };
        if cyl.radius < p.radius_range_m[0] || cyl.radius > p.radius_range_m[1] {
            continue;
        }
        let s = (0..n)
            .step_by(stride)
            .filter(|&i| is_cylinder_inlier(&cyl, cloud, i, p.distance_m, cos_tol))
            .count();
        if best.is_none_or(|(_, bs)| s > bs) {
            best = Some((cyl, s));
        }
    }
    let (mut cyl, _) = best?;
    // Refine: axis from the inliers' normals (the direction most perpendicular to all of them),
    // then centre and radius by an algebraic circle fit in the plane perpendicular to it.
    for _ in 0..3 {
        let inl: Vec<usize> = (0..n)
            .filter(|&i| is_cylinder_inlier(&cyl, cloud, i, p.distance_m * 1.5, cos_tol))
            .collect();
        if inl.len() < 10 {
            break;
        }
        if let Some(refined) = refine_cylinder(cloud, &inl, cyl) {
            cyl = refined;
        }
    }
    let inl: Vec<usize> = (0..n)
        .filter(|&i| is_cylinder_inlier(&cyl, cloud, i, p.distance_m, cos_tol))
        .collect();
    if inl.len() < 10 || cyl.radius < p.radius_range_m[0] || cyl.radius > p.radius_range_m[1] {
        return None;
    }
    Some((cyl, inl))
}

fn refine_cylinder(cloud: &OrientedCloud, inl: &[usize], cyl: Cylinder) -> Option<Cylinder> {
    // Axis: the eigenvector of Σ n nᵀ with the smallest eigenvalue.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for &i in inl {
        let q = cloud.normals[i].as_dvec3();
        let v = nalgebra::Vector3::new(q.x, q.y, q.z);
        m += v * v.transpose();
    }
    let eig = m.symmetric_eigen();
    let k = (0..3)
        .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap();
    let e = eig.eigenvectors.column(k);
    let mut axis = Vec3::new(e[0] as f32, e[1] as f32, e[2] as f32).normalize();
    if axis.dot(cyl.axis) < 0.0 {
        axis = -axis;
    }
    // Kåsa circle fit in the plane ⊥ axis: x² + y² + D x + E y + F = 0.
    let u = axis.any_orthonormal_vector();
    let w = axis.cross(u);
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for &i in inl {
        let q = cloud.points[i] - cyl.point;
        let (x, y) = (q.dot(u) as f64, q.dot(w) as f64);
        let row = nalgebra::Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb += row * (-(x * x + y * y));
    }
    let sol = ata.lu().solve(&atb)?;
    let (cx, cy) = (-sol[0] / 2.0, -sol[1] / 2.0);
    let r2 = cx * cx + cy * cy - sol[2];
    if r2 <= 0.0 {
        return None;
    }
    Some(Cylinder {
        point: cyl.point + u * cx as f32 + w * cy as f32,
        axis,
        radius: r2.sqrt() as f32,
    })
}

/// A circle in a plane: centre (2-D) and radius (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle2 {
    /// Centre.
    pub centre: glam::Vec2,
    /// Radius (m).
    pub radius: f32,
}

/// The circle through three points, if they are not collinear.
pub fn circle_from_three(a: glam::Vec2, b: glam::Vec2, c: glam::Vec2) -> Option<Circle2> {
    let d = 2.0 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
    if d.abs() < 1e-12 {
        return None;
    }
    let (a2, b2, c2) = (a.length_squared(), b.length_squared(), c.length_squared());
    let centre = glam::Vec2::new(
        (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
        (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d,
    );
    Some(Circle2 {
        centre,
        radius: (a - centre).length(),
    })
}

/// RANSAC circle through points with outward 2-D normals (an outer wall seen from outside), then
/// a geometric (Gauss–Newton) refit of the inliers: minimises Σ (|p − c| − R)², which, unlike an
/// algebraic fit, is not biased towards small radii on the short arc a camera sees.
pub fn fit_circle(
    pts: &[glam::Vec2],
    normals: &[glam::Vec2],
    p: &RansacParams,
) -> Option<(Circle2, Vec<usize>)> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let cos_tol = p.normal_deg.to_radians().cos();
    let inlier = |c: &Circle2, i: usize| {
        let d = pts[i] - c.centre;
        let len = d.length();
        (len - c.radius).abs() < p.distance_m && len > 1e-6 && normals[i].dot(d / len) > cos_tol
    };
    let mut rng = SampleRng::new(p.seed, 2, 0, 0);
    let stride = (n / 3000).max(1);
    let mut best: Option<(Circle2, usize)> = None;
    for _ in 0..p.iterations {
        let (a, b, c) = (pick(&mut rng, n), pick(&mut rng, n), pick(&mut rng, n));
        let Some(circ) = circle_from_three(pts[a], pts[b], pts[c]) else {
            continue;
        };
        if circ.radius < p.radius_range_m[0] || circ.radius > p.radius_range_m[1] {
            continue;
        }
        let s = (0..n).step_by(stride).filter(|&i| inlier(&circ, i)).count();
        if best.is_none_or(|(_, bs)| s > bs) {
            best = Some((circ, s));
        }
    }
    let (mut circ, _) = best?;
    for _ in 0..4 {
        let inl: Vec<usize> = (0..n).filter(|&i| inlier(&circ, i)).collect();
        if inl.len() < 3 {
            return None;
        }
        circ = geometric_circle(&inl.iter().map(|&i| pts[i]).collect::<Vec<_>>(), circ);
    }
    let inl: Vec<usize> = (0..n).filter(|&i| inlier(&circ, i)).collect();
    Some((circ, inl))
}

/// Gauss–Newton on the geometric circle residuals |p − c| − R, from `start`.
pub fn geometric_circle(pts: &[glam::Vec2], start: Circle2) -> Circle2 {
    let (mut cx, mut cy, mut r) = (
        start.centre.x as f64,
        start.centre.y as f64,
        start.radius as f64,
    );
    for _ in 0..20 {
        let mut jtj = nalgebra::Matrix3::<f64>::zeros();
        let mut jtr = nalgebra::Vector3::<f64>::zeros();
        for p in pts {
            let (dx, dy) = (p.x as f64 - cx, p.y as f64 - cy);
            let d = (dx * dx + dy * dy).sqrt().max(1e-12);
            let res = d - r;
            let j = nalgebra::Vector3::new(-dx / d, -dy / d, -1.0);
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let Some(step) = jtj.lu().solve(&(-jtr)) else {
            break;
        };
        cx += step[0];
        cy += step[1];
        r += step[2];
        if step.norm() < 1e-9 {
            break;
        }
    }
    Circle2 {
        centre: glam::Vec2::new(cx as f32, cy as f32),
        radius: r as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A noisy upright-ish cylinder (1 mm position noise, 5° normal noise) among as many random
    /// outliers: the fit recovers the radius within 1.5 mm and the axis within 3°.
    #[test]
    fn cylinder_with_half_outliers() {
        let mut rng = SampleRng::new(9, 0, 0, 0);
        let mut g = || rng.next_f32();
        let axis = Vec3::new(0.1, -0.2, 1.0).normalize();
        let centre = Vec3::new(0.02, -0.01, 0.7);
        let (u, w) = (
            axis.any_orthonormal_vector(),
            axis.cross(axis.any_orthonormal_vector()),
        );
        let radius = 0.042;
        let mut cloud = OrientedCloud::default();
        for _ in 0..1500 {
            // The half of the wall a camera sees.
            let theta = std::f32::consts::PI * (0.5 + g());
            let radial = u * theta.cos() + w * theta.sin();
            let h = 0.09 * g();
            let noise = Vec3::new(g() - 0.5, g() - 0.5, g() - 0.5) * 0.0035;
            cloud
                .points
                .push(centre + axis * h + radial * radius + noise);
            let tilt = Vec3::new(g() - 0.5, g() - 0.5, g() - 0.5) * 0.15;
            cloud.normals.push((radial + tilt).normalize());
            // An outlier: anywhere in a 20 cm box, any direction.
            let p = centre + Vec3::new(g() - 0.5, g() - 0.5, g() - 0.5) * 0.2;
            let n = Vec3::new(g() - 0.5, g() - 0.5, g() - 0.5).normalize();
            cloud.points.push(p);
            cloud.normals.push(n);
        }
        let (cyl, inl) = fit_cylinder(&cloud, &RansacParams::default()).expect("a cylinder");
        let angle = cyl.axis.dot(axis).abs().min(1.0).acos().to_degrees();
        assert!(angle < 3.0, "axis off by {angle}°");
        assert!(
            (cyl.radius - radius).abs() < 0.0015,
            "radius {}",
            cyl.radius
        );
        assert!(
            cyl.radial(centre).length() < 0.002,
            "axis misses the centre"
        );
        assert!(inl.len() > 1000, "{} inliers", inl.len());
    }

    /// The geometric circle fit on a 120° arc with noise is unbiased where an algebraic fit
    /// shrinks; the three-point circle is exact.
    #[test]
    fn circles() {
        let c = circle_from_three(
            glam::Vec2::new(1.0, 0.0),
            glam::Vec2::new(0.0, 1.0),
            glam::Vec2::new(-1.0, 0.0),
        )
        .unwrap();
        assert!(c.centre.length() < 1e-6 && (c.radius - 1.0).abs() < 1e-6);
        let mut rng = SampleRng::new(4, 0, 0, 0);
        let (mut pts, mut nrm) = (Vec::new(), Vec::new());
        for k in 0..400 {
            let t = (k as f32 / 400.0 - 0.5) * 2.1;
            let dir = glam::Vec2::new(t.cos(), t.sin());
            pts.push(glam::Vec2::new(0.01, 0.02) + dir * (0.04 + 0.0015 * rng.next_gaussian()));
            nrm.push(dir);
        }
        let (fit, inl) = fit_circle(&pts, &nrm, &RansacParams::default()).unwrap();
        assert!((fit.radius - 0.04).abs() < 0.0005, "{fit:?}");
        assert!(
            (fit.centre - glam::Vec2::new(0.01, 0.02)).length() < 0.0007,
            "{fit:?}"
        );
        assert!(inl.len() > 300);
    }
}
