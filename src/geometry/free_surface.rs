//! The liquid's free surface and the closed liquid volume it bounds with the container.
//!
//! The liquid is the region inside the container below the free surface. Its boundary is made of
//! the container's inner triangles below the surface (split exactly where they cross it) plus the
//! free surface itself, meshed inside the contact line. Both share the contact-line vertices, so the
//! liquid volume is watertight.

use super::mesh::{Label, Mesh};
use glam::Vec3;
use std::collections::HashMap;

/// Shape of the free surface.
#[derive(Clone, Debug, PartialEq)]
pub enum FreeSurface {
    /// A horizontal plane at height `z_m` (metres, world frame).
    Flat {
        /// Height of the surface above the table, metres.
        z_m: f32,
    },
    /// A sloshing surface: the mean level plus the m = 1 waves of [`RadialWaves`] about the
    /// container axis (the world z axis).
    Waves {
        /// Mean height of the surface, metres.
        z_m: f32,
        /// The elevation over the mean level.
        waves: std::sync::Arc<RadialWaves>,
    },
}

/// An m = 1 surface elevation η(r, θ) = A(r) cos(θ − θ₀), the shape every lateral push gives
/// (slosh::surface): stored as B(r) = A(r)/r on a fine radial table (B is smooth at the axis,
/// where A vanishes like r), so η = B(r) · (x cos θ₀ + y sin θ₀).
#[derive(Clone, Debug, PartialEq)]
pub struct RadialWaves {
    /// Direction θ₀ of the wave's crest at the wall, radians from +x (the push direction's
    /// opposite side rises first).
    pub direction: f32,
    /// Radius the table covers, metres; beyond it B keeps its last value.
    pub radius_m: f32,
    /// B at r_k = k · radius / (len − 1), 1/m · m = dimensionless slope-like values.
    pub b: Vec<f32>,
    /// The container axis (x, y), metres: the waves are centred on it.
    pub centre: [f32; 2],
}

impl RadialWaves {
    /// Tabulates A(r) (metres of elevation at radius r, metres) on `samples` radii up to
    /// `radius_m`.
    pub fn from_profile(
        amplitude: impl Fn(f64) -> f64,
        radius_m: f32,
        direction: f32,
        samples: usize,
    ) -> Self {
        let n = samples.max(2);
        let h = radius_m as f64 / (n - 1) as f64;
        let b = (0..n)
            .map(|k| {
                let r = k as f64 * h;
                if k == 0 {
                    // B(0) = A'(0): the slope at the axis.
                    (amplitude(h * 1e-3) / (h * 1e-3)) as f32
                } else {
                    (amplitude(r) / r) as f32
                }
            })
            .collect();
        RadialWaves {
            direction,
            radius_m,
            b,
            centre: [0.0, 0.0],
        }
    }

    /// (B, dB/dr) at radius r (linear between table entries).
    fn b_at(&self, r: f32) -> (f32, f32) {
        let n = self.b.len();
        let h = self.radius_m / (n - 1) as f32;
        let x = (r / h).clamp(0.0, (n - 1) as f32);
        let k = (x as usize).min(n - 2);
        let t = x - k as f32;
        let slope = (self.b[k + 1] - self.b[k]) / h;
        if r > self.radius_m {
            return (self.b[n - 1], 0.0);
        }
        (self.b[k] + t * (self.b[k + 1] - self.b[k]), slope)
    }

    /// Elevation at (x, y), metres.
    pub fn elevation(&self, x: f32, y: f32) -> f32 {
        let (x, y) = (x - self.centre[0], y - self.centre[1]);
        let (c, s) = (self.direction.cos(), self.direction.sin());
        self.b_at(x.hypot(y)).0 * (x * c + y * s)
    }

    /// (∂η/∂x, ∂η/∂y) at (x, y).
    pub fn gradient(&self, x: f32, y: f32) -> (f32, f32) {
        let (x, y) = (x - self.centre[0], y - self.centre[1]);
        let (c, s) = (self.direction.cos(), self.direction.sin());
        let r = x.hypot(y);
        let (b, db) = self.b_at(r);
        let u = x * c + y * s;
        if r <= 0.0 {
            return (b * c, b * s);
        }
        (db * x / r * u + b * c, db * y / r * u + b * s)
    }
}

