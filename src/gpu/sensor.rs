//! One sensor on the GPU: the world and the sensor's fixed data (pattern raster, reference image)
//! are uploaded once; every [`GpuSensor::capture`] reuses the same buffers, so a dataset of many
//! frames allocates nothing per frame. Per frame: IR image, depth (`ideal` or block matching)
//! and the IR camera's ground truth, read back together through a staging buffer; sequences
//! alternate two staging buffers so that read-back overlaps the next frame's kernels.

use super::device::{GpuContext, GpuError};
use super::kernels::Kernels;
use super::layout::{
    FRAME_GROUP, GROUP_SIDE, MATCH, MATCH_GROUP, MAX_SHIFTS, SENSOR_FRAME, WAVE_TABLE, WORLD_GROUP,
};
use super::world::{
    check_dispatch, check_size, output_buffer, read_back, staging_buffer, storage_buffer,
    uniform_buffer, GpuWorld,
};
use crate::depth::block_match::shift_range;
use crate::depth::{DepthImage, IrImage};
use crate::geometry::FreeSurface;
use crate::gpu_types::{GpuCamera, GpuSensorParams};
use crate::scene::desc::DepthMode;
use crate::sensor::camera::PinholeCamera;
use crate::sensor::rgb::grid;
use crate::sensor::structured_light::{SensorFrame, StructuredLight};
use crate::world::World;

/// What one GPU capture returns: the sensor frame and the IR camera's ground truth.
pub struct GpuCapture {
    /// IR image and sensor depth.
    pub frame: SensorFrame,
    /// First-surface z-depth in the IR camera, metres (0 = nothing).
    pub depth_gt: Vec<f32>,
    /// Labels in the IR camera.
    pub labels: Vec<u8>,
}

/// The camera as the kernels read it.
pub fn gpu_camera(cam: &PinholeCamera) -> GpuCamera {
    let k = cam.intrinsics;
    let col = |v: glam::Vec3| [v.x, v.y, v.z, 0.0];
    GpuCamera {
        right: col(cam.rotation.x_axis),
        down: col(cam.rotation.y_axis),
        forward: col(cam.rotation.z_axis),
        position: col(cam.position),
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        width: k.width,
        height: k.height,
        _pad: [0; 2],
    }
}

/// The uniform block of a sensor frame (`frame` keys the noise).
pub fn sensor_params(
    sensor: &StructuredLight,
    surface: Option<&FreeSurface>,
    frame: u32,
) -> Result<GpuSensorParams, GpuError> {
    let rig = &sensor.rig;
    let k = rig.ir.intrinsics;
    let m = &sensor.matcher;
    let (d_min, shifts) =
        shift_range(&rig.triangulation(), k.width as usize, m.window_px).unwrap_or((0, 0));
    if shifts > MAX_SHIFTS {
        return Err(GpuError::Limits(format!(
            "the sensor's depth range needs {shifts} disparity shifts; the GPU matcher holds {MAX_SHIFTS} (narrow min_range_m/max_range_m or use --backend cpu)"
        )));
    }
    let (nx, ny) = grid(sensor.ir.spp);
    let (pw, ph) = sensor.pattern.size();
    let half = sensor.pattern.half_extent();
    let p = rig.projector;
    Ok(GpuSensorParams {
        ir: gpu_camera(&rig.ir),
        projector: [p.x, p.y, p.z, 0.0],
        baseline_m: rig.params.baseline_m,
        z_ref_m: rig.params.z_ref_m,
        disparity_step_px: rig.params.disparity_step_px,
        min_range_m: rig.params.min_range_m,
        max_range_m: rig.params.max_range_m,
        max_row_mismatch_px: rig.params.max_row_mismatch_px,
        surface_z_m: surface.map_or(0.0, FreeSurface::mean_z),
        has_surface: surface.is_some() as u32,
        wave_samples: wave_samples(surface),
        peak_at_1m: sensor.ir.peak_at_1m,
        ambient: sensor.ir.ambient,
        spp: sensor.ir.spp,
        seed: sensor.ir.seed,
        frame,
        noise: sensor.ir.noise as u32,
        pattern_width: pw as u32,
        pattern_height: ph as u32,
        pattern_scale: sensor.pattern.texels_per_unit(),
        pattern_half_x: half[0],
        pattern_half_y: half[1],
        window_px: m.window_px as u32,
        d_min: d_min as i32,
        shifts: shifts as u32,
        min_correlation: m.min_correlation,
        min_texture: m.min_texture,
        uniqueness_margin: m.uniqueness_margin,
        uniqueness_exclusion_px: m.uniqueness_exclusion_px as u32,
        left_right_px: m.left_right_px,
        grid_nx: nx,
        grid_ny: ny,
        ..Default::default()
    })
}

