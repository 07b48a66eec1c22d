//! A scene's sloshing: its container and liquid as the sloshing model takes them, and the plan of
//! its own `[slosh]` table with errors located in the scene file. Here rather than in
//! [`crate::slosh`], which plans from its own parameters and knows no scene.

use super::{Scene, SceneError};
use crate::slosh::container::FilledContainer;
use crate::slosh::sequence::SloshPlan;

impl Scene {
    /// The container at rest with its liquid, as [`crate::slosh`] models it.
    pub fn filled_container(&self) -> FilledContainer<'_> {
        FilledContainer {
            mesh: &self.container.mesh,
            inner_bottom_z_m: self.container.inner_bottom_z_m,
            inner_top_z_m: self.container.inner_top_z_m,
            fill_height_m: self.fill.fill_height_m,
            surface_z_m: self.fill.surface_z_m,
            viscosity_cst: self.liquid.viscosity_cst,
        }
    }
}

impl SloshPlan {
    /// [`SloshPlan::new`] for the scene's own `[slosh]` table, with errors located in the
    /// scene file (file:line:col: slosh.field: problem).
    pub fn for_scene(scene: &Scene) -> Result<SloshPlan, SceneError> {
        let Some(desc) = &scene.desc.slosh else {
            return Err(scene
                .source
                .error("slosh", "the scene has no [slosh] table"));
        };
        SloshPlan::new(&scene.filled_container(), desc).map_err(|e| match e.split_once(": ") {
            Some((field, message)) if field.starts_with("slosh") => {
                scene.source.error(field, message)
            }
            _ => scene.source.error("slosh", e),
        })
    }
}
