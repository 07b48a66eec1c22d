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

/// Facets around the axis of the shipped assets (fewer than the procedural default of 192, to
/// keep the committed files small: ~0.35 MB each).
pub const ASSET_SEGMENTS: usize = 128;

/// The default mug as a mesh with `segments` facets (a `kind = "mug"` scene builds it with 192).
pub fn default_mug(segments: usize) -> Mesh {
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
    revolve(&p.pieces(ARC_STEPS), segments)
}

/// The default pot as a mesh with `segments` facets.
pub fn default_pot(segments: usize) -> Mesh {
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
    revolve(&p.pieces(ARC_STEPS), segments)
}

/// The default bowl as a mesh with `segments` facets.
pub fn default_bowl(segments: usize) -> Mesh {
    let b = BowlDesc::default();
    let p = BowlProfile {
        rim_radius_m: b.rim_radius_m,
        depth_m: b.depth_m,
        wall_thickness_m: b.wall_thickness_m,
        foot_radius_m: b.foot_radius_m,
        foot_height_m: b.foot_height_m,
    };
    revolve(&p.pieces(ARC_STEPS), segments)
}

/// Writes `mug.glb`, `pot.glb` and `bowl.glb` into `dir`.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for (name, mesh) in [
        ("mug.glb", default_mug(ASSET_SEGMENTS)),
        ("pot.glb", default_pot(ASSET_SEGMENTS)),
        ("bowl.glb", default_bowl(ASSET_SEGMENTS)),
    ] {
        let path = dir.join(name);
        export_glb(&mesh, &path)?;
        written.push(path);
    }
    Ok(written)
}
