//! What moves from one frame to the next: the world (a pushed container split at its sloshing
//! surface), the liquid's free surface and the frame's index. The compiled scene stays as it was;
//! renderers take its frame as they would take a time.

use crate::geometry::FreeSurface;
use crate::world::World;

/// One frame of a scene, as every renderer sees it: a still scene has one (its rest frame, index
/// 0), a sequence builds one per frame.
#[derive(Clone, Copy)]
pub struct SceneFrame<'a> {
    /// Frame index within the sequence (0 for a still scene): part of every random stream's key,
    /// so the same frame gives the same noise.
    pub index: u32,
    /// The flat world at this frame.
    pub world: &'a World,
    /// The liquid's free surface at this frame; `None` when the container is empty.
    pub surface: Option<&'a FreeSurface>,
}
