//! Eight sections at once: [`F64x8`], a value per lane, with lane-wise arithmetic. The operations
//! come from a [`Kernel`]: [`Portable`] (plain arrays, which the compiler vectorises as it can: SSE2
//! pairs on baseline x86-64) or, inside code compiled for AVX2 after the CPU was checked, `Avx2`
//! (two 256-bit instructions per operation; see [`super::blade`]). Eight lanes rather than four:
//! the Newton iterations are one long dependent chain, and two independent four-lane chains
//! interleaved keep the CPU busy (a blade evaluation of 25 panels, on the 2.6 GHz Xeon this was
//! measured on: 12.7 µs one section at a time, 5.9 µs four lanes on these kernels, 4.8 µs eight).
//! Both kernels do the same IEEE operations in the same order and nothing is fused, so every lane
//! rounds exactly as scalar `f64` code doing the same operations would: they give the same bits.

// Cephes' constants are quoted as published, with more digits than an f64 holds (the compiler rounds
// them to the nearest f64), so they can be checked against the source.
#![allow(clippy::excessive_precision)]

use super::real::{Lanes, Mask, Real};
use std::marker::PhantomData;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes of a batched section solve.
pub const LANES: usize = 8;

/// Which kernel the batched section solve runs on: a setting its caller passes down (in
/// [`PsiCache`](super::blade::PsiCache), from the CPU backend's options), so two solves in one
/// process may differ. Both kernels give the same bits (tests/lanes.rs checks it), so this is a
/// diagnostic switch (`FREEPITCH_SIMD=portable` on the command line) and a benchmark axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SimdKernel {
    /// AVX2 where the CPU has it, else portable.
    #[default]
    Auto,
    /// The portable kernel even where the CPU has AVX2.
    Portable,
}

impl SimdKernel {
    /// Parses `auto` or `portable` (the values of `FREEPITCH_SIMD`).
    pub fn parse(text: &str) -> Option<SimdKernel> {
        match text {
            "auto" => Some(SimdKernel::Auto),
            "portable" => Some(SimdKernel::Portable),
            _ => None,
        }
    }

    /// Whether the batched solve runs on the AVX2 kernel: asked for (auto) and the CPU has AVX2.
    pub fn avx2(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            self == SimdKernel::Auto && std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// The kernel the batched solve runs on, for provenance: "avx2" or "portable".
    pub fn name(self) -> &'static str {
        if self.avx2() {
            "avx2"
        } else {
            "portable"
        }
    }
}

type V = [f64; LANES];
type U = [u64; LANES];

/// The lane-wise primitives of [`F64x8`]: f64 arithmetic, ordered compares giving all-ones masks,
/// blends, and the few integer operations on the bits that exp and ln need.
pub trait Kernel: Copy + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// a + b.
    fn add(a: V, b: V) -> V;
    /// a − b.
    fn sub(a: V, b: V) -> V;
    /// a · b.
    fn mul(a: V, b: V) -> V;
    /// a / b.
    fn div(a: V, b: V) -> V;
    /// √a.
    fn sqrt(a: V) -> V;
    /// a < b (false with a NaN).
    fn lt(a: V, b: V) -> U;
    /// a ≤ b.
    fn le(a: V, b: V) -> U;
    /// a > b.
    fn gt(a: V, b: V) -> U;
    /// a ≥ b.
    fn ge(a: V, b: V) -> U;
    /// a where m, else b.
    fn blend(m: U, a: V, b: V) -> V;
    /// Bitwise and.
    fn and(a: U, b: U) -> U;
    /// Bitwise or.
    fn or(a: U, b: U) -> U;
    /// Bitwise exclusive or.
    fn xor(a: U, b: U) -> U;
    /// Some lane nonzero.
    fn any(m: U) -> bool;
    /// Wrapping a − b.
    fn sub_u(a: U, b: U) -> U;
    /// a << 52.
    fn shl52(a: U) -> U;
    /// a >> 52 (logical).
    fn shr52(a: U) -> U;
    /// All ones where the sign bit of a is set.
    fn sign_set(a: U) -> U;
}

#[inline(always)]
fn to_mask(b: bool) -> u64 {
    if b {
        !0
    } else {
        0
    }
}

/// Plain arrays: correct everywhere, vectorised as far as the compiler manages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Portable;

