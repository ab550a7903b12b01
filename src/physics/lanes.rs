//! Four sections at once: [`F64x4`], a value per lane, with lane-wise arithmetic the compiler turns
//! into vector instructions (SSE2 pairs everywhere, AVX2 where the CPU has it: see
//! [`super::blade`]). No fused multiply-add anywhere, so every lane rounds exactly as scalar `f64`
//! code doing the same operations would, on any x86-64 or other IEEE machine.

// Cephes' constants are quoted as published, with more digits than an f64 holds (the compiler rounds
// them to the nearest f64), so they can be checked against the source.
#![allow(clippy::excessive_precision)]

use super::real::{Mask, Real};
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes of a batched section solve.
pub const LANES: usize = 4;

/// Whether the batched solve runs its AVX2 build: when the CPU has AVX2, unless the environment
/// sets `FREEPITCH_SIMD=sse2` (a diagnostic switch: both builds give the same bits, which
/// tests/lanes.rs checks through it).
#[cfg(target_arch = "x86_64")]
pub fn avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| {
        std::env::var_os("FREEPITCH_SIMD").is_none_or(|v| v != "sse2")
            && std::arch::is_x86_feature_detected!("avx2")
    })
}

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; LANES]);

/// Four lane booleans, each all ones or all zeros (the form vector compares produce and blends take).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct M4([u64; LANES]);

impl F64x4 {
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F64x4(std::array::from_fn(f))
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F64x4([f(self.0[0]), f(self.0[1]), f(self.0[2]), f(self.0[3])])
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        F64x4([
            f(self.0[0], o.0[0]),
            f(self.0[1], o.0[1]),
            f(self.0[2], o.0[2]),
            f(self.0[3], o.0[3]),
        ])
    }
    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> M4 {
        M4::from_fn(|i| f(self.0[i], o.0[i]))
    }
}

impl M4 {
    /// The same in every lane.
    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        M4([if b { !0 } else { 0 }; LANES])
    }
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        M4(std::array::from_fn(|i| if f(i) { !0 } else { 0 }))
    }
    /// Lane `i`.
    #[inline(always)]
    pub fn get(self, i: usize) -> bool {
        self.0[i] != 0
    }
    /// Sets lane `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, b: bool) {
        self.0[i] = if b { !0 } else { 0 };
    }
}

impl Mask for M4 {
    #[inline(always)]
    fn any(self) -> bool {
        (self.0[0] | self.0[1] | self.0[2] | self.0[3]) != 0
    }
}

impl BitAnd for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        M4(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }
}
impl BitOr for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        M4(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }
}
impl Not for M4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M4(self.0.map(|m| !m))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F64x4 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

// Lane-wise sin, cos, exp, acos and atan2 after Cephes (S. L. Moshier, Cephes Math Library 2.8:
// sin.c, exp.c, asin.c, atan.c): Cody–Waite range reduction and the same minimax polynomials, every
// branch a lane-wise select, so four lanes cost one evaluation. Within 2 ulp of the correctly rounded
// value on the tested ranges (`tests` below, against the platform libm); the one-section path keeps
// the platform libm.

/// 1.5·2⁵²: adding and subtracting it rounds an `f64` below 2⁵¹ in size to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// Nearest integer of each lane (|x| < 2⁵¹), without SSE4.1's `round`.
#[inline(always)]
fn round(x: F64x4) -> F64x4 {
    x.map(|a| (a + ROUNDER) - ROUNDER)
}

/// Lane-wise integer of an integer-valued lane (|x| < 2⁵¹), as u64 bits of the two's complement.
#[inline(always)]
fn int_bits(x: F64x4) -> [u64; LANES] {
    let r = ROUNDER.to_bits();
    std::array::from_fn(|i| (x.0[i] + ROUNDER).to_bits().wrapping_sub(r))
}

/// Horner's rule, highest coefficient first (Cephes' `polevl`).
#[inline(always)]
fn poly(x: F64x4, c: &[f64]) -> F64x4 {
    let mut y = F64x4::cst(c[0]);
    for &k in &c[1..] {
        y = y * x + F64x4::cst(k);
    }
    y
}

