//! The compiled kernels of a device: shader modules, bind-group layouts and pipelines, built once
//! per [`GpuContext`] and shared by every scene rendered on it (a dataset renders thousands of
//! scenes; compiling the WGSL for each would cost more than the frames).

use super::shaders;
use super::world::{module, pipeline, storage_entry, uniform_entry, TraceGroup};
use super::GpuContext;

/// Layouts and pipelines of every pass.
pub struct Kernels {
    /// Group 0 of the tracing kernels: the world's seven arrays.
    pub world_layout: wgpu::BindGroupLayout,
    /// Group 1 of the sensor kernels: params, pattern, IR, depth, ground-truth depth, labels and
    /// the sloshing surface's table.
    pub frame_layout: wgpu::BindGroupLayout,
    /// Group 0 of the block matcher: params, image, reference, statistics, back shifts, depth.
    pub match_layout: wgpu::BindGroupLayout,
    /// Group 1 of the RGB kernel: params, colour, depth, labels and the sloshing surface's table.
    pub rgb_layout: wgpu::BindGroupLayout,
    /// Workgroup shape of the tracing kernels on this adapter.
    pub group: TraceGroup,
    /// `sensor.wgsl` entry points.
    pub ir_image: wgpu::ComputePipeline,
    /// See `ir_image`.
    pub ideal_depth: wgpu::ComputePipeline,
    /// See `ir_image`.
    pub ground_truth: wgpu::ComputePipeline,
    /// `block_match.wgsl` entry points.
    pub image_stats: wgpu::ComputePipeline,
    /// See `image_stats`.
    pub reference_stats: wgpu::ComputePipeline,
    /// See `image_stats`.
    pub back_match: wgpu::ComputePipeline,
    /// See `image_stats`.
    pub pick_depth: wgpu::ComputePipeline,
    /// `rgb.wgsl`'s kernel.
    pub rgb_image: wgpu::ComputePipeline,
}

/// Bindings of the world group (`shaders/trace.wgsl`, `shaders/rgb.wgsl`).
pub const WORLD_BINDINGS: u32 = 7;

impl Kernels {
    /// Compiles everything for `ctx` (call through [`GpuContext::kernels`]).
    pub(super) fn build(ctx: &GpuContext) -> Kernels {
        let device = &ctx.device;
        let layout = |label: &str, entries: Vec<wgpu::BindGroupLayoutEntry>| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            })
        };
        let world_layout = layout(
            "world",
            (0..WORLD_BINDINGS)
                .map(|i| storage_entry(i, true))
                .collect(),
        );
        let mut frame = vec![uniform_entry(0), storage_entry(1, true)];
        frame.extend((2..6).map(|i| storage_entry(i, false)));
        frame.push(storage_entry(6, true));
        let frame_layout = layout("frame", frame);
        let mut matching = vec![
            uniform_entry(0),
            storage_entry(1, true),
            storage_entry(2, true),
        ];
        matching.extend((3..7).map(|i| storage_entry(i, false)));
        let match_layout = layout("match", matching);
        let mut rgb = vec![uniform_entry(0)];
        rgb.extend((1..4).map(|i| storage_entry(i, false)));
        rgb.push(storage_entry(4, true));
        let rgb_layout = layout("rgb", rgb);
        let pipeline_layout = |label: &str, groups: &[&wgpu::BindGroupLayout]| {
            let groups: Vec<Option<&wgpu::BindGroupLayout>> =
                groups.iter().map(|g| Some(*g)).collect();
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &groups,
                immediate_size: 0,
            })
        };
        let tracing_layout = pipeline_layout("sensor", &[&world_layout, &frame_layout]);
        let matching_layout = pipeline_layout("block_match", &[&match_layout]);
        let rgb_pipeline_layout = pipeline_layout("rgb", &[&world_layout, &rgb_layout]);
        let tracing = module(ctx, "sensor.wgsl", shaders::sensor_module());
        let matching = module(ctx, "block_match.wgsl", shaders::block_match_module());
        let rgb_module = module(ctx, "rgb.wgsl", shaders::rgb_module());
        let group = TraceGroup::for_adapter(ctx);
        let trace = |entry: &str| group.pipeline(ctx, &tracing_layout, &tracing, entry);
        let matcher = |entry: &str| pipeline(ctx, &matching_layout, &matching, entry);
        Kernels {
            ir_image: trace("ir_image"),
            ideal_depth: trace("ideal_depth"),
            ground_truth: trace("ground_truth"),
            image_stats: matcher("image_stats"),
            reference_stats: matcher("reference_stats"),
            back_match: matcher("back_match"),
            pick_depth: matcher("pick_depth"),
            rgb_image: group.pipeline(ctx, &rgb_pipeline_layout, &rgb_module, "rgb_image"),
            world_layout,
            frame_layout,
            match_layout,
            rgb_layout,
            group,
        }
    }
}
