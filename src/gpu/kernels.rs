//! The compiled kernels of a device: shader modules, bind-group layouts and pipelines, built once
//! per `GpuContext` and shared by every scene rendered on it (a dataset renders thousands of
//! scenes; compiling the WGSL for each would cost more than the frames). The layouts come from
//! the table of [`super::layout`], the sources from [`super::shaders`].

use super::layout::{BindGroup, GROUP_SIDE, MATCH, RGB_FRAME, SENSOR_FRAME, WORLD};
use super::shaders;

/// Layouts and pipelines of every pass.
pub struct Kernels {
    /// The tracing kernels' group of the World's arrays ([`WORLD`]).
    pub world_layout: wgpu::BindGroupLayout,
    /// The sensor kernels' frame group ([`SENSOR_FRAME`]).
    pub frame_layout: wgpu::BindGroupLayout,
    /// The block matcher's group ([`MATCH`]).
    pub match_layout: wgpu::BindGroupLayout,
    /// The RGB kernel's frame group ([`RGB_FRAME`]).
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

impl Kernels {
    /// Compiles everything on `device` of the adapter `info` (call through
    /// `GpuContext::kernels`, which turns wgpu's errors into `GpuError`s).
    pub fn build(device: &wgpu::Device, info: &wgpu::AdapterInfo) -> Kernels {
        let layout = |group: &BindGroup| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(group.label),
                entries: &group.layout_entries(),
            })
        };
        let world_layout = layout(&WORLD);
        let frame_layout = layout(&SENSOR_FRAME);
        let match_layout = layout(&MATCH);
        let rgb_layout = layout(&RGB_FRAME);
        // Group g at index g, as gpu::layout::{TRACING,MATCHING,RGB}_GROUPS.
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
        let tracing = module(device, "sensor.wgsl", shaders::sensor_module());
        let matching = module(device, "block_match.wgsl", shaders::block_match_module());
        let rgb_module = module(device, "rgb.wgsl", shaders::rgb_module());
        let group = TraceGroup::for_adapter(info);
        let trace = |entry: &str| group.pipeline(device, &tracing_layout, &tracing, entry);
        let matcher = |entry: &str| pipeline(device, &matching_layout, &matching, entry, &[]);
        Kernels {
            ir_image: trace("ir_image"),
            ideal_depth: trace("ideal_depth"),
            ground_truth: trace("ground_truth"),
            image_stats: matcher("image_stats"),
            reference_stats: matcher("reference_stats"),
            back_match: matcher("back_match"),
            pick_depth: matcher("pick_depth"),
            rgb_image: group.pipeline(device, &rgb_pipeline_layout, &rgb_module, "rgb_image"),
            world_layout,
            frame_layout,
            match_layout,
            rgb_layout,
            group,
        }
    }
}

/// A shader module from WGSL source.
fn module(device: &wgpu::Device, label: &str, source: String) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// A compute pipeline for `entry` of `module` with the override `constants`.
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        cache: None,
    })
}

/// The workgroup shape of the tracing kernels (the overrides `TRACE_GROUP_X/Y`,
/// [`shaders::TRACE_GROUP_OVERRIDES`]).
///
/// [`GROUP_SIDE`]² on real GPUs. On software adapters one invocation per workgroup: Mesa 22.3's
/// llvmpipe (lavapipe, GL llvmpipe) runs the invocations of a workgroup as SIMD lanes and
/// corrupts the dynamically indexed traversal stack when their rays diverge, which showed up as
/// whole 8x8 blocks of wrong shadow rays in `tests/it/gpu_equivalence.rs`; with one lane the kernels
/// agree with the CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceGroup {
    /// Threads along x.
    pub x: u32,
    /// Threads along y.
    pub y: u32,
}

impl TraceGroup {
    /// The shape for the adapter `info`.
    pub fn for_adapter(info: &wgpu::AdapterInfo) -> TraceGroup {
        if info.device_type == wgpu::DeviceType::Cpu {
            TraceGroup { x: 1, y: 1 }
        } else {
            TraceGroup {
                x: GROUP_SIDE,
                y: GROUP_SIDE,
            }
        }
    }

    /// Workgroups covering `width × height` pixels.
    pub fn groups(&self, width: u32, height: u32) -> (u32, u32) {
        (width.div_ceil(self.x), height.div_ceil(self.y))
    }

    /// A tracing pipeline for `entry` of `module` with this shape.
    fn pipeline(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        module: &wgpu::ShaderModule,
        entry: &str,
    ) -> wgpu::ComputePipeline {
        let [x, y] = shaders::TRACE_GROUP_OVERRIDES;
        pipeline(
            device,
            layout,
            module,
            entry,
            &[(x, self.x as f64), (y, self.y as f64)],
        )
    }
}