impl Kernel for Portable {
    #[inline(always)]
    fn add(a: V, b: V) -> V {
        std::array::from_fn(|i| a[i] + b[i])
    }
    #[inline(always)]
    fn sub(a: V, b: V) -> V {
        std::array::from_fn(|i| a[i] - b[i])
    }
    #[inline(always)]
    fn mul(a: V, b: V) -> V {
        std::array::from_fn(|i| a[i] * b[i])
    }
    #[inline(always)]
    fn div(a: V, b: V) -> V {
        std::array::from_fn(|i| a[i] / b[i])
    }
    #[inline(always)]
    fn sqrt(a: V) -> V {
        std::array::from_fn(|i| a[i].sqrt())
    }
    #[inline(always)]
    fn lt(a: V, b: V) -> U {
        std::array::from_fn(|i| to_mask(a[i] < b[i]))
    }
    #[inline(always)]
    fn le(a: V, b: V) -> U {
        std::array::from_fn(|i| to_mask(a[i] <= b[i]))
    }
    #[inline(always)]
    fn gt(a: V, b: V) -> U {
        std::array::from_fn(|i| to_mask(a[i] > b[i]))
    }
    #[inline(always)]
    fn ge(a: V, b: V) -> U {
        std::array::from_fn(|i| to_mask(a[i] >= b[i]))
    }
    #[inline(always)]
    fn blend(m: U, a: V, b: V) -> V {
        std::array::from_fn(|i| f64::from_bits((a[i].to_bits() & m[i]) | (b[i].to_bits() & !m[i])))
    }
    #[inline(always)]
    fn and(a: U, b: U) -> U {
        std::array::from_fn(|i| a[i] & b[i])
    }
    #[inline(always)]
    fn or(a: U, b: U) -> U {
        std::array::from_fn(|i| a[i] | b[i])
    }
    #[inline(always)]
    fn xor(a: U, b: U) -> U {
        std::array::from_fn(|i| a[i] ^ b[i])
    }
    #[inline(always)]
    fn any(m: U) -> bool {
        m.iter().fold(0, |a, &b| a | b) != 0
    }
    #[inline(always)]
    fn sub_u(a: U, b: U) -> U {
        std::array::from_fn(|i| a[i].wrapping_sub(b[i]))
    }
    #[inline(always)]
    fn shl52(a: U) -> U {
        std::array::from_fn(|i| a[i] << 52)
    }
    #[inline(always)]
    fn shr52(a: U) -> U {
        std::array::from_fn(|i| a[i] >> 52)
    }
    #[inline(always)]
    fn sign_set(a: U) -> U {
        std::array::from_fn(|i| to_mask(a[i] >> 63 == 1))
    }
}

/// AVX2 instructions on 256-bit registers, two per eight-lane operation. Only for code entered after
/// checking the CPU (`is_x86_feature_detected!("avx2")`), and fast only where compiled with AVX2
/// enabled (`#[target_feature(enable = "avx2")]`): the solve uses it in `Blade::solve_lanes_avx2`
/// alone, and the kernel-equality unit test behind the same check.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2_kernel {
    use super::{Avx2, Kernel, U, V};
    use std::arch::x86_64::*;
    use std::mem::transmute;

    // SAFETY (every function below): the arrays and the register pairs are 64 bytes of plain bits,
    // so the by-value transmutes are sound; the intrinsics need AVX/AVX2, and every use of this
    // kernel is reached only after `is_x86_feature_detected!("avx2")` (see `Avx2`).
    type P = [__m256d; 2];
    type I = [__m256i; 2];
    #[inline(always)]
    fn pd(a: V) -> P {
        unsafe { transmute::<V, P>(a) }
    }
    #[inline(always)]
    fn si(a: U) -> I {
        unsafe { transmute::<U, I>(a) }
    }
    #[inline(always)]
    fn v(a: P) -> V {
        unsafe { transmute::<P, V>(a) }
    }
    #[inline(always)]
    fn u(a: I) -> U {
        unsafe { transmute::<I, U>(a) }
    }
    #[inline(always)]
    fn m(a: P) -> U {
        unsafe { transmute::<P, U>(a) }
    }
    macro_rules! two {
        ($f:path, $($x:expr),*) => {
            [unsafe { $f($($x[0]),*) }, unsafe { $f($($x[1]),*) }]
        };
    }

    impl Kernel for Avx2 {
        #[inline(always)]
        fn add(a: V, b: V) -> V {
            {
                let (a, b) = (pd(a), pd(b));
                v(two!(_mm256_add_pd, a, b))
            }
        }
        #[inline(always)]
        fn sub(a: V, b: V) -> V {
            {
                let (a, b) = (pd(a), pd(b));
                v(two!(_mm256_sub_pd, a, b))
            }
        }
        #[inline(always)]
        fn mul(a: V, b: V) -> V {
            {
                let (a, b) = (pd(a), pd(b));
                v(two!(_mm256_mul_pd, a, b))
            }
        }
        #[inline(always)]
        fn div(a: V, b: V) -> V {
            {
                let (a, b) = (pd(a), pd(b));
                v(two!(_mm256_div_pd, a, b))
            }
        }
        #[inline(always)]
        fn sqrt(a: V) -> V {
            {
                let a = pd(a);
                v(two!(_mm256_sqrt_pd, a))
            }
        }
        #[inline(always)]
        fn lt(a: V, b: V) -> U {
            {
                let (a, b) = (pd(a), pd(b));
                m(two!(_mm256_cmp_pd::<_CMP_LT_OQ>, a, b))
            }
        }
        #[inline(always)]
        fn le(a: V, b: V) -> U {
            {
                let (a, b) = (pd(a), pd(b));
                m(two!(_mm256_cmp_pd::<_CMP_LE_OQ>, a, b))
            }
        }
        #[inline(always)]
        fn gt(a: V, b: V) -> U {
            {
                let (a, b) = (pd(a), pd(b));
                m(two!(_mm256_cmp_pd::<_CMP_GT_OQ>, a, b))
            }
        }
        #[inline(always)]
        fn ge(a: V, b: V) -> U {
            {
                let (a, b) = (pd(a), pd(b));
                m(two!(_mm256_cmp_pd::<_CMP_GE_OQ>, a, b))
            }
        }
        #[inline(always)]
        fn blend(mask: U, a: V, b: V) -> V {
            let mask = si(mask);
            let mask = [unsafe { _mm256_castsi256_pd(mask[0]) }, unsafe {
                _mm256_castsi256_pd(mask[1])
            }];
            let (a, b) = (pd(a), pd(b));
            v(two!(_mm256_blendv_pd, b, a, mask))
        }
        #[inline(always)]
        fn and(a: U, b: U) -> U {
            {
                let (a, b) = (si(a), si(b));
                u(two!(_mm256_and_si256, a, b))
            }
        }
        #[inline(always)]
        fn or(a: U, b: U) -> U {
            {
                let (a, b) = (si(a), si(b));
                u(two!(_mm256_or_si256, a, b))
            }
        }
        #[inline(always)]
        fn xor(a: U, b: U) -> U {
            {
                let (a, b) = (si(a), si(b));
                u(two!(_mm256_xor_si256, a, b))
            }
        }
        #[inline(always)]
        fn any(mask: U) -> bool {
            let m = si(mask);
            unsafe { _mm256_movemask_pd(_mm256_castsi256_pd(_mm256_or_si256(m[0], m[1]))) != 0 }
        }
        #[inline(always)]
        fn sub_u(a: U, b: U) -> U {
            {
                let (a, b) = (si(a), si(b));
                u(two!(_mm256_sub_epi64, a, b))
            }
        }
        #[inline(always)]
        fn shl52(a: U) -> U {
            {
                let a = si(a);
                u(two!(_mm256_slli_epi64::<52>, a))
            }
        }
        #[inline(always)]
        fn shr52(a: U) -> U {
            {
                let a = si(a);
                u(two!(_mm256_srli_epi64::<52>, a))
            }
        }
        #[inline(always)]
        fn sign_set(a: U) -> U {
            {
                let a = si(a);
                let z = [unsafe { _mm256_setzero_si256() }; 2];
                u(two!(_mm256_cmpgt_epi64, z, a))
            }
        }
    }
}

