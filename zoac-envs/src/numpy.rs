//! numpy's floating-point summation order and NEP 50 `float32` arithmetic, so that rewards
//! match Gymnasium bit for bit (spec §4).

/// numpy's pairwise block size.
const BLOCK: usize = 128;

/// Sums `n` values given by `x(i)` in numpy's order for a contiguous 1-D array: sequential below
/// 8 values, eight interleaved partial sums up to 128, recursive halving above.
#[inline]
fn pairwise<T, F>(lo: usize, n: usize, x: &F) -> T
where
    T: Copy + std::ops::Add<Output = T> + Default,
    F: Fn(usize) -> T,
{
    if n < 8 {
        let mut s = T::default();
        // numpy starts from -0.0 for an empty sum and adds sequentially; `0 + a0` equals `a0`
        // except for a0 = -0.0, where numpy's result is -0.0 as well (it starts with a[0]).
        for i in 0..n {
            s = if i == 0 { x(lo) } else { s + x(lo + i) };
        }
        s
    } else if n <= BLOCK {
        let mut r = [T::default(); 8];
        for (j, rj) in r.iter_mut().enumerate() {
            *rj = x(lo + j);
        }
        let full = n - n % 8;
        let mut i = 8;
        while i < full {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj = *rj + x(lo + i + j);
            }
            i += 8;
        }
        let mut s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for k in full..n {
            s = s + x(lo + k);
        }
        s
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise(lo, n2, x) + pairwise(lo + n2, n - n2, x)
    }
}

/// `np.sum` of `n` float64 values `x(i)`.
#[inline]
pub(crate) fn sum_f64(n: usize, x: impl Fn(usize) -> f64) -> f64 {
    pairwise(0, n, &x)
}

/// `np.sum` of `n` float32 values `x(i)`, in float32.
#[inline]
pub(crate) fn sum_f32(n: usize, x: impl Fn(usize) -> f32) -> f32 {
    pairwise(0, n, &x)
}

/// True when every entry is exactly a float32 value (what a Gymnasium float32 action holds).
#[inline]
pub(crate) fn all_f32(a: &[f64]) -> bool {
    a.iter().all(|&v| (v as f32) as f64 == v)
}

/// `weight * np.sum(np.square(action))`, Gymnasium's control cost, with numpy ≥ 2 semantics:
/// for a float32 action (every entry exactly a float32) the square, the sum and the product with
/// the weight are float32 (NEP 50), widened at the end; otherwise everything is float64.
#[inline]
pub(crate) fn ctrl_cost(weight: f64, action: &[f64]) -> f64 {
    if all_f32(action) {
        let s = sum_f32(action.len(), |i| {
            let a = action.get(i).copied().unwrap_or(0.0) as f32;
            a * a
        });
        ((weight as f32) * s) as f64
    } else {
        weight * sum_of_squares(action)
    }
}

/// `np.sum(np.square(x))` in float64.
#[inline]
pub(crate) fn sum_of_squares(x: &[f64]) -> f64 {
    sum_f64(x.len(), |i| {
        let v = x.get(i).copied().unwrap_or(0.0);
        v * v
    })
}

/// `np.linalg.norm` of a short vector as OpenBLAS `ddot` computes it on x86-64 with FMA:
/// `s = v0*v0; s = fma(v1, v1, s); …`, then `sqrt`.
#[inline]
pub(crate) fn norm(v: &[f64]) -> f64 {
    let mut it = v.iter();
    let mut s = match it.next() {
        Some(&a) => a * a,
        None => return 0.0,
    };
    for &a in it {
        s = a.mul_add(a, s);
    }
    s.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairwise_order_differs_from_sequential_and_matches_blocks() {
        // 1e16 + 1 + ... : blocked and sequential sums round differently.
        let x: Vec<f64> = (0..17)
            .map(|i| if i % 8 == 0 { 1e16 } else { 1.0 })
            .collect();
        let seq = x.iter().fold(0.0, |s, v| s + v);
        let blocked = sum_f64(x.len(), |i| x[i]);
        let mut r = [0.0; 8];
        for j in 0..8 {
            r[j] = x[j] + x[8 + j];
        }
        let want = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])) + x[16];
        assert_eq!(blocked, want);
        assert_ne!(seq, blocked);
    }

    #[test]
    fn ctrl_cost_uses_f32_for_f32_actions() {
        let a = [0.1f32 as f64, -0.7f32 as f64, 0.33f32 as f64];
        let s: f32 = (0.1f32 * 0.1f32 + 0.7f32 * 0.7f32) + 0.33f32 * 0.33f32;
        assert_eq!(ctrl_cost(0.5, &a), (0.5f32 * s) as f64);
        let b = [0.1, -0.7, 0.33];
        assert_eq!(ctrl_cost(0.5, &b), 0.5 * ((0.01 + 0.49) + 0.33 * 0.33));
    }
}