/// Entries of the B(r) table in the waves buffer (0: a flat surface or none).
pub fn wave_samples(surface: Option<&FreeSurface>) -> u32 {
    match surface {
        Some(FreeSurface::Waves { waves, .. }) => waves.b.len() as u32,
        _ => 0,
    }
}

/// The waves buffer of `free_surface.wgsl` (the sensor and RGB kernels) for `surface`: the
/// header (centre x, y, cos θ₀, sin θ₀, the table's radius, three unused: [`WAVE_TABLE`] floats),
/// then the B(r) table (the header alone for a flat surface or none).
pub fn wave_table(surface: Option<&FreeSurface>) -> Vec<f32> {
    let mut t = vec![0.0; WAVE_TABLE];
    if let Some(FreeSurface::Waves { waves, .. }) = surface {
        t[..5].copy_from_slice(&[
            waves.centre[0],
            waves.centre[1],
            waves.direction.cos(),
            waves.direction.sin(),
            waves.radius_m,
        ]);
        t.extend_from_slice(&waves.b);
    }
    t
}

/// A sensor set up on the GPU for one world.
pub struct GpuSensor<'c> {
    ctx: &'c GpuContext,
    kernels: &'c Kernels,
    params: GpuSensorParams,
    mode: DepthMode,
    uniform: wgpu::Buffer,
    world: GpuWorld,
    pattern: wgpu::Buffer,
    /// Byte offset of the per-dot speckle factors in `pattern`, and their number.
    speckle_at: (u64, u32),
    /// The CPU sensor's IR settings: the keys and split of the dot factors.
    ir_settings: crate::sensor::ir::IrSettings,
    waves: wgpu::Buffer,
    waves_len: usize,
    frame_group: wgpu::BindGroup,
    match_group: wgpu::BindGroup,
    outputs: [wgpu::Buffer; 4],
    staging: [wgpu::Buffer; 2],
    pixels: u64,
}