impl FreeSurface {
    /// Surface height at (x, y), metres.
    pub fn height_at(&self, x: f32, y: f32) -> f32 {
        match self {
            FreeSurface::Flat { z_m } => *z_m,
            FreeSurface::Waves { z_m, waves } => z_m + waves.elevation(x, y),
        }
    }

    /// Surface slope (∂h/∂x, ∂h/∂y) at (x, y).
    pub fn gradient_at(&self, x: f32, y: f32) -> (f32, f32) {
        match self {
            FreeSurface::Flat { .. } => (0.0, 0.0),
            FreeSurface::Waves { waves, .. } => waves.gradient(x, y),
        }
    }

    /// Mean height of the surface, metres.
    pub fn mean_z(&self) -> f32 {
        match self {
            FreeSurface::Flat { z_m } | FreeSurface::Waves { z_m, .. } => *z_m,
        }
    }

    /// Signed height of `p` above the surface, metres (negative below, in the liquid).
    pub fn signed_height(&self, p: Vec3) -> f32 {
        p.z - self.height_at(p.x, p.y)
    }

    /// A bound on |height − mean height| over every point within `radius_m` of the waves'
    /// centre (the container axis), metres: 0 for a flat surface. For waves, |η| = |B(r)|·|u|
    /// with |u| ≤ r, and B between two table radii lies between their entries (linear
    /// interpolation), so each table interval contributes the larger entry times its outer
    /// radius; beyond the table B keeps its last entry.
    pub fn elevation_bound(&self, radius_m: f32) -> f32 {
        let FreeSurface::Waves { waves, .. } = self else {
            return 0.0;
        };
        if waves.b.iter().any(|b| !b.is_finite()) || !waves.radius_m.is_finite() {
            return f32::INFINITY; // no bound: a caller relying on it must not
        }
        let n = waves.b.len();
        if n < 2 {
            return waves.b.first().map_or(0.0, |b| b.abs() * radius_m);
        }
        let h = waves.radius_m / (n - 1) as f32;
        let mut bound = 0.0f32;
        for k in 0..n - 1 {
            let r_inner = k as f32 * h;
            if r_inner >= radius_m {
                break;
            }
            let b = waves.b[k].abs().max(waves.b[k + 1].abs());
            bound = bound.max(b * ((k + 1) as f32 * h).min(radius_m));
        }
        if radius_m > waves.radius_m {
            bound = bound.max(waves.b[n - 1].abs() * radius_m);
        }
        bound
    }

    /// Unit normal of the surface at (x, y), pointing up.
    pub fn normal_at(&self, x: f32, y: f32) -> Vec3 {
        let (gx, gy) = self.gradient_at(x, y);
        Vec3::new(-gx, -gy, 1.0).normalize()
    }
}

/// Largest [`Wetting::radius_spread`] of a container taken as round: 2 % is 0.8 mm on a 4 cm
/// radius, below the Kinect's depth step at 1 m (2.9 mm), and 60 times the faceting of a 128-facet
/// lathe (3e-4). Above it `inner_radius_m` and the fill labels, which assume a round cup, are off.
pub const AXISYMMETRY_TOLERANCE: f32 = 0.02;

/// Rings between the centre and the contact line of a wavy surface's mesh: about 1.7 mm apart
/// in a 4 cm cup, where the chord error of the m = 1 mode is about 0.6 µm per mm of its height at
/// the wall (2.5 µm at most for 4 mm, measured by tests/it/free_surface_precision.rs).
const WAVE_RINGS: usize = 24;

/// The container split at the free surface plus the free surface mesh.
#[derive(Clone, Debug)]
pub struct Wetting {
    /// The container, with triangles that crossed the surface split at it.
    pub container: Mesh,
    /// Per container triangle: is it an inner surface below the free surface (liquid in front)?
    pub wetted: Vec<bool>,
    /// The free surface inside the contact line, normals up (+z), label `LiquidSurface`.
    pub surface: Mesh,
    /// Contact-line vertices (ordered arbitrarily), metres.
    pub contact_line: Vec<Vec3>,
}

