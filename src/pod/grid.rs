//! Tensor-product interpolation of the coefficients on a full grid of parameter levels.
//!
//! Cells are stored row-major over the varying parameters (the last one fastest), K coefficients per
//! cell. A prediction contracts one axis at a time with that axis's interpolation weights, so it costs
//! O(cells · K) whatever the dimension.

use super::dimension::Dimension;
use super::interp::{Interp1, Kind};
use rayon::prelude::*;

pub(crate) struct Grid {
    axes: Vec<Interp1>,
    kind: Kind,
    /// Distance in cells between neighbours along each axis.
    strides: Vec<usize>,
    /// cells × K.
    values: Vec<f64>,
    k: usize,
    /// The cell of every configuration.
    cell_of: Vec<usize>,
}

impl Grid {
    /// `dims` must form a full grid (every level combination exactly once).
    pub(crate) fn fit(dims: &[Dimension], coefficients: &[Vec<f64>], kind: Kind) -> Grid {
        let k = coefficients.first().map_or(0, Vec::len);
        let mut strides = vec![1; dims.len()];
        for a in (0..dims.len().saturating_sub(1)).rev() {
            strides[a] = strides[a + 1] * dims[a + 1].levels;
        }
        let cells = strides[0] * dims[0].levels;
        let mut values = vec![0.0; cells * k];
        let mut cell_of = Vec::with_capacity(coefficients.len());
        for (i, a) in coefficients.iter().enumerate() {
            let c: usize = dims
                .iter()
                .zip(&strides)
                .map(|(d, s)| d.level_of[i] * s)
                .sum();
            values[c * k..(c + 1) * k].copy_from_slice(a);
            cell_of.push(c);
        }
        Grid {
            axes: dims
                .iter()
                .map(|d| Interp1::new(d.level_values.clone(), kind))
                .collect(),
            kind,
            strides,
            values,
            k,
            cell_of,
        }
    }

    /// Coefficients at `q` (one value per axis).
    pub(crate) fn predict(&self, q: &[f64]) -> Vec<f64> {
        let mut cur: Option<Vec<f64>> = None;
        for (axis, &qa) in self.axes.iter().zip(q) {
            let src = cur.as_deref().unwrap_or(&self.values);
            let w = axis.weights(qa);
            // Axis a is outermost in what is left: src is (levels × block).
            let block = src.len() / axis.len();
            let mut next = vec![0.0; block];
            for (i, wi) in w.iter().enumerate() {
                if *wi != 0.0 {
                    for (nb, sb) in next.iter_mut().zip(&src[i * block..(i + 1) * block]) {
                        *nb += wi * sb;
                    }
                }
            }
            cur = Some(next);
        }
        cur.expect("a grid has at least one axis")
    }

    /// For every configuration, one prediction per axis: the 1-D interpolant along that axis through
    /// the configuration's grid line, with the configuration's own level removed, evaluated at it.
    pub(crate) fn leave_one_out(&self) -> Vec<Vec<Vec<f64>>> {
        // weights[a][j]: weights over the other levels of axis a, evaluated at level j.
        let weights: Vec<Vec<Vec<f64>>> = self
            .axes
            .iter()
            .map(|axis| {
                let x = axis.knots();
                (0..x.len())
                    .map(|j| {
                        let rest: Vec<f64> = x
                            .iter()
                            .enumerate()
                            .filter(|&(i, _)| i != j)
                            .map(|(_, v)| *v)
                            .collect();
                        Interp1::new(rest, self.kind).weights(x[j])
                    })
                    .collect()
            })
            .collect();
        let k = self.k;
        self.cell_of
            .par_iter()
            .map(|&c| {
                self.axes
                    .iter()
                    .enumerate()
                    .map(|(a, axis)| {
                        let n = axis.len();
                        let s = self.strides[a];
                        let j = (c / s) % n;
                        let base = c - j * s;
                        let mut out = vec![0.0; k];
                        for (r, w) in weights[a][j].iter().enumerate() {
                            let i = if r < j { r } else { r + 1 };
                            let cell = base + i * s;
                            for (o, v) in out.iter_mut().zip(&self.values[cell * k..(cell + 1) * k])
                            {
                                *o += w * v;
                            }
                        }
                        out
                    })
                    .collect()
            })
            .collect()
    }
}
