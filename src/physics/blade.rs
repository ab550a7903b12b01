//! A discretised blade and its integrated loads (docs/physics.md §3–4): thrust, torque, and the pitching
//! moment about the pivot with its exact derivative dM/dδβ (ψ follows δβ implicitly).

use super::airfoil::{LinearConsts, SectionModel};
use super::lanes::{F64x8, Kernel, Portable, SimdKernel, LANES, M8};
use super::mass::{ctm_per_span, BladeMass, InertialMoments};
use super::real::Mask;
use super::section::{
    bracket_section, newton_lanes, newton_section, qprop_psi_start, section_state, solve_section,
    Condition, Panel, PsiStart, ScanMemo, SectionSolution,
};
use std::sync::OnceLock;

/// A blade on its integration panels, with the section model of each panel.
#[derive(Clone, Debug)]
pub struct Blade<A> {
    /// Integration panels, root to tip.
    pub panels: Vec<Panel>,
    /// Section model of each panel (same length as `panels`).
    pub airfoils: Vec<A>,
    /// Blade count B.
    pub blades: u32,
    /// Tip radius R [m].
    pub tip_radius: f64,
    /// The blade's mass model (docs/physics.md §4b); `None` is the aerodynamic-only model.
    pub mass: Option<std::sync::Arc<BladeMass>>,
    /// The batched solve's constants of each group of eight panels (linear sections only), gathered
    /// at the first batched evaluation: a trim evaluates one blade many times, and gathering (or
    /// checking a kept copy against the sections, as a cache keyed by them did) took 4 % of a
    /// default-section sweep. The sections must not change after that (nothing changes them; debug
    /// builds check it).
    lane_groups: OnceLock<Vec<LinearConsts<F64x8>>>,
}

impl<A> Blade<A> {
    /// A blade of `panels` with the section model `airfoils` of each, no mass model.
    pub fn new(panels: Vec<Panel>, airfoils: Vec<A>, blades: u32, tip_radius: f64) -> Self {
        Blade {
            panels,
            airfoils,
            blades,
            tip_radius,
            mass: None,
            lane_groups: OnceLock::new(),
        }
    }
}

/// Panels of an `n`-panel blade that go through the batched solve: all but a lone leftover (one
/// section on its own is cheaper than a group padded to eight lanes).
fn batched_count(n: usize) -> usize {
    if n % LANES == 1 {
        n - 1
    } else {
        n
    }
}

/// The constants of each group of eight of the first `count` sections (the last group padded with
/// its last section).
fn gather_groups<A: SectionModel>(airfoils: &[A], count: usize) -> Vec<LinearConsts<F64x8>> {
    let linear = |i: usize| {
        airfoils[i]
            .linear()
            .expect("the batched solve takes linear sections only")
    };
    (0..count)
        .step_by(LANES)
        .map(|i0| {
            let used = (count - i0).min(LANES);
            LinearConsts::gather(std::array::from_fn(|l| linear(i0 + l.min(used - 1))))
        })
        .collect()
}

/// Integrated loads of the rotor at one condition and blade rotation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Loads {
    /// Thrust T, all blades [N].
    pub thrust: f64,
    /// Torque Q, all blades [N·m].
    pub torque: f64,
    /// Pitching moment of one blade about its pivot, nose-up positive [N·m]: aerodynamic plus the
    /// inertial moments of §4b.
    pub moment: f64,
    /// dM/dδβ [N·m/rad] (zero unless derivatives were asked for; the inertial part always).
    pub dmoment_ddbeta: f64,
    /// The inertial parts of `moment` (zero without a mass model).
    pub inertial: InertialMoments,
    /// dT/dδβ [N/rad] (zero unless derivatives were asked for).
    pub dthrust_ddbeta: f64,
    /// dQ/dδβ [N·m/rad] (zero unless derivatives were asked for).
    pub dtorque_ddbeta: f64,
    /// Panels whose ψ solve did not converge.
    pub unconverged_sections: u32,
    /// Panels with reversed wake flow (λw ≤ 0).
    pub reversed_sections: u32,
}

