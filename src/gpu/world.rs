//! The World on the GPU: its flat arrays uploaded once as storage buffers (the bind group
//! [`layout::WORLD`] of every tracing kernel), and the small wgpu helpers the passes share.

use super::device::{GpuContext, GpuError};
use super::kernels::TraceGroup;
use super::layout;
use crate::gpu_types::GpuLight;
use crate::trace::bvh::MAX_STACK;
use crate::world::World;
use wgpu::util::DeviceExt;

/// The uploaded world ([`layout::WORLD`]: triangles, tri_info, nodes, materials, media,
/// tri_normals, lights).
pub struct GpuWorld {
    /// The bind group, group [`layout::WORLD_GROUP`] of the tracing and RGB kernels.
    pub group: wgpu::BindGroup,
}

impl GpuWorld {
    /// Uploads `world`, refusing what the kernels cannot trace.
    pub fn upload(ctx: &GpuContext, world: &World) -> Result<GpuWorld, GpuError> {
        if world.triangles.is_empty() {
            return Err(GpuError::Limits(
                "the scene has no triangles to trace".into(),
            ));
        }
        if world.bvh_depth >= MAX_STACK {
            return Err(GpuError::Limits(format!(
                "the scene's BVH is {} levels deep; the GPU traversal stack holds {MAX_STACK}",
                world.bvh_depth
            )));
        }
        // Storage buffers cannot be empty: a world without lights binds one unused light.
        let lights = if world.lights.is_empty() {
            vec![GpuLight::default()]
        } else {
            world.lights.clone()
        };
        let arrays: [(&str, &[u8]); layout::WORLD.bindings.len()] = [
            ("triangles", bytemuck::cast_slice(&world.triangles)),
            ("tri_info", bytemuck::cast_slice(&world.tri_info)),
            ("nodes", bytemuck::cast_slice(&world.bvh.nodes)),
            ("materials", bytemuck::cast_slice(&world.materials)),
            ("media", bytemuck::cast_slice(&world.media)),
            ("tri_normals", bytemuck::cast_slice(&world.tri_normals)),
            ("lights", bytemuck::cast_slice(&lights)),
        ];
        for (name, bytes) in &arrays {
            check_size(ctx, name, bytes.len() as u64)?;
        }
        let world_layout = &ctx.kernels()?.world_layout;
        ctx.checked(|| {
            let buffers: Vec<(&str, wgpu::Buffer)> = arrays
                .iter()
                .map(|(name, bytes)| (*name, storage_buffer(ctx, name, bytes)))
                .collect();
            let named: Vec<(&str, &wgpu::Buffer)> =
                buffers.iter().map(|(name, b)| (*name, b)).collect();
            let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(layout::WORLD.label),
                layout: world_layout,
                entries: &layout::WORLD.entries(&named),
            });
            GpuWorld { group }
        })
    }
}

/// A read-only storage buffer holding `bytes`.
pub fn storage_buffer(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE,
        })
}

/// A uniform buffer holding `bytes`, rewritable per frame.
pub fn uniform_buffer(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        })
}

/// A kernel output of `bytes` bytes that can be copied out.
pub fn output_buffer(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

/// A host-readable buffer of `bytes` bytes.
pub fn staging_buffer(ctx: &GpuContext, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("staging"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Refuses a buffer larger than the adapter binds.
pub fn check_size(ctx: &GpuContext, what: &str, bytes: u64) -> Result<(), GpuError> {
    let cap = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    if bytes > cap {
        return Err(GpuError::Limits(format!(
            "the {what} buffer needs {bytes} bytes; the adapter binds at most {cap}"
        )));
    }
    Ok(())
}

/// Refuses a frame whose workgroup grid exceeds the adapter's dispatch limit.
pub fn check_dispatch(ctx: &GpuContext, width: u32, height: u32) -> Result<(), GpuError> {
    let (gx, gy) = TraceGroup::for_adapter(&ctx.info).groups(width, height);
    let groups = gx.max(gy);
    let max = ctx.limits.max_compute_workgroups_per_dimension;
    if groups > max {
        return Err(GpuError::Limits(format!(
            "a {width}x{height} frame needs {groups} workgroups per dimension; the adapter allows {max}"
        )));
    }
    Ok(())
}

/// Waits for submission `index` (the latest when `None`) and copies `staging` to the host.
pub fn read_back(
    ctx: &GpuContext,
    staging: &wgpu::Buffer,
    index: Option<wgpu::SubmissionIndex>,
) -> Result<Vec<u8>, GpuError> {
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::Wait {
            submission_index: index,
            timeout: None,
        })
        .map_err(|e| GpuError::Wgpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| GpuError::Wgpu(e.to_string()))?
        .map_err(|e| GpuError::Wgpu(e.to_string()))?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| GpuError::Wgpu(e.to_string()))?
        .to_vec();
    staging.unmap();
    Ok(bytes)
}
