//! The default critic: a multilayer perceptron `V_w(s)` with tanh hidden layers and a linear
//! scalar output, fitted with [`Adam`] on minibatches of ½(V − Ĝ)².
//!
//! The paper (Lei et al., Section 4 and Table 2) uses a (256, 256) tanh critic trained with
//! Adam at learning rate 3e-4 for `M` epochs of `L` minibatches per iteration; these are the
//! defaults of [`MlpCriticConfig`].
//!
//! # Layout
//!
//! A batch is held with **samples as columns**: the row-major `rows × obs_dim` observation
//! batch of the [`Critic`] contract is, read column-major, exactly the `obs_dim × rows`
//! matrix `X`. Each layer stores `W` (`fan_out × fan_in`, column-major) followed by `b`
//! (`fan_out`) in one flat parameter vector, so a single [`Adam`] steps all of them. The
//! forward pass is `Z = W A + b 1ᵀ`, `A' = tanh(Z)`; the back-propagation products `δ Aᵀ` and
//! `Wᵀ δ` are expressed as nalgebra `gemm` calls on zero-copy strided (transposed) views, so
//! every large product goes through nalgebra's `matrixmultiply` kernel — or, for `f32` on a
//! CPU with AVX-512, through the crate's own kernel (every product with no dimension ≤ 5),
//! which reads a column-major `A` in place instead of packing it (`Wᵀ δ` reads a kept copy of
//! `Wᵀ` for minibatches of at most 256 rows; a row-major operand is otherwise copied into
//! scratch of the critic's, sized before the fit, never allocated per product) and gives the
//! same numbers bit for bit (`zoac_core::simd`; `ZOAC_SIMD=0` turns it off).
//! Products with a dimension ≤ 5 (e.g. a first layer over 3 observations) take a plain loop
//! instead, because nalgebra's non-`matrixmultiply` fallback mishandles strided operands. The
//! scalar output layer is done by hand (dot products and axpys).
//!
//! `f32` hidden units use [`fast_tanh_f32`] (within 2e-7 of `tanh`, and vectorizable: libm's
//! `tanhf` was 65 % of the fit time); `f64` uses the standard library's `tanh`.
//!
//! # Errors during `fit`
//!
//! Inputs are checked before anything changes. A non-finite loss is detected before its step;
//! a non-finite gradient or weight after some steps of the call have been taken, which are not
//! rolled back: treat the critic as unusable after such an error (resume from a checkpoint).
//!
//! # Initialisation
//!
//! As PyTorch's `nn.Linear` default: every weight and bias of a layer is drawn from
//! `U(−1/√fan_in, 1/√fan_in)`, in f64 from the caller's [`ZRng`], then rounded to `T`.
//! Draw order: layer by layer from the input; within a layer the weights in storage
//! (column-major) order, then the biases.
//!
//! # Scratch
//!
//! All buffers of the forward and backward passes are owned by the critic, are not
//! serialized, and are rebuilt lazily: they grow only when a larger batch arrives, so after
//! warm-up the critic itself allocates nothing in [`Critic::values`] or [`Critic::fit`]. The
//! one allocation left is `matrixmultiply`'s packing buffer, one per product it computes (five
//! per minibatch step for two hidden layers, one or two with the AVX-512 kernel;
//! `tests/critic_no_alloc.rs` counts them exactly).
//! Equality and serialization see only the configuration, the weights and the Adam state.

use crate::critic::{Critic, FitReport};
use crate::error::{Error, Result, check_finite, check_len};
use crate::optim::{Adam, AdamConfig};
use crate::seed::ZRng;
use nalgebra::{DMatrixView, DMatrixViewMut, RealField};
use num_traits::Float;
use rand::RngExt;
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest hidden-layer width accepted by [`MlpCriticConfig::validate`].
pub const MAX_HIDDEN_WIDTH: usize = 1 << 16;

/// Most weights and biases a critic may have ([`MlpCriticConfig::validate`] and
/// [`MlpCritic::new`]): the fit keeps several copies of them (gradient, Adam's moments, `Wᵀ`).
pub const MAX_CRITIC_PARAMS: usize = 1 << 28;

/// Samples per forward pass in [`Critic::values`] (larger batches are processed in chunks, so
/// the scratch stays small).
const VALUES_CHUNK: usize = 512;

/// The floating-point types the critic computes in: `f32` (the default, for speed) and `f64`.
///
/// The trait is sealed: the fast matrix products rely on nalgebra dispatching exactly these two
/// types to `matrixmultiply`.
pub trait CriticScalar:
    RealField + Float + Copy + Serialize + DeserializeOwned + Send + Sync + sealed::Sealed + 'static
{
    /// `x` rounded to `Self`.
    fn of_f64(x: f64) -> Self;
    /// `self` as `f64` (exact).
    fn as_f64(self) -> f64;
    /// The hidden-layer activation `tanh(self)`: [`fast_tanh_f32`] for `f32`, the standard
    /// library's `tanh` for `f64`.
    fn tanh_act(self) -> Self;
}

/// `tanh(x)` in `f32` without a libm call, so that it vectorizes (the libm `tanhf` was 65 % of
/// the critic's fit time).
///
/// `tanh(x) = −m / (2 + m)` with `m = expm1(−2|x|)`, sign restored at the end. `expm1(y)` is a
/// Cody–Waite reduction `y = n ln 2 + r`, `|r| ≤ ln 2 / 2`, then
/// `expm1(y) = 2ⁿ expm1(r) + (2ⁿ − 1)` with a degree-8 Taylor polynomial for `expm1(r)` and
/// `2ⁿ` assembled from its exponent bits; for `n = 0` this is `expm1(r)` itself, so small `x`
/// keep full relative accuracy. `|x|` is clamped at 9 (where `tanh` is 1 in `f32`).
/// The result is within 2e-7 of the exact value on [−20, 20] (1.5e-7 measured; tested, with the
/// relative error near 0), is odd, and keeps NaN.
#[inline(always)]
pub fn fast_tanh_f32(x: f32) -> f32 {
    // Clamp with a comparison that is false for NaN, so NaN propagates.
    let ax = x.abs();
    let ax = if ax > TANH_CLAMP { TANH_CLAMP } else { ax };
    let y = -2.0 * ax; // ∈ [−18, 0]
    let shifted = y * std::f32::consts::LOG2_E + TANH_MAGIC;
    let n = shifted - TANH_MAGIC;
    let r = (y - n * TANH_LN2_HI) - n * TANH_LN2_LO;
    // expm1(r) = r + r² (1/2 + r (1/6 + …)), Horner from the innermost term.
    let mut q = TANH_POLY[6];
    for k in (0..6).rev() {
        q = TANH_POLY[k] + r * q;
    }
    let em_r = r + r * r * q;
    // 2ⁿ from the integer held in the low mantissa bits of `shifted` (n ∈ [−26, 0]).
    let n_bits = shifted.to_bits().wrapping_sub(TANH_MAGIC.to_bits());
    let two_n = f32::from_bits(n_bits.wrapping_add(127) << 23);
    let m = two_n * em_r + (two_n - 1.0);
    let t = -m / (2.0 + m);
    t.copysign(x)
}

/// [`fast_tanh_f32`]'s constants, shared with its AVX-512 form (`crate::simd`): `|x|` is
/// clamped here (`tanh` is 1 in `f32` beyond it).
pub(crate) const TANH_CLAMP: f32 = 9.0;
/// 1.5 · 2²³: adding it rounds to an integer.
pub(crate) const TANH_MAGIC: f32 = 12_582_912.0;
/// ln 2 split so that `n · TANH_LN2_HI` is exact for `|n| < 2⁸`.
pub(crate) const TANH_LN2_HI: f32 = 0.693_145_75;
/// See [`TANH_LN2_HI`].
pub(crate) const TANH_LN2_LO: f32 = 1.428_606_8e-6;
/// `1/(k + 2)!` for `k = 0..7`: the Taylor polynomial of `(expm1(r) − r) / r²`.
pub(crate) const TANH_POLY: [f32; 7] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
];

// `Sealed` cannot be named outside the crate, so the crate-private `AdamKernel` in its
// methods is never reachable from outside either.
#[allow(private_interfaces)]
mod sealed {
    use crate::optim::AdamKernel;
    use crate::simd::{AdamStep, TransposeRows};

    /// Only `f32` and `f64`.
    pub trait Sealed: Sized {
        /// `c = a · b` by [`crate::simd::gemm_packed_f32`] (bit-identical to
        /// `matrixmultiply`) when it can run; `false` (nothing done) otherwise. Arguments as
        /// there.
        fn gemm_kernel(
            _c: &mut [Self],
            _dims: (usize, usize, usize),
            _a: (&[Self], usize, usize),
            _b: (&[Self], usize, usize),
            _packs: Option<(&mut Vec<Self>, &mut Vec<Self>)>,
        ) -> bool {
            false
        }

        /// `dst := srcᵀ` by [`crate::simd::transpose_f32`] when it can run; `false` (nothing
        /// done) otherwise. Arguments as there.
        fn transpose_kernel(_src: &[Self], _rows: usize, _cols: usize, _dst: &mut [Self]) -> bool {
            false
        }

        /// [`crate::simd::grad_adam_f32`] with the step's constants `k`; `None` (nothing done)
        /// where it cannot run.
        #[allow(clippy::too_many_arguments)]
        fn grad_adam_kernel(
            _k: &AdamKernel<Self>,
            _dims: (usize, usize, usize),
            _delta: &[Self],
            _acts: &[Self],
            _p: &mut [Self],
            _mo: &mut [Self],
            _vo: &mut [Self],
            _wt: &mut [Self],
        ) -> Option<bool> {
            None
        }

        /// [`crate::simd::grad_adam_cols_f32`] with the step's constants `k`; `None` (nothing
        /// done) where it cannot run.
        #[allow(clippy::too_many_arguments)]
        fn grad_adam_cols_kernel(
            _k: &AdamKernel<Self>,
            _dims: (usize, usize, usize),
            _delta: &[Self],
            _acts: &[Self],
            _p: &mut [Self],
            _mo: &mut [Self],
            _vo: &mut [Self],
            _rows: &mut TransposeRows<'_, Self>,
        ) -> Option<bool> {
            None
        }

        /// `z := tanh(z + b)` per column by [`crate::simd::bias_tanh_f32`] when it can run;
        /// `false` (nothing done) otherwise.
        fn bias_tanh_kernel(_z: &mut [Self], _b: &[Self]) -> bool {
            false
        }

        /// Whether [`Sealed::adam_fused`] runs here.
        fn adam_fused_available() -> bool {
            false
        }

        /// [`crate::simd::adam_f32`] with the step's constants `k`; `None` (nothing done) where
        /// it cannot run.
        #[allow(clippy::too_many_arguments)]
        fn adam_fused(
            _k: &AdamKernel<Self>,
            _p: &mut [Self],
            _g: &[Self],
            _m: &mut [Self],
            _v: &mut [Self],
            _base: usize,
            _mats: &[(usize, usize, usize)],
            _wt: &mut [Self],
        ) -> Option<bool> {
            None
        }
    }
    impl Sealed for f32 {
        fn gemm_kernel(
            c: &mut [f32],
            dims: (usize, usize, usize),
            a: (&[f32], usize, usize),
            b: (&[f32], usize, usize),
            packs: Option<(&mut Vec<f32>, &mut Vec<f32>)>,
        ) -> bool {
            crate::simd::gemm_packed_f32(c, dims, a, b, packs)
        }

        fn transpose_kernel(src: &[f32], rows: usize, cols: usize, dst: &mut [f32]) -> bool {
            crate::simd::transpose_f32(src, rows, cols, dst)
        }

        fn adam_fused_available() -> bool {
            crate::simd::available()
        }

        fn bias_tanh_kernel(z: &mut [f32], b: &[f32]) -> bool {
            crate::simd::bias_tanh_f32(z, b)
        }

        #[allow(clippy::too_many_arguments)]
        fn grad_adam_kernel(
            k: &AdamKernel<f32>,
            dims: (usize, usize, usize),
            delta: &[f32],
            acts: &[f32],
            p: &mut [f32],
            mo: &mut [f32],
            vo: &mut [f32],
            wt: &mut [f32],
        ) -> Option<bool> {
            crate::simd::grad_adam_f32(&AdamStep::of(k), dims, delta, acts, p, mo, vo, wt)
        }

        #[allow(clippy::too_many_arguments)]
        fn grad_adam_cols_kernel(
            k: &AdamKernel<f32>,
            dims: (usize, usize, usize),
            delta: &[f32],
            acts: &[f32],
            p: &mut [f32],
            mo: &mut [f32],
            vo: &mut [f32],
            rows: &mut TransposeRows<'_, f32>,
        ) -> Option<bool> {
            crate::simd::grad_adam_cols_f32(&AdamStep::of(k), dims, delta, acts, p, mo, vo, rows)
        }

        #[allow(clippy::too_many_arguments)]
        fn adam_fused(
            k: &AdamKernel<f32>,
            p: &mut [f32],
            g: &[f32],
            m: &mut [f32],
            v: &mut [f32],
            base: usize,
            mats: &[(usize, usize, usize)],
            wt: &mut [f32],
        ) -> Option<bool> {
            crate::simd::adam_f32(&AdamStep::of(k), p, g, m, v, base, mats, wt)
        }
    }
    impl Sealed for f64 {}
}

impl CriticScalar for f32 {
    #[inline]
    fn of_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn as_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn tanh_act(self) -> Self {
        fast_tanh_f32(self)
    }
}

impl CriticScalar for f64 {
    #[inline]
    fn of_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn as_f64(self) -> f64 {
        self
    }
    #[inline]
    fn tanh_act(self) -> Self {
        f64::tanh(self)
    }
}

/// Configuration of [`MlpCritic`] (the `[critic]` section of a run config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlpCriticConfig {
    /// Hidden-layer widths, input side first (tanh units). Empty gives a linear critic.
    pub hidden: Vec<usize>,
    /// The critic's Adam optimizer.
    pub adam: AdamConfig,
    /// `M`: passes over the data per [`Critic::fit`] call.
    pub epochs: usize,
    /// `L`: minibatches per epoch; the batch size is `ceil(rows / L)`. Not used when
    /// `minibatch_size` is set.
    pub minibatches: usize,
    /// Rows per minibatch instead of a number of minibatches: each epoch takes
    /// `ceil(rows / minibatch_size)` steps, the last on the remainder. This is how the ZOAC
    /// authors' code sets its critic (`critic_minibatch_size`), and it keeps the batch fixed
    /// when episode ends make an iteration's row count vary.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub minibatch_size: Option<usize>,
    /// How the weights are drawn: [`CriticInit::Uniform`] (the default) or
    /// [`CriticInit::Orthogonal`], the ZOAC authors' critic.
    #[serde(skip_serializing_if = "CriticInit::is_uniform")]
    pub init: CriticInit,
}

/// The critic's initial weights ([`MlpCriticConfig::init`]; `init = "uniform"` or
/// `"orthogonal"` in a config file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CriticInit {
    /// PyTorch's `nn.Linear` default: weights and biases `U(−1/√fan_in, 1/√fan_in)`.
    #[default]
    Uniform,
    /// As the ZOAC authors' public critic: orthogonal weights (PyTorch's `orthogonal_`) with
    /// gain 5/3 (PyTorch's gain for tanh) in the hidden layers and 1 in the linear output
    /// layer, zero biases.
    Orthogonal,
}

impl CriticInit {
    fn is_uniform(&self) -> bool {
        *self == CriticInit::Uniform
    }
}

/// PyTorch's `calculate_gain("tanh")`, the hidden layers' gain under [`CriticInit::Orthogonal`].
const TANH_GAIN: f64 = 5.0 / 3.0;

impl Default for MlpCriticConfig {
    /// The paper's critic: (256, 256) tanh, Adam lr 3e-4, `M = 3`, `L = 4`.
    fn default() -> Self {
        MlpCriticConfig {
            hidden: vec![256, 256],
            adam: AdamConfig::with_lr(3e-4),
            epochs: 3,
            minibatches: 4,
            minibatch_size: None,
            init: CriticInit::Uniform,
        }
    }
}

impl MlpCriticConfig {
    /// Rows per minibatch when fitting on `rows` rows (at least 1).
    pub fn batch_size(&self, rows: usize) -> usize {
        match self.minibatch_size {
            Some(size) => size.min(rows),
            None => rows.div_ceil(self.minibatches.max(1)),
        }
        .max(1)
    }

