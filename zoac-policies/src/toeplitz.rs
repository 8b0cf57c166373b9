//! [`Toeplitz`]: a Toeplitz matrix policy, one parameter per diagonal.

use crate::error::{PolicyError, Result};
use crate::util::{check_act, check_dim, copy_params_in, copy_params_out};
use serde::{Deserialize, Serialize};
use zoac_core::{Parameterized, Policy};

/// Options of a [`Toeplitz`] policy (none yet; kept so the spec has room to grow).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ToeplitzConfig {}

/// A Toeplitz matrix policy `a = T s`, `T ∈ R^{m×n}` with `T[i][j]` depending only on `j − i`
/// (paper, Appendix A.6; Choromanski et al. 2018): `m + n − 1` parameters for `m` actions and
/// `n` observations.
///
/// Parameter `k` (0-based) is the diagonal `j − i = k − (m − 1)`: the first parameter is the
/// bottom-left corner `T[m−1][0]`, parameter `m − 1` the main diagonal, the last the top-right
/// corner `T[0][n−1]`. Initialised to zero; the output is not clipped.
#[derive(Clone, Debug, PartialEq)]
pub struct Toeplitz {
    obs_dim: usize,
    act_dim: usize,
    theta: Vec<f64>,
}

impl Toeplitz {
    /// A zero-initialised Toeplitz policy.
    ///
    /// # Errors
    /// A zero dimension.
    pub fn new(obs_dim: usize, act_dim: usize, _config: &ToeplitzConfig) -> Result<Self> {
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        let d = Self::count(obs_dim, act_dim);
        if d > crate::MAX_PARAMS {
            return Err(PolicyError::invalid(
                "obs_dim",
                format!("{obs_dim} + {act_dim}"),
                "too many parameters (max 2^30)",
            ));
        }
        Ok(Toeplitz {
            obs_dim,
            act_dim,
            theta: vec![0.0; d],
        })
    }

    /// Number of parameters for these sizes: `act + obs − 1` (saturating; 0 when both are 0).
    pub fn count(obs_dim: usize, act_dim: usize) -> usize {
        obs_dim.saturating_add(act_dim).saturating_sub(1)
    }

    /// The entry `T[i][j]` of the matrix (`None` out of range).
    pub fn entry(&self, i: usize, j: usize) -> Option<f64> {
        if i >= self.act_dim || j >= self.obs_dim {
            return None;
        }
        self.theta.get(j + self.act_dim - 1 - i).copied()
    }
}

impl Parameterized for Toeplitz {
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

impl Policy for Toeplitz {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.obs_dim, self.act_dim, obs, action)?;
        let m = self.act_dim;
        for (i, a) in action.iter_mut().enumerate() {
            // Row i uses θ[m−1−i .. m−1−i+n].
            let start = m - 1 - i;
            let row = self.theta.get(start..start + self.obs_dim).unwrap_or(&[]);
            *a = row.iter().zip(obs).map(|(t, s)| t * s).sum();
        }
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
    fn sizes_that_overflow_are_refused() {
        assert_eq!(Toeplitz::count(usize::MAX, 2), usize::MAX - 1);
        assert!(Toeplitz::new(usize::MAX, 2, &ToeplitzConfig {}).is_err());
        assert!(Toeplitz::new(1 << 31, 1, &ToeplitzConfig {}).is_err());
    }

    #[test]
    fn act_matches_explicit_matrix() {
        // m = 2 actions, n = 3 observations: θ = [t_-1, t_0, t_1, t_2].
        let mut p = Toeplitz::new(3, 2, &ToeplitzConfig {}).unwrap();
        assert_eq!(p.num_params(), 4);
        p.set_params(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        // T = [[t0, t1, t2], [t_-1, t0, t1]] = [[2, 3, 4], [1, 2, 3]]
        assert_eq!(p.entry(0, 0), Some(2.0));
        assert_eq!(p.entry(1, 0), Some(1.0));
        assert_eq!(p.entry(0, 2), Some(4.0));
        assert_eq!(p.entry(2, 0), None);
        let mut a = [0.0; 2];
        p.act(&[1.0, -1.0, 0.5], &mut a).unwrap();
        assert_eq!(a, [2.0 - 3.0 + 2.0, 1.0 - 2.0 + 1.5]);
    }

    #[test]
    fn more_actions_than_observations() {
        // m = 3, n = 1: T = [[t0], [t_-1], [t_-2]] with θ = [t_-2, t_-1, t0].
        let mut p = Toeplitz::new(1, 3, &ToeplitzConfig {}).unwrap();
        p.set_params(&[5.0, 6.0, 7.0]).unwrap();
        let mut a = [0.0; 3];
        p.act(&[2.0], &mut a).unwrap();
        assert_eq!(a, [14.0, 12.0, 10.0]);
    }
}
