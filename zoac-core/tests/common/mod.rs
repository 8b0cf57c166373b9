//! A tiny pure task and a linear policy for the engine's tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod counting;

use rand::{RngExt, SeedableRng};
use zoac_core::error::check_len;
use zoac_core::mlp_critic::MlpCriticConfig;
use zoac_core::seed::ZRng;
use zoac_core::{
    Algorithm, BoxSpace, Env, EnvSnapshot, Error, EsConfig, Parameterized, Policy, Result, Step,
    TrainConfig, ZoacConfig,
};

/// Point mass in the plane steered toward (1, −0.5); terminates when it leaves |x| ≤ 3.
pub struct Reach {
    pub x: [f64; 2],
    pub t: usize,
    pub limit: usize,
    pub rng: ZRng,
    pub nan_at: Option<usize>,
    /// What [`Env::fingerprint`] gives.
    pub fingerprint: Option<String>,
}

impl Reach {
    pub fn new(limit: usize) -> Self {
        Reach {
            x: [0.0; 2],
            t: 0,
            limit,
            rng: ZRng::seed_from_u64(0),
            nan_at: None,
            fingerprint: None,
        }
    }
}

impl Env for Reach {
    fn obs_dim(&self) -> usize {
        3
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, -1.0, 1.0)
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(3, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(self.limit)
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        if let Some(s) = seed {
            self.rng = ZRng::seed_from_u64(s);
        }
        self.x = [
            self.rng.random_range(-1.0..1.0),
            self.rng.random_range(-1.0..1.0),
        ];
        self.t = 0;
        self.write(obs)
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        check_len("action", 2, action.len())?;
        zoac_core::error::check_finite("action", action)?;
        for (x, a) in self.x.iter_mut().zip(action) {
            *x += 0.2 * a.clamp(-1.0, 1.0);
        }
        self.t += 1;
        let d2 = (self.x[0] - 1.0).powi(2) + (self.x[1] + 0.5).powi(2);
        let mut reward = 1.0 - d2;
        if self.nan_at == Some(self.t) {
            reward = f64::NAN;
        }
        let terminated = self.x[0].abs() > 3.0 || self.x[1].abs() > 3.0;
        self.write(obs)?;
        Ok(Step {
            reward,
            terminated,
            truncated: !terminated && self.t >= self.limit,
        })
    }
    fn snapshot(&self) -> Option<EnvSnapshot> {
        let mut ints = vec![self.t as u64];
        ints.extend(zoac_core::seed::rng_words(&self.rng)?);
        Some(EnvSnapshot {
            reals: self.x.to_vec(),
            ints,
        })
    }
    fn fingerprint(&self) -> Option<String> {
        self.fingerprint.clone()
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<()> {
        check_len("snapshot reals", 2, s.reals.len())?;
        check_len("snapshot ints", 5, s.ints.len())?;
        self.x = [s.reals[0], s.reals[1]];
        self.t = s.ints[0] as usize;
        self.rng = zoac_core::seed::rng_from_words(&s.ints[1..])
            .ok_or_else(|| Error::CheckpointMismatch("bad RNG words".into()))?;
        Ok(())
    }
}

impl Reach {
    fn write(&self, obs: &mut [f64]) -> Result<()> {
        check_len("observation", 3, obs.len())?;
        obs[0] = self.x[0];
        obs[1] = self.x[1];
        obs[2] = 1.0;
        Ok(())
    }
}

/// `a = tanh(W s)`, W is 2×3.
#[derive(Clone)]
pub struct Lin {
    pub w: Vec<f64>,
}

impl Parameterized for Lin {
    fn num_params(&self) -> usize {
        6
    }
    fn params_into(&self, out: &mut [f64]) -> Result<()> {
        check_len("params", 6, out.len())?;
        out.copy_from_slice(&self.w);
        Ok(())
    }
    fn set_params(&mut self, p: &[f64]) -> Result<()> {
        check_len("params", 6, p.len())?;
        zoac_core::error::check_finite("params", p)?;
        self.w.copy_from_slice(p);
        Ok(())
    }
}

impl Policy for Lin {
    fn obs_dim(&self) -> usize {
        3
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        check_len("obs", 3, obs.len())?;
        check_len("action", 2, action.len())?;
        for (a, row) in action.iter_mut().zip(self.w.chunks(3)) {
            *a = row.iter().zip(obs).map(|(w, o)| w * o).sum::<f64>().tanh();
        }
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

pub fn lin() -> Lin {
    Lin { w: vec![0.0; 6] }
}

/// A small ZOAC run: 3 workers, 6 segments of 7 steps, a 16×16 critic.
pub fn zoac_config(seed: u64) -> TrainConfig {
    TrainConfig {
        seed,
        algorithm: Algorithm::Zoac(ZoacConfig {
            workers: 3,
            rollout_len: 7,
            segments: 6,
            sigma: 0.1,
            critic: MlpCriticConfig {
                hidden: vec![16, 16],
                epochs: 2,
                minibatches: 3,
                ..MlpCriticConfig::default()
            },
            ..ZoacConfig::default()
        }),
        noise_table_size: 10_000,
        eval_every: 2,
        eval_episodes: 3,
        ..TrainConfig::default()
    }
}

/// A small ES run: 3 workers, 3 antithetic directions.
pub fn es_config(seed: u64, l2: f64) -> TrainConfig {
    TrainConfig {
        seed,
        algorithm: Algorithm::Es(EsConfig {
            workers: 3,
            directions: 3,
            sigma: 0.1,
            l2,
            ..EsConfig::default()
        }),
        noise_table_size: 10_000,
        eval_every: 0,
        ..TrainConfig::default()
    }
}