/// One panel's solved state, for the radial dump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionRecord {
    /// Radius [m].
    pub r: f64,
    /// Chord [m].
    pub chord: f64,
    /// Total blade angle β + δβ [rad].
    pub beta: f64,
    /// Angle of attack [rad].
    pub alpha: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Drag coefficient.
    pub cd: f64,
    /// Moment coefficient about the a.c.
    pub cm: f64,
    /// Resultant velocity [m/s].
    pub w: f64,
    /// Reynolds number.
    pub re: f64,
    /// Mach number.
    pub mach: f64,
    /// Thrust per unit radius, all blades [N/m].
    pub dt_dr: f64,
    /// Torque per unit radius, all blades [N].
    pub dq_dr: f64,
    /// Aerodynamic pivot moment per unit radius, one blade [N].
    pub dm_dr: f64,
    /// Centrifugal twisting moment per unit radius, one blade [N] (0 without a mass model).
    pub dm_ctm_dr: f64,
    /// ψ solve converged.
    pub converged: bool,
    /// Reversed wake flow.
    pub reversed: bool,
}

/// Reusable per-panel ψ roots: warm starts between evaluations at nearby conditions. With the
/// derivative, the start is predicted to first order in the change of δβ.
///
/// Where a section has several roots (a tip section near the fold where its two roots merge and
/// vanish, a section straddling QPROP's stall switch, where lift and drag jump), a warm start follows
/// the root it came from while QPROP's ψ₀ may lead to the other: the loads then depend on the
/// evaluations before, not only on (δβ, condition). [`PsiCache::cold`] keeps nothing, for callers that
/// need every evaluation to be QPROP's own solve.
#[derive(Clone, Debug, Default)]
pub struct PsiCache {
    /// Each panel's last solve.
    roots: Vec<CachedRoot>,
    /// Each panel's last ψ scan (the δβ-free part, for the next scan at the same condition).
    scans: Vec<ScanMemo>,
    /// How evaluations start.
    mode: CacheMode,
    /// The kernel of the batched (eight-lane) solve.
    kernel: SimdKernel,
}

/// How a [`PsiCache`] starts each evaluation's sections.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum CacheMode {
    /// From the previous evaluation's roots (predicted), wherever they came from.
    #[default]
    Warm,
    /// QPROP's own root: from ψ₀, or from a robust cold root of the same speed (an anchor).
    Cold,
    /// From ψ₀ at every evaluation (the reference the anchored starts are checked against).
    StrictlyCold,
}

#[derive(Clone, Copy, Debug)]
enum CachedRoot {
    /// Nothing usable: start from QPROP's ψ₀.
    Cold,
    /// A root ψ at (δβ, V), with its slopes dψ/dδβ (exact) and dψ/dV (from the previous speed).
    Root {
        psi: f64,
        dpsi_ddbeta: f64,
        dbeta: f64,
        v: f64,
        dpsi_dv: f64,
    },
    /// No root existed; the closest approach ψ.
    NoRoot(f64),
    /// A cold cache's robust root from QPROP's ψ₀ at (δβ, V), with dψ/dδβ and its stall state: a later
    /// evaluation at the same V and nearby δβ may start from it (see [`PsiCache::cold`]).
    Anchor {
        psi: f64,
        dpsi_ddbeta: f64,
        dbeta: f64,
        v: f64,
        stalled: bool,
    },
}

/// Largest |Δδβ| [rad] from an anchor at which a cold cache starts from it.
const ANCHOR_WINDOW: f64 = 0.02;
/// Largest distance [rad] of the root found from an anchor to its first-order prediction.
const ANCHOR_TOL: f64 = 1e-3;