/// Eight `f64` lanes, operated on by the kernel `K`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F64x8<K = Portable>(pub [f64; LANES], PhantomData<K>);

/// Eight lane booleans, each all ones or all zeros (the form vector compares produce and blends take;
/// the field is private and every constructor keeps that form, which the kernels' blends rely on).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct M8<K = Portable>([u64; LANES], PhantomData<K>);

impl<K: Kernel> F64x8<K> {
    /// These eight values.
    #[inline(always)]
    pub fn new(v: [f64; LANES]) -> Self {
        F64x8(v, PhantomData)
    }
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F64x8::new(std::array::from_fn(f))
    }
    /// The bits of each lane.
    #[inline(always)]
    fn bits(self) -> U {
        bytemuck::cast(self.0)
    }
    /// Lanes from their bits.
    #[inline(always)]
    fn from_bits(b: U) -> Self {
        F64x8::new(bytemuck::cast(b))
    }
    /// Lanes whose sign bit is set (−0.0 included).
    #[inline(always)]
    fn sign_negative(self) -> M8<K> {
        M8::new(K::sign_set(self.bits()))
    }
}

impl<K: Kernel> M8<K> {
    #[inline(always)]
    fn new(m: U) -> Self {
        M8(m, PhantomData)
    }
    /// The same in every lane.
    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        M8::new([to_mask(b); LANES])
    }
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        M8::new(std::array::from_fn(|i| to_mask(f(i))))
    }
    /// Lane `i`.
    #[inline(always)]
    pub fn get(self, i: usize) -> bool {
        self.0[i] != 0
    }
    /// Sets lane `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, b: bool) {
        self.0[i] = to_mask(b);
    }
}

impl<K: Kernel> Mask for M8<K> {
    #[inline(always)]
    fn any(self) -> bool {
        K::any(self.0)
    }
}

impl<K: Kernel> BitAnd for M8<K> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        M8::new(K::and(self.0, o.0))
    }
}
impl<K: Kernel> BitOr for M8<K> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        M8::new(K::or(self.0, o.0))
    }
}
impl<K: Kernel> Not for M8<K> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M8::new(K::xor(self.0, [!0; LANES]))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident) => {
        impl<K: Kernel> $tr for F64x8<K> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                F64x8::new(K::$f(self.0, o.0))
            }
        }
    };
}
lane_op!(Add, add);
lane_op!(Sub, sub);
lane_op!(Mul, mul);
lane_op!(Div, div);

const SIGN: u64 = 1 << 63;

impl<K: Kernel> Neg for F64x8<K> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x8::from_bits(K::xor(self.bits(), [SIGN; LANES]))
    }
}

// Lane-wise sin, cos, exp, ln, acos and atan2 after Cephes (S. L. Moshier, Cephes Math Library
// 2.8: sin.c, exp.c, log.c, asin.c, atan.c): Cody–Waite range reduction and the same minimax polynomials, every
// branch a lane-wise select, so eight lanes cost one evaluation. Within 2 ulp of the correctly rounded
// value on the tested ranges (`tests` below, against the platform libm); the one-section path keeps
// the platform libm.

