//! CPU or GPU: which implementation renders a frame, what it took, and the record of the choice
//! that `meta.json` keeps.

use crate::depth::DepthImage;
use crate::gpu::rgb::GpuRgb;
use crate::gpu::sensor::GpuSensor;
use crate::gpu::{GpuContext, GpuError};
use crate::profile::{timed, Stage};
use crate::scene::Scene;
use crate::sensor::desc::DepthMode;
use crate::sensor::rgb::{self, RayCounter};
use crate::sensor::static_samples::{ChangingBox, StaticDepths, StaticSamples};
use crate::sensor::structured_light::{SensorFrame, StructuredLight};
use crate::sensor::{Frame, SceneFrame};
use rayon::prelude::*;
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

/// The depth sensor's part of a sample.
pub struct SensorOutputs {
    /// IR image and sensor depth.
    pub frame: SensorFrame,
    /// First-surface depth in the IR camera, metres (0 = nothing).
    pub depth_gt: Vec<f32>,
    /// Labels in the IR camera.
    pub labels: Vec<u8>,
    /// Wall-clock time of the sensor frame (IR image and depth), seconds.
    pub seconds: f64,
}

/// Which implementation produced each part of a sample (recorded in `meta.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct BackendRecord {
    /// "cpu" or "gpu" for the RGB camera.
    pub rgb: &'static str,
    /// "cpu" or "gpu" for the depth sensor (IR image, depth and its ground truth).
    pub sensor: &'static str,
    /// The GPU adapter, when one was used.
    pub adapter: Option<String>,
}

impl BackendRecord {
    /// Everything on the CPU.
    pub fn cpu() -> Self {
        BackendRecord {
            rgb: "cpu",
            sensor: "cpu",
            adapter: None,
        }
    }

    /// Everything on `gpu` when given, else on the CPU.
    pub fn all_on(gpu: Option<&GpuContext>) -> Self {
        match gpu {
            Some(ctx) => BackendRecord {
                rgb: "gpu",
                sensor: "gpu",
                adapter: Some(ctx.describe()),
            },
            None => BackendRecord::cpu(),
        }
    }
}

/// Renders the RGB camera of `scene` at rest on the CPU; `on_row` ticks once per image row.
pub fn render_rgb(scene: &Scene, on_row: &(dyn Fn() + Sync)) -> (Frame, RenderStats) {
    render_rgb_frame(scene, &scene.rest_frame(), on_row)
}

/// Renders the RGB camera of `scene` at `frame` on the CPU.
fn render_rgb_frame(
    scene: &Scene,
    frame: &SceneFrame,
    on_row: &(dyn Fn() + Sync),
) -> (Frame, RenderStats) {
    let counter = RayCounter::default();
    let start = Instant::now();
    let image = timed(Stage::Rgb, || {
        rgb::render(frame, &scene.camera, &scene.rgb, &counter, on_row)
    });
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        rays: counter.get(),
    };
    (image, stats)
}

/// Renders the RGB camera of `scene` at rest on `gpu` when given, else on the CPU. The GPU does
/// not count rays (`stats.rays` is 0 there).
pub fn render_rgb_on(
    scene: &Scene,
    gpu: Option<&GpuContext>,
    on_row: &(dyn Fn() + Sync),
) -> Result<(Frame, RenderStats), GpuError> {
    let Some(ctx) = gpu else {
        return Ok(render_rgb(scene, on_row));
    };
    let start = Instant::now();
    let frame = scene.rest_frame();
    let image = GpuRgb::new(
        ctx,
        frame.world,
        frame.surface,
        &scene.camera,
        &scene.rgb,
        frame.index,
    )?
    .render(on_row)?;
    Ok((
        image,
        RenderStats {
            seconds: start.elapsed().as_secs_f64(),
            rays: 0,
        },
    ))
}

/// Captures the scene's depth sensor at rest, if it has one: IR image, sensor depth and the IR
/// camera's ground truth, on `gpu` when given (else on the CPU).
pub fn render_sensor(
    scene: &Scene,
    gpu: Option<&GpuContext>,
) -> Result<Option<SensorOutputs>, GpuError> {
    FrameRenderer::new(scene, gpu).sensor(&scene.rest_frame())
}