/// The start a cold cache's entry gives a section at (δβ, condition), if it is an anchor within
/// reach (see [`PsiCache::cold`]): the predicted root and the anchor's stall state.
fn anchored_start(
    root: CachedRoot,
    mode: CacheMode,
    c: &Condition,
    dbeta: f64,
) -> Option<(f64, bool)> {
    match root {
        CachedRoot::Anchor {
            psi,
            dpsi_ddbeta,
            dbeta: at,
            v,
            stalled,
        } if mode == CacheMode::Cold && v == c.v_axial && (dbeta - at).abs() <= ANCHOR_WINDOW => {
            Some((psi + dpsi_ddbeta * (dbeta - at), stalled))
        }
        _ => None,
    }
}

/// Whether the root Newton found from an anchored start is the anchor's continuation.
fn continues_anchor(s: &SectionSolution, pred: f64, stalled: bool) -> bool {
    s.converged && !s.reversed && s.stalled == stalled && (s.psi - pred).abs() <= ANCHOR_TOL
}

/// A warm cache's start from its entry at (δβ, V): the root predicted to first order in δβ and V,
/// QPROP's ψ₀, or the last closest approach.
fn warm_start(root: CachedRoot, dbeta: f64, v_now: f64) -> PsiStart {
    match root {
        CachedRoot::Cold | CachedRoot::Anchor { .. } => PsiStart::Qprop,
        CachedRoot::Root {
            psi,
            dpsi_ddbeta,
            dbeta: at,
            v,
            dpsi_dv,
        } => PsiStart::Warm(psi + dpsi_ddbeta * (dbeta - at) + dpsi_dv * (v_now - v)),
        CachedRoot::NoRoot(psi) => PsiStart::NoRoot(psi),
    }
}

/// A warm cache's entry after solve `sol` from entry `prev`: the root with dψ/dV from the last root
/// at another speed (corrected for the change of δβ), or the closest approach.
fn warm_entry(prev: CachedRoot, sol: &SectionSolution, dbeta: f64, v_now: f64) -> CachedRoot {
    match (sol.converged, sol.reversed) {
        (true, false) => {
            let dpsi_dv = match prev {
                CachedRoot::Root { v, dpsi_dv, .. } if v == v_now => dpsi_dv,
                CachedRoot::Root {
                    psi,
                    dpsi_ddbeta,
                    dbeta: at,
                    v,
                    ..
                } => (sol.psi - psi - dpsi_ddbeta * (dbeta - at)) / (v_now - v),
                _ => 0.0,
            };
            CachedRoot::Root {
                psi: sol.psi,
                dpsi_ddbeta: sol.dpsi_ddbeta,
                dbeta,
                v: v_now,
                dpsi_dv: if dpsi_dv.is_finite() { dpsi_dv } else { 0.0 },
            }
        }
        (true, true) => CachedRoot::Cold,
        (false, _) => CachedRoot::NoRoot(sol.psi),
    }
}

/// A cold cache's entry after a solve from QPROP's ψ₀: an anchor where Newton's path was robust
/// (only solves with dψ/dδβ can be), else nothing.
fn cold_entry(s: &SectionSolution, dbeta: f64, v: f64) -> CachedRoot {
    if s.robust && s.converged && !s.reversed {
        CachedRoot::Anchor {
            psi: s.psi,
            dpsi_ddbeta: s.dpsi_ddbeta,
            dbeta,
            v,
            stalled: s.stalled,
        }
    } else {
        CachedRoot::Cold
    }
}

