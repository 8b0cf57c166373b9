//! When ZOAC makes your own task worse: the critic cannot follow large values.
//!
//! A 1-D point mass pushed towards `x = 1` (reward `−(x − 1)² − 0.1 v² − 0.01 a²`, 200 steps,
//! start `x ∈ [−2, 2]`), a linear policy with a bias and ZOAC's defaults (σ 0.04, actor lr
//! 0.005, a (64, 64) critic with Adam 3e-4). Its discounted values run to −1000 and below. The
//! critic's Adam moves each weight by about its learning rate per step, so it follows such
//! values only slowly. Until it does, each direction is scored by its `N`-step rewards alone.
//! Over 20 steps, pushing along the velocity looks good (the target comes closer sooner), and
//! the overshoot it causes comes later. So the policy learns that, drifts off and the values
//! grow further. `reward_scale = 0.01` puts the values at a few units, the critic follows
//! them, and the same run learns. Prints the best and final evaluation returns of both (in
//! the task's own units; the scale changes only what the critic learns).
//!
//! `cargo run --release --example reward_scale -- [steps] [seed]`
use rand::{RngExt, SeedableRng};
use zoac::core::error::{check_finite, check_len};
use zoac::core::seed::ZRng;
use zoac::core::{Algorithm, BoxSpace, Env, Result, RunLimits, Step, TrainConfig, Trainer, ZoacConfig};
use zoac::policies::{Linear, LinearConfig};

/// x and v; force `a ∈ [−1, 1]`, `dt = 0.05`. Observation: `[x − 1, v]`.
#[rustfmt::skip]
struct PointMass { x: f64, v: f64, t: usize, rng: ZRng }
const HORIZON: usize = 200;
#[rustfmt::skip]
impl Env for PointMass {
    fn obs_dim(&self) -> usize { 2 }
    fn act_dim(&self) -> usize { 1 }
    fn action_space(&self) -> BoxSpace { BoxSpace::uniform(1, -1.0, 1.0) }
    fn observation_space(&self) -> BoxSpace { BoxSpace::uniform(2, f64::NEG_INFINITY, f64::INFINITY) }
    fn max_episode_steps(&self) -> Option<usize> { Some(HORIZON) }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        check_len("observation", 2, obs.len())?;
        if let Some(s) = seed { self.rng = ZRng::seed_from_u64(s) }
        (self.x, self.v, self.t) = (self.rng.random_range(-2.0..2.0), 0.0, 0);
        obs.copy_from_slice(&[self.x - 1.0, self.v]);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        check_len("action", 1, action.len())?;
        check_len("observation", 2, obs.len())?;
        check_finite("action", action)?;
        let a = action[0].clamp(-1.0, 1.0);
        self.v += 0.05 * a;
        self.x += 0.05 * self.v;
        self.t += 1;
        obs.copy_from_slice(&[self.x - 1.0, self.v]);
        let reward = -(self.x - 1.0).powi(2) - 0.1 * self.v * self.v - 0.01 * a * a;
        Ok(Step { reward, terminated: false, truncated: self.t >= HORIZON })
    }
}

/// (evaluation return before training, best, final) with ZOAC's defaults at `reward_scale`.
fn train(scale: f64, steps: u64, seed: u64) -> std::result::Result<(f64, f64, f64), Box<dyn std::error::Error>> {
    let mut z = ZoacConfig { reward_scale: scale, ..ZoacConfig::default() };
    z.critic.hidden = vec![64, 64];
    let config = TrainConfig { seed, algorithm: Algorithm::Zoac(z), eval_every: 10, ..TrainConfig::default() };
    let factory = || Ok(PointMass { x: 0.0, v: 0.0, t: 0, rng: ZRng::seed_from_u64(0) });
    let mut trainer = Trainer::new(config, factory, Linear::new(2, 1, &LinearConfig { bias: true })?)?;
    let mean = |r: Vec<f64>| r.iter().sum::<f64>() / r.len() as f64;
    let before = mean(trainer.evaluate()?);
    trainer.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [])?;
    let last = mean(trainer.evaluate()?);
    let best = trainer.best().map_or(last, |b| b.0.max(last));
    Ok((before, best, last))
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|s| s.parse::<u64>());
    let steps = args.next().transpose()?.unwrap_or(300_000);
    let seed = args.next().transpose()?.unwrap_or(0);
    println!("reward_scale   θ = 0     best    final   ({steps} steps, seed {seed})");
    for scale in [1.0, 0.01] {
        let (before, best, last) = train(scale, steps, seed)?;
        println!("{scale:<12} {before:8.1} {best:8.1} {last:8.1}");
    }
    Ok(())
}
