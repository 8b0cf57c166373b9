//! [`Linear`]: a dense matrix policy `a = W s (+ b)`.

use crate::error::Result;
use crate::util::{check_act, check_dim, copy_params_in, copy_params_out, dense};
use serde::{Deserialize, Serialize};
use zoac_core::{Parameterized, Policy};

/// Options of a [`Linear`] policy.
///
/// | name | default | purpose |
/// |---|---|---|
/// | `bias` | `false` | add a bias vector `b` (off, so the counts match the paper's Table 5) |
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearConfig {
    /// Adds a bias vector of `act_dim` parameters.
    pub bias: bool,
}

/// A dense linear policy `a = W s (+ b)`, the "matrix" policy of the paper (ARS, ZOAC linear).
///
/// Parameters: `W` row-major (`act_dim × obs_dim`, row `i` gives action `i`), then `b` when
/// `bias` is on: `act_dim · obs_dim (+ act_dim)` in all. Initialised to zero, as in the
/// authors' code. The output is not clipped: the task clips to its action space.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    obs_dim: usize,
    act_dim: usize,
    bias: bool,
    /// `W` then `b`.
    theta: Vec<f64>,
}

impl Linear {
    /// A zero-initialised linear policy.
    ///
    /// # Errors
    /// A zero dimension.
    pub fn new(obs_dim: usize, act_dim: usize, config: &LinearConfig) -> Result<Self> {
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        let d = crate::util::checked_count(
            "obs_dim × act_dim",
            obs_dim,
            act_dim,
            if config.bias { act_dim } else { 0 },
        )?;
        Ok(Linear {
            obs_dim,
            act_dim,
            bias: config.bias,
            theta: vec![0.0; d],
        })
    }

    /// Number of parameters for these sizes: `act·obs (+ act)`.
    pub fn count(obs_dim: usize, act_dim: usize, config: &LinearConfig) -> usize {
        act_dim
            .saturating_mul(obs_dim)
            .saturating_add(if config.bias { act_dim } else { 0 })
    }

    /// The matrix `W`, row-major `act_dim × obs_dim`.
    pub fn weights(&self) -> &[f64] {
        self.theta.get(..self.act_dim * self.obs_dim).unwrap_or(&[])
    }
}

impl Parameterized for Linear {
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

impl Policy for Linear {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.obs_dim, self.act_dim, obs, action)?;
        let (w, b) = self.theta.split_at(self.act_dim * self.obs_dim);
        dense(w, self.bias.then_some(b), obs, action);
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn act_is_matrix_vector_product() {
        let mut p = Linear::new(3, 2, &LinearConfig { bias: true }).unwrap();
        assert_eq!(p.num_params(), 8);
        p.set_params(&[1.0, 2.0, 3.0, -1.0, 0.5, 0.0, 10.0, -20.0])
            .unwrap();
        let mut a = [0.0; 2];
        p.act(&[1.0, -1.0, 2.0], &mut a).unwrap();
        // [1 - 2 + 6 + 10, -1 - 0.5 + 0 - 20]
        assert_eq!(a, [15.0, -21.5]);
        let mut p = Linear::new(3, 2, &LinearConfig::default()).unwrap();
        assert_eq!(p.num_params(), 6);
        p.act(&[1.0, 2.0, 3.0], &mut a).unwrap();
        assert_eq!(a, [0.0, 0.0], "zero init");
    }

    #[test]
    fn refuses_bad_input() {
        let mut p = Linear::new(3, 2, &LinearConfig::default()).unwrap();
        assert!(p.set_params(&[0.0; 5]).is_err());
        assert!(p.set_params(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]).is_err());
        assert!(
            p.set_params(&[0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0])
                .is_err()
        );
        let mut a = [0.0; 2];
        assert!(p.act(&[1.0; 2], &mut a).is_err());
        assert!(p.act(&[1.0; 3], &mut [0.0; 3]).is_err());
        assert!(Linear::new(0, 2, &LinearConfig::default()).is_err());
    }
}
