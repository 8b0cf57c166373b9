//! [`QuantizedMlp`]: an MLP whose forward pass uses k-bit symmetric quantized weights.

use crate::error::{PolicyError, Result};
use crate::mlp::MlpConfig;
use crate::net::Net;
use crate::util::{check_act, copy_params_out};
use rand::Rng;
use serde::{Deserialize, Serialize};
use zoac_core::{BoxSpace, Parameterized, Policy};

/// Options of a [`QuantizedMlp`]: the network's (as [`MlpConfig`]) and the bit width.
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `hidden` | `[64, 64]` | hidden layer sizes | each ≥ 1 |
/// | `layer_norm` | `true` | LayerNorm without affine parameters on hidden layers | |
/// | `hidden_gain` | `1.0` | orthogonal-init gain, hidden layers | finite, ≥ 0 |
/// | `output_gain` | `0.01` | orthogonal-init gain, last layer | finite, ≥ 0 |
/// | `bits` | `4` | bits per weight, sign included; 2 is ternary | 2..=8 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuantizedMlpConfig {
    /// Hidden layer sizes.
    pub hidden: Vec<usize>,
    /// LayerNorm (no affine parameters) on each hidden pre-activation.
    pub layer_norm: bool,
    /// Orthogonal-init gain of the hidden layers.
    pub hidden_gain: f64,
    /// Orthogonal-init gain of the output layer.
    pub output_gain: f64,
    /// Bits per weight (2 = ternary, …, 8).
    pub bits: u8,
}

impl Default for QuantizedMlpConfig {
    fn default() -> Self {
        let m = MlpConfig::default();
        QuantizedMlpConfig {
            hidden: m.hidden,
            layer_norm: m.layer_norm,
            hidden_gain: m.hidden_gain,
            output_gain: m.output_gain,
            bits: 4,
        }
    }
}

impl QuantizedMlpConfig {
    /// The network part.
    pub fn net(&self) -> MlpConfig {
        MlpConfig {
            hidden: self.hidden.clone(),
            layer_norm: self.layer_norm,
            hidden_gain: self.hidden_gain,
            output_gain: self.output_gain,
        }
    }

    /// Checks the bit width and the gains.
    ///
    /// # Errors
    /// `bits` outside 2..=8, or a bad gain.
    pub fn validate(&self) -> Result<()> {
        check_bits(self.bits)?;
        self.net().validate()
    }
}

/// Checks a bit width for [`quantize_symmetric`]: 2..=8.
fn check_bits(bits: u8) -> Result<()> {
    if (2..=8).contains(&bits) {
        Ok(())
    } else {
        Err(PolicyError::invalid("bits", bits, "must be in 2..=8"))
    }
}

/// Quantizes `w` into `out` with `bits`-bit symmetric levels and one scale for the whole
/// slice: `q = s · clamp(round(w / s), −Q, Q)`, `Q = 2^(bits−1) − 1`, `s = max|w| / Q`
/// (all zero when `w` is). With `bits = 2`, `Q = 1`: the ternary values `{−s, 0, s}`.
///
/// # Errors
/// [`PolicyError::InvalidConfig`] for `bits` outside 2..=8, [`PolicyError::LengthMismatch`]
/// when `out` is not as long as `w`.
pub fn quantize_symmetric(w: &[f64], bits: u8, out: &mut [f64]) -> Result<()> {
    check_bits(bits)?;
    crate::error::check_len("quantized output", w.len(), out.len())?;
    let q = f64::from((1u32 << (bits - 1)) - 1);
    let max = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !max.is_finite() || max <= 0.0 {
        out.iter_mut().for_each(|o| *o = 0.0);
        return Ok(());
    }
    let s = max / q;
    if s.is_nan() || s <= 0.0 {
        // A subnormal max|w| whose step rounds to 0: every level is 0 (and 0/0 would be NaN).
        out.iter_mut().for_each(|o| *o = 0.0);
        return Ok(());
    }
    for (o, x) in out.iter_mut().zip(w) {
        *o = s * (x / s).round().clamp(-q, q);
    }
    Ok(())
}

