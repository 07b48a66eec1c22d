//! Indexed triangle meshes with a class label per triangle.
//!
//! Every container, imported or procedural, arrives here as a [`Mesh`]: positions in metres in the
//! world frame (z up), per-vertex shading normals, counter-clockwise triangles whose geometric normal
//! points out of the solid, and a [`Label`] per triangle. The labels are the ground-truth classes
//! written to `labels.png`.

use glam::Vec3;
use serde::Serialize;

/// Ground-truth class of a surface, the value written to `labels.png`.
///
/// The ids are a file-format contract (`meta.json` carries the table): never renumber them.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// No surface: the ray escaped to the environment.
    Background = 0,
    /// The table top the container stands on.
    Table = 1,
    /// Outside of the container, its foot and underside included.
    OuterWall = 2,
    /// Inside wall of the container (wetted or dry).
    InnerWall = 3,
    /// Inside bottom of the container, its rounded edge included.
    InnerBottom = 4,
    /// The free surface of the liquid (clear or opaque).
    LiquidSurface = 5,
    /// The rounded top edge joining the outer and inner walls.
    Rim = 6,
}

impl Label {
    /// Every label, in id order.
    pub const ALL: [Label; 7] = [
        Label::Background,
        Label::Table,
        Label::OuterWall,
        Label::InnerWall,
        Label::InnerBottom,
        Label::LiquidSurface,
        Label::Rim,
    ];

    /// The snake_case name used in `meta.json` and glTF primitive names.
    pub fn name(self) -> &'static str {
        match self {
            Label::Background => "background",
            Label::Table => "table",
            Label::OuterWall => "outer_wall",
            Label::InnerWall => "inner_wall",
            Label::InnerBottom => "inner_bottom",
            Label::LiquidSurface => "liquid_surface",
            Label::Rim => "rim",
        }
    }

    /// Parses a name as written by [`Label::name`].
    pub fn from_name(name: &str) -> Option<Label> {
        Label::ALL.into_iter().find(|l| l.name() == name)
    }

    /// Converts a stored id back to a label.
    pub fn from_id(id: u32) -> Option<Label> {
        Label::ALL.into_iter().find(|l| *l as u32 == id)
    }

    /// Container regions that face the inside of the container and get wet below the free surface.
    pub fn is_inner(self) -> bool {
        matches!(self, Label::InnerWall | Label::InnerBottom)
    }
}

/// An indexed triangle mesh with a label per triangle.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub positions: Vec<Vec3>,
    /// Unit shading normal per vertex (smooth shading of faceted curved walls).
    pub normals: Vec<Vec3>,
    /// Vertex indices, counter-clockwise seen from the side the normal points to.
    pub triangles: Vec<[u32; 3]>,
    /// Class of each triangle.
    pub labels: Vec<Label>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corner positions of triangle `i`.
    pub fn corners(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Unnormalised geometric normal of triangle `i` (twice its area in length).
    pub fn face_normal(&self, i: usize) -> Vec3 {
        let [a, b, c] = self.corners(i);
        (b - a).cross(c - a)
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))),
        )
    }

    /// The triangles `keep` accepts (by index), in their order, with the vertices they use.
    /// Vertices keep their relative order, so whatever orders vertices by index (the cut
    /// vertices of [`super::wet`], say) sees the same order in the part as in the whole.
    pub fn part(&self, keep: impl Fn(usize) -> bool) -> Mesh {
        const UNUSED: u32 = u32::MAX;
        let kept: Vec<usize> = (0..self.triangle_count()).filter(|&i| keep(i)).collect();
        let mut index = vec![UNUSED; self.positions.len()];
        for &i in &kept {
            for v in self.triangles[i] {
                index[v as usize] = 0;
            }
        }
        let mut part = Mesh::default();
        for (v, slot) in index.iter_mut().enumerate() {
            if *slot != UNUSED {
                *slot = part.positions.len() as u32;
                part.positions.push(self.positions[v]);
                part.normals.push(self.normals[v]);
            }
        }
        for &i in &kept {
            part.triangles
                .push(self.triangles[i].map(|v| index[v as usize]));
            part.labels.push(self.labels[i]);
        }
        part
    }

    /// Appends `other`, keeping its labels.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + base)));
        self.labels.extend_from_slice(&other.labels);
    }

    /// Number of edges (vertices matched by exact position) not shared by exactly two triangles:
    /// 0 for a closed, manifold surface.
    pub fn open_edge_count(&self) -> usize {
        // `+ 0.0` folds −0.0 into 0.0 (vertices on the axis).
        let key = |p: Vec3| {
            [
                (p.x + 0.0).to_bits(),
                (p.y + 0.0).to_bits(),
                (p.z + 0.0).to_bits(),
            ]
        };
        // Sorting the 3 edges of every triangle and counting runs: O(n log n) and about 5 times
        // faster than a hash map at a million triangles.
        let mut edges: Vec<([u32; 3], [u32; 3])> = Vec::with_capacity(3 * self.triangle_count());
        for i in 0..self.triangle_count() {
            let c = self.corners(i).map(key);
            for k in 0..3 {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b)));
            }
        }
        edges.sort_unstable();
        edges
            .chunk_by(|a, b| a == b)
            .filter(|run| run.len() != 2)
            .count()
    }

    /// Enclosed volume in m³ by the divergence theorem (exact for a closed, outward-oriented mesh).
    pub fn volume(&self) -> f64 {
        (0..self.triangle_count())
            .map(|i| {
                let [a, b, c] = self.corners(i).map(|p| p.as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }
}
