//! An open GPU device: the adapter chosen, its device and queue, and the kernels compiled for it
//! once; [`GpuContext::checked`] turns wgpu's validation and memory errors into [`GpuError`]s.

use super::kernels::Kernels;

/// Why the GPU backend cannot run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter (or none matching `WGPU_ADAPTER_NAME`).
    #[error("no GPU adapter found{0}")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("the GPU adapter {adapter} refused a device: {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The frame or scene does not fit the adapter's limits.
    #[error("{0}")]
    Limits(String),
    /// wgpu reported an error while building or running a kernel.
    #[error("GPU error: {0}")]
    Wgpu(String),
}

/// An open GPU device and what it is.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (recorded in `meta.json`).
    pub info: wgpu::AdapterInfo,
    /// Limits the device was opened with (the adapter's own).
    pub limits: wgpu::Limits,
    kernels: std::sync::OnceLock<Kernels>,
}

impl GpuContext {
    /// Opens the preferred adapter. With `hardware_only`, software adapters (lavapipe,
    /// llvmpipe, WARP) do not count.
    pub fn open(hardware_only: bool) -> Result<GpuContext, GpuError> {
        pollster::block_on(Self::open_async(hardware_only))
    }

    async fn open_async(hardware_only: bool) -> Result<GpuContext, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if hardware_only && std::env::var_os("WGPU_BACKEND").is_none() {
            // Hardware compute runs on Vulkan, Metal or DX12; probing GL as well costs an EGL
            // start-up (and its complaints about a missing display) for nothing.
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
        let mut adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase());
        if let Some(name) = &wanted {
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(name.as_str()));
        }
        if hardware_only {
            adapters.retain(|a| a.get_info().device_type != wgpu::DeviceType::Cpu);
        }
        let rank = |t: wgpu::DeviceType| match t {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        // Vulkan first among equals: it is what the kernels are tested on.
        adapters.sort_by_key(|a| {
            let info = a.get_info();
            (
                rank(info.device_type),
                info.backend != wgpu::Backend::Vulkan,
            )
        });
        let Some(adapter) = adapters.into_iter().next() else {
            let mut why = String::new();
            if let Some(name) = wanted {
                why += &format!(" matching WGPU_ADAPTER_NAME={name:?}");
            }
            if let Ok(b) = std::env::var("WGPU_BACKEND") {
                why += &format!(" on WGPU_BACKEND={b:?}");
            }
            if hardware_only {
                why += " (software adapters are not used by --backend auto)";
            }
            return Err(GpuError::NoAdapter(why));
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("liquidsim"),
                required_features: wgpu::Features::empty(),
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| GpuError::Device {
                adapter: info.name.clone(),
                message: e.to_string(),
            })?;
        Ok(GpuContext {
            device,
            queue,
            info,
            limits,
            kernels: std::sync::OnceLock::new(),
        })
    }

    /// "name (backend, device type)", for notices and `meta.json`.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }

    /// The compiled kernels, built on first use and kept for the life of the context.
    pub fn kernels(&self) -> Result<&Kernels, GpuError> {
        if let Some(k) = self.kernels.get() {
            return Ok(k);
        }
        let built = self.checked(|| Kernels::build(&self.device, &self.info))?;
        Ok(self.kernels.get_or_init(|| built))
    }

    /// Runs `f` and turns any wgpu validation or memory error it raises into a [`GpuError`].
    pub fn checked<T>(&self, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let errors = [
            pollster::block_on(validation.pop()),
            pollster::block_on(oom.pop()),
        ];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(GpuError::Wgpu(e.to_string())),
            None => Ok(value),
        }
    }
}
