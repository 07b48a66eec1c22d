//! The project's glTF containers (`assets/containers/*.glb`), generated from the procedural lathe
//! profiles with their default dimensions by `liquidsim assets`.

use super::gltf::export_glb;
use super::lathe::revolve;
use super::{BowlProfile, CupProfile, Mesh};
use crate::scene::desc::{BowlDesc, MugDesc, PotDesc};
use anyhow::Result;
use std::path::{Path, PathBuf};

/// Facets per quarter circle, as in scene compilation.
const ARC_STEPS: usize = 8;

/// The default mug as a mesh (the same one a `kind = "mug"` scene builds).
pub fn default_mug() -> Mesh {
    let m = MugDesc::default();
    let p = CupProfile {
        outer_radius_m: m.outer_radius_m,
        height_m: m.height_m,
        wall_thickness_m: m.wall_thickness_m,
        bottom_thickness_m: m.bottom_thickness_m,
        inner_taper_deg: m.inner_taper_deg,
        inner_fillet_radius_m: m.inner_fillet_radius_m,
        outer_fillet_radius_m: m.outer_fillet_radius_m,
    };
    revolve(&p.pieces(ARC_STEPS), m.segments as usize)
}

/// The default pot as a mesh.
pub fn default_pot() -> Mesh {
    let m = PotDesc::default();
    let p = CupProfile {
        outer_radius_m: m.outer_radius_m,
        height_m: m.height_m,
        wall_thickness_m: m.wall_thickness_m,
        bottom_thickness_m: m.bottom_thickness_m,
        inner_taper_deg: 0.0,
        inner_fillet_radius_m: m.inner_fillet_radius_m,
        outer_fillet_radius_m: 0.0,
    };
    revolve(&p.pieces(ARC_STEPS), m.segments as usize)
}

/// The default bowl as a mesh.
pub fn default_bowl() -> Mesh {
    let b = BowlDesc::default();
    let p = BowlProfile {
        rim_radius_m: b.rim_radius_m,
        depth_m: b.depth_m,
        wall_thickness_m: b.wall_thickness_m,
        foot_radius_m: b.foot_radius_m,
        foot_height_m: b.foot_height_m,
    };
    revolve(&p.pieces(ARC_STEPS), b.segments as usize)
}

/// Writes `mug.glb`, `pot.glb` and `bowl.glb` into `dir`.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (name, mesh) in [
        ("mug.glb", default_mug()),
        ("pot.glb", default_pot()),
        ("bowl.glb", default_bowl()),
    ] {
        let path = dir.join(name);
        export_glb(&mesh, &path)?;
        written.push(path);
    }
    Ok(written)
}