/// 1.5·2⁵²: adding and subtracting it rounds an `f64` below 2⁵¹ in size to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// Nearest integer of each lane (|x| < 2⁵¹), without SSE4.1's `round`.
#[inline(always)]
fn round<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    let r = F64x8::cst(ROUNDER);
    (x + r) - r
}

/// Largest integer ≤ each lane (|x| < 2⁵¹).
#[inline(always)]
fn floor<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    let r = round(x);
    F64x8::select(r.gt(x), r - F64x8::cst(1.0), r)
}

/// Lane-wise integer of an integer-valued lane (|x| < 2⁵¹), as u64 bits of the two's complement.
#[inline(always)]
fn int_bits<K: Kernel>(x: F64x8<K>) -> [u64; LANES] {
    K::sub_u((x + F64x8::cst(ROUNDER)).bits(), [ROUNDER.to_bits(); LANES])
}

/// Horner's rule, highest coefficient first (Cephes' `polevl`).
#[inline(always)]
fn poly<K: Kernel>(x: F64x8<K>, c: &[f64]) -> F64x8<K> {
    let mut y = F64x8::cst(c[0]);
    for &k in &c[1..] {
        y = y * x + F64x8::cst(k);
    }
    y
}

/// Horner's rule with an implicit leading 1 (Cephes' `p1evl`).
#[inline(always)]
fn poly1<K: Kernel>(x: F64x8<K>, c: &[f64]) -> F64x8<K> {
    let mut y = x + F64x8::cst(c[0]);
    for &k in &c[1..] {
        y = y * x + F64x8::cst(k);
    }
    y
}

/// Sine and cosine (Cephes sin.c, cos.c): reduction by π/4 in three parts, valid for |x| up to
/// about 1e9.
#[inline(always)]
fn sin_cos<K: Kernel>(x: F64x8<K>) -> (F64x8<K>, F64x8<K>) {
    const FOUR_OVER_PI: f64 = 1.273_239_544_735_162_7;
    const DP1: f64 = 7.853_981_256_484_985_351_56e-1;
    const DP2: f64 = 3.774_894_707_930_798_176_68e-8;
    const DP3: f64 = 2.695_151_429_079_059_526_45e-15;
    const SIN: [f64; 6] = [
        1.589_623_015_765_465_680_60e-10,
        -2.505_074_776_285_780_728_66e-8,
        2.755_731_362_138_572_452_13e-6,
        -1.984_126_982_958_953_859_96e-4,
        8.333_333_333_322_118_588_78e-3,
        -1.666_666_666_666_663_072_95e-1,
    ];
    const COS: [f64; 6] = [
        -1.135_853_652_138_768_173_00e-11,
        2.087_570_084_197_473_167_78e-9,
        -2.755_731_417_929_673_881_12e-7,
        2.480_158_728_885_170_453_48e-5,
        -1.388_888_888_887_305_641_16e-3,
        4.166_666_666_666_659_292_18e-2,
    ];
    let negative = x.lt(F64x8::cst(0.0));
    let a = x.abs();
    // y = floor(a·4/π), made even; j = y mod 8. All in f64 (exact: y < 2⁵¹), so every lane-wise
    // step stays a vector operation.
    let y = floor(a.scale(FOUR_OVER_PI));
    let odd = y.gt(floor(y.scale(0.5)).scale(2.0));
    let y = F64x8::select(odd, y + F64x8::cst(1.0), y);
    let j = y - floor(y.scale(0.125)).scale(8.0);
    let z = ((a - y.scale(DP1)) - y.scale(DP2)) - y.scale(DP3);
    let zz = z * z;
    let sin_poly = z + z * zz * poly(zz, &SIN);
    let cos_poly = F64x8::cst(1.0) - zz.scale(0.5) + zz * zz * poly(zz, &COS);
    // Octants 2 and 6 swap the polynomials; j > 3 flips the sine, and the cosine's sign flips for
    // j = 2 and 4.
    let is = |k: f64| j.ge(F64x8::cst(k)) & j.le(F64x8::cst(k));
    let swap = is(2.0) | is(6.0);
    let upper = j.gt(F64x8::cst(3.0));
    let sin_neg = (upper & !negative) | (!upper & negative);
    let cos_neg = is(2.0) | is(4.0);
    let s = F64x8::select(swap, cos_poly, sin_poly);
    let c = F64x8::select(swap, sin_poly, cos_poly);
    (F64x8::select(sin_neg, -s, s), F64x8::select(cos_neg, -c, c))
}

