//! [`Mlp`]: a tanh multilayer perceptron with an output scaled to the action bounds.

use crate::error::{PolicyError, Result};
use crate::net::Net;
use crate::util::{check_act, copy_params_in, copy_params_out};
use rand::Rng;
use serde::{Deserialize, Serialize};
use zoac_core::{BoxSpace, Parameterized, Policy};

/// Options of an [`Mlp`] (and the network part of a
/// [`QuantizedMlpConfig`](crate::QuantizedMlpConfig)).
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `hidden` | `[64, 64]` | hidden layer sizes | each ≥ 1; may be empty |
/// | `layer_norm` | `true` | LayerNorm without affine parameters before each hidden tanh (the paper's ZOAC neural actor) | |
/// | `hidden_gain` | `1.0` | orthogonal-init gain of the hidden layers | finite, ≥ 0 |
/// | `output_gain` | `0.01` | orthogonal-init gain of the last layer (small, so the first actions are near the middle of the bounds) | finite, ≥ 0 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MlpConfig {
    /// Hidden layer sizes.
    pub hidden: Vec<usize>,
    /// LayerNorm (no affine parameters) on each hidden pre-activation.
    pub layer_norm: bool,
    /// Orthogonal-init gain of the hidden layers.
    pub hidden_gain: f64,
    /// Orthogonal-init gain of the output layer.
    pub output_gain: f64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        MlpConfig {
            hidden: vec![64, 64],
            layer_norm: true,
            hidden_gain: 1.0,
            output_gain: 0.01,
        }
    }
}

