//! A quantized network: an MLP that acts with k-bit weights only (piecewise constant in all
//! its parameters but each tensor's largest, which sets the tensor's scale: backpropagation
//! sees a zero gradient almost everywhere), trained by ZOAC on InvertedPendulum-v5 (MuJoCo).
//!
//! `cargo run --release --example quantized -- [bits] [steps] [seed]`
use zoac::core::seed::{Stream, rng_for};
use zoac::core::{Algorithm, Env, EnvFactory, Parameterized, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::mujoco::{InvertedPendulum, InvertedPendulumConfig};
use zoac::policies::{QuantizedMlp, QuantizedMlpConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let bits: u8 = args.next().map_or(Ok(4), |s| s.parse())?;
    let steps: u64 = args.next().map_or(Ok(200_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let factory = InvertedPendulum::factory(InvertedPendulumConfig::default())?;
    let probe = factory.make()?;
    // ANCHOR: net
    // (64, 64) tanh with LayerNorm; every weight matrix and bias vector is rounded to
    // 2^(bits−1) − 1 levels each side of 0 (one scale per tensor) whenever its parameters are
    // set; it acts with the rounded copy.
    let net_config = QuantizedMlpConfig { hidden: vec![64, 64], bits, ..QuantizedMlpConfig::default() };
    let mut rng = rng_for(seed, Stream::PolicyInit, 0, 0, 0);
    let net = QuantizedMlp::new(probe.obs_dim(), probe.act_dim(), &probe.action_space(), &net_config, &mut rng)?;
    // ANCHOR_END: net
    // σ larger than the rounding step of most weights, so that perturbations change the actions.
    let zoac = ZoacConfig { sigma: 0.05, ..ZoacConfig::default() };
    let config = TrainConfig { seed, algorithm: Algorithm::Zoac(zoac), eval_every: 5, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, factory, net)?;
    let mean = |r: Vec<f64>| r.iter().sum::<f64>() / r.len() as f64;
    let before = mean(trainer.evaluate()?);
    let limits = RunLimits { max_env_steps: Some(steps), target_return: Some(1000.0), ..RunLimits::default() };
    let why = trainer.run(&limits, &mut [])?;
    let after = mean(trainer.evaluate()?);
    let learned = trainer.policy()?;
    let mut levels: Vec<f64> = learned.quantized_params().to_vec();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let d = learned.num_params();
    println!(
        "{bits}-bit MLP, {d} weights ({} bytes at {bits} bits): {} distinct values in use",
        d * bits as usize / 8,
        levels.len()
    );
    println!(
        "stopped ({why:?}) after {} steps; evaluation return {before:.1} at start, {after:.1} trained",
        trainer.env_steps()
    );
    Ok(())
}
