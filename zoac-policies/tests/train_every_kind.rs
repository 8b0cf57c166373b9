//! Every kind trains with ZOAC (the same solver, no special cases) on a small pure-Rust task,
//! and its deterministic return improves by a stated margin over its starting return.
//!
//! The task, `Drive`: a point in the plane, `x_{t+1} = clip(x_t + 0.2 · clip(a, −1, 1), −2, 2)`,
//! reward `1 − |x|²` per step, 40 steps, start uniform in `[−1, 1]²`, observation `x`. The zero
//! action earns about `40 · (1 − 2/3) ≈ 13`; steering to the origin earns about 39. Every kind
//! can express "push towards the origin" (a negative gain, a PID gain, a table of pushes).
//!
//! One ZOAC setting serves every kind: 4 workers × 16 segments of 10 steps per iteration,
//! σ = 0.2, actor Adam lr 0.05, a (32, 32) critic, observation normalization on. With 8
//! segments per iteration and σ = 0.1 the piecewise-constant kinds (tables, ternary nets) were
//! seen to wander on some seeds; with these settings every kind passed 33 by iteration 60 on
//! seeds 1–4 when the test was written.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rand::{RngExt, SeedableRng};
use zoac_core::error::{check_finite, check_len};
use zoac_core::mlp_critic::MlpCriticConfig;
use zoac_core::optim::AdamConfig;
use zoac_core::seed::ZRng;
use zoac_core::{Algorithm, BoxSpace, Env, Policy, Result, Step, TrainConfig, Trainer, ZoacConfig};
use zoac_policies::PolicySpec;

const HORIZON: usize = 40;
const WALL: f64 = 2.0;

struct Drive {
    x: [f64; 2],
    t: usize,
    rng: ZRng,
}

impl Env for Drive {
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, -1.0, 1.0)
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(HORIZON)
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        check_len("observation", 2, obs.len())?;
        if let Some(s) = seed {
            self.rng = ZRng::seed_from_u64(s);
        }
        self.x = [
            self.rng.random_range(-1.0..1.0),
            self.rng.random_range(-1.0..1.0),
        ];
        self.t = 0;
        obs.copy_from_slice(&self.x);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        check_len("action", 2, action.len())?;
        check_len("observation", 2, obs.len())?;
        check_finite("action", action)?;
        for (x, a) in self.x.iter_mut().zip(action) {
            *x = (*x + 0.2 * a.clamp(-1.0, 1.0)).clamp(-WALL, WALL);
        }
        self.t += 1;
        obs.copy_from_slice(&self.x);
        Ok(Step {
            reward: 1.0 - self.x[0] * self.x[0] - self.x[1] * self.x[1],
            terminated: false,
            truncated: self.t >= HORIZON,
        })
    }
}

fn config(seed: u64) -> TrainConfig {
    TrainConfig {
        seed,
        algorithm: Algorithm::Zoac(ZoacConfig {
            workers: 4,
            rollout_len: 10,
            segments: 16,
            sigma: 0.2,
            actor: AdamConfig::with_lr(0.05),
            critic: MlpCriticConfig {
                hidden: vec![32, 32],
                adam: AdamConfig::with_lr(1e-3),
                epochs: 3,
                minibatches: 4,
                minibatch_size: None,
                ..Default::default()
            },
            ..ZoacConfig::default()
        }),
        noise_table_size: 100_000,
        eval_episodes: 10,
        eval_every: 0,
        ..TrainConfig::default()
    }
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Trains `spec` for `iters` iterations; returns (return before, return after).
fn train(spec: &str, seed: u64, iters: usize) -> (f64, f64) {
    let spec: PolicySpec = spec.parse().unwrap();
    let bounds = BoxSpace::uniform(2, -1.0, 1.0);
    let policy: Box<dyn Policy> = spec
        .build(2, 2, &bounds, &mut ZRng::seed_from_u64(seed))
        .unwrap();
    let factory = || {
        Ok(Drive {
            x: [0.0; 2],
            t: 0,
            rng: ZRng::seed_from_u64(0),
        })
    };
    let mut trainer = Trainer::new(config(seed), factory, policy).unwrap();
    let before = mean(&trainer.evaluate().unwrap());
    for _ in 0..iters {
        trainer.iterate().unwrap();
    }
    let after = mean(&trainer.evaluate().unwrap());
    (before, after)
}

/// The margin every kind must gain over its starting return (≈ 13): 15 of the ≈ 26 a perfect
/// controller gains over doing nothing.
const MARGIN: f64 = 15.0;

/// The return every kind must reach (steering to the origin earns ≈ 39; on these seeds every
/// kind ends at 35.4–39.5).
const REACH: f64 = 33.0;

#[test]
fn every_kind_improves_with_zoac() {
    let mut failures = Vec::new();
    for spec in [
        "linear",
        "linear:bias",
        "toeplitz",
        "mlp:16,16",
        "quantized-mlp:16,16,bits=4",
        "quantized-mlp:16,ternary",
        "pid",
        "decision-table",
        "decision-table:learn-thresholds",
    ] {
        for seed in [1, 2] {
            let (before, after) = train(spec, seed, 60);
            eprintln!("{spec:>32} seed {seed}: return {before:6.2} -> {after:6.2}");
            if after.is_nan() || after < before + MARGIN || after < REACH {
                failures.push(format!("{spec} seed {seed}: {before:.2} -> {after:.2}"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "no improvement of {MARGIN}, or below {REACH}: {failures:?}"
    );
}
