//! `#[repr(C)]` twins of the WGSL structs in `shaders/trim.wgsl` — keep in sync with it
//! (tests/gpu_shaders.rs checks sizes and offsets against naga's layout of the shader).

use bytemuck::{Pod, Zeroable};

/// Dispatch parameters (uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ParamsGpu {
    /// Points in this dispatch.
    pub n_points: u32,
    /// Invocations per dispatch row.
    pub row_stride: u32,
    /// Index of the dispatch's first point.
    pub point_offset: u32,
    /// Padding to 16 bytes.
    pub _pad: u32,
}

/// One integration panel with its airfoil constants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
#[allow(missing_docs)]
pub struct PanelGpu {
    pub r: f32,
    pub dr: f32,
    pub chord: f32,
    pub beta: f32,
    pub arm: f32,
    pub cl0: f32,
    pub cla: f32,
    pub clmin: f32,
    pub clmax: f32,
    pub cd0: f32,
    pub cd2u: f32,
    pub cd2l: f32,
    pub clcd0: f32,
    pub reref: f32,
    pub reexp: f32,
    pub cm0: f32,
}

/// One job: a blade at its rpm, free or fixed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
#[allow(missing_docs)]
pub struct DesignGpu {
    pub rho: f32,
    pub mu: f32,
    pub speed_of_sound: f32,
    pub blades: f32,
    pub tip_radius: f32,
    pub omega: f32,
    pub stop_min: f32,
    pub stop_max: f32,
    pub dbeta_fixed: f32,
    /// 0 free, 1 fixed.
    pub mode: u32,
    pub panel_offset: u32,
    pub n_panels: u32,
}

/// One operating point.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct PointGpu {
    /// Index into the designs buffer.
    pub design: u32,
    /// Flight speed [m/s].
    pub v: f32,
}

/// One solved point.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
#[allow(missing_docs)]
pub struct PointOutGpu {
    pub dbeta: f32,
    pub thrust: f32,
    pub torque: f32,
    pub moment: f32,
    pub dmoment: f32,
    /// 0 ok, 1 stop_min, 2 stop_max, 3 reversed_flow, 4 not_converged.
    pub status: u32,
    pub reversed: u32,
    pub evaluations: u32,
}