/// eˣ (Cephes exp.c): x = n·ln2 + r, a rational approximation of eʳ, scaled by 2ⁿ. Returns 0 below
/// −708 (the true value is below 3.3e-308) and +∞ above 709.78.
#[inline(always)]
fn exp<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const C1: f64 = 6.931_457_519_531_25e-1;
    const C2: f64 = 1.428_606_820_309_417_232_12e-6;
    const P: [f64; 3] = [
        1.261_771_930_748_105_908_78e-4,
        3.029_944_077_074_419_613_00e-2,
        9.999_999_999_999_999_999_10e-1,
    ];
    const Q: [f64; 4] = [
        3.001_985_051_386_644_550_42e-6,
        2.524_483_403_496_841_041_92e-3,
        2.272_655_482_081_550_287_66e-1,
        2.000_000_000_000_000_000_09e0,
    ];
    let low = x.lt(F64x8::cst(-708.0));
    let high = x.gt(F64x8::cst(709.78));
    let xc = F64x8::select(low | high, F64x8::cst(0.0), x);
    let n = round(xc.scale(LOG2E));
    let r = (xc - n.scale(C1)) - n.scale(C2);
    let rr = r * r;
    let px = r * poly(rr, &P);
    let e = px / (poly(rr, &Q) - px);
    let e = F64x8::cst(1.0) + e.scale(2.0);
    // 2ⁿ⁻¹·2 rather than 2ⁿ: n reaches 1024 below the overflow threshold (both factors exact).
    let scale = F64x8::from_bits(K::shl52(int_bits(n + F64x8::cst(1022.0))));
    let y = (e * scale).scale(2.0);
    let y = F64x8::select(low, F64x8::cst(0.0), y);
    F64x8::select(high, F64x8::cst(f64::INFINITY), y)
}

/// Natural logarithm (Cephes log.c): x = m·2ᵉ with m in [√½, √2), a rational approximation of
/// ln m, e·ln 2 added in two parts. ln 0 = −∞, ln of a negative number or NaN is NaN, ln ∞ = ∞.
#[inline(always)]
fn ln<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    // 2⁵⁴
    const SUBNORMAL_SCALE: f64 = 18_014_398_509_481_984.0;
    // Every lane positive, normal and finite (a Reynolds number's ratio always): none of the
    // special cases' selects below would change a lane, so skip them (the same bits).
    let normal = x.ge(F64x8::cst(f64::MIN_POSITIVE)) & x.le(F64x8::cst(f64::MAX));
    if !(!normal).any() {
        return ln_core::<K, false>(x, normal);
    }
    // Subnormals: scale into the normal range first.
    let tiny = x.lt(F64x8::cst(f64::MIN_POSITIVE));
    let xs = F64x8::select(tiny, x * F64x8::cst(SUBNORMAL_SCALE), x);
    let y = ln_core::<K, true>(xs, tiny);
    let zero = F64x8::cst(0.0);
    let y = F64x8::select(x.le(zero) | !x.ge(zero), F64x8::cst(f64::NAN), y);
    let y = F64x8::select(x.gt(F64x8::cst(f64::MAX)), x, y);
    F64x8::select(x.ge(zero) & x.le(zero), F64x8::cst(f64::NEG_INFINITY), y)
}

/// [`ln`] of `xs` (positive; `tiny` where it was a subnormal scaled by 2⁵⁴, read when `TINY`).
#[inline(always)]
fn ln_core<K: Kernel, const TINY: bool>(xs: F64x8<K>, tiny: M8<K>) -> F64x8<K> {
    const P: [f64; 6] = [
        1.018_756_638_045_809_317_96e-4,
        4.974_949_949_767_470_014_25e-1,
        4.705_791_198_788_817_258_54e0,
        1.449_892_253_416_109_308_46e1,
        1.793_686_785_078_198_163_13e1,
        7.708_387_337_558_853_916_66e0,
    ];
    const Q: [f64; 5] = [
        1.128_735_871_891_674_505_90e1,
        4.522_791_458_375_322_211_05e1,
        8.298_752_669_127_766_032_11e1,
        7.115_447_506_185_638_944_66e1,
        2.312_516_201_267_653_405_83e1,
    ];
    const MANTISSA: u64 = (1 << 52) - 1;
    let one = F64x8::cst(1.0);
    let bits = xs.bits();
    // m in [0.5, 1), e the matching exponent.
    let m = F64x8::from_bits(K::or(K::and(bits, [MANTISSA; LANES]), [1022 << 52; LANES]));
    // The biased exponent as an f64: OR'd into the mantissa of 2⁵², minus 2⁵² (vector ops only).
    let two52 = 4_503_599_627_370_496.0f64;
    let biased = K::and(K::shr52(bits), [0x7ff; LANES]);
    let e = F64x8::from_bits(K::or(biased, [two52.to_bits(); LANES])) - F64x8::cst(two52 + 1022.0);
    let e = if TINY {
        F64x8::select(tiny, e - F64x8::cst(54.0), e)
    } else {
        e
    };
    let small = m.lt(F64x8::cst(std::f64::consts::FRAC_1_SQRT_2));
    let e = F64x8::select(small, e - one, e);
    let r = F64x8::select(small, m + m, m) - one;
    let z = r * r;
    let y = r * (z * poly(r, &P) / poly1(r, &Q));
    let y = y - e.scale(2.121_944_400_546_905_827_679e-4);
    let y = y - z.scale(0.5);
    r + y + e.scale(0.693_359_375)
}

/// asin on |x| ≤ 0.5 (Cephes asin.c's rational approximation on [0, 0.625]).
#[inline(always)]
fn asin_small<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    const P: [f64; 6] = [
        4.253_011_369_004_428_248_960e-3,
        -6.019_598_008_014_123_785_661e-1,
        5.444_622_390_564_711_410_273e0,
        -1.626_247_967_210_700_244_449e1,
        1.956_261_983_317_594_739_197e1,
        -8.198_089_802_484_824_371_615e0,
    ];
    const Q: [f64; 5] = [
        -1.474_091_372_988_853_791_896e1,
        7.049_610_280_856_842_141_659e1,
        -1.471_791_292_232_726_029_859e2,
        1.395_105_614_657_485_689_735e2,
        -4.918_853_881_490_881_290_097e1,
    ];
    let zz = x * x;
    let z = zz * poly(zz, &P) / poly1(zz, &Q);
    x * z + x
}

