//! The GPU backend: `shaders/trim.wgsl` on wgpu. The context (device, pipeline, bind-group layout,
//! reusable buffers) is built once and reused for every chunk; getting the device is separate from the
//! work so tests can build their own. Failures come back as errors, never panics, so the sweep can
//! finish on the CPU path.

pub mod layout;

use crate::batch::{point_result, BladeMode, PointResult};
use crate::physics::{Loads, PointStatus, Solved};
use crate::sweep::backend::{Backend, Job};
use layout::{DesignGpu, PanelGpu, ParamsGpu, PointGpu, PointOutGpu};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The WGSL source of the trim kernel.
pub const TRIM_SHADER: &str = include_str!("../../shaders/trim.wgsl");
const WORKGROUP: u32 = 64;
/// Points per dispatch: bounded so one dispatch stays well inside driver watchdogs.
const MAX_POINTS_PER_DISPATCH: usize = 1 << 18;

/// A wgpu error as one line (its Display spans several).
fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// Host-side timings of the GPU work so far [s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpuTimings {
    /// Packing and writing inputs.
    pub upload_s: f64,
    /// From submit to completion of the compute dispatches.
    pub compute_s: f64,
    /// Copy to the staging buffer, map and unpack.
    pub readback_s: f64,
    /// Points solved.
    pub points: u64,
}

/// Describes the adapter.
#[derive(Clone, Debug, PartialEq)]
pub struct AdapterSummary {
    /// Adapter name.
    pub name: String,
    /// Driver and driver info.
    pub driver: String,
    /// wgpu backend (Vulkan, Gl, …).
    pub backend: String,
    /// Device type (DiscreteGpu, IntegratedGpu, Cpu, …).
    pub device_type: String,
    /// True for a software rasteriser (lavapipe, llvmpipe, SwiftShader): its timings are CPU timings.
    pub software: bool,
}

struct Buffers {
    capacity: [u64; 3],
    panels: wgpu::Buffer,
    designs: wgpu::Buffer,
    points: wgpu::Buffer,
    results: wgpu::Buffer,
    staging: wgpu::Buffer,
}

/// The wgpu device, pipeline and reusable buffers.
pub struct GpuContext {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    buffers: Mutex<Option<Buffers>>,
    lost: Arc<AtomicBool>,
    max_binding: u64,
    /// The adapter.
    pub adapter: AdapterSummary,
    timings: Mutex<GpuTimings>,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl GpuContext {
    /// Opens the best adapter (high performance preference; `WGPU_BACKEND` selects e.g. `gl`).
    pub fn new() -> Result<GpuContext, String> {
        // WGPU_BACKEND picks the backend when set; otherwise the primary APIs (Vulkan, Metal, DX12)
        // first and GL only if they have no adapter (probing GL's platforms prints noise on headless
        // Linux).
        let tries: Vec<Option<wgpu::Backends>> = if std::env::var_os("WGPU_BACKEND").is_some() {
            vec![None]
        } else {
            vec![
                Some(wgpu::Backends::VULKAN | wgpu::Backends::METAL | wgpu::Backends::DX12),
                Some(wgpu::Backends::GL),
            ]
        };
        let mut last = String::new();
        for backends in tries {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            if let Some(b) = backends {
                desc.backends = b;
            }
            let instance = wgpu::Instance::new(desc);
            let options = wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            };
            match pollster::block_on(instance.request_adapter(&options)) {
                Ok(adapter) => return Self::from_adapter(&adapter),
                Err(e) => last = one_line(e),
            }
        }
        Err(format!("no GPU adapter found ({last})"))
    }

