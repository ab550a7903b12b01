//! A minimal scalar abstraction so the section physics is written once and evaluated in plain `f64`
//! (the fast path), in forward-mode dual numbers (exact derivatives for the Newton solves and for
//! dM/dδβ, which a finite difference would only approximate), or on a [`F64x8`](super::lanes::F64x8) of eight sections at
//! once (the batched solve, [`super::lanes`]). Branches of the physics are lane-wise selects, so the
//! same code serves one section or eight.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lane-wise booleans: `bool` for one section, [`M8`](super::lanes::M8) for eight.
pub trait Mask:
    Copy + std::fmt::Debug + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
    /// True in some lane.
    fn any(self) -> bool;
}

impl Mask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
}

/// Scalar used by the physics kernels: `f64`, [`F64x8`](super::lanes::F64x8), or a [`Dual`] number over either.
pub trait Real:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The value type without derivatives (`f64` or [`F64x8`](super::lanes::F64x8)): what panel constants are made of.
    type Base: Real<Base = Self::Base, Mask = Self::Mask>;
    /// Lane-wise booleans of the value.
    type Mask: Mask;
    /// The same number with ψ's derivative alone (direction 0 of a [`Dual`]; `Self` where there are
    /// no other directions): what depends on ψ but not on δβ (the Reynolds number and what a
    /// section's Reynolds variation makes of it) has a zero δβ derivative, so it is computed in this
    /// type, without the zeros.
    type Psi: Real<Base = Self::Base, Mask = Self::Mask>;
    /// The value and ψ's derivative (exactly those bits).
    fn psi_part(self) -> Self::Psi;
    /// `p` with every other derivative zero.
    fn from_psi(p: Self::Psi) -> Self;
    /// A constant (zero derivative), the same in every lane.
    fn cst(x: f64) -> Self;
    /// A constant of the base type (zero derivative).
    fn base(b: Self::Base) -> Self;
    /// The value part.
    fn value(self) -> Self::Base;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Sine and cosine together (for f64 one libm call).
    fn sin_cos(self) -> (Self, Self);
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm (`self > 0`).
    fn ln(self) -> Self;
    /// Arc cosine (argument in [-1, 1]).
    fn acos(self) -> Self;
    /// `atan2(self, x)`.
    fn atan2(self, x: Self) -> Self;
    /// `self^p` for a constant exponent `p` (`self > 0`).
    fn powf(self, p: Self::Base) -> Self;
    /// Multiply by a constant.
    fn scale(self, k: f64) -> Self;
    /// Multiply by a constant of the base type.
    fn scale_by(self, k: Self::Base) -> Self;
    /// `a` where `m` holds, else `b` (lane-wise).
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Value > `k`.
    fn gt(self, k: Self::Base) -> Self::Mask;
    /// Value < `k`.
    fn lt(self, k: Self::Base) -> Self::Mask;
    /// Value ≤ `k`.
    fn le(self, k: Self::Base) -> Self::Mask;
    /// Value ≥ `k`.
    fn ge(self, k: Self::Base) -> Self::Mask;
    /// Value finite.
    fn finite(self) -> Self::Mask;
    /// Absolute value (derivative sign follows the value).
    #[inline(always)]
    fn abs(self) -> Self {
        Self::select(self.lt(Self::Base::cst(0.0)), -self, self)
    }
    /// The smaller of two, by value.
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Self::select(o.lt(self.value()), o, self)
    }
    /// `max(self, k)` with `f64::max`'s rule that a NaN gives `k`.
    #[inline(always)]
    fn max_cst(self, k: f64) -> Self {
        let k = Self::Base::cst(k);
        Self::select(self.lt(k) | !self.not_nan(), Self::base(k), self)
    }
    /// Not NaN.
    #[inline(always)]
    fn not_nan(self) -> Self::Mask {
        self.le(Self::Base::cst(f64::INFINITY))
    }
}

/// A [`Real`] of one section: comparisons are plain `bool`s and the value is one `f64` (what table
/// lookups, which branch on the value, need).
pub trait ScalarReal: Real<Base = f64, Mask = bool> {}

impl<T: Real<Base = f64, Mask = bool>> ScalarReal for T {}

impl Real for f64 {
    type Base = f64;
    type Mask = bool;
    type Psi = f64;
    #[inline(always)]
    fn psi_part(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_psi(p: f64) -> f64 {
        p
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn base(b: f64) -> Self {
        b
    }
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        f64::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        f64::acos(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn powf(self, p: f64) -> Self {
        f64::powf(self, p)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * k
    }
    #[inline(always)]
    fn scale_by(self, k: f64) -> Self {
        self * k
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn gt(self, k: f64) -> bool {
        self > k
    }
    #[inline(always)]
    fn lt(self, k: f64) -> bool {
        self < k
    }
    #[inline(always)]
    fn le(self, k: f64) -> bool {
        self <= k
    }
    #[inline(always)]
    fn ge(self, k: f64) -> bool {
        self >= k
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max_cst(self, k: f64) -> Self {
        f64::max(self, k)
    }
}

/// Forward-mode dual number with `N` derivative directions over `f64` or [`F64x8`](super::lanes::F64x8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize, S = f64> {
    /// Value.
    pub v: S,
    /// Partial derivatives, one per seeded direction.
    pub d: [S; N],
}

impl<const N: usize, S: Real<Base = S>> Dual<N, S> {
    /// A variable seeded in direction `k`.
    #[inline(always)]
    pub fn var(v: S, k: usize) -> Self {
        let mut d = [S::cst(0.0); N];
        d[k] = S::cst(1.0);
        Dual { v, d }
    }
    #[inline(always)]
    fn chain(self, v: S, dv: S) -> Self {
        let mut d = self.d;
        for x in d.iter_mut() {
            *x = *x * dv;
        }
        Dual { v, d }
    }
}

impl<const N: usize, S: Real<Base = S>> Add for Dual<N, S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a = *a + b;
        }
        Dual { v: self.v + o.v, d }
    }
}
impl<const N: usize, S: Real<Base = S>> Sub for Dual<N, S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a = *a - b;
        }
        Dual { v: self.v - o.v, d }
    }
}
impl<const N: usize, S: Real<Base = S>> Mul for Dual<N, S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a = *a * o.v + self.v * b;
        }
        Dual { v: self.v * o.v, d }
    }
}
impl<const N: usize, S: Real<Base = S>> Div for Dual<N, S> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = S::cst(1.0) / o.v;
        let v = self.v * inv;
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a = (*a - v * b) * inv;
        }
        Dual { v, d }
    }
}
impl<const N: usize, S: Real<Base = S>> Neg for Dual<N, S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut d = self.d;
        for a in d.iter_mut() {
            *a = -*a;
        }
        Dual { v: -self.v, d }
    }
}

