//! Procedural containers made by revolving a meridian profile about the z axis.
//!
//! A profile is a list of [`ProfilePiece`]s, each a smooth curve in the (r, z) half-plane with a
//! [`Label`]; pieces meet at hard edges. The profile runs around the solid wall of the container
//! from the outer bottom centre, up the outside, over the rim, down the inside, to the inner bottom
//! centre, so the revolved surface is closed and its normals point out of the ceramic.
// Input reaches these modules: no panicking shortcuts outside tests (issue 23).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use super::mesh::{Label, Mesh};
use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// A smooth run of profile points; `points[k]` is (r, z) in metres, `normals[k]` the unit outward
/// normal of the solid at that point in the (r, z) plane.
#[derive(Clone, Debug)]
pub struct ProfilePiece {
    /// Class of the surface this piece sweeps.
    pub label: Label,
    /// Points (r ≥ 0, z), metres.
    pub points: Vec<Vec2>,
    /// Outward unit normals (n_r, n_z).
    pub normals: Vec<Vec2>,
}

impl ProfilePiece {
    /// A straight segment from `a` to `b`, `steps` sub-segments long.
    pub fn line(label: Label, a: Vec2, b: Vec2, steps: usize) -> Self {
        let d = (b - a).normalize();
        // The solid lies to the left of the walking direction, so the outward normal is its right.
        let n = Vec2::new(d.y, -d.x);
        let steps = steps.max(1);
        let points = (0..=steps)
            .map(|k| a.lerp(b, k as f32 / steps as f32))
            .collect();
        ProfilePiece {
            label,
            points,
            normals: vec![n; steps + 1],
        }
    }

    /// A circular arc about `centre` of radius `radius` from angle `a0` to `a1` (radians, measured
    /// from +r towards +z). `outward` says whether the normal points away from the centre.
    pub fn arc(
        label: Label,
        centre: Vec2,
        radius: f32,
        a0: f32,
        a1: f32,
        steps: usize,
        outward: bool,
    ) -> Self {
        let steps = steps.max(1);
        let mut points = Vec::with_capacity(steps + 1);
        let mut normals = Vec::with_capacity(steps + 1);
        for k in 0..=steps {
            let a = a0 + (a1 - a0) * k as f32 / steps as f32;
            let dir = Vec2::new(a.cos(), a.sin());
            points.push(centre + radius * dir);
            normals.push(if outward { dir } else { -dir });
        }
        ProfilePiece {
            label,
            points,
            normals,
        }
    }
}

/// Revolves `pieces` into a closed mesh with `segments` facets around the axis.
pub fn revolve(pieces: &[ProfilePiece], segments: usize) -> Mesh {
    let segments = segments.max(3);
    // Pieces must meet exactly, and end exactly on the axis, for the mesh to be closed.
    let mut pieces = pieces.to_vec();
    for k in 1..pieces.len() {
        if let Some(&joint) = pieces[k - 1].points.last() {
            if let Some(first) = pieces[k].points.first_mut() {
                *first = joint;
            }
        }
    }
    for piece in &mut pieces {
        for p in &mut piece.points {
            if p.x.abs() < 1e-7 {
                p.x = 0.0;
            }
        }
    }
    let mut mesh = Mesh::default();
    let (sin, cos): (Vec<f32>, Vec<f32>) = (0..segments)
        .map(|j| (TAU * j as f32 / segments as f32).sin_cos())
        .unzip();
    for piece in &pieces {
        let base = mesh.positions.len() as u32;
        for (p, n) in piece.points.iter().zip(&piece.normals) {
            for j in 0..segments {
                mesh.positions
                    .push(Vec3::new(p.x * cos[j], p.x * sin[j], p.y));
                mesh.normals
                    .push(Vec3::new(n.x * cos[j], n.x * sin[j], n.y).normalize_or_zero());
            }
        }
        let idx = |k: usize, j: usize| base + (k * segments + j % segments) as u32;
        for k in 0..piece.points.len() - 1 {
            let outward = (piece.normals[k] + piece.normals[k + 1]) * 0.5;
            for j in 0..segments {
                let quad = [idx(k, j), idx(k + 1, j), idx(k + 1, j + 1), idx(k, j + 1)];
                for tri in [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]] {
                    push_oriented(&mut mesh, tri, outward, piece.label);
                }
            }
        }
    }
    mesh
}