    /// Builds the context on a given adapter.
    pub fn from_adapter(adapter: &wgpu::Adapter) -> Result<GpuContext, String> {
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("freepitch"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits {
                max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
                max_buffer_size: limits.max_buffer_size,
                ..wgpu::Limits::downlevel_defaults()
            },
            ..Default::default()
        }))
        .map_err(|e| format!("could not open the GPU device ({e})"))?;
        let lost = Arc::new(AtomicBool::new(false));
        let flag = lost.clone();
        device.set_device_lost_callback(move |_, _| flag.store(true, Ordering::SeqCst));
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("trim.wgsl"),
            source: wgpu::ShaderSource::Wgsl(TRIM_SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("trim"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("trim"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("trim"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!(
                "the trim shader failed to build on {}: {}",
                info.name,
                one_line(e)
            ));
        }
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<ParamsGpu>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let name_lc = info.name.to_lowercase();
        let software = info.device_type == wgpu::DeviceType::Cpu
            || ["llvmpipe", "lavapipe", "swiftshader", "softpipe"]
                .iter()
                .any(|s| name_lc.contains(s));
        Ok(GpuContext {
            device,
            queue,
            pipeline,
            layout,
            params,
            buffers: Mutex::new(None),
            lost,
            max_binding: limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size),
            adapter: AdapterSummary {
                name: info.name.clone(),
                driver: format!("{} {}", info.driver, info.driver_info)
                    .trim()
                    .to_string(),
                backend: format!("{:?}", info.backend),
                device_type: format!("{:?}", info.device_type),
                software,
            },
            timings: Mutex::new(GpuTimings::default()),
        })
    }

    /// Timings accumulated so far.
    pub fn timings(&self) -> GpuTimings {
        *self.timings.lock().expect("timings lock")
    }

    fn ensure_buffers(
        &self,
        need: [u64; 3],
        points: u64,
    ) -> std::sync::MutexGuard<'_, Option<Buffers>> {
        let mut guard = self.buffers.lock().expect("buffer lock");
        let fits = guard.as_ref().is_some_and(|b| {
            (0..3).all(|k| b.capacity[k] >= need[k]) && b.results.size() >= points * 32
        });
        if !fits {
            let grow = |n: u64| n.next_power_of_two().max(256);
            let cap = [grow(need[0]), grow(need[1]), grow(need[2])];
            let storage = |label, size| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage: wgpu::BufferUsages::STORAGE
                        | wgpu::BufferUsages::COPY_DST
                        | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                })
            };
            let out_size = grow(points * std::mem::size_of::<PointOutGpu>() as u64);
            *guard = Some(Buffers {
                capacity: cap,
                panels: storage("panels", cap[0]),
                designs: storage("designs", cap[1]),
                points: storage("points", cap[2]),
                results: storage("results", out_size),
                staging: self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("staging"),
                    size: out_size,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
            });
        }
        guard
    }

    /// Solves the jobs on the GPU; an error (device lost, out of memory, a limit) leaves nothing
    /// half-done: the caller can redo the jobs on the CPU.
    pub fn solve_jobs(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, String> {
        if self.lost.load(Ordering::SeqCst) {
            return Err("the GPU device was lost".into());
        }
        let t0 = Instant::now();
        let mut panels = Vec::new();
        let mut designs = Vec::with_capacity(jobs.len());
        let mut points = Vec::new();
        for (k, j) in jobs.iter().enumerate() {
            let (mode, dbeta_fixed, stop_min, stop_max) = match j.mode {
                BladeMode::Free { stop_min, stop_max } => (0, 0.0, stop_min, stop_max),
                BladeMode::Fixed { dbeta } => (1, dbeta, 0.0, 0.0),
            };
            designs.push(DesignGpu {
                rho: j.fluid.rho as f32,
                mu: j.fluid.mu as f32,
                speed_of_sound: j.fluid.speed_of_sound as f32,
                blades: j.blade.blades as f32,
                tip_radius: j.blade.tip_radius as f32,
                omega: (j.rpm * std::f64::consts::PI / 30.0) as f32,
                stop_min: stop_min as f32,
                stop_max: stop_max as f32,
                dbeta_fixed: dbeta_fixed as f32,
                mode,
                panel_offset: panels.len() as u32,
                n_panels: j.blade.panels.len() as u32,
            });
            for (p, a) in j.blade.panels.iter().zip(&j.blade.airfoils) {
                let Some(a) = a.linear() else {
                    return Err("the GPU kernel has no tabulated polars yet".into());
                };
                panels.push(PanelGpu {
                    r: p.r as f32,
                    dr: p.dr as f32,
                    chord: p.chord as f32,
                    beta: p.beta as f32,
                    arm: p.arm as f32,
                    cl0: a.cl0 as f32,
                    cla: a.cla as f32,
                    clmin: a.clmin as f32,
                    clmax: a.clmax as f32,
                    cd0: a.cd0 as f32,
                    cd2u: a.cd2u as f32,
                    cd2l: a.cd2l as f32,
                    clcd0: a.clcd0 as f32,
                    reref: a.reref as f32,
                    reexp: a.reexp as f32,
                    cm0: a.cm0 as f32,
                });
            }
            points.extend(j.speeds.iter().map(|&v| PointGpu {
                design: k as u32,
                v: v as f32,
            }));
        }
        if points.is_empty() {
            return Ok(jobs.iter().map(|_| Vec::new()).collect());
        }
        let bytes = [
            std::mem::size_of_val(panels.as_slice()) as u64,
            std::mem::size_of_val(designs.as_slice()) as u64,
            std::mem::size_of_val(points.as_slice()) as u64,
        ];
        let out_bytes = (points.len() * std::mem::size_of::<PointOutGpu>()) as u64;
        if bytes
            .iter()
            .chain([&out_bytes])
            .any(|&b| b > self.max_binding)
        {
            // Split the jobs so every buffer fits the adapter's storage-binding limit.
            if jobs.len() < 2 {
                return Err(format!(
                    "one job needs {out_bytes} bytes, over the adapter's {} byte storage binding",
                    self.max_binding
                ));
            }
            let (a, b) = jobs.split_at(jobs.len() / 2);
            let mut out = self.solve_jobs(a)?;
            out.extend(self.solve_jobs(b)?);
            return Ok(out);
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let scope_v = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let guard = self.ensure_buffers(bytes, points.len() as u64);
        let buf = guard.as_ref().expect("buffers made");
        self.queue
            .write_buffer(&buf.panels, 0, bytemuck::cast_slice(&panels));
        self.queue
            .write_buffer(&buf.designs, 0, bytemuck::cast_slice(&designs));
        self.queue
            .write_buffer(&buf.points, 0, bytemuck::cast_slice(&points));
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("trim"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: buf.panels.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: buf.designs.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: buf.points.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: buf.results.as_entire_binding(),
                },
            ],
        });
        let t_upload = t0.elapsed().as_secs_f64();
        // Dispatches of at most MAX_POINTS_PER_DISPATCH points; the host packs and queues the next
        // while the GPU runs the previous (wgpu's single queue runs copies and compute in order).
        let t1 = Instant::now();
        let mut offset = 0usize;
        while offset < points.len() {
            let n = (points.len() - offset).min(MAX_POINTS_PER_DISPATCH);
            let groups = (n as u32).div_ceil(WORKGROUP);
            let (gx, gy) = if groups <= 65_535 {
                (groups, 1)
            } else {
                (65_535, groups.div_ceil(65_535))
            };
            let params = ParamsGpu {
                n_points: n as u32,
                row_stride: gx * WORKGROUP,
                point_offset: offset as u32,
                _pad: 0,
            };
            self.queue
                .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
            let mut enc = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("trim"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("trim"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            self.queue.submit([enc.finish()]);
            offset += n;
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("GPU compute failed: {e}"))?;
        let t_compute = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(&buf.results, 0, &buf.staging, 0, out_bytes);
        self.queue.submit([enc.finish()]);
        let mapped: Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>> =
            Arc::new(Mutex::new(None));
        let m2 = mapped.clone();
        buf.staging
            .map_async(wgpu::MapMode::Read, 0..out_bytes, move |r| {
                *m2.lock().expect("map flag") = Some(r);
            });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("GPU readback failed: {e}"))?;
        if let Some(e) = pollster::block_on(scope_v.pop()) {
            return Err(format!("GPU validation error: {}", one_line(e)));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!("GPU out of memory: {}", one_line(e)));
        }
        match mapped.lock().expect("map flag").take() {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(format!("GPU readback failed: {e}")),
            None => return Err("GPU readback did not complete".into()),
        }
        if self.lost.load(Ordering::SeqCst) {
            return Err("the GPU device was lost".into());
        }
        let raw: Vec<PointOutGpu> = {
            let view = buf
                .staging
                .get_mapped_range(0..out_bytes)
                .map_err(|e| format!("GPU readback failed: {e}"))?;
            bytemuck::cast_slice(&view).to_vec()
        };
        buf.staging.unmap();
        drop(guard);
        let mut out = Vec::with_capacity(jobs.len());
        let mut k = 0;
        for j in jobs {
            let mut pts = Vec::with_capacity(j.speeds.len());
            for &v in &j.speeds {
                let r = raw[k];
                k += 1;
                let status = match r.status {
                    0 => PointStatus::Ok,
                    1 => PointStatus::StopMin,
                    2 => PointStatus::StopMax,
                    3 => PointStatus::ReversedFlow,
                    _ => PointStatus::NotConverged,
                };
                let solved = Solved {
                    dbeta: r.dbeta as f64,
                    loads: Loads {
                        thrust: r.thrust as f64,
                        torque: r.torque as f64,
                        moment: r.moment as f64,
                        dmoment_ddbeta: r.dmoment as f64,
                        reversed_sections: r.reversed,
                        ..Loads::default()
                    },
                    status,
                    evaluations: r.evaluations,
                };
                pts.push(point_result(
                    &solved,
                    &j.fluid,
                    j.rpm,
                    v,
                    j.blade.tip_radius,
                ));
            }
            out.push(pts);
        }
        let mut t = self.timings.lock().expect("timings lock");
        t.upload_s += t_upload;
        t.compute_s += t_compute;
        t.readback_s += t2.elapsed().as_secs_f64();
        t.points += points.len() as u64;
        Ok(out)
    }
}