impl<const N: usize, S: Real<Base = S>> Real for Dual<N, S> {
    type Base = S;
    type Mask = S::Mask;
    type Psi = Dual<1, S>;
    #[inline(always)]
    fn psi_part(self) -> Dual<1, S> {
        Dual {
            v: self.v,
            d: [self.d[0]],
        }
    }
    #[inline(always)]
    fn from_psi(p: Dual<1, S>) -> Self {
        let mut d = [S::cst(0.0); N];
        d[0] = p.d[0];
        Dual { v: p.v, d }
    }
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Dual {
            v: S::cst(x),
            d: [S::cst(0.0); N],
        }
    }
    #[inline(always)]
    fn base(b: S) -> Self {
        Dual {
            v: b,
            d: [S::cst(0.0); N],
        }
    }
    #[inline(always)]
    fn value(self) -> S {
        self.v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, S::cst(0.5) / s)
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.sin_cos().1
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.chain(self.v.ln(), S::cst(1.0) / self.v)
    }
    #[inline(always)]
    fn acos(self) -> Self {
        let den = (S::cst(1.0) - self.v * self.v).max_cst(1e-300).sqrt();
        self.chain(self.v.acos(), S::cst(-1.0) / den)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        let v = self.v.atan2(x.v);
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(x.d) {
            *a = (x.v * *a - self.v * b) / r2;
        }
        Dual { v, d }
    }
    #[inline(always)]
    fn powf(self, p: S) -> Self {
        let y = self.v.powf(p);
        self.chain(y, p * y / self.v)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self.chain(self.v.scale(k), S::cst(k))
    }
    #[inline(always)]
    fn scale_by(self, k: S) -> Self {
        self.chain(self.v * k, k)
    }
    #[inline(always)]
    fn select(m: S::Mask, a: Self, b: Self) -> Self {
        let mut d = a.d;
        for (x, y) in d.iter_mut().zip(b.d) {
            *x = S::select(m, *x, y);
        }
        Dual {
            v: S::select(m, a.v, b.v),
            d,
        }
    }
    #[inline(always)]
    fn gt(self, k: S) -> S::Mask {
        self.v.gt(k)
    }
    #[inline(always)]
    fn lt(self, k: S) -> S::Mask {
        self.v.lt(k)
    }
    #[inline(always)]
    fn le(self, k: S) -> S::Mask {
        self.v.le(k)
    }
    #[inline(always)]
    fn ge(self, k: S) -> S::Mask {
        self.v.ge(k)
    }
    #[inline(always)]
    fn finite(self) -> S::Mask {
        self.v.finite()
    }
}

/// A value type of one or more lanes (`f64`: one; [`F64x8`](super::lanes::F64x8): eight) and access to each lane.
pub trait Lanes: Real<Base = Self> {
    /// Number of lanes.
    const COUNT: usize;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Lane `i` of a mask.
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    /// The same boolean in every lane.
    fn mask_splat(b: bool) -> Self::Mask;
}

impl Lanes for f64 {
    const COUNT: usize = 1;
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn mask_lane(m: bool, _: usize) -> bool {
        m
    }
    #[inline(always)]
    fn mask_splat(b: bool) -> bool {
        b
    }
}

impl<const N: usize, S: Lanes> Dual<N, S> {
    /// Lane `i` as a scalar dual number.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Dual<N> {
        Dual {
            v: self.v.lane(i),
            d: std::array::from_fn(|k| self.d[k].lane(i)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6;
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn dual_derivatives_match_finite_differences() {
        // A composite of every operation the section kernel uses.
        let g = |x: Dual<1>| {
            let y = (x.sin() * x.cos() + x.exp().sqrt()) / (Dual::cst(2.0) + x * x);
            y.atan2(Dual::cst(0.3) + x)
                + (x.scale(0.1)).acos()
                + (x + Dual::cst(1.0)).powf(-0.7)
                + (x + Dual::cst(1.5)).ln()
        };
        let gf = |x: f64| {
            let y = (x.sin() * x.cos() + x.exp().sqrt()) / (2.0 + x * x);
            y.atan2(0.3 + x) + (0.1 * x).acos() + (x + 1.0).powf(-0.7) + (x + 1.5).ln()
        };
        for &x in &[-0.7, 0.1, 0.9, 2.3] {
            let d = g(Dual::var(x, 0));
            assert!((d.v - gf(x)).abs() < 1e-14);
            assert!(
                (d.d[0] - fd(gf, x)).abs() < 1e-8,
                "x={x}: {} vs {}",
                d.d[0],
                fd(gf, x)
            );
        }
    }
}
