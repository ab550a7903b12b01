//! Every shader parses and validates with naga (no adapter needed), and the WGSL structs match their
//! `#[repr(C)]` Rust twins in size and field offsets.

use freepitch::gpu::layout::{DesignGpu, PanelGpu, ParamsGpu, PointGpu, PointOutGpu};
use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::mem::{offset_of, size_of};

fn module(name: &str) -> naga::Module {
    let path = format!("{}/shaders/{name}", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{path}: {}", e.emit_to_string(&src)))
}

#[test]
fn every_shader_validates() {
    let dir = format!("{}/shaders", env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if !name.ends_with(".wgsl") {
            continue;
        }
        let m = module(&name);
        Validator::new(ValidationFlags::all(), Capabilities::empty())
            .validate(&m)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        n += 1;
    }
    assert!(n >= 1, "no shader found in {dir}");
}

/// (size, [(field, offset)]) of a WGSL struct, from naga's own layouter.
fn wgsl_layout(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).unwrap();
    for (handle, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                let _ = layouter[handle];
                return (
                    *span,
                    members
                        .iter()
                        .map(|mb| (mb.name.clone().unwrap(), mb.offset))
                        .collect(),
                );
            }
        }
    }
    panic!("struct {name} not in the shader");
}

macro_rules! check_layout {
    ($m:expr, $wgsl:literal, $rust:ty, [$($field:ident),* $(,)?]) => {{
        let (size, fields) = wgsl_layout($m, $wgsl);
        assert_eq!(size as usize, size_of::<$rust>(), "size of {}", $wgsl);
        let rust: Vec<(String, u32)> = vec![$((stringify!($field).to_string(), offset_of!($rust, $field) as u32)),*];
        assert_eq!(fields, rust, "fields and offsets of {}", $wgsl);
    }};
}

#[test]
fn struct_layouts_match_the_rust_twins() {
    let m = module("trim.wgsl");
    check_layout!(
        &m,
        "Params",
        ParamsGpu,
        [
            n_points,
            row_stride,
            point_offset,
            per_design,
            j_index,
            _pad0,
            _pad1,
            _pad2
        ]
    );
    check_layout!(
        &m,
        "Panel",
        PanelGpu,
        [
            r,
            dr,
            chord,
            beta,
            arm,
            cl0,
            cla,
            clmin,
            clmax,
            cd0,
            cd2u,
            cd2l,
            clcd0,
            reref,
            reexp,
            cm0,
            kind,
            inner_offset,
            inner_n_re,
            outer_offset,
            outer_n_re,
            outer_weight,
            alpha0,
            inertia_diff
        ]
    );
    check_layout!(
        &m,
        "Design",
        DesignGpu,
        [
            rho,
            mu,
            speed_of_sound,
            blades,
            tip_radius,
            omega,
            stop_min,
            stop_max,
            dbeta_fixed,
            mode,
            panel_offset,
            n_panels,
            point_offset,
            n_points,
            counterweight_k,
            counterweight_angle,
            friction,
            mass,
            _pad0,
            _pad1
        ]
    );
    check_layout!(&m, "Point", PointGpu, [design, v]);
    check_layout!(
        &m,
        "PointOut",
        PointOutGpu,
        [
            dbeta,
            thrust,
            torque,
            moment,
            dmoment,
            status,
            reversed,
            evaluations,
            ctm,
            counterweight,
            band_lo,
            band_hi
        ]
    );
}

/// The value of a scalar `const` of the shader.
fn constant(m: &naga::Module, name: &str) -> f64 {
    let (_, c) = m
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("const {name} not in the shader"));
    match m.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => v as f64,
        naga::Expression::Literal(naga::Literal::F32(v)) => v as f64,
        ref e => panic!("const {name} is not a scalar literal: {e:?}"),
    }
}

#[test]
fn shader_constants_match_the_rust_side() {
    use freepitch::gpu::layout::{KIND_LINEAR, KIND_TABLE, MODE_FREE};
    use freepitch::physics::polar::{ALPHA_NODES, ALPHA_STEP_DEG};
    let m = module("trim.wgsl");
    assert_eq!(constant(&m, "ALPHA_INTERVALS") as usize, ALPHA_NODES - 1);
    assert_eq!(constant(&m, "ALPHA_STEP_DEG"), ALPHA_STEP_DEG);
    assert!((constant(&m, "ALPHA_STEP") - ALPHA_STEP_DEG.to_radians()).abs() < 1e-9);
    assert_eq!(constant(&m, "MAX_RE") as usize, freepitch::gpu::MAX_RE);
    assert_eq!(constant(&m, "KIND_LINEAR") as u32, KIND_LINEAR);
    assert_eq!(constant(&m, "KIND_TABLE") as u32, KIND_TABLE);
    assert_eq!(constant(&m, "MODE_FREE") as u32, MODE_FREE);
}

/// The linear-only pipeline's source: the whole kernel less the three lines that call the tables.
#[test]
fn linear_only_source_validates_and_drops_only_the_table_calls() {
    let whole = freepitch::gpu::shader_source(true);
    let linear = freepitch::gpu::shader_source(false);
    assert_eq!(whole, freepitch::gpu::TRIM_SHADER);
    assert_eq!(whole.lines().count() - linear.lines().count(), 3);
    for call in [
        "return table_lift(",
        "return table_drag_moment(",
        "p.alpha0",
    ] {
        assert!(whole.contains(call));
        assert!(!linear.contains(call), "{call} left in the linear source");
    }
    let m = naga::front::wgsl::parse_str(&linear)
        .unwrap_or_else(|e| panic!("linear source: {}", e.emit_to_string(&linear)));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&m)
        .unwrap_or_else(|e| panic!("linear source: {e:?}"));
}