/// An MLP (same architecture, parameter layout and initialisation as [`Mlp`](crate::Mlp))
/// whose forward pass uses **only** low-precision weights: every weight matrix and every bias
/// vector is quantized per layer to `bits`-bit symmetric levels ([`quantize_symmetric`], one
/// scale per tensor). The action is piecewise constant in every parameter except the
/// largest-magnitude entry of each tensor, which sets that tensor's scale: the gradient is
/// zero for all the others, so backpropagation alone cannot train it (first-order training of
/// quantized networks needs a surrogate gradient, such as the straight-through estimator); a
/// zeroth-order actor needs none.
///
/// # Parameter semantics
///
/// As the [`Parameterized`] contract asks for constrained controllers: `set_params` accepts any
/// finite vector and keeps it as given, so [`params`](Parameterized::params) returns exactly
/// what was set (the "latent" full-precision weights the optimizer moves); the quantization is
/// applied when acting (computed once in `set_params`, not on every `act`).
/// [`quantized_params`](QuantizedMlp::quantized_params) shows the weights actually used.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantizedMlp {
    net: Net,
    bits: u8,
    theta: Vec<f64>,
    quantized: Vec<f64>,
}

impl QuantizedMlp {
    /// A freshly initialised quantized network.
    ///
    /// # Errors
    /// As [`Mlp::new`](crate::Mlp::new), and `bits` outside 2..=8.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        bounds: &BoxSpace,
        config: &QuantizedMlpConfig,
        rng: &mut R,
    ) -> Result<Self> {
        config.validate()?;
        let net = Net::new(obs_dim, act_dim, &config.hidden, config.layer_norm, bounds)?;
        let mut theta = vec![0.0; net.num_params];
        net.init(&mut theta, config.hidden_gain, config.output_gain, rng);
        let mut p = QuantizedMlp {
            net,
            bits: config.bits,
            quantized: vec![0.0; theta.len()],
            theta,
        };
        p.requantize()?;
        Ok(p)
    }

    /// Number of parameters (as the full-precision [`Mlp`](crate::Mlp)).
    pub fn count(obs_dim: usize, act_dim: usize, hidden: &[usize]) -> usize {
        Net::count(obs_dim, act_dim, hidden)
    }

    /// Bits per weight.
    pub fn bits(&self) -> u8 {
        self.bits
    }

    /// The quantized weights the forward pass uses (same layout as the parameters).
    pub fn quantized_params(&self) -> &[f64] {
        &self.quantized
    }

    fn requantize(&mut self) -> Result<()> {
        for shape in &self.net.layers {
            for r in [shape.w_range(), shape.b_range()] {
                if let (Some(src), Some(dst)) =
                    (self.theta.get(r.clone()), self.quantized.get_mut(r))
                {
                    quantize_symmetric(src, self.bits, dst)?;
                }
            }
        }
        Ok(())
    }
}

