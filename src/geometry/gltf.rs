//! glTF import (temporary: replaced by the full importer).
use super::mesh::Mesh;
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelUp {
    Y,
    Z,
}
#[derive(Clone, Debug)]
pub struct ImportOptions {
    pub scale_m_per_unit: f32,
    pub up: ModelUp,
    pub center: bool,
    pub max_file_bytes: u64,
    pub max_triangles: usize,
}
impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            scale_m_per_unit: 1.0,
            up: ModelUp::Y,
            center: true,
            max_file_bytes: 1 << 28,
            max_triangles: 4_000_000,
        }
    }
}
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct GltfError {
    pub file: std::path::PathBuf,
    pub message: String,
}
pub fn import(path: &std::path::Path, _opts: &ImportOptions) -> Result<Mesh, GltfError> {
    Err(GltfError {
        file: path.into(),
        message: "glTF import is not available yet".into(),
    })
}
pub fn export_glb(_mesh: &Mesh, _path: &std::path::Path) -> std::io::Result<()> {
    Err(std::io::Error::other("not yet"))
}