impl Wetting {
    /// Axisymmetry of the container at the free surface: (max − min) / mean of the contact line's
    /// distance from the z axis, dimensionless; 0 for a round cup centred on the axis (a
    /// 128-facet polygon gives 3e-4), 0.34 for a square one. 0 when there is no contact line.
    pub fn radius_spread(&self) -> f32 {
        let r = || self.contact_line.iter().map(|p| p.truncate().length());
        let mean = self.surface_radius();
        if mean <= 0.0 {
            return 0.0;
        }
        let (lo, hi) = r().fold((f32::INFINITY, 0.0f32), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        (hi - lo) / mean
    }

    /// A warning when [`Wetting::radius_spread`] exceeds [`AXISYMMETRY_TOLERANCE`].
    pub fn axisymmetry_warning(&self) -> Option<String> {
        let spread = self.radius_spread();
        (spread > AXISYMMETRY_TOLERANCE).then(|| {
            format!(
                "the container is not axisymmetric at the free surface: the inner wall's distance from the z axis varies by {:.1} % over azimuth (more than {:.0} %), so inner_radius_m ({:.4} m, a mean) and the fill labels, which assume a round cup on the z axis, are approximate",
                spread * 100.0,
                AXISYMMETRY_TOLERANCE * 100.0,
                self.surface_radius()
            )
        })
    }

    /// Mean distance of the contact line from the z axis: the free surface's radius, metres.
    pub fn surface_radius(&self) -> f32 {
        if self.contact_line.is_empty() {
            return 0.0;
        }
        let sum: f32 = self
            .contact_line
            .iter()
            .map(|p| p.truncate().length())
            .sum();
        sum / self.contact_line.len() as f32
    }
}

/// Splits the container at `surface` and builds the free surface mesh.
///
/// Returns `None` if no inner surface crosses the free surface (the liquid would have no closed
/// boundary: the surface is above the rim or below the inner bottom).
pub fn wet(container: &Mesh, surface: &FreeSurface) -> Option<Wetting> {
    let split = split_at(container, surface);
    let mut wetted = Vec::with_capacity(split.mesh.triangle_count());
    for i in 0..split.mesh.triangle_count() {
        let below = split.mesh.triangles[i]
            .iter()
            .all(|&v| surface.signed_height(split.mesh.positions[v as usize]) <= 0.0);
        wetted.push(below && split.mesh.labels[i].is_inner());
    }
    // Contact line: edges of wetted triangles whose two ends lie on the surface and that no other
    // wetted triangle shares (the other side of such an edge is dry wall).
    let mut edge_count: HashMap<(u32, u32), (u32, u32, usize)> = HashMap::new();
    for (i, tri) in split.mesh.triangles.iter().enumerate() {
        if !wetted[i] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if split.on_surface[a as usize] && split.on_surface[b as usize] {
                let key = (a.min(b), a.max(b));
                edge_count.entry(key).or_insert((a, b, 0)).2 += 1;
            }
        }
    }
    let mut edges: Vec<(u32, u32)> = edge_count
        .values()
        .filter(|(_, _, n)| *n == 1)
        .map(|&(a, b, _)| (a, b))
        .collect();
    // In vertex order, not the map's (randomly seeded) order: the surface mesh's triangles then
    // come in the same order in every run and every frame of the same shape, so its BVH is
    // reproducible and a sequence can refit it (`World::build_reusing`).
    edges.sort_unstable();
    if edges.is_empty() {
        return None;
    }
    let mut line_vertices: Vec<u32> = edges.iter().flat_map(|&(a, b)| [a, b]).collect();
    line_vertices.sort_unstable();
    line_vertices.dedup();
    let contact_line: Vec<Vec3> = line_vertices
        .iter()
        .map(|&v| split.mesh.positions[v as usize])
        .collect();
    let centroid = contact_line.iter().copied().sum::<Vec3>() / contact_line.len() as f32;
    let centre = Vec3::new(
        centroid.x,
        centroid.y,
        surface.height_at(centroid.x, centroid.y),
    );
    let mut fan = Mesh::default();
    fan.positions.push(centre);
    fan.normals.push(surface.normal_at(centre.x, centre.y));
    match contact_loop(&edges, line_vertices.len()) {
        Some(ring) if ring.len() > FAN_MAX_WEDGES => {
            let rim: Vec<Vec3> = ring
                .iter()
                .map(|&v| split.mesh.positions[v as usize])
                .collect();
            ring_mesh(&mut fan, surface, centre, &rim);
        }
        _ => fan_mesh(
            &mut fan,
            surface,
            centre,
            &split.mesh.positions,
            &line_vertices,
            &edges,
        ),
    }
    Some(Wetting {
        container: split.mesh,
        wetted,
        surface: fan,
        contact_line,
    })
}