impl MlpConfig {
    /// Checks the gains (sizes are checked with the dimensions when the network is built).
    ///
    /// # Errors
    /// A negative or non-finite gain.
    pub fn validate(&self) -> Result<()> {
        for (field, g) in [
            ("hidden_gain", self.hidden_gain),
            ("output_gain", self.output_gain),
        ] {
            if !(g.is_finite() && g >= 0.0) {
                return Err(PolicyError::invalid(field, g, "must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// A multilayer perceptron `obs → hidden… → act` (the paper's neural actor):
///
/// ```text
/// x₀ = s;  x_{l+1} = tanh(LN(W_l x_l + b_l))   (LN only when `layer_norm`)
/// a = mid + half · tanh(W_L x_L + b_L),   mid = (high + low)/2, half = (high − low)/2
/// ```
///
/// so the action lies in the (finite) action bounds given at construction; for the symmetric
/// bounds of the MuJoCo tasks it is `tanh(·) × max action`. LayerNorm has no affine parameters:
/// `(z − mean z) / sqrt(var z + 1e−5)`.
///
/// **Parameters**: layer by layer, `W_l` row-major (`out × in`) then `b_l`; every layer has a
/// bias, so `d = Σ_l (in_l · out_l + out_l)`. For Hopper (11 → 64 → 64 → 3) that is
/// `704 + 64 + 4096 + 64 + 192 + 3 = 5123` (Table 5 of the paper).
///
/// **Initialisation**: each `W_l` is a random (semi-)orthogonal matrix (Gaussian vectors
/// orthonormalized, as PyTorch's `orthogonal_`) times `hidden_gain`, the last one times
/// `output_gain` (0.01 by default, as in the authors' code), and biases are zero. The
/// randomness comes from the caller's RNG, so a seeded
/// [`ZRng`](zoac_core::seed::ZRng) (e.g. `rng_for(seed, Stream::PolicyInit, 0, 0, 0)`) gives
/// the same network every time.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    net: Net,
    theta: Vec<f64>,
}

impl Mlp {
    /// A freshly initialised network.
    ///
    /// # Errors
    /// A zero dimension or hidden size, bounds that are not finite or not `act_dim` long or
    /// have `low > high`, or a bad gain.
    pub fn new<R: Rng + ?Sized>(
        obs_dim: usize,
        act_dim: usize,
        bounds: &BoxSpace,
        config: &MlpConfig,
        rng: &mut R,
    ) -> Result<Self> {
        config.validate()?;
        let net = Net::new(obs_dim, act_dim, &config.hidden, config.layer_norm, bounds)?;
        let mut theta = vec![0.0; net.num_params];
        net.init(&mut theta, config.hidden_gain, config.output_gain, rng);
        Ok(Mlp { net, theta })
    }

    /// Number of parameters of a network with these sizes (all layers with biases).
    pub fn count(obs_dim: usize, act_dim: usize, hidden: &[usize]) -> usize {
        Net::count(obs_dim, act_dim, hidden)
    }
}

impl Parameterized for Mlp {
    fn num_params(&self) -> usize {
        self.theta.len()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac_core::Result<()> {
        copy_params_out(&self.theta, out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac_core::Result<()> {
        copy_params_in(&mut self.theta, params)
    }
}

impl Policy for Mlp {
    fn obs_dim(&self) -> usize {
        self.net.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.net.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.net.obs_dim, self.net.act_dim, obs, action)?;
        self.net.forward(&self.theta, obs, action);
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use zoac_core::seed::ZRng;

    fn cfg(hidden: Vec<usize>, layer_norm: bool) -> MlpConfig {
        MlpConfig {
            hidden,
            layer_norm,
            ..MlpConfig::default()
        }
    }

    #[test]
    fn forward_matches_hand_computation() {
        let mut rng = ZRng::seed_from_u64(1);
        let bounds = BoxSpace {
            low: vec![-2.0],
            high: vec![4.0],
        };
        // 2 → 2 → 1: W0 = [[1, 0], [0.5, -1]], b0 = [0.1, 0], W1 = [[2, -1]], b1 = [0.3].
        let mut p = Mlp::new(2, 1, &bounds, &cfg(vec![2], false), &mut rng).unwrap();
        assert_eq!(p.num_params(), 2 * 2 + 2 + 2 + 1);
        p.set_params(&[1.0, 0.0, 0.5, -1.0, 0.1, 0.0, 2.0, -1.0, 0.3])
            .unwrap();
        let s = [0.4, 0.2];
        let h0 = (0.4f64 + 0.1).tanh();
        let h1 = (0.2f64 - 0.2).tanh();
        let want = 1.0 + 3.0 * (2.0 * h0 - h1 + 0.3).tanh();
        let mut a = [0.0];
        p.act(&s, &mut a).unwrap();
        assert!((a[0] - want).abs() < 1e-12, "{} vs {want}", a[0]);

        // With LayerNorm: a 2-vector [u, v] normalizes to ±1/sqrt(1 + 4ε/(u−v)²).
        let mut q = Mlp::new(2, 1, &bounds, &cfg(vec![2], true), &mut rng).unwrap();
        q.set_params(&p.params()).unwrap();
        let (z0, z1) = (0.5f64, 0.0f64);
        let m = 0.5 * (z0 + z1);
        let var = ((z0 - m).powi(2) + (z1 - m).powi(2)) / 2.0;
        let n0 = ((z0 - m) / (var + 1e-5).sqrt()).tanh();
        let n1 = ((z1 - m) / (var + 1e-5).sqrt()).tanh();
        let want = 1.0 + 3.0 * (2.0 * n0 - n1 + 0.3).tanh();
        q.act(&s, &mut a).unwrap();
        assert!((a[0] - want).abs() < 1e-12);
    }

    #[test]
    fn output_within_bounds_and_small_at_init() {
        let mut rng = ZRng::seed_from_u64(2);
        let bounds = BoxSpace::uniform(3, -1.0, 1.0);
        let mut p = Mlp::new(11, 3, &bounds, &MlpConfig::default(), &mut rng).unwrap();
        let mut a = [0.0; 3];
        p.act(&[1.0; 11], &mut a).unwrap();
        // The last layer has gain 0.01 and inputs in [-1, 1]: |a| <= 0.01 · sqrt(64).
        assert!(a.iter().all(|x| x.abs() <= 0.08 + 1e-12), "{a:?}");
        assert!(a.iter().any(|x| *x != 0.0));
        let big = vec![1e6; p.num_params()];
        p.set_params(&big).unwrap();
        p.act(&[1.0; 11], &mut a).unwrap();
        assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
    }

    #[test]
    fn init_is_seeded_by_the_caller() {
        let bounds = BoxSpace::uniform(2, -1.0, 1.0);
        let c = cfg(vec![8, 8], true);
        let a = Mlp::new(4, 2, &bounds, &c, &mut ZRng::seed_from_u64(9)).unwrap();
        let b = Mlp::new(4, 2, &bounds, &c, &mut ZRng::seed_from_u64(9)).unwrap();
        let d = Mlp::new(4, 2, &bounds, &c, &mut ZRng::seed_from_u64(10)).unwrap();
        assert_eq!(a.params(), b.params());
        assert_ne!(a.params(), d.params());
    }

    #[test]
    fn refuses_bad_config() {
        let mut rng = ZRng::seed_from_u64(0);
        let b = BoxSpace::uniform(1, -1.0, 1.0);
        assert!(Mlp::new(2, 1, &b, &cfg(vec![0], false), &mut rng).is_err());
        let inf = BoxSpace::uniform(1, f64::NEG_INFINITY, f64::INFINITY);
        assert!(Mlp::new(2, 1, &inf, &cfg(vec![4], false), &mut rng).is_err());
        // Finite bounds whose width overflows would scale the output by ∞.
        let wide = BoxSpace::uniform(1, -f64::MAX, f64::MAX);
        assert!(Mlp::new(2, 1, &wide, &cfg(vec![4], false), &mut rng).is_err());
        assert!(Mlp::new(2, 2, &b, &cfg(vec![4], false), &mut rng).is_err());
        let bad_gain = MlpConfig {
            output_gain: f64::NAN,
            ..MlpConfig::default()
        };
        assert!(Mlp::new(2, 1, &b, &bad_gain, &mut rng).is_err());
    }
}
