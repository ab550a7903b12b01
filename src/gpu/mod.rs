//! The GPU backend: `shaders/trim.wgsl` on wgpu. The context (device, pipeline, bind-group layout,
//! reusable buffers) is built once and reused for every chunk; getting the device is separate from the
//! work so tests can build their own. Failures come back as errors, never panics, so the sweep can
//! finish on the CPU path.

pub mod layout;

use crate::batch::backend::{Backend, BackendError, GpuAdapter, Job};
use crate::batch::{point_result, rotor_speeds, Hold, PointResult};
use crate::physics::{Airfoil, InertialMoments, Loads, PointStatus, Polar, SectionModel, Solved};
use bytemuck::Zeroable;
use layout::{
    DesignGpu, PanelGpu, ParamsGpu, PointGpu, PointOutGpu, KIND_LINEAR, KIND_LINEAR_RE, KIND_TABLE,
    MODE_FIXED, MODE_FREE,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The WGSL source of the trim kernel.
pub const TRIM_SHADER: &str = include_str!("../../shaders/trim.wgsl");
/// The tag of the kernel's lines that call the tabulated model.
const TABLE_LINE_TAG: &str = "// tables";

/// The kernel's source: whole (`tables`), or without the lines that call the tabulated model, so a
/// linear-only pipeline does not compile the table code (lavapipe takes tens of seconds over it).
pub fn shader_source(tables: bool) -> String {
    if tables {
        return TRIM_SHADER.to_string();
    }
    TRIM_SHADER
        .lines()
        .filter(|l| !l.trim_end().ends_with(TABLE_LINE_TAG))
        .flat_map(|l| [l, "\n"])
        .collect()
}
const WORKGROUP: u32 = 64;
/// Points per dispatch: bounded so one dispatch stays well inside driver watchdogs.
const MAX_POINTS_PER_DISPATCH: usize = 1 << 18;
/// Storage buffers the kernel binds (panels, designs, points, results, tables): one over WebGPU's
/// downlevel minimum of 4, inside every desktop and mobile driver's limit.
const STORAGE_BUFFERS: u32 = 5;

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

/// Storage buffers sized by the inputs: panels, designs, points, tables.
const INPUTS: usize = 4;

struct Buffers {
    capacity: [u64; INPUTS],
    panels: wgpu::Buffer,
    designs: wgpu::Buffer,
    points: wgpu::Buffer,
    tables: wgpu::Buffer,
    results: wgpu::Buffer,
    staging: wgpu::Buffer,
}

/// The wgpu device, pipelines and reusable buffers.
pub struct GpuContext {
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// The kernel without the tabulated model.
    pipeline: wgpu::ComputePipeline,
    /// The whole kernel, built on the first dispatch with tables (an error is kept and returned).
    table_pipeline: std::sync::OnceLock<Result<wgpu::ComputePipeline, String>>,
    pipeline_layout: wgpu::PipelineLayout,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    buffers: Mutex<Option<Buffers>>,
    lost: Arc<AtomicBool>,
    max_binding: u64,
    /// The adapter.
    pub adapter: AdapterSummary,
    timings: Mutex<GpuTimings>,
}

/// Compiles the kernel (with or without the tabulated model) into a compute pipeline.
fn build_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    tables: bool,
) -> Result<wgpu::ComputePipeline, String> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("trim.wgsl"),
        source: wgpu::ShaderSource::Wgsl(shader_source(tables).into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(if tables { "trim (tables)" } else { "trim" }),
        layout: Some(layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    match pollster::block_on(scope.pop()) {
        Some(e) => Err(one_line(e)),
        None => Ok(pipeline),
    }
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

/// An adapter found and described but not opened: finding one (the Vulkan loader and its drivers)
/// takes a fraction of a second, opening it (the device, the kernel's compile) seconds on a software
/// rasteriser, so `--backend auto` looks before it opens.
pub struct FoundAdapter {
    adapter: wgpu::Adapter,
    /// What it is.
    pub summary: AdapterSummary,
}

/// Finds the best adapter (high performance preference; `WGPU_BACKEND` selects e.g. `gl`).
pub fn find_adapter() -> Result<FoundAdapter, String> {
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
            Ok(adapter) => {
                let summary = summarize(&adapter.get_info());
                return Ok(FoundAdapter { adapter, summary });
            }
            Err(e) => last = one_line(e),
        }
    }
    Err(format!("no GPU adapter found ({last})"))
}