/// Most wedges of a free surface meshed as a fan from its centre. A fan of n wedges is n slivers
/// whose bounding boxes overlap over most of the surface: obvhs' PLOC build over them grows like
/// n² (measured, test profile: 12 000 wedges 0.5 s, 24 000 wedges 2.0 s) and a ray tests O(n) of
/// them. A longer contact line (a glTF cup of more than 512 facets) is meshed by `ring_mesh`.
pub const FAN_MAX_WEDGES: usize = 1024;

/// Vertices `ring_mesh` decimates a long contact line down to before fanning the rest: 64
/// wedges of 5.6° each, so a point of the surface lies in the bounding boxes of about 10 of them.
pub const RING_MIN_VERTICES: usize = 64;

/// The contact line's vertices in loop order, if its edges (directed as in their wetted
/// triangles) form one simple closed loop through all `count` vertices.
fn contact_loop(edges: &[(u32, u32)], count: usize) -> Option<Vec<u32>> {
    let mut next: HashMap<u32, u32> = HashMap::with_capacity(edges.len());
    for &(a, b) in edges {
        if next.insert(a, b).is_some() {
            return None; // two edges leave one vertex: not a simple loop
        }
    }
    let first = edges.first()?.0;
    let mut ring = vec![first];
    let mut v = *next.get(&first)?;
    while v != first {
        if ring.len() >= edges.len() {
            return None;
        }
        ring.push(v);
        v = *next.get(&v)?;
    }
    (ring.len() == edges.len() && ring.len() == count).then_some(ring)
}

/// Adds an upward-facing triangle (a, b, c) of `fan` unless it is degenerate, its first corner
/// at its largest angle (see [`widest_corner_first`]).
fn push_up(fan: &mut Mesh, a: u32, b: u32, c: u32) {
    let (pa, pb, pc) = (
        fan.positions[a as usize],
        fan.positions[b as usize],
        fan.positions[c as usize],
    );
    let n = (pb - pa).cross(pc - pa);
    if n.length_squared() > 0.0 {
        let up = if n.z >= 0.0 { [a, b, c] } else { [a, c, b] };
        fan.triangles.push(widest_corner_first(&fan.positions, up));
        fan.labels.push(Label::LiquidSurface);
    }
}

/// `tri` rotated (same winding) so that its first corner is the one opposite its longest edge:
/// its largest angle, 60° or more. Möller–Trumbore (`trace::bvh::intersect_triangle`, and its
/// WGSL mirror) takes the edges e1, e2 from the first corner and gets t = e2·(s×e1)/det, whose
/// f32 rounding grows like 1/sin of the angle between them: from the apex of a fan wedge of
/// 0.94° (a 192-facet mug) that is 61 times the rounding of a right angle, up to 20 µm on a ray
/// of 0.7 m; from a rim corner (89.5°) it is the f32 rounding of the ray itself (0.1–0.3 µm).
fn widest_corner_first(positions: &[Vec3], tri: [u32; 3]) -> [u32; 3] {
    let p = tri.map(|v| positions[v as usize]);
    // Squared length of the edge opposite corner k.
    let opposite = |k: usize| (p[(k + 1) % 3] - p[(k + 2) % 3]).length_squared();
    let k = (0..3)
        .max_by(|&i, &j| opposite(i).total_cmp(&opposite(j)))
        .unwrap_or(0);
    [tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]]
}

/// Adds a vertex at fraction `f` of the way from `centre` to `end` (on the surface) to `fan`.
fn push_between(fan: &mut Mesh, surface: &FreeSurface, centre: Vec3, end: Vec3, f: f32) -> u32 {
    let p = if f >= 1.0 {
        end
    } else {
        let q = centre.lerp(end, f);
        Vec3::new(q.x, q.y, surface.height_at(q.x, q.y))
    };
    fan.positions.push(p);
    fan.normals.push(surface.normal_at(p.x, p.y));
    (fan.positions.len() - 1) as u32
}

