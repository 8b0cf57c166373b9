//! The bandit the estimator and option tests share: the action is θ itself (`Direct`), the
//! observation is the constant 1, every step pays `r(a) = −|a − target|²`, and an episode is
//! truncated after `len` steps.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use zoac_core::error::check_len;
use zoac_core::{BoxSpace, Env, Parameterized, Policy, Result, Step};

pub const D: usize = 4;
pub const TARGET: [f64; D] = [0.5, -0.5, 0.5, -0.5];

/// `r(a) = −|a − target|²`.
pub fn reward(a: &[f64]) -> f64 {
    -a.iter()
        .zip(TARGET)
        .map(|(a, t)| (a - t) * (a - t))
        .sum::<f64>()
}

/// One constant observation; every step pays `r(a)`; truncated after `len` steps.
pub struct Bandit {
    pub t: usize,
    pub len: usize,
}

impl Env for Bandit {
    fn obs_dim(&self) -> usize {
        1
    }
    fn act_dim(&self) -> usize {
        D
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(D, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(1, 1.0, 1.0)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.len)
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        check_len("observation", 1, obs.len())?;
        obs[0] = 1.0;
        self.t = 0;
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        check_len("action", D, action.len())?;
        obs[0] = 1.0;
        self.t += 1;
        Ok(Step {
            reward: reward(action),
            terminated: false,
            truncated: self.t >= self.len,
        })
    }
}

/// `a = θ`: the policy's parameters are its action.
#[derive(Clone)]
pub struct Direct(pub [f64; D]);

impl Parameterized for Direct {
    fn num_params(&self) -> usize {
        D
    }
    fn params_into(&self, out: &mut [f64]) -> Result<()> {
        check_len("params", D, out.len())?;
        out.copy_from_slice(&self.0);
        Ok(())
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_len("params", D, p.len())?;
        self.0.copy_from_slice(p);
        Ok(())
    }
}

impl Policy for Direct {
    fn obs_dim(&self) -> usize {
        1
    }
    fn act_dim(&self) -> usize {
        D
    }
    fn act(&mut self, _obs: &[f64], action: &mut [f64]) -> Result<()> {
        action.copy_from_slice(&self.0);
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