/// The adapter's description; `software` for a rasteriser that runs on the CPU.
fn summarize(info: &wgpu::AdapterInfo) -> AdapterSummary {
    let name_lc = info.name.to_lowercase();
    let software = info.device_type == wgpu::DeviceType::Cpu
        || ["llvmpipe", "lavapipe", "swiftshader", "softpipe"]
            .iter()
            .any(|s| name_lc.contains(s));
    AdapterSummary {
        name: info.name.clone(),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_string(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        software,
    }
}

impl GpuContext {
    /// Opens the best adapter ([`find_adapter`]).
    pub fn new() -> Result<GpuContext, String> {
        Self::from_adapter(&find_adapter()?.adapter)
    }

    /// Builds the context on a given adapter.
    pub fn from_adapter(adapter: &wgpu::Adapter) -> Result<GpuContext, String> {
        let info = adapter.get_info();
        let limits = adapter.limits();
        if limits.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS {
            return Err(format!(
                "{} allows {} storage buffers per shader stage; the trim kernel needs {STORAGE_BUFFERS}",
                info.name, limits.max_storage_buffers_per_shader_stage
            ));
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("freepitch"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits {
                max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
                max_buffer_size: limits.max_buffer_size,
                max_storage_buffers_per_shader_stage: STORAGE_BUFFERS,
                ..wgpu::Limits::downlevel_defaults()
            },
            ..Default::default()
        }))
        .map_err(|e| format!("could not open the GPU device ({e})"))?;
        let lost = Arc::new(AtomicBool::new(false));
        let flag = lost.clone();
        device.set_device_lost_callback(move |_, _| flag.store(true, Ordering::SeqCst));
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
                storage_entry(5, true),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("trim"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = build_pipeline(&device, &pipeline_layout, false)
            .map_err(|e| format!("the trim shader failed to build on {}: {e}", info.name))?;
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("params"),
            size: std::mem::size_of::<ParamsGpu>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(GpuContext {
            device,
            queue,
            pipeline,
            table_pipeline: std::sync::OnceLock::new(),
            pipeline_layout,
            layout,
            params,
            buffers: Mutex::new(None),
            lost,
            max_binding: limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size),
            adapter: summarize(&info),
            timings: Mutex::new(GpuTimings::default()),
        })
    }

    /// The pipeline for a dispatch: the whole kernel if it has tables (built on first use).
    fn pipeline_for(&self, tables: bool) -> Result<&wgpu::ComputePipeline, String> {
        if !tables {
            return Ok(&self.pipeline);
        }
        self.table_pipeline
            .get_or_init(|| {
                build_pipeline(&self.device, &self.pipeline_layout, true).map_err(|e| {
                    format!(
                        "the trim shader with tables failed to build on {}: {e}",
                        self.adapter.name
                    )
                })
            })
            .as_ref()
            .map_err(|e| e.clone())
    }

    /// Timings accumulated so far.
    pub fn timings(&self) -> GpuTimings {
        *self.timings.lock().expect("timings lock")
    }

    fn ensure_buffers(
        &self,
        need: [u64; INPUTS],
        points: u64,
    ) -> std::sync::MutexGuard<'_, Option<Buffers>> {
        let mut guard = self.buffers.lock().expect("buffer lock");
        let fits = guard.as_ref().is_some_and(|b| {
            (0..INPUTS).all(|k| b.capacity[k] >= need[k]) && b.results.size() >= points * 32
        });
        if !fits {
            let grow = |n: u64| n.next_power_of_two().max(256);
            let cap = need.map(grow);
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
                tables: storage("tables", cap[3]),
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
    /// half-done: the caller can redo the jobs on the CPU. Pack, split to the binding limit,
    /// upload, dispatch, read back, decode.
    pub fn solve_jobs(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError> {
        if self.lost.load(Ordering::SeqCst) {
            return Err(BackendError::DeviceLost);
        }
        let t0 = Instant::now();
        let mut packed = pack(jobs)?;
        if packed.points.is_empty() {
            return Ok(jobs.iter().map(|_| Vec::new()).collect());
        }
        // A binding may not be empty: a dispatch without tables binds one zero.
        let has_tables = !packed.polars.tables.is_empty();
        if !has_tables {
            packed.polars.tables.push([0.0; 4]);
        }
        let (panels, designs, points) = (&packed.panels, &packed.designs, &packed.points);
        let tables = &packed.polars.tables;
        let bytes = [
            std::mem::size_of_val(panels.as_slice()) as u64,
            std::mem::size_of_val(designs.as_slice()) as u64,
            std::mem::size_of_val(points.as_slice()) as u64,
            std::mem::size_of_val(tables.as_slice()) as u64,
        ];
        let out_bytes = (points.len() * std::mem::size_of::<PointOutGpu>()) as u64;
        let largest = bytes.iter().chain([&out_bytes]).copied().max().unwrap_or(0);
        if largest > self.max_binding {
            // Split the jobs so every buffer fits the adapter's storage-binding limit.
            if jobs.len() < 2 {
                return Err(BackendError::OverLimit(format!(
                    "one job needs a {largest} byte buffer (its polars' tables: {} bytes), over the adapter's {} byte storage binding",
                    bytes[3], self.max_binding
                )));
            }
            let (a, b) = jobs.split_at(jobs.len() / 2);
            let mut out = self.solve_jobs(a)?;
            out.extend(self.solve_jobs(b)?);
            return Ok(out);
        }
        let pipeline = self
            .pipeline_for(has_tables)
            .map_err(BackendError::Unavailable)?;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let scope_v = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let guard = self.ensure_buffers(bytes, points.len() as u64);
        let buf = guard.as_ref().expect("buffers made");
        self.queue
            .write_buffer(&buf.panels, 0, bytemuck::cast_slice(panels));
        self.queue
            .write_buffer(&buf.designs, 0, bytemuck::cast_slice(designs));
        self.queue
            .write_buffer(&buf.points, 0, bytemuck::cast_slice(points));
        self.queue
            .write_buffer(&buf.tables, 0, bytemuck::cast_slice(tables));
        let bind = self.bind_group(buf);
        let t_upload = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        self.dispatch(pipeline, &bind, jobs, points.len(), has_tables)?;
        let t_compute = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let raw = self.read_back(buf, out_bytes, scope, scope_v)?;
        drop(guard);
        let out = decode(jobs, &raw);
        let mut t = self.timings.lock().expect("timings lock");
        t.upload_s += t_upload;
        t.compute_s += t_compute;
        t.readback_s += t2.elapsed().as_secs_f64();
        t.points += points.len() as u64;
        Ok(out)
    }

    /// The bind group of a dispatch: the parameters and the five storage buffers.
    fn bind_group(&self, buf: &Buffers) -> wgpu::BindGroup {
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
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
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: buf.tables.as_entire_binding(),
                },
            ],
        })
    }

    /// Queues the dispatches and waits for them: at most MAX_POINTS_PER_DISPATCH points each; the
    /// host packs and queues the next while the GPU runs the previous (wgpu's single queue runs
    /// copies and compute in order). With tables, one dispatch per J, one invocation per design,
    /// each trim starting from the design's previous points as the CPU path does (a table's moment
    /// curve can hold several stable trims: the one continuous in J is taken). A loop over J inside
    /// the kernel would run into lavapipe's cap on an invocation's loop iterations.
    fn dispatch(
        &self,
        pipeline: &wgpu::ComputePipeline,
        bind: &wgpu::BindGroup,
        jobs: &[Job],
        n_points: usize,
        has_tables: bool,
    ) -> Result<(), BackendError> {
        let per_design = has_tables;
        let (items, steps) = if per_design {
            let longest = jobs.iter().map(|j| j.points.len()).max().unwrap_or(0);
            (jobs.len(), longest)
        } else {
            (n_points, 1)
        };
        let mut dispatches = Vec::new();
        for j_index in 0..steps {
            let mut offset = 0usize;
            while offset < items {
                let n = (items - offset).min(MAX_POINTS_PER_DISPATCH);
                dispatches.push((j_index, offset, n));
                offset += n;
            }
        }
        for (j_index, offset, n) in dispatches {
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
                per_design: u32::from(per_design),
                j_index: j_index as u32,
                _pad0: 0,
                _pad1: 0,
                _pad2: 0,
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
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            self.queue.submit([enc.finish()]);
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| BackendError::Failed(format!("GPU compute failed: {e}")))?;
        Ok(())
    }

    /// Copies the results to the staging buffer, maps and unpacks them, after checking the error
    /// scopes and the device.
    fn read_back(
        &self,
        buf: &Buffers,
        out_bytes: u64,
        scope: wgpu::ErrorScopeGuard,
        scope_v: wgpu::ErrorScopeGuard,
    ) -> Result<Vec<PointOutGpu>, BackendError> {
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
            .map_err(|e| BackendError::Failed(format!("GPU readback failed: {e}")))?;
        if let Some(e) = pollster::block_on(scope_v.pop()) {
            let msg = format!("GPU validation error: {}", one_line(e));
            return Err(BackendError::Failed(msg));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(BackendError::OutOfMemory(one_line(e)));
        }
        match mapped.lock().expect("map flag").take() {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(BackendError::Failed(format!("GPU readback failed: {e}"))),
            None => return Err(BackendError::Failed("GPU readback did not complete".into())),
        }
        if self.lost.load(Ordering::SeqCst) {
            return Err(BackendError::DeviceLost);
        }
        let raw: Vec<PointOutGpu> = {
            let view = buf
                .staging
                .get_mapped_range(0..out_bytes)
                .map_err(|e| BackendError::Failed(format!("GPU readback failed: {e}")))?;
            bytemuck::cast_slice(&view).to_vec()
        };
        buf.staging.unmap();
        Ok(raw)
    }
}