    /// Checks every field; errors name it as `critic.hidden`, `critic.adam.lr`,
    /// `critic.epochs`, `critic.minibatches`, ….
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a hidden width outside `1..=`[`MAX_HIDDEN_WIDTH`], an invalid
    /// Adam setting, or zero epochs, minibatches or minibatch size.
    pub fn validate(&self) -> Result<()> {
        if self.hidden.iter().any(|&h| h == 0 || h > MAX_HIDDEN_WIDTH) {
            return Err(Error::invalid(
                "critic.hidden",
                format!("{:?}", self.hidden),
                "every width must be between 1 and 65536",
            ));
        }
        // Weights between the hidden layers (the input layer's depend on the task and are
        // checked when the critic is built): capped as the policies' parameters are.
        let inner = self.hidden.windows(2).try_fold(0usize, |a, w| {
            w[0].checked_mul(w[1]).and_then(|x| a.checked_add(x))
        });
        if inner.is_none_or(|n| n > MAX_CRITIC_PARAMS) {
            return Err(Error::invalid(
                "critic.hidden",
                format!("{:?}", self.hidden),
                "the critic may have at most 2^28 weights",
            ));
        }
        self.adam.validate("critic.adam")?;
        if self.epochs == 0 {
            return Err(Error::invalid(
                "critic.epochs",
                self.epochs,
                "must be at least 1",
            ));
        }
        if self.minibatches == 0 {
            return Err(Error::invalid(
                "critic.minibatches",
                self.minibatches,
                "must be at least 1",
            ));
        }
        if self.minibatch_size == Some(0) {
            return Err(Error::invalid(
                "critic.minibatch_size",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// One affine layer's shape and where its parameters live in the flat vector.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layer {
    fan_in: usize,
    fan_out: usize,
    /// Offset of `W` (`fan_out × fan_in`, column-major); `b` follows it.
    w: usize,
}

impl Layer {
    fn w_len(&self) -> usize {
        self.fan_in * self.fan_out
    }
    /// Length of `W` and `b` together.
    fn len(&self) -> usize {
        self.w_len() + self.fan_out
    }
}

/// The layers for `obs_dim` inputs, `hidden` tanh layers and one output, and the total
/// parameter count; `None` on arithmetic overflow.
fn layout(obs_dim: usize, hidden: &[usize]) -> Option<(Vec<Layer>, usize)> {
    let mut layers = Vec::with_capacity(hidden.len() + 1);
    let mut fan_in = obs_dim;
    let mut off = 0usize;
    for &fan_out in hidden.iter().chain(std::iter::once(&1)) {
        let len = fan_in.checked_mul(fan_out)?.checked_add(fan_out)?;
        layers.push(Layer {
            fan_in,
            fan_out,
            w: off,
        });
        off = off.checked_add(len)?;
        fan_in = fan_out;
    }
    Some((layers, off))
}

/// Buffers of the forward and backward passes (never serialized, always "equal").
struct Scratch<T> {
    /// Sample columns the buffers can hold.
    cap: usize,
    /// The input batch, `obs_dim × cap`.
    x: Vec<T>,
    /// Hidden activations `tanh(Z)`, one `fan_out × cap` buffer per hidden layer.
    acts: Vec<Vec<T>>,
    /// The output row `V`, `cap`.
    out: Vec<T>,
    /// Two back-propagated error buffers, `max(width) × cap` each.
    delta: [Vec<T>; 2],
    /// The minibatch targets.
    targets: Vec<f64>,
    /// The loss gradient, same layout as the parameters.
    grad: Vec<T>,
    /// Row permutation for shuffling.
    perm: Vec<usize>,
    /// A weight gradient computed in blocks of rows (see `backward`), `max(fan_in · fan_out)`.
    row_blocks: Vec<T>,
    /// A product's output computed in blocks of rows (the portable split of `W A` and `Wᵀ δ`,
    /// see [`row_split`]), `max(fan_out) × cap`.
    split_rows: Vec<T>,
    /// `Wᵀ` of every hidden layer but the first, at the offset of its `W` (same layout as the
    /// parameters; other entries unused), so that `Wᵀ δ` reads a column-major operand in place.
    /// Filled before each minibatch's backward pass when the SIMD kernels run.
    wt: Vec<T>,
    /// The weight matrices kept transposed in `wt`: (offset, rows, columns).
    mats: Vec<(usize, usize, usize)>,
    /// For the two-phase step only (empty otherwise): every hidden layer's `δ`, `fan_out × cap`
    /// each, the output's `(V − Ĝ) / n` and the residuals `V − Ĝ`, `cap` each.
    deltas: Vec<Vec<T>>,
    dv: Vec<T>,
    resid: Vec<f64>,
    /// One [`Pack`] per part of a pass (for the SIMD kernels only; empty otherwise).
    packs: Vec<Pack<T>>,
}

/// One part's buffers for the operands the SIMD kernel copies column-major before a product
/// ([`crate::simd::gemm_packed_f32`]): `a` for a row-major `A` (`Wᵀ` as a view of `W`), `b`
/// for a `B` strided by rows (`Aᵀ`). Sized before a fit by [`Scratch::ensure_packs`], so that
/// no product allocates.
struct Pack<T> {
    a: Vec<T>,
    b: Vec<T>,
}

impl<T> Default for Pack<T> {
    fn default() -> Self {
        Pack {
            a: Vec::new(),
            b: Vec::new(),
        }
    }
}

impl<T> Pack<T> {
    fn bufs(&mut self) -> (&mut Vec<T>, &mut Vec<T>) {
        (&mut self.a, &mut self.b)
    }
}

// Tests compare the SIMD fit path with the portable one on the same machine.
#[cfg(test)]
thread_local! {
    static PORTABLE_FIT: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

#[cfg(test)]
fn portable_fit_for_tests() -> bool {
    PORTABLE_FIT.with(|c| c.get())
}

#[cfg(not(test))]
#[inline]
fn portable_fit_for_tests() -> bool {
    false
}

/// Largest minibatch whose fit keeps `Wᵀ` copies: the fused gradient + Adam kernel that
/// refreshes them takes at most [`crate::simd::KC`] samples. Since the copies are written by
/// the Adam pass itself they pay off at the batches measured up to that (HalfCheetah's 107
/// rows and the neural configs' 214: the one-thread fit faster in 7 of 8 rounds, by 12–15 % on
/// the means; docs/performance.md), and with them no product of the fit copies an operand.
/// (It was 64, from a measurement made when refreshing the copies was a pass of its own.)
/// Wider minibatches (Ant's 1463) copy `Wᵀ` into a [`Pack`] for each `Wᵀ δ`
/// ([`crate::simd::gemm_packed_f32`]).
const WT_MAX_BATCH: usize = crate::simd::KC;

/// Offset of `Wᵀ` in `Scratch::wt` (so that it does not share 4 KiB-aliased addresses with `W`).
const WT_PAD: usize = 40;

impl<T> Clone for Scratch<T> {
    /// A clone starts with empty scratch (rebuilt on first use).
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

impl<T> Default for Scratch<T> {
    fn default() -> Self {
        Scratch {
            cap: 0,
            x: Vec::new(),
            acts: Vec::new(),
            out: Vec::new(),
            delta: [Vec::new(), Vec::new()],
            targets: Vec::new(),
            grad: Vec::new(),
            perm: Vec::new(),
            row_blocks: Vec::new(),
            split_rows: Vec::new(),
            wt: Vec::new(),
            mats: Vec::new(),
            deltas: Vec::new(),
            dv: Vec::new(),
            resid: Vec::new(),
            packs: Vec::new(),
        }
    }
}

impl<T> PartialEq for Scratch<T> {
    /// Scratch contents never matter for equality.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<T> fmt::Debug for Scratch<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scratch")
            .field("cap", &self.cap)
            .finish_non_exhaustive()
    }
}

impl<T: CriticScalar> Scratch<T> {
    /// Makes room for `cols` samples (allocates only if `cols` exceeds the capacity or the
    /// buffers were never built) and sizes the gradient.
    fn ensure(&mut self, layers: &[Layer], obs_dim: usize, num_params: usize, cols: usize) {
        let hidden = layers.len().saturating_sub(1);
        if self.acts.len() != hidden || cols > self.cap {
            let cap = cols.max(self.cap);
            let width = layers.iter().map(|l| l.fan_out).max().unwrap_or(1);
            self.x.resize(obs_dim * cap, T::zero());
            self.acts.resize_with(hidden, Vec::new);
            for (a, l) in self.acts.iter_mut().zip(layers) {
                a.resize(l.fan_out * cap, T::zero());
            }
            self.out.resize(cap, T::zero());
            for d in &mut self.delta {
                d.resize(width * cap, T::zero());
            }
            self.split_rows.resize(width * cap, T::zero());
            self.targets.resize(cap, 0.0);
            self.cap = cap;
        }
        if self.grad.len() != num_params {
            self.grad.resize(num_params, T::zero());
            let most = layers.iter().map(Layer::w_len).max().unwrap_or(0);
            self.row_blocks.resize(most, T::zero());
            self.wt.resize(num_params + WT_PAD, T::zero());
            // Every hidden layer but the first back-propagates through its weights.
            let hidden = layers.split_last().map_or(&[][..], |(_, h)| h);
            self.mats = hidden
                .iter()
                .skip(1)
                .map(|l| (l.w, l.fan_out, l.fan_in))
                .collect();
        }
    }
}

impl<T: CriticScalar> Scratch<T> {
    /// Makes room in `lanes` [`Pack`]s for every copy a fit with minibatches of `cols` samples
    /// may make: `Wᵀ` of any layer, and `Aᵀ` of any layer's input (allocates only when these
    /// exceed every earlier fit's).
    fn ensure_packs(&mut self, layers: &[Layer], obs_dim: usize, cols: usize, lanes: usize) {
        let a = layers.iter().map(Layer::w_len).max().unwrap_or(0);
        let b = layers
            .iter()
            .map(|l| l.fan_in.max(obs_dim))
            .max()
            .unwrap_or(0)
            .saturating_mul(cols);
        if self.packs.len() < lanes {
            self.packs.resize_with(lanes, Pack::default);
        }
        for p in &mut self.packs {
            if p.a.len() < a {
                p.a.resize(a, T::zero());
            }
            if p.b.len() < b {
                p.b.resize(b, T::zero());
            }
        }
    }

    /// Makes room for the two-phase step's buffers for minibatches of `cols` samples
    /// (allocates only when `cols` exceeds every earlier fit's).
    fn ensure_parts(&mut self, layers: &[Layer], cols: usize) {
        let hidden = layers.len().saturating_sub(1);
        let cap = cols.max(self.dv.len());
        if self.deltas.len() != hidden || self.dv.len() < cap {
            self.deltas.resize_with(hidden, Vec::new);
            for (d, l) in self.deltas.iter_mut().zip(layers) {
                d.resize(l.fan_out * cap, T::zero());
            }
            self.dv.resize(cap, T::zero());
            self.resid.resize(cap, 0.0);
        }
    }
}

/// Loads the rows `idx` of `obs` and `targets` into the minibatch buffers `x` (`d × n`,
/// converted) and `tb`.
fn load_batch<T: CriticScalar>(
    x: &mut [T],
    tb: &mut [f64],
    obs: &[f64],
    targets: &[f64],
    idx: &[usize],
    d: usize,
) -> Result<()> {
    let n = idx.len();
    let xs = sub_mut(x, 0, d * n)?;
    let ts = sub_mut(tb, 0, n)?;
    for ((col, t), &i) in xs.chunks_exact_mut(d).zip(ts.iter_mut()).zip(idx) {
        let row = sub(obs, i * d, d)?;
        for (c, &o) in col.iter_mut().zip(row) {
            *c = T::of_f64(o);
        }
        *t = *targets
            .get(i)
            .ok_or_else(|| scratch_error(i + 1, targets.len()))?;
    }
    Ok(())
}

/// The error for a broken internal size invariant (not reachable through the public API).
fn scratch_error(expected: usize, got: usize) -> Error {
    Error::LengthMismatch {
        name: "critic scratch",
        expected,
        got,
    }
}

fn sub<T>(v: &[T], start: usize, len: usize) -> Result<&[T]> {
    v.get(start..start + len)
        .ok_or_else(|| scratch_error(start + len, v.len()))
}

fn sub_mut<T>(v: &mut [T], start: usize, len: usize) -> Result<&mut [T]> {
    let got = v.len();
    v.get_mut(start..start + len)
        .ok_or_else(|| scratch_error(start + len, got))
}

/// A read-only strided matrix operand: element `(i, j)` is `data[i * rs + j * cs]`.
#[derive(Clone, Copy)]
struct Op<'a, T> {
    data: &'a [T],
    rows: usize,
    cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a, T> Op<'a, T> {
    /// A contiguous column-major `rows × cols` matrix.
    fn col_major(data: &'a [T], rows: usize, cols: usize) -> Self {
        Op {
            data,
            rows,
            cols,
            rs: 1,
            cs: rows,
        }
    }

    /// The transpose (a zero-copy view).
    fn t(self) -> Self {
        Op {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }

    /// Whether `data` covers every element.
    fn fits(&self) -> bool {
        self.rows == 0
            || self.cols == 0
            || (self.rows - 1) * self.rs + (self.cols - 1) * self.cs < self.data.len()
    }
}

/// Below this size in any dimension nalgebra's `gemm` does not use `matrixmultiply` (and its
/// fallback mishandles strided operands), so such products take the plain loop instead.
const SMALL_DIM: usize = 5;

/// `c = a · b` with `c` contiguous column-major.
///
/// When every dimension exceeds [`SMALL_DIM`] this is the critic's kernel for `f32` on
/// AVX-512 ([`crate::simd::gemm_packed_f32`]) and otherwise nalgebra's `gemm`, which for `f32`
/// and `f64` (the only [`CriticScalar`]s) hands the strided operands to `matrixmultiply`'s
/// packed kernels, so transposed views cost nothing; both give the same numbers. Otherwise (a
/// thin product, e.g. a first layer with ≤ 5 inputs) a plain triple loop.
fn matmul<T: CriticScalar>(
    c: &mut [T],
    a: Op<'_, T>,
    b: Op<'_, T>,
    pack: Option<&mut Pack<T>>,
) -> Result<()> {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    if b.rows != k || !a.fits() || !b.fits() {
        return Err(scratch_error(k, b.rows));
    }
    check_len("critic scratch", m * n, c.len())?;
    if m > SMALL_DIM && n > SMALL_DIM && k > SMALL_DIM {
        // The critic's kernel, the same numbers as `matrixmultiply` (f32 on AVX-512): a
        // column-major `A` in place, a row-major one (`Wᵀ` as a view) copied column-major
        // first, and likewise `B` where the kernel reads it strided more slowly than copied.
        if T::gemm_kernel(
            c,
            (m, n, k),
            (a.data, a.rs, a.cs),
            (b.data, b.rs, b.cs),
            pack.map(Pack::bufs),
        ) {
            return Ok(());
        }
        let av = DMatrixView::from_slice_with_strides(a.data, m, k, a.rs, a.cs);
        let bv = DMatrixView::from_slice_with_strides(b.data, k, n, b.rs, b.cs);
        DMatrixViewMut::from_slice(c, m, n).gemm(T::one(), &av, &bv, T::zero());
    } else {
        let at = |i: usize, p: usize| {
            a.data
                .get(i * a.rs + p * a.cs)
                .copied()
                .unwrap_or(T::zero())
        };
        let bt = |p: usize, j: usize| {
            b.data
                .get(p * b.rs + j * b.cs)
                .copied()
                .unwrap_or(T::zero())
        };
        for (j, col) in c.chunks_exact_mut(m.max(1)).enumerate() {
            for (i, out) in col.iter_mut().enumerate() {
                let mut s = T::zero();
                for p in 0..k {
                    s += at(i, p) * bt(p, j);
                }
                *out = s;
            }
        }
    }
    Ok(())
}

/// `Σ aᵢ bᵢ` with eight independent accumulators (vectorizes; fixed summation order).
#[inline]
fn dot<T: CriticScalar>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::zero(); 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let mut tail = T::zero();
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += *x * *y;
    }
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Most blocks a pass is split into (one per pool thread, up to this).
const MAX_LANES: usize = 16;

/// Fewest columns (samples) or rows per block worth a parallel task.
const MIN_BLOCK: usize = 16;

/// The block length that splits `dim` into at most `lanes` blocks (one per thread of the
/// current rayon pool, see [`pool_lanes`]): every block at least [`MIN_BLOCK`] long and longer than [`SMALL_DIM`] (so no product
/// switches between `matrixmultiply` and the plain loop), or `dim` itself (one block) when the
/// pool has one thread or `dim` is too small to split.
///
/// Only output rows or columns are ever split, never a product's inner dimension, so every
/// element is computed by the same code in the same order as without splitting: the result is
/// bit-identical whatever the thread count (tested).
fn split_block(dim: usize, lanes: usize) -> usize {
    for p in (2..=lanes).rev() {
        let block = dim.div_ceil(p);
        let last = dim - block * (dim.div_ceil(block) - 1);
        if block >= MIN_BLOCK && last > SMALL_DIM {
            return block;
        }
    }
    dim.max(1)
}

/// The threads a pass may use: those of the current rayon pool, at most [`MAX_LANES`].
fn pool_lanes() -> usize {
    rayon::current_num_threads().clamp(1, MAX_LANES)
}

/// Minibatches narrower than this are fitted on one thread: their products are so small that
/// splitting them gains little or loses (measured in the ninth session: 64 minibatches of 20
/// on Hopper took 34 ms on 1 thread and 39 ms split over 2). Until the twenty-eighth session
/// the bar was 64 rows, so Hopper's 20 minibatches of about 56 rows ran on one thread wherever
/// the fit does not overlap the rollouts (`advantages_after_fit`, checkpoints); split over two
/// threads they were 1.06–1.33× as fast, and 64 rows 1.12–1.53× (`ZOAC_THROUGHPUT_FIT_LANES=1`,
/// docs/performance.md). Between 32 and 48 rows the gain came and went with the host. Only the
/// speed depends on it (the results are the same on any pool).
const MIN_PARALLEL_BATCH: usize = 48;

/// The threads a fit with minibatches of `batch` rows uses.
fn fit_lanes(batch: usize) -> usize {
    if batch >= MIN_PARALLEL_BATCH {
        pool_lanes()
    } else {
        1
    }
}

/// Runs `f` while `lanes − 1` other threads of the current rayon pool spin, taking pool work with `rayon::yield_now`, until `f` returns.
///
/// The fit and the values pass split every phase (a product, an element-wise pass) over the
/// pool with `par_blocks`, with short serial stretches between phases (the fit with the SIMD
/// kernels in two phases per minibatch instead, [`MlpCritic::minibatch_step_parts`]). An idle rayon thread
/// falls asleep within ≈ 20 µs here and takes ≈ 50 µs to wake, so without this the second half
/// of most phases started late or ran on the calling thread (measured: a 2-thread fit only
/// 1.1–1.4× faster). The spinning threads burn their cores for the duration of `f`, which is
/// what they are for. Results do not depend on it.
fn with_spinning_pool<R: Send>(lanes: usize, f: impl FnOnce() -> R + Send) -> R {
    let helpers = lanes.saturating_sub(1);
    if helpers == 0 {
        return f();
    }
    spin_helpers(helpers, &AtomicBool::new(false), f)
}

fn spin_helpers<R: Send>(k: usize, done: &AtomicBool, f: impl FnOnce() -> R + Send) -> R {
    if k == 0 {
        let r = f();
        done.store(true, Ordering::Release);
        return r;
    }
    rayon::join(
        || spin_helpers(k - 1, done, f),
        || {
            while !done.load(Ordering::Acquire) {
                if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
                    std::hint::spin_loop();
                }
            }
        },
    )
    .0
}

/// Runs `f(first, part)` over `out` cut into parts of `block · stride` elements (`first`: the
/// index of the part's first block unit, e.g. column), in parallel on the current rayon pool
/// when there is more than one part. Every part runs; when several fail, the error is the
/// first part's, whatever the pool and the order the parts ran in.
fn par_blocks<A: Send>(
    out: &mut [A],
    stride: usize,
    block: usize,
    f: impl Fn(usize, &mut [A]) -> Result<()> + Sync,
) -> Result<()> {
    let len = block * stride;
    if len == 0 || len >= out.len() {
        return f(0, out);
    }
    let first_error = out
        .par_chunks_mut(len)
        .enumerate()
        .map(|(b, part)| f(b * block, part).err().map(|e| (b, e)))
        .reduce(|| None, earlier_error);
    first_error.map_or(Ok(()), |(_, e)| Err(e))
}

/// Of two parts' errors (with their part numbers), the lower part's: the error a serial run
/// would have met first.
fn earlier_error(a: Option<(usize, Error)>, b: Option<(usize, Error)>) -> Option<(usize, Error)> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// [`par_blocks`] that also hands each part its own [`Pack`] (`None` when there are fewer packs
/// than parts, e.g. where the SIMD kernels do not run: the products then need no copies).
fn par_blocks_packed<A: Send, T: Send>(
    out: &mut [A],
    stride: usize,
    block: usize,
    packs: &mut [Pack<T>],
    f: impl Fn(usize, &mut [A], Option<&mut Pack<T>>) -> Result<()> + Sync,
) -> Result<()> {
    let len = block * stride;
    if len == 0 || len >= out.len() {
        return f(0, out, packs.first_mut());
    }
    if out.len().div_ceil(len) > packs.len() {
        return par_blocks(out, stride, block, |j0, part| f(j0, part, None));
    }
    let first_error = out
        .par_chunks_mut(len)
        .zip(packs.par_iter_mut())
        .enumerate()
        .map(|(b, (part, pack))| f(b * block, part, Some(pack)).err().map(|e| (b, e)))
        .reduce(|| None, earlier_error);
    first_error.map_or(Ok(()), |(_, e)| Err(e))
}

/// `z := tanh(z + b)` on every column of `z` (`b.len()` rows): the SIMD kernel where it runs,
/// else the portable loop (the same numbers).
fn bias_tanh<T: CriticScalar>(z: &mut [T], b: &[T]) {
    if !T::bias_tanh_kernel(z, b) {
        for col in z.chunks_exact_mut(b.len().max(1)) {
            for (zi, &bi) in col.iter_mut().zip(b) {
                *zi = (*zi + bi).tanh_act();
            }
        }
    }
}

/// `g_i = Σ_j d_j a_{first + i, j}` over the columns `a_j` (`rows` each) of `a`, in column order:
/// the output layer's weight gradient, rows `first ..` of it.
fn weighted_column_sum<T: CriticScalar>(g: &mut [T], d: &[T], a: &[T], rows: usize, first: usize) {
    g.iter_mut().for_each(|x| *x = T::zero());
    for (&dj, col) in d.iter().zip(a.chunks_exact(rows.max(1))) {
        for (x, &aij) in g.iter_mut().zip(col.iter().skip(first)) {
            *x += dj * aij;
        }
    }
}

/// `g_i = Σ_j d_{first + i, j}` over the columns of `d` (`rows` each), in column order: a
/// bias gradient, entries `first ..` of it.
fn column_sum<T: CriticScalar>(g: &mut [T], d: &[T], rows: usize, first: usize) {
    g.iter_mut().for_each(|x| *x = T::zero());
    for col in d.chunks_exact(rows.max(1)) {
        for (x, &di) in g.iter_mut().zip(col.iter().skip(first)) {
            *x += di;
        }
    }
}

/// Whether a split pass computes the product `W A` (or `Wᵀ δ`) of a layer with `fo` outputs
/// and `fi` inputs in blocks of rows instead of sample columns: without the SIMD kernels, where
/// `matrixmultiply` copies the whole `W` for every product, and so for every part of a column
/// split, when `W` is large enough for that copy to matter and its rows split.
fn row_split<T: CriticScalar>(fo: usize, fi: usize, lanes: usize) -> bool {
    lanes > 1
        && !T::adam_fused_available()
        && fi >= ROW_SPLIT_MIN_INPUTS
        && split_block(fo, lanes) < fo
}

/// See [`row_split`].
const ROW_SPLIT_MIN_INPUTS: usize = 64;

/// Computes the column-major `rows × n` matrix `out` by blocks of its rows in parallel: `f(i0,
/// block)` fills rows `i0 ..` of all `n` columns into `block` (column-major, a part of `tmp`),
/// and the blocks are then copied into place.
fn par_row_blocks<T: Copy + Send>(
    out: &mut [T],
    tmp: &mut [T],
    (rows, n): (usize, usize),
    lanes: usize,
    f: impl Fn(usize, &mut [T]) -> Result<()> + Sync,
) -> Result<()> {
    let rb = split_block(rows, lanes);
    let tmp = sub_mut(tmp, 0, rows * n)?;
    par_blocks(tmp, n, rb, f)?;
    scatter_rows(out, tmp, rows, n, rb)
}

/// Copies the row blocks of `tmp` (block `b`: rows `b·rb ..` of all `n` columns, column-major)
/// into the column-major `rows × n` matrix `out`.
fn scatter_rows<T: Copy>(out: &mut [T], tmp: &[T], rows: usize, n: usize, rb: usize) -> Result<()> {
    for (b, part) in tmp.chunks(rb.max(1) * n).enumerate() {
        let (i0, mi) = (b * rb, part.len() / n.max(1));
        for (j, src) in part.chunks_exact(mi.max(1)).enumerate() {
            sub_mut(out, j * rows + i0, mi)?.copy_from_slice(src);
        }
    }
    Ok(())
}

/// Forward pass over the first `n` columns of `x`; fills the hidden activations and `out`.
/// Split by columns over the current rayon pool, but for the layers [`row_split`] takes by rows
/// of `W` (through `split_rows`, `max(fan_out) × n` at least; `None`: by columns always).
#[allow(clippy::too_many_arguments)] // the layers, the weights and the batch's buffers
fn forward<T: CriticScalar>(
    layers: &[Layer],
    params: &[T],
    x: &[T],
    acts: &mut [Vec<T>],
    out: &mut [T],
    n: usize,
    lanes: usize,
    mut split_rows: Option<&mut [T]>,
) -> Result<()> {
    let Some((last, hidden)) = layers.split_last() else {
        return Err(scratch_error(1, 0));
    };
    let cb = split_block(n, lanes);
    for (l, layer) in hidden.iter().enumerate() {
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let (done, rest) = acts.split_at_mut(l);
        let a_in = match done.last() {
            Some(a) => sub(a, 0, fi * n)?,
            None => sub(x, 0, fi * n)?,
        };
        let a_out = sub_mut(
            rest.first_mut().ok_or_else(|| scratch_error(l + 1, l))?,
            0,
            fo * n,
        )?;
        let w = sub(params, layer.w, layer.w_len())?;
        let b = sub(params, layer.w + layer.w_len(), fo)?;
        if let Some(tmp) = split_rows
            .as_deref_mut()
            .filter(|_| row_split::<T>(fo, fi, lanes))
        {
            // By rows of `W`: each part copies (packs) only its rows.
            par_row_blocks(a_out, tmp, (fo, n), lanes, |i0, part| {
                let mi = part.len() / n.max(1);
                let rows = Op {
                    data: w.get(i0..).unwrap_or(&[]),
                    rows: mi,
                    cols: fi,
                    rs: 1,
                    cs: fo,
                };
                matmul(part, rows, Op::col_major(a_in, fi, n), None)?;
                bias_tanh(part, sub(b, i0, mi)?);
                Ok(())
            })?;
            continue;
        }
        par_blocks(a_out, fo, cb, |c0, part| {
            let nb = part.len() / fo;
            matmul(
                part,
                Op::col_major(w, fo, fi),
                Op::col_major(sub(a_in, c0 * fi, nb * fi)?, fi, nb),
                None,
            )?;
            bias_tanh(part, b);
            Ok(())
        })?;
    }
    let fi = last.fan_in;
    let a_in = match acts.get(hidden.len().wrapping_sub(1)) {
        Some(a) if !hidden.is_empty() => sub(a, 0, fi * n)?,
        _ => sub(x, 0, fi * n)?,
    };
    let w = sub(params, last.w, fi)?;
    let b = *params
        .get(last.w + fi)
        .ok_or_else(|| scratch_error(last.w + fi + 1, params.len()))?;
    par_blocks(sub_mut(out, 0, n)?, 1, cb, |c0, part| {
        let cols = sub(a_in, c0 * fi, part.len() * fi)?;
        for (o, col) in part.iter_mut().zip(cols.chunks_exact(fi)) {
            *o = dot(w, col) + b;
        }
        Ok(())
    })
}

/// Backward pass for the first `n` columns, given `∂loss/∂V` in `delta[0][..n]`: writes the
/// full parameter gradient into `grad`. Overwrites both `delta` buffers. Split over the current
/// rayon pool by output rows or columns (`Wᵀ δ` by rows through `split_rows`, `max(fan_out) ×
/// n` at least, where [`row_split`] says so); every gradient element is still summed over the
/// samples in order.
#[allow(clippy::too_many_arguments)] // the scratch buffers it fills, each borrowed separately
fn backward<T: CriticScalar>(
    layers: &[Layer],
    params: &mut [T],
    x: &[T],
    acts: &[Vec<T>],
    delta: &mut [Vec<T>; 2],
    grad: &mut [T],
    row_blocks: &mut [T],
    split_rows: &mut [T],
    packs: &mut [Pack<T>],
    mut wt: Option<&mut [T]>,
    mut fused: Option<&mut FusedStep<'_, T>>,
    n: usize,
    lanes: usize,
) -> Result<()> {
    let Some((last, hidden)) = layers.split_last() else {
        return Err(scratch_error(1, 0));
    };
    let input_of = |l: usize, len: usize| -> Result<&[T]> {
        if l == 0 {
            sub(x, 0, len)
        } else {
            sub(
                acts.get(l - 1)
                    .ok_or_else(|| scratch_error(l, acts.len()))?,
                0,
                len,
            )
        }
    };
    let cb = split_block(n, lanes);
    let [d_cur, d_next] = delta;
    // Output layer: V = w·a + b.
    {
        let fi = last.fan_in;
        let a_in = input_of(hidden.len(), fi * n)?;
        let dv = sub(d_cur, 0, n)?;
        let block = sub_mut(grad, last.w, last.len())?;
        let (gw, gb) = block.split_at_mut(fi);
        // ∂w_i = Σ_j dV_j a_ij, split by i.
        par_blocks(gw, 1, split_block(fi, lanes), |i0, part| {
            weighted_column_sum(part, dv, a_in, fi, i0);
            Ok(())
        })?;
        let mut db = T::zero();
        for &d in dv {
            db += d;
        }
        if let Some(g) = gb.first_mut() {
            *g = db;
        }
        if !hidden.is_empty() {
            // δ for the last hidden layer: w dV ⊙ (1 − a²).
            let w = sub(params, last.w, fi)?;
            par_blocks(sub_mut(d_next, 0, fi * n)?, fi, cb, |c0, part| {
                let nb = part.len() / fi;
                let acols = sub(a_in, c0 * fi, nb * fi)?;
                for ((dcol, acol), &d) in part
                    .chunks_exact_mut(fi)
                    .zip(acols.chunks_exact(fi))
                    .zip(sub(dv, c0, nb)?)
                {
                    for ((o, &a), &wi) in dcol.iter_mut().zip(acol).zip(w) {
                        *o = wi * d * (T::one() - a * a);
                    }
                }
                Ok(())
            })?;
            std::mem::swap(d_cur, d_next);
        }
    }
    // Hidden layers, last to first; δ_l is in d_cur.
    for (l, layer) in hidden.iter().enumerate().rev() {
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let a_in = input_of(l, fi * n)?;
        let d = sub(d_cur, 0, fo * n)?;
        let block = sub_mut(grad, layer.w, layer.len())?;
        let (gw, gb) = block.split_at_mut(layer.w_len());
        // This layer's ∂W goes straight into its Adam step (after Wᵀ δ, which reads the old
        // weights' copy) when that is asked for and bit-identical: a product the kernel takes
        // (no dimension ≤ SMALL_DIM) with one inner block.
        let fuse = fused.as_ref().is_some_and(|f| f.offset == layer.w)
            && wt.is_some()
            && fo > SMALL_DIM
            && fi > SMALL_DIM
            && n > SMALL_DIM
            && n <= crate::simd::KC;
        // ∂W = δ Aᵀ (Aᵀ a strided view of the fan_in × n activations), split by columns of ∂W;
        // with too few columns (a thin first layer) by rows instead, each row block computed
        // into `row_blocks` and copied into place.
        let (cols_block, rows_block) = (split_block(fi, lanes), split_block(fo, lanes));
        if fuse {
            // Below, after Wᵀ δ.
        } else if cols_block < fi || rows_block == fo {
            par_blocks_packed(gw, fo, cols_block, packs, |j0, part, pack| {
                let nj = part.len() / fo;
                let at = Op {
                    data: a_in.get(j0..).unwrap_or(&[]),
                    rows: n,
                    cols: nj,
                    rs: fi,
                    cs: 1,
                };
                matmul(part, Op::col_major(d, fo, n), at, pack)
            })?;
        } else {
            let blocks = sub_mut(row_blocks, 0, fo * fi)?;
            par_blocks_packed(blocks, fi, rows_block, packs, |i0, part, pack| {
                let mi = part.len() / fi;
                let rows = Op {
                    data: d.get(i0..).unwrap_or(&[]),
                    rows: mi,
                    cols: n,
                    rs: 1,
                    cs: fo,
                };
                matmul(part, rows, Op::col_major(a_in, fi, n).t(), pack)
            })?;
            scatter_rows(gw, blocks, fo, fi, rows_block)?;
        }
        par_blocks(gb, 1, split_block(fo, lanes), |i0, part| {
            column_sum(part, d, fo, i0);
            Ok(())
        })?;
        if l > 0 {
            // Wᵀ δ, then ⊙ (1 − a²). `Wᵀ` is the copy in `wt` when there is one, else a
            // strided view of the fan_out × fan_in weights (the same numbers either way).
            let wt_op = match wt.as_deref() {
                Some(wt) => Op::col_major(sub(wt, layer.w, layer.w_len())?, fi, fo),
                None => Op::col_major(sub(params, layer.w, layer.w_len())?, fo, fi).t(),
            };
            if wt.is_none() && row_split::<T>(fi, fo, lanes) {
                // By rows of `Wᵀ` (columns of `W`, contiguous): each part copies only those.
                let w = sub(params, layer.w, layer.w_len())?;
                let out = sub_mut(d_next, 0, fi * n)?;
                par_row_blocks(out, split_rows, (fi, n), lanes, |i0, part| {
                    let mi = part.len() / n.max(1);
                    let rows = Op {
                        data: w.get(i0 * fo..).unwrap_or(&[]),
                        rows: mi,
                        cols: fo,
                        rs: fo,
                        cs: 1,
                    };
                    matmul(part, rows, Op::col_major(d, fo, n), None)?;
                    for (j, col) in part.chunks_exact_mut(mi.max(1)).enumerate() {
                        for (o, &a) in col.iter_mut().zip(sub(a_in, j * fi + i0, mi)?) {
                            *o *= T::one() - a * a;
                        }
                    }
                    Ok(())
                })?;
            } else {
                par_blocks_packed(
                    sub_mut(d_next, 0, fi * n)?,
                    fi,
                    cb,
                    packs,
                    |c0, part, pack| {
                        let nb = part.len() / fi;
                        matmul(
                            part,
                            wt_op,
                            Op::col_major(sub(d, c0 * fo, nb * fo)?, fo, nb),
                            pack,
                        )?;
                        for (o, &a) in part.iter_mut().zip(sub(a_in, c0 * fi, nb * fi)?) {
                            *o *= T::one() - a * a;
                        }
                        Ok(())
                    },
                )?;
            }
        }
        if let (true, Some(f), Some(wt)) = (fuse, fused.as_deref_mut(), wt.as_deref_mut()) {
            let len = layer.w_len();
            let finite = T::grad_adam_kernel(
                &f.consts,
                (fo, fi, n),
                d,
                a_in,
                sub_mut(params, layer.w, len)?,
                sub_mut(f.m, layer.w, len)?,
                sub_mut(f.v, layer.w, len)?,
                sub_mut(wt, layer.w, len)?,
            )
            .ok_or_else(|| scratch_error(len, n))?;
            f.done = Some(finite);
        }
        if l > 0 {
            std::mem::swap(d_cur, d_next);
        }
    }
    Ok(())
}

/// Hidden layers the two-phase parallel step ([`MlpCritic::minibatch_step_parts`]) takes;
/// deeper critics split every product over the pool instead ([`forward`], [`backward`]).
const PARTS_MAX_HIDDEN: usize = 4;
/// Pieces of the parameter vector in that step: every layer's `W` and `b`.
const PARTS_MAX_PIECES: usize = 2 * (PARTS_MAX_HIDDEN + 1);

/// A contiguous piece of the parameter vector (a layer's `W`, column-major, or its `b`) cut
/// into blocks of units (columns of `W`, entries of `b`) for the parts of the update phase.
#[derive(Clone, Copy, Debug, Default)]
struct Piece {
    /// Offset in the parameter vector.
    start: usize,
    /// Elements per unit (a column of `W` has `fan_out`; an entry of `b` one).
    unit: usize,
    /// Units in the piece.
    count: usize,
    /// Units per part; ignored with `owner`.
    block: usize,
    /// The one part that takes the whole piece (a `W` whose columns cannot be split without a
    /// product falling to the thin-product loop, see [`split_block`]).
    owner: Option<usize>,
}

impl Piece {
    /// `(first unit, units)` of part `q`.
    fn part(&self, q: usize) -> (usize, usize) {
        match self.owner {
            Some(o) if o == q => (0, self.count),
            Some(_) => (self.count, 0),
            None => {
                let first = q.saturating_mul(self.block).min(self.count);
                (first, self.block.min(self.count - first))
            }
        }
    }
}

/// The pieces of `layers` for `parts` parts, in parameter order.
fn plan_pieces(layers: &[Layer], parts: usize) -> [Piece; PARTS_MAX_PIECES] {
    let mut pieces = [Piece::default(); PARTS_MAX_PIECES];
    let last = layers.len().saturating_sub(1);
    for (l, (layer, pair)) in layers.iter().zip(pieces.chunks_exact_mut(2)).enumerate() {
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let cols = split_block(fi, parts);
        // A hidden layer's `W` columns are products `δ Aᵀ` of `cols` columns: unsplittable
        // ones go whole to the last part (the first part has the output layer's bias).
        let owner = (l < last && cols >= fi).then_some(parts - 1);
        pair[0] = Piece {
            start: layer.w,
            unit: fo,
            count: fi,
            block: cols,
            owner,
        };
        pair[1] = Piece {
            start: layer.w + layer.w_len(),
            unit: 1,
            count: fo,
            block: split_block(fo, parts),
            owner: (fo == 1).then_some(0),
        };
    }
    pieces
}

/// Per part, per piece: the part's elements of that piece.
type PieceSlots<'a, T> = [[Option<&'a mut [T]>; PARTS_MAX_PIECES]; MAX_LANES];

/// Cuts `v` (laid out as the parameters) into every part's elements of every piece.
fn cut_pieces<'a, T>(
    mut v: &'a mut [T],
    pieces: &[Piece],
    parts: usize,
) -> Result<PieceSlots<'a, T>> {
    let mut out: PieceSlots<'a, T> = std::array::from_fn(|_| std::array::from_fn(|_| None));
    let mut at = 0usize;
    for (k, piece) in pieces.iter().enumerate() {
        for q in 0..parts.min(MAX_LANES) {
            let (first, units) = piece.part(q);
            if units == 0 {
                continue;
            }
            let from = piece.start + first * piece.unit;
            let skip = from
                .checked_sub(at)
                .ok_or_else(|| scratch_error(at, from))?;
            let len = units * piece.unit;
            let rest = std::mem::take(&mut v);
            if rest.len() < skip + len {
                return Err(scratch_error(at + skip + len, at + rest.len()));
            }
            let (mine, tail) = rest[skip..].split_at_mut(len);
            v = tail;
            at = from + len;
            if let Some(slot) = out.get_mut(q).and_then(|s| s.get_mut(k)) {
                *slot = Some(mine);
            }
        }
    }
    Ok(out)
}