/// Arc cosine (Cephes asin.c's acos): every branch reduces to asin on |x| ≤ 0.5.
#[inline(always)]
fn acos<K: Kernel>(x: F64x8<K>) -> F64x8<K> {
    const PIO4: f64 = std::f64::consts::FRAC_PI_4;
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    let above = x.gt(F64x8::cst(0.5));
    let below = x.lt(F64x8::cst(-0.5));
    let outer = above | below;
    let half_gap = (F64x8::cst(1.0) - x.abs()).scale(0.5).sqrt();
    let a = asin_small(F64x8::select(outer, half_gap, x));
    let middle = ((F64x8::cst(PIO4) - a) + F64x8::cst(MOREBITS)) + F64x8::cst(PIO4);
    let twice = a.scale(2.0);
    let y = F64x8::select(below, F64x8::cst(std::f64::consts::PI) - twice, middle);
    F64x8::select(above, twice, y)
}

/// atan2(y, x) (Cephes atan.c's reduction and polynomial, on the first-quadrant angle of (|x|, |y|),
/// then moved to the quadrant of (x, y)): one division for the reduced argument (Cephes divides
/// y/x first), one for the rational function. (±0, ±0) as IEEE: 0 or π with the sign of y; a NaN
/// gives NaN; (±∞, ±∞) gives NaN (IEEE: odd multiples of π/4; the physics never meets it).
#[inline(always)]
fn atan2<K: Kernel>(y: F64x8<K>, x: F64x8<K>) -> F64x8<K> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    const T3P8: f64 = 2.414_213_562_373_095_048_80;
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    const P: [f64; 5] = [
        -8.750_608_600_031_904_122_785e-1,
        -1.615_753_718_733_365_076_637e1,
        -7.500_855_792_314_704_667_340e1,
        -1.228_866_684_490_136_173_410e2,
        -6.485_021_904_942_025_371_773e1,
    ];
    const Q: [f64; 5] = [
        2.485_846_490_142_306_297_962e1,
        1.650_270_098_316_988_542_046e2,
        4.328_810_604_912_902_668_951e2,
        4.853_903_996_359_136_964_868e2,
        1.945_506_571_482_613_964_425e2,
    ];
    let zero = F64x8::cst(0.0);
    let (ax, ay) = (x.abs(), y.abs());
    // t = ay/ax above tan(3π/8): atan t = π/2 + atan(−ax/ay); above 0.66: π/4 + atan((t−1)/(t+1)).
    let big = ay.gt(ax.scale(T3P8));
    let mid = !big & ay.gt(ax.scale(0.66));
    let num = F64x8::select(big, -ax, F64x8::select(mid, ay - ax, ay));
    let den = F64x8::select(big, ay, F64x8::select(mid, ay + ax, ax));
    let reduced = num / den;
    let offset = F64x8::select(
        big,
        F64x8::cst(FRAC_PI_2),
        F64x8::select(mid, F64x8::cst(FRAC_PI_4), zero),
    );
    let more = F64x8::select(
        big,
        F64x8::cst(MOREBITS),
        F64x8::select(mid, F64x8::cst(0.5 * MOREBITS), zero),
    );
    let z = reduced * reduced;
    let z = z * poly(z, &P) / poly1(z, &Q);
    let first = offset + (reduced * z + reduced + more);
    let x_neg = x.sign_negative();
    let angle = F64x8::select(x_neg, F64x8::cst(PI) - first, first);
    // (±0, ±0): 0 or π (a NaN fails both compares and stays NaN).
    let origin = ay.le(zero) & ax.le(zero);
    let angle = F64x8::select(origin, F64x8::select(x_neg, F64x8::cst(PI), zero), angle);
    let y_neg = y.sign_negative();
    F64x8::select(y_neg, -angle, angle)
}

// Here rather than beside the trait so that real.rs does not depend on this module.
impl<K: Kernel> Lanes for F64x8<K> {
    const COUNT: usize = LANES;
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn mask_lane(m: M8<K>, i: usize) -> bool {
        m.get(i)
    }
    #[inline(always)]
    fn mask_splat(b: bool) -> M8<K> {
        M8::splat(b)
    }
}

/// Arc tangent.
#[cfg(test)]
fn atan(x: F64x8) -> F64x8 {
    atan2(x, F64x8::cst(1.0))
}

