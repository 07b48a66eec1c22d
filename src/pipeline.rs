//! One sample end to end: render a compiled [`Scene`] and write its files atomically.

use crate::dataset::{formats, writer::SampleDir};
use crate::geometry::Label;
use crate::scene::Scene;
use crate::sensor::rgb::{self, RayCounter};
use crate::sensor::Frame;
use anyhow::Result;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a render took.
#[derive(Clone, Copy, Debug)]
pub struct RenderStats {
    /// Wall-clock time of the RGB render, seconds.
    pub seconds: f64,
    /// Ray queries traced (closest hits and shadow segments).
    pub rays: u64,
}

impl RenderStats {
    /// Rays per second.
    pub fn rays_per_second(&self) -> f64 {
        self.rays as f64 / self.seconds.max(1e-9)
    }
}

/// Renders the RGB camera of `scene`; `on_row` ticks once per image row.
pub fn render_rgb(scene: &Scene, on_row: &(dyn Fn() + Sync)) -> (Frame, RenderStats) {
    let counter = RayCounter::default();
    let start = Instant::now();
    let frame = rgb::render(&scene.world, &scene.camera, &scene.rgb, &counter, on_row);
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        rays: counter.get(),
    };
    (frame, stats)
}

/// Writes `frame` as a sample folder at `out` (`rgb.png`, `depth_gt.exr`, `labels.png`,
/// `meta.json`), all or nothing.
pub fn write_sample(
    scene: &Scene,
    scene_path: &Path,
    frame: &Frame,
    stats: &RenderStats,
    out: &Path,
) -> Result<PathBuf> {
    let dir = SampleDir::create(out)?;
    let (w, h) = (frame.width, frame.height);
    formats::write_rgb8(&dir.file("rgb.png"), w, h, &frame.rgb)?;
    formats::write_depth_exr(&dir.file("depth_gt.exr"), w, h, &frame.depth_gt)?;
    formats::write_gray8(&dir.file("labels.png"), w, h, &frame.labels)?;
    formats::write_json(&dir.file("meta.json"), &meta(scene, scene_path, stats))?;
    dir.commit()
}

/// The `meta.json` record of a sample (schema in design.md).
pub fn meta(scene: &Scene, scene_path: &Path, stats: &RenderStats) -> Value {
    let k = scene.camera.intrinsics;
    let l = scene.liquid;
    let c = &scene.container;
    let f = &scene.fill;
    let labels: serde_json::Map<String, Value> = Label::ALL
        .iter()
        .map(|l| ((*l as u8).to_string(), json!(l.name())))
        .collect();
    json!({
        "liquidsim_version": env!("CARGO_PKG_VERSION"),
        "seed": scene.rgb.seed,
        "frame": scene.rgb.frame,
        "scene": scene_path.display().to_string(),
        "cameras": {
            "rgb": {
                "width": k.width, "height": k.height,
                "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
                "T_world_camera": scene.camera.world_from_camera_row_major(),
                "model": "pinhole",
            }
        },
        "liquid": {
            "name": l.name,
            "n_589nm": l.n_589nm,
            "n_830nm": l.n_830nm,
            "opaque_ir": l.opaque_ir(),
            "opaque_visible": l.opaque_visible(),
            "viscosity_cst": l.viscosity_cst,
            "density_kg_m3": l.density_kg_m3,
            "surface_tension_n_m": l.surface_tension_n_m,
            "fill_height_m": f.fill_height_m,
            "fill_fraction": f.fill_fraction,
            "full_height_m": f.full_height_m,
            "surface_z_m": f.surface_z_m,
            "visible": l.visible,
            "ir": l.ir,
        },
        "container": {
            "kind": c.kind,
            "inner_bottom_z_m": c.inner_bottom_z_m,
            "rim_z_m": c.rim_z_m,
            "inner_radius_m": f.surface_radius_m,
            "triangles": c.mesh.triangle_count(),
            "source": c.source.as_ref().map(|p| p.display().to_string()),
        },
        "labels": labels,
        "files": {
            "rgb.png": "rgb", "depth_gt.exr": "rgb", "labels.png": "rgb", "meta.json": null,
        },
        "render": {
            "spp": scene.rgb.spp,
            "max_bounces": scene.rgb.max_bounces,
            "exposure": scene.rgb.exposure,
            "noise_read_std": scene.rgb.noise_read_std,
            "noise_shot_gain": scene.rgb.noise_shot_gain,
            "seconds": stats.seconds,
            "rays": stats.rays,
        },
    })
}