/// Per part, per hidden layer: the part's columns of that layer's buffer.
type LayerSlots<'a, T> = [[Option<&'a mut [T]>; PARTS_MAX_HIDDEN]; MAX_LANES];

/// Cuts the first `n` columns of every buffer in `bufs` (column-major, `rows(l)` rows) into
/// blocks of `cb` columns, one per part.
fn cut_columns<'a, T>(
    bufs: &'a mut [Vec<T>],
    rows: impl Fn(usize) -> usize,
    n: usize,
    cb: usize,
) -> Result<LayerSlots<'a, T>> {
    let mut out: LayerSlots<'a, T> = std::array::from_fn(|_| std::array::from_fn(|_| None));
    for (l, buf) in bufs.iter_mut().enumerate().take(PARTS_MAX_HIDDEN) {
        let r = rows(l);
        let used = sub_mut(buf, 0, r * n)?;
        for (q, chunk) in used.chunks_mut((r * cb).max(1)).enumerate().take(MAX_LANES) {
            if let Some(slot) = out.get_mut(q).and_then(|s| s.get_mut(l)) {
                *slot = Some(chunk);
            }
        }
    }
    Ok(out)
}

/// Runs `f` on every part's job in parallel on the current pool; `Ok(all true)` or the
/// first part's error, whatever the order the parts ran in.
fn run_parts<J: Send>(
    jobs: &mut [Option<J>],
    f: impl Fn(J) -> Result<bool> + Sync,
) -> Result<bool> {
    jobs.par_iter_mut()
        .enumerate()
        .map(|(q, job)| match job.take() {
            Some(j) => f(j).map_err(|e| (q, e)),
            None => Ok(true),
        })
        .reduce(
            || Ok(true),
            |a, b| match (a, b) {
                (Ok(x), Ok(y)) => Ok(x && y),
                (Err(a), Err(b)) => Err(if a.0 <= b.0 { a } else { b }),
                (Err(e), Ok(_)) | (Ok(_), Err(e)) => Err(e),
            },
        )
        .map_err(|(_, e)| e)
}