/// The jobs as the kernel's structs: panels, designs, points, and the polars' tables.
struct Packed {
    panels: Vec<PanelGpu>,
    designs: Vec<DesignGpu>,
    points: Vec<PointGpu>,
    polars: PolarPack,
}

/// Packs the jobs: each job's design record, its panels (polars packed once), its points.
fn pack(jobs: &[Job]) -> Result<Packed, BackendError> {
    let mut panels = Vec::new();
    let mut designs = Vec::with_capacity(jobs.len());
    let mut points = Vec::new();
    let mut polars = PolarPack::default();
    for (k, j) in jobs.iter().enumerate() {
        designs.push(design_gpu(j, panels.len(), points.len()));
        let mass = j.blade.mass.as_deref();
        for (i, (p, a)) in j.blade.panels.iter().zip(&j.blade.airfoils).enumerate() {
            let mut g = panel_gpu(p, a, &mut polars)?;
            // The panel's CTM term (docs/physics.md §4b): I_xixi - I_zetazeta.
            g.inertia_diff =
                mass.map_or(0.0, |m| m.panels[i].i_chordwise - m.panels[i].i_thickness) as f32;
            panels.push(g);
        }
        points.extend(j.points.iter().map(|at| PointGpu {
            design: k as u32,
            v: at.v as f32,
        }));
    }
    Ok(Packed {
        panels,
        designs,
        points,
        polars,
    })
}