/// One capture of `frame` on the GPU's sensor `kernels` (whose world is already `frame`'s);
/// `start` is when the frame's sensor work began.
fn gpu_capture(
    kernels: &mut GpuSensor,
    frame: &SceneFrame,
    start: Instant,
) -> Result<SensorOutputs, GpuError> {
    let capture = kernels.capture(frame.index)?;
    Ok(SensorOutputs {
        frame: capture.frame,
        depth_gt: capture.depth_gt,
        labels: capture.labels,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// What `slot` holds for `changing`, made by `trace` when it holds another box's (or nothing).
fn kept_for<T>(
    slot: &mut Option<(ChangingBox, T)>,
    changing: ChangingBox,
    trace: impl FnOnce() -> T,
) -> &T {
    if slot.as_ref().is_some_and(|(b, _)| *b != changing) {
        *slot = None;
    }
    &slot.get_or_insert_with(|| (changing, trace())).1
}

/// The sensor's capture of `frame` on the CPU, with the IR camera's ground truth (first-surface
/// depth and labels at pixel centres; not counted in `seconds`).
fn sensor_on_cpu(
    sensor: &StructuredLight,
    frame: &SceneFrame,
    still: Option<&StaticSamples>,
) -> SensorOutputs {
    let start = Instant::now();
    let captured = sensor.capture_with(frame, still);
    let seconds = start.elapsed().as_secs_f64();
    let ir = &sensor.rig.ir;
    let k = ir.intrinsics;
    let world = frame.world;
    let (depth_gt, labels): (Vec<f32>, Vec<u8>) = timed(Stage::SensorTruth, || {
        (0..k.height)
            .into_par_iter()
            .flat_map_iter(|v| {
                (0..k.width).map(move |u| rgb::ground_truth(world, ir, u as f32, v as f32))
            })
            .unzip()
    });
    SensorOutputs {
        frame: captured,
        depth_gt,
        labels,
        seconds,
    }
}

/// Renders the frames of one scene, in order, on the CPU or on one GPU. On the GPU one sensor
/// serves every frame (the pattern and the reference stay uploaded, each frame replaces the
/// world and the surface's table), and so does one RGB camera (its output and staging buffers
/// stay).
pub struct FrameRenderer<'a> {
    scene: &'a Scene,
    gpu: Option<&'a GpuContext>,
    gpu_sensor: Option<GpuSensor<'a>>,
    gpu_rgb: Option<GpuRgb<'a>>,
    /// Where the next frame may differ from the frames before it (a sequence's, once its
    /// container stands still): the CPU's IR image then traces the samples that stay clear of
    /// it once ([`StaticSamples`]) for all the frames that share it.
    changing: Option<ChangingBox>,
    /// The static IR samples of the last [`ChangingBox`].
    still: Option<(ChangingBox, StaticSamples)>,
    /// The static ideal depths of the last [`ChangingBox`].
    still_depths: Option<(ChangingBox, StaticDepths)>,
}

impl<'a> FrameRenderer<'a> {
    /// A renderer of `scene`'s frames on `gpu` when given, else on the CPU.
    pub fn new(scene: &'a Scene, gpu: Option<&'a GpuContext>) -> Self {
        FrameRenderer {
            scene,
            gpu,
            gpu_sensor: None,
            gpu_rgb: None,
            changing: None,
            still: None,
            still_depths: None,
        }
    }

    /// Where the next frames may differ from the frame before them (`None`: anywhere).
    pub fn set_changing(&mut self, changing: Option<ChangingBox>) {
        self.changing = changing;
    }

    /// The static IR samples of the CPU sensor for frames that share the set [`ChangingBox`],
    /// traced in `frame` when the box is new.
    fn still(&mut self, sensor: &StructuredLight, frame: &SceneFrame) -> Option<&StaticSamples> {
        let changing = self.changing?;
        Some(kept_for(&mut self.still, changing, || {
            sensor.static_samples(frame, &changing)
        }))
    }

    /// The static ideal depths of the CPU sensor for frames that share the set
    /// [`ChangingBox`], traced in `frame` when the box is new.
    fn still_depths(
        &mut self,
        sensor: &StructuredLight,
        frame: &SceneFrame,
    ) -> Option<&StaticDepths> {
        let changing = self.changing?;
        Some(kept_for(&mut self.still_depths, changing, || {
            sensor.static_depths(frame, &changing)
        }))
    }

    /// The RGB camera's image of `frame` (no progress ticks).
    pub fn rgb(&mut self, frame: &SceneFrame) -> Result<Frame, GpuError> {
        let Some(ctx) = self.gpu else {
            return Ok(render_rgb_frame(self.scene, frame, &|| {}).0);
        };
        let kernels = match self.gpu_rgb.take() {
            Some(mut g) => {
                g.set_world(frame.world, frame.surface, frame.index)?;
                g
            }
            None => GpuRgb::new(
                ctx,
                frame.world,
                frame.surface,
                &self.scene.camera,
                &self.scene.rgb,
                frame.index,
            )?,
        };
        self.gpu_rgb.insert(kernels).render(&|| {})
    }

    /// The depth sensor's capture of `frame` with the IR camera's ground truth; `None` when the
    /// scene has no sensor.
    pub fn sensor(&mut self, frame: &SceneFrame) -> Result<Option<SensorOutputs>, GpuError> {
        let Some(sensor) = self.scene.sensor.as_ref() else {
            return Ok(None);
        };
        match self.gpu {
            Some(ctx) => self.sensor_on_gpu(ctx, sensor, frame).map(Some),
            None => {
                let still = self.still(sensor, frame);
                Ok(Some(sensor_on_cpu(sensor, frame, still)))
            }
        }
    }

    /// The sensor depth of `frame` alone by the scene's `sensor` (on the CPU in ideal mode
    /// without the IR image).
    pub fn depth(
        &mut self,
        sensor: &StructuredLight,
        frame: &SceneFrame,
    ) -> Result<DepthImage, GpuError> {
        match self.gpu {
            Some(ctx) => Ok(self.sensor_on_gpu(ctx, sensor, frame)?.frame.depth),
            None if sensor.rig.params.depth_mode == DepthMode::Ideal => {
                let still = self.still_depths(sensor, frame);
                Ok(sensor.ideal_depth_with(frame, still))
            }
            None => {
                let still = self.still(sensor, frame);
                Ok(sensor.capture_depth_with(frame, still))
            }
        }
    }

    /// A capture of `frame` on the GPU's sensor kernels, made on the first call.
    fn sensor_on_gpu(
        &mut self,
        ctx: &'a GpuContext,
        sensor: &StructuredLight,
        frame: &SceneFrame,
    ) -> Result<SensorOutputs, GpuError> {
        let start = Instant::now();
        let kernels = match self.gpu_sensor.take() {
            Some(mut g) => {
                g.set_world(frame.world, frame.surface)?;
                g
            }
            None => GpuSensor::new(ctx, frame.world, sensor, frame.surface)?,
        };
        gpu_capture(self.gpu_sensor.insert(kernels), frame, start)
    }
}