/// Adds `tri` unless degenerate, wound so that its normal agrees with the profile's outward normal.
fn push_oriented(mesh: &mut Mesh, tri: [u32; 3], outward: Vec2, label: Label) {
    let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
    let n = (b - a).cross(c - a);
    if n.length_squared() < 1e-18 {
        return; // collapsed on the axis
    }
    let centroid = (a + b + c) / 3.0;
    let radial = Vec2::new(centroid.x, centroid.y).normalize_or_zero();
    let expected = Vec3::new(outward.x * radial.x, outward.x * radial.y, outward.y);
    let tri = if n.dot(expected) < 0.0 {
        [tri[0], tri[2], tri[1]]
    } else {
        tri
    };
    mesh.triangles.push(tri);
    mesh.labels.push(label);
}

/// Smallest container dimension accepted, metres (below it f32 geometry loses its shape).
pub const MIN_LENGTH_M: f32 = 1e-4;
/// Largest container dimension accepted, metres.
pub const MAX_LENGTH_M: f32 = 10.0;

/// Facets per quarter circle of a profile's rounded edges.
pub const ARC_STEPS: usize = 8;

/// Facets around the axis of a procedural container unless its scene says otherwise.
pub const DEFAULT_SEGMENTS: u32 = 192;

/// A container's meridian profile: checkable dimensions that yield profile pieces.
pub trait Profile {
    /// Checks that the dimensions describe a real solid; returns (field, problem) on failure.
    fn check(&self) -> Result<(), (&'static str, String)>;
    /// The meridian profile, `arc_steps` facets per quarter circle.
    fn pieces(&self, arc_steps: usize) -> Vec<ProfilePiece>;
}

impl Profile for CupProfile {
    fn check(&self) -> Result<(), (&'static str, String)> {
        CupProfile::check(self)
    }
    fn pieces(&self, arc_steps: usize) -> Vec<ProfilePiece> {
        CupProfile::pieces(self, arc_steps)
    }
}

impl Profile for BowlProfile {
    fn check(&self) -> Result<(), (&'static str, String)> {
        BowlProfile::check(self)
    }
    fn pieces(&self, arc_steps: usize) -> Vec<ProfilePiece> {
        BowlProfile::pieces(self, arc_steps)
    }
}

/// Sub-segments of straight walls: a few rings keep the triangles' bounding boxes compact for the
/// BVH (one ring would make every wall triangle as tall as the cup).
const STRAIGHT_STEPS: usize = 4;

/// Dimensions of a cup-like container: a flat-bottomed lathe solid with a straight outer wall, an
/// inner wall that may taper towards the bottom, a rounded inner bottom edge and a rounded rim.
#[derive(Clone, Debug, PartialEq)]
pub struct CupProfile {
    /// Outer radius of the wall, metres.
    pub outer_radius_m: f32,
    /// Total height, table to rim top, metres.
    pub height_m: f32,
    /// Wall thickness at the rim, metres; the rim is a half-round of this diameter.
    pub wall_thickness_m: f32,
    /// Thickness of the bottom, metres: the inner bottom lies at this height.
    pub bottom_thickness_m: f32,
    /// Inward taper of the inner wall towards the bottom, degrees from vertical.
    pub inner_taper_deg: f32,
    /// Radius of the rounded edge between inner wall and inner bottom, metres.
    pub inner_fillet_radius_m: f32,
    /// Radius of the rounded outer bottom edge, metres.
    pub outer_fillet_radius_m: f32,
}

impl CupProfile {
    /// A typical 300 ml coffee mug: the dimensions of a scene's `kind = "mug"` by default and of
    /// the shipped `mug.glb`.
    pub const MUG: CupProfile = CupProfile {
        outer_radius_m: 0.042,
        height_m: 0.095,
        wall_thickness_m: 0.0045,
        bottom_thickness_m: 0.007,
        inner_taper_deg: 3.0,
        inner_fillet_radius_m: 0.008,
        outer_fillet_radius_m: 0.002,
    };