impl<'c> GpuSensor<'c> {
    /// Uploads `world` and the fixed data of `sensor`.
    pub fn new(
        ctx: &'c GpuContext,
        world: &World,
        sensor: &StructuredLight,
        surface: Option<&FreeSurface>,
    ) -> Result<GpuSensor<'c>, GpuError> {
        // Frame 0 until `capture` names the frame it renders.
        let params = sensor_params(sensor, surface, 0)?;
        let k = sensor.rig.ir.intrinsics;
        let pixels = k.width as u64 * k.height as u64;
        check_dispatch(ctx, k.width, k.height)?;
        check_size(ctx, "window statistics", pixels * 8)?;
        let pattern_words = pattern_words(sensor);
        check_size(ctx, "pattern", pattern_words.len() as u64 * 4)?;
        let gpu_world = GpuWorld::upload(ctx, world)?;
        let kernels = ctx.kernels()?;
        ctx.checked(|| {
            let pattern = rewritable_storage(ctx, "pattern", bytemuck::cast_slice(&pattern_words));
            let reference = storage_buffer(
                ctx,
                "reference",
                bytemuck::cast_slice(&sensor.reference.values),
            );
            let uniform = uniform_buffer(ctx, "sensor params", bytemuck::bytes_of(&params));
            let outputs = [
                output_buffer(ctx, "ir", pixels * 4),
                output_buffer(ctx, "depth", pixels * 4),
                output_buffer(ctx, "gt_depth", pixels * 4),
                output_buffer(ctx, "gt_label", pixels * 4),
            ];
            let stats_image = output_buffer(ctx, "stats_image", pixels * 8);
            let stats_reference = output_buffer(ctx, "stats_reference", pixels * 8);
            let back = output_buffer(ctx, "back_shift", pixels * 4);
            let staging = [
                staging_buffer(ctx, pixels * 16),
                staging_buffer(ctx, pixels * 16),
            ];
            let device = &ctx.device;
            let table = wave_table(surface);
            let waves = waves_buffer(ctx, &table);
            let frame_group = frame_group(ctx, kernels, &uniform, &pattern, &outputs, &waves);
            let match_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(MATCH.label),
                layout: &kernels.match_layout,
                entries: &MATCH.entries(&[
                    ("params", &uniform),
                    ("image", &outputs[0]),
                    ("reference", &reference),
                    ("stats_image", &stats_image),
                    ("stats_reference", &stats_reference),
                    ("back_shift", &back),
                    ("depth_out", &outputs[1]),
                ]),
            });
            GpuSensor {
                ctx,
                kernels,
                params,
                mode: sensor.rig.params.depth_mode,
                uniform,
                world: gpu_world,
                pattern,
                speckle_at: (
                    2 * sensor.pattern.texels().len() as u64 * 4,
                    sensor.pattern.dots(),
                ),
                ir_settings: sensor.ir,
                waves,
                waves_len: table.len(),
                frame_group,
                match_group,
                outputs,
                staging,
                pixels,
            }
        })
    }

    /// Replaces the world and the liquid's surface of the following captures (the next frame
    /// of a sloshing sequence): the pattern, the reference and the buffers stay.
    pub fn set_world(
        &mut self,
        world: &World,
        surface: Option<&FreeSurface>,
    ) -> Result<(), GpuError> {
        self.world = GpuWorld::upload(self.ctx, world)?;
        self.params.surface_z_m = surface.map_or(0.0, FreeSurface::mean_z);
        self.params.has_surface = surface.is_some() as u32;
        self.params.wave_samples = wave_samples(surface);
        let table = wave_table(surface);
        let ctx = self.ctx;
        ctx.checked(|| {
            if upload_waves(ctx, &mut self.waves, &mut self.waves_len, &table) {
                self.frame_group = frame_group(
                    ctx,
                    self.kernels,
                    &self.uniform,
                    &self.pattern,
                    &self.outputs,
                    &self.waves,
                );
            }
        })
    }

    /// IR samples per pixel of the following captures.
    pub fn set_ir_spp(&mut self, spp: u32) {
        let (nx, ny) = grid(spp);
        self.params.spp = spp.max(1);
        self.params.grid_nx = nx;
        self.params.grid_ny = ny;
    }

    /// Depth mode of the following captures.
    pub fn set_depth_mode(&mut self, mode: DepthMode) {
        self.mode = mode;
    }

    /// Times `repeats` passes of the ground-truth kernel (one closest-hit ray per IR pixel,
    /// nothing read back): primary rays per second.
    pub fn primary_rays_per_second(&self, repeats: u32) -> Result<f64, GpuError> {
        let (w, h) = (self.params.ir.width, self.params.ir.height);
        let ctx = self.ctx;
        ctx.checked(|| {
            ctx.queue
                .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params))
        })?;
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Wgpu(e.to_string()))?;
        let start = std::time::Instant::now();
        ctx.checked(|| {
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("rays"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("rays"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(WORLD_GROUP, &self.world.group, &[]);
                pass.set_bind_group(FRAME_GROUP, &self.frame_group, &[]);
                pass.set_pipeline(&self.kernels.ground_truth);
                for _ in 0..repeats {
                    let (gx, gy) = self.kernels.group.groups(w, h);
                    pass.dispatch_workgroups(gx, gy, 1);
                }
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        ctx.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Wgpu(e.to_string()))?;
        Ok(repeats as f64 * self.pixels as f64 / start.elapsed().as_secs_f64())
    }

    /// Captures frame `frame` (the noise key; the CPU path uses the scene's frame index).
    pub fn capture(&mut self, frame: u32) -> Result<GpuCapture, GpuError> {
        let index = self.submit(frame, 0)?;
        self.collect(0, index)
    }

    /// Captures `frames` in order, handing each to `sink` as it arrives. Read-back overlaps the
    /// next frame's kernels: frame k+1 is submitted (into the other staging buffer) before
    /// frame k is mapped and copied out.
    pub fn capture_sequence(
        &mut self,
        frames: &[u32],
        mut sink: impl FnMut(u32, GpuCapture),
    ) -> Result<(), GpuError> {
        let mut pending: Option<(u32, usize, wgpu::SubmissionIndex)> = None;
        for (k, &frame) in frames.iter().enumerate() {
            let slot = k % 2;
            let index = self.submit(frame, slot)?;
            if let Some((f, s, i)) = pending.take() {
                sink(f, self.collect(s, i)?);
            }
            pending = Some((frame, slot, index));
        }
        if let Some((f, s, i)) = pending {
            sink(f, self.collect(s, i)?);
        }
        Ok(())
    }

    /// Records and submits one frame's kernels and its copy into staging buffer `slot`.
    fn submit(&mut self, frame: u32, slot: usize) -> Result<wgpu::SubmissionIndex, GpuError> {
        self.params.frame = frame;
        let (w, h) = (self.params.ir.width, self.params.ir.height);
        let traced = self.kernels.group.groups(w, h);
        let matched = (w.div_ceil(GROUP_SIDE), h.div_ceil(GROUP_SIDE));
        let ctx = self.ctx;
        let bytes = self.pixels * 4;
        // This frame's dot factors (ir::frame_dot_factors), drawn on the CPU: two Gamma variates
        // per dot (about 30 000 for the generated pattern).
        let speckle = (self.params.noise != 0).then(|| {
            crate::sensor::ir::frame_dot_factors(self.speckle_at.1, &self.ir_settings, frame)
        });
        ctx.checked(|| {
            ctx.queue
                .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
            if let Some(f) = &speckle {
                ctx.queue
                    .write_buffer(&self.pattern, self.speckle_at.0, bytemuck::cast_slice(f));
            }
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("frame"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("sensor"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(WORLD_GROUP, &self.world.group, &[]);
                pass.set_bind_group(FRAME_GROUP, &self.frame_group, &[]);
                let mut run = |p: &wgpu::ComputePipeline| {
                    pass.set_pipeline(p);
                    pass.dispatch_workgroups(traced.0, traced.1, 1);
                };
                run(&self.kernels.ir_image);
                run(&self.kernels.ground_truth);
                if self.mode == DepthMode::Ideal {
                    run(&self.kernels.ideal_depth);
                }
            }
            if self.mode == DepthMode::BlockMatching {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("block_match"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(MATCH_GROUP, &self.match_group, &[]);
                for p in [
                    &self.kernels.image_stats,
                    &self.kernels.reference_stats,
                    &self.kernels.back_match,
                    &self.kernels.pick_depth,
                ] {
                    pass.set_pipeline(p);
                    pass.dispatch_workgroups(matched.0, matched.1, 1);
                }
            }
            for (i, b) in self.outputs.iter().enumerate() {
                encoder.copy_buffer_to_buffer(b, 0, &self.staging[slot], i as u64 * bytes, bytes);
            }
            ctx.queue.submit([encoder.finish()])
        })
    }

    /// Waits for submission `index` and unpacks staging buffer `slot`.
    fn collect(&self, slot: usize, index: wgpu::SubmissionIndex) -> Result<GpuCapture, GpuError> {
        let (w, h) = (self.params.ir.width, self.params.ir.height);
        let bytes = self.pixels * 4;
        let view = read_back(self.ctx, &self.staging[slot], Some(index))?;
        let part = |i: u64| &view[(i * bytes) as usize..((i + 1) * bytes) as usize];
        let floats = |i: u64| bytemuck::pod_collect_to_vec::<u8, f32>(part(i));
        let labels: Vec<u8> = bytemuck::pod_collect_to_vec::<u8, u32>(part(3))
            .into_iter()
            .map(|l| l as u8)
            .collect();
        let (ir, depth, gt) = (floats(0), floats(1), floats(2));
        Ok(GpuCapture {
            frame: SensorFrame {
                ir: IrImage {
                    width: w,
                    height: h,
                    values: ir,
                },
                depth: DepthImage {
                    width: w,
                    height: h,
                    z: depth,
                },
            },
            depth_gt: gt,
            labels,
        })
    }
}

/// The pattern buffer of `shaders/sensor.wgsl`: the texels, then each texel's dot (u32 bits,
/// `projector::NO_DOT` for none), then one speckle factor per dot (1 until a frame writes them).
fn pattern_words(sensor: &StructuredLight) -> Vec<f32> {
    let p = &sensor.pattern;
    let mut words = Vec::with_capacity(2 * p.texels().len() + p.dots() as usize);
    words.extend_from_slice(p.texels());
    words.extend(p.dot_of().iter().map(|&d| f32::from_bits(d)));
    words.extend(std::iter::repeat_n(1.0f32, p.dots() as usize));
    words
}

/// A storage buffer holding `bytes` that `queue.write_buffer` may update.
fn rewritable_storage(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        })
}

/// The (rewritable) waves buffer holding `table`.
/// Writes a new frame's wave `table` into `waves` in place when it has the same length, else
/// makes a new buffer: true when the buffer is new, so that the caller rebinds it.
pub(super) fn upload_waves(
    ctx: &GpuContext,
    waves: &mut wgpu::Buffer,
    len: &mut usize,
    table: &[f32],
) -> bool {
    if table.len() == *len {
        ctx.queue
            .write_buffer(waves, 0, bytemuck::cast_slice(table));
        return false;
    }
    *waves = waves_buffer(ctx, table);
    *len = table.len();
    true
}

pub(super) fn waves_buffer(ctx: &GpuContext, table: &[f32]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("waves"),
            contents: bytemuck::cast_slice(table),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        })
}

/// The sensor kernels' frame group ([`SENSOR_FRAME`]).
fn frame_group(
    ctx: &GpuContext,
    kernels: &Kernels,
    uniform: &wgpu::Buffer,
    pattern: &wgpu::Buffer,
    outputs: &[wgpu::Buffer; 4],
    waves: &wgpu::Buffer,
) -> wgpu::BindGroup {
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(SENSOR_FRAME.label),
        layout: &kernels.frame_layout,
        entries: &SENSOR_FRAME.entries(&[
            ("params", uniform),
            ("pattern", pattern),
            ("ir_out", &outputs[0]),
            ("depth_out", &outputs[1]),
            ("gt_depth", &outputs[2]),
            ("gt_label", &outputs[3]),
            ("waves", waves),
        ]),
    })
}