/// One part of the first phase: its sample columns `c0 .. c0 + nb` of every buffer.
struct ColumnsPart<'a, T> {
    c0: usize,
    nb: usize,
    acts: [Option<&'a mut [T]>; PARTS_MAX_HIDDEN],
    deltas: [Option<&'a mut [T]>; PARTS_MAX_HIDDEN],
    out: &'a mut [T],
    dv: &'a mut [T],
    resid: &'a mut [f64],
    pack: Option<&'a mut Pack<T>>,
}

fn slot<'s, T>(slots: &'s mut [Option<&mut [T]>], l: usize) -> Result<&'s mut [T]> {
    slots
        .get_mut(l)
        .and_then(|s| s.as_deref_mut())
        .ok_or_else(|| scratch_error(l + 1, l))
}

/// The first phase for one part's samples: the forward pass, the residuals `V − Ĝ` (`dv`:
/// `(V − Ĝ) / n`) and every hidden layer's `δ`, all per sample, with the weights before the
/// step (`wt`: their `Wᵀ` copies, when kept). Each element is computed as [`forward`] and
/// [`backward`] compute it.
#[allow(clippy::too_many_arguments)] // the layers, the weights and the batch
fn columns_phase<T: CriticScalar>(
    layers: &[Layer],
    params: &[T],
    wt: Option<&[T]>,
    x: &[T],
    targets: &[f64],
    inv_n: f64,
    mut job: ColumnsPart<'_, T>,
) -> Result<bool> {
    let Some((last, hidden)) = layers.split_last() else {
        return Err(scratch_error(1, 0));
    };
    let (c0, nb) = (job.c0, job.nb);
    for (l, layer) in hidden.iter().enumerate() {
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let (done, rest) = job.acts.split_at_mut(l);
        let a_in: &[T] = match l {
            0 => sub(x, c0 * fi, nb * fi)?,
            _ => slot(done, l - 1)?,
        };
        let a_out = slot(rest, 0)?;
        let w = sub(params, layer.w, layer.w_len())?;
        let b = sub(params, layer.w + layer.w_len(), fo)?;
        matmul(
            a_out,
            Op::col_major(w, fo, fi),
            Op::col_major(a_in, fi, nb),
            None,
        )?;
        bias_tanh(a_out, b);
    }
    let fi = last.fan_in;
    let top = hidden
        .len()
        .checked_sub(1)
        .ok_or_else(|| scratch_error(1, 0))?;
    let w = sub(params, last.w, fi)?;
    let b = *params
        .get(last.w + fi)
        .ok_or_else(|| scratch_error(last.w + fi + 1, params.len()))?;
    {
        let a_top = slot(&mut job.acts, top)?;
        for (((o, col), (dv, r)), &t) in job
            .out
            .iter_mut()
            .zip(a_top.chunks_exact(fi))
            .zip(job.dv.iter_mut().zip(job.resid.iter_mut()))
            .zip(sub(targets, c0, nb)?)
        {
            *o = dot(w, col) + b;
            *r = o.as_f64() - t;
            *dv = T::of_f64(*r * inv_n);
        }
        // δ of the last hidden layer: w dV ⊙ (1 − a²).
        let d_top = slot(&mut job.deltas, top)?;
        for ((dcol, acol), &d) in d_top
            .chunks_exact_mut(fi)
            .zip(a_top.chunks_exact(fi))
            .zip(job.dv.iter())
        {
            for ((o, &a), &wi) in dcol.iter_mut().zip(acol).zip(w) {
                *o = wi * d * (T::one() - a * a);
            }
        }
    }
    // δ of the layers below: Wᵀ δ ⊙ (1 − a²).
    for l in (1..hidden.len()).rev() {
        let layer = hidden
            .get(l)
            .ok_or_else(|| scratch_error(l + 1, hidden.len()))?;
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let wt_op = match wt {
            Some(wt) => Op::col_major(sub(wt, layer.w, layer.w_len())?, fi, fo),
            None => Op::col_major(sub(params, layer.w, layer.w_len())?, fo, fi).t(),
        };
        let (below, above) = job.deltas.split_at_mut(l);
        let d_in = slot(above, 0)?;
        let d_out = slot(below, l - 1)?;
        matmul(
            d_out,
            wt_op,
            Op::col_major(d_in, fo, nb),
            job.pack.as_deref_mut(),
        )?;
        let a = slot(&mut job.acts, l - 1)?;
        for (o, &a) in d_out.iter_mut().zip(a.iter()) {
            *o *= T::one() - a * a;
        }
    }
    Ok(true)
}

/// One part of the second phase: its elements of every piece of the parameters, Adam's
/// moments and the gradient, and its rows of the kept transposes.
struct PiecesPart<'a, T> {
    p: [Option<&'a mut [T]>; PARTS_MAX_PIECES],
    m: [Option<&'a mut [T]>; PARTS_MAX_PIECES],
    v: [Option<&'a mut [T]>; PARTS_MAX_PIECES],
    g: [Option<&'a mut [T]>; PARTS_MAX_PIECES],
    rows: [Option<crate::simd::TransposeRows<'a, T>>; PARTS_MAX_HIDDEN],
    q: usize,
    pack: Option<&'a mut Pack<T>>,
}

/// Piece `k` of a part's slots, taken out.
fn take_piece<'a, T>(slots: &mut [Option<&'a mut [T]>], k: usize) -> Result<&'a mut [T]> {
    slots
        .get_mut(k)
        .and_then(Option::take)
        .ok_or_else(|| scratch_error(k + 1, k))
}

/// What the second phase reads: the batch's inputs, activations, deltas and residuals.
struct Batch<'a, T> {
    x: &'a [T],
    acts: &'a [Vec<T>],
    deltas: &'a [Vec<T>],
    dv: &'a [T],
    n: usize,
}

/// The second phase for one part: the gradient of its parameter elements (each summed over
/// the samples in order, as [`backward`] sums it) and their Adam step; a layer kept
/// transposed takes the fused kernel on its columns. Returns whether every new parameter is
/// finite.
fn pieces_phase<T: CriticScalar>(
    layers: &[Layer],
    pieces: &[Piece],
    consts: &crate::optim::AdamKernel<T>,
    batch: &Batch<'_, T>,
    mut job: PiecesPart<'_, T>,
) -> Result<bool> {
    let n = batch.n;
    let last = layers.len().saturating_sub(1);
    let mut finite = true;
    for (l, layer) in layers.iter().enumerate() {
        let (fi, fo) = (layer.fan_in, layer.fan_out);
        let a_in: &[T] = match l {
            0 => sub(batch.x, 0, fi * n)?,
            _ => sub(
                batch.acts.get(l - 1).ok_or_else(|| scratch_error(l, 0))?,
                0,
                fi * n,
            )?,
        };
        let d: &[T] = if l == last {
            sub(batch.dv, 0, n)?
        } else {
            sub(
                batch.deltas.get(l).ok_or_else(|| scratch_error(l + 1, 0))?,
                0,
                fo * n,
            )?
        };
        for k in [2 * l, 2 * l + 1] {
            let piece = pieces
                .get(k)
                .ok_or_else(|| scratch_error(k + 1, pieces.len()))?;
            let (first, units) = piece.part(job.q);
            if units == 0 {
                continue;
            }
            let (p, m, v, g) = (
                take_piece(&mut job.p, k)?,
                take_piece(&mut job.m, k)?,
                take_piece(&mut job.v, k)?,
                take_piece(&mut job.g, k)?,
            );
            if k == 2 * l {
                if let Some(rows) = job.rows.get_mut(l).and_then(Option::as_mut) {
                    // Kept transposed: the fused product + step (+ transpose) on these columns.
                    finite &= T::grad_adam_cols_kernel(consts, (fo, fi, n), d, a_in, p, m, v, rows)
                        .ok_or_else(|| scratch_error(units, n))?;
                    continue;
                }
                if l == last {
                    // ∂w_i = Σ_j dV_j a_ij.
                    weighted_column_sum(g, d, a_in, fi, first);
                } else {
                    // ∂W = δ Aᵀ on columns `first ..`.
                    let at = Op {
                        data: a_in.get(first..).unwrap_or(&[]),
                        rows: n,
                        cols: units,
                        rs: fi,
                        cs: 1,
                    };
                    matmul(g, Op::col_major(d, fo, n), at, job.pack.as_deref_mut())?;
                }
            } else {
                column_sum(g, d, fo, first);
            }
            finite &= T::adam_fused(consts, p, g, m, v, 0, &[], &mut [])
                .ok_or_else(|| scratch_error(units, n))?;
        }
    }
    Ok(finite)
}