/// A job's design record: air, rotor, how the blade is held, where its panels and points are.
fn design_gpu(j: &Job, panel_offset: usize, point_offset: usize) -> DesignGpu {
    let (mode, dbeta_fixed, stop_min, stop_max) = match j.hold {
        Hold::Free { stop_min, stop_max } => (MODE_FREE, 0.0, stop_min, stop_max),
        Hold::Fixed { dbeta } => (MODE_FIXED, dbeta, 0.0, 0.0),
    };
    let omega = rotor_speeds(j.rpm, j.blade.tip_radius).0;
    let mass = j.blade.mass.as_deref();
    let cw = mass.and_then(|m| m.counterweight);
    DesignGpu {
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
        panel_offset: panel_offset as u32,
        n_panels: j.blade.panels.len() as u32,
        point_offset: point_offset as u32,
        n_points: j.points.len() as u32,
        counterweight_k: cw.map_or(0.0, |c| 0.5 * c.mass_kg * c.arm_m * c.arm_m) as f32,
        counterweight_angle: cw.map_or(0.0, |c| c.angle_rad) as f32,
        friction: mass.map_or(0.0, |m| m.friction_torque(omega)) as f32,
        mass: u32::from(mass.is_some()),
        _pad0: 0,
        _pad1: 0,
    }
}