/// Horner's rule with an implicit leading 1 (Cephes' `p1evl`).
#[inline(always)]
fn poly1(x: F64x4, c: &[f64]) -> F64x4 {
    let mut y = x + F64x4::cst(c[0]);
    for &k in &c[1..] {
        y = y * x + F64x4::cst(k);
    }
    y
}

/// Sine and cosine (Cephes sin.c, cos.c): reduction by π/4 in three parts, valid for |x| up to
/// about 1e9.
#[inline(always)]
fn sin_cos(x: F64x4) -> (F64x4, F64x4) {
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
    let negative = x.lt(F64x4::cst(0.0));
    let a = x.abs();
    // y = floor(a·4/π), made even.
    let t = a.scale(FOUR_OVER_PI);
    let r = round(t);
    let y = F64x4::select(r.gt(t), r - F64x4::cst(1.0), r);
    let j = int_bits(y);
    let odd = M4::from_fn(|i| j[i] & 1 == 1);
    let y = F64x4::select(odd, y + F64x4::cst(1.0), y);
    let j: [u64; LANES] = std::array::from_fn(|i| (j[i] + (j[i] & 1)) & 7);
    let z = ((a - y.scale(DP1)) - y.scale(DP2)) - y.scale(DP3);
    let zz = z * z;
    let sin_poly = z + z * zz * poly(zz, &SIN);
    let cos_poly = F64x4::cst(1.0) - zz.scale(0.5) + zz * zz * poly(zz, &COS);
    // Octants 2 and 6 (after making j even) swap the polynomials; j > 3 flips the sine, and the
    // cosine's sign flips for j in 2..=5.
    let swap = M4::from_fn(|i| j[i] == 2 || j[i] == 6);
    let sin_neg = M4::from_fn(|i| (j[i] > 3) != negative.get(i));
    let cos_neg = M4::from_fn(|i| j[i] == 2 || j[i] == 4);
    let s = F64x4::select(swap, cos_poly, sin_poly);
    let c = F64x4::select(swap, sin_poly, cos_poly);
    (F64x4::select(sin_neg, -s, s), F64x4::select(cos_neg, -c, c))
}

/// eˣ (Cephes exp.c): x = n·ln2 + r, a rational approximation of eʳ, scaled by 2ⁿ. Returns 0 below
/// −708 (the true value is below 3.3e-308) and +∞ above 709.78.
#[inline(always)]
fn exp(x: F64x4) -> F64x4 {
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
    let low = x.lt(F64x4::cst(-708.0));
    let high = x.gt(F64x4::cst(709.78));
    let xc = F64x4::select(low | high, F64x4::cst(0.0), x);
    let n = round(xc.scale(LOG2E));
    let r = (xc - n.scale(C1)) - n.scale(C2);
    let rr = r * r;
    let px = r * poly(rr, &P);
    let e = px / (poly(rr, &Q) - px);
    let e = F64x4::cst(1.0) + e.scale(2.0);
    let k = int_bits(n + F64x4::cst(1023.0));
    let scale = F64x4(k.map(|b| f64::from_bits(b << 52)));
    let y = e * scale;
    let y = F64x4::select(low, F64x4::cst(0.0), y);
    F64x4::select(high, F64x4::cst(f64::INFINITY), y)
}

