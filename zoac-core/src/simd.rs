//! AVX-512 kernels for the `f32` critic (a matrix product, a transpose, an Adam step, the
//! hidden layers' bias + tanh), chosen at run time.
//!
//! It computes **bit for bit** what the portable path it stands in for computes, so a run gives
//! the same numbers with or without it (on a CPU without AVX-512 the portable path runs):
//!
//! [`gemm_f32`] is a matrix product `C = A B` in which every element is the fused
//! multiply-add chain `c = fma(a_ip, b_pj, c)` over `p` in order, from zero, in blocks of
//! 256 (`KC`) whose partial sums are added to `C` in turn. That is exactly what `matrixmultiply`'s
//! AVX-512 `sgemm` kernel (which nalgebra's `gemm` runs here) computes; the tests compare the
//! two on every shape the critic uses. Unlike `matrixmultiply` it reads `A` in place instead
//! of packing it first. `A` must have unit row stride (column-major, as the critic's weights
//! `W`, deltas `δ` and activations are): one 64-byte load then holds 16 rows of a column. With
//! the critic's small minibatches (20 samples on Hopper), packing the 256 × 256 weight
//! matrix was a third of each product's time.
//!
//! [`transpose_f32`] copies a weight matrix transposed, so that the back-propagation product
//! `Wᵀ δ` also reads a column-major `A` (the critic keeps such copies for small minibatches),
//! and [`adam_f32`] is the critic's Adam step with the portable update's exact arithmetic
//! that also checks the new weights in the same pass (saving two passes over the gradient and
//! the weights per step). [`bias_tanh_f32`] is the forward pass's `tanh(z + b)` on 16 lanes:
//! built for the baseline x86-64 target, as a dependency is, the compiler vectorizes the
//! portable loop on SSE2's 4 lanes at about half the speed (with `target-cpu=native`, on 8
//! lanes, within 10 %; docs/performance.md).
//!
//! The module holds the crate's only `unsafe` code: the intrinsics' loads and stores through raw
//! pointers, each in bounds by the checks at the top of the safe entry points.
#![allow(unsafe_code)]

/// Inner-dimension block: partial sums over this many `p` are added to `C` one block at a time
/// (as `matrixmultiply`'s `sgemm` does with its `kc`).
pub(crate) const KC: usize = 256;

/// Whether the kernels run: AVX-512 F detected at run time, unless the environment variable
/// `ZOAC_SIMD` is `0` (read once; for A/B measurements and for checking that a run's numbers
/// do not depend on the kernels).
#[inline]
pub fn available() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| {
        let wanted = std::env::var_os("ZOAC_SIMD").is_none_or(|v| v != "0");
        wanted && detected()
    })
}

/// For the tests that compare these kernels with the portable code: `true` (and a note on
/// stderr) where the kernels cannot run, so that such a test returns without comparing
/// anything and says so, instead of passing silently.
#[cfg(test)]
pub(crate) fn skip_without_avx512() -> bool {
    if available() {
        return false;
    }
    eprintln!(
        "skipped: the AVX-512 kernels do not run here (no AVX-512 F on this CPU, or ZOAC_SIMD=0), \
         so there is nothing to compare them with"
    );
    true
}

