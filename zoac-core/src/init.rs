//! Weight initialisation shared by the critic and the policies.

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

/// Fills `w` (row-major `rows × cols`) with a random (semi-)orthogonal matrix times `gain`:
/// orthonormal rows when `rows <= cols`, orthonormal columns otherwise (as PyTorch's
/// `orthogonal_`). Gaussian vectors are orthonormalized by modified Gram–Schmidt; a vector
/// that degenerates (probability zero) is redrawn. Entries of `w` beyond `rows × cols` are
/// left as they are.
pub fn orthogonal<R: Rng + ?Sized>(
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