    /// A medium cooking pot (paper 2's containers): straight walls, no taper, a square outer
    /// bottom edge. The default of `kind = "pot"` and the shipped `pot.glb`.
    pub const POT: CupProfile = CupProfile {
        outer_radius_m: 0.08,
        height_m: 0.11,
        wall_thickness_m: 0.003,
        bottom_thickness_m: 0.004,
        inner_taper_deg: 0.0,
        inner_fillet_radius_m: 0.006,
        outer_fillet_radius_m: 0.0,
    };

    /// Inner radius at the rim, metres.
    pub fn inner_top_radius(&self) -> f32 {
        self.outer_radius_m - self.wall_thickness_m
    }

    /// Height where the rim's half-round starts, metres.
    pub fn inner_top_z(&self) -> f32 {
        self.height_m - 0.5 * self.wall_thickness_m
    }

    /// Inner radius at the lower end of the straight inner wall (top of the fillet), metres.
    pub fn inner_bottom_radius(&self) -> f32 {
        let run = self.inner_top_z() - self.bottom_thickness_m - self.inner_fillet_radius_m;
        self.inner_top_radius() - self.inner_taper_deg.to_radians().tan() * run
    }

    /// Radius of the inner wall at height `z` on its straight part, metres.
    pub fn inner_wall_radius_at(&self, z: f32) -> f32 {
        let z0 = self.bottom_thickness_m + self.inner_fillet_radius_m;
        let t = (z - z0) / (self.inner_top_z() - z0);
        self.inner_bottom_radius() + t * (self.inner_top_radius() - self.inner_bottom_radius())
    }