impl Parameterized for QuantizedMlp {
    fn num_params(&self) -> usize {
        self.theta.len()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac_core::Result<()> {
        copy_params_out(&self.theta, out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac_core::Result<()> {
        crate::util::copy_params_in(&mut self.theta, params)?;
        // Cannot fail: `bits` was checked at construction and the ranges fit the parameters.
        self.requantize()?;
        Ok(())
    }
}

impl Policy for QuantizedMlp {
    fn obs_dim(&self) -> usize {
        self.net.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.net.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.net.obs_dim, self.net.act_dim, obs, action)?;
        self.net.forward(&self.quantized, obs, action);
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Mlp;
    use rand::SeedableRng;
    use zoac_core::seed::ZRng;

    #[test]
    fn a_subnormal_scale_quantizes_to_zero_not_nan() {
        let w = [5e-324, 0.0, -5e-324];
        for bits in 2..=8 {
            let mut q = [1.0; 3];
            quantize_symmetric(&w, bits, &mut q).unwrap();
            // Either the exact levels (s = 5e-324 for bits = 2) or 0 where s rounds to 0.
            assert!(
                q.iter().all(|x| x.is_finite() && x.abs() <= 5e-324),
                "bits {bits}: {q:?}"
            );
            assert_eq!(q[1], 0.0);
        }
    }

    #[test]
    fn ternary_levels() {
        let w = [0.9, -0.2, 0.5, -1.2, 0.59, 0.61, 0.0];
        let mut q = [0.0; 7];
        quantize_symmetric(&w, 2, &mut q).unwrap();
        // s = 1.2; w/s rounds to 1, 0, 0, -1, 0, 1, 0.
        assert_eq!(q, [1.2, 0.0, 0.0, -1.2, 0.0, 1.2, 0.0]);
    }

    #[test]
    fn k_bit_levels() {
        for bits in 2..=8u8 {
            let levels = (1i32 << (bits - 1)) - 1;
            let w: Vec<f64> = (0..200).map(|i| ((i as f64) * 0.731).sin() * 3.0).collect();
            let mut q = vec![0.0; w.len()];
            quantize_symmetric(&w, bits, &mut q).unwrap();
            let max = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let s = max / f64::from(levels);
            let mut seen = std::collections::BTreeSet::new();
            for (x, y) in w.iter().zip(&q) {
                let k = y / s;
                assert!((k - k.round()).abs() < 1e-9, "bits {bits}: {y} not a level");
                assert!(k.round().abs() <= f64::from(levels));
                assert!((x - y).abs() <= s / 2.0 + 1e-12, "nearest level");
                seen.insert(k.round() as i32);
            }
            assert!(seen.len() <= (2 * levels + 1) as usize);
            assert!(seen.len() >= 3);
        }
        let mut q = [1.0; 3];
        quantize_symmetric(&[0.0; 3], 4, &mut q).unwrap();
        assert_eq!(q, [0.0; 3]);
        // Outside 2..=8 bits, or a wrong output length, is refused, not quietly clamped.
        for bits in [0, 1, 9, 16, 255] {
            let e = quantize_symmetric(&[1.0; 3], bits, &mut q).unwrap_err();
            assert!(e.to_string().contains("bits"), "{e}");
        }
        let e = quantize_symmetric(&[1.0; 3], 4, &mut [0.0; 2]).unwrap_err();
        assert!(matches!(e, PolicyError::LengthMismatch { .. }), "{e}");
        assert_eq!(q, [0.0; 3], "the refused calls wrote nothing");
    }

    #[test]
    fn forward_uses_quantized_weights_and_params_are_kept() {
        let mut rng = ZRng::seed_from_u64(4);
        let bounds = BoxSpace::uniform(2, -1.0, 1.0);
        let cfg = QuantizedMlpConfig {
            hidden: vec![8],
            bits: 3,
            ..QuantizedMlpConfig::default()
        };
        let mut q = QuantizedMlp::new(5, 2, &bounds, &cfg, &mut rng).unwrap();
        let theta: Vec<f64> = (0..q.num_params())
            .map(|i| (i as f64 * 0.37).cos())
            .collect();
        q.set_params(&theta).unwrap();
        assert_eq!(q.params(), theta, "params returns what was set");
        assert_ne!(q.quantized_params(), &theta[..]);
        // The same forward pass with the quantized weights in a full-precision MLP.
        let mut m = Mlp::new(5, 2, &bounds, &cfg.net(), &mut rng).unwrap();
        m.set_params(q.quantized_params()).unwrap();
        let s = [0.3, -0.1, 0.7, 1.5, -2.0];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        q.act(&s, &mut a).unwrap();
        m.act(&s, &mut b).unwrap();
        assert_eq!(a, b);
        // A small change of one latent weight that does not cross a level leaves the action.
        let mut t2 = theta.clone();
        t2[1] += 1e-9; // θ[1] = cos 0.37 ≈ 0.93 = 2.79 s: far from a rounding edge, not the max
        q.set_params(&t2).unwrap();
        let mut c = [0.0; 2];
        q.act(&s, &mut c).unwrap();
        assert_eq!(a, c);
    }

    #[test]
    fn refuses_bad_bits() {
        let mut rng = ZRng::seed_from_u64(0);
        let b = BoxSpace::uniform(1, -1.0, 1.0);
        for bits in [0, 1, 9] {
            let cfg = QuantizedMlpConfig {
                bits,
                ..QuantizedMlpConfig::default()
            };
            assert!(QuantizedMlp::new(2, 1, &b, &cfg, &mut rng).is_err());
        }
    }
}