/// An Adam step taken inside [`backward`] on the weights of the hidden layer at `offset`, which
/// consumes that layer's weight gradient as it is computed ([`crate::simd::grad_adam_f32`]).
struct FusedStep<'a, T> {
    /// Where that layer's weights start in the parameters.
    offset: usize,
    /// The step's constants.
    consts: crate::optim::AdamKernel<T>,
    /// Adam's moments (the whole vectors).
    m: &'a mut [T],
    v: &'a mut [T],
    /// `Some(all new weights finite)` once the step has run.
    done: Option<bool>,
}

/// The default critic: an MLP with tanh hidden layers and a linear scalar output.
///
/// Generic over the compute type: `f32` (default, fast) or `f64`. See the
/// [module documentation](self) for the layout, the initialisation and the scratch policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "MlpCriticState<T>",
    bound(serialize = "T: Serialize", deserialize = "T: CriticScalar")
)]
pub struct MlpCritic<T = f32> {
    config: MlpCriticConfig,
    obs_dim: usize,
    params: Vec<T>,
    adam: Adam<T>,
    #[serde(skip)]
    layers: Vec<Layer>,
    #[serde(skip)]
    scratch: Scratch<T>,
}

/// The serialized form of [`MlpCritic`], checked on the way in.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, bound = "T: CriticScalar")]
struct MlpCriticState<T> {
    config: MlpCriticConfig,
    obs_dim: usize,
    params: Vec<T>,
    adam: Adam<T>,
}

impl<T: CriticScalar> TryFrom<MlpCriticState<T>> for MlpCritic<T> {
    type Error = Error;

    fn try_from(s: MlpCriticState<T>) -> Result<Self> {
        s.config.validate()?;
        let (layers, num) = checked_layout(s.obs_dim, &s.config.hidden)?;
        check_len("critic params", num, s.params.len())?;
        check_len("critic adam state", num, s.adam.dim())?;
        if *s.adam.config() != s.config.adam {
            return Err(Error::invalid(
                "critic.adam",
                format!("{:?}", s.config.adam),
                "does not match the saved optimizer state",
            ));
        }
        if let Some(index) = s.params.iter().position(|p| !Float::is_finite(*p)) {
            let value = s.params.get(index).map_or(f64::NAN, |p| p.as_f64());
            return Err(Error::NonFinite {
                what: "critic weights",
                index,
                value,
            });
        }
        Ok(MlpCritic {
            config: s.config,
            obs_dim: s.obs_dim,
            params: s.params,
            adam: s.adam,
            layers,
            scratch: Scratch::default(),
        })
    }
}

fn checked_layout(obs_dim: usize, hidden: &[usize]) -> Result<(Vec<Layer>, usize)> {
    if obs_dim == 0 {
        return Err(Error::invalid(
            "critic obs_dim",
            obs_dim,
            "must be at least 1",
        ));
    }
    layout(obs_dim, hidden)
        .filter(|(_, n)| *n <= MAX_CRITIC_PARAMS)
        .ok_or_else(|| {
            Error::invalid(
                "critic.hidden",
                format!("{hidden:?}"),
                "too many weights (at most 2^28 with the input layer)",
            )
        })
}