    /// Checks that the dimensions describe a real solid; returns (field, problem) on failure.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let positive = [
            ("outer_radius_m", self.outer_radius_m),
            ("height_m", self.height_m),
            ("wall_thickness_m", self.wall_thickness_m),
            ("bottom_thickness_m", self.bottom_thickness_m),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((field, format!("must be a positive finite length (got {v})")));
            }
            if !(MIN_LENGTH_M..=MAX_LENGTH_M).contains(&v) {
                return Err((
                    field,
                    format!("must lie between {MIN_LENGTH_M} and {MAX_LENGTH_M} m (got {v})"),
                ));
            }
        }
        for (field, v) in [
            ("inner_fillet_radius_m", self.inner_fillet_radius_m),
            ("outer_fillet_radius_m", self.outer_fillet_radius_m),
        ] {
            if !(v.is_finite() && (0.0..=MAX_LENGTH_M).contains(&v)) {
                return Err((
                    field,
                    format!("must be a finite length in [0, {MAX_LENGTH_M}] m (got {v})"),
                ));
            }
        }
        if !(self.inner_taper_deg.is_finite() && (0.0..30.0).contains(&self.inner_taper_deg)) {
            return Err((
                "inner_taper_deg",
                format!("must lie in [0, 30) degrees (got {})", self.inner_taper_deg),
            ));
        }
        if self.wall_thickness_m >= self.outer_radius_m {
            return Err((
                "wall_thickness_m",
                format!(
                    "must be smaller than outer_radius_m ({} ≥ {})",
                    self.wall_thickness_m, self.outer_radius_m
                ),
            ));
        }
        if self.bottom_thickness_m + self.inner_fillet_radius_m >= self.inner_top_z() {
            // Blame the biggest of the three contributions relative to the height.
            let field = if self.inner_fillet_radius_m > self.bottom_thickness_m
                && self.inner_fillet_radius_m > 0.25 * self.height_m
            {
                "inner_fillet_radius_m"
            } else if self.bottom_thickness_m > 0.5 * self.height_m {
                "bottom_thickness_m"
            } else {
                "height_m"
            };
            return Err((
                field,
                format!(
                    "bottom_thickness_m ({}) + inner_fillet_radius_m ({}) leave no inner wall below the rim at {} m (height_m {} minus half the wall)",
                    self.bottom_thickness_m,
                    self.inner_fillet_radius_m,
                    self.inner_top_z(),
                    self.height_m
                ),
            ));
        }
        if self.outer_fillet_radius_m >= self.bottom_thickness_m.min(self.wall_thickness_m) {
            return Err((
                "outer_fillet_radius_m",
                "must be smaller than both wall and bottom thickness".into(),
            ));
        }
        if self.inner_bottom_radius() - self.inner_fillet_radius_m <= 0.0 {
            return Err((
                "inner_taper_deg",
                "taper and fillet close the inner bottom: nothing is left to stand liquid on"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The meridian profile, from the outer bottom centre around the wall to the inner bottom
    /// centre. `arc_steps` sets the facets per quarter circle.
    pub fn pieces(&self, arc_steps: usize) -> Vec<ProfilePiece> {
        let ro = self.outer_radius_m;
        let h = self.height_m;
        let w = self.wall_thickness_m;
        let fo = self.outer_fillet_radius_m;
        let fi = self.inner_fillet_radius_m;
        let zb = self.bottom_thickness_m;
        let rit = self.inner_top_radius();
        let rib = self.inner_bottom_radius();
        let mut p = vec![ProfilePiece::line(
            Label::OuterWall,
            Vec2::new(0.0, 0.0),
            Vec2::new(ro - fo, 0.0),
            1,
        )];
        if fo > 0.0 {
            p.push(ProfilePiece::arc(
                Label::OuterWall,
                Vec2::new(ro - fo, fo),
                fo,
                -FRAC_PI_2,
                0.0,
                arc_steps / 2,
                true,
            ));
        }
        p.push(ProfilePiece::line(
            Label::OuterWall,
            Vec2::new(ro, fo),
            Vec2::new(ro, h - 0.5 * w),
            STRAIGHT_STEPS,
        ));
        p.push(ProfilePiece::arc(
            Label::Rim,
            Vec2::new(ro - 0.5 * w, h - 0.5 * w),
            0.5 * w,
            0.0,
            PI,
            arc_steps * 2,
            true,
        ));
        p.push(ProfilePiece::line(
            Label::InnerWall,
            Vec2::new(rit, h - 0.5 * w),
            Vec2::new(rib, zb + fi),
            STRAIGHT_STEPS,
        ));
        if fi > 0.0 {
            p.push(ProfilePiece::arc(
                Label::InnerBottom,
                Vec2::new(rib - fi, zb + fi),
                fi,
                0.0,
                -FRAC_PI_2,
                arc_steps,
                false,
            ));
        }
        p.push(ProfilePiece::line(
            Label::InnerBottom,
            Vec2::new(rib - fi, zb),
            Vec2::new(0.0, zb),
            4,
        ));
        p
    }
}

/// A bowl: a spherical-cap inner surface of rim radius `rim_radius_m` and depth `depth_m`, a wall of
/// constant thickness, standing on a cylindrical foot ring.
#[derive(Clone, Debug, PartialEq)]
pub struct BowlProfile {
    /// Inner radius at the rim, metres.
    pub rim_radius_m: f32,
    /// Inner depth, rim plane to inner bottom, metres.
    pub depth_m: f32,
    /// Wall thickness, metres; the rim is a half-round of this diameter.
    pub wall_thickness_m: f32,
    /// Radius of the foot ring, metres.
    pub foot_radius_m: f32,
    /// Height of the foot below the outer bottom of the cap, metres.
    pub foot_height_m: f32,
}

impl BowlProfile {
    /// A 16 cm cereal bowl: the default of `kind = "bowl"` and the shipped `bowl.glb`.
    pub const CEREAL_BOWL: BowlProfile = BowlProfile {
        rim_radius_m: 0.08,
        depth_m: 0.055,
        wall_thickness_m: 0.005,
        foot_radius_m: 0.035,
        foot_height_m: 0.006,
    };

    /// Radius of the inner sphere, metres.
    pub fn sphere_radius(&self) -> f32 {
        (self.rim_radius_m.powi(2) + self.depth_m.powi(2)) / (2.0 * self.depth_m)
    }

    /// Height of the inner bottom above the table, metres.
    pub fn inner_bottom_z(&self) -> f32 {
        self.foot_height_m + self.wall_thickness_m
    }

    /// Height of the rim plane (where the half-round starts), metres.
    pub fn rim_plane_z(&self) -> f32 {
        self.inner_bottom_z() + self.depth_m
    }

    /// Total height (top of the rim), metres.
    pub fn height(&self) -> f32 {
        self.rim_plane_z() + 0.5 * self.wall_thickness_m
    }

    /// Inner radius at height `z` between the inner bottom and the rim plane, metres.
    pub fn inner_radius_at(&self, z: f32) -> f32 {
        let rho = self.sphere_radius();
        let c = self.inner_bottom_z() + rho;
        (rho * rho - (z - c).powi(2)).max(0.0).sqrt()
    }

    /// Checks the dimensions; returns (field, problem) on failure.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (field, v) in [
            ("rim_radius_m", self.rim_radius_m),
            ("depth_m", self.depth_m),
            ("wall_thickness_m", self.wall_thickness_m),
            ("foot_radius_m", self.foot_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((field, format!("must be a positive finite length (got {v})")));
            }
            if !(MIN_LENGTH_M..=MAX_LENGTH_M).contains(&v) {
                return Err((
                    field,
                    format!("must lie between {MIN_LENGTH_M} and {MAX_LENGTH_M} m (got {v})"),
                ));
            }
        }
        if !(self.foot_height_m.is_finite() && (0.0..=MAX_LENGTH_M).contains(&self.foot_height_m)) {
            return Err((
                "foot_height_m",
                format!(
                    "must be a finite length in [0, {MAX_LENGTH_M}] m (got {})",
                    self.foot_height_m
                ),
            ));
        }
        if self.depth_m > self.rim_radius_m {
            return Err((
                "depth_m",
                "a bowl deeper than its rim radius is not a spherical cap; use a mug or pot".into(),
            ));
        }
        if self.sphere_radius() > MAX_LENGTH_M {
            // A very shallow cap sits on a huge sphere, whose f32 points lose the bowl's shape.
            return Err((
                "depth_m",
                format!(
                    "too shallow for its rim radius: the inner sphere's radius would be {:.1} m; at most {MAX_LENGTH_M} m",
                    self.sphere_radius()
                ),
            ));
        }
        let rho = self.sphere_radius() + self.wall_thickness_m;
        let c = self.inner_bottom_z() + self.sphere_radius();
        if self.foot_radius_m >= self.rim_radius_m
            || c - (rho * rho - self.foot_radius_m.powi(2)).max(0.0).sqrt() < 0.0
        {
            return Err((
                "foot_radius_m",
                "the foot must meet the outer wall above the table and inside the rim".into(),
            ));
        }
        Ok(())
    }

    /// The meridian profile (see [`CupProfile::pieces`]).
    pub fn pieces(&self, arc_steps: usize) -> Vec<ProfilePiece> {
        let w = self.wall_thickness_m;
        let rho_i = self.sphere_radius();
        let rho_o = rho_i + w;
        let c = Vec2::new(0.0, self.inner_bottom_z() + rho_i);
        let rf = self.foot_radius_m;
        let z_meet = c.y - (rho_o * rho_o - rf * rf).sqrt();
        // Angles on the spheres, measured from +r towards +z about the common centre.
        let a_rim = ((self.rim_plane_z() - c.y) / rho_i).asin();
        let a_foot = ((z_meet - c.y) / rho_o).asin();
        let rim_outer = c + rho_o * Vec2::new(a_rim.cos(), a_rim.sin());
        let rim_inner = c + rho_i * Vec2::new(a_rim.cos(), a_rim.sin());
        let rim_centre = (rim_outer + rim_inner) * 0.5;
        // The inner bottom is the part of the cap flatter than 30°; the wall is the rest.
        let a_split = (-PI / 3.0).min(a_rim);
        let mut pieces = vec![
            ProfilePiece::line(Label::OuterWall, Vec2::ZERO, Vec2::new(rf, 0.0), 2),
            ProfilePiece::line(
                Label::OuterWall,
                Vec2::new(rf, 0.0),
                Vec2::new(rf, z_meet),
                1,
            ),
            ProfilePiece::arc(
                Label::OuterWall,
                c,
                rho_o,
                a_foot,
                a_rim,
                arc_steps * 2,
                true,
            ),
            // From the outer rim point over the top to the inner one.
            ProfilePiece::arc(
                Label::Rim,
                rim_centre,
                0.5 * w,
                a_rim,
                a_rim + PI,
                arc_steps * 2,
                true,
            ),
        ];
        if a_split < a_rim {
            pieces.push(ProfilePiece::arc(
                Label::InnerWall,
                c,
                rho_i,
                a_rim,
                a_split,
                arc_steps * 2,
                false,
            ));
        }
        pieces.push(ProfilePiece::arc(
            Label::InnerBottom,
            c,
            rho_i,
            a_split,
            -FRAC_PI_2,
            arc_steps,
            false,
        ));
        pieces
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::assets;

    #[test]
    fn revolved_containers_are_closed_and_outward() {
        for (name, mesh) in [
            ("mug", assets::default_mug(64)),
            ("pot", assets::default_pot(64)),
            ("bowl", assets::default_bowl(64)),
        ] {
            assert_eq!(mesh.open_edge_count(), 0, "{name} has open edges");
            // Outward normals give a positive enclosed volume.
            assert!(mesh.volume() > 0.0, "{name}");
            for label in [
                Label::OuterWall,
                Label::InnerWall,
                Label::InnerBottom,
                Label::Rim,
            ] {
                assert!(mesh.labels.contains(&label), "{name} lacks {label:?}");
            }
        }
    }

    #[test]
    fn straight_pot_wall_volume_matches_the_closed_form() {
        // No fillets, no taper: the ceramic is a cylinder minus the cavity, plus the half-round
        // rim (Pappus: area π(w/2)²/2, centroid at radius R − w/2 by symmetry).
        let p = CupProfile {
            outer_radius_m: 0.08,
            height_m: 0.11,
            wall_thickness_m: 0.004,
            bottom_thickness_m: 0.005,
            inner_taper_deg: 0.0,
            inner_fillet_radius_m: 0.0,
            outer_fillet_radius_m: 0.0,
        };
        p.check().unwrap();
        let n = 720;
        let mesh = revolve(&p.pieces(64), n);
        let (r, w, h, b) = (0.08f64, 0.004f64, 0.11f64, 0.005f64);
        let body = h - w / 2.0;
        let ri = r - w;
        let half_disc = std::f64::consts::PI * (w / 2.0).powi(2) / 2.0;
        let centroid = r - w / 2.0;
        let expected = std::f64::consts::PI * (r * r * body - ri * ri * (body - b))
            + std::f64::consts::TAU * centroid * half_disc;
        // Faceting: 720 segments and 128 steps per half-round lose ~1e-5 of the volume.
        let rel = (mesh.volume() - expected).abs() / expected;
        assert!(rel < 1e-4, "volume {} vs {expected} ({rel})", mesh.volume());
    }
}
