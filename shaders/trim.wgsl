// freepitch: the physics core in WGSL, f32. One invocation solves one (design, V) point: fixed blade,
// or the free blade trimmed between its stops. Mirrors src/physics/{real,airfoil,section,blade,trim}.rs
// function for function (each tagged `mirrors …`); iteration counts are fixed bounds. Every section
// solve starts from QPROP's psi0 (the sweep's cold PsiCache), and the elementary functions are computed
// here to f32 rounding rather than taken from the driver (see below). Tabulated polars
// (src/physics/polar.rs) are read from the `tables` storage buffer, in f32.
// Keep the structs in sync with src/gpu/layout.rs (sizes and offsets are checked by tests/gpu_shaders.rs).

// ---- data (keep in sync with src/gpu/layout.rs) -------------------------------------------------

struct Params {
    n_points: u32,     // invocations of this dispatch: points, or designs when per_design = 1
    row_stride: u32,   // invocations per dispatch row (2-D dispatch beyond 65,535 workgroups)
    point_offset: u32, // first point (or design) of this dispatch
    per_design: u32,   // 1: one invocation per design, solving its point j_index (see main)
    j_index: u32,
    _pad0: u32, _pad1: u32, _pad2: u32,
}

struct Panel {
    r: f32, dr: f32, chord: f32, beta: f32,
    arm: f32, cl0: f32, cla: f32, clmin: f32,
    clmax: f32, cd0: f32, cd2u: f32, cd2l: f32,
    clcd0: f32, reref: f32, reexp: f32, cm0: f32, // cm0: the linear CM0, or a table's cm offset
    kind: u32,          // KIND_LINEAR or KIND_TABLE
    inner_offset: u32,  // tables: first vec4 in `tables` of the inboard station's polar block
    inner_n_re: u32,    // tables: its Reynolds numbers
    outer_offset: u32,  // tables: the outboard station's polar block
    outer_n_re: u32,
    outer_weight: f32,  // tables: weight of the outboard polar (radial blend)
    alpha0: f32,        // tables: blended zero-lift angle [rad], for QPROP's ψ start (host-computed)
    inertia_diff: f32,  // I_ξξ − I_ζζ per span about the pivot [kg·m] (docs/physics.md §4b; 0 massless)
}

struct Design {
    rho: f32, mu: f32, speed_of_sound: f32, blades: f32,
    tip_radius: f32, omega: f32, stop_min: f32, stop_max: f32,
    dbeta_fixed: f32, mode: u32, panel_offset: u32, n_panels: u32,
    point_offset: u32, n_points: u32, // the design's points, in J order
    counterweight_k: f32,     // ½·m_cw·L² [kg·m²]
    counterweight_angle: f32, // φ₀ [rad]
    friction: f32,            // pivot friction torque M_f [N·m] (host-computed, f64)
    mass: u32,                // 1: the §4b inertial moments join the pivot moment
    _pad0: u32, _pad1: u32,
}

struct Point {
    design: u32,
    v: f32,
}

