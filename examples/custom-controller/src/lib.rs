//! A controller zoac has never seen: **bang-bang with linear switching surfaces**.
//!
//! Each action channel `j` has a switching function `σ_j(s) = w_j · s + b_j`. The action is
//! the upper bound when `σ_j(s) > δ`, the lower bound when `σ_j(s) < −δ`, and the middle of
//! the bounds inside the dead band `|σ_j(s)| ≤ δ`. The action is a step function of the
//! parameters: it has no gradient, so a first-order method cannot train it; the zeroth-order
//! actor of ZOAC can. All it takes is the two zoac contracts, [`Parameterized`] and [`Policy`];
//! the switching functions reuse the library's [`Linear`] policy (with a bias) as a building
//! block.
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

use serde::{Deserialize, Serialize};
use zoac::core::error::check_len;
use zoac::core::{BoxSpace, Parameterized, Policy};
use zoac::policies::{Linear, LinearConfig};

/// Why a [`BangBang`] cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum BangBangError {
    /// A setting is out of range.
    #[error("invalid bang-bang setting `{field}` = {value}: {reason}")]
    Invalid {
        /// The setting.
        field: &'static str,
        /// Its value, formatted.
        value: String,
        /// What it must satisfy.
        reason: &'static str,
    },
}

/// Options of a [`BangBang`] controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BangBangConfig {
    /// Half-width `δ ≥ 0` of the dead band in which the action is the middle of the bounds.
    pub deadband: f64,
}

impl Default for BangBangConfig {
    fn default() -> Self {
        BangBangConfig { deadband: 0.1 }
    }
}

// ANCHOR: bangbang_struct
/// Bang-bang control with one linear switching surface per action.
///
/// Parameters: those of the [`Linear`] policy `σ = W s + b` that computes the switching
/// functions, i.e. `W` row-major (`act_dim × obs_dim`) then `b`: `act_dim · (obs_dim + 1)` in
/// all. They start at zero: every `σ_j` is 0, inside the dead band, so the first action is the
/// middle of the bounds ("do nothing" for symmetric bounds).
#[derive(Clone, Debug, PartialEq)]
pub struct BangBang {
    surfaces: Linear,
    low: Vec<f64>,
    high: Vec<f64>,
    deadband: f64,
    /// Scratch for `σ(s)`, so `act` does not allocate.
    sigma: Vec<f64>,
}
// ANCHOR_END: bangbang_struct

impl BangBang {
    /// A controller for `obs_dim` observations and the actions of `bounds` (finite).
    ///
    /// # Errors
    /// A zero size, infinite or NaN bounds, `low > high`, a negative or non-finite dead band.
    pub fn new(
        obs_dim: usize,
        bounds: &BoxSpace,
        config: &BangBangConfig,
    ) -> Result<Self, BangBangError> {
        let invalid = |field, value: String, reason| BangBangError::Invalid {
            field,
            value,
            reason,
        };
        let act_dim = bounds.dim();
        if obs_dim == 0 || act_dim == 0 || bounds.high.len() != act_dim {
            return Err(invalid(
                "sizes",
                format!("obs {obs_dim}, bounds {bounds:?}"),
                "need ≥ 1 observation and matching bounds",
            ));
        }
        if let Some((l, h)) = bounds
            .low
            .iter()
            .zip(&bounds.high)
            .find(|(l, h)| !(l.is_finite() && h.is_finite() && l <= h))
        {
            return Err(invalid(
                "bounds",
                format!("[{l}, {h}]"),
                "must be finite with low <= high",
            ));
        }
        if !(config.deadband.is_finite() && config.deadband >= 0.0) {
            return Err(invalid(
                "deadband",
                config.deadband.to_string(),
                "must be finite and >= 0",
            ));
        }
        let surfaces = Linear::new(obs_dim, act_dim, &LinearConfig { bias: true })
            .map_err(|e| invalid("sizes", e.to_string(), "rejected by the linear surfaces"))?;
        Ok(BangBang {
            surfaces,
            low: bounds.low.clone(),
            high: bounds.high.clone(),
            deadband: config.deadband,
            sigma: vec![0.0; act_dim],
        })
    }
}

