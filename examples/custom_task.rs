//! A task of your own: a pure-Rust [`Env`] (a thermostat), trained with ZOAC and a linear policy.
//!
//! `cargo run --release --example custom_task -- [steps] [seed]`
use rand::{RngExt, SeedableRng};
use zoac::core::error::{check_finite, check_len};
use zoac::core::seed::{ZRng, rng_from_words, rng_words};
use zoac::core::{
    AdamConfig, Algorithm, BoxSpace, Env, EnvSnapshot, Error, Result, RunLimits, Step, TrainConfig, Trainer, ZoacConfig,
};
use zoac::policies::Linear;
// ANCHOR: task
/// A room heated towards 21 °C while the outside temperature drifts. Each step (6 min):
/// `T += 0.1·(0.2·(T_out − T) + 8·a)`, heater power `a ∈ [0, 1]`. Observation: the room's and
/// the outside's offsets from 21 °C. Reward `−(T − 21)² − 0.5·a`; 240 steps (a day).
#[rustfmt::skip]
struct Thermostat { room: f64, outside: f64, t: usize, rng: ZRng }
const SETPOINT: f64 = 21.0;
const HORIZON: usize = 240;
#[rustfmt::skip] // the sizes, the spaces and the time limit: constants of the task, one line each
impl Env for Thermostat {
    fn obs_dim(&self) -> usize { 2 }
    fn act_dim(&self) -> usize { 1 }
    fn action_space(&self) -> BoxSpace { BoxSpace::uniform(1, 0.0, 1.0) }
    fn observation_space(&self) -> BoxSpace { BoxSpace::uniform(2, f64::NEG_INFINITY, f64::INFINITY) }
    fn max_episode_steps(&self) -> Option<usize> { Some(HORIZON) }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        check_len("observation", 2, obs.len())?;
        if let Some(s) = seed { self.rng = ZRng::seed_from_u64(s) } // the task owns a named, seeded PRNG
        (self.room, self.outside, self.t) = (self.rng.random_range(12.0..24.0), self.rng.random_range(-5.0..15.0), 0);
        obs.copy_from_slice(&[self.room - SETPOINT, self.outside - SETPOINT]);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        check_len("action", 1, action.len())?;
        check_len("observation", 2, obs.len())?;
        check_finite("action", action)?;
        let a = action[0].clamp(0.0, 1.0);
        self.room += 0.1 * (0.2 * (self.outside - self.room) + 8.0 * a);
        self.outside += self.rng.random_range(-0.1..0.1);
        self.t += 1;
        obs.copy_from_slice(&[self.room - SETPOINT, self.outside - SETPOINT]);
        let reward = -(self.room - SETPOINT).powi(2) - 0.5 * a;
        Ok(Step { reward, terminated: false, truncated: self.t >= HORIZON }) // a time limit, not a terminal state
    }
    // Optional: the whole state, RNG included, so a checkpoint taken mid-episode resumes it exactly.
    fn snapshot(&self) -> Option<EnvSnapshot> {
        Some(EnvSnapshot { reals: vec![self.room, self.outside], ints: [self.t as u64].into_iter().chain(rng_words(&self.rng)?).collect() })
    }
    fn restore(&mut self, s: &EnvSnapshot) -> Result<()> {
        let bad = || Error::CheckpointMismatch(format!("not a Thermostat snapshot: {s:?}"));
        let (&[room, outside], Some((&t, words))) = (s.reals.as_slice(), s.ints.split_first()) else { return Err(bad()) };
        (self.room, self.outside, self.t) = (room, outside, usize::try_from(t).map_err(|_| bad())?);
        self.rng = rng_from_words(words).ok_or_else(bad)?;
        Ok(())
    }
}
// ANCHOR_END: task

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1).map(|s| s.parse::<u64>());
    let (steps, seed) = (args.next().unwrap_or(Ok(100_000))?, args.next().unwrap_or(Ok(0))?);
    // ANCHOR: train
    let factory = || Ok(Thermostat { room: 0.0, outside: 0.0, t: 0, rng: ZRng::seed_from_u64(0) });
    let policy = Linear::new(2, 1, &zoac::policies::LinearConfig { bias: true })?; // a = W·s + b
    let mut zoac = ZoacConfig { sigma: 0.3, actor: AdamConfig::with_lr(0.1), ..ZoacConfig::default() };
    zoac.critic.hidden = vec![64, 64]; // a small task: a small critic
    let config = TrainConfig { seed, algorithm: Algorithm::Zoac(zoac), ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, factory, policy)?;
    let mean = |r: Vec<f64>| r.iter().sum::<f64>() / r.len() as f64;
    let before = mean(trainer.evaluate()?);
    trainer.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [])?;
    let after = mean(trainer.evaluate()?);
    // ANCHOR_END: train
    println!("Thermostat: evaluation return {before:.1} at θ = 0, {after:.1} after {steps} steps");
    println!("learned θ = (W on the normalized room and outside offsets, b): {:.3?}", trainer.theta());
    // A checkpoint halfway, resumed in a new trainer, ends where the straight run did.
    let policy = Linear::new(2, 1, &zoac::policies::LinearConfig { bias: true })?;
    let mut half = Trainer::new(trainer.config().clone(), factory, policy.clone())?;
    half.run(&RunLimits { max_env_steps: Some(steps / 2), ..RunLimits::default() }, &mut [])?;
    let mut resumed = Trainer::resume(half.checkpoint()?, factory, policy)?;
    resumed.run(&RunLimits { max_env_steps: Some(steps), ..RunLimits::default() }, &mut [])?;
    if resumed.theta() != trainer.theta() {
        return Err("the resumed run ended with another θ than the straight one".into());
    }
    println!("stopped at {} steps, checkpointed and resumed: the same θ", half.env_steps());
    Ok(())
}
