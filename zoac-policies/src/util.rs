//! Small helpers shared by the controllers: parameter copies, bounds, dense layers, init.

use crate::error::{PolicyError, Result, check_len};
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
        if finite && !(lo.is_finite() && hi.is_finite() && (hi - lo).is_finite()) {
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
        // Four rows at a time share the loads of `x` and keep four independent chains of
        // adds in flight; each row's sum is still `dot`'s, operation for operation.
        let mut rows = w.chunks_exact(n);
        let mut outs = out.chunks_exact_mut(4);
        for o4 in &mut outs {
            let (Some(r0), Some(r1), Some(r2), Some(r3)) =
                (rows.next(), rows.next(), rows.next(), rows.next())
            else {
                break;
            };
            let d = dot4([r0, r1, r2, r3], x);
            o4.copy_from_slice(&d);
        }
        for (o, row) in outs.into_remainder().iter_mut().zip(rows) {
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

/// [`dot`] of four rows with the same `x`, each computed exactly as `dot` computes it.
#[inline]
fn dot4(rows: [&[f64]; 4], x: &[f64]) -> [f64; 4] {
    let [r0, r1, r2, r3] = rows;
    let mut a0 = [0.0f64; 4];
    let mut a1 = [0.0f64; 4];
    let mut a2 = [0.0f64; 4];
    let mut a3 = [0.0f64; 4];
    let cx = x.chunks_exact(4);
    let (c0, c1, c2, c3) = (
        r0.chunks_exact(4),
        r1.chunks_exact(4),
        r2.chunks_exact(4),
        r3.chunks_exact(4),
    );
    let tails = [
        c0.remainder(),
        c1.remainder(),
        c2.remainder(),
        c3.remainder(),
    ];
    let xt = cx.remainder();
    for ((((xc, w0), w1), w2), w3) in cx.zip(c0).zip(c1).zip(c2).zip(c3) {
        for k in 0..4 {
            a0[k] += w0[k] * xc[k];
            a1[k] += w1[k] * xc[k];
            a2[k] += w2[k] * xc[k];
            a3[k] += w3[k] * xc[k];
        }
    }
    let mut out = [0.0; 4];
    for ((o, a), t) in out.iter_mut().zip([a0, a1, a2, a3]).zip(tails) {
        let tail: f64 = t.iter().zip(xt).map(|(w, v)| w * v).sum();
        *o = (a[0] + a[1]) + (a[2] + a[3]) + tail;
    }
    out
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

/// The orthogonal initialisation, shared with the critic (see [`zoac_core::init::orthogonal`]).
pub(crate) use zoac_core::init::orthogonal as orthogonal_init;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use zoac_core::seed::ZRng;

    #[test]
    fn dense_is_dot_per_row_bit_for_bit() {
        // The blocked rows must round exactly as `dot` does, for every length (tails 0-3)
        // and row count (remainders 0-3), with magnitudes that make the order matter.
        use rand::RngExt;
        let mut rng = ZRng::seed_from_u64(9);
        for n in 0..=19 {
            for m in 0..=10 {
                let w: Vec<f64> = (0..m * n)
                    .map(|_| rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..8)))
                    .collect();
                let x: Vec<f64> = (0..n)
                    .map(|_| rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..8)))
                    .collect();
                let b: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut out = vec![f64::NAN; m];
                dense(&w, Some(&b), &x, &mut out);
                for (i, o) in out.iter().enumerate() {
                    let want = if n == 0 {
                        0.0
                    } else {
                        dot(&w[i * n..(i + 1) * n], &x)
                    } + b[i];
                    assert_eq!(o.to_bits(), want.to_bits(), "n = {n}, m = {m}, row {i}");
                }
            }
        }
    }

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