/// Natural logarithm (Cephes log.c): x = m·2ᵉ with m in [√½, √2), a rational approximation of
/// ln m, e·ln 2 added in two parts. ln 0 = −∞, ln of a negative number or NaN is NaN, ln ∞ = ∞.
#[inline(always)]
fn ln(x: F64x4) -> F64x4 {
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
    const SUBNORMAL_SCALE: f64 = 18_014_398_509_481_984.0; // 2⁵⁴
    let one = F64x4::cst(1.0);
    // Subnormals: scale into the normal range first.
    let tiny = x.lt(F64x4::cst(f64::MIN_POSITIVE));
    let xs = F64x4::select(tiny, x * F64x4::cst(SUBNORMAL_SCALE), x);
    let bits = xs.0.map(f64::to_bits);
    // m in [0.5, 1), e the matching exponent.
    let m = F64x4(bits.map(|b| f64::from_bits((b & MANTISSA) | (1022 << 52))));
    let e = F64x4(bits.map(|b| ((b >> 52) & 0x7ff) as f64 - 1022.0));
    let e = F64x4::select(tiny, e - F64x4::cst(54.0), e);
    let small = m.lt(F64x4::cst(std::f64::consts::FRAC_1_SQRT_2));
    let e = F64x4::select(small, e - one, e);
    let r = F64x4::select(small, m + m, m) - one;
    let z = r * r;
    let y = r * (z * poly(r, &P) / poly1(r, &Q));
    let y = y - e.scale(2.121_944_400_546_905_827_679e-4);
    let y = y - z.scale(0.5);
    let y = r + y + e.scale(0.693_359_375);
    let zero = F64x4::cst(0.0);
    let y = F64x4::select(x.le(zero) | !x.ge(zero), F64x4::cst(f64::NAN), y);
    let y = F64x4::select(x.gt(F64x4::cst(f64::MAX)), x, y);
    F64x4::select(x.ge(zero) & x.le(zero), F64x4::cst(f64::NEG_INFINITY), y)
}

