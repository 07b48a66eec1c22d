//! The RGB camera on the GPU (`shaders/rgb.wgsl`): the same light transport and ground truth as
//! [`crate::sensor::rgb::render`], lights reaching points in the liquid through the free surface
//! (flat or sloshing, `shaders/free_surface.wgsl`), in bands of rows so that long frames report
//! progress and no single dispatch runs for long (drivers reset a GPU that hangs on one for
//! seconds).

use super::device::{GpuContext, GpuError};
use super::kernels::Kernels;
use super::layout::{FRAME_GROUP, RGB_FRAME, WORLD_GROUP};
use super::sensor::{gpu_camera, upload_waves, wave_samples, wave_table, waves_buffer};
use super::world::{
    check_dispatch, output_buffer, read_back, staging_buffer, uniform_buffer, GpuWorld,
};
use crate::geometry::FreeSurface;
use crate::gpu_types::GpuRgbParams;
use crate::sensor::rgb::RgbSettings;
use crate::sensor::{Frame, PinholeCamera};
use crate::world::World;

/// Rows per dispatch.
const BAND_ROWS: u32 = 32;

/// The RGB camera set up on the GPU for one world.
pub struct GpuRgb<'c> {
    ctx: &'c GpuContext,
    kernels: &'c Kernels,
    params: GpuRgbParams,
    uniform: wgpu::Buffer,
    world: GpuWorld,
    group: wgpu::BindGroup,
    waves: wgpu::Buffer,
    waves_len: usize,
    outputs: [wgpu::Buffer; 3],
    staging: wgpu::Buffer,
    pixels: u64,
}

impl<'c> GpuRgb<'c> {
    /// Uploads `world` and the liquid's free `surface` (if any) for `camera` with `settings`;
    /// `frame` is the frame index of the renders (the noise key) until `set_world` names another.
    pub fn new(
        ctx: &'c GpuContext,
        world: &World,
        surface: Option<&FreeSurface>,
        camera: &PinholeCamera,
        settings: &RgbSettings,
        frame: u32,
    ) -> Result<GpuRgb<'c>, GpuError> {
        let k = camera.intrinsics;
        check_dispatch(ctx, k.width, k.height)?;
        let pixels = k.width as u64 * k.height as u64;
        super::world::check_size(ctx, "rgb image", pixels * 4)?;
        let params = GpuRgbParams {
            camera: gpu_camera(camera),
            environment: world.environment,
            spp: settings.spp.max(1),
            seed: settings.seed,
            frame,
            max_bounces: settings.max_bounces,
            exposure: settings.exposure,
            noise_read_std: settings.noise_read_std,
            noise_shot_gain: settings.noise_shot_gain,
            light_count: world.lights.len() as u32,
            surface_z_m: surface.map_or(0.0, FreeSurface::mean_z),
            has_surface: surface.is_some() as u32,
            wave_samples: wave_samples(surface),
            ..Default::default()
        };
        let gpu_world = GpuWorld::upload(ctx, world)?;
        let kernels = ctx.kernels()?;
        ctx.checked(|| {
            let uniform = uniform_buffer(ctx, "rgb params", bytemuck::bytes_of(&params));
            let outputs = [
                output_buffer(ctx, "rgb", pixels * 4),
                output_buffer(ctx, "rgb_depth", pixels * 4),
                output_buffer(ctx, "rgb_label", pixels * 4),
            ];
            let staging = staging_buffer(ctx, pixels * 12);
            let table = wave_table(surface);
            let waves = waves_buffer(ctx, &table);
            let group = rgb_group(ctx, kernels, &uniform, &outputs, &waves);
            GpuRgb {
                ctx,
                kernels,
                params,
                uniform,
                world: gpu_world,
                group,
                waves,
                waves_len: table.len(),
                outputs,
                staging,
                pixels,
            }
        })
    }

    /// Replaces the world and the liquid's surface of the following renders (the next frame of
    /// a sloshing sequence) and its frame index (the noise key); the output buffers stay.
    pub fn set_world(
        &mut self,
        world: &World,
        surface: Option<&FreeSurface>,
        frame: u32,
    ) -> Result<(), GpuError> {
        self.world = GpuWorld::upload(self.ctx, world)?;
        self.params.environment = world.environment;
        self.params.light_count = world.lights.len() as u32;
        self.params.frame = frame;
        self.params.surface_z_m = surface.map_or(0.0, FreeSurface::mean_z);
        self.params.has_surface = surface.is_some() as u32;
        self.params.wave_samples = wave_samples(surface);
        let table = wave_table(surface);
        let ctx = self.ctx;
        ctx.checked(|| {
            if upload_waves(ctx, &mut self.waves, &mut self.waves_len, &table) {
                self.group =
                    rgb_group(ctx, self.kernels, &self.uniform, &self.outputs, &self.waves);
            }
        })
    }

    /// Renders the frame; `on_row` ticks once per finished row.
    pub fn render(&mut self, on_row: &(dyn Fn() + Sync)) -> Result<Frame, GpuError> {
        let ctx = self.ctx;
        let (w, h) = (self.params.camera.width, self.params.camera.height);
        let mut row = 0;
        while row < h {
            let rows = BAND_ROWS.min(h - row);
            self.params.row_offset = row;
            ctx.checked(|| {
                ctx.queue
                    .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
                let mut encoder = ctx
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("rgb") });
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("rgb"),
                        timestamp_writes: None,
                    });
                    pass.set_bind_group(WORLD_GROUP, &self.world.group, &[]);
                    pass.set_bind_group(FRAME_GROUP, &self.group, &[]);
                    pass.set_pipeline(&self.kernels.rgb_image);
                    let (gx, gy) = self.kernels.group.groups(w, rows);
                    pass.dispatch_workgroups(gx, gy, 1);
                }
                ctx.queue.submit([encoder.finish()]);
            })?;
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Wgpu(e.to_string()))?;
            for _ in 0..rows {
                on_row();
            }
            row += rows;
        }
        let bytes = self.pixels * 4;
        ctx.checked(|| {
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("read"),
                });
            for (i, b) in self.outputs.iter().enumerate() {
                encoder.copy_buffer_to_buffer(b, 0, &self.staging, i as u64 * bytes, bytes);
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        let view = read_back(ctx, &self.staging, None)?;
        let part = |i: u64| &view[(i * bytes) as usize..((i + 1) * bytes) as usize];
        let packed = bytemuck::pod_collect_to_vec::<u8, u32>(part(0));
        Ok(Frame {
            width: w,
            height: h,
            rgb: packed
                .iter()
                .map(|p| [*p as u8, (*p >> 8) as u8, (*p >> 16) as u8])
                .collect(),
            depth_gt: bytemuck::pod_collect_to_vec::<u8, f32>(part(1)),
            labels: bytemuck::pod_collect_to_vec::<u8, u32>(part(2))
                .into_iter()
                .map(|l| l as u8)
                .collect(),
        })
    }
}

/// The RGB kernel's frame group ([`RGB_FRAME`]).
fn rgb_group(
    ctx: &GpuContext,
    kernels: &Kernels,
    uniform: &wgpu::Buffer,
    outputs: &[wgpu::Buffer; 3],
    waves: &wgpu::Buffer,
) -> wgpu::BindGroup {
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(RGB_FRAME.label),
        layout: &kernels.rgb_layout,
        entries: &RGB_FRAME.entries(&[
            ("params", uniform),
            ("rgb_out", &outputs[0]),
            ("rgb_depth", &outputs[1]),
            ("rgb_label", &outputs[2]),
            ("waves", waves),
        ]),
    })
}