/// The GPU backend over a [`GpuContext`].
pub struct GpuBackend {
    /// The context, built once.
    pub context: GpuContext,
}

impl Backend for GpuBackend {
    fn describe(&self) -> String {
        let a = &self.context.adapter;
        format!(
            "gpu ({}, {} {}{})",
            a.name,
            a.backend,
            a.device_type,
            if a.software {
                ", software rasteriser: timings are CPU timings"
            } else {
                ""
            }
        )
    }

    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, String> {
        self.context.solve_jobs(jobs)
    }

    fn preferred_chunk_designs(&self) -> Option<usize> {
        Some(4096)
    }

    fn gpu(&self) -> Option<&GpuContext> {
        Some(&self.context)
    }
}

/// Which backend a run asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The CPU path.
    Cpu,
    /// The GPU path; an error if no adapter.
    Gpu,
    /// A real GPU when there is one; between a software adapter and the CPU, the faster on a
    /// calibration sample; the CPU path when there is no adapter.
    Auto,
}

/// Picks the backend; returns it with a one-line explanation of the choice.
pub fn choose_backend(
    choice: BackendChoice,
    calibration: &[Job],
) -> Result<(Box<dyn Backend>, String), String> {
    use crate::sweep::backend::CpuBackend;
    match choice {
        BackendChoice::Cpu => Ok((Box::new(CpuBackend), "backend cpu".into())),
        BackendChoice::Gpu => {
            let context = GpuContext::new()?;
            let b = GpuBackend { context };
            let note = format!("backend {}", b.describe());
            Ok((Box::new(b), note))
        }
        BackendChoice::Auto => {
            let context = match GpuContext::new() {
                Ok(c) => c,
                Err(e) => {
                    return Ok((
                        Box::new(CpuBackend),
                        format!("backend auto: {e}; using the CPU path"),
                    ))
                }
            };
            let gpu = GpuBackend { context };
            if !gpu.context.adapter.software {
                let note = format!("backend auto: {}", gpu.describe());
                return Ok((Box::new(gpu), note));
            }
            // A software rasteriser runs on the same CPU: measure which path is faster here.
            let time = |b: &dyn Backend| -> Option<f64> {
                let t = Instant::now();
                b.solve(calibration).ok()?;
                Some(t.elapsed().as_secs_f64())
            };
            let cpu_s = time(&CpuBackend).unwrap_or(f64::INFINITY);
            match time(&gpu) {
                Some(gpu_s) if gpu_s < cpu_s => {
                    let note = format!(
                        "backend auto: software adapter {} took {gpu_s:.3} s vs the CPU path's {cpu_s:.3} s on a calibration sample: using it",
                        gpu.context.adapter.name
                    );
                    Ok((Box::new(gpu), note))
                }
                gpu_s => Ok((
                    Box::new(CpuBackend),
                    format!(
                        "backend auto: only a software adapter ({}); the CPU path was faster on a calibration sample ({cpu_s:.3} s vs {}): using the CPU path",
                        gpu.context.adapter.name,
                        gpu_s.map_or("failed".to_string(), |s| format!("{s:.3} s"))
                    ),
                )),
            }
        }
    }
}