/// Rings between the centre and `outer_f` (the fraction of the contact line's distance that the
/// outermost fan ring lies at): 1 for a flat surface, else enough to follow the waves.
fn fan_rings(surface: &FreeSurface) -> usize {
    match surface {
        FreeSurface::Flat { .. } => 1,
        FreeSurface::Waves { .. } => WAVE_RINGS,
    }
}

/// Fan from the centre to every contact-line edge: exact for a flat surface and a star-shaped
/// (lathe) contact line. A wavy surface subdivides each wedge into rings that follow the
/// heightfield; the outer ring is the contact line itself, so the volume stays watertight.
fn fan_mesh(
    fan: &mut Mesh,
    surface: &FreeSurface,
    centre: Vec3,
    positions: &[Vec3],
    line_vertices: &[u32],
    edges: &[(u32, u32)],
) {
    let rings = fan_rings(surface);
    // Vertex of contact vertex `v` on ring j (1..=rings), shared by the two wedges beside it:
    // `local[slot[v] · rings + j − 1]` (a table, not a hash map: a frame of a sequence looks
    // up 40 000 of them).
    let mut slot = vec![u32::MAX; positions.len()];
    let mut local: Vec<u32> = Vec::with_capacity(line_vertices.len() * rings);
    for (n, &v) in line_vertices.iter().enumerate() {
        slot[v as usize] = n as u32;
        let end = positions[v as usize];
        for j in 1..=rings {
            local.push(push_between(
                fan,
                surface,
                centre,
                end,
                j as f32 / rings as f32,
            ));
        }
    }
    // Every edge's ends are contact vertices (`wet` builds both lists from the same edges).
    let at = |v: u32, j: usize| local[slot[v as usize] as usize * rings + j - 1];
    for &(a, b) in edges {
        push_up(fan, 0, at(a, 1), at(b, 1));
        for j in 1..rings {
            let (a0, a1, b0, b1) = (at(a, j), at(a, j + 1), at(b, j), at(b, j + 1));
            push_up(fan, a0, a1, b1);
            push_up(fan, a0, b1, b0);
        }
    }
}

/// Meshes the surface inside a long contact line `rim` (loop order, metres) without slivers:
/// each ring inward keeps every other vertex of the one outside it, at a radius fraction that
/// makes its band about as wide as its vertex spacing (f′ = f / (1 + 2π/m′) for m′ vertices), until
/// at most [`RING_MIN_VERTICES`] remain; those are fanned to the centre as in [`fan_mesh`]. A band
/// triangle spans a few vertex spacings of its ring, so only the final fan's few wedges have
/// large bounding boxes; the outer ring is the contact line itself (watertight). About 3
/// triangles per contact vertex (1.5 per vertex of each ring), O(n) to build.
fn ring_mesh(fan: &mut Mesh, surface: &FreeSurface, centre: Vec3, rim: &[Vec3]) {
    // (fan vertex, contact point it descends from) of the current ring, and its fraction.
    let mut ring: Vec<(u32, Vec3)> = rim
        .iter()
        .map(|&p| (push_between(fan, surface, centre, p, 1.0), p))
        .collect();
    let mut f = 1.0f32;
    while ring.len() > RING_MIN_VERTICES {
        let m = ring.len().div_ceil(2);
        f /= 1.0 + std::f32::consts::TAU / m as f32;
        let inner: Vec<(u32, Vec3)> = ring
            .iter()
            .step_by(2)
            .map(|&(_, end)| (push_between(fan, surface, centre, end, f), end))
            .collect();
        // Inner vertex j sits below outer vertex 2j; the outer edges 2j..2j+2 (one edge for the
        // last j of an odd ring) and the inner edge (j, j + 1) close the band.
        let a = ring.len();
        for j in 0..inner.len() {
            let k1 = (2 * j + 2).min(a);
            for k in 2 * j..k1 {
                push_up(fan, ring[k].0, ring[(k + 1) % a].0, inner[j].0);
            }
            let next = inner[(j + 1) % inner.len()].0;
            push_up(fan, ring[k1 % a].0, next, inner[j].0);
        }
        ring = inner;
    }
    let rings = fan_rings(surface);
    let mut prev: Vec<u32> = ring.iter().map(|&(v, _)| v).collect();
    for j in (1..rings).rev() {
        let g = f * j as f32 / rings as f32;
        let cur: Vec<u32> = ring
            .iter()
            .map(|&(_, end)| push_between(fan, surface, centre, end, g))
            .collect();
        let n = cur.len();
        for k in 0..n {
            let (a0, b0, a1, b1) = (cur[k], cur[(k + 1) % n], prev[k], prev[(k + 1) % n]);
            push_up(fan, a0, a1, b1);
            push_up(fan, a0, b1, b0);
        }
        prev = cur;
    }
    let n = prev.len();
    for k in 0..n {
        push_up(fan, 0, prev[k], prev[(k + 1) % n]);
    }
}

