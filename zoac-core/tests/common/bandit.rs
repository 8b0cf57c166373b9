//! The bandit the estimator and option tests share: the action is θ itself (`Direct`), the
//! observation is the constant 1, every step pays `r(a) = −|a − target|²`, and an episode is
//! truncated after `len` steps.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use zoac_core::error::check_len;
use zoac_core::{
    Algorithm, BoxSpace, Env, IterReport, Parameterized, Policy, Result, Step, TrainConfig, Trainer,
};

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

/// The run seed of [`bandit_config`].
pub const SEED: u64 = 17;
/// The noise-table size of [`bandit_config`].
pub const TABLE: usize = 100_000;

/// The tests' run settings: seed [`SEED`], a noise table of [`TABLE`], no evaluation.
pub fn bandit_config(algorithm: Algorithm) -> TrainConfig {
    TrainConfig {
        seed: SEED,
        algorithm,
        noise_table_size: TABLE,
        eval_every: 0,
        ..TrainConfig::default()
    }
}

/// One iteration from `theta0` on episodes of `len` steps: (Δθ, the report).
pub fn one_iteration(config: TrainConfig, theta0: [f64; D], len: usize) -> (Vec<f64>, IterReport) {
    let mut t = Trainer::new(config, move || Ok(Bandit { t: 0, len }), Direct(theta0)).unwrap();
    assert_eq!(t.theta(), theta0);
    let r = t.iterate().unwrap();
    let dtheta = t.theta().iter().zip(theta0).map(|(a, b)| a - b).collect();
    (dtheta, r)
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
