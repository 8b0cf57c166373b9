//! The feed-forward network shared by [`Mlp`](crate::Mlp) and
//! [`QuantizedMlp`](crate::QuantizedMlp): layout, initialisation and the forward pass.

use crate::error::{PolicyError, Result};
use crate::util::{check_bounds, check_dim, dense, layer_norm, orthogonal_init};
use rand::Rng;
use zoac_core::BoxSpace;

/// One dense layer's place in the flat parameter vector: `W` (row-major `out × inp`) at `w_off`,
/// then `b` (`out`) right after it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LayerShape {
    pub(crate) inp: usize,
    pub(crate) out: usize,
    pub(crate) w_off: usize,
}

impl LayerShape {
    /// Range of `W` in the flat vector.
    pub(crate) fn w_range(&self) -> std::ops::Range<usize> {
        self.w_off..self.w_off + self.inp * self.out
    }
    /// Range of `b` in the flat vector.
    pub(crate) fn b_range(&self) -> std::ops::Range<usize> {
        let s = self.w_off + self.inp * self.out;
        s..s + self.out
    }
}

/// Layout, scaling and scratch of a tanh MLP with a tanh output scaled to the action box.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Net {
    pub(crate) obs_dim: usize,
    pub(crate) act_dim: usize,
    pub(crate) layers: Vec<LayerShape>,
    pub(crate) num_params: usize,
    pub(crate) layer_norm: bool,
    /// `(high + low) / 2` per action.
    mid: Vec<f64>,
    /// `(high − low) / 2` per action.
    half: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
}

impl Net {
    /// Number of parameters of a network `obs → hidden… → act` with biases.
    pub(crate) fn count(obs_dim: usize, act_dim: usize, hidden: &[usize]) -> usize {
        let mut prev = obs_dim;
        let mut total = 0;
        for &h in hidden.iter().chain(std::iter::once(&act_dim)) {
            total = prev
                .saturating_mul(h)
                .saturating_add(h)
                .saturating_add(total);
            prev = h;
        }
        total
    }

    /// Checks the sizes and bounds and lays the network out.
    pub(crate) fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        layer_norm: bool,
        bounds: &BoxSpace,
    ) -> Result<Self> {
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        if let Some(h) = hidden.iter().find(|&&h| h == 0) {
            return Err(PolicyError::invalid(
                "hidden",
                h,
                "hidden sizes must be at least 1",
            ));
        }
        check_bounds(bounds, act_dim, true)?;
        let mut layers = Vec::with_capacity(hidden.len() + 1);
        let mut prev = obs_dim;
        let mut off = 0;
        for &h in hidden.iter().chain(std::iter::once(&act_dim)) {
            layers.push(LayerShape {
                inp: prev,
                out: h,
                w_off: off,
            });
            let layer = crate::util::checked_count("hidden", prev, h, h)?;
            off = off
                .checked_add(layer)
                .filter(|&n| n <= crate::MAX_PARAMS)
                .ok_or_else(|| {
                    PolicyError::invalid("hidden", h, "too many parameters (max 2^30)")
                })?;
            prev = h;
        }
        let width = hidden.iter().copied().max().unwrap_or(0).max(act_dim);
        Ok(Net {
            obs_dim,
            act_dim,
            layers,
            num_params: off,
            layer_norm,
            mid: bounds
                .low
                .iter()
                .zip(&bounds.high)
                // Halves first: `h + l` overflows for bounds near f64::MAX, which are finite.
                .map(|(l, h)| 0.5 * h + 0.5 * l)
                .collect(),
            half: bounds
                .low
                .iter()
                .zip(&bounds.high)
                .map(|(l, h)| 0.5 * (h - l))
                .collect(),
            s1: vec![0.0; width],
            s2: vec![0.0; width],
        })
    }

    /// Orthogonal weights (`hidden_gain` for hidden layers, `output_gain` for the last),
    /// zero biases.
    pub(crate) fn init<R: Rng + ?Sized>(
        &self,
        theta: &mut [f64],
        hidden_gain: f64,
        output_gain: f64,
        rng: &mut R,
    ) {
        theta.iter_mut().for_each(|x| *x = 0.0);
        let last = self.layers.len().saturating_sub(1);
        for (l, shape) in self.layers.iter().enumerate() {
            let gain = if l == last { output_gain } else { hidden_gain };
            if let Some(w) = theta.get_mut(shape.w_range()) {
                orthogonal_init(w, shape.out, shape.inp, gain, rng);
            }
        }
    }

    /// The forward pass with weights `theta` (length `num_params`, checked by the caller).
    /// Lengths of `obs` and `action` are checked by the caller too. Does not allocate.
    #[inline]
    pub(crate) fn forward(&mut self, theta: &[f64], obs: &[f64], action: &mut [f64]) {
        let last = self.layers.len().saturating_sub(1);
        let mut cur_len = self.obs_dim;
        for (l, shape) in self.layers.iter().enumerate() {
            let w = theta.get(shape.w_range()).unwrap_or(&[]);
            let b = theta.get(shape.b_range());
            let input: &[f64] = if l == 0 {
                obs
            } else {
                self.s1.get(..cur_len).unwrap_or(&[])
            };
            if l == last {
                dense(w, b, input, action);
                for ((a, m), h) in action.iter_mut().zip(&self.mid).zip(&self.half) {
                    *a = m + h * a.tanh();
                }
            } else {
                let out = self.s2.get_mut(..shape.out).unwrap_or(&mut []);
                dense(w, b, input, out);
                if self.layer_norm {
                    layer_norm(out);
                }
                out.iter_mut().for_each(|x| *x = x.tanh());
                std::mem::swap(&mut self.s1, &mut self.s2);
                cur_len = shape.out;
            }
        }
    }
}
