//! The project's glTF containers (`assets/containers/*.glb`), generated from the procedural lathe
//! profiles with their default dimensions by `liquidsim assets`.

use super::gltf::export_glb;
use super::lathe::{revolve, BowlProfile, CupProfile, ARC_STEPS};
use super::Mesh;
use anyhow::Result;
use std::path::{Path, PathBuf};

/// Facets around the axis of the shipped assets (fewer than the procedural default of 192, to
/// keep the committed files small: ~0.35 MB each).
pub const ASSET_SEGMENTS: usize = 128;

/// The default mug with `segments` facets (a `kind = "mug"` scene builds it with 192).
pub fn default_mug(segments: usize) -> Mesh {
    revolve(&CupProfile::MUG.pieces(ARC_STEPS), segments)
}

/// The default pot with `segments` facets.
pub fn default_pot(segments: usize) -> Mesh {
    revolve(&CupProfile::POT.pieces(ARC_STEPS), segments)
}

/// The default bowl with `segments` facets.
pub fn default_bowl(segments: usize) -> Mesh {
    revolve(&BowlProfile::CEREAL_BOWL.pieces(ARC_STEPS), segments)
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