impl PsiCache {
    /// An empty cache: the next evaluation starts every panel from QPROP's own ψ₀.
    pub fn new() -> Self {
        Self::default()
    }
    /// A cache that stays cold: every evaluation gives every section the root QPROP's own ψ₀ leads to,
    /// so the loads are a function of (δβ, condition) alone, whatever was evaluated before (the sweep's
    /// choice: its GPU twin, which takes another path to the same trim, then lands on the same roots).
    /// To save Newton iterations a later evaluation at the same speed and within 0.02 rad of δβ starts
    /// from the cold root (predicted by dψ/dδβ) when Newton's path from ψ₀ to it was robust — every
    /// iterate on one side of the stall switch and every slope of the root's sign and at least a
    /// quarter of its size, so the path moves continuously with δβ — and the root found is the
    /// continuation (same stall state, within 1e-3 rad of the prediction); otherwise it solves from ψ₀
    /// again. tests/anchored_starts.rs checks that this gives the pure cold results on the shipped
    /// spaces, tests/lanes.rs that it gives fresh one-section solves along a trim-like sequence.
    pub fn cold() -> Self {
        PsiCache {
            roots: Vec::new(),
            scans: Vec::new(),
            mode: CacheMode::Cold,
            kernel: SimdKernel::Auto,
        }
    }
    /// A cold cache that never starts from an anchor: every section solved from QPROP's ψ₀ at every
    /// evaluation (the reference for [`PsiCache::cold`]'s anchored starts).
    pub fn strictly_cold() -> Self {
        PsiCache {
            roots: Vec::new(),
            scans: Vec::new(),
            mode: CacheMode::StrictlyCold,
            kernel: SimdKernel::Auto,
        }
    }
    /// The same cache with its batched solve on `kernel` (default: [`SimdKernel::Auto`]).
    pub fn with_kernel(self, kernel: SimdKernel) -> Self {
        PsiCache { kernel, ..self }
    }
    /// Forget the warm starts.
    pub fn clear(&mut self) {
        self.roots.clear();
    }
}