/// One panel with its section model (linear constants, or its two stations' table blocks).
fn panel_gpu(
    p: &crate::physics::Panel,
    a: &Airfoil,
    polars: &mut PolarPack,
) -> Result<PanelGpu, BackendError> {
    let mut g = PanelGpu {
        r: p.r as f32,
        dr: p.dr as f32,
        chord: p.chord as f32,
        beta: p.beta as f32,
        arm: p.arm as f32,
        alpha0: a.alpha_zero_lift() as f32,
        ..PanelGpu::zeroed()
    };
    match a {
        Airfoil::Linear(a) => {
            g.kind = KIND_LINEAR;
            g.cl0 = a.cl0 as f32;
            g.cla = a.cla as f32;
            g.clmin = a.clmin as f32;
            g.clmax = a.clmax as f32;
            g.cd0 = a.cd0 as f32;
            g.cd2u = a.cd2u as f32;
            g.cd2l = a.cd2l as f32;
            g.clcd0 = a.clcd0 as f32;
            g.reref = a.reref as f32;
            g.reexp = a.reexp as f32;
            g.cm0 = a.cm0 as f32;
            if let Some(v) = &a.re_variation {
                g.kind = KIND_LINEAR_RE;
                g.inner_offset = polars.re_block(v).map_err(BackendError::OverLimit)?;
            }
        }
        Airfoil::Table(t) => {
            g.kind = KIND_TABLE;
            let mut block = |p| polars.block(p).map_err(BackendError::OverLimit);
            (g.inner_offset, g.inner_n_re) = block(&t.inner)?;
            (g.outer_offset, g.outer_n_re) = block(&t.outer)?;
            g.outer_weight = t.outer_weight as f32;
            g.cm0 = t.cm_offset as f32;
        }
    }
    Ok(g)
}

/// The results per job, in job order, with each job's operating points.
fn decode(jobs: &[Job], raw: &[PointOutGpu]) -> Vec<Vec<PointResult>> {
    let mut out = Vec::with_capacity(jobs.len());
    let mut k = 0;
    for j in jobs {
        let mut pts = Vec::with_capacity(j.points.len());
        for &at in &j.points {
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
            let mut pt = point_result(&solved, &j.fluid, j.rpm, at, j.blade.tip_radius);
            if let Some(m) = j.blade.mass.as_deref() {
                pt.inertial = InertialMoments {
                    ctm: r.ctm as f64,
                    counterweight: r.counterweight as f64,
                    friction: m.friction_torque(rotor_speeds(j.rpm, j.blade.tip_radius).0),
                    ..InertialMoments::default()
                };
                if matches!(j.hold, Hold::Free { .. }) {
                    pt.band = (r.band_lo as f64, r.band_hi as f64);
                }
            }
            pts.push(pt);
        }
        out.push(pts);
    }
    out
}

/// Reynolds numbers one polar may hold on the GPU (`MAX_RE` in the shader: two vec4 of ln Re).
pub const MAX_RE: usize = 8;

