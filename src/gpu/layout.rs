//! `#[repr(C)]` twins of the WGSL structs in `shaders/trim.wgsl` — keep in sync with it
//! (tests/gpu_shaders.rs checks sizes and offsets against naga's layout of the shader).

use bytemuck::{Pod, Zeroable};

/// Dispatch parameters (uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ParamsGpu {
    /// Invocations in this dispatch: points, or designs per design.
    pub n_points: u32,
    /// Invocations per dispatch row.
    pub row_stride: u32,
    /// Index of the dispatch's first point (or design, per design).
    pub point_offset: u32,
    /// 1: one invocation per design, solving its point `j_index` (tables); 0: one point.
    pub per_design: u32,
    /// Per design: the point (J index) of every design this dispatch solves.
    pub j_index: u32,
    /// Padding to 32 bytes.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// One integration panel with its section model: QPROP's linear constants or references to polars.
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
    /// The linear model's CM0, or the offset added to a table's cm.
    pub cm0: f32,
    /// [`KIND_LINEAR`], [`KIND_LINEAR_RE`] or [`KIND_TABLE`].
    pub kind: u32,
    /// Tables: first vec4 in the tables buffer of the inboard station's polar block.
    pub inner_offset: u32,
    /// Tables: Reynolds numbers (tables) of the inboard polar.
    pub inner_n_re: u32,
    /// Tables: the outboard station's polar block.
    pub outer_offset: u32,
    /// Tables: Reynolds numbers of the outboard polar.
    pub outer_n_re: u32,
    /// Tables: weight of the outboard polar in the radial blend.
    pub outer_weight: f32,
    /// Zero-lift angle [rad] of the section (blended for tables): QPROP's ψ start.
    pub alpha0: f32,
    /// I_ξξ − I_ζζ per span about the pivot [kg·m] (docs/physics.md §4b; 0 massless).
    pub inertia_diff: f32,
}

/// `PanelGpu::kind` of QPROP's linear model (the constants `cl0` … `cm0`).
pub const KIND_LINEAR: u32 = 0;
/// `PanelGpu::kind` of QPROP's linear model with Reynolds-dependent constants
/// ([`crate::physics::ReVariation`]): `cl0` … `cm0` as [`KIND_LINEAR`] (the constants at `reref`), and
/// at `inner_offset` in the tables buffer one vec4 `(x_min, x_max, x_mid, 1/x_width)` and six of the
/// 24 coefficients `[a, b, d]` of cl0, cla, clmin, clmax, cd0, cd2u, cd2l, clcd0 in that order.
pub const KIND_LINEAR_RE: u32 = 2;
/// vec4s of a [`KIND_LINEAR_RE`] block.
pub const RE_BLOCK_VEC4: usize = 7;
/// `PanelGpu::kind` of tabulated polars (`inner_*`, `outer_*`, `outer_weight`, `cm0` as the
/// offset to the tables' cm, `alpha0`).
pub const KIND_TABLE: u32 = 1;
/// `DesignGpu::mode` of a free blade (`Hold::Free`; the shader's `MODE_FREE`).
pub const MODE_FREE: u32 = 0;
/// `DesignGpu::mode` of a locked blade (`Hold::Fixed`).
pub const MODE_FIXED: u32 = 1;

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
    /// How the blade is held: [`MODE_FREE`] or [`MODE_FIXED`].
    pub mode: u32,
    pub panel_offset: u32,
    pub n_panels: u32,
    /// The design's first point in the points buffer (its J list follows in order).
    pub point_offset: u32,
    /// The design's points.
    pub n_points: u32,
    /// ½·m_cw·L² of the counterweight [kg·m²].
    pub counterweight_k: f32,
    /// φ₀ of the counterweight [rad].
    pub counterweight_angle: f32,
    /// Pivot friction torque M_f [N·m].
    pub friction: f32,
    /// 1: the inertial moments of §4b join the pivot moment.
    pub mass: u32,
    pub _pad0: u32,
    pub _pad1: u32,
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
    /// CTM at `dbeta` [N·m] (mass designs).
    pub ctm: f32,
    /// Counterweight moment at `dbeta` [N·m].
    pub counterweight: f32,
    /// Friction dead band's lower edge [rad] (`dbeta` without friction).
    pub band_lo: f32,
    /// Its upper edge [rad].
    pub band_hi: f32,
}