/// AVX-512 F on this CPU.
fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `c = a · b`, `c` contiguous column-major `m × n`, `a[i + p·lda]` = `A(i, p)` (unit row
/// stride), `b[p·rsb + j·csb]` = `B(p, j)`, inner dimension `k`.
///
/// Returns `false` (and leaves `c` untouched) when the kernel cannot run here or an operand
/// does not cover its elements; the caller then takes the portable path.
/// Whether the operands of a product `C = A B` (as [`gemm_f32`] takes them) hold every
/// element it reads, `C` has room for `m × n`, and no dimension is zero.
#[allow(clippy::too_many_arguments)]
fn covers(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    rsb: usize,
    csb: usize,
    c_len: usize,
) -> bool {
    if m == 0 || n == 0 || k == 0 {
        return false;
    }
    let fits = |len: usize, last: Option<usize>| last.is_some_and(|l| l < len);
    let a_last = (k - 1).checked_mul(lda).and_then(|x| x.checked_add(m - 1));
    let b_last = (k - 1)
        .checked_mul(rsb)
        .and_then(|x| x.checked_add((n - 1).checked_mul(csb)?));
    lda >= m
        && fits(a.len(), a_last)
        && fits(b.len(), b_last)
        && m.checked_mul(n).is_some_and(|mn| c_len >= mn)
}

#[allow(clippy::too_many_arguments)] // a strided product's dimensions and strides
pub fn gemm_f32(
    c: &mut [f32],
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    rsb: usize,
    csb: usize,
) -> bool {
    if !available() || !covers(m, n, k, a, lda, b, rsb, csb, c.len()) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present (checked above) and every element the kernel touches
        // lies inside the slices (the bounds just checked; see `x86::gemm`).
        unsafe { x86::gemm(c, m, n, k, a, lda, b, rsb, csb) };
        true
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `dst := srcᵀ`: `src` column-major `rows × cols` (`src[i + j·rows]` = `S(i, j)`), `dst`
/// column-major `cols × rows` (`dst[j + i·cols]` = `S(i, j)`), by 16 × 16 register blocks.
///
/// The critic keeps `Wᵀ` this way so that `Wᵀ δ` reads a column-major `A` in place (a copy
/// moves values, so the product's numbers do not change). Returns `false` (nothing written)
/// when the kernel cannot run here or a slice is too short.
pub fn transpose_f32(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) -> bool {
    transpose_ld_f32(src, rows, cols, rows, dst)
}

/// [`transpose_f32`] of a column-major `rows × cols` matrix whose columns start `ld ≥ rows`
/// elements apart (`src[i + j·ld]` = `S(i, j)`): a block of rows of a larger matrix.
fn transpose_ld_f32(src: &[f32], rows: usize, cols: usize, ld: usize, dst: &mut [f32]) -> bool {
    if !available() || ld < rows {
        return false;
    }
    let Some(len) = rows.checked_mul(cols) else {
        return false;
    };
    // The last element read: `(rows − 1) + (cols − 1)·ld`.
    let src_ok = len == 0
        || (cols - 1)
            .checked_mul(ld)
            .and_then(|x| x.checked_add(rows - 1))
            .is_some_and(|last| last < src.len());
    if !src_ok || dst.len() < len {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present, `src` holds every `S(i, j)` at `i + j·ld` (just
        // checked) and `dst` holds `rows · cols` elements.
        unsafe { x86::transpose(src, rows, cols, ld, dst) };
        true
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// A `B` operand read transposed (`B(p, j)` strided by rows, as in `δ Aᵀ`) is read in place by
/// [`gemm_packed_f32`] only with an inner dimension up to this or at most
/// [`STRIDED_B_MAX_N`] columns: otherwise it is first copied column-major, as
/// `matrixmultiply` packs it (reading it strided, the kernel ran 256 × 107 × 256 at 0.95× and
/// 256 × 320 × 256 at 0.82× `matrixmultiply`'s speed, `cargo bench -p zoac-core --bench
/// critic`, part (d), while 256 × 20 × 256 was even and the thin 256 × k × 11 of a first layer
/// 2.4× faster at any k).
const STRIDED_B_MAX_K: usize = 64;
/// See [`STRIDED_B_MAX_K`].
const STRIDED_B_MAX_N: usize = 32;

/// `c = a · b` for operands with any unit-stride layout, `c` contiguous column-major `m × n`:
/// `A(i, p)` = `a[i·rsa + p·csa]`, `B(p, j)` = `b[p·rsb + j·csb]`. An `A` that is row-major
/// (`rsa ≠ 1`, `csa = 1`, e.g. `Wᵀ` as a view of `W`) is first copied column-major into
/// `packs.0`, and so is a `B` strided by rows (`rsb ≠ 1`, `csb = 1`, e.g. `Aᵀ` in `δ Aᵀ`) into
/// `packs.1` unless the kernel reads it as fast in place ([`STRIDED_B_MAX_K`]); then [`gemm_f32`]
/// runs. Copies move values, so the numbers are [`gemm_f32`]'s, that is `matrixmultiply`'s,
/// bit for bit, without `matrixmultiply`'s packing buffer allocated per product. The buffers
/// are the caller's (grown here only if too short), so that a warm caller allocates nothing;
/// without them (`None`) only products that need no copy run.
///
/// Returns `false` (nothing written) when the kernel cannot run here, an operand has no unit
/// stride or does not cover its elements, or a copy is needed without buffers; the caller then
/// takes the portable path.
pub(crate) fn gemm_packed_f32(
    c: &mut [f32],
    (m, n, k): (usize, usize, usize),
    (a, rsa, csa): (&[f32], usize, usize),
    (b, rsb, csb): (&[f32], usize, usize),
    packs: Option<(&mut Vec<f32>, &mut Vec<f32>)>,
) -> bool {
    if !available() || m == 0 || n == 0 || k == 0 {
        return false;
    }
    let pack_a = rsa != 1;
    let pack_b = rsb != 1 && k > STRIDED_B_MAX_K && n > STRIDED_B_MAX_N;
    if (pack_a && csa != 1) || (pack_b && csb != 1) {
        return false;
    }
    if !pack_a && !pack_b {
        return gemm_f32(c, m, n, k, a, csa, b, rsb, csb);
    }
    let Some((pa, pb)) = packs else {
        return false;
    };
    let (Some(mk), Some(kn)) = (m.checked_mul(k), k.checked_mul(n)) else {
        return false;
    };
    // `A` row-major: its rows are the columns of a column-major `k × m` matrix with leading
    // dimension `rsa`; transposed, it is column-major `m × k`.
    let (a_op, lda): (&[f32], usize) = if pack_a {
        if pa.len() < mk {
            pa.resize(mk, 0.0);
        }
        if !transpose_ld_f32(a, k, m, rsa, pa) {
            return false;
        }
        (&pa[..], m)
    } else {
        (a, csa)
    };
    // `B` strided by rows: a column-major `n × k` matrix with leading dimension `rsb`;
    // transposed, column-major `k × n`.
    let (b_op, rs, cs): (&[f32], usize, usize) = if pack_b {
        if pb.len() < kn {
            pb.resize(kn, 0.0);
        }
        if !transpose_ld_f32(b, n, k, rsb, pb) {
            return false;
        }
        (&pb[..], 1, k)
    } else {
        (b, rsb, csb)
    };
    gemm_f32(c, m, n, k, a_op, lda, b_op, rs, cs)
}

/// The constants of one Adam step (as `optim`'s element-wise update uses them).
#[derive(Clone, Copy, Debug)]
pub struct AdamStep {
    /// `lr / (1 − β₁ᵗ)`.
    pub step_size: f32,
    /// `1 / √(1 − β₂ᵗ)`.
    pub inv_sqrt_bc2: f32,
    /// `β₁`.
    pub b1: f32,
    /// `β₂`.
    pub b2: f32,
    /// `1 − β₁`.
    pub one_m_b1: f32,
    /// `1 − β₂`.
    pub one_m_b2: f32,
    /// `ε`.
    pub eps: f32,
}

impl AdamStep {
    /// The constants of an `optim::Adam` step.
    pub(crate) fn of(k: &crate::optim::AdamKernel<f32>) -> Self {
        AdamStep {
            step_size: k.step_size,
            inv_sqrt_bc2: k.inv_sqrt_bc2,
            b1: k.b1,
            b2: k.b2,
            one_m_b1: k.one_m_b1,
            one_m_b2: k.one_m_b2,
            eps: k.eps,
        }
    }

    /// One element, in the order of `optim`'s portable update (`f32` arithmetic, no fusing).
    #[inline(always)]
    fn scalar(&self, p: &mut f32, g: f32, m: &mut f32, v: &mut f32) {
        *m = self.b1 * *m + self.one_m_b1 * g;
        *v = self.b2 * *v + self.one_m_b2 * g * g;
        *p -= self.step_size * *m / (v.sqrt() * self.inv_sqrt_bc2 + self.eps);
    }
}

/// One Adam step over a whole parameter vector (serially) that also reports whether every
/// new parameter is finite and refreshes the transposed copies of some weight matrices.
///
/// Every element gets exactly the arithmetic of `optim`'s portable update, so the parameters
/// and moments are bit-identical to it. Unlike `Adam::step` it does not check the gradient
/// first: a non-finite gradient entry makes its parameter non-finite (`m` or the ratio
/// `m / √v` is then NaN or infinite), so it shows in the result, after the update.
///
/// The slices are the part of a longer parameter vector that starts at `base`. `mats` lists
/// `(offset, rows, cols)` matrices of that vector (column-major, sorted by offset, disjoint;
/// those outside this part are skipped); the transpose of each (column-major `cols × rows`)
/// is written to the same offset of `wt` (whose element 0 is also at `base`), 16 columns at a
/// time right after their update, while they are still in cache.
///
/// Returns `None` (nothing touched) when the kernel cannot run here or a length or matrix does
/// not fit; `Some(true)` when every new parameter is finite.
#[allow(clippy::too_many_arguments)] // the optimizer's vectors and the transposes
pub fn adam_f32(
    k: &AdamStep,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    base: usize,
    mats: &[(usize, usize, usize)],
    wt: &mut [f32],
) -> Option<bool> {
    let n = p.len();
    if !available() || g.len() != n || m.len() != n || v.len() != n {
        return None;
    }
    let mut end = base;
    let top = base.checked_add(n)?;
    for &(offset, rows, cols) in mats {
        let last = offset.checked_add(rows.checked_mul(cols)?)?;
        if last <= base || offset >= top {
            continue;
        }
        if offset < end || last > top || last - base > wt.len() {
            return None;
        }
        end = last;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present; the four vectors have the same length and every
        // matrix lies inside them and inside `wt` (checked above).
        Some(unsafe { x86::adam(k, p, g, m, v, base, mats, wt) })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = k;
        None
    }
}

/// The weight gradient `G = δ Aᵀ` of a layer (`δ` column-major `m × k`, the `n × k`
/// activations `A` column-major, inner dimension `k` at most one block (256, `KC`), so every tile
/// of `G` is final when computed) consumed tile by tile by the Adam step on that layer's
/// weights: `p` (column-major `m × n`) and its moments `mo`, `vo` are updated with `G` as the
/// gradient, which is never stored, and each finished 16-column group of the new `p` is
/// written transposed into `wt` (column-major `n × m`).
///
/// Every element gets the same product (the chain of [`gemm_f32`]) and the same update
/// (as [`adam_f32`]), so the result is bit-identical to computing `G` and then the step.
/// Returns `None` (nothing touched) when the kernel cannot run here or an operand does not
/// fit; `Some(true)` when every new parameter is finite.
#[allow(clippy::too_many_arguments)] // the product's operands and the optimizer's vectors
pub fn grad_adam_f32(
    step: &AdamStep,
    (m, n, k): (usize, usize, usize),
    delta: &[f32],
    acts: &[f32],
    p: &mut [f32],
    mo: &mut [f32],
    vo: &mut [f32],
    wt: &mut [f32],
) -> Option<bool> {
    let len = [p.len(), mo.len(), vo.len(), wt.len()].into_iter().min()?;
    if !available() || k > KC || !covers(m, n, k, delta, m, acts, n, 1, len) {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present, `k ≤ KC`, and every operand covers its elements (the
        // bounds just checked; see `x86::grad_adam`).
        Some(unsafe { x86::grad_adam(step, (m, n, k), delta, acts, p, mo, vo, wt) })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (step, p, mo, vo, wt);
        None
    }
}

/// Rows `j0 .. j0 + nj` of a column-major `n × m` matrix (the transpose `Wᵀ` of an `m × n`
/// layer, as the critic keeps it), for one thread to write while other threads write other
/// rows of the same matrix. Made only by [`transpose_row_blocks`], which cuts one exclusive
/// borrow of the matrix into disjoint blocks of rows.
pub(crate) struct TransposeRows<'a, T> {
    ptr: *mut T,
    n: usize,
    m: usize,
    j0: usize,
    nj: usize,
    _borrow: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: a block reaches only its own rows, which no other block reaches (they come from one
// exclusive borrow, cut into disjoint row ranges), so moving it to another thread is moving
// exclusive access to those elements.
unsafe impl<T: Send> Send for TransposeRows<'_, T> {}

/// Cuts the column-major `n × m` matrix at the start of `wt` into blocks of `block` rows (the
/// last one shorter), in order. `None` if `wt` is shorter than `n · m` or `block` is 0.
pub(crate) fn transpose_row_blocks<T>(
    wt: &mut [T],
    n: usize,
    m: usize,
    block: usize,
) -> Option<impl Iterator<Item = TransposeRows<'_, T>>> {
    if block == 0 || wt.len() < n.checked_mul(m)? {
        return None;
    }
    let ptr = wt.as_mut_ptr();
    Some((0..n).step_by(block).map(move |j0| TransposeRows {
        ptr,
        n,
        m,
        j0,
        nj: block.min(n - j0),
        _borrow: std::marker::PhantomData,
    }))
}

/// [`grad_adam_f32`] on the columns `rows.first() ..` (`rows.len()` of them) of the `m × n`
/// layer only, so that several threads can each take a block of columns of one step: `p`, `mo`
/// and `vo` hold just those columns (column-major `m × nj`), `acts` holds all `n` rows of the
/// activations (the block reads its own rows), and the new columns are written transposed into
/// the block's rows of the `n × m` transpose.
///
/// Every element gets the arithmetic of [`grad_adam_f32`] (the product's chain does not depend
/// on which columns are computed together), so any split into column blocks is bit-identical
/// to the whole layer at once. Returns `None` (nothing touched) when the kernel cannot run here
/// or an operand does not fit; `Some(true)` when every new parameter is finite.
#[allow(clippy::too_many_arguments)] // the product's operands and the optimizer's vectors
pub(crate) fn grad_adam_cols_f32(
    step: &AdamStep,
    (m, n, k): (usize, usize, usize),
    delta: &[f32],
    acts: &[f32],
    p: &mut [f32],
    mo: &mut [f32],
    vo: &mut [f32],
    rows: &mut TransposeRows<'_, f32>,
) -> Option<bool> {
    let (j0, nj) = (rows.j0, rows.nj);
    let len = [p.len(), mo.len(), vo.len()].into_iter().min()?;
    let b = acts.get(j0..)?;
    if !available()
        || k > KC
        || rows.n != n
        || rows.m != m
        || !covers(m, nj, k, delta, m, b, n, 1, len)
    {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present, `k ≤ KC`, every operand covers its elements (just
        // checked), and `rows` gives this call exclusive access to rows `j0 .. j0 + nj` of the
        // `n × m` transpose at `rows.ptr` (`j0 + nj ≤ n` by construction).
        Some(unsafe {
            x86::grad_adam_cols(step, (m, nj, k), n, delta, b, p, mo, vo, rows.ptr.add(j0))
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (step, p, mo, vo);
        None
    }
}

/// `z := tanh(z + b)` on every column of `z` (column-major, `b.len()` rows per column), with
/// `tanh` the critic's [`crate::mlp_critic::fast_tanh_f32`]: the same operations in the same
/// order on 16 lanes at a time, so every element is bit-identical to the portable loop
/// (tested on a sweep, the special values and every tail length).
///
/// Returns `false` (nothing done) when the kernel cannot run here or `z` is not a whole number
/// of columns.
pub fn bias_tanh_f32(z: &mut [f32], b: &[f32]) -> bool {
    let rows = b.len();
    if !available() || rows == 0 || !z.len().is_multiple_of(rows) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX-512 F is present and `z` holds whole columns of `b.len()` rows.
        unsafe { x86::bias_tanh(z, b) };
        true
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::KC;
    use std::arch::x86_64::*;

    use super::AdamStep;

    /// [`crate::mlp_critic::fast_tanh_f32`] on 16 lanes: each step is the same IEEE operation
    /// (no fused multiply-adds, as in the portable code).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn tanh16(x: __m512) -> __m512 {
        use crate::mlp_critic::{TANH_CLAMP, TANH_LN2_HI, TANH_LN2_LO, TANH_MAGIC, TANH_POLY};
        let c = _mm512_set1_ps;
        let sign = c(-0.0);
        let ax = _mm512_castsi512_ps(_mm512_andnot_epi32(
            _mm512_castps_si512(sign),
            _mm512_castps_si512(x),
        ));
        // `if ax > TANH_CLAMP { TANH_CLAMP } else { ax }`: an ordered comparison, false for
        // NaN, which stays.
        let over = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(ax, c(TANH_CLAMP));
        let ax = _mm512_mask_mov_ps(ax, over, c(TANH_CLAMP));
        let y = _mm512_mul_ps(c(-2.0), ax);
        let magic = c(TANH_MAGIC);
        let shifted = _mm512_add_ps(_mm512_mul_ps(y, c(std::f32::consts::LOG2_E)), magic);
        let n = _mm512_sub_ps(shifted, magic);
        let r = _mm512_sub_ps(
            _mm512_sub_ps(y, _mm512_mul_ps(n, c(TANH_LN2_HI))),
            _mm512_mul_ps(n, c(TANH_LN2_LO)),
        );
        let mut q = c(TANH_POLY[6]);
        for k in (0..6).rev() {
            q = _mm512_add_ps(c(TANH_POLY[k]), _mm512_mul_ps(r, q));
        }
        let em_r = _mm512_add_ps(r, _mm512_mul_ps(_mm512_mul_ps(r, r), q));
        let n_bits = _mm512_sub_epi32(_mm512_castps_si512(shifted), _mm512_castps_si512(magic));
        let two_n = _mm512_castsi512_ps(_mm512_slli_epi32::<23>(_mm512_add_epi32(
            n_bits,
            _mm512_set1_epi32(127),
        )));
        let m = _mm512_add_ps(_mm512_mul_ps(two_n, em_r), _mm512_sub_ps(two_n, c(1.0)));
        let neg_m = _mm512_castsi512_ps(_mm512_xor_epi32(
            _mm512_castps_si512(m),
            _mm512_castps_si512(sign),
        ));
        let t = _mm512_div_ps(neg_m, _mm512_add_ps(c(2.0), m));
        // copysign(t, x): the sign bit from `x`, the rest from `t`.
        _mm512_castsi512_ps(_mm512_ternarylogic_epi32::<0xAC>(
            _mm512_castps_si512(sign),
            _mm512_castps_si512(t),
            _mm512_castps_si512(x),
        ))
    }

    /// See [`super::bias_tanh_f32`].
    ///
    /// # Safety
    /// AVX-512 F must be present and `z.len()` a multiple of `b.len() > 0`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn bias_tanh(z: &mut [f32], b: &[f32]) {
        let rows = b.len();
        let full = rows / 16 * 16;
        let tail: __mmask16 = (1u16 << (rows % 16)).wrapping_sub(1);
        let bp = b.as_ptr();
        for col in z.chunks_exact_mut(rows) {
            let zp = col.as_mut_ptr();
            let mut i = 0;
            while i < full {
                // SAFETY: `i + 16 ≤ rows`, the length of the column and of `b`.
                unsafe {
                    let v = _mm512_add_ps(_mm512_loadu_ps(zp.add(i)), _mm512_loadu_ps(bp.add(i)));
                    _mm512_storeu_ps(zp.add(i), tanh16(v));
                }
                i += 16;
            }
            if tail != 0 {
                // SAFETY: the mask covers the `rows − i < 16` elements left (masked lanes are
                // neither read nor written).
                unsafe {
                    let v = _mm512_add_ps(
                        _mm512_maskz_loadu_ps(tail, zp.add(i)),
                        _mm512_maskz_loadu_ps(tail, bp.add(i)),
                    );
                    _mm512_mask_storeu_ps(zp.add(i), tail, tanh16(v));
                }
            }
        }
    }

    /// The Adam update of 16 lanes, in the order of [`AdamStep::scalar`].
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn adam16(k: &AdamStep, p: __m512, g: __m512, m: __m512, v: __m512) -> [__m512; 3] {
        let m = _mm512_add_ps(
            _mm512_mul_ps(_mm512_set1_ps(k.b1), m),
            _mm512_mul_ps(_mm512_set1_ps(k.one_m_b1), g),
        );
        let v = _mm512_add_ps(
            _mm512_mul_ps(_mm512_set1_ps(k.b2), v),
            _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(k.one_m_b2), g), g),
        );
        let den = _mm512_add_ps(
            _mm512_mul_ps(_mm512_sqrt_ps(v), _mm512_set1_ps(k.inv_sqrt_bc2)),
            _mm512_set1_ps(k.eps),
        );
        let p = _mm512_sub_ps(
            p,
            _mm512_div_ps(_mm512_mul_ps(_mm512_set1_ps(k.step_size), m), den),
        );
        [p, m, v]
    }

    /// See [`super::adam_f32`].
    ///
    /// # Safety
    /// AVX-512 F must be present; the four vectors have the same length; every matrix of
    /// `mats` that overlaps `[base, base + len)` lies inside it and inside `wt` (shifted by
    /// `base`), sorted and disjoint.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn adam(
        k: &AdamStep,
        p: &mut [f32],
        g: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        base: usize,
        mats: &[(usize, usize, usize)],
        wt: &mut [f32],
    ) -> bool {
        let n = p.len();
        let mut s = Pass {
            k,
            p: p.as_mut_ptr(),
            g: g.as_ptr(),
            m: m.as_mut_ptr(),
            v: v.as_mut_ptr(),
            acc: [_mm512_setzero_ps(); 2],
            finite: true,
        };
        let wp = wt.as_mut_ptr();
        let mut at = 0;
        for &(offset, rows, cols) in mats {
            if offset < base || offset >= base + n {
                continue;
            }
            let offset = offset - base;
            // SAFETY: `[at, offset)` and the matrix's elements are inside the vectors, the
            // matrix inside `wt`.
            unsafe {
                s.range(at, offset);
                let mut j0 = 0;
                while j0 < cols {
                    let nj = 16.min(cols - j0);
                    let first = offset + j0 * rows;
                    s.range(first, first + nj * rows);
                    transpose_cols(s.p.add(offset), rows, cols, j0, nj, wp.add(offset));
                    j0 += nj;
                }
            }
            at = offset + rows * cols;
        }
        // SAFETY: `[at, n)` is inside the vectors.
        unsafe { s.range(at, n) };
        let sum = _mm512_add_ps(s.acc[0], s.acc[1]);
        s.finite && _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(sum, sum) == 0
    }

    /// The state of one Adam pass. The finiteness check: `x − x` is 0 for a finite `x` and
    /// NaN otherwise, and a sum with a NaN in it stays NaN.
    struct Pass<'a> {
        k: &'a AdamStep,
        p: *mut f32,
        g: *const f32,
        m: *mut f32,
        v: *mut f32,
        acc: [__m512; 2],
        finite: bool,
    }

    impl Pass<'_> {
        /// Updates elements `[lo, hi)`.
        ///
        /// # Safety
        /// AVX-512 F must be present; `hi` at most the vectors' length.
        #[target_feature(enable = "avx512f")]
        unsafe fn range(&mut self, lo: usize, hi: usize) {
            let k = self.k;
            let (pp, gp, mp, vp) = (self.p, self.g, self.m, self.v);
            let mut i = lo;
            // Two vectors per round: independent divisions in flight.
            while i + 32 <= hi {
                for (h, a) in self.acc.iter_mut().enumerate() {
                    let e = i + 16 * h;
                    // SAFETY: 16 elements from `e`, `e + 16 ≤ hi`.
                    unsafe {
                        let [np, nm, nv] = adam16(
                            k,
                            _mm512_loadu_ps(pp.add(e)),
                            _mm512_loadu_ps(gp.add(e)),
                            _mm512_loadu_ps(mp.add(e)),
                            _mm512_loadu_ps(vp.add(e)),
                        );
                        _mm512_storeu_ps(pp.add(e), np);
                        _mm512_storeu_ps(mp.add(e), nm);
                        _mm512_storeu_ps(vp.add(e), nv);
                        *a = _mm512_add_ps(*a, _mm512_sub_ps(np, np));
                    }
                }
                i += 32;
            }
            for e in i..hi {
                // SAFETY: `e < hi`.
                let (pe, me, ve) = unsafe { (&mut *pp.add(e), &mut *mp.add(e), &mut *vp.add(e)) };
                // SAFETY: `e < hi`.
                k.scalar(pe, unsafe { *gp.add(e) }, me, ve);
                self.finite &= pe.is_finite();
            }
        }
    }

    /// Columns `j0 .. j0 + nj` (`nj ≤ 16`) of the column-major matrix with `rows` rows at `sp`
    /// written transposed to `dp` (column-major with leading dimension `cols`: element `(j, i)`
    /// of the transpose at `j + i · cols`): 16 × 16 register blocks, the rows past the last
    /// full block (or all rows of a narrower group) one by one.
    ///
    /// # Safety
    /// AVX-512 F must be present; `sp` holds columns `.. j0 + nj` (`rows` each) and `dp`
    /// `(rows − 1) · cols + j0 + nj` elements, `j0 + nj ≤ cols`.
    #[target_feature(enable = "avx512f")]
    unsafe fn transpose_cols(
        sp: *const f32,
        rows: usize,
        cols: usize,
        j0: usize,
        nj: usize,
        dp: *mut f32,
    ) {
        let full = if nj == 16 { rows - rows % 16 } else { 0 };
        for i0 in (0..full).step_by(16) {
            // SAFETY: a full block inside both matrices.
            unsafe { block16(sp, rows, cols, i0, j0, dp) };
        }
        for j in j0..j0 + nj {
            for i in full..rows {
                // SAFETY: `i < rows`, `j < cols`.
                unsafe { *dp.add(j + i * cols) = *sp.add(i + j * rows) };
            }
        }
    }

    /// The 16 × 16 block at rows `i0 ..`, columns `j0 ..` of the column-major `rows × cols`
    /// matrix at `sp` (leading dimension `ld`), written transposed to `dp` (column-major
    /// `cols × rows`).
    ///
    /// # Safety
    /// AVX-512 F must be present; `i0 + 16 ≤ rows`, `j0 + 16 ≤ cols`, both matrices in bounds.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn block16(sp: *const f32, ld: usize, cols: usize, i0: usize, j0: usize, dp: *mut f32) {
        let mut r = [_mm512_setzero_ps(); 16];
        for (q, x) in r.iter_mut().enumerate() {
            // SAFETY: row `i0 ..` of column `j0 + q`, in bounds by the contract.
            *x = unsafe { _mm512_loadu_ps(sp.add(i0 + (j0 + q) * ld)) };
        }
        transpose16(&mut r);
        for (q, x) in r.iter().enumerate() {
            // SAFETY: row `i0 + q` of the transpose, columns `j0 ..`, in bounds.
            unsafe { _mm512_storeu_ps(dp.add(j0 + (i0 + q) * cols), *x) };
        }
    }

    /// Rows and columns of a cache block of [`transpose`].
    const TR_BLOCK: usize = 32;

    /// See [`super::transpose_f32`]; column `j` of the source starts at `src[j·ld]`.
    ///
    /// # Safety
    /// AVX-512 F must be present; `ld ≥ rows`, `(rows − 1) + (cols − 1)·ld < src.len()` and
    /// `dst.len() ≥ rows · cols`. Full 16 × 16 blocks read columns `j0 .. j0 + 16` at rows
    /// `i0 .. i0 + 16` (`i0 + 16 ≤ rows`, `j0 + 16 ≤ cols`) and write the mirrored block; the
    /// edges go element by element.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn transpose(
        src: &[f32],
        rows: usize,
        cols: usize,
        ld: usize,
        dst: &mut [f32],
    ) {
        let (sp, dp) = (src.as_ptr(), dst.as_mut_ptr());
        let (rb, cb) = (rows - rows % 16, cols - cols % 16);
        // 16 × 16 register blocks, row blocks outer, in 32 × 32 cache blocks: 256 × 256 took
        // 11.6 µs this way against 16.0 µs down whole block columns (64 × 64: 15.4, 16 × 16:
        // 11.9; a 256-float leading dimension maps a block column onto few cache sets).
        for ib in (0..rb).step_by(TR_BLOCK) {
            for jb in (0..cb).step_by(TR_BLOCK) {
                for i0 in (ib..rb.min(ib + TR_BLOCK)).step_by(16) {
                    for j0 in (jb..cb.min(jb + TR_BLOCK)).step_by(16) {
                        // SAFETY: a full block inside both matrices (see the contract).
                        unsafe { block16(sp, ld, cols, i0, j0, dp) };
                    }
                }
            }
        }
        // The edges: rows `rb ..` of every column, and columns `cb ..` of rows `0 .. rb`.
        for j in 0..cols {
            let from = if j < cb { rb } else { 0 };
            for i in from..rows {
                // SAFETY: `i < rows`, `j < cols`.
                unsafe { *dp.add(j + i * cols) = *sp.add(i + j * ld) };
            }
        }
    }

    /// Transposes the 16 × 16 block whose columns are `r[0..16]` (so that `r[q]` becomes row
    /// `q`): pairs of lanes, then pairs of pairs, then 128-bit quarters twice.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn transpose16(r: &mut [__m512; 16]) {
        let mut t = [_mm512_setzero_ps(); 16];
        for q in 0..8 {
            t[2 * q] = _mm512_unpacklo_ps(r[2 * q], r[2 * q + 1]);
            t[2 * q + 1] = _mm512_unpackhi_ps(r[2 * q], r[2 * q + 1]);
        }
        for q in 0..4 {
            for h in 0..2 {
                let (a, b) = (
                    _mm512_castps_pd(t[4 * q + h]),
                    _mm512_castps_pd(t[4 * q + 2 + h]),
                );
                r[4 * q + 2 * h] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, b));
                r[4 * q + 2 * h + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, b));
            }
        }
        for q in 0..2 {
            for h in 0..4 {
                let (a, b) = (r[8 * q + h], r[8 * q + 4 + h]);
                t[8 * q + h] = _mm512_shuffle_f32x4::<0x88>(a, b);
                t[8 * q + 4 + h] = _mm512_shuffle_f32x4::<0xdd>(a, b);
            }
        }
        for h in 0..8 {
            let (a, b) = (t[h], t[8 + h]);
            r[h] = _mm512_shuffle_f32x4::<0x88>(a, b);
            r[8 + h] = _mm512_shuffle_f32x4::<0xdd>(a, b);
        }
    }

    /// Rows per tile: two 16-lane registers.
    const MR: usize = 32;
    /// Columns per tile: 2 × 12 accumulators + 2 loads of `A` + a broadcast of `B` fit in the
    /// 32 vector registers.
    const NR: usize = 12;

    /// The lane mask of the first `rows` (≤ 16) lanes.
    #[inline(always)]
    fn lanes(rows: usize) -> __mmask16 {
        if rows >= 16 {
            0xffff
        } else {
            ((1u32 << rows) - 1) as __mmask16
        }
    }

    /// See [`super::gemm_f32`].
    ///
    /// # Safety
    /// AVX-512 F must be present; `c.len() ≥ m·n`, `(m − 1) + (k − 1)·lda < a.len()`,
    /// `(k − 1)·rsb + (n − 1)·csb < b.len()`, `m, n, k ≥ 1`. Every pointer formed below stays
    /// inside these bounds: a tile reads rows `i0 .. i0 + rows` of `A`'s columns `0 .. k` and
    /// `B(p, j)` for its own columns, and writes rows `i0 .. i0 + rows` of its columns of `C`,
    /// masked to `rows`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn gemm(
        c: &mut [f32],
        m: usize,
        n: usize,
        k: usize,
        a: &[f32],
        lda: usize,
        b: &[f32],
        rsb: usize,
        csb: usize,
    ) {
        let mut out = Store { c: c.as_mut_ptr() };
        // SAFETY: forwarded contract.
        unsafe { product(&mut out, m, n, k, a, lda, b, rsb, csb) };
    }

    /// See [`super::grad_adam_f32`].
    ///
    /// # Safety
    /// As [`gemm`] with `A = δ` (`lda = m`), `B = actsᵀ` (`rsb = n`, `csb = 1`), `k ≤ KC`, and
    /// the `m × n` matrices `p`, `mo`, `vo` and `wt` (its transpose) in place of `c`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn grad_adam(
        step: &AdamStep,
        (m, n, k): (usize, usize, usize),
        delta: &[f32],
        acts: &[f32],
        p: &mut [f32],
        mo: &mut [f32],
        vo: &mut [f32],
        wt: &mut [f32],
    ) -> bool {
        // SAFETY: forwarded contract; the whole layer is one block of columns, its transpose
        // `wt` of leading dimension `n`.
        unsafe { grad_adam_cols(step, (m, n, k), n, delta, acts, p, mo, vo, wt.as_mut_ptr()) }
    }

    /// See [`super::grad_adam_cols_f32`]: the `m × nj` block of columns, `acts` from the
    /// block's first row (rows `ld` apart per sample), `wt` at the block's first row of the
    /// transpose (leading dimension `ld`).
    ///
    /// # Safety
    /// As [`grad_adam`] with `B = actsᵀ` strided by `ld` (`rsb = ld`, `csb = 1`), `p`, `mo`,
    /// `vo` of `m · nj` elements, and `wt` valid for the block's rows of the transpose:
    /// element `(j, i)` at `wt + j + i · ld` for `j < nj`, `i < m`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn grad_adam_cols(
        step: &AdamStep,
        (m, nj, k): (usize, usize, usize),
        ld: usize,
        delta: &[f32],
        acts: &[f32],
        p: &mut [f32],
        mo: &mut [f32],
        vo: &mut [f32],
        wt: *mut f32,
    ) -> bool {
        let mut out = AdamOut {
            k: step,
            p: p.as_mut_ptr(),
            m: mo.as_mut_ptr(),
            v: vo.as_mut_ptr(),
            wt,
            rows: m,
            cols: nj,
            ld,
            transposed: 0,
            acc: _mm512_setzero_ps(),
        };
        // SAFETY: forwarded contract.
        unsafe { product(&mut out, m, nj, k, delta, m, acts, ld, 1) };
        _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(out.acc, out.acc) == 0
    }

    /// What a tile does with its finished accumulators.
    trait Epilogue {
        /// Takes the tile's accumulators for inner block `kb ..` (`kb = 0`: the first).
        ///
        /// # Safety
        /// The tile's elements are in bounds of the output (see [`gemm`]).
        unsafe fn tile<const R: usize, const C: usize>(
            &mut self,
            t: &Tile,
            kb: usize,
            acc: &[[__m512; C]; R],
        );
        /// Called when columns `.. j_end` of the output are finished.
        ///
        /// # Safety
        /// As for [`Epilogue::tile`].
        unsafe fn columns_done(&mut self, _j_end: usize) {}
    }

    /// The product stored into `C` (later inner blocks added to it).
    struct Store {
        c: *mut f32,
    }

    impl Epilogue for Store {
        #[inline]
        #[allow(clippy::needless_range_loop)]
        unsafe fn tile<const R: usize, const C: usize>(
            &mut self,
            t: &Tile,
            kb: usize,
            acc: &[[__m512; C]; R],
        ) {
            for j in 0..C {
                for r in 0..R {
                    // SAFETY: rows `16 r ..` of column `j` of the tile, masked to the rows.
                    unsafe {
                        let cp = self.c.add(t.off + j * t.ldc + 16 * r);
                        let x = if kb == 0 {
                            acc[r][j]
                        } else {
                            _mm512_add_ps(acc[r][j], _mm512_maskz_loadu_ps(t.masks[r], cp))
                        };
                        _mm512_mask_storeu_ps(cp, t.masks[r], x);
                    }
                }
            }
        }
    }

    /// The product taken as the gradient of an Adam step on `p` (moments `m`, `v`, all laid
    /// out as the output), with the transposes of finished 16-column groups written to `wt`.
    struct AdamOut<'a> {
        k: &'a AdamStep,
        p: *mut f32,
        m: *mut f32,
        v: *mut f32,
        wt: *mut f32,
        rows: usize,
        cols: usize,
        /// The leading dimension of the transpose at `wt` (`cols` for a whole layer).
        ld: usize,
        /// Columns `.. transposed` are in `wt`.
        transposed: usize,
        /// Finiteness of the new parameters, as in [`Pass`].
        acc: __m512,
    }

    impl Epilogue for AdamOut<'_> {
        #[inline]
        #[allow(clippy::needless_range_loop)]
        unsafe fn tile<const R: usize, const C: usize>(
            &mut self,
            t: &Tile,
            _kb: usize,
            acc: &[[__m512; C]; R],
        ) {
            for j in 0..C {
                for r in 0..R {
                    let e = t.off + j * t.ldc + 16 * r;
                    let mask = t.masks[r];
                    // SAFETY: rows `16 r ..` of column `j` of the tile, masked to the rows
                    // (lanes past them compute on zeros and are not stored).
                    unsafe {
                        let (pp, mp, vp) = (self.p.add(e), self.m.add(e), self.v.add(e));
                        let [np, nm, nv] = adam16(
                            self.k,
                            _mm512_maskz_loadu_ps(mask, pp),
                            acc[r][j],
                            _mm512_maskz_loadu_ps(mask, mp),
                            _mm512_maskz_loadu_ps(mask, vp),
                        );
                        _mm512_mask_storeu_ps(pp, mask, np);
                        _mm512_mask_storeu_ps(mp, mask, nm);
                        _mm512_mask_storeu_ps(vp, mask, nv);
                        self.acc = _mm512_add_ps(self.acc, _mm512_maskz_sub_ps(mask, np, np));
                    }
                }
            }
        }

        unsafe fn columns_done(&mut self, j_end: usize) {
            let upto = if j_end >= self.cols {
                self.cols
            } else {
                j_end / 16 * 16
            };
            while self.transposed < upto {
                let nj = 16.min(upto - self.transposed);
                // SAFETY: columns `transposed .. + nj` are final and in bounds.
                unsafe { transpose_cols(self.p, self.rows, self.ld, self.transposed, nj, self.wt) };
                self.transposed += nj;
            }
        }
    }

    /// The tiled product `A B` handed to `out` tile by tile.
    ///
    /// # Safety
    /// As [`gemm`], with `out` in place of `c`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    unsafe fn product<E: Epilogue>(
        out: &mut E,
        m: usize,
        n: usize,
        k: usize,
        a: &[f32],
        lda: usize,
        b: &[f32],
        rsb: usize,
        csb: usize,
    ) {
        let (ap, bp) = (a.as_ptr(), b.as_ptr());
        let mut j0 = 0;
        while j0 < n {
            let nr = NR.min(n - j0);
            let mut i0 = 0;
            while i0 < m {
                let rows = MR.min(m - i0);
                let masks = [lanes(rows), lanes(rows.saturating_sub(16))];
                // SAFETY: as the function's contract; the tile's origin is in bounds.
                unsafe {
                    let t = Tile {
                        off: i0 + j0 * m,
                        ldc: m,
                        a: ap.add(i0),
                        lda,
                        b: bp.add(j0 * csb),
                        rsb,
                        csb,
                        k,
                        masks,
                    };
                    if rows > 16 {
                        dispatch::<2, E>(&t, nr, out);
                    } else {
                        dispatch::<1, E>(&t, nr, out);
                    }
                }
                i0 += MR;
            }
            j0 += NR;
            // SAFETY: columns `.. j0` are finished.
            unsafe { out.columns_done(j0) };
        }
    }

    /// One tile's operands (the element offset of its origin in the output, pointers to its
    /// first element of `A` and `B`).
    struct Tile {
        off: usize,
        ldc: usize,
        a: *const f32,
        lda: usize,
        b: *const f32,
        rsb: usize,
        csb: usize,
        k: usize,
        masks: [__mmask16; 2],
    }

    /// Runs the tile kernel for `R` registers of rows and `nr` (1 ..= [`NR`]) columns.
    #[target_feature(enable = "avx512f")]
    unsafe fn dispatch<const R: usize, E: Epilogue>(t: &Tile, nr: usize, out: &mut E) {
        // SAFETY: forwarded contract.
        unsafe {
            match nr {
                1 => tile::<R, 1, E>(t, out),
                2 => tile::<R, 2, E>(t, out),
                3 => tile::<R, 3, E>(t, out),
                4 => tile::<R, 4, E>(t, out),
                5 => tile::<R, 5, E>(t, out),
                6 => tile::<R, 6, E>(t, out),
                7 => tile::<R, 7, E>(t, out),
                8 => tile::<R, 8, E>(t, out),
                9 => tile::<R, 9, E>(t, out),
                10 => tile::<R, 10, E>(t, out),
                11 => tile::<R, 11, E>(t, out),
                _ => tile::<R, 12, E>(t, out),
            }
        }
    }

    /// `C(tile) = A(rows) · B(cols)`: `R × C` accumulators, FMA chains over `p` in blocks of
    /// [`KC`], each block's handed to `out`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::needless_range_loop)] // `acc[r][j]` with `av[r]`: indices read clearer
    unsafe fn tile<const R: usize, const C: usize, E: Epilogue>(t: &Tile, out: &mut E) {
        let mut kb = 0;
        while kb < t.k {
            let ke = (kb + KC).min(t.k);
            let mut acc = [[_mm512_setzero_ps(); C]; R];
            for p in kb..ke {
                // SAFETY: row block `p` of `A` and row `p` of `B`'s tile columns are in bounds.
                unsafe {
                    let ap = t.a.add(p * t.lda);
                    let mut av = [_mm512_setzero_ps(); R];
                    for (r, x) in av.iter_mut().enumerate() {
                        *x = _mm512_maskz_loadu_ps(t.masks[r], ap.add(16 * r));
                    }
                    let bp = t.b.add(p * t.rsb);
                    for j in 0..C {
                        let bj = _mm512_set1_ps(*bp.add(j * t.csb));
                        for r in 0..R {
                            acc[r][j] = _mm512_fmadd_ps(av[r], bj, acc[r][j]);
                        }
                    }
                }
            }
            // SAFETY: the tile's elements of the output are in bounds.
            unsafe { out.tile::<R, C>(t, kb, &acc) };
            kb = ke;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrixView, DMatrixViewMut};

    /// Deterministic values in [−1, 1), some exactly zero.
    fn values(len: usize, seed: u64) -> Vec<f32> {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        (0..len)
            .map(|i| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                if i % 37 == 5 {
                    0.0
                } else {
                    (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
                }
            })
            .collect()
    }

    /// How many elements of `got` differ from `want` in any bit.
    fn bits_differ(want: &[f32], got: &[f32]) -> usize {
        want.iter()
            .zip(got)
            .filter(|(x, y)| x.to_bits() != y.to_bits())
            .count()
    }

    /// `matrixmultiply` through nalgebra, as the critic's portable path calls it.
    #[allow(clippy::too_many_arguments)]
    fn reference(
        m: usize,
        n: usize,
        k: usize,
        a: &[f32],
        (rsa, csa): (usize, usize),
        b: &[f32],
        rsb: usize,
        csb: usize,
    ) -> Vec<f32> {
        let mut c = vec![f32::NAN; m * n];
        let av = DMatrixView::from_slice_with_strides(a, m, k, rsa, csa);
        let bv = DMatrixView::from_slice_with_strides(b, k, n, rsb, csb);
        DMatrixViewMut::from_slice(&mut c, m, n).gemm(1.0, &av, &bv, 0.0);
        c
    }

    /// Every shape the critic multiplies (Hopper, HalfCheetah and Ant layers at their
    /// minibatch and values sizes, the split blocks), odd sizes that leave masked row tiles and
    /// narrow column tiles, inner dimensions over one `KC` block, and strided (transposed) `B`.
    #[test]
    fn gemm_equals_matrixmultiply_bit_for_bit() {
        if skip_without_avx512() {
            return;
        }
        let shapes: &[(usize, usize, usize)] = &[
            (256, 256, 20),
            (256, 20, 256),
            (256, 11, 20),
            (256, 20, 11),
            (256, 256, 17),
            (256, 256, 107),
            (256, 107, 256),
            (256, 17, 107),
            (256, 107, 17),
            (256, 256, 320),
            (256, 320, 256),
            (256, 105, 1463),
            (256, 1463, 105),
            (256, 256, 513),
            (64, 64, 30),
            (7, 9, 6),
            (17, 6, 13),
            (33, 257, 25),
            (255, 600, 31),
            (48, 512, 12),
        ];
        for (t, &(m, k, n)) in shapes.iter().enumerate() {
            let a = values(m * k, 3 * t as u64 + 1);
            // B column-major (k × n) and the same values read as a transposed view.
            let b = values(k * n, 3 * t as u64 + 2);
            for (rsb, csb) in [(1, k), (n, 1)] {
                let want = reference(m, n, k, &a, (1, m), &b, rsb, csb);
                let mut got = vec![f32::NAN; m * n];
                assert!(gemm_f32(&mut got, m, n, k, &a, m, &b, rsb, csb));
                let bad = bits_differ(&want, &got);
                assert_eq!(
                    bad, 0,
                    "{m}×{k}×{n}, B strides ({rsb}, {csb}): {bad} differ"
                );
            }
            // A as a block of a taller matrix (lda > m), as the critic's row splits read it.
            let lda = m + 3;
            let a_tall = values(lda * k, 3 * t as u64 + 3);
            let want = reference(m, n, k, &a_tall, (1, lda), &b, 1, k);
            let mut got = vec![0.0; m * n];
            assert!(gemm_f32(&mut got, m, n, k, &a_tall, lda, &b, 1, k));
            assert!(
                want.iter()
                    .zip(&got)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }

    /// `A` and its (row, column) strides, then `B` and its.
    type Operands<'a> = (&'a [f32], (usize, usize), &'a [f32], (usize, usize));

    /// The packed product against `matrixmultiply` on the layouts the critic hands it: a
    /// row-major `A` (`Wᵀ` as a view of `W`, also a block of its rows), a `B` strided by rows
    /// (`Aᵀ` in `δ Aᵀ`, also a block of the activations' rows, leading dimension > columns),
    /// both, inner dimensions over one `KC` block, and edges that leave partial 16 × 16 blocks.
    /// Run twice per shape with the same buffers, so the second call reuses (and must not be
    /// misled by) grown buffers.
    #[test]
    fn packed_gemm_equals_matrixmultiply_bit_for_bit() {
        if skip_without_avx512() {
            return;
        }
        // (m, k, n, extra leading dimension of A's rows, of B's rows)
        let shapes: &[(usize, usize, usize, usize, usize)] = &[
            (256, 256, 320, 0, 0),
            (256, 320, 256, 0, 0),
            (256, 1463, 256, 0, 0),
            (256, 256, 1463, 0, 0),
            (256, 1463, 128, 0, 128),
            (128, 256, 350, 128, 0),
            (33, 300, 70, 5, 9),
            (17, 65, 33, 0, 1),
            (250, 513, 47, 3, 0),
        ];
        let (mut pa, mut pb) = (Vec::new(), Vec::new());
        for (t, &(m, k, n, xa, xb)) in shapes.iter().enumerate() {
            // A row-major: A(i, p) at i·(k + xa) + p.
            let rsa = k + xa;
            let a = values(m * rsa, 5 * t as u64 + 1);
            // B strided by rows: B(p, j) at p·(n + xb) + j.
            let rsb = n + xb;
            let b = values(k * rsb, 5 * t as u64 + 2);
            let a_col = values(m * k, 5 * t as u64 + 3);
            let b_col = values(k * n, 5 * t as u64 + 4);
            let cases: [Operands<'_>; 3] = [
                (&a, (rsa, 1), &b_col, (1, k)),
                (&a_col, (1, m), &b, (rsb, 1)),
                (&a, (rsa, 1), &b, (rsb, 1)),
            ];
            for (a, (rsa, csa), b, (rsb, csb)) in cases {
                let want = reference(m, n, k, a, (rsa, csa), b, rsb, csb);
                for round in 0..2 {
                    let mut got = vec![f32::NAN; m * n];
                    assert!(gemm_packed_f32(
                        &mut got,
                        (m, n, k),
                        (a, rsa, csa),
                        (b, rsb, csb),
                        Some((&mut pa, &mut pb)),
                    ));
                    let bad = bits_differ(&want, &got);
                    assert_eq!(
                        bad, 0,
                        "{m}×{k}×{n}, A strides ({rsa}, {csa}), B strides ({rsb}, {csb}), round {round}: {bad} differ"
                    );
                }
            }
        }
        // No unit stride, an operand too short, or a copy needed without buffers: refused,
        // nothing written.
        let a = values(64 * 64 * 2, 1);
        let mut c = vec![7.0; 64 * 64];
        for (a_op, packs) in [
            ((&a[..], 2, 128), true),
            ((&a[..100], 64, 1), true),
            ((&a[..], 64, 1), false),
        ] {
            let packs = packs.then_some((&mut pa, &mut pb));
            let b_op = (&a[..], 1, 64);
            assert!(!gemm_packed_f32(&mut c, (64, 64, 64), a_op, b_op, packs));
        }
        assert!(c.iter().all(|&x| x == 7.0));
    }

    #[test]
    fn transpose_moves_every_element() {
        if skip_without_avx512() {
            return;
        }
        for &(rows, cols) in &[
            (256, 256),
            (16, 16),
            (256, 11),
            (11, 256),
            (33, 47),
            (1, 5),
            (64, 400),
        ] {
            let src = values(rows * cols, (rows * 1000 + cols) as u64);
            let mut dst = vec![f32::NAN; rows * cols];
            assert!(transpose_f32(&src, rows, cols, &mut dst));
            for i in 0..rows {
                for j in 0..cols {
                    assert_eq!(
                        dst[j + i * cols].to_bits(),
                        src[i + j * rows].to_bits(),
                        "{rows}×{cols} at ({i}, {j})"
                    );
                }
            }
        }
        let mut short = vec![0.0; 15];
        assert!(!transpose_f32(&[0.0; 16], 4, 4, &mut short));
    }

    /// The vector `tanh(z + b)` against the portable `fast_tanh_f32` loop, bit for bit: a dense
    /// sweep of [−12, 12] (both branches of the clamp, the `n = 0` range, the saturation), the
    /// special values (±0, ±∞, NaN, subnormals, the clamp's edge), random biases, and columns
    /// of every length from 1 to 40 (the masked tail) as well as the critic's 256.
    #[test]
    fn bias_tanh_equals_the_portable_loop_bit_for_bit() {
        if skip_without_avx512() {
            return;
        }
        let portable = |z: &mut [f32], b: &[f32]| {
            for col in z.chunks_exact_mut(b.len()) {
                for (x, &bi) in col.iter_mut().zip(b) {
                    *x = crate::mlp_critic::fast_tanh_f32(*x + bi);
                }
            }
        };
        let mut inputs: Vec<f32> = vec![
            0.0,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            1e-45,
            -1e-45,
            1e-30,
            9.0,
            -9.0,
            f32::from_bits(9.0f32.to_bits() + 1),
            f32::from_bits(9.0f32.to_bits() - 1),
            f32::MAX,
            f32::MIN,
            0.346_573_6, // ln 2 / 2, where n switches from 0
        ];
        let mut x = -12.0f32;
        while x < 12.0 {
            inputs.push(x);
            x += 1.0 / 1024.0 + x.abs() * 1e-4;
        }
        inputs.extend(values(4096, 7).iter().map(|v| v * 4.0));
        let mut checked = 0;
        for rows in (1..=40).chain([256]) {
            let len = inputs.len() / rows * rows;
            for b in [vec![0.0; rows], values(rows, rows as u64)] {
                let mut want = inputs[..len].to_vec();
                let mut got = want.clone();
                portable(&mut want, &b);
                assert!(bias_tanh_f32(&mut got, &b));
                for (i, (w, g)) in want.iter().zip(&got).enumerate() {
                    assert_eq!(
                        w.to_bits(),
                        g.to_bits(),
                        "rows {rows}, element {i}: input {}, bias {}",
                        inputs[i],
                        b[i % rows]
                    );
                }
                checked += len;
            }
        }
        assert!(checked > 1_000_000);
        // Not whole columns, or no rows: nothing done.
        let mut z = vec![1.0f32; 10];
        assert!(!bias_tanh_f32(&mut z, &[0.0; 3]));
        assert!(!bias_tanh_f32(&mut z, &[]));
        assert!(z.iter().all(|&v| v == 1.0));
    }

    /// The SIMD Adam pass against the portable `Adam::step`: parameters and both moments bit
    /// for bit over several steps (vector body and scalar tail), and non-finite values seen.
    #[test]
    fn adam_equals_the_portable_update_bit_for_bit() {
        use crate::optim::{Adam, AdamConfig};
        if skip_without_avx512() {
            return;
        }
        let step_of = |k: crate::optim::AdamKernel<f32>| AdamStep::of(&k);
        let n = 32 * 80 + 21;
        let cfg = AdamConfig::with_lr(3e-4);
        let (mut portable, mut fused) = (
            Adam::<f32>::new(n, cfg).unwrap(),
            Adam::<f32>::new(n, cfg).unwrap(),
        );
        let mut p1 = values(n, 11);
        let mut p2 = p1.clone();
        for step in 0..5 {
            let g: Vec<f32> = values(n, 20 + step).iter().map(|x| x * 0.01).collect();
            portable.step(&mut p1, &g).unwrap();
            let (k, m, v) = fused.begin_external(&p2, &g).unwrap();
            let k = step_of(k);
            assert_eq!(adam_f32(&k, &mut p2, &g, m, v, 0, &[], &mut []), Some(true));
            let bits = |x: &[f32]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&p1), bits(&p2), "params after step {step}");
            assert_eq!(portable, fused, "moments after step {step}");
        }
        // With transposed copies of two matrices inside the vector (16-column groups, a
        // narrower last group, rows past the last full block): the same update, and each copy
        // is the transpose of the updated matrix.
        let mats = [(7, 40, 37), (7 + 40 * 37 + 3, 32, 17)];
        let g: Vec<f32> = values(n, 30).iter().map(|x| x * 0.01).collect();
        let mut p3 = p2.clone();
        let (k, m, v) = portable.begin_external(&p2, &g).unwrap();
        assert_eq!(
            adam_f32(&step_of(k), &mut p2, &g, m, v, 0, &[], &mut []),
            Some(true)
        );
        let (k, m, v) = fused.begin_external(&p3, &g).unwrap();
        let mut wt = vec![f32::NAN; n];
        assert_eq!(
            adam_f32(&step_of(k), &mut p3, &g, m, v, 0, &mats, &mut wt),
            Some(true)
        );
        assert_eq!(portable, fused);
        assert!(p2.iter().zip(&p3).all(|(a, b)| a.to_bits() == b.to_bits()));
        for &(off, rows, cols) in &mats {
            for i in 0..rows {
                for j in 0..cols {
                    assert_eq!(
                        wt[off + j + i * cols].to_bits(),
                        p3[off + i + j * rows].to_bits()
                    );
                }
            }
        }
        assert_eq!(
            adam_f32(
                &step_of(k),
                &mut p3,
                &g,
                &mut [0.0; 1],
                &mut [0.0; 1],
                0,
                &[],
                &mut []
            ),
            None
        );
        // A non-finite gradient entry, in the vector body and in the tail.
        for at in [5, n - 3] {
            let mut g = vec![0.001f32; n];
            g[at] = f32::INFINITY;
            let (k, m, v) = fused.begin_external(&p2, &g).unwrap();
            let k = step_of(k);
            let mut p = p2.clone();
            assert_eq!(
                adam_f32(&k, &mut p, &g, m, v, 0, &[], &mut []),
                Some(false),
                "inf at {at}"
            );
            assert!(!p[at].is_finite());
        }
        let mut short = vec![0.0; 3];
        let k = AdamStep {
            step_size: 1.0,
            inv_sqrt_bc2: 1.0,
            b1: 0.9,
            b2: 0.999,
            one_m_b1: 0.1,
            one_m_b2: 0.001,
            eps: 1e-8,
        };
        assert_eq!(
            adam_f32(
                &k,
                &mut short,
                &[0.0; 2],
                &mut [0.0; 3],
                &mut [0.0; 3],
                0,
                &[],
                &mut []
            ),
            None
        );
    }

    /// The gradient product consumed by the Adam step equals the product stored, then the
    /// step, then the transpose, bit for bit (the critic's `δ Aᵀ` operands and layouts).
    #[test]
    fn grad_adam_equals_product_then_step() {
        if skip_without_avx512() {
            return;
        }
        let k = AdamStep {
            step_size: 3e-3,
            inv_sqrt_bc2: 7.3,
            b1: 0.9,
            b2: 0.999,
            one_m_b1: 0.1,
            one_m_b2: 0.001,
            eps: 1e-8,
        };
        for (t, &(fo, fi, batch)) in [
            (256, 256, 20),
            (40, 37, 17),
            (33, 20, 64),
            (17, 48, 6),
            (64, 64, 256),
        ]
        .iter()
        .enumerate()
        {
            let seed = 10 * t as u64;
            let delta = values(fo * batch, seed + 1);
            let acts = values(fi * batch, seed + 2);
            let p0 = values(fo * fi, seed + 3);
            let m0: Vec<f32> = values(fo * fi, seed + 4).iter().map(|x| x * 0.01).collect();
            let v0: Vec<f32> = values(fo * fi, seed + 5)
                .iter()
                .map(|x| x * x * 1e-4)
                .collect();
            // Reference: ∂W = δ Aᵀ stored, the Adam pass, the transpose.
            let mut g = vec![0.0; fo * fi];
            assert!(gemm_f32(&mut g, fo, fi, batch, &delta, fo, &acts, fi, 1));
            let (mut p1, mut m1, mut v1) = (p0.clone(), m0.clone(), v0.clone());
            assert_eq!(
                adam_f32(&k, &mut p1, &g, &mut m1, &mut v1, 0, &[], &mut []),
                Some(true)
            );
            let mut wt1 = vec![0.0; fo * fi];
            assert!(transpose_f32(&p1, fo, fi, &mut wt1));
            let (mut p2, mut m2, mut v2) = (p0.clone(), m0.clone(), v0.clone());
            let mut wt2 = vec![f32::NAN; fo * fi];
            let got = grad_adam_f32(
                &k,
                (fo, fi, batch),
                &delta,
                &acts,
                &mut p2,
                &mut m2,
                &mut v2,
                &mut wt2,
            );
            assert_eq!(got, Some(true), "{fo}×{fi}×{batch}");
            let bits = |x: &[f32]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&p1), bits(&p2), "params {fo}×{fi}×{batch}");
            assert_eq!(bits(&m1), bits(&m2), "m {fo}×{fi}×{batch}");
            assert_eq!(bits(&v1), bits(&v2), "v {fo}×{fi}×{batch}");
            assert_eq!(bits(&wt1), bits(&wt2), "transpose {fo}×{fi}×{batch}");
        }
        // A non-finite gradient shows; more than one inner block is refused.
        let mut delta = values(16 * 8, 99);
        delta[3] = f32::INFINITY;
        let acts = values(16 * 8, 98);
        let (mut p, mut m, mut v, mut wt) = (
            vec![0.5; 256],
            vec![0.0; 256],
            vec![0.0; 256],
            vec![0.0; 256],
        );
        let mut run = |dims, a: &[f32], b: &[f32]| {
            grad_adam_f32(&k, dims, a, b, &mut p, &mut m, &mut v, &mut wt)
        };
        assert_eq!(run((16, 16, 8), &delta, &acts), Some(false));
        let long = values(16 * (KC + 1), 97);
        assert_eq!(run((16, 16, KC + 1), &long, &long), None);
    }

    #[test]
    fn gemm_refuses_operands_that_do_not_cover() {
        if skip_without_avx512() {
            return;
        }
        let a = vec![1.0; 20];
        let b = vec![1.0; 20];
        let mut c = vec![0.0; 16];
        assert!(!gemm_f32(&mut c, 4, 4, 5, &a, 4, &b, 1, 6)); // B needs 24
        assert!(!gemm_f32(&mut c, 4, 4, 6, &a, 4, &b, 1, 5)); // A needs 24
        assert!(!gemm_f32(&mut c, 5, 4, 4, &a, 5, &b, 1, 4)); // C needs 20
        assert!(!gemm_f32(&mut c, 4, 4, 4, &a, 3, &b, 1, 4)); // lda < m
        assert!(gemm_f32(&mut c, 4, 4, 5, &a, 4, &b, 1, 5));
        assert!(c.iter().all(|&x| x == 5.0));
    }
}