struct Split {
    mesh: Mesh,
    on_surface: Vec<bool>,
}

/// Splits every triangle that crosses the surface into pieces wholly above or below it. New vertices
/// lie exactly on the surface; an edge shared by two triangles gets one shared new vertex.
fn split_at(mesh: &Mesh, surface: &FreeSurface) -> Split {
    let mut out = mesh.clone();
    out.triangles.clear();
    out.labels.clear();
    let f: Vec<f32> = mesh
        .positions
        .iter()
        .map(|p| surface.signed_height(*p))
        .collect();
    let mut on_surface: Vec<bool> = f.iter().map(|v| *v == 0.0).collect();
    let mut cut: HashMap<(u32, u32), u32> = HashMap::new();
    let mut cut_vertex = |a: u32, b: u32, out: &mut Mesh, on: &mut Vec<bool>| -> u32 {
        let key = (a.min(b), a.max(b));
        *cut.entry(key).or_insert_with(|| {
            let (lo, hi) = key;
            let (pa, pb) = (out.positions[lo as usize], out.positions[hi as usize]);
            let (fa, fb) = (f[lo as usize], f[hi as usize]);
            let t = fa / (fa - fb);
            let mut p = pa.lerp(pb, t);
            p.z = surface.height_at(p.x, p.y);
            let n = out.normals[lo as usize]
                .lerp(out.normals[hi as usize], t)
                .normalize_or_zero();
            out.positions.push(p);
            out.normals.push(n);
            on.push(true);
            (out.positions.len() - 1) as u32
        })
    };
    for (tri, label) in mesh.triangles.iter().zip(&mesh.labels) {
        let s = tri.map(|v| f[v as usize]);
        let above = s.iter().any(|v| *v > 0.0);
        let below = s.iter().any(|v| *v < 0.0);
        if !(above && below) {
            out.triangles.push(*tri);
            out.labels.push(*label);
            continue;
        }
        // Walk the polygon, inserting cut vertices on sign changes, and collect the two sides.
        let mut up: Vec<u32> = Vec::new();
        let mut down: Vec<u32> = Vec::new();
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let (fa, fb) = (s[k], s[(k + 1) % 3]);
            if fa >= 0.0 {
                up.push(a);
            }
            if fa <= 0.0 {
                down.push(a);
            }
            if (fa > 0.0 && fb < 0.0) || (fa < 0.0 && fb > 0.0) {
                let c = cut_vertex(a, b, &mut out, &mut on_surface);
                up.push(c);
                down.push(c);
            }
        }
        for poly in [up, down] {
            for k in 1..poly.len().saturating_sub(1) {
                out.triangles.push([poly[0], poly[k], poly[k + 1]]);
                out.labels.push(*label);
            }
        }
    }
    Split {
        mesh: out,
        on_surface,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::assets::default_mug;

    /// The liquid's boundary: the wetted container triangles plus the free surface.
    fn liquid_boundary(w: &Wetting) -> Mesh {
        let mut wet = Mesh {
            positions: w.container.positions.clone(),
            normals: w.container.normals.clone(),
            ..Mesh::default()
        };
        for (i, t) in w.container.triangles.iter().enumerate() {
            if w.wetted[i] {
                wet.triangles.push(*t);
                wet.labels.push(w.container.labels[i]);
            }
        }
        wet.append(&w.surface);
        wet
    }

    /// Surface triangles whose xy bounding box holds (x, y): what a ray down there must test.
    fn boxes_over(surface: &Mesh, x: f32, y: f32) -> usize {
        (0..surface.triangle_count())
            .filter(|&i| {
                let c = surface.corners(i);
                let lo = c[0].min(c[1]).min(c[2]);
                let hi = c[0].max(c[1]).max(c[2]);
                (lo.x..=hi.x).contains(&x) && (lo.y..=hi.y).contains(&y)
            })
            .count()
    }

    #[test]
    fn long_contact_line_is_meshed_in_rings_not_slivers() {
        // A 4096-facet mug cut at 6 cm: 8192 contact vertices. Before, a fan of 8192 slivers:
        // the point below lay in ~1300 of their boxes, and PLOC's build grew like n².
        let mug = default_mug(4096);
        let waves = RadialWaves::from_profile(|r| 0.002 * r / 0.04, 0.05, 0.3, 64);
        for surface in [
            FreeSurface::Flat { z_m: 0.06 },
            FreeSurface::Waves {
                z_m: 0.06,
                waves: std::sync::Arc::new(waves),
            },
        ] {
            let w = wet(&mug, &surface).expect("wets");
            let n = w.contact_line.len();
            assert!(n > FAN_MAX_WEDGES, "{n} contact vertices");
            let r = w.surface_radius();
            let over = boxes_over(&w.surface, 0.3 * r, 0.3 * r);
            assert!(over <= 40, "{over} triangle boxes over one point");
            // O(n) triangles: 1.5 m per band of m outer vertices (3 n in all), plus the fan rings.
            let rings = fan_rings(&surface);
            let bound = 3 * n + 2 * RING_MIN_VERTICES * rings;
            assert!(
                w.surface.triangle_count() <= bound,
                "{}",
                w.surface.triangle_count()
            );
            // Watertight liquid, every surface triangle facing up, and (flat) the disc's area:
            // the inscribed 8192-gon has π r² (1 − 2.4e-7); 1e-4 covers f32 sums.
            assert_eq!(liquid_boundary(&w).open_edge_count(), 0);
            assert!((0..w.surface.triangle_count()).all(|i| w.surface.face_normal(i).z > 0.0));
            if let FreeSurface::Flat { .. } = surface {
                let area: f64 = (0..w.surface.triangle_count())
                    .map(|i| 0.5 * w.surface.face_normal(i).length() as f64)
                    .sum();
                let disc = std::f64::consts::PI * (r as f64).powi(2);
                assert!((area / disc - 1.0).abs() < 1e-4, "{area} vs {disc}");
                assert!(w.surface.positions.iter().all(|p| p.z == 0.06));
            }
        }
    }

    #[test]
    fn short_contact_line_keeps_the_fan() {
        let w = wet(&default_mug(192), &FreeSurface::Flat { z_m: 0.06 }).expect("wets");
        assert!(w.contact_line.len() <= FAN_MAX_WEDGES);
        assert_eq!(w.surface.triangle_count(), w.contact_line.len());
        assert_eq!(liquid_boundary(&w).open_edge_count(), 0);
    }

    #[test]
    fn radius_spread_tells_a_square_cup_from_a_round_one() {
        let round = wet(&default_mug(128), &FreeSurface::Flat { z_m: 0.06 }).expect("wets");
        // 128 facets: vertices at r, chord midpoints at r cos(π/128) = r (1 − 3.0e-4).
        assert!(round.radius_spread() < 3.1e-4, "{}", round.radius_spread());
        assert!(round.axisymmetry_warning().is_none());
        // Four facets: a square, corners at r and side midpoints at r/√2 (spread up to 0.35).
        let square = wet(&default_mug(4), &FreeSurface::Flat { z_m: 0.06 }).expect("wets");
        let spread = square.radius_spread();
        assert!(spread > 0.05 && spread < 0.42, "{spread}");
        let warning = square.axisymmetry_warning().expect("warns");
        assert!(warning.contains("not axisymmetric"), "{warning}");
        assert!(
            warning.contains(&format!("{:.1} %", spread * 100.0)),
            "{warning}"
        );
    }
}