/// The polars of one dispatch, each once (shared `Arc`s: a space's designs all hold the base
/// design's), as blocks of the tables buffer (vec4 of f32): two vec4 of the polar's ln Re (zero
/// padded), then per table, per α interval i, per coefficient (cl, cd, cm) the Hermite data of
/// the interval, (y_i, dy/dα_i, y_i+1, dy/dα_i+1), from [`Polar::nodes`]. One wide load per
/// lookup keeps the kernel's compile time and memory traffic down (the tables take twice the
/// nodes' f32, ~69 KB per Reynolds number). A panel refers to a block by (offset, number of Re).
#[derive(Default)]
struct PolarPack {
    seen: Vec<(Arc<Polar>, u32)>,
    tables: Vec<[f32; 4]>,
}

impl PolarPack {
    /// Offset of a Reynolds variation's block ([`layout::KIND_LINEAR_RE`]), packed anew each time
    /// (seven vec4s a panel).
    fn re_block(&mut self, v: &crate::physics::ReVariation) -> Result<u32, String> {
        let offset = u32::try_from(self.tables.len() + layout::RE_BLOCK_VEC4)
            .map(|_| self.tables.len() as u32)
            .map_err(|_| "the polars' tables exceed 2^32 entries".to_string())?;
        self.tables.push([
            v.x_min as f32,
            v.x_max as f32,
            v.x_mid as f32,
            (1.0 / v.x_width) as f32,
        ]);
        let flat: Vec<f32> = v
            .coefficients()
            .iter()
            .flatten()
            .map(|&c| c as f32)
            .collect();
        for c in flat.chunks(4) {
            self.tables.push([c[0], c[1], c[2], c[3]]);
        }
        Ok(offset)
    }

    /// (offset, number of Re) of `polar`'s block, packing it on first sight.
    fn block(&mut self, polar: &Arc<Polar>) -> Result<(u32, u32), String> {
        use crate::physics::polar::{ALPHA_NODES, NODE_WIDTH};
        let n_re = polar.ln_re.len();
        if let Some((_, offset)) = self.seen.iter().find(|(p, _)| Arc::ptr_eq(p, polar)) {
            return Ok((*offset, n_re as u32));
        }
        if !(1..=MAX_RE).contains(&n_re) {
            return Err(format!(
                "polar {}: {n_re} Reynolds numbers; the GPU kernel holds 1 to {MAX_RE}",
                polar.name
            ));
        }
        let offset = self.tables.len();
        let end = offset + 2 + n_re * (ALPHA_NODES - 1) * 3;
        let offset = u32::try_from(offset)
            .ok()
            .filter(|_| u32::try_from(end).is_ok())
            .ok_or_else(|| "the polars' tables exceed 2^32 entries".to_string())?;
        let mut header = [0.0f32; 2 * 4];
        for (h, x) in header.iter_mut().zip(&polar.ln_re) {
            *h = *x as f32;
        }
        self.tables
            .push([header[0], header[1], header[2], header[3]]);
        self.tables
            .push([header[4], header[5], header[6], header[7]]);
        let n = &polar.nodes;
        for k in 0..n_re {
            for i in 0..ALPHA_NODES - 1 {
                let node = (k * ALPHA_NODES + i) * NODE_WIDTH;
                for c in 0..3 {
                    let (a, b) = (node + 2 * c, node + NODE_WIDTH + 2 * c);
                    self.tables
                        .push([n[a] as f32, n[a + 1] as f32, n[b] as f32, n[b + 1] as f32]);
                }
            }
        }
        self.seen.push((polar.clone(), offset));
        Ok((offset, n_re as u32))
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

    fn solve(&self, jobs: &[Job]) -> Result<Vec<Vec<PointResult>>, BackendError> {
        self.context.solve_jobs(jobs)
    }

    fn preferred_chunk_designs(&self) -> Option<usize> {
        Some(4096)
    }

    fn provenance(&self) -> serde_json::Value {
        let a = &self.context.adapter;
        let t = self.context.timings();
        serde_json::json!({
            "adapter": a.name,
            "driver": a.driver,
            "wgpu_backend": a.backend,
            "device_type": a.device_type,
            "software_rasteriser": a.software,
            "upload_s": t.upload_s,
            "compute_s": t.compute_s,
            "readback_s": t.readback_s,
            "points": t.points,
        })
    }

    fn software_adapter(&self) -> Option<String> {
        let a = &self.context.adapter;
        a.software.then(|| a.name.clone())
    }
}

/// Opens the GPU backend on the best adapter (`bench`).
pub fn open_backend() -> Result<Box<dyn Backend>, BackendError> {
    let context = GpuContext::new().map_err(BackendError::Unavailable)?;
    Ok(Box::new(GpuBackend { context }))
}

/// Finds the best adapter without opening it, for [`crate::batch::backend::choose_backend`].
pub fn find_backend() -> Result<Box<dyn GpuAdapter>, BackendError> {
    Ok(Box::new(find_adapter().map_err(BackendError::Unavailable)?))
}

impl GpuAdapter for FoundAdapter {
    fn name(&self) -> String {
        self.summary.name.clone()
    }