/// asin on |x| ≤ 0.5 (Cephes asin.c's rational approximation on [0, 0.625]).
#[inline(always)]
fn asin_small(x: F64x4) -> F64x4 {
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
fn acos(x: F64x4) -> F64x4 {
    const PIO4: f64 = std::f64::consts::FRAC_PI_4;
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    let above = x.gt(F64x4::cst(0.5));
    let below = x.lt(F64x4::cst(-0.5));
    let outer = above | below;
    let half_gap = (F64x4::cst(1.0) - x.abs()).scale(0.5).sqrt();
    let a = asin_small(F64x4::select(outer, half_gap, x));
    let middle = ((F64x4::cst(PIO4) - a) + F64x4::cst(MOREBITS)) + F64x4::cst(PIO4);
    let twice = a.scale(2.0);
    let y = F64x4::select(below, F64x4::cst(std::f64::consts::PI) - twice, middle);
    F64x4::select(above, twice, y)
}

/// atan2(y, x) (Cephes atan.c's reduction and polynomial, on the first-quadrant angle of (|x|, |y|),
/// then moved to the quadrant of (x, y)): one division for the reduced argument (Cephes divides
/// y/x first), one for the rational function. (±0, ±0) as IEEE: 0 or π with the sign of y.
#[inline(always)]
fn atan2(y: F64x4, x: F64x4) -> F64x4 {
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
    let zero = F64x4::cst(0.0);
    let (ax, ay) = (x.abs(), y.abs());
    // t = ay/ax above tan(3π/8): atan t = π/2 + atan(−ax/ay); above 0.66: π/4 + atan((t−1)/(t+1)).
    let big = ay.gt(ax.scale(T3P8));
    let mid = !big & ay.gt(ax.scale(0.66));
    let num = F64x4::select(big, -ax, F64x4::select(mid, ay - ax, ay));
    let den = F64x4::select(big, ay, F64x4::select(mid, ay + ax, ax));
    let reduced = num / den;
    let offset = F64x4::select(
        big,
        F64x4::cst(FRAC_PI_2),
        F64x4::select(mid, F64x4::cst(FRAC_PI_4), zero),
    );
    let more = F64x4::select(
        big,
        F64x4::cst(MOREBITS),
        F64x4::select(mid, F64x4::cst(0.5 * MOREBITS), zero),
    );
    let z = reduced * reduced;
    let z = z * poly(z, &P) / poly1(z, &Q);
    let first = offset + (reduced * z + reduced + more);
    let x_neg = M4::from_fn(|i| x.0[i].is_sign_negative());
    let angle = F64x4::select(x_neg, F64x4::cst(PI) - first, first);
    let angle = F64x4::select(
        ay.gt(zero) | ax.gt(zero),
        angle,
        F64x4::select(x_neg, F64x4::cst(PI), zero),
    );
    let y_neg = M4::from_fn(|i| y.0[i].is_sign_negative());
    F64x4::select(y_neg, -angle, angle)
}

/// Arc tangent.
#[cfg(test)]
fn atan(x: F64x4) -> F64x4 {
    atan2(x, F64x4::cst(1.0))
}

impl Real for F64x4 {
    type Base = F64x4;
    type Mask = M4;
    #[inline(always)]
    fn cst(x: f64) -> Self {
        F64x4([x; LANES])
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
        self.map(f64::sqrt)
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
        exp(p * ln(self))
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self.map(|a| a * k)
    }
    #[inline(always)]
    fn scale_by(self, k: Self) -> Self {
        self * k
    }
    #[inline(always)]
    fn select(m: M4, a: Self, b: Self) -> Self {
        F64x4(std::array::from_fn(|i| {
            f64::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]))
        }))
    }
    #[inline(always)]
    fn gt(self, k: Self) -> M4 {
        self.cmp(k, |a, b| a > b)
    }
    #[inline(always)]
    fn lt(self, k: Self) -> M4 {
        self.cmp(k, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, k: Self) -> M4 {
        self.cmp(k, |a, b| a <= b)
    }
    #[inline(always)]
    fn ge(self, k: Self) -> M4 {
        self.cmp(k, |a, b| a >= b)
    }
    #[inline(always)]
    fn finite(self) -> M4 {
        self.cmp(self, |a, _| a.is_finite())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max_cst(self, k: f64) -> Self {
        self.map(|a| a.max(k))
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
        lanes: impl Fn(F64x4) -> F64x4,
        libm: impl Fn(f64) -> f64,
    ) -> (u64, f64) {
        let mut w = (0, 0.0);
        for x in xs {
            let got = lanes(F64x4::cst(x)).0[0];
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
            |v| v.powf(F64x4::cst(-0.7)),
            |v| v.powf(-0.7),
        );
        assert!(u <= 8, "powf: {u} ulp at {x}");
        for &wt in &[-3.0, -0.5, -1e-3, 1e-3, 0.7, 40.0] {
            let (u, y) = worst(
                grid(-60.0, 60.0, 20_000),
                |v| atan2(v, F64x4::cst(wt)),
                |v| v.atan2(wt),
            );
            assert!(u <= 2, "atan2(y, {wt}): {u} ulp at y = {y}");
        }
    }

    #[test]
    fn lane_functions_edge_values() {
        let e = exp(F64x4([-800.0, 800.0, f64::NAN, 0.0]));
        assert_eq!(e.0[0], 0.0);
        assert_eq!(e.0[1], f64::INFINITY);
        assert!(e.0[2].is_nan());
        assert_eq!(e.0[3], 1.0);
        let a = acos(F64x4([1.0, -1.0, 0.0, 1.5]));
        assert_eq!(a.0[0], 0.0);
        assert_eq!(a.0[1], std::f64::consts::PI);
        assert_eq!(a.0[2], std::f64::consts::FRAC_PI_2);
        assert!(a.0[3].is_nan());
        let l = ln(F64x4([0.0, -1.0, f64::INFINITY, 1e-310]));
        assert_eq!(l.0[0], f64::NEG_INFINITY);
        assert!(l.0[1].is_nan());
        assert_eq!(l.0[2], f64::INFINITY);
        assert!(ulps(l.0[3], 1e-310f64.ln()) <= 2);
        assert!(ln(F64x4::cst(f64::NAN)).0[0].is_nan());
        let t = atan2(F64x4([0.0, 1.0, -1.0, 0.0]), F64x4([0.0, 0.0, 0.0, -1.0]));
        assert_eq!(
            t.0,
            [
                0.0,
                std::f64::consts::FRAC_PI_2,
                -std::f64::consts::FRAC_PI_2,
                std::f64::consts::PI
            ]
        );
    }
}
