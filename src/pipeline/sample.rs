//! One sample's files and records: the images, depths and labels of each camera, the point
//! cloud, and the `meta.json` that says what each file is.

use super::dispatch::{BackendRecord, SensorOutputs};
use crate::depth::DepthImage;
use crate::geometry::Label;
use crate::io::formats;
use crate::io::output_dir::OutputDir;
use crate::records::meta::{
    BackendMeta, CameraModel, CameraName, CameraRecord, Cameras, ContainerRecord, DepthModeName,
    DepthRecord, LiquidRecord, OpticsRecord, PatternRecord, ProjectorRecord, RenderRecord,
    SampleMeta,
};
use crate::records::{tidy_json, FormatVersion};
use crate::scene::Scene;
use crate::sensor::{Frame, Intrinsics, PinholeCamera};
use anyhow::Result;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Writes a sample into `dir` (made with [`OutputDir::create`] before rendering, so that an
/// unusable output folder is reported at once) and commits it, all or nothing: `rgb.png`, `meta.json` and the ground truth;
/// with a sensor also `ir.png`, `depth.exr`, `depth_mm.png` (and `cloud.ply` if `cloud`), the
/// IR camera's truth as `depth_gt.exr`/`labels.png` and the RGB camera's as
/// `rgb_depth_gt.exr`/`rgb_labels.png` (docs/architecture.md). The sample is the scene at rest
/// (frame 0).
pub fn write_sample(
    scene: &Scene,
    scene_path: &Path,
    frame: &Frame,
    sensor: Option<&SensorOutputs>,
    dir: OutputDir,
    cloud: bool,
    backend: &BackendRecord,
) -> Result<PathBuf> {
    write_sample_files(
        scene,
        scene_path,
        0,
        frame,
        sensor,
        &|name| dir.file(name),
        cloud,
        backend,
    )?;
    dir.commit()
}

/// One image of a sample as its file holds it (row-major, the camera's width × height).
#[derive(Clone, Debug, PartialEq)]
pub enum SampleImage<'a> {
    /// 8-bit sRGB colour (`rgb.png`).
    Rgb8(Cow<'a, [[u8; 3]]>),
    /// 8-bit grey (`labels.png`, `rgb_labels.png`): class ids.
    Gray8(Cow<'a, [u8]>),
    /// 16-bit grey (`ir.png`: sensor units × 64; `depth_mm.png`: millimetres, 0 = none).
    Gray16(Cow<'a, [u16]>),
    /// float32 metres in an EXR's `Z` channel (`depth.exr`, `depth_gt.exr`, `rgb_depth_gt.exr`).
    Depth(Cow<'a, [f32]>),
}

/// One image file of a sample: its name, its camera, its size and its pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleFile<'a> {
    /// File name in the sample folder.
    pub name: &'static str,
    /// The camera the image belongs to.
    pub camera: CameraName,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The pixels, exactly as they are written.
    pub image: SampleImage<'a>,
}

/// The image files of a sample (docs/architecture.md): `rgb.png` and the RGB camera's truth;
/// with a sensor also `ir.png`, `depth.exr`, `depth_mm.png` and the IR camera's truth as
/// `depth_gt.exr`/`labels.png` (the RGB camera's then being `rgb_depth_gt.exr` and
/// `rgb_labels.png`). The one list that the writer and the Python bindings' in-memory samples
/// share.
pub fn sample_images<'a>(
    scene: &Scene,
    frame: &'a Frame,
    sensor: Option<&'a SensorOutputs>,
) -> Vec<SampleFile<'a>> {
    let (w, h) = (frame.width, frame.height);
    let with_sensor = sensor.zip(scene.sensor.as_ref());
    // The RGB camera's truth; with a sensor, the plain names are the IR camera's.
    let (depth_gt, labels) = match with_sensor {
        Some(_) => ("rgb_depth_gt.exr", "rgb_labels.png"),
        None => ("depth_gt.exr", "labels.png"),
    };
    let rgb = |name, image| SampleFile {
        name,
        camera: CameraName::Rgb,
        width: w,
        height: h,
        image,
    };
    let mut files = vec![
        rgb("rgb.png", SampleImage::Rgb8(Cow::Borrowed(&frame.rgb))),
        rgb(depth_gt, SampleImage::Depth(Cow::Borrowed(&frame.depth_gt))),
        rgb(labels, SampleImage::Gray8(Cow::Borrowed(&frame.labels))),
    ];
    if let Some((s, sl)) = with_sensor {
        let k = sl.rig.ir.intrinsics;
        let ir = |name, image| SampleFile {
            name,
            camera: CameraName::Ir,
            width: k.width,
            height: k.height,
            image,
        };
        files.extend([
            ir(
                "ir.png",
                SampleImage::Gray16(Cow::Owned(s.frame.ir.to_u16())),
            ),
            ir(
                "depth.exr",
                SampleImage::Depth(Cow::Borrowed(&s.frame.depth.z)),
            ),
            ir(
                "depth_mm.png",
                SampleImage::Gray16(Cow::Owned(s.frame.depth.millimetres())),
            ),
            ir(
                "depth_gt.exr",
                SampleImage::Depth(Cow::Borrowed(&s.depth_gt)),
            ),
            ir("labels.png", SampleImage::Gray8(Cow::Borrowed(&s.labels))),
        ]);
    }
    files
}

/// The files of [`write_sample`] for frame `index` of the scene, each written to `file(name)`.
#[allow(clippy::too_many_arguments)]
pub(super) fn write_sample_files(
    scene: &Scene,
    scene_path: &Path,
    index: u32,
    frame: &Frame,
    sensor: Option<&SensorOutputs>,
    file: &(dyn Fn(&str) -> PathBuf + Sync),
    cloud: bool,
    backend: &BackendRecord,
) -> Result<()> {
    let _timer = crate::profile::start(crate::profile::Stage::Write);
    let images = sample_images(scene, frame, sensor);
    let cloud = sensor
        .zip(scene.sensor.as_ref())
        .filter(|_| cloud)
        .map(|(s, sl)| ("cloud.ply", s, sl.rig.ir.intrinsics));
    // Every file goes into the folder and into `meta.json`'s map of which camera it belongs to.
    // The files are encoded in parallel (each encoder is serial: PNG's deflate, EXR's ZIP),
    // and the first failure in this order is the one reported.
    {
        use rayon::prelude::*;
        let mut written: Vec<Result<()>> = images
            .par_iter()
            .map(|f| {
                let (p, w, h) = (file(f.name), f.width, f.height);
                match &f.image {
                    SampleImage::Rgb8(px) => formats::write_rgb8(&p, w, h, px),
                    SampleImage::Gray8(px) => formats::write_gray8(&p, w, h, px),
                    SampleImage::Gray16(px) => formats::write_gray16(&p, w, h, px),
                    SampleImage::Depth(z) => formats::write_depth_exr(&p, w, h, z),
                }
            })
            .collect();
        if let Some((name, s, k)) = cloud {
            written.push(formats::write_ply(
                &file(name),
                &cloud_points(&s.frame.depth, &k),
            ));
        }
        written.into_iter().collect::<Result<()>>()?;
    }
    let mut files: Vec<(String, CameraName)> = images
        .iter()
        .map(|f| (f.name.to_string(), f.camera))
        .collect();
    if let Some((name, ..)) = cloud {
        files.push((name.to_string(), CameraName::Ir));
    }
    let meta = sample_meta(scene, scene_path, index, sensor, files, backend);
    formats::write_json(&file("meta.json"), &tidy_json(&meta)?)
}

/// The `meta.json` of a sample whose image `files` are given (name, camera), rendered on
/// `backend`: [`meta`] with its map of files, its backend and its valid depth fraction.
pub fn sample_meta(
    scene: &Scene,
    scene_path: &Path,
    index: u32,
    sensor: Option<&SensorOutputs>,
    files: Vec<(String, CameraName)>,
    backend: &BackendRecord,
) -> SampleMeta {
    let mut files: BTreeMap<String, Option<CameraName>> = files
        .into_iter()
        .map(|(name, camera)| (name, Some(camera)))
        .collect();
    files.insert("meta.json".into(), None);
    let mut meta = meta(scene, scene_path, index);
    meta.files = files;
    meta.backend = Some(BackendMeta {
        rgb: Some(backend.rgb.to_string()),
        sensor: backend.sensor.to_string(),
        adapter: backend.adapter.clone(),
    });
    if let (Some(s), Some(depth)) = (sensor, meta.depth.as_mut()) {
        depth.valid_fraction = Some(f64::from(s.frame.depth.valid_fraction()));
    }
    meta
}

/// The valid readings of `depth` as points in the IR camera's frame (OpenCV axes), metres, row
/// by row (`cloud.ply`; the Python bindings' `Sample.point_cloud()`).
pub fn cloud_points(depth: &DepthImage, k: &Intrinsics) -> Vec<[f32; 3]> {
    let mut points = Vec::new();
    for v in 0..depth.height {
        for u in 0..depth.width {
            let z = depth.z[(v * depth.width + u) as usize];
            if z > 0.0 {
                let p = k.unproject(u as f32, v as f32) * z;
                points.push([p.x, p.y, p.z]);
            }
        }
    }
    points
}

/// The `meta.json` record of frame `frame` of a sample (docs/architecture.md;
/// `docs/schema/meta.schema.json`; 0 for a still sample) with no files and no backend yet (the
/// writers add them). It holds no timings, so the same scene and seed give the same bytes.
pub fn meta(scene: &Scene, scene_path: &Path, frame: u32) -> SampleMeta {
    let l = scene.liquid;
    let c = &scene.container;
    let f = &scene.fill;
    let labels = Label::ALL
        .iter()
        .map(|l| ((*l as u8).to_string(), l.name().to_string()))
        .collect();
    let mut cameras = Cameras {
        rgb: camera_record(&scene.camera),
        ir: None,
        projector: None,
    };
    let mut depth = None;
    if let Some(sl) = &scene.sensor {
        let ir = &sl.rig.ir;
        cameras.ir = Some(camera_record(ir));
        let mut proj = *ir;
        proj.position = sl.rig.projector;
        let ps = &sl.pattern_settings;
        cameras.projector = Some(ProjectorRecord {
            t_world_camera: proj.world_from_camera_row_major(),
            pattern: PatternRecord {
                seed: ps.seed,
                dots: ps.dots,
                dot_sigma_px: ps.dot_sigma_px,
                centre_dot_gain: ps.centre_gain,
                pincushion: ps.pincushion,
                half_extent: ps.half_extent,
                png: scene
                    .desc
                    .sensor
                    .as_ref()
                    .and_then(|d| d.pattern_png.clone()),
            },
        });
        let p = &sl.rig.params;
        depth = Some(DepthRecord {
            mode: match p.depth_mode {
                crate::scene::desc::DepthMode::Ideal => DepthModeName::Ideal,
                crate::scene::desc::DepthMode::BlockMatching => DepthModeName::BlockMatching,
            },
            profile: p.profile.to_string(),
            baseline_m: p.baseline_m,
            rgb_offset_m: p.rgb_offset_m,
            disparity_step_px: p.disparity_step_px,
            z_ref_m: p.z_ref_m,
            min_range_m: p.min_range_m,
            max_range_m: p.max_range_m,
            max_row_mismatch_px: p.max_row_mismatch_px,
            window_px: sl.matcher.window_px,
            min_correlation: sl.matcher.min_correlation,
            ir_spp: sl.ir.spp,
            ir_peak_at_1m: sl.ir.peak_at_1m,
            ir_ambient: sl.ir.ambient,
            ir_noise: sl.ir.noise,
            speckle_contrast: sl.ir.speckle_contrast,
            valid_fraction: None,
        });
    }
    SampleMeta {
        format_version: FormatVersion,
        liquidsim_version: env!("CARGO_PKG_VERSION").to_string(),
        seed: scene.rgb.seed,
        frame,
        scene: scene_path.display().to_string(),
        cameras,
        depth,
        liquid: LiquidRecord {
            name: l.name.to_string(),
            n_589nm: l.n_589nm,
            n_830nm: l.n_830nm,
            opaque_ir: l.opaque_ir(),
            opaque_visible: l.opaque_visible(),
            viscosity_cst: l.viscosity_cst,
            density_kg_m3: l.density_kg_m3,
            surface_tension_n_m: l.surface_tension_n_m,
            fill_height_m: f.fill_height_m,
            fill_fraction: f.fill_fraction,
            full_height_m: f.full_height_m,
            surface_z_m: f.surface_z_m,
            visible: optics_record(&l.visible),
            ir: optics_record(&l.ir),
        },
        container: ContainerRecord {
            kind: c.kind.to_string(),
            inner_bottom_z_m: c.inner_bottom_z_m,
            rim_z_m: c.rim_z_m,
            inner_radius_m: (f.fill_height_m > 0.0).then_some(f.surface_radius_m),
            inner_radius_spread: c.inner_radius_spread,
            triangles: c.mesh.triangle_count(),
            source: c.source.as_ref().map(|p| p.display().to_string()),
        },
        labels,
        files: BTreeMap::new(),
        render: RenderRecord {
            spp: scene.rgb.spp,
            max_bounces: scene.rgb.max_bounces,
            exposure: scene.rgb.exposure,
            noise_read_std: scene.rgb.noise_read_std,
            noise_shot_gain: scene.rgb.noise_shot_gain,
        },
        backend: None,
        sequence: None,
    }
}

/// A liquid's optics in one band, as `meta.json` records them.
fn optics_record(o: &crate::scene::liquids::Optics) -> OpticsRecord {
    use crate::scene::liquids::Optics;
    match *o {
        Optics::Clear { n, sigma_a_per_m } => OpticsRecord::Clear { n, sigma_a_per_m },
        Optics::Diffuse { n, albedo } => OpticsRecord::Diffuse { n, albedo },
    }
}

/// A pinhole camera's record in `meta.json`: intrinsics and row-major `T_world_camera`.
fn camera_record(camera: &PinholeCamera) -> CameraRecord {
    let k = camera.intrinsics;
    CameraRecord {
        width: k.width,
        height: k.height,
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        t_world_camera: camera.world_from_camera_row_major(),
        model: CameraModel::Pinhole,
    }
}