    fn software(&self) -> bool {
        self.summary.software
    }

    fn open(self: Box<Self>) -> Result<Box<dyn Backend>, BackendError> {
        let context = GpuContext::from_adapter(&self.adapter).map_err(BackendError::Unavailable)?;
        Ok(Box::new(GpuBackend { context }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::polar::{PolarData, ALPHA_NODES, DEFAULT_CD_MAX, NODE_WIDTH};

    fn polar(res: &[f64]) -> Arc<Polar> {
        let data = res
            .iter()
            .map(|&re| {
                let alpha_deg: Vec<f64> = (-10..=12).map(|a| a as f64).collect();
                PolarData {
                    re,
                    cl: alpha_deg.iter().map(|a| 0.3 + 0.1 * a).collect(),
                    cd: alpha_deg.iter().map(|a| 0.01 + 1e-4 * a * a).collect(),
                    cm: alpha_deg.iter().map(|a| -0.05 - 1e-3 * a).collect(),
                    alpha_deg,
                }
            })
            .collect();
        Arc::new(Polar::new("test", data, 0.25, DEFAULT_CD_MAX).unwrap())
    }

    #[test]
    fn polars_are_packed_once_with_their_ln_re_and_interval_data() {
        let (a, b) = (polar(&[6e4, 2e5]), polar(&[1e5]));
        let mut pack = PolarPack::default();
        assert_eq!(pack.block(&a).unwrap(), (0, 2));
        let block_a = 2 + 2 * (ALPHA_NODES - 1) * 3;
        assert_eq!(pack.tables.len(), block_a);
        assert_eq!(pack.block(&b).unwrap(), (block_a as u32, 1));
        // The same Arc again: no new block.
        assert_eq!(pack.block(&a.clone()).unwrap(), (0, 2));
        assert_eq!(pack.tables.len(), block_a + 2 + (ALPHA_NODES - 1) * 3);
        assert_eq!(
            pack.tables[0][..2],
            [6e4f64.ln() as f32, 2e5f64.ln() as f32]
        );
        assert_eq!(pack.tables[0][2..], [0.0, 0.0]);
        // Table 1, interval 700, cm: values and slopes of nodes 700 and 701.
        let (k, i, c) = (1, 700, 2);
        let n = &a.nodes;
        let node = (k * ALPHA_NODES + i) * NODE_WIDTH + 2 * c;
        let expect = [
            n[node],
            n[node + 1],
            n[node + NODE_WIDTH],
            n[node + NODE_WIDTH + 1],
        ];
        let got = pack.tables[2 + (k * (ALPHA_NODES - 1) + i) * 3 + c];
        for (g, e) in got.iter().zip(expect) {
            assert_eq!(*g, e as f32);
        }
    }

    #[test]
    fn a_polar_with_too_many_reynolds_numbers_is_refused() {
        let res: Vec<f64> = (0..=MAX_RE).map(|k| 5e4 * (k + 1) as f64).collect();
        let err = PolarPack::default().block(&polar(&res)).unwrap_err();
        assert!(err.contains("Reynolds numbers"), "{err}");
    }
}