impl<K: Kernel> Real for F64x8<K> {
    type Base = F64x8<K>;
    type Mask = M8<K>;
    type Psi = Self;
    #[inline(always)]
    fn psi_part(self) -> Self {
        self
    }
    #[inline(always)]
    fn from_psi(p: Self) -> Self {
        p
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        F64x8::new([x; LANES])
    }
    #[inline(always)]
    fn base(b: Self) -> Self {
        b
    }
    #[inline(always)]
    fn value(self) -> Self {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x8::new(K::sqrt(self.0))
    }
    #[inline(always)]
    fn sin(self) -> Self {
        sin_cos(self).0
    }
    #[inline(always)]
    fn cos(self) -> Self {
        sin_cos(self).1
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        sin_cos(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        ln(self)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        acos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        atan2(self, x)
    }
    #[inline(always)]
    fn powf(self, p: Self) -> Self {
        // x^p = exp(p·ln x) for x ≥ 0 (ln 0 = −∞ gives 0 or +∞); a negative base gives NaN.
        // With p = 0 and x positive and finite in every lane, p·ln x is ±0 and exp(±0) is exactly
        // 1: skip both (the drag's (Re/Re_ref)^reexp of the shipped sections, reexp 0).
        let zero = F64x8::cst(0.0);
        let trivial = p.le(zero) & p.ge(zero) & self.gt(zero) & self.lt(F64x8::cst(f64::INFINITY));
        if (!trivial).any() {
            exp(p * ln(self))
        } else {
            F64x8::cst(1.0)
        }
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * F64x8::cst(k)
    }
    #[inline(always)]
    fn scale_by(self, k: Self) -> Self {
        self * k
    }
    #[inline(always)]
    fn select(m: M8<K>, a: Self, b: Self) -> Self {
        F64x8::new(K::blend(m.0, a.0, b.0))
    }
    #[inline(always)]
    fn gt(self, k: Self) -> M8<K> {
        M8::new(K::gt(self.0, k.0))
    }
    #[inline(always)]
    fn lt(self, k: Self) -> M8<K> {
        M8::new(K::lt(self.0, k.0))
    }
    #[inline(always)]
    fn le(self, k: Self) -> M8<K> {
        M8::new(K::le(self.0, k.0))
    }
    #[inline(always)]
    fn ge(self, k: Self) -> M8<K> {
        M8::new(K::ge(self.0, k.0))
    }
    #[inline(always)]
    fn finite(self) -> M8<K> {
        self.abs().lt(F64x8::cst(f64::INFINITY))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F64x8::from_bits(K::and(self.bits(), [!SIGN; LANES]))
    }
    #[inline(always)]
    fn max_cst(self, k: f64) -> Self {
        // f64::max: the larger, and k for a NaN.
        let k = F64x8::cst(k);
        F64x8::select(self.ge(k), self, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let key = |x: f64| {
            let i = x.to_bits() as i64;
            if i < 0 {
                i64::MIN - i
            } else {
                i
            }
        };
        key(a).abs_diff(key(b))
    }

    /// Worst ulp distance of a lane-wise function from the platform's over `xs`.
    fn worst(
        xs: impl Iterator<Item = f64>,
        lanes: impl Fn(F64x8) -> F64x8,
        libm: impl Fn(f64) -> f64,
    ) -> (u64, f64) {
        let mut w = (0, 0.0);
        for x in xs {
            let got = lanes(F64x8::cst(x)).0[0];
            let want = libm(x);
            let u = ulps(got, want);
            if u > w.0 {
                w = (u, x);
            }
        }
        w
    }

    fn grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo + (hi - lo) * i as f64 / n as f64)
    }

    #[test]
    fn lane_functions_are_within_a_few_ulp_of_libm() {
        // The ranges the section solve uses: ψ and α within ±2π, the tip factor's exp(−f) for
        // f in (0, 20] and acos of (0, 1], atan2 of the blade's velocity components.
        let (u, x) = worst(grid(-7.0, 7.0, 200_000), |v| sin_cos(v).0, f64::sin);
        assert!(u <= 2, "sin: {u} ulp at {x}");
        let (u, x) = worst(grid(-7.0, 7.0, 200_000), |v| sin_cos(v).1, f64::cos);
        assert!(u <= 2, "cos: {u} ulp at {x}");
        let (u, x) = worst(grid(-30.0, 30.0, 200_000), exp, f64::exp);
        assert!(u <= 2, "exp: {u} ulp at {x}");
        let (u, x) = worst(grid(-1.0, 1.0, 200_000), acos, f64::acos);
        assert!(u <= 2, "acos: {u} ulp at {x}");
        let (u, x) = worst(grid(-50.0, 50.0, 200_000), atan, f64::atan);
        assert!(u <= 2, "atan: {u} ulp at {x}");
        // ln over many decades (the drag's (Re/Re_ref)^reexp), and that power itself: exp(p·ln x)
        // carries ln's and the product's rounding, scaled by |p·ln x| (≤ 4.8 here), into the result.
        let (u, x) = worst(
            (0..=200_000).map(|i| 10f64.powf(-8.0 + 16.0 * i as f64 / 2e5)),
            ln,
            f64::ln,
        );
        assert!(u <= 2, "ln: {u} ulp at {x}");
        let (u, x) = worst(
            (0..=200_000).map(|i| 10f64.powf(-3.0 + 6.0 * i as f64 / 2e5)),
            |v| v.powf(F64x8::cst(-0.7)),
            |v| v.powf(-0.7),
        );
        assert!(u <= 8, "powf: {u} ulp at {x}");
        for &wt in &[-3.0, -0.5, -1e-3, 1e-3, 0.7, 40.0] {
            let (u, y) = worst(
                grid(-60.0, 60.0, 20_000),
                |v| atan2(v, F64x8::cst(wt)),
                |v| v.atan2(wt),
            );
            assert!(u <= 2, "atan2(y, {wt}): {u} ulp at y = {y}");
        }
    }