// ANCHOR: bangbang_parameterized
impl Parameterized for BangBang {
    fn num_params(&self) -> usize {
        self.surfaces.num_params()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac::core::Result<()> {
        self.surfaces.params_into(out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac::core::Result<()> {
        self.surfaces.set_params(params)
    }
}
// ANCHOR_END: bangbang_parameterized

// ANCHOR: bangbang_policy
impl Policy for BangBang {
    fn obs_dim(&self) -> usize {
        self.surfaces.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.surfaces.act_dim()
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac::core::Result<()> {
        check_len("action", self.sigma.len(), action.len())?;
        self.surfaces.act(obs, &mut self.sigma)?; // checks the observation length
        for (((a, &sigma), &lo), &hi) in action
            .iter_mut()
            .zip(&self.sigma)
            .zip(&self.low)
            .zip(&self.high)
        {
            *a = if sigma > self.deadband {
                hi
            } else if sigma < -self.deadband {
                lo
            } else {
                0.5 * lo + 0.5 * hi
            };
        }
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
// ANCHOR_END: bangbang_policy

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use zoac::core::Error;

    fn two_channels() -> BangBang {
        let bounds = BoxSpace {
            low: vec![-1.0, 0.0],
            high: vec![1.0, 3.0],
        };
        BangBang::new(2, &bounds, &BangBangConfig { deadband: 0.5 }).unwrap()
    }

    #[test]
    fn switches_on_the_surfaces() {
        let mut p = two_channels();
        assert_eq!(p.num_params(), 6);
        let mut a = [9.0; 2];
        p.act(&[3.0, -4.0], &mut a).unwrap();
        assert_eq!(
            a,
            [0.0, 1.5],
            "θ = 0: inside the dead band, the middle of the bounds"
        );
        // σ_0 = s0 − s1 + 0.2, σ_1 = 2 s1 − 1.
        p.set_params(&[1.0, -1.0, 0.0, 2.0, 0.2, -1.0]).unwrap();
        for (s, want) in [
            ([1.0, 0.0], [1.0, 0.0]),   // σ = (1.2, −1)
            ([0.0, 1.0], [-1.0, 3.0]),  // σ = (−0.8, 1)
            ([0.1, 0.0], [0.0, 0.0]),   // σ = (0.3, −1): channel 0 in the dead band
            ([0.0, 0.5], [0.0, 1.5]),   // σ = (−0.3, 0)
            ([0.0, 0.76], [-1.0, 3.0]), // σ = (−0.56, 0.52)
        ] {
            p.act(&s, &mut a).unwrap();
            assert_eq!(a, want, "s = {s:?}");
        }
    }

    #[test]
    fn contract() {
        let mut p = two_channels();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
        let theta: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
        p.set_params(&theta).unwrap();
        assert_eq!(p.params(), theta);
        assert!(matches!(
            p.set_params(&[0.0; 5]),
            Err(Error::LengthMismatch { .. })
        ));
        let mut bad = theta.clone();
        bad[4] = f64::NAN;
        assert!(matches!(
            p.set_params(&bad),
            Err(Error::NonFinite { index: 4, .. })
        ));
        assert_eq!(p.params(), theta, "refused parameters are not applied");
        assert!(p.act(&[0.0; 3], &mut [0.0; 2]).is_err());
        assert!(p.act(&[0.0; 2], &mut [0.0; 1]).is_err());
        let inf = BoxSpace::uniform(1, f64::NEG_INFINITY, 1.0);
        assert!(BangBang::new(2, &inf, &BangBangConfig::default()).is_err());
        assert!(
            BangBang::new(
                2,
                &BoxSpace::uniform(1, -1.0, 1.0),
                &BangBangConfig { deadband: -1.0 }
            )
            .is_err()
        );
    }
}
