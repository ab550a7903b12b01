//! The dense linear algebra of the decomposition and the RBF fit (faer), with the parallelism passed to
//! every call. faer's convenience methods (`qr`, `thin_svd`, `*`, `partial_piv_lu`, `solve`, `inverse`,
//! `singular_values`) read a process-wide setting instead; these are the same calls one level down, so
//! the library never sets that global and two callers with different settings cannot disturb each other.

use crate::error::{Error, Result};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting as piv;
use faer::linalg::svd::{self, ComputeSvdVectors};
use faer::linalg::{matmul, qr::no_pivoting::factor as qr};
use faer::perm::PermRef;
use faer::{Accum, Conj, Mat, MatRef, Par};

/// How faer splits its blocked QR, SVD, LU and products. Their rounding depends on this degree but not
/// on the number of threads that run the parts, so a fixed degree keeps the outputs byte-identical
/// whatever the rayon pool size (the parts run on the caller's pool).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parallelism {
    degree: usize,
}

impl Parallelism {
    /// The default degree, 4: on the 2-core box degrees 2 and 4 take the same 0.9 s on the
    /// 10,000 × 1,000 SVD, against 1.15 s sequential.
    pub const DEFAULT_DEGREE: usize = 4;

    /// Work split into `degree` parts (1: sequential). An error for 0, which would let faer take the
    /// thread count and the bits with it.
    pub fn with_degree(degree: usize) -> Result<Parallelism> {
        if degree == 0 {
            return Err(Error::invalid(
                "POD parallelism: the degree must be at least 1 (1 is sequential)",
            ));
        }
        Ok(Parallelism { degree })
    }

    /// The split degree.
    pub fn degree(self) -> usize {
        self.degree
    }

    pub(crate) fn par(self) -> Par {
        if self.degree == 1 {
            Par::Seq
        } else {
            Par::rayon(self.degree)
        }
    }
}

impl Default for Parallelism {
    fn default() -> Self {
        Parallelism {
            degree: Self::DEFAULT_DEGREE,
        }
    }
}

/// a = U·S·Vᵀ, thin.
pub(crate) struct ThinSvd {
    /// The min(m, n) singular values, descending.
    pub s: Vec<f64>,
    /// m × min(m, n).
    pub u: Mat<f64>,
    /// n × min(m, n).
    pub v: Mat<f64>,
}

/// The thin SVD of `a`.
pub(crate) fn thin_svd(
    a: MatRef<'_, f64>,
    par: Par,
) -> std::result::Result<ThinSvd, svd::SvdError> {
    let (m, n) = a.shape();
    let size = m.min(n);
    let (mut u, mut v, mut s) = (Mat::zeros(m, size), Mat::zeros(n, size), Diag::zeros(size));
    let thin = ComputeSvdVectors::Thin;
    let scratch = svd::svd_scratch::<f64>(m, n, thin, thin, par, Default::default());
    svd::svd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Some(v.as_mut()),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )?;
    Ok(ThinSvd {
        s: (0..size).map(|i| s[i]).collect(),
        u,
        v,
    })
}

/// The singular values of `a`, descending.
pub(crate) fn singular_values(
    a: MatRef<'_, f64>,
    par: Par,
) -> std::result::Result<Vec<f64>, svd::SvdError> {
    let (m, n) = a.shape();
    let mut s = Diag::zeros(m.min(n));
    let no = ComputeSvdVectors::No;
    let scratch = svd::svd_scratch::<f64>(m, n, no, no, par, Default::default());
    svd::svd(
        a,
        s.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )?;
    Ok((0..m.min(n)).map(|i| s[i]).collect())
}

/// The min(m, n) × n upper-trapezoidal R of a = QR (Householder, Q not formed); the m × n working copy is
/// freed on return (peak memory).
pub(crate) fn qr_thin_r(a: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let (m, n) = a.shape();
    let size = m.min(n);
    let mut factors = a.to_owned();
    let blocksize = qr::recommended_blocksize::<f64>(m, n);
    let mut householder = Mat::zeros(blocksize, size);
    let scratch = qr::qr_in_place_scratch::<f64>(m, n, blocksize, par, Default::default());
    qr::qr_in_place(
        factors.as_mut(),
        householder.as_mut(),
        par,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    );
    Mat::from_fn(size, n, |i, j| if i <= j { factors[(i, j)] } else { 0.0 })
}

/// a · b.
pub(crate) fn product(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.ncols());
    matmul::matmul(out.as_mut(), Accum::Replace, a, b, 1.0, par);
    out
}

/// PA = LU of a square matrix, partial pivoting.
pub(crate) struct Lu {
    /// Unit lower triangle (its upper part zero).
    l: Mat<f64>,
    /// Upper triangle (its lower part zero).
    u: Mat<f64>,
    forward: Vec<usize>,
    inverse: Vec<usize>,
    par: Par,
}

impl Lu {
    pub(crate) fn new(a: MatRef<'_, f64>, par: Par) -> Lu {
        let n = a.nrows();
        assert_eq!(n, a.ncols(), "LU of a non-square matrix");
        let mut lu = a.to_owned();
        let (mut forward, mut inverse) = (vec![0usize; n], vec![0usize; n]);
        let scratch = piv::factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default());
        piv::factor::lu_in_place(
            lu.as_mut(),
            &mut forward,
            &mut inverse,
            par,
            MemStack::new(&mut MemBuffer::new(scratch)),
            Default::default(),
        );
        // The factors split as faer's PartialPivLu keeps them, so the solves read the same bits.
        let l = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Greater => lu[(i, j)],
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Less => 0.0,
        });
        let u = Mat::from_fn(n, n, |i, j| if i <= j { lu[(i, j)] } else { 0.0 });
        Lu {
            l,
            u,
            forward,
            inverse,
            par,
        }
    }

    fn perm(&self) -> PermRef<'_, usize> {
        PermRef::new_checked(&self.forward, &self.inverse, self.forward.len())
    }

    /// x with a·x = rhs.
    pub(crate) fn solve(&self, rhs: MatRef<'_, f64>) -> Mat<f64> {
        let mut x = rhs.to_owned();
        let scratch = piv::solve::solve_in_place_scratch::<usize, f64>(
            self.forward.len(),
            rhs.ncols(),
            self.par,
        );
        piv::solve::solve_in_place_with_conj(
            self.l.as_ref(),
            self.u.as_ref(),
            self.perm(),
            Conj::No,
            x.as_mut(),
            self.par,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
        x
    }

    /// a⁻¹.
    pub(crate) fn inverse(&self) -> Mat<f64> {
        let n = self.forward.len();
        let mut out = Mat::zeros(n, n);
        let scratch = piv::inverse::inverse_scratch::<usize, f64>(n, self.par);
        piv::inverse::inverse(
            out.as_mut(),
            self.l.as_ref(),
            self.u.as_ref(),
            self.perm(),
            self.par,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
        out
    }
}