struct PointOut {
    dbeta: f32, thrust: f32, torque: f32, moment: f32,
    dmoment: f32, status: u32, reversed: u32, evaluations: u32,
    ctm: f32, counterweight: f32, band_lo: f32, band_hi: f32, // mass designs (docs/physics.md §4b)
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> panels: array<Panel>;
@group(0) @binding(2) var<storage, read> designs: array<Design>;
@group(0) @binding(3) var<storage, read> points: array<Point>;
@group(0) @binding(4) var<storage, read_write> results: array<PointOut>;
// Polar blocks, one per distinct polar of the dispatch (src/gpu/mod.rs, `PolarPack`): two vec4 of
// the tables' ln Re (increasing, MAX_RE at most), then per table, per α interval i, per coefficient
// (cl, cd, cm): (y_i, dy/dα_i, y_i+1, dy/dα_i+1), from src/physics/polar.rs's `nodes`, in f32.
@group(0) @binding(5) var<storage, read> tables: array<vec4<f32>>;

const PI: f32 = 3.14159265358979;
const MODE_FREE: u32 = 0u;
const STATUS_OK: u32 = 0u;
const STATUS_STOP_MIN: u32 = 1u;
const STATUS_STOP_MAX: u32 = 2u;
const STATUS_REVERSED: u32 = 3u;
const STATUS_NOT_CONVERGED: u32 = 4u;
const KIND_LINEAR: u32 = 0u;
const KIND_TABLE: u32 = 1u;
const KIND_LINEAR_RE: u32 = 2u; // linear constants functions of Re: a block of 7 vec4 at inner_offset
// Lines ending in `// tables` call the tabulated model: the host drops them for its linear-only
// pipeline (src/gpu/mod.rs, `shader_source`), so the table code, unused there, is not compiled for
// linear work (driver-side dead-branch removal comes after inlining: too late for lavapipe, whose
// compile time is seconds for the linear kernel and tens of seconds with tables).

// ---- elementary functions to f32 rounding -------------------------------------------------------
// The built-ins are as accurate as the driver makes them: Vulkan asks only 2^-11 absolute of sin and
// cos and 4096 ulp of atan2 (acos follows atan2); lavapipe's acos is 1.6e-4 off near 1, its atan2
// 1.6e-6. Through alpha = beta - phi and the tip factor that biased the pivot moment by ~4e-8 N·m
// (200x the f32 rounding of the sum), enough to move the trim by 4e-6 rad: where QPROP's stall switch
// makes the moment jump (two stable trim roots 4e-6 rad apart in the shipped space) the GPU landed on
// the other one. So the functions the section physics rests on are computed here to about 1 ulp with
// Cephes' single-precision polynomials, the same on every adapter.

// (sin x, cos x) for |x| up to a few pi: x = k pi/2 + r (three-part pi/2), polynomials on |r| <= pi/4.
fn sincos_f(x: f32) -> vec2<f32> {
    let k = round(x * 0.636619772);
    let r = ((x - k * 1.5703125) - k * 4.83751297e-4) - k * 7.54978995e-8;
    let z = r * r;
    let s = ((-1.9515295891e-4 * z + 8.3321608736e-3) * z - 1.6666654611e-1) * z * r + r;
    let c = ((2.443315711809948e-5 * z - 1.388731625493765e-3) * z + 4.166664568298827e-2) * z * z
        - 0.5 * z + 1.0;
    let q = i32(k) & 3;
    if (q == 0) { return vec2<f32>(s, c); }
    if (q == 1) { return vec2<f32>(c, -s); }
    if (q == 2) { return vec2<f32>(-s, -c); }
    return vec2<f32>(-c, s);
}

// atan(u) for |u| <= tan(pi/8).
fn atan_small(u: f32) -> f32 {
    let z = u * u;
    return (((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z - 3.33329491539e-1) * z * u + u;
}

fn atan2_f(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let big = max(ax, ay);
    var t = 0.0;
    if (big > 0.0) { t = min(ax, ay) / big; }
    var r = 0.0;
    if (t > 0.414213562) { r = 0.785398163 + atan_small((t - 1.0) / (t + 1.0)); } else { r = atan_small(t); }
    if (ay > ax) { r = 1.57079633 - r; }
    if (x < 0.0) { r = 3.14159265 - r; }
    if (y < 0.0) { r = -r; }
    return r;
}

// acos(x) = atan2(sqrt((1 - x)(1 + x)), x): 1 - x is exact near 1, where acos is steep.
fn acos_f(x: f32) -> f32 { return atan2_f(sqrt(max((1.0 - x) * (1.0 + x), 0.0)), x); }

// exp(x): x = k ln2 + r (Cody-Waite, two-part ln2), a degree-6 polynomial on |r| <= ln2/2.
fn exp_f(x: f32) -> f32 {
    let k = floor(1.44269504 * x + 0.5);
    let r = (x - k * 0.693359375) + k * 2.12194440e-4;
    let p = (((((1.9875691500e-4 * r + 1.3981999507e-3) * r + 8.3334519073e-3) * r + 4.1665795894e-2) * r
        + 1.6666665459e-1) * r + 5.0000001201e-1) * r * r + r + 1.0;
    return ldexp(p, i32(k));
}

// ---- dual numbers: (value, d/dpsi, d/ddbeta) — mirrors src/physics/real.rs ----------------------

alias D = vec3<f32>;

fn dc(x: f32) -> D { return D(x, 0.0, 0.0); }
fn dmul(a: D, b: D) -> D { return D(a.x * b.x, a.y * b.x + a.x * b.y, a.z * b.x + a.x * b.z); }
fn ddiv(a: D, b: D) -> D {
    let v = a.x / b.x;
    return D(v, (a.y - v * b.y) / b.x, (a.z - v * b.z) / b.x);
}
fn dchain(a: D, v: f32, dv: f32) -> D { return D(v, a.y * dv, a.z * dv); }
fn dsqrt(a: D) -> D { let s = sqrt(a.x); return dchain(a, s, 0.5 / s); }
fn dsin(a: D) -> D { let sc = sincos_f(a.x); return dchain(a, sc.x, sc.y); }
fn dcos(a: D) -> D { let sc = sincos_f(a.x); return dchain(a, sc.y, -sc.x); }
fn dexp(a: D) -> D { let e = exp_f(a.x); return dchain(a, e, e); }
fn dacos(a: D) -> D { return dchain(a, acos_f(a.x), -1.0 / sqrt(max((1.0 - a.x) * (1.0 + a.x), 1e-30))); }
fn datan2(y: D, x: D) -> D {
    let r2 = y.x * y.x + x.x * x.x;
    return D(atan2_f(y.x, x.x), (x.x * y.y - y.x * x.y) / r2, (x.x * y.z - y.x * x.z) / r2);
}
fn dpow(a: D, p: f32) -> D { let y = pow(a.x, p); return dchain(a, y, p * y / a.x); }
fn dabs(a: D) -> D { if (a.x < 0.0) { return -a; } return a; }
fn dln(a: D) -> D { return dchain(a, log(a.x), 1.0 / a.x); }

// ---- airfoil — mirrors LinearConsts::{lift, drag_moment} (LinearAirfoil's model) --------------

struct Lift { cl: D, stalled: bool }

// mirrors LinearConsts::lift
fn linear_lift(p: Panel, alpha: D, mach: D) -> Lift {
    let pg = dsqrt(dc(1.0) - dmul(mach, mach));
    let cl = ddiv(dc(p.cl0) + alpha * p.cla, pg);
    let alpha_cl0 = p.cl0 / p.cla;
    if (cl.x > p.clmax) { return Lift(dcos(alpha - dc(alpha_cl0)) * p.clmax, true); }
    if (cl.x < p.clmin) { return Lift(dcos(alpha - dc(alpha_cl0)) * p.clmin, true); }
    return Lift(cl, false);
}

// mirrors LinearConsts::drag_moment (the drag; its cm is the constant cm0)
fn drag(p: Panel, alpha: D, cl: D, stalled: bool, re: D, mach: D) -> D {
    var cd2 = p.cd2l;
    if (cl.x > p.clcd0) { cd2 = p.cd2u; }
    let dcl = cl - dc(p.clcd0);
    let re_corr = dpow(re * (1.0 / p.reref), p.reexp);
    var cd = dmul(dc(p.cd0) + dmul(dcl, dcl * cd2), re_corr);
    if (mach.x > 0.7) {
        let dm = mach - dc(0.7);
        cd = cd + dmul(dmul(dm, dm), dm) * 10.0;
    }
    if (stalled) {
        let alpha_cd0 = (p.clcd0 - p.cl0) / p.cla;
        let s = dsin(alpha - dc(alpha_cd0));
        cd = cd + dmul(s, s) * 2.0;
    }
    return cd;
}

// ---- Reynolds-dependent linear constants — mirrors ReConsts and LinearConsts::{lift,drag_moment}_at_re

struct ReK { cl0: D, cla: D, clmin: D, clmax: D, cd0: D, cd2u: D, cd2l: D, clcd0: D }

// mirrors ReConsts::constant: coefficient k of the block (a, b, d)
fn re_coef(p: Panel, k: u32) -> f32 {
    let v = tables[p.inner_offset + 1u + k / 4u];
    return v[k % 4u];
}

// mirrors ReConsts::terms and ReConsts::constant, all eight constants
fn re_constants(p: Panel, re: D) -> ReK {
    let h = tables[p.inner_offset];
    var x = dln(re * (1.0 / p.reref));
    if (x.x < h.x) { x = dc(h.x); }
    if (x.x > h.y) { x = dc(h.y); }
    let s = ddiv(dc(1.0), dc(1.0) + dexp((dc(h.z) - x) * h.w));
    var c: array<D, 8>;
    for (var k = 0u; k < 8u; k = k + 1u) {
        c[k] = dc(re_coef(p, 3u * k)) + x * re_coef(p, 3u * k + 1u) + s * re_coef(p, 3u * k + 2u);
    }
    return ReK(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
}

// mirrors LinearConsts::lift_at_re
fn linear_re_lift(p: Panel, alpha: D, re: D, mach: D) -> Lift {
    let k = re_constants(p, re);
    let pg = dsqrt(dc(1.0) - dmul(mach, mach));
    let cl = ddiv(k.cl0 + dmul(alpha, k.cla), pg);
    let alpha_cl0 = ddiv(k.cl0, k.cla);
    if (cl.x > k.clmax.x) { return Lift(dmul(dcos(alpha - alpha_cl0), k.clmax), true); }
    if (cl.x < k.clmin.x) { return Lift(dmul(dcos(alpha - alpha_cl0), k.clmin), true); }
    return Lift(cl, false);
}

// mirrors LinearConsts::drag_moment_at_re (the drag; its cm is the constant cm0)
fn linear_re_drag(p: Panel, alpha: D, cl: D, stalled: bool, re: D, mach: D) -> D {
    let k = re_constants(p, re);
    let dcl = cl - k.clcd0;
    var cd2 = k.cd2l;
    if (dcl.x > 0.0) { cd2 = k.cd2u; }
    if (cd2.x < 0.0) { cd2 = dc(0.0); }
    var cd0 = k.cd0;
    if (cd0.x < 0.0) { cd0 = dc(0.0); }
    let re_corr = dpow(re * (1.0 / p.reref), p.reexp);
    var cd = dmul(cd0 + dmul(dmul(dcl, dcl), cd2), re_corr);
    if (mach.x > 0.7) {
        let dm = mach - dc(0.7);
        cd = cd + dmul(dmul(dm, dm), dm) * 10.0;
    }
    if (stalled) {
        let alpha_cd0 = ddiv(k.clcd0 - k.cl0, k.cla);
        let sn = dsin(alpha - alpha_cd0);
        cd = cd + dmul(sn, sn) * 2.0;
    }
    return cd;
}

// ---- tabulated polars — mirrors src/physics/polar.rs and TableSection ----------------------------
// The table code is inlined into every section solve, and lavapipe's compile time grows steeply
// with the loads and branches there: one wide load per lookup, no descriptor reads (a polar is
// referenced by the (offset, n_re) its panel carries), cd and cm from one Re bracket, and the two
// stations' polars as the iterations of one short loop rather than two copies of the code.

const ALPHA_INTERVALS: u32 = 1440u;             // mirrors polar::ALPHA_NODES − 1 (−180° to 180°)
const ALPHA_STEP_DEG: f32 = 0.25;               // mirrors polar::ALPHA_STEP_DEG
const ALPHA_STEP: f32 = 0.00436332312998582;    // 0.25° [rad]
const MAX_RE: u32 = 8u;                         // Reynolds numbers per polar (src/gpu/mod.rs)

// mirrors wrap(): α into [−π, π)
fn wrap_alpha(a: f32) -> f32 {
    let x = a + PI;
    return select(x - 2.0 * PI * floor(x / (2.0 * PI)) - PI, a, a >= -PI && a < PI);
}

// The grid interval of α and the cubic Hermite basis there (t carries α's derivatives, 1/h).
struct Hermite { i: u32, h00: D, h10: D, h01: D, h11: D }

// mirrors locate() and the basis of hermite()
fn hermite_at(alpha: D) -> Hermite {
    let x = (wrap_alpha(alpha.x) * (180.0 / PI) + 180.0) / ALPHA_STEP_DEG;
    let fi = min(max(floor(x), 0.0), f32(ALPHA_INTERVALS - 1u));
    let t = D(x - fi, alpha.y / ALPHA_STEP, alpha.z / ALPHA_STEP);
    let one = dc(1.0);
    let s = one - t;
    let t2 = dmul(t, t);
    let s2 = dmul(s, s);
    return Hermite(u32(fi), dmul(one + t * 2.0, s2), dmul(t, s2), dmul(t2, dc(3.0) - t * 2.0), dmul(t2, t - one));
}

// Coefficient c (0 cl, 1 cd, 2 cm) of table k of the polar block at `offset` — mirrors hermite()
// on Polar::nodes
fn table_at(offset: u32, k: u32, h: Hermite, c: u32) -> D {
    let n = tables[offset + 2u + (k * ALPHA_INTERVALS + h.i) * 3u + c];
    return h.h00 * n.x + h.h10 * (ALPHA_STEP * n.y) + h.h01 * n.z + h.h11 * (ALPHA_STEP * n.w);
}

// The Re bracket [lo, lo + 1] and the weight of the upper table; `interp` false: table `lo` alone
// (clamped to the end tables, or a polar of one table).
struct ReWeight { lo: u32, hi: u32, interp: bool, w: D }

// ln Re of table k from the block's two header vec4.
fn ln_re_at(l0: vec4<f32>, l1: vec4<f32>, k: u32) -> f32 {
    return select(l1[k & 3u], l0[k & 3u], k < 4u);
}

// mirrors Polar::re_weight()
fn re_weight(offset: u32, n_re: u32, re: D) -> ReWeight {
    let l0 = tables[offset];
    let l1 = tables[offset + 1u];
    let last = n_re - 1u;
    let x = log(max(re.x, 1e-30));
    // j: how many tables after the first lie at or below x, short of the last (the bracket's lower
    // table when x is inside the range), as Polar::re_weight's search; written out for MAX_RE = 8.
    var j = 0u;
    j += select(0u, 1u, 1u < last && x >= l0.y);
    j += select(0u, 1u, 2u < last && x >= l0.z);
    j += select(0u, 1u, 3u < last && x >= l0.w);
    j += select(0u, 1u, 4u < last && x >= l1.x);
    j += select(0u, 1u, 5u < last && x >= l1.y);
    j += select(0u, 1u, 6u < last && x >= l1.z);
    let hi = min(j + 1u, last);
    let x_lo = ln_re_at(l0, l1, j);
    let x_hi = ln_re_at(l0, l1, hi);
    // Below the first table (or one table): j = 0 and x <= x_lo; above the last: x >= x_hi.
    let interp = x > x_lo && x < x_hi;
    let w = (dln(re) - dc(x_lo)) * (1.0 / (x_hi - x_lo));
    let lo = select(j, last, x >= x_hi);
    return ReWeight(lo, hi, interp, select(dc(0.0), w, interp));
}

// Coefficients of a section at one (α, Re): cl alone (`drag` false), or cd and cm.
struct Coefficients { first: D, cm: D }

// mirrors Polar::coefficient(): cl, cm linear in ln Re, cd log-linear (a power law in Re); cd and
// cm share the Re bracket
fn polar_coefficients(offset: u32, n_re: u32, h: Hermite, re: D, drag: bool) -> Coefficients {
    let rw = re_weight(offset, n_re, re);
    let c = select(0u, 1u, drag);
    let a = table_at(offset, rw.lo, h, c);
    let b = table_at(offset, rw.hi, h, c);
    var v = a + dmul(b - a, rw.w);
    var cm = dc(0.0);
    if (drag) {
        let la = dln(a);
        v = dexp(la + dmul(dln(b) - la, rw.w));
        let ma = table_at(offset, rw.lo, h, 2u);
        let mb = table_at(offset, rw.hi, h, 2u);
        cm = select(ma, ma + dmul(mb - ma, rw.w), rw.interp);
    }
    return Coefficients(select(a, v, rw.interp), cm);
}

// mirrors TableSection::blended(): the two stations' polars, linear in r
fn blended(p: Panel, h: Hermite, re: D, drag: bool) -> Coefficients {
    var n = 1u;
    if (p.outer_weight != 0.0) { n = 2u; }
    var a = Coefficients(dc(0.0), dc(0.0));
    for (var k = 0u; k < n; k++) {
        let outer = k == 1u;
        let b = polar_coefficients(select(p.inner_offset, p.outer_offset, outer), select(p.inner_n_re, p.outer_n_re, outer), h, re, drag);
        a = Coefficients(select(b.first, a.first + (b.first - a.first) * p.outer_weight, outer), select(b.cm, a.cm + (b.cm - a.cm) * p.outer_weight, outer));
    }
    return a;
}

// mirrors TableSection::lift (Prandtl–Glauert on cl). Its stall flag only feeds the CPU's radial
// dump (the tables' drag ignores it), so it is not computed here.
fn table_lift(p: Panel, alpha: D, re: D, mach: D) -> Lift {
    let pg = dsqrt(dc(1.0) - dmul(mach, mach));
    return Lift(ddiv(blended(p, hermite_at(alpha), re, false).first, pg), false);
}

struct DragMoment { cd: D, cm: D }

// mirrors TableSection::drag_moment (QPROP's drag rise above M 0.7; cm0 is the offset to the cm)
fn table_drag_moment(p: Panel, alpha: D, re: D, mach: D) -> DragMoment {
    let t = blended(p, hermite_at(alpha), re, true);
    var cd = t.first;
    if (mach.x > 0.7) {
        let dm = mach - dc(0.7);
        cd = cd + dmul(dmul(dm, dm), dm) * 10.0;
    }
    return DragMoment(cd, t.cm + dc(p.cm0));
}

// mirrors Airfoil::lift
fn lift(p: Panel, alpha: D, re: D, mach: D) -> Lift {
    if (p.kind == KIND_TABLE) { return table_lift(p, alpha, re, mach); } // tables
    if (p.kind == KIND_LINEAR_RE) { return linear_re_lift(p, alpha, re, mach); }
    return linear_lift(p, alpha, mach);
}

// mirrors Airfoil::drag_moment
fn drag_moment(p: Panel, alpha: D, cl: D, stalled: bool, re: D, mach: D) -> DragMoment {
    if (p.kind == KIND_TABLE) { return table_drag_moment(p, alpha, re, mach); } // tables
    if (p.kind == KIND_LINEAR_RE) { return DragMoment(linear_re_drag(p, alpha, cl, stalled, re, mach), dc(p.cm0)); }
    return DragMoment(drag(p, alpha, cl, stalled, re, mach), dc(p.cm0));
}

// ---- section — mirrors section_residual / section_loads -----------------------------------------

struct Residual {
    residual: D, wa: D, wt: D, w: D, alpha: D, mach: D, re: D, cl: D,
    stalled: bool, reversed: bool,
}

fn section_residual(psi: D, dbeta: D, p: Panel, d: Design, v: f32) -> Residual {
    let ua = v;
    let ut = d.omega * p.r;
    let u = sqrt(ua * ua + ut * ut);
    let sc = sincos_f(psi.x);
    let wa = dc(0.5 * ua) + dchain(psi, sc.x, sc.y) * (0.5 * u);
    let wt = dc(0.5 * ut) + dchain(psi, sc.y, -sc.x) * (0.5 * u);
    let vt = dc(ut) - wt;
    let r_over_tip = p.r / d.tip_radius;
    let lambda = ddiv(wa, wt) * r_over_tip;
    let reversed = lambda.x <= 0.0;
    var lambda_abs = dabs(lambda);
    if (lambda_abs.x < 1e-12) { lambda_abs = dc(1e-12); }
    var f = ddiv(dc(0.5 * d.blades * (1.0 - r_over_tip)), lambda_abs);
    if (f.x > 20.0) { f = dc(20.0); }
    let tip_factor = dacos(dexp(-f)) * (2.0 / PI);
    let k = 4.0 * d.tip_radius / (PI * d.blades * p.r);
    let lk = lambda * k;
    let gamma = dmul(dmul(vt, tip_factor) * (4.0 * PI * p.r / d.blades), dsqrt(dc(1.0) + dmul(lk, lk)));
    let w = dsqrt(dmul(wa, wa) + dmul(wt, wt));
    let phi = datan2(wa, wt);
    let alpha = dc(p.beta) + dbeta - phi;
    var mach = w * (1.0 / d.speed_of_sound);
    if (mach.x * mach.x > 0.9) { mach = dc(sqrt(0.9)); }
    let re = w * (d.rho * p.chord / d.mu);
    let l = lift(p, alpha, re, mach);
    let residual = gamma - dmul(l.cl, w) * (0.5 * p.chord);
    return Residual(residual, wa, wt, w, alpha, mach, re, l.cl, l.stalled, reversed);
}

struct SectionLoads { fa: D, ft: D, dm: D }

fn section_loads(r: Residual, p: Panel, d: Design) -> SectionLoads {
    let dmc = drag_moment(p, r.alpha, r.cl, r.stalled, r.re, r.mach);
    let cd = dmc.cd;
    let half_rho_c_w = r.w * (0.5 * d.rho * p.chord);
    let fa = dmul(half_rho_c_w, dmul(r.cl, r.wt) - dmul(cd, r.wa));
    let ft = dmul(half_rho_c_w, dmul(r.cl, r.wa) + dmul(cd, r.wt));
    let q = dmul(r.w, r.w) * (0.5 * d.rho);
    let sc = sincos_f(r.alpha.x);
    let cn = dmul(r.cl, dchain(r.alpha, sc.y, -sc.x)) + dmul(cd, dchain(r.alpha, sc.x, sc.y));
    let dm = dmul(q * (p.chord * p.chord), dmc.cm) - dmul(q, cn) * (p.chord * p.arm);
    return SectionLoads(fa, ft, dm);
}

fn residual_value(psi: f32, dbeta: f32, p: Panel, d: Design, v: f32) -> f32 {
    return section_residual(dc(psi), dc(dbeta), p, d, v).residual.x;
}

// ---- section solve — mirrors solve_section (Newton, bracket, no-root closest approach) -----------

struct Solution {
    psi: f32, converged: bool, reversed: bool,
    fa: f32, ft: f32, dm: f32, ddm: f32, dfa: f32, dft: f32,
}

// Accept a Newton step below this [rad]: QPROP's 1e-6 is below f32 resolution of the residual.
const PSI_ACCEPT: f32 = 2e-5;
const PSI_STEP_LIMIT: f32 = 0.1;
const PSI_NEWTON_ITERS: i32 = 20;
const PSI_SCAN_SAMPLES: i32 = 64;

// Total derivative with ddbeta, psi following (0 where not finite).
fn total(x: D, dpsi: f32) -> f32 {
    let t = x.z + x.y * dpsi;
    if (!(abs(t) < 1e30)) { return 0.0; }
    return t;
}

// mirrors outputs()
fn outputs(p: Panel, d: Design, r: Residual, psi: f32, s: f32, converged: bool) -> Solution {
    let l = section_loads(r, p, d);
    var dpsi = 0.0;
    if (converged) { dpsi = -r.residual.z / r.residual.y; }
    if (!(abs(dpsi) < 1e30)) { dpsi = 0.0; }
    return Solution(psi + s, converged, r.reversed,
        l.fa.x + s * l.fa.y, l.ft.x + s * l.ft.y, l.dm.x + s * l.dm.y,
        total(l.dm, dpsi), total(l.fa, dpsi), total(l.ft, dpsi));
}

fn eval_at(psi: f32, dbeta: f32, p: Panel, d: Design, v: f32, converged: bool) -> Solution {
    let r = section_residual(D(psi, 1.0, 0.0), D(dbeta, 0.0, 1.0), p, d, v);
    return outputs(p, d, r, psi, 0.0, converged);
}

struct NewtonOut { ok: bool, sol: Solution }

// mirrors newton_lanes() (one lane)
fn newton(dbeta: f32, p: Panel, d: Design, v: f32, psi0: f32) -> NewtonOut {
    var psi = psi0;
    // back at the nonzero psi of two iterates back: a cycle that is never accepted
    var one_back = psi0;
    var two_back = psi0;
    for (var i = 0; i < PSI_NEWTON_ITERS; i++) {
        if (i >= 2 && psi == two_back && psi != 0.0) { break; }
        let r = section_residual(D(psi, 1.0, 0.0), D(dbeta, 0.0, 1.0), p, d, v);
        let res = r.residual.x;
        let slope = r.residual.y;
        if (!(abs(res) < 1e30) || !(abs(slope) < 1e30) || slope == 0.0) { break; }
        let step = clamp(-res / slope, -PSI_STEP_LIMIT, PSI_STEP_LIMIT);
        if (abs(step) < PSI_ACCEPT) {
            return NewtonOut(true, outputs(p, d, r, psi, step, true));
        }
        two_back = one_back;
        one_back = psi;
        psi += step;
    }
    return NewtonOut(false, Solution(psi, false, false, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0));
}

struct Root { psi: f32, converged: bool }

// mirrors bisect()
fn bisect(dbeta: f32, p: Panel, d: Design, v: f32, a0: f32, b0: f32, fa0: f32) -> Root {
    var a = a0; var b = b0; var fa = fa0;
    for (var i = 0; i < 40; i++) {
        let m = 0.5 * (a + b);
        let fm = residual_value(m, dbeta, p, d, v);
        if ((fm <= 0.0) == (fa <= 0.0)) { a = m; fa = fm; } else { b = m; }
    }
    let psi = 0.5 * (a + b);
    let scale = max(max(abs(d.omega * p.r), abs(v)) * p.chord, 1e-12);
    return Root(psi, abs(residual_value(psi, dbeta, p, d, v)) <= 1e-5 * scale);
}

// mirrors golden_min_abs()
fn golden_min_abs(dbeta: f32, p: Panel, d: Design, v: f32, x0_in: f32, x1_in: f32) -> f32 {
    let g = 0.618033988749895;
    var x0 = x0_in; var x1 = x1_in;
    var m0 = x1 - g * (x1 - x0); var m1 = x0 + g * (x1 - x0);
    var f0 = abs(residual_value(m0, dbeta, p, d, v));
    var f1 = abs(residual_value(m1, dbeta, p, d, v));
    for (var i = 0; i < 30; i++) {
        if (f0 < f1) {
            x1 = m1; m1 = m0; f1 = f0; m0 = x1 - g * (x1 - x0);
            f0 = abs(residual_value(m0, dbeta, p, d, v));
        } else {
            x0 = m0; m0 = m1; f0 = f1; m1 = x0 + g * (x1 - x0);
            f1 = abs(residual_value(m1, dbeta, p, d, v));
        }
    }
    return 0.5 * (x0 + x1);
}

// mirrors bracket_psi()
fn bracket_psi(dbeta: f32, p: Panel, d: Design, v: f32, psi0: f32) -> Root {
    let psi_u = atan2_f(v, d.omega * p.r);
    let lo = psi_u - PI + 1e-4;
    let h = (2.0 * PI - 2e-4) / f32(PSI_SCAN_SAMPLES);
    var found = false;
    var best_a = 0.0; var best_b = 0.0; var best_fa = 0.0;
    var closest = lo; var closest_f = 3.0e38;
    var a = lo;
    var fa = residual_value(a, dbeta, p, d, v);
    for (var i = 1; i <= PSI_SCAN_SAMPLES; i++) {
        let b = lo + h * f32(i);
        let fb = residual_value(b, dbeta, p, d, v);
        if (abs(fb) < closest_f) { closest = b; closest_f = abs(fb); }
        if (abs(fa) < 1e30 && abs(fb) < 1e30 && ((fa <= 0.0) != (fb <= 0.0))) {
            let dist = abs(0.5 * (a + b) - psi0);
            if (!found || dist < abs(0.5 * (best_a + best_b) - psi0)) {
                found = true; best_a = a; best_b = b; best_fa = fa;
            }
        }
        a = b; fa = fb;
    }
    if (found) { return bisect(dbeta, p, d, v, best_a, best_b, best_fa); }
    return Root(golden_min_abs(dbeta, p, d, v, closest - h, closest + h), false);
}

// mirrors qprop_psi_start(): max(atan2(Ua, Ut), β + δβ − α₀)
fn qprop_start(dbeta: f32, p: Panel, d: Design, v: f32) -> f32 {
    if (p.kind == KIND_TABLE) { return max(atan2_f(v, d.omega * p.r), p.beta + dbeta - p.alpha0); } // tables
    return max(atan2_f(v, d.omega * p.r), p.beta + dbeta + p.cl0 / p.cla);
}

// mirrors solve_section() from PsiStart::Qprop, the sweep's only start (PsiCache::cold): every
// evaluation solves from QPROP's psi0, so the loads are a function of (dbeta, V) alone.
fn solve_section(dbeta: f32, p: Panel, d: Design, v: f32) -> Solution {
    let q = qprop_start(dbeta, p, d, v);
    let n = newton(dbeta, p, d, v, q);
    if (n.ok) { return n.sol; }
    let r = bracket_psi(dbeta, p, d, v, q);
    return eval_at(r.psi, dbeta, p, d, v, r.converged);
}

// ---- blade — mirrors Blade::loads with a cold PsiCache (Blade::solve_lanes) ------------------

struct Loads {
    thrust: f32, torque: f32, moment: f32, dmoment: f32, dthrust: f32, dtorque: f32,
    unconverged: u32, reversed: u32,
}

fn blade_loads(d: Design, v: f32, dbeta: f32) -> Loads {
    var out = Loads(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0u, 0u);
    for (var i = 0u; i < d.n_panels; i++) {
        let p = panels[d.panel_offset + i];
        let s = solve_section(dbeta, p, d, v);
        if (!s.converged) { out.unconverged += 1u; }
        if (s.reversed) { out.reversed += 1u; }
        out.thrust += d.blades * s.fa * p.dr;
        out.torque += d.blades * s.ft * p.r * p.dr;
        out.moment += s.dm * p.dr;
        out.dmoment += s.ddm * p.dr;
        out.dthrust += d.blades * s.dfa * p.dr;
        out.dtorque += d.blades * s.dft * p.r * p.dr;
    }
    if (d.mass == 1u) {
        let m = inertial(d, dbeta);
        out.moment += m.x + m.z;
        out.dmoment += m.y + m.w;
    }
    return out;
}

// The loads whose moment is M − goal (solve_moment's evaluation).
fn trim_loads(d: Design, v: f32, dbeta: f32, goal: f32) -> Loads {
    var l = blade_loads(d, v, dbeta);
    l.moment -= goal;
    return l;
}

// mirrors BladeMass::inertial_moment, per panel (the CPU sums the same terms by angle sums in
// BladeMass::moments): (M_ctm, dM_ctm/dδβ, M_cw, dM_cw/dδβ) at dbeta.
fn inertial(d: Design, dbeta: f32) -> vec4<f32> {
    let w2 = d.omega * d.omega;
    var out = vec4<f32>(0.0, 0.0, 0.0, 0.0);
    for (var i = 0u; i < d.n_panels; i++) {
        let p = panels[d.panel_offset + i];
        let k = w2 * p.inertia_diff * p.dr;
        let theta = p.beta + dbeta;
        let sc = sincos_f(theta);
        out.x -= k * sc.x * sc.y;
        out.y -= k * sincos_f(2.0 * theta).y;
    }
    let k = d.counterweight_k * w2;
    let s2 = sincos_f(2.0 * (d.counterweight_angle + dbeta));
    out.z = -k * s2.x;
    out.w = -2.0 * k * s2.y;
    return out;
}

fn moment_scale(d: Design, v: f32) -> f32 {
    let q_tip = 0.5 * d.rho * (d.omega * d.tip_radius) * (d.omega * d.tip_radius) + 0.5 * d.rho * v * v;
    var s = 0.0;
    for (var i = 0u; i < d.n_panels; i++) {
        let p = panels[d.panel_offset + i];
        s += q_tip * p.chord * p.chord * p.dr;
    }
    return s;
}

// ---- trim — mirrors solve_trim (same search, f32 tolerances, fixed iteration bound) ------------

const TRIM_MAX_ITERS: u32 = 60u;
const TRIM_TOL: f32 = 1e-6;
// The first-order accept step, the CPU's TrimSettings::accept_step (1e-5 rad, 170 f32 ulps of δβ
// near 1 rad). Not wider: with blade mass the CTM slope makes the Newton step across a small jump of
// M (a section switching to the stall branch) short, and a step the CPU brackets but the GPU accepts
// lands on one side of the jump instead of the mix (the massed space's design 370 at J 1.35: a jump of
// 7.3e-7 N·m on a slope of −0.053 N·m/rad, a 1.2e-5 rad step).
const TRIM_ACCEPT: f32 = 1e-5;
const TRIM_SEARCH_STEP: f32 = 0.0872664626; // 5 deg

fn classify(l: Loads, status: u32) -> u32 {
    if (l.unconverged > 0u) { return STATUS_NOT_CONVERGED; }
    if (status == STATUS_OK && l.reversed > 0u) { return STATUS_REVERSED; }
    return status;
}

fn finish(x: f32, l: Loads, status: u32, n: u32) -> PointOut {
    return PointOut(x, l.thrust, l.torque, l.moment, l.dmoment, classify(l, status), l.reversed, n, 0.0, 0.0, x, x);
}

struct Rest { x: f32, l: Loads }

// mirrors balance(): the zero of the moment interpolated across a closed bracket, loads to match.
fn balance(a: f32, la: Loads, b: f32, lb: Loads) -> Rest {
    var w = la.moment / (la.moment - lb.moment);
    if (!(abs(w) < 1e30)) { w = 0.5; }
    w = clamp(w, 0.0, 1.0);
    let l = Loads(
        mix(la.thrust, lb.thrust, w), mix(la.torque, lb.torque, w), mix(la.moment, lb.moment, w),
        mix(la.dmoment, lb.dmoment, w), mix(la.dthrust, lb.dthrust, w), mix(la.dtorque, lb.dtorque, w),
        max(la.unconverged, lb.unconverged), max(la.reversed, lb.reversed));
    return Rest(mix(a, b, w), l);
}

// mirrors solve_moment: M(δβ) = goal (0: the trim; ±M_f: the dead band's edges).
fn solve_trim(d: Design, v: f32, start: f32, goal: f32) -> PointOut {
    var x = clamp(start, d.stop_min, d.stop_max);
    var n = 1u;
    var l = trim_loads(d, v, x, goal);
    let m_floor = 1e-7 * moment_scale(d, v);
    var has_lo = false; var lo = 0.0; var lo_l = l;
    var has_hi = false; var hi = 0.0; var hi_l = l;
    var w1 = 1e30; var w2 = 1e30; // bracket widths one and two steps ago
    loop {
        if (n >= TRIM_MAX_ITERS) { break; }
        let m = l.moment;
        let dm = l.dmoment;
        if (!(abs(m) < 1e30)) { break; }
        if (abs(m) <= m_floor && dm < 0.0) { return finish(x, l, STATUS_OK, n); }
        let step0 = -m / dm;
        let landing = x + step0;
        let inside = landing >= d.stop_min && landing <= d.stop_max && (!has_lo || landing > lo) && (!has_hi || landing < hi);
        if (dm < 0.0 && abs(step0) < TRIM_ACCEPT && inside && l.unconverged == 0u) {
            var c = l;
            c.thrust = l.thrust + step0 * l.dthrust;
            c.torque = l.torque + step0 * l.dtorque;
            c.moment = l.moment + step0 * dm;
            return finish(landing, c, STATUS_OK, n);
        }
        if (m > 0.0) { has_lo = true; lo = x; lo_l = l; } else { has_hi = true; hi = x; hi_l = l; }
        var next = x;
        if (has_lo && has_hi && lo < hi) {
            let newton_x = x - m / dm;
            let width = hi - lo;
            let slow = width > 0.5 * w2;
            w2 = w1; w1 = width;
            if (dm < 0.0 && newton_x > lo && newton_x < hi && !slow) { next = newton_x; } else { next = 0.5 * (lo + hi); }
        } else {
            var newton_step = 3.0e38;
            if (dm < 0.0) { newton_step = abs(m / dm); }
            if (m > 0.0) {
                if (x >= d.stop_max) { return finish(x, l, STATUS_STOP_MAX, n); }
                next = min(x + min(newton_step, TRIM_SEARCH_STEP), d.stop_max);
            } else {
                if (x <= d.stop_min) { return finish(x, l, STATUS_STOP_MIN, n); }
                next = max(x - min(newton_step, TRIM_SEARCH_STEP), d.stop_min);
            }
        }
        let step = next - x;
        let closed = has_lo && has_hi && abs(hi - lo) < TRIM_TOL;
        x = next;
        n += 1u;
        l = trim_loads(d, v, x, goal);
        // A small step onto a stop is not convergence: the next pass decides whether the blade rests there.
        let strictly_inside = x > d.stop_min && x < d.stop_max;
        if (closed || (abs(step) < TRIM_TOL && l.dmoment < 0.0 && strictly_inside)) {
            if (has_lo && has_hi) {
                // The last point narrows the bracket; if closed, rest where the interpolated moment is zero.
                if (l.moment > 0.0) { lo = x; lo_l = l; } else if (l.moment <= 0.0) { hi = x; hi_l = l; }
                if (abs(hi - lo) < TRIM_TOL) {
                    let b = balance(lo, lo_l, hi, hi_l);
                    return finish(b.x, b.l, STATUS_OK, n);
                }
            }
            return finish(x, l, STATUS_OK, n);
        }
    }
    var out = finish(x, l, STATUS_OK, n);
    out.status = STATUS_NOT_CONVERGED;
    return out;
}

// A point the trim history forgets: not converged off the stops (solve_points_with).
fn clears_history(d: Design, r: PointOut) -> bool {
    return r.status == STATUS_NOT_CONVERGED && r.dbeta > d.stop_min && r.dbeta < d.stop_max;
}

// The trim start of a design's point q from its points q − 1, q − 2 (solved by the previous
// dispatches): the last δβ, extrapolated along V when the last trimmed — mirrors the history of
// solve_points_with (cleared by a point that did not converge off the stops, restarted by one on
// a stop).
fn trim_start(d: Design, q: u32, v: f32) -> f32 {
    if (q == 0u) { return 0.0; }
    let r1 = results[d.point_offset + q - 1u];
    if (clears_history(d, r1)) { return 0.0; }
    if (r1.status != STATUS_OK || q < 2u) { return r1.dbeta; }
    let r2 = results[d.point_offset + q - 2u];
    let v1 = points[d.point_offset + q - 1u].v;
    let v0 = points[d.point_offset + q - 2u].v;
    if (clears_history(d, r2) || v1 == v0) { return r1.dbeta; }
    let start = r1.dbeta + (r1.dbeta - r2.dbeta) * (v - v1) / (v1 - v0);
    if (!(abs(start) < 1e30)) { return 0.0; }
    return start;
}

// Per point (QPROP's linear sections, whose trim is unique): every point trims from δβ = 0 on its
// own. Per design (tabulated polars, whose moment curves can hold several stable trims): one
// dispatch per J, each invocation one design's point j_index, trimmed from the design's previous
// points as the CPU path does (solve_speeds), so the trim continuous in J is the one taken.
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let local_index = gid.y * params.row_stride + gid.x;
    if (local_index >= params.n_points) { return; }
    var index = params.point_offset + local_index;
    var design = 0u;
    var start = 0.0;
    if (params.per_design == 1u) {
        design = index;
        let dd = designs[design];
        if (params.j_index >= dd.n_points) { return; }
        index = dd.point_offset + params.j_index;
        start = trim_start(dd, params.j_index, points[index].v);
    } else {
        design = points[index].design;
    }
    let pt = points[index];
    let d = designs[design];
    var r: PointOut;
    if (d.mode == MODE_FREE) {
        // The trim, then (with friction) the dead band's edges M = +M_f and M = −M_f from it (dead_band):
        // one call site, so the trim is compiled once.
        for (var k = 0u; k < 3u; k++) {
            var goal = 0.0;
            var x0 = start;
            if (k > 0u) {
                if (!(d.friction > 0.0)) { break; }
                x0 = r.dbeta;
                goal = select(-d.friction, d.friction, k == 1u);
            }
            let e = solve_trim(d, pt.v, x0, goal);
            if (k == 0u) { r = e; } else if (k == 1u) { r.band_lo = e.dbeta; } else { r.band_hi = e.dbeta; }
        }
    } else {
        let l = blade_loads(d, pt.v, d.dbeta_fixed);
        r = finish(d.dbeta_fixed, l, STATUS_OK, 1u);
    }
    if (d.mass == 1u) {
        let m = inertial(d, r.dbeta);
        r.ctm = m.x;
        r.counterweight = m.z;
    }
    results[index] = r;
}
