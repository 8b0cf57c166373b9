//! A PID controller, tuned by ZOAC, balancing the pole of InvertedPendulum-v5 (MuJoCo).
//!
//! `cargo run --release --example pid_inverted_pendulum -- [steps] [seed]`
use zoac::core::{
    AdamConfig, Algorithm, Env, EnvFactory, ObsNormConfig, Parameterized, RunLimits, TrainConfig, Trainer, ZoacConfig,
};
use zoac::envs::mujoco::{InvertedPendulum, InvertedPendulumConfig};
use zoac::policies::{Pid, PidChannel, PidConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(200_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let factory = InvertedPendulum::factory(InvertedPendulumConfig::default())?;
    let probe = factory.make()?;
    // ANCHOR: pid
    // One channel. Measurement y = angle + 0.1·cart position (observations 1 and 0, in rad and
    // m: the cart term keeps the cart from running into the end of its rail), setpoint 0.
    // The parameters are (kp, ki, kd), zero at the start; dt is the task's control step, 0.04 s.
    let channel = PidChannel { obs: vec![1, 0], weights: vec![1.0, 0.1], setpoint: 0.0 };
    let pid = Pid::new(
        probe.obs_dim(),
        probe.act_dim(),
        &probe.action_space(),
        &PidConfig { channels: vec![channel], dt: 0.04 },
    )?;
    // ANCHOR_END: pid
    // Raw observations (no normalization), so the gains keep their physical meaning; gains are
    // O(10), so the exploration σ and the actor's step are larger than for a linear policy.
    let zoac = ZoacConfig { sigma: 2.0, actor: AdamConfig::with_lr(0.5), ..ZoacConfig::default() };
    let config = TrainConfig {
        seed,
        algorithm: Algorithm::Zoac(zoac),
        eval_every: 5,
        obs_norm: ObsNormConfig { enabled: false, ..ObsNormConfig::default() },
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(config, factory, pid)?;
    let mut print = |r: &zoac::core::IterReport| {
        if let Some(e) = r.eval_return {
            println!("iter {:4}  steps {:7}  eval return {e:7.1}", r.iteration, r.env_steps);
        }
        Ok(zoac::core::Control::Continue)
    };
    let limits = RunLimits { max_env_steps: Some(steps), target_return: Some(1000.0), ..RunLimits::default() };
    let why = trainer.run(&limits, &mut [&mut print])?;
    let ret = trainer.evaluate()?.iter().sum::<f64>() / 10.0;
    let g = trainer.policy()?.params();
    println!("stopped ({why:?}); PID gains: kp {:.3}, ki {:.3}, kd {:.3}", g[0], g[1], g[2]);
    println!("evaluation return {ret:.1} (1000 = balanced for the whole episode)");
    Ok(())
}