impl<T: CriticScalar> MlpCritic<T> {
    /// A freshly initialised critic over `obs_dim` inputs, its weights drawn from `rng` as
    /// `config.init` says (by default PyTorch's `nn.Linear` init: weights and biases
    /// `U(−1/√fan_in, 1/√fan_in)`).
    ///
    /// # Errors
    /// An invalid `config` or `obs_dim == 0`.
    pub fn new(obs_dim: usize, config: &MlpCriticConfig, rng: &mut ZRng) -> Result<Self> {
        config.validate()?;
        let (layers, num) = checked_layout(obs_dim, &config.hidden)?;
        let mut params = Vec::with_capacity(num);
        let last = layers.len().saturating_sub(1);
        for (l, layer) in layers.iter().enumerate() {
            match config.init {
                CriticInit::Uniform => {
                    // fan_in ≥ 1, so the bound is finite and positive.
                    let bound = 1.0 / (layer.fan_in as f64).sqrt();
                    for _ in 0..layer.len() {
                        params.push(T::of_f64(rng.random_range(-bound..bound)));
                    }
                }
                CriticInit::Orthogonal => {
                    let gain = if l == last { 1.0 } else { TANH_GAIN };
                    // Row-major `fan_out × fan_in` as PyTorch's weight, stored column-major.
                    let mut w = vec![0.0; layer.w_len()];
                    crate::init::orthogonal(&mut w, layer.fan_out, layer.fan_in, gain, rng);
                    for c in 0..layer.fan_in {
                        for r in 0..layer.fan_out {
                            let x = w.get(r * layer.fan_in + c).copied().unwrap_or(0.0);
                            params.push(T::of_f64(x));
                        }
                    }
                    params.extend(std::iter::repeat_n(T::zero(), layer.fan_out));
                }
            }
        }
        let adam = Adam::new(num, config.adam)?;
        Ok(MlpCritic {
            config: config.clone(),
            obs_dim,
            params,
            adam,
            layers,
            scratch: Scratch::default(),
        })
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &MlpCriticConfig {
        &self.config
    }

    /// Total number of weights and biases.
    pub fn num_weights(&self) -> usize {
        self.params.len()
    }

    /// The flat parameters: per layer from the input, `W` (`fan_out × fan_in`, column-major)
    /// then `b`.
    pub fn params(&self) -> &[T] {
        &self.params
    }

    /// The optimizer state.
    pub fn adam(&self) -> &Adam<T> {
        &self.adam
    }

    /// Floating-point operations of one sample's forward pass: `2 · Σ fan_in · fan_out` for
    /// the products plus `Σ fan_out` bias additions (tanh not counted). For the perf model.
    pub fn flops_per_sample_forward(&self) -> f64 {
        self.layers
            .iter()
            .map(|l| (2 * l.fan_in * l.fan_out + l.fan_out) as f64)
            .sum()
    }

    /// Matrix-product flops of one sample's forward **and** backward pass in [`Critic::fit`]:
    /// the forward products, the weight gradients `δ Aᵀ`, and the propagated errors `Wᵀ δ`
    /// (not needed into the input layer). Element-wise work and Adam are not counted.
    pub fn flops_per_sample_fit(&self) -> f64 {
        let prod: f64 = self
            .layers
            .iter()
            .map(|l| (2 * l.fan_in * l.fan_out) as f64)
            .sum();
        let first = self
            .layers
            .first()
            .map_or(0.0, |l| (2 * l.fan_in * l.fan_out) as f64);
        3.0 * prod - first
    }

    /// Rebuilds the derived layer table if it is missing (never after `new`/deserialize).
    fn ensure_scratch(&mut self, cols: usize) -> Result<()> {
        if self.layers.is_empty() {
            self.layers = checked_layout(self.obs_dim, &self.config.hidden)?.0;
        }
        self.scratch
            .ensure(&self.layers, self.obs_dim, self.params.len(), cols);
        Ok(())
    }

    /// Loads the rows `idx` of `obs`/`targets`, runs forward and backward, and leaves the
    /// gradient of mean ½(V − Ĝ)² in the scratch. Returns that loss.
    fn minibatch_grad(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        idx: &[usize],
        lanes: usize,
        use_wt: bool,
        step: bool,
    ) -> Result<(f64, Option<bool>)> {
        let n = idx.len();
        let d = self.obs_dim;
        let Scratch {
            x,
            acts,
            out,
            delta,
            targets: tb,
            grad,
            row_blocks,
            split_rows,
            wt,
            mats,
            packs,
            ..
        } = &mut self.scratch;
        load_batch(x, tb, obs, targets, idx, d)?;
        let ts = sub(tb, 0, n)?;
        forward(
            &self.layers,
            &self.params,
            x,
            acts,
            out,
            n,
            lanes,
            Some(split_rows),
        )?;
        let inv_n = 1.0 / n as f64;
        let mut loss = 0.0;
        let [d0, _] = &mut *delta;
        for ((dv, &v), &t) in sub_mut(d0, 0, n)?
            .iter_mut()
            .zip(sub(out, 0, n)?)
            .zip(ts.iter())
        {
            let r = v.as_f64() - t;
            loss += 0.5 * r * r;
            *dv = T::of_f64(r * inv_n);
        }
        let loss = loss * inv_n;
        if !loss.is_finite() {
            return Err(Error::NonFinite {
                what: "critic loss",
                index: 0,
                value: loss,
            });
        }
        let mut wt = if use_wt {
            Some(wt.get_mut(WT_PAD..).unwrap_or(&mut []))
        } else {
            None
        };
        if !step {
            backward(
                &self.layers,
                &mut self.params,
                x,
                acts,
                delta,
                grad,
                row_blocks,
                split_rows,
                packs,
                wt,
                None,
                n,
                lanes,
            )?;
            return Ok((loss, None));
        }
        // The Adam step too (the SIMD pass): the weights of the lowest hidden layer with a
        // `Wᵀ` copy inside `backward`, as their gradient is computed; the rest after it.
        let (consts, m, v) = self.adam.begin_external(&self.params, grad)?;
        let first = mats.first().copied();
        let mut fused = FusedStep {
            offset: first.map_or(usize::MAX, |(offset, _, _)| offset),
            consts,
            m,
            v,
            done: None,
        };
        backward(
            &self.layers,
            &mut self.params,
            x,
            acts,
            delta,
            grad,
            row_blocks,
            split_rows,
            packs,
            wt.as_deref_mut(),
            first.map(|_| &mut fused),
            n,
            lanes,
        )?;
        let skip = match (fused.done, first) {
            (Some(_), Some((offset, rows, cols))) => (offset, offset + rows * cols),
            _ => (0, 0),
        };
        let (mats, wt): (&[_], &mut [T]) = match wt {
            Some(wt) => (mats, wt),
            None => (&[], &mut []),
        };
        let mut finite = fused.done.unwrap_or(true);
        let len = self.params.len();
        for (lo, hi) in [(0, skip.0), (skip.1, len)] {
            if lo >= hi {
                continue;
            }
            finite &= T::adam_fused(
                &consts,
                sub_mut(&mut self.params, lo, hi - lo)?,
                sub(grad, lo, hi - lo)?,
                sub_mut(fused.m, lo, hi - lo)?,
                sub_mut(fused.v, lo, hi - lo)?,
                lo,
                mats,
                wt.get_mut(lo..).unwrap_or(&mut []),
            )
            .ok_or_else(|| scratch_error(hi, len))?;
        }
        Ok((loss, Some(finite)))
    }

    /// [`MlpCritic::minibatch_grad`] with the Adam step, on `parts` threads of the pool in two
    /// phases instead of one parallel pass per product: first every part takes its block of
    /// samples through the forward pass and back to every hidden layer's `δ` (all per sample),
    /// then every part takes its blocks of every layer's parameters (`pieces`), sums their
    /// gradient over all samples in order and steps them, a layer kept transposed (`use_wt`)
    /// with the fused kernel on its columns. Two joins per minibatch, and the SIMD kernels of
    /// the one-thread step in each part. Every element gets the same arithmetic as on one
    /// thread, so the results are bit-identical (tested on several pools).
    fn minibatch_step_parts(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        idx: &[usize],
        parts: usize,
        use_wt: bool,
        pieces: &[Piece],
    ) -> Result<(f64, Option<bool>)> {
        let n = idx.len();
        let MlpCritic {
            obs_dim,
            params,
            adam,
            layers,
            scratch,
            ..
        } = self;
        let Scratch {
            x,
            acts,
            out,
            targets: tb,
            grad,
            wt,
            mats,
            deltas,
            dv,
            resid,
            packs,
            ..
        } = scratch;
        load_batch(x, tb, obs, targets, idx, *obs_dim)?;
        let inv_n = 1.0 / n as f64;
        let cb = split_block(n, parts);
        let rows_of = |l: usize| layers.get(l).map_or(0, |layer| layer.fan_out);
        {
            let wt_view = use_wt.then(|| wt.get(WT_PAD..).unwrap_or(&[]));
            let mut a_slots = cut_columns(acts, rows_of, n, cb)?;
            let mut d_slots = cut_columns(deltas, rows_of, n, cb)?;
            let mut jobs: [Option<ColumnsPart<'_, T>>; MAX_LANES] = std::array::from_fn(|_| None);
            let cols = sub_mut(out, 0, n)?
                .chunks_mut(cb)
                .zip(sub_mut(dv, 0, n)?.chunks_mut(cb))
                .zip(sub_mut(resid, 0, n)?.chunks_mut(cb));
            let mut part_packs = packs.iter_mut();
            for (q, ((o, d), r)) in cols.enumerate().take(MAX_LANES) {
                if let (Some(job), Some(a), Some(ds)) =
                    (jobs.get_mut(q), a_slots.get_mut(q), d_slots.get_mut(q))
                {
                    *job = Some(ColumnsPart {
                        c0: q * cb,
                        nb: o.len(),
                        acts: std::mem::take(a),
                        deltas: std::mem::take(ds),
                        out: o,
                        dv: d,
                        resid: r,
                        pack: part_packs.next(),
                    });
                }
            }
            let (layers, params, x, tb) = (&layers[..], &params[..], &x[..], &tb[..]);
            let used = parts.min(MAX_LANES);
            run_parts(jobs.get_mut(..used).unwrap_or(&mut []), |job| {
                columns_phase(layers, params, wt_view, x, tb, inv_n, job)
            })?;
        }
        let mut loss = 0.0;
        for &r in sub(resid, 0, n)? {
            loss += 0.5 * r * r;
        }
        let loss = loss * inv_n;
        if !loss.is_finite() {
            return Err(Error::NonFinite {
                what: "critic loss",
                index: 0,
                value: loss,
            });
        }
        let (consts, m, v) = adam.begin_external(params, grad)?;
        let mut ps = cut_pieces(params, pieces, parts)?;
        let mut ms = cut_pieces(m, pieces, parts)?;
        let mut vs = cut_pieces(v, pieces, parts)?;
        let mut gs = cut_pieces(grad, pieces, parts)?;
        let mut rows: [[Option<crate::simd::TransposeRows<'_, T>>; PARTS_MAX_HIDDEN]; MAX_LANES] =
            std::array::from_fn(|_| std::array::from_fn(|_| None));
        if use_wt {
            let mut rest = wt.get_mut(WT_PAD..).unwrap_or(&mut []);
            let mut at = 0usize;
            for &(offset, fo, fi) in mats.iter() {
                let l = layers
                    .iter()
                    .position(|layer| layer.w == offset)
                    .ok_or_else(|| scratch_error(offset, 0))?;
                let skip = offset
                    .checked_sub(at)
                    .ok_or_else(|| scratch_error(at, offset))?;
                let whole = std::mem::take(&mut rest);
                if whole.len() < skip + fo * fi {
                    return Err(scratch_error(at + skip + fo * fi, at + whole.len()));
                }
                let (mine, tail) = whole[skip..].split_at_mut(fo * fi);
                rest = tail;
                at = offset + fo * fi;
                let piece = pieces
                    .get(2 * l)
                    .ok_or_else(|| scratch_error(2 * l + 1, 0))?;
                let (block, first_part) = match piece.owner {
                    Some(o) => (fi, o),
                    None => (piece.block, 0),
                };
                let blocks = crate::simd::transpose_row_blocks(mine, fi, fo, block)
                    .ok_or_else(|| scratch_error(fo * fi, 0))?;
                for (q, b) in (first_part..).zip(blocks) {
                    if let Some(s) = rows.get_mut(q).and_then(|r| r.get_mut(l)) {
                        *s = Some(b);
                    }
                }
            }
        }
        let mut jobs: [Option<PiecesPart<'_, T>>; MAX_LANES] = std::array::from_fn(|_| None);
        let mut part_packs = packs.iter_mut();
        for (q, job) in jobs.iter_mut().enumerate().take(parts) {
            if let (Some(p), Some(m), Some(v), Some(g), Some(r)) = (
                ps.get_mut(q),
                ms.get_mut(q),
                vs.get_mut(q),
                gs.get_mut(q),
                rows.get_mut(q),
            ) {
                *job = Some(PiecesPart {
                    p: std::mem::take(p),
                    m: std::mem::take(m),
                    v: std::mem::take(v),
                    g: std::mem::take(g),
                    rows: std::mem::take(r),
                    q,
                    pack: part_packs.next(),
                });
            }
        }
        let batch = Batch {
            x: &x[..],
            acts: &acts[..],
            deltas: &deltas[..],
            dv: &dv[..],
            n,
        };
        let layers = &layers[..];
        let used = parts.min(MAX_LANES);
        let finite = run_parts(jobs.get_mut(..used).unwrap_or(&mut []), |job| {
            pieces_phase(layers, pieces, &consts, &batch, job)
        })?;
        Ok((loss, Some(finite)))
    }
}

impl<T: CriticScalar> Critic for MlpCritic<T> {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn values(&mut self, obs: &[f64], out: &mut [f64]) -> Result<()> {
        let d = self.obs_dim;
        let rows = out.len();
        check_len("obs", rows.saturating_mul(d), obs.len())?;
        check_finite("observation", obs)?;
        // Chunks of VALUES_CHUNK rows; a remainder of at most SMALL_DIM rows joins the chunk
        // before it, since a product that thin takes the plain loop, whose sums round
        // differently. Fewer than SMALL_DIM + 1 rows in all are padded with zero rows to
        // SMALL_DIM + 1. So a state's value does not depend on how many rows came with it
        // (one process and each of K ranks valuing its own workers' rows agree).
        let chunk = VALUES_CHUNK;
        self.ensure_scratch(rows.min(chunk + SMALL_DIM).max(SMALL_DIM + 1))?;
        let Scratch {
            x, acts, out: v, ..
        } = &mut self.scratch;
        let (layers, params) = (&self.layers, &self.params);
        let lanes = pool_lanes();
        with_spinning_pool(lanes, || {
            let mut base = 0;
            while base < rows {
                let left = rows - base;
                let n = if left <= chunk + SMALL_DIM {
                    left
                } else {
                    chunk
                };
                let oc = sub(obs, base * d, n * d)?;
                let outc = sub_mut(out, base, n)?;
                let padded = n.max(SMALL_DIM + 1);
                let xc = sub_mut(x, 0, d * padded)?;
                for (xi, &o) in xc.iter_mut().zip(oc) {
                    *xi = T::of_f64(o);
                }
                for xi in xc.iter_mut().skip(d * n) {
                    *xi = T::zero();
                }
                forward(layers, params, x, acts, v, padded, lanes, None)?;
                for (k, (o, &vi)) in outc.iter_mut().zip(sub(v, 0, n)?).enumerate() {
                    let value = vi.as_f64();
                    if !value.is_finite() {
                        return Err(Error::NonFinite {
                            what: "critic value",
                            index: base + k,
                            value,
                        });
                    }
                    *o = value;
                }
                base += n;
            }
            Ok(())
        })
    }

    fn fit(&mut self, obs: &[f64], targets: &[f64], rng: &mut ZRng) -> Result<FitReport> {
        self.fit_with_lanes(obs, targets, rng, None, None)
    }

    fn fit_on_this_thread(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
    ) -> Result<FitReport> {
        self.fit_with_lanes(obs, targets, rng, Some(1), None)
    }

    fn epochs(&self) -> Option<usize> {
        Some(self.config.epochs)
    }

    fn fit_epoch(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
        epoch: usize,
    ) -> Result<FitReport> {
        if epoch >= self.config.epochs {
            return Err(Error::invalid(
                "critic epoch",
                epoch,
                "must be below critic.epochs",
            ));
        }
        self.fit_with_lanes(obs, targets, rng, None, Some(epoch))
    }
}

impl<T: CriticScalar> MlpCritic<T> {
    /// `fit` on `lanes` threads of the pool (`None`: as many as the batch is worth): all
    /// epochs (`epoch` `None`), or epoch `epoch` alone (0 starts the shuffle afresh, as `fit`
    /// does; a later one goes on from the permutation the epoch before it left).
    fn fit_with_lanes(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
        lanes: Option<usize>,
        epoch: Option<usize>,
    ) -> Result<FitReport> {
        let rows = targets.len();
        check_len("obs", rows.saturating_mul(self.obs_dim), obs.len())?;
        check_finite("observation", obs)?;
        check_finite("critic target", targets)?;
        if rows == 0 {
            return Ok(FitReport::default());
        }
        let batch = self.config.batch_size(rows);
        self.ensure_scratch(batch)?;
        let mut perm = std::mem::take(&mut self.scratch.perm);
        let go_on = epoch.is_some_and(|e| e > 0);
        if go_on && perm.len() != rows {
            let n = perm.len();
            self.scratch.perm = perm;
            return Err(Error::invalid(
                "critic epoch",
                epoch.unwrap_or(0),
                if n == 0 {
                    "follows no epoch 0 (call fit_epoch with 0 first)"
                } else {
                    "follows an epoch on a different number of rows"
                },
            ));
        }
        if !go_on {
            perm.clear();
            perm.extend(0..rows);
        }
        let lanes = lanes.unwrap_or_else(|| fit_lanes(batch));
        let epochs = if epoch.is_some() {
            1
        } else {
            self.config.epochs
        };
        let plan = FitPlan {
            batch,
            lanes,
            epochs,
        };
        let result = with_spinning_pool(lanes, || {
            self.fit_epochs(obs, targets, rng, &mut perm, plan)
        });
        self.scratch.perm = perm;
        result
    }
}

/// How one call of `fit_epochs` runs: rows per minibatch, threads, epochs.
#[derive(Clone, Copy)]
struct FitPlan {
    batch: usize,
    lanes: usize,
    epochs: usize,
}

impl<T: CriticScalar> MlpCritic<T> {
    /// Writes `Wᵀ` of every matrix in `scratch.mats` into `scratch.wt`; `false` if the
    /// kernel cannot run here.
    fn transpose_all(&mut self) -> bool {
        let Scratch { wt, mats, .. } = &mut self.scratch;
        let Some(wt) = wt.get_mut(WT_PAD..) else {
            return false;
        };
        mats.iter().all(|&(offset, rows, cols)| {
            let range = offset..offset + rows * cols;
            match (self.params.get(range.clone()), wt.get_mut(range)) {
                (Some(w), Some(dst)) => T::transpose_kernel(w, rows, cols, dst),
                _ => false,
            }
        })
    }

    fn fit_epochs(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
        perm: &mut [usize],
        plan: FitPlan,
    ) -> Result<FitReport> {
        let FitPlan {
            batch,
            lanes,
            epochs,
        } = plan;
        let mut steps = 0usize;
        let mut last_loss = 0.0;
        // Blocks of the element-wise Adam step and of the weights' finiteness scan.
        let block = split_block(self.params.len(), lanes);
        // With the SIMD kernels on one thread: Adam by the SIMD pass (it checks the new weights
        // as it goes) and, for small minibatches, `Wᵀ` copies for the backward pass.
        let simd = T::adam_fused_available() && !portable_fit_for_tests();
        let fused = lanes == 1 && simd;
        // On several threads, with the SIMD kernels: the two-phase step.
        let hidden = self.layers.len().saturating_sub(1);
        let parts = lanes > 1 && simd && (1..=PARTS_MAX_HIDDEN).contains(&hidden);
        let fusable = self
            .scratch
            .mats
            .iter()
            .all(|&(_, rows, cols)| rows > SMALL_DIM && cols > SMALL_DIM);
        let use_wt = (fused || (parts && fusable)) && batch <= WT_MAX_BATCH && self.transpose_all();
        let pieces = plan_pieces(&self.layers, lanes);
        if parts {
            self.scratch.ensure_parts(&self.layers, batch);
        }
        if simd {
            // Room for the operands the kernel copies (a wide minibatch's `Wᵀ` and `Aᵀ`).
            self.scratch
                .ensure_packs(&self.layers, self.obs_dim, batch, lanes.max(1));
        }
        for _ in 0..epochs {
            // Fisher–Yates.
            for i in (1..perm.len()).rev() {
                let j = rng.random_range(0..=i);
                perm.swap(i, j);
            }
            let mut sum = 0.0;
            let mut count = 0usize;
            for idx in perm.chunks(batch) {
                let (loss, stepped) = if parts && idx.len() > SMALL_DIM {
                    self.minibatch_step_parts(obs, targets, idx, lanes, use_wt, &pieces)?
                } else if parts {
                    // A remainder of ≤ SMALL_DIM rows: the one-thread step (the same numbers).
                    self.minibatch_grad(obs, targets, idx, 1, use_wt, true)?
                } else {
                    self.minibatch_grad(obs, targets, idx, lanes, use_wt, fused)?
                };
                let scan = match stepped {
                    // The SIMD step ran; it checks the gradient only through the weights.
                    Some(finite) => {
                        let grad = &self.scratch.grad;
                        if !finite && let Some(index) = crate::error::first_non_finite(grad, block)
                        {
                            return Err(crate::optim::non_finite_grad(grad, index));
                        }
                        !finite
                    }
                    None => {
                        self.adam
                            .step_par(&mut self.params, &self.scratch.grad, block)?;
                        true
                    }
                };
                if let Some(index) = scan
                    .then(|| crate::error::first_non_finite(&self.params, block))
                    .flatten()
                {
                    let value = self.params.get(index).map_or(f64::NAN, |p| p.as_f64());
                    return Err(Error::NonFinite {
                        what: "critic weights",
                        index,
                        value,
                    });
                }
                sum += loss;
                count += 1;
                steps += 1;
            }
            last_loss = sum / count.max(1) as f64;
        }
        Ok(FitReport {
            loss: last_loss,
            steps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rng(seed: u64) -> ZRng {
        ZRng::seed_from_u64(seed)
    }

    fn small_config(hidden: Vec<usize>) -> MlpCriticConfig {
        MlpCriticConfig {
            hidden,
            ..MlpCriticConfig::default()
        }
    }

    /// Uniform data in [-1, 1]^d with a smooth target.
    fn data(rows: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut r = rng(seed);
        let obs: Vec<f64> = (0..rows * d).map(|_| r.random_range(-1.0..1.0)).collect();
        let targets = obs
            .chunks(d)
            .map(|s| (2.0 * s[0]).sin() + 0.5 * s[d - 1] * s[d - 1] - 0.3 * s[0] * s[d - 1])
            .collect();
        (obs, targets)
    }

    fn loss_of<T: CriticScalar>(c: &mut MlpCritic<T>, obs: &[f64], targets: &[f64]) -> f64 {
        let mut v = vec![0.0; targets.len()];
        c.values(obs, &mut v).unwrap();
        v.iter()
            .zip(targets)
            .map(|(v, t)| 0.5 * (v - t) * (v - t))
            .sum::<f64>()
            / targets.len() as f64
    }

    #[test]
    fn finite_difference_gradient_every_layer() {
        // Thin layers (the plain-loop products) ...
        fd_check(3, vec![4, 5], 7);
        // ... and every product large enough for matrixmultiply with transposed views.
        fd_check(7, vec![8, 9], 10);
    }

    fn fd_check(d: usize, hidden: Vec<usize>, rows: usize) {
        let (obs, targets) = data(rows, d, 1);
        // Scale the targets up so the residuals, and so every gradient block, are O(1).
        let targets: Vec<f64> = targets.iter().map(|t| 3.0 * t + 1.0).collect();
        let mut c = MlpCritic::<f64>::new(d, &small_config(hidden.clone()), &mut rng(2)).unwrap();
        // Larger weights than the default init so tanh is well into its non-linear range.
        for p in &mut c.params {
            *p *= 2.5;
        }
        c.ensure_scratch(rows).unwrap();
        let idx: Vec<usize> = (0..rows).collect();
        let loss = c
            .minibatch_grad(&obs, &targets, &idx, 1, false, false)
            .unwrap()
            .0;
        assert!((loss - loss_of(&mut c, &obs, &targets)).abs() < 1e-14);
        let grad = c.scratch.grad.clone();
        let (h0, h1) = (hidden[0], hidden[1]);
        assert_eq!(grad.len(), h0 * d + h0 + h1 * h0 + h1 + h1 + 1);
        let h = 1e-5;
        let mut fd = vec![0.0; grad.len()];
        for (i, fd_i) in fd.iter_mut().enumerate() {
            let p0 = c.params[i];
            c.params[i] = p0 + h;
            let up = loss_of(&mut c, &obs, &targets);
            c.params[i] = p0 - h;
            let down = loss_of(&mut c, &obs, &targets);
            c.params[i] = p0;
            *fd_i = (up - down) / (2.0 * h);
        }
        // Every weight block and every bias block of every layer, separately.
        let layers = c.layers.clone();
        assert_eq!(layers.len(), 3);
        for (l, layer) in layers.iter().enumerate() {
            let w = layer.w..layer.w + layer.w_len();
            let b = layer.w + layer.w_len()..layer.w + layer.len();
            for (what, range) in [("weights", w), ("biases", b)] {
                let g = &grad[range.clone()];
                let f = &fd[range];
                let diff = g
                    .iter()
                    .zip(f)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
                let norm = f.iter().map(|a| a * a).sum::<f64>().sqrt();
                assert!(
                    norm > 1e-3,
                    "layer {l} {what}: gradient too small to test ({norm})"
                );
                let rel = diff / norm;
                assert!(rel < 1e-6, "layer {l} {what}: relative error {rel:e}");
                for (a, b) in g.iter().zip(f) {
                    let rel = (a - b).abs() / a.abs().max(b.abs()).max(1e-3);
                    assert!(rel < 1e-6, "layer {l} {what}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn fast_tanh_is_accurate() {
        let mut worst = 0.0f64;
        let mut prev = -1.0f32;
        for i in -2_000_000..=2_000_000 {
            let x = i as f32 * 1e-5; // [-20, 20]
            let t = fast_tanh_f32(x);
            let err = (f64::from(t) - f64::from(x).tanh()).abs();
            worst = worst.max(err);
            // Relative accuracy near 0 too.
            if x != 0.0 && x.abs() < 0.5 {
                assert!(err / f64::from(x.abs()) < 3e-7, "x = {x}: {t}");
            }
            assert!(t >= prev - 1e-7, "not monotone at {x}");
            prev = t;
            assert_eq!(
                t.to_bits(),
                (-fast_tanh_f32(-x)).to_bits(),
                "not odd at {x}"
            );
        }
        assert!(worst < 2e-7, "max error {worst:e}");
        assert_eq!(fast_tanh_f32(0.0), 0.0);
        assert_eq!(fast_tanh_f32(1e-30), 1e-30);
        assert_eq!(fast_tanh_f32(f32::INFINITY), 1.0);
        assert_eq!(fast_tanh_f32(f32::NEG_INFINITY), -1.0);
        assert_eq!(fast_tanh_f32(1e30), 1.0);
        assert!(fast_tanh_f32(f32::NAN).is_nan());
        for x in [1e-6, 0.01, 0.17, 0.173_287, 0.35, 1.0, 4.5, 8.99, 9.0] {
            let err = (f64::from(fast_tanh_f32(x)) - f64::from(x).tanh()).abs();
            assert!(err < 2e-7, "x = {x}: {err:e}");
        }
    }

    #[test]
    fn matmul_paths_agree() {
        // The matrixmultiply path (all dims > 5) and the plain loop, on transposed operands.
        let mut r = rng(30);
        let (m, k, n) = (9, 7, 11);
        let a: Vec<f64> = (0..m * k).map(|_| r.random_range(-1.0..1.0)).collect();
        let b: Vec<f64> = (0..k * n).map(|_| r.random_range(-1.0..1.0)).collect();
        // a is stored as k × m (so A = storedᵀ), b as n × k.
        let mut c = vec![0.0; m * n];
        matmul(
            &mut c,
            Op::col_major(&a, k, m).t(),
            Op::col_major(&b, n, k).t(),
            None,
        )
        .unwrap();
        for j in 0..n {
            for i in 0..m {
                let want: f64 = (0..k).map(|p| a[p + i * k] * b[j + p * n]).sum();
                assert!((c[i + j * m] - want).abs() < 1e-12);
            }
        }
        // A thin product (k = 3) through the plain loop.
        let mut c2 = vec![0.0; m * n];
        matmul(
            &mut c2,
            Op::col_major(&a[..m * 3], m, 3),
            Op::col_major(&b[..3 * n], 3, n),
            None,
        )
        .unwrap();
        for j in 0..n {
            for i in 0..m {
                let want: f64 = (0..3).map(|p| a[i + p * m] * b[p + j * 3]).sum();
                assert!((c2[i + j * m] - want).abs() < 1e-12);
            }
        }
        // Mismatched shapes are an error, not a panic.
        assert!(
            matmul(
                &mut c2,
                Op::col_major(&a, m, k),
                Op::col_major(&b, k + 1, n - 1),
                None,
            )
            .is_err()
        );
        assert!(
            matmul(
                &mut c2[..5],
                Op::col_major(&a, m, k),
                Op::col_major(&b, k, n),
                None,
            )
            .is_err()
        );
    }

    /// With the SIMD kernels, back-propagating through the `Wᵀ` copies (edges of 16 × 16
    /// blocks included) gives the same gradient, bit for bit, as through the strided view.
    #[test]
    fn transposed_weights_give_the_same_gradient() {
        if crate::simd::skip_without_avx512() {
            return;
        }
        let (obs, targets) = data(20, 5, 7);
        let cfg = small_config(vec![40, 37, 18]);
        let mut c = MlpCritic::<f32>::new(5, &cfg, &mut rng(8)).unwrap();
        c.ensure_scratch(20).unwrap();
        let idx: Vec<usize> = (0..20).rev().collect();
        c.minibatch_grad(&obs, &targets, &idx, 1, false, false)
            .unwrap();
        let want = c.scratch.grad.clone();
        assert!(c.transpose_all());
        c.minibatch_grad(&obs, &targets, &idx, 1, true, false)
            .unwrap();
        let bits = |x: &[f32]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&want), bits(&c.scratch.grad));
    }

    /// The fit's SIMD path (Adam fused into the second layer's gradient product, `Wᵀ`
    /// copies, the SIMD Adam pass) gives the portable path's weights and optimizer state bit
    /// for bit: minibatches that take every branch (20 rows: fused; 5: too thin to fuse; 100:
    /// no copies).
    #[test]
    fn simd_fit_equals_portable_fit() {
        if crate::simd::skip_without_avx512() {
            return;
        }
        for minibatches in [64, 256, 13] {
            let (obs, targets) = data(1283, 11, 21);
            let cfg = MlpCriticConfig {
                minibatches,
                ..MlpCriticConfig::default()
            };
            let fit = |portable: bool| {
                PORTABLE_FIT.with(|c| c.set(portable));
                let mut c = MlpCritic::<f32>::new(11, &cfg, &mut rng(22)).unwrap();
                let mut r = rng(23);
                for _ in 0..2 {
                    c.fit_on_this_thread(&obs, &targets, &mut r).unwrap();
                }
                PORTABLE_FIT.with(|c| c.set(false));
                c
            };
            let (a, b) = (fit(true), fit(false));
            let bits = |x: &[f32]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.params), bits(&b.params), "L = {minibatches}");
            assert_eq!(a.adam, b.adam, "L = {minibatches}");
        }
    }

    #[test]
    fn gradient_of_minibatch_matches_gather() {
        // A minibatch of shuffled rows gives the same loss as the same rows in order.
        let (obs, targets) = data(9, 2, 3);
        let mut c = MlpCritic::<f64>::new(2, &small_config(vec![6]), &mut rng(4)).unwrap();
        c.ensure_scratch(4).unwrap();
        let idx = [7, 2, 5, 0];
        let loss = c
            .minibatch_grad(&obs, &targets, &idx, 1, false, false)
            .unwrap()
            .0;
        let sel_obs: Vec<f64> = idx
            .iter()
            .flat_map(|&i| obs[2 * i..2 * i + 2].to_vec())
            .collect();
        let sel_t: Vec<f64> = idx.iter().map(|&i| targets[i]).collect();
        assert!((loss - loss_of(&mut c, &sel_obs, &sel_t)).abs() < 1e-14);
    }

    #[test]
    fn init_is_pytorch_uniform() {
        let c = MlpCritic::<f64>::new(11, &MlpCriticConfig::default(), &mut rng(5)).unwrap();
        assert_eq!(c.num_weights(), 11 * 256 + 256 + 256 * 256 + 256 + 256 + 1);
        for layer in &c.layers {
            let bound = 1.0 / (layer.fan_in as f64).sqrt();
            let block = &c.params[layer.w..layer.w + layer.len()];
            assert!(block.iter().all(|p| p.abs() < bound));
            if block.len() > 2000 {
                // Uniform (relative sd of the estimate ≈ √(0.8 / len) < 2 %) on (−a, a): mean square a²/3.
                let ms = block.iter().map(|p| p * p).sum::<f64>() / block.len() as f64;
                assert!((ms / (bound * bound / 3.0) - 1.0).abs() < 0.05, "{ms}");
            }
        }
        let c32 = MlpCritic::<f32>::new(11, &MlpCriticConfig::default(), &mut rng(5)).unwrap();
        assert!(
            c.params
                .iter()
                .zip(&c32.params)
                .all(|(a, b)| (*a as f32) == *b)
        );
        let other = MlpCritic::<f64>::new(11, &MlpCriticConfig::default(), &mut rng(6)).unwrap();
        assert_ne!(c.params, other.params);
    }

    #[test]
    fn orthogonal_init_is_the_authors_critic() {
        let cfg = MlpCriticConfig {
            init: CriticInit::Orthogonal,
            ..MlpCriticConfig::default()
        };
        let c = MlpCritic::<f64>::new(11, &cfg, &mut rng(5)).unwrap();
        assert_eq!(c.num_weights(), 11 * 256 + 256 + 256 * 256 + 256 + 256 + 1);
        let gains = [5.0 / 3.0, 5.0 / 3.0, 1.0];
        for (layer, gain) in c.layers.iter().zip(gains) {
            let (rows, cols) = (layer.fan_out, layer.fan_in);
            // Column-major `rows × cols`: entry (r, c) at r + c · rows.
            let w = |r: usize, col: usize| c.params[layer.w + r + col * rows];
            // Orthonormal rows (rows ≤ cols) or columns, times the gain: the Gram matrix of the
            // shorter side is gain² · I.
            let (k, n) = (rows.min(cols), rows.max(cols));
            for i in 0..k {
                for j in 0..k {
                    let dot: f64 = (0..n)
                        .map(|m| {
                            if rows <= cols {
                                w(i, m) * w(j, m)
                            } else {
                                w(m, i) * w(m, j)
                            }
                        })
                        .sum();
                    let want = if i == j { gain * gain } else { 0.0 };
                    assert!((dot - want).abs() < 1e-9, "{i} {j} {dot}");
                }
            }
            let b = &c.params[layer.w + layer.w_len()..layer.w + layer.len()];
            assert!(b.iter().all(|&x| x == 0.0));
        }
        // Seeded: the same stream gives the same critic, another stream another one; f32 is the
        // f64 critic rounded.
        assert_eq!(
            c.params,
            MlpCritic::<f64>::new(11, &cfg, &mut rng(5)).unwrap().params
        );
        assert_ne!(
            c.params,
            MlpCritic::<f64>::new(11, &cfg, &mut rng(6)).unwrap().params
        );
        let c32 = MlpCritic::<f32>::new(11, &cfg, &mut rng(5)).unwrap();
        assert!(
            c.params
                .iter()
                .zip(&c32.params)
                .all(|(a, b)| (*a as f32) == *b)
        );
        // Named in config files as `init = "orthogonal"`; the default is not written out.
        let parsed: MlpCriticConfig = serde_json::from_str(r#"{"init": "orthogonal"}"#).unwrap();
        assert_eq!(parsed.init, CriticInit::Orthogonal);
        let written = serde_json::to_string(&MlpCriticConfig::default()).unwrap();
        assert!(!written.contains("init"), "{written}");
        assert!(serde_json::from_str::<MlpCriticConfig>(r#"{"init": "xavier"}"#).is_err());
    }

    #[test]
    fn fit_reduces_loss_on_smooth_target() {
        let (obs, targets) = data(512, 3, 7);
        let cfg = MlpCriticConfig {
            hidden: vec![32, 32],
            adam: AdamConfig::with_lr(3e-3),
            epochs: 3,
            minibatches: 8,
            minibatch_size: None,
            init: CriticInit::Uniform,
        };
        let mut c = MlpCritic::<f32>::new(3, &cfg, &mut rng(8)).unwrap();
        let before = loss_of(&mut c, &obs, &targets);
        let mut r = rng(9);
        let mut last = None;
        for _ in 0..60 {
            last = Some(c.fit(&obs, &targets, &mut r).unwrap());
        }
        let report = last.unwrap();
        assert_eq!(report.steps, 24);
        assert_eq!(c.adam.steps_taken(), 60 * 24);
        let after = loss_of(&mut c, &obs, &targets);
        assert!(after < 0.05 * before, "loss {before} -> {after}");
        // The reported loss is the last epoch's minibatch mean, measured before each step.
        assert!(
            report.loss < 0.1 * before && report.loss < 3.0 * after + 1e-3,
            "{report:?}"
        );
    }

    /// `fit_epoch` for epochs 0, 1, …, M − 1 is one `fit`, bit for bit (weights, Adam state,
    /// the last epoch's loss), on 1 and 2 threads, f32 and f64; out-of-order epochs are refused.
    #[test]
    fn fit_epoch_by_epoch_equals_fit() {
        fn check<T: CriticScalar>() {
            let (obs, targets) = data(300, 3, 21);
            let cfg = MlpCriticConfig {
                hidden: vec![40, 40],
                epochs: 3,
                minibatches: 5,
                ..Default::default()
            };
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut whole = MlpCritic::<T>::new(3, &cfg, &mut rng(22)).unwrap();
                    let mut split = whole.clone();
                    assert_eq!(split.epochs(), Some(3));
                    let (mut r1, mut r2) = (rng(23), rng(23));
                    for _ in 0..2 {
                        let a = whole.fit(&obs, &targets, &mut r1).unwrap();
                        let mut last = FitReport::default();
                        for e in 0..3 {
                            last = split.fit_epoch(&obs, &targets, &mut r2, e).unwrap();
                            assert_eq!(last.steps, 5);
                        }
                        assert_eq!(a.loss.to_bits(), last.loss.to_bits(), "{threads} threads");
                        assert_eq!(whole.params, split.params, "{threads} threads");
                        assert_eq!(whole.adam.steps_taken(), split.adam.steps_taken());
                    }
                    let e = split.fit_epoch(&obs, &targets, &mut r2, 3).unwrap_err();
                    assert!(e.to_string().contains("critic epoch"), "{e}");
                    let e = split
                        .fit_epoch(&obs[..30], &targets[..10], &mut r2, 1)
                        .unwrap_err();
                    assert!(e.to_string().contains("different number of rows"), "{e}");
                    let mut fresh = MlpCritic::<T>::new(3, &cfg, &mut rng(22)).unwrap();
                    let e = fresh.fit_epoch(&obs, &targets, &mut r2, 1).unwrap_err();
                    assert!(e.to_string().contains("follows no epoch 0"), "{e}");
                });
            }
        }
        check::<f32>();
        check::<f64>();
    }

    #[test]
    fn minibatch_count_and_uneven_batches() {
        let (obs, targets) = data(10, 2, 10);
        let cfg = MlpCriticConfig {
            hidden: vec![3],
            epochs: 2,
            minibatches: 4,
            ..Default::default()
        };
        let mut c = MlpCritic::<f64>::new(2, &cfg, &mut rng(11)).unwrap();
        // ceil(10 / 4) = 3 rows per batch: batches of 3, 3, 3, 1.
        assert_eq!(c.fit(&obs, &targets, &mut rng(1)).unwrap().steps, 8);
        // ceil(9 / 4) = 3: only three batches.
        assert_eq!(
            c.fit(&obs[..18], &targets[..9], &mut rng(1)).unwrap().steps,
            6
        );
        // More minibatches than rows: one row each.
        let cfg = MlpCriticConfig {
            minibatches: 50,
            epochs: 1,
            ..cfg
        };
        let mut c = MlpCritic::<f64>::new(2, &cfg, &mut rng(11)).unwrap();
        assert_eq!(c.fit(&obs, &targets, &mut rng(1)).unwrap().steps, 10);
        assert_eq!(c.fit(&[], &[], &mut rng(1)).unwrap(), FitReport::default());
        // A minibatch size instead: ceil(10 / 4) = 3 steps per epoch (4, 4, 2 rows), whatever
        // `minibatches` says; 9 rows also take 3; more than the rows is one step.
        for (size, rows, steps) in [(4, 10, 3), (4, 9, 3), (4, 8, 2), (64, 10, 1), (1, 10, 10)] {
            let cfg = MlpCriticConfig {
                minibatch_size: Some(size),
                ..cfg.clone()
            };
            assert_eq!(cfg.batch_size(rows), size.min(rows));
            let mut c = MlpCritic::<f64>::new(2, &cfg, &mut rng(11)).unwrap();
            let r = c
                .fit(&obs[..2 * rows], &targets[..rows], &mut rng(1))
                .unwrap();
            assert_eq!(r.steps, steps, "size {size}, rows {rows}");
        }
        // Minibatches of `size` rows are the same as `ceil(rows / size)` minibatches when that
        // divides evenly: 10 rows, size 5 = 2 minibatches, bit for bit.
        let by_size = MlpCriticConfig {
            minibatch_size: Some(5),
            ..cfg.clone()
        };
        let by_count = MlpCriticConfig {
            minibatches: 2,
            ..cfg.clone()
        };
        let mut a = MlpCritic::<f64>::new(2, &by_size, &mut rng(11)).unwrap();
        let mut b = MlpCritic::<f64>::new(2, &by_count, &mut rng(11)).unwrap();
        a.fit(&obs, &targets, &mut rng(1)).unwrap();
        b.fit(&obs, &targets, &mut rng(1)).unwrap();
        assert_eq!(a.params, b.params);
    }

    #[test]
    fn deterministic_given_rng_state() {
        let (obs, targets) = data(300, 5, 12);
        let cfg = MlpCriticConfig {
            hidden: vec![16, 8],
            ..Default::default()
        };
        let run = |shuffle_seed: u64| {
            let mut c = MlpCritic::<f32>::new(5, &cfg, &mut rng(13)).unwrap();
            let mut r = rng(shuffle_seed);
            for _ in 0..3 {
                c.fit(&obs, &targets, &mut r).unwrap();
            }
            c.params.iter().map(|p| p.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(run(14), run(14));
        assert_ne!(run(14), run(15));
    }

    #[test]
    fn serde_round_trip_is_bit_exact() {
        let (obs, targets) = data(200, 4, 16);
        let cfg = MlpCriticConfig {
            hidden: vec![16, 16],
            ..Default::default()
        };
        let mut c = MlpCritic::<f32>::new(4, &cfg, &mut rng(17)).unwrap();
        c.fit(&obs, &targets, &mut rng(18)).unwrap();
        let json = serde_json::to_string(&c).unwrap();
        assert!(!json.contains("scratch"));
        let mut back: MlpCritic<f32> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.adam, c.adam);
        let mut v1 = vec![0.0; 200];
        let mut v2 = vec![0.0; 200];
        c.values(&obs, &mut v1).unwrap();
        back.values(&obs, &mut v2).unwrap();
        assert_eq!(
            v1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            v2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        // The Adam moments came back too: continuing the fit stays bit-identical.
        c.fit(&obs, &targets, &mut rng(19)).unwrap();
        back.fit(&obs, &targets, &mut rng(19)).unwrap();
        assert_eq!(back, c);
        // A fresh critic with the same weights but no Adam history differs after a step.
        let mut fresh = MlpCritic::<f32>::new(4, &cfg, &mut rng(17)).unwrap();
        fresh.params.clone_from(&c.params);
        assert_ne!(fresh, c);

        // f64 too.
        let mut d = MlpCritic::<f64>::new(4, &cfg, &mut rng(17)).unwrap();
        d.fit(&obs, &targets, &mut rng(18)).unwrap();
        let back: MlpCritic<f64> =
            serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
    }

    #[test]
    fn deserialize_rejects_inconsistent_state() {
        let cfg = MlpCriticConfig {
            hidden: vec![3],
            ..Default::default()
        };
        let c = MlpCritic::<f64>::new(2, &cfg, &mut rng(20)).unwrap();
        let good: serde_json::Value = serde_json::to_value(&c).unwrap();
        let mut short = good.clone();
        short["params"].as_array_mut().unwrap().pop();
        assert!(serde_json::from_value::<MlpCritic<f64>>(short).is_err());
        let mut dim = good.clone();
        dim["obs_dim"] = 3.into();
        assert!(serde_json::from_value::<MlpCritic<f64>>(dim).is_err());
        let mut hidden = good.clone();
        hidden["config"]["hidden"] = serde_json::json!([0]);
        assert!(serde_json::from_value::<MlpCritic<f64>>(hidden).is_err());
        let mut lr = good.clone();
        lr["config"]["adam"]["lr"] = 0.5.into();
        assert!(serde_json::from_value::<MlpCritic<f64>>(lr).is_err());
        assert!(serde_json::from_value::<MlpCritic<f64>>(good).is_ok());
    }

    #[test]
    fn validate_names_the_field() {
        let cases = [
            (
                MlpCriticConfig {
                    hidden: vec![64, 0],
                    ..Default::default()
                },
                "critic.hidden",
            ),
            (
                MlpCriticConfig {
                    hidden: vec![1 << 20],
                    ..Default::default()
                },
                "critic.hidden",
            ),
            (
                MlpCriticConfig {
                    epochs: 0,
                    ..Default::default()
                },
                "critic.epochs",
            ),
            (
                MlpCriticConfig {
                    minibatches: 0,
                    ..Default::default()
                },
                "critic.minibatches",
            ),
            (
                MlpCriticConfig {
                    minibatch_size: Some(0),
                    ..Default::default()
                },
                "critic.minibatch_size",
            ),
            (
                MlpCriticConfig {
                    adam: AdamConfig::with_lr(-3e-4),
                    ..Default::default()
                },
                "critic.adam.lr",
            ),
            (
                MlpCriticConfig {
                    adam: AdamConfig {
                        beta2: 1.0,
                        ..AdamConfig::default()
                    },
                    ..Default::default()
                },
                "critic.adam.beta2",
            ),
        ];
        for (cfg, name) in cases {
            match cfg.validate() {
                Err(Error::InvalidConfig { field, .. }) => assert_eq!(field, name),
                other => panic!("expected InvalidConfig naming {name}, got {other:?}"),
            }
            assert!(MlpCritic::<f32>::new(3, &cfg, &mut rng(0)).is_err());
        }
        assert!(MlpCriticConfig::default().validate().is_ok());
        assert!(MlpCritic::<f32>::new(0, &MlpCriticConfig::default(), &mut rng(0)).is_err());
        let cfg: MlpCriticConfig = serde_json::from_str(r#"{"hidden":[64],"epochs":1}"#).unwrap();
        assert_eq!(cfg.minibatches, 4);
        assert_eq!(cfg.adam.lr, 3e-4);
        assert!(serde_json::from_str::<MlpCriticConfig>(r#"{"hiden":[64]}"#).is_err());
    }

    #[test]
    fn bad_inputs_are_reported() {
        let cfg = MlpCriticConfig {
            hidden: vec![8],
            ..Default::default()
        };
        let mut c = MlpCritic::<f32>::new(2, &cfg, &mut rng(21)).unwrap();
        let mut out = [0.0; 3];
        assert!(matches!(
            c.values(&[0.0; 5], &mut out),
            Err(Error::LengthMismatch {
                name: "obs",
                expected: 6,
                got: 5
            })
        ));
        let mut r = rng(0);
        assert!(matches!(
            c.fit(&[0.0; 6], &[0.0; 2], &mut r),
            Err(Error::LengthMismatch {
                name: "obs",
                expected: 4,
                got: 6
            })
        ));
        let before = c.clone();
        assert!(matches!(
            c.fit(&[0.0, 1.0, f64::NAN, 0.0], &[0.0; 2], &mut r),
            Err(Error::NonFinite {
                what: "observation",
                index: 2,
                ..
            })
        ));
        assert!(matches!(
            c.fit(&[0.0; 4], &[0.0, f64::INFINITY], &mut r),
            Err(Error::NonFinite {
                what: "critic target",
                index: 1,
                ..
            })
        ));
        assert_eq!(c, before);
        // Finite targets whose squared residual overflows: the loss is caught before the step
        // (one minibatch, so nothing was updated).
        let one = MlpCriticConfig {
            minibatches: 1,
            ..cfg
        };
        let mut c1 = MlpCritic::<f32>::new(2, &one, &mut rng(21)).unwrap();
        let before = c1.clone();
        assert!(matches!(
            c1.fit(&[0.0; 4], &[1e200, 0.0], &mut r),
            Err(Error::NonFinite {
                what: "critic loss",
                ..
            })
        ));
        assert_eq!(c1, before);
        assert!(matches!(
            c.values(&[0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0], &mut out),
            Err(Error::NonFinite {
                what: "observation",
                index: 3,
                ..
            })
        ));
        // An observation beyond f32's range saturates the tanh units: still finite.
        c.values(&[0.0, 0.0, 1e300, 0.0, 0.0, 0.0], &mut out)
            .unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
        // Without hidden layers it overflows the value, which is reported as such.
        let lin = MlpCriticConfig {
            hidden: vec![],
            ..cfg
        };
        let mut c = MlpCritic::<f32>::new(2, &lin, &mut rng(21)).unwrap();
        assert!(matches!(
            c.values(&[0.0, 0.0, 1e300, 0.0, 0.0, 0.0], &mut out),
            Err(Error::NonFinite {
                what: "critic value",
                index: 1,
                ..
            })
        ));
    }

    #[test]
    fn diverging_weights_are_reported() {
        let is_divergence = |err: &Error| {
            assert!(
                matches!(
                    err,
                    Error::NonFinite {
                        what: "critic weights" | "critic loss" | "gradient",
                        ..
                    }
                ),
                "{err:?}"
            )
        };
        // A learning rate near f32::MAX overflows the weights within a few steps.
        let cfg = MlpCriticConfig {
            hidden: vec![4],
            adam: AdamConfig::with_lr(3e38),
            epochs: 50,
            minibatches: 1,
            minibatch_size: None,
            init: CriticInit::Uniform,
        };
        let mut c = MlpCritic::<f32>::new(1, &cfg, &mut rng(22)).unwrap();
        let err = c.fit(&[0.5, -0.5], &[1.0, -1.0], &mut rng(23)).unwrap_err();
        is_divergence(&err);
        // Wide enough for every SIMD piece of the fit (the second layer's gradient consumed
        // by its Adam step, the `Wᵀ` copies) where the CPU has them.
        let cfg = MlpCriticConfig {
            hidden: vec![16, 16],
            minibatches: 2,
            ..cfg
        };
        let (obs, targets) = data(40, 3, 24);
        let mut c = MlpCritic::<f32>::new(3, &cfg, &mut rng(25)).unwrap();
        let err = c.fit(&obs, &targets, &mut rng(26)).unwrap_err();
        is_divergence(&err);
    }

    #[test]
    fn values_in_chunks_match_single_rows() {
        // More rows than one forward chunk: chunking does not change any value.
        let rows = VALUES_CHUNK + 37;
        let (obs, _) = data(rows, 3, 24);
        let cfg = MlpCriticConfig {
            hidden: vec![12, 7],
            ..Default::default()
        };
        let mut c = MlpCritic::<f64>::new(3, &cfg, &mut rng(25)).unwrap();
        let mut all = vec![0.0; rows];
        c.values(&obs, &mut all).unwrap();
        for i in [0, 1, VALUES_CHUNK - 1, VALUES_CHUNK, rows - 1] {
            let mut one = [0.0];
            c.values(&obs[3 * i..3 * i + 3], &mut one).unwrap();
            assert!((one[0] - all[i]).abs() < 1e-12, "row {i}");
            // Naive forward pass for the same row.
            let mut a: Vec<f64> = obs[3 * i..3 * i + 3].to_vec();
            for (k, layer) in c.layers.iter().enumerate() {
                let w = &c.params[layer.w..layer.w + layer.w_len()];
                let b = &c.params[layer.w + layer.w_len()..layer.w + layer.len()];
                let z: Vec<f64> = (0..layer.fan_out)
                    .map(|o| {
                        b[o] + (0..layer.fan_in)
                            .map(|j| w[o + j * layer.fan_out] * a[j])
                            .sum::<f64>()
                    })
                    .collect();
                a = if k + 1 < c.layers.len() {
                    z.iter().map(|z| z.tanh()).collect()
                } else {
                    z
                };
            }
            assert!(
                (a[0] - all[i]).abs() < 1e-12,
                "row {i}: {} vs {}",
                a[0],
                all[i]
            );
        }
    }

    #[test]
    fn linear_critic_without_hidden_layers() {
        let (obs, _) = data(256, 2, 26);
        let targets: Vec<f64> = obs.chunks(2).map(|s| 2.0 * s[0] - s[1] + 0.5).collect();
        let cfg = MlpCriticConfig {
            hidden: vec![],
            adam: AdamConfig::with_lr(0.05),
            epochs: 5,
            minibatches: 4,
            minibatch_size: None,
            init: CriticInit::Uniform,
        };
        let mut c = MlpCritic::<f64>::new(2, &cfg, &mut rng(27)).unwrap();
        let mut r = rng(28);
        for _ in 0..100 {
            c.fit(&obs, &targets, &mut r).unwrap();
        }
        let p = c.params();
        assert!(
            (p[0] - 2.0).abs() < 0.02 && (p[1] + 1.0).abs() < 0.02 && (p[2] - 0.5).abs() < 0.02,
            "{p:?}"
        );
    }

    #[test]
    fn flop_counts() {
        let c = MlpCritic::<f32>::new(11, &MlpCriticConfig::default(), &mut rng(0)).unwrap();
        let prod = 2.0 * (11.0 * 256.0 + 256.0 * 256.0 + 256.0);
        assert_eq!(c.flops_per_sample_forward(), prod + 256.0 + 256.0 + 1.0);
        assert_eq!(c.flops_per_sample_fit(), 3.0 * prod - 2.0 * 11.0 * 256.0);
    }

    /// Fits and values on pools of 1, 2 and 3 threads: the data-parallel passes split only
    /// output rows and columns, so weights, optimizer state, losses and values are
    /// bit-identical. Shapes: the paper's Hopper (minibatch 320; 20, the former config's; 56,
    /// the config's) and HalfCheetah (107) critics,
    /// uneven splits, thin first layers and an f64 critic.
    fn same_on_every_thread_count<T: CriticScalar>(
        d: usize,
        hidden: Vec<usize>,
        rows: usize,
        l: usize,
    ) {
        let (obs, targets) = data(rows, d, 3);
        let cfg = MlpCriticConfig {
            hidden,
            minibatches: l,
            ..MlpCriticConfig::default()
        };
        // `threads`, and whether the second fit is `fit_on_this_thread`.
        let run = |threads: usize, here: bool| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut c = MlpCritic::<T>::new(d, &cfg, &mut rng(4)).unwrap();
                let mut r = rng(5);
                let mut losses = Vec::new();
                losses.push(c.fit(&obs, &targets, &mut r).unwrap().loss);
                let second = if here {
                    c.fit_on_this_thread(&obs, &targets, &mut r)
                } else {
                    c.fit(&obs, &targets, &mut r)
                };
                losses.push(second.unwrap().loss);
                let mut v = vec![0.0; rows];
                c.values(&obs, &mut v).unwrap();
                (c, losses, v)
            })
        };
        let one = run(1, false);
        for (threads, here) in [(2, false), (3, false), (2, true)] {
            let other = run(threads, here);
            assert!(
                one.0 == other.0,
                "weights differ on {threads} threads ({here})"
            );
            assert_eq!(
                one.1, other.1,
                "losses differ on {threads} threads ({here})"
            );
            assert_eq!(
                one.2, other.2,
                "values differ on {threads} threads ({here})"
            );
        }
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        same_on_every_thread_count::<f32>(11, vec![256, 256], 1280, 4);
        same_on_every_thread_count::<f32>(11, vec![256, 256], 1275, 64);
        // Hopper's 20 minibatches of an iteration's 1104 rows (on average): 56 rows, split
        // over the pool since the twenty-eighth session.
        same_on_every_thread_count::<f32>(11, vec![256, 256], 1104, 20);
        same_on_every_thread_count::<f32>(17, vec![256, 256], 1279, 12);
        same_on_every_thread_count::<f32>(3, vec![40, 9], 333, 5);
        same_on_every_thread_count::<f32>(105, vec![64, 70, 33], 700, 3);
        same_on_every_thread_count::<f64>(11, vec![64, 64], 500, 4);
    }

    /// The two-phase step on several threads ([`MlpCritic::minibatch_step_parts`]) with
    /// three hidden layers kept transposed (one whose columns are too few to split, so one
    /// part takes it whole), a thin first layer and a 3-row remainder minibatch (the one-thread
    /// step): the same weights, optimizer state, losses and values as on one thread.
    #[test]
    fn two_phase_step_equals_one_thread() {
        for (d, hidden, rows, size) in [
            (7, vec![48, 24, 40], 203, 50),
            (11, vec![256, 256], 1283, 64),
            (4, vec![33, 70], 400, 48),
            // `Wᵀ` copies at a HalfCheetah-like 107-row batch (beyond the old bar of 64) ...
            (17, vec![256, 256], 1284, 107),
            // ... and none at 320 rows (wider than the fused kernel's 256).
            (11, vec![256, 256], 1280, 320),
        ] {
            let (obs, targets) = data(rows, d, 41);
            let cfg = MlpCriticConfig {
                hidden,
                minibatch_size: Some(size),
                ..MlpCriticConfig::default()
            };
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut c = MlpCritic::<f32>::new(d, &cfg, &mut rng(42)).unwrap();
                    let mut r = rng(43);
                    let losses: Vec<f64> = (0..3)
                        .map(|_| c.fit(&obs, &targets, &mut r).unwrap().loss)
                        .collect();
                    let mut v = vec![0.0; rows];
                    c.values(&obs, &mut v).unwrap();
                    (c, losses, v)
                })
            };
            let one = run(1);
            for threads in [2, 3, 4] {
                let other = run(threads);
                assert!(
                    one.0 == other.0,
                    "weights differ on {threads} threads, d {d}"
                );
                assert_eq!(one.1, other.1, "losses differ on {threads} threads, d {d}");
                assert_eq!(one.2, other.2, "values differ on {threads} threads, d {d}");
            }
        }
    }

    /// A critic that diverges inside the two-phase step is reported as on one thread.
    #[test]
    fn two_phase_step_reports_divergence() {
        let (obs, mut targets) = data(256, 11, 44);
        targets[3] = 1e30;
        let cfg = MlpCriticConfig {
            minibatch_size: Some(64),
            adam: AdamConfig {
                lr: 1e30,
                ..AdamConfig::default()
            },
            ..MlpCriticConfig::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut c = MlpCritic::<f32>::new(11, &cfg, &mut rng(45)).unwrap();
                let mut r = rng(46);
                (0..4)
                    .map(|_| c.fit(&obs, &targets, &mut r).map(|f| f.loss))
                    .collect::<Vec<_>>()
            })
        };
        let one = format!("{:?}", run(1));
        assert!(one.contains("NonFinite"), "{one}");
        assert_eq!(one, format!("{:?}", run(2)));
    }

    #[test]
    fn a_value_does_not_depend_on_its_batch() {
        // 2 · 512 + 5 rows: the 5-row remainder joins the last chunk instead of taking the
        // thin-product loop, so one call equals calls on pieces (each over SMALL_DIM rows).
        let rows = 2 * VALUES_CHUNK + SMALL_DIM;
        let (obs, _) = data(rows, 11, 26);
        let mut c = MlpCritic::<f32>::new(11, &MlpCriticConfig::default(), &mut rng(27)).unwrap();
        let mut all = vec![0.0; rows];
        c.values(&obs, &mut all).unwrap();
        let mut start = 0;
        for len in [300, 6, 300, rows - 606] {
            let mut part = vec![0.0; len];
            c.values(&obs[11 * start..11 * (start + len)], &mut part)
                .unwrap();
            assert_eq!(
                part,
                all[start..start + len],
                "rows {start}..{}",
                start + len
            );
            start += len;
        }
        // Fewer than SMALL_DIM + 1 rows (a rank's few rows under MPI): padded, so the same
        // values as within the whole batch, for every layer width and both scalars.
        for (d, hidden) in [(11, vec![64, 64]), (3, vec![40, 9]), (2, vec![8])] {
            let (obs, _) = data(40, d, 31);
            let mut c = MlpCritic::<f32>::new(
                d,
                &MlpCriticConfig {
                    hidden: hidden.clone(),
                    ..Default::default()
                },
                &mut rng(32),
            )
            .unwrap();
            let mut c64 = MlpCritic::<f64>::new(
                d,
                &MlpCriticConfig {
                    hidden,
                    ..Default::default()
                },
                &mut rng(33),
            )
            .unwrap();
            let (mut all, mut all64) = (vec![0.0; 40], vec![0.0; 40]);
            c.values(&obs, &mut all).unwrap();
            c64.values(&obs, &mut all64).unwrap();
            for start in [0, 7] {
                for len in 1..=SMALL_DIM {
                    let piece = &obs[d * start..d * (start + len)];
                    let (mut part, mut part64) = (vec![0.0; len], vec![0.0; len]);
                    c.values(piece, &mut part).unwrap();
                    c64.values(piece, &mut part64).unwrap();
                    assert_eq!(
                        part,
                        all[start..start + len],
                        "f32, d {d}, rows {start}+{len}"
                    );
                    assert_eq!(
                        part64,
                        all64[start..start + len],
                        "f64, d {d}, rows {start}+{len}"
                    );
                }
            }
        }
    }

    /// Of several failing parts, `par_blocks` reports the first one's error on any pool, as
    /// it does on one thread (with `try_for_each` it was whichever failed first in time).
    #[test]
    fn par_blocks_reports_the_first_failing_part() {
        for threads in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for _ in 0..50 {
                let mut out = vec![0.0f32; 8 * 3];
                let e = pool.install(|| {
                    par_blocks(&mut out, 3, 1, |first, part| {
                        part.fill(1.0);
                        if first >= 5 {
                            Err(scratch_error(first, part.len()))
                        } else {
                            Ok(())
                        }
                    })
                });
                assert_eq!(
                    e.err().unwrap().to_string(),
                    scratch_error(5, 3).to_string()
                );
                // Every part ran, the failing ones too.
                assert!(out.iter().all(|&x| x == 1.0), "{threads} threads");
            }
        }
    }
}
