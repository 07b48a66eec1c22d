//! Geometry: meshes with class labels, procedural lathe containers, glTF import, and the liquid's
//! free surface.

pub mod assets;
pub mod free_surface;
pub mod gltf;
pub mod lathe;
pub mod mesh;

pub use free_surface::{wet, FreeSurface, Wetting};
pub use lathe::{BowlProfile, CupProfile};
pub use mesh::{Label, Mesh};