impl<A: SectionModel> Blade<A> {
    /// [`Blade::solve_lanes`] compiled for AVX2 where the CPU has it (the AVX2 kernel: two 256-bit
    /// instructions per eight-lane operation). The same operations in the same order, none fused, so the results
    /// are bit for bit those of the SSE2 build.
    fn solve_lanes_on_best_kernel<const N: usize>(
        &self,
        c: &Condition,
        dbeta: f64,
        cache: &mut PsiCache,
        count: usize,
        add: &mut impl FnMut(usize, SectionSolution),
    ) {
        #[cfg(target_arch = "x86_64")]
        if cache.kernel.avx2() {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { self.solve_lanes_avx2::<N>(c, dbeta, cache, count, add) };
            return;
        }
        self.solve_lanes::<N, Portable>(c, dbeta, cache, count, add)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn solve_lanes_avx2<const N: usize>(
        &self,
        c: &Condition,
        dbeta: f64,
        cache: &mut PsiCache,
        count: usize,
        add: &mut impl FnMut(usize, SectionSolution),
    ) {
        self.solve_lanes::<N, super::lanes::Avx2>(c, dbeta, cache, count, add)
    }

    /// A cold cache's evaluation of a blade of linear sections, eight panels at a time (the last
    /// group padded with copies of the last panel, whose results are dropped): anchored lanes first
    /// (see [`PsiCache::cold`]), then every other lane from QPROP's ψ₀, a lane whose Newton fails
    /// falling back to the one-section solve. `add` receives each panel's solution in panel order.
    #[inline(always)]
    fn solve_lanes<const N: usize, K: Kernel>(
        &self,
        c: &Condition,
        dbeta: f64,
        cache: &mut PsiCache,
        count: usize,
        add: &mut impl FnMut(usize, SectionSolution),
    ) {
        let n = count;
        let groups = self
            .lane_groups
            .get_or_init(|| gather_groups(&self.airfoils, n));
        debug_assert!(*groups == gather_groups(&self.airfoils, n));
        for i0 in (0..n).step_by(LANES) {
            let used = (n - i0).min(LANES);
            let idx: [usize; LANES] = std::array::from_fn(|l| i0 + l.min(used - 1));
            let panels = Panel::<F64x8<K>>::gather(std::array::from_fn(|l| &self.panels[idx[l]]));
            let linear = groups[i0 / LANES].on_kernel::<K>();
            let mut found: [Option<SectionSolution>; LANES] = [None; LANES];
            let mut out = [None; LANES];
            let mut anchored = M8::<K>::splat(false);
            let mut starts = [(0.0, false); LANES];
            for (l, start) in starts.iter_mut().enumerate().take(used) {
                if let Some(s) = anchored_start(cache.roots[i0 + l], cache.mode, c, dbeta) {
                    anchored.set(l, true);
                    *start = s;
                }
            }
            if anchored.any() {
                let pred = F64x8::from_fn(|l| starts[l].0);
                newton_lanes::<N, _, _>(dbeta, &panels, c, &linear, pred, anchored, &mut out);
                for l in (0..used).filter(|&l| anchored.get(l)) {
                    let (pred, stalled) = starts[l];
                    found[l] = out[l].filter(|s| continues_anchor(s, pred, stalled));
                }
            }
            let cold = M8::from_fn(|l| l < used && found[l].is_none());
            if cold.any() {
                let start = qprop_psi_start(dbeta, &panels, c, &linear);
                newton_lanes::<N, _, _>(dbeta, &panels, c, &linear, start, cold, &mut out);
                for l in (0..used).filter(|&l| cold.get(l)) {
                    let i = i0 + l;
                    let s = out[l].unwrap_or_else(|| {
                        let (p, af) = (&self.panels[i], &self.airfoils[i]);
                        bracket_section::<N, A>(dbeta, p, c, af, &mut cache.scans[i])
                    });
                    cache.roots[i] = cold_entry(&s, dbeta, c.v_axial);
                    found[l] = Some(s);
                }
            }
            for (l, s) in found.iter().enumerate().take(used) {
                add(i0 + l, s.expect("every used lane is solved"));
            }
        }
    }

    /// Panel `i` on its own: from an anchor or QPROP's ψ₀ (cold caches), or from the cache's last
    /// root (warm), the cache refreshed.
    fn solve_one<const N: usize>(
        &self,
        i: usize,
        c: &Condition,
        dbeta: f64,
        cache: &mut PsiCache,
    ) -> SectionSolution {
        let (p, af) = (&self.panels[i], &self.airfoils[i]);
        let prev = cache.roots[i];
        if cache.mode == CacheMode::Warm {
            let sol = solve_section::<N, A>(dbeta, p, c, af, warm_start(prev, dbeta, c.v_axial));
            cache.roots[i] = warm_entry(prev, &sol, dbeta, c.v_axial);
            return sol;
        }
        // Newton alone from an anchor: a failed or foreign root goes to the cold solve.
        if let Some((pred, stalled)) = anchored_start(prev, cache.mode, c, dbeta) {
            let s = newton_section::<N, A>(dbeta, p, c, af, pred);
            if let Some(s) = s.filter(|s| continues_anchor(s, pred, stalled)) {
                return s;
            }
        }
        // solve_section from QPROP's ψ₀, its scan kept in the cache.
        let q = qprop_psi_start(dbeta, p, c, af);
        let s = newton_section::<N, A>(dbeta, p, c, af, q)
            .unwrap_or_else(|| bracket_section::<N, A>(dbeta, p, c, af, &mut cache.scans[i]));
        cache.roots[i] = cold_entry(&s, dbeta, c.v_axial);
        s
    }

    /// Sum of q·c²·dr over the panels with q at the tip [N·m]: the scale of the pivot moment.
    pub fn moment_scale(&self, c: &Condition) -> f64 {
        let q_tip =
            0.5 * c.rho * (c.omega * c.tip_radius).powi(2) + 0.5 * c.rho * c.v_axial.powi(2);
        self.panels
            .iter()
            .map(|p| q_tip * p.chord * p.chord * p.dr)
            .sum()
    }

    /// Integrated loads at blade rotation `dbeta` [rad]. With `cache` holding roots from a previous
    /// call, each panel starts there (else from QPROP's ψ₀), and the cache is refreshed.
    /// `with_derivative` also returns dM/dδβ (ψ following δβ); `sections` (if given) receives the
    /// radial dump, each panel's state evaluated exactly at its root.
    pub fn loads(
        &self,
        c: &Condition,
        dbeta: f64,
        cache: Option<&mut PsiCache>,
        with_derivative: bool,
        mut sections: Option<&mut Vec<SectionRecord>>,
    ) -> Loads {
        let n = self.panels.len();
        let mut local = PsiCache::default();
        let cache = cache.unwrap_or(&mut local);
        let warm = cache.roots.len() == n;
        if !warm {
            cache.roots.clear();
            cache.roots.resize(n, CachedRoot::Cold);
        }
        if cache.scans.len() != n {
            cache.scans.clear();
            cache.scans.resize_with(n, ScanMemo::default);
        }
        if let Some(s) = sections.as_deref_mut() {
            s.clear();
        }
        let b = self.blades as f64;
        let mut out = Loads::default();
        let mut add = |i: usize, sol: SectionSolution| {
            let (p, af) = (&self.panels[i], &self.airfoils[i]);
            out.unconverged_sections += u32::from(!sol.converged);
            out.reversed_sections += u32::from(sol.reversed);
            out.thrust += b * sol.fa * p.dr;
            out.torque += b * sol.ft * p.r * p.dr;
            out.moment += sol.dm * p.dr;
            out.dmoment_ddbeta += sol.ddm_ddbeta * p.dr;
            out.dthrust_ddbeta += b * sol.dfa_ddbeta * p.dr;
            out.dtorque_ddbeta += b * sol.dft_ddbeta * p.r * p.dr;
            if let Some(s) = sections.as_deref_mut() {
                let st = section_state(sol.psi, dbeta, p, c, af);
                s.push(SectionRecord {
                    r: p.r,
                    chord: p.chord,
                    beta: p.beta + dbeta,
                    alpha: st.alpha,
                    cl: st.cl,
                    cd: st.cd,
                    cm: st.cm,
                    w: st.w,
                    re: st.re,
                    mach: st.mach,
                    dt_dr: b * st.fa,
                    dq_dr: b * st.ft * p.r,
                    dm_dr: st.dm,
                    dm_ctm_dr: self
                        .mass
                        .as_ref()
                        .map_or(0.0, |m| ctm_per_span(&m.panels[i], c.omega, p.beta + dbeta)),
                    converged: sol.converged,
                    reversed: st.reversed,
                });
            }
        };
        // Cold evaluations of linear sections go eight at a time; tables and warm starts one by one,
        // and so does a lone leftover panel (cheaper than a group padded to eight lanes).
        let mut first_single = 0;
        if cache.mode != CacheMode::Warm && self.airfoils.iter().all(|a| a.linear().is_some()) {
            let count = batched_count(n);
            if with_derivative {
                self.solve_lanes_on_best_kernel::<2>(c, dbeta, cache, count, &mut add);
            } else {
                self.solve_lanes_on_best_kernel::<1>(c, dbeta, cache, count, &mut add);
            }
            first_single = count;
        }
        for i in first_single..n {
            let sol = if with_derivative {
                self.solve_one::<2>(i, c, dbeta, cache)
            } else {
                self.solve_one::<1>(i, c, dbeta, cache)
            };
            add(i, sol);
        }
        if let Some(mass) = &self.mass {
            out.inertial = mass.moments(c.omega, dbeta);
            out.moment += out.inertial.ctm + out.inertial.counterweight;
            out.dmoment_ddbeta += out.inertial.dctm_ddbeta + out.inertial.dcounterweight_ddbeta;
        }
        out
    }
}