    #[test]
    fn power_zero_is_what_exp_of_zero_times_ln_gives() {
        // The shortcut of powf for p = 0 must give exp(0·ln x)'s bits (1.0) for every positive
        // finite x, subnormal and huge included; elsewhere the general formula still runs.
        let xs = (0..=4000).map(|i| 10f64.powf(-320.0 + 0.16 * i as f64));
        for x in xs.filter(|x| x.is_finite() && *x > 0.0) {
            let v = F64x8::<Portable>::cst(x);
            let p = F64x8::cst(0.0);
            assert_eq!(
                v.powf(p).0[0].to_bits(),
                exp(p * ln(v)).0[0].to_bits(),
                "x = {x}"
            );
        }
        let mixed = F64x8::<Portable>::new(spread([0.0, f64::INFINITY, 2.0, f64::NAN]));
        let got = mixed.powf(F64x8::cst(0.0));
        let want = exp(F64x8::cst(0.0) * ln(mixed));
        for l in 0..LANES {
            assert!(got.0[l].to_bits() == want.0[l].to_bits() || want.0[l].is_nan());
        }
        assert!(
            got.0[0].is_nan() && got.0[1].is_nan(),
            "0^0, inf^0 via 0·ln x: {got:?}"
        );
        let half = F64x8::<Portable>::cst(4.0).powf(F64x8::cst(0.5)).0[0];
        assert!((half - 2.0).abs() < 1e-15, "4^0.5 = {half}");
    }

    /// Four values, each in two lanes (lane i holds value i mod 4).
    fn spread(v: [f64; 4]) -> [f64; LANES] {
        std::array::from_fn(|i| v[i % 4])
    }

    /// The AVX2 kernel gives the portable kernel's bits, function by function (where the CPU has
    /// AVX2; the batched solve runs only then).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_kernel_equals_portable_kernel() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let inputs =
            |i: usize| F64x8::<Portable>::from_fn(|l| -9.0 + 1e-4 * (LANES * i + l) as f64);
        let to_avx = |x: F64x8<Portable>| F64x8::<Avx2>::new(x.0);
        for i in 0..25_000 {
            let x = inputs(i);
            let (xa, ya) = (to_avx(x), to_avx(x.scale(0.37) + F64x8::cst(0.2)));
            let y = x.scale(0.37) + F64x8::cst(0.2);
            let pairs = [
                (sin_cos(x).0 .0, sin_cos(xa).0 .0),
                (sin_cos(x).1 .0, sin_cos(xa).1 .0),
                (exp(x).0, exp(xa).0),
                (ln(x.abs()).0, ln(xa.abs()).0),
                (acos(x.scale(0.11)).0, acos(xa.scale(0.11)).0),
                (atan2(x, y).0, atan2(xa, ya).0),
                (x.abs().powf(y).0, xa.abs().powf(ya).0),
            ];
            for (k, (p, a)) in pairs.iter().enumerate() {
                // NaN payloads may differ (operand order of commutative instructions).
                let same = p
                    .iter()
                    .zip(a)
                    .all(|(p, a)| p.to_bits() == a.to_bits() || (p.is_nan() && a.is_nan()));
                assert!(same, "function {k} at {:?}: {p:?} vs {a:?}", x.0);
            }
        }
    }

    #[test]
    fn lane_functions_edge_values() {
        let e = exp(F64x8::<Portable>::new(spread([
            -800.0,
            800.0,
            f64::NAN,
            0.0,
        ])));
        assert_eq!(e.0[0], 0.0);
        assert_eq!(e.0[1], f64::INFINITY);
        assert!(e.0[2].is_nan());
        assert_eq!(e.0[3], 1.0);
        let a = acos(F64x8::<Portable>::new(spread([1.0, -1.0, 0.0, 1.5])));
        assert_eq!(a.0[0], 0.0);
        assert_eq!(a.0[1], std::f64::consts::PI);
        assert_eq!(a.0[2], std::f64::consts::FRAC_PI_2);
        assert!(a.0[3].is_nan());
        let l = ln(F64x8::<Portable>::new(spread([
            0.0,
            -1.0,
            f64::INFINITY,
            1e-310,
        ])));
        assert_eq!(l.0[0], f64::NEG_INFINITY);
        assert!(l.0[1].is_nan());
        assert_eq!(l.0[2], f64::INFINITY);
        assert!(ulps(l.0[3], 1e-310f64.ln()) <= 2);
        assert!(ln(F64x8::<Portable>::cst(f64::NAN)).0[0].is_nan());
        let t = atan2(
            F64x8::<Portable>::new(spread([0.0, 1.0, -1.0, 0.0])),
            F64x8::new(spread([0.0, 0.0, 0.0, -1.0])),
        );
        assert_eq!(
            t.0,
            spread([
                0.0,
                std::f64::consts::FRAC_PI_2,
                -std::f64::consts::FRAC_PI_2,
                std::f64::consts::PI
            ])
        );
    }
}
