//! Small helpers shared by the controllers: parameter copies, bounds, dense layers, init.

use crate::error::{PolicyError, Result, check_len};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use zoac_core::BoxSpace;

/// The contract check of `set_params`: right length, every entry finite. Then copies.
#[inline]
pub(crate) fn copy_params_in(dst: &mut [f64], src: &[f64]) -> zoac_core::Result<()> {
    zoac_core::error::check_len("params", dst.len(), src.len())?;
    zoac_core::error::check_finite("parameters", src)?;
    dst.copy_from_slice(src);
    Ok(())
}

/// The contract check of `params_into`: right length. Then copies.
#[inline]
pub(crate) fn copy_params_out(src: &[f64], out: &mut [f64]) -> zoac_core::Result<()> {
    zoac_core::error::check_len("params", src.len(), out.len())?;
    out.copy_from_slice(src);
    Ok(())
}

/// The cheap length checks of `act`.
#[inline]
pub(crate) fn check_act(
    obs_dim: usize,
    act_dim: usize,
    obs: &[f64],
    action: &[f64],
) -> zoac_core::Result<()> {
    zoac_core::error::check_len("observation", obs_dim, obs.len())?;
    zoac_core::error::check_len("action", act_dim, action.len())
}

/// Checks that a dimension is positive.
pub(crate) fn check_dim(field: &'static str, d: usize) -> Result<()> {
    if d == 0 {
        Err(PolicyError::invalid(field, d, "must be at least 1"))
    } else {
        Ok(())
    }
}

/// `a · b + c`, or an error naming `field` when it overflows or exceeds
/// [`MAX_PARAMS`](crate::MAX_PARAMS).
pub(crate) fn checked_count(field: &'static str, a: usize, b: usize, c: usize) -> Result<usize> {
    a.checked_mul(b)
        .and_then(|x| x.checked_add(c))
        .filter(|&n| n <= crate::MAX_PARAMS)
        .ok_or_else(|| {
            PolicyError::invalid(
                field,
                format!("{a} × {b}"),
                "too many parameters (max 2^30)",
            )
        })
}

/// Validates action bounds of `act_dim` coordinates: no NaN, `low <= high`. Infinite bounds are
/// allowed unless `finite` is asked for.
pub(crate) fn check_bounds(bounds: &BoxSpace, act_dim: usize, finite: bool) -> Result<()> {
    check_len("action bounds low", act_dim, bounds.low.len())?;
    check_len("action bounds high", act_dim, bounds.high.len())?;
    for (&lo, &hi) in bounds.low.iter().zip(&bounds.high) {
        if lo.is_nan() || hi.is_nan() {
            return Err(PolicyError::invalid(
                "action bounds",
                format!("[{lo}, {hi}]"),
                "must not be NaN",
            ));
        }
        if lo > hi {
            return Err(PolicyError::invalid(
                "action bounds",
                format!("[{lo}, {hi}]"),
                "low must not exceed high",
            ));
        }
        if finite && !(lo.is_finite() && hi.is_finite()) {
            return Err(PolicyError::invalid(
                "action bounds",
                format!("[{lo}, {hi}]"),
                "must be finite for a tanh-scaled output",
            ));
        }
    }
    Ok(())
}

/// `out = W x (+ b)`, `W` row-major `out.len() × x.len()`. Lengths are fixed at construction.
#[inline]
pub(crate) fn dense(w: &[f64], b: Option<&[f64]>, x: &[f64], out: &mut [f64]) {
    let n = x.len();
    if n == 0 {
        out.iter_mut().for_each(|o| *o = 0.0);
    } else {
        for (o, row) in out.iter_mut().zip(w.chunks_exact(n)) {
            *o = dot(row, x);
        }
    }
    if let Some(b) = b {
        for (o, bi) in out.iter_mut().zip(b) {
            *o += bi;
        }
    }
}

/// Dot product with four independent accumulators (so the adds pipeline and vectorize).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Epsilon in the LayerNorm denominator (PyTorch's default).
pub(crate) const LAYER_NORM_EPS: f64 = 1e-5;

/// LayerNorm without affine parameters, in place: `(z − mean) / sqrt(var + ε)`.
#[inline]
pub(crate) fn layer_norm(z: &mut [f64]) {
    if z.is_empty() {
        return;
    }
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let var = z.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let inv = 1.0 / (var + LAYER_NORM_EPS).sqrt();
    z.iter_mut().for_each(|x| *x = (*x - mean) * inv);
}

/// Fills `w` (row-major `rows × cols`) with a random (semi-)orthogonal matrix times `gain`:
/// orthonormal rows when `rows <= cols`, orthonormal columns otherwise (as PyTorch's
/// `orthogonal_`). Gaussian vectors are orthonormalized by modified Gram–Schmidt; a vector
/// that degenerates (probability zero) is redrawn.
pub(crate) fn orthogonal_init<R: Rng + ?Sized>(
    w: &mut [f64],
    rows: usize,
    cols: usize,
    gain: f64,
    rng: &mut R,
) {
    // k vectors of length n, orthonormal; stored row-major in `v` (k × n).
    let (k, n) = if rows <= cols {
        (rows, cols)
    } else {
        (cols, rows)
    };
    let mut v = vec![0.0; k * n];
    for i in 0..k {
        let (done, rest) = v.split_at_mut(i * n);
        let Some(vi) = rest.get_mut(..n) else {
            return;
        };
        for _attempt in 0..16 {
            vi.iter_mut().for_each(|x| *x = rng.sample(StandardNormal));
            for vj in done.chunks_exact(n) {
                let dot: f64 = vi.iter().zip(vj).map(|(a, b)| a * b).sum();
                vi.iter_mut().zip(vj).for_each(|(a, b)| *a -= dot * b);
            }
            let norm = vi.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 1e-10 {
                vi.iter_mut().for_each(|x| *x /= norm);
                break;
            }
        }
    }
    for r in 0..rows {
        for c in 0..cols {
            let val = if rows <= cols {
                v.get(r * n + c)
            } else {
                v.get(c * n + r)
            };
            if let (Some(dst), Some(&val)) = (w.get_mut(r * cols + c), val) {
                *dst = gain * val;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use zoac_core::seed::ZRng;

    #[test]
    fn orthogonal_rows_and_columns() {
        let mut rng = ZRng::seed_from_u64(3);
        for (rows, cols) in [(3, 7), (7, 3), (5, 5)] {
            let mut w = vec![0.0; rows * cols];
            orthogonal_init(&mut w, rows, cols, 2.0, &mut rng);
            // W Wᵀ = 4 I (rows <= cols) or Wᵀ W = 4 I.
            let (k, get): (usize, Box<dyn Fn(usize, usize) -> f64>) = if rows <= cols {
                (rows, Box::new(|i, t| w[i * cols + t]))
            } else {
                (cols, Box::new(|i, t| w[t * cols + i]))
            };
            let len = rows.max(cols);
            for i in 0..k {
                for j in 0..k {
                    let dot: f64 = (0..len).map(|t| get(i, t) * get(j, t)).sum();
                    let want = if i == j { 4.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-9, "{rows}x{cols} ({i},{j}) = {dot}");
                }
            }
        }
    }

    #[test]
    fn layer_norm_zero_mean_unit_var() {
        let mut z = [1.0, 2.0, 3.0, 10.0];
        layer_norm(&mut z);
        let mean: f64 = z.iter().sum::<f64>() / 4.0;
        let var: f64 = z.iter().map(|x| x * x).sum::<f64>() / 4.0;
        assert!(mean.abs() < 1e-12);
        assert!((var - 1.0).abs() < 1e-5);
    }
}
