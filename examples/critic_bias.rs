//! The critic's bias during training (the paper's Fig. 6): V_w(s) − V^π(s) on evaluation
//! trajectories, with V^π the discounted reward-to-go of the noise-free policy.
//!
//! `cargo run --release --example critic_bias -- [Env-id] [steps] [every]`
use zoac::core::{Critic, Env, TrainConfig, Trainer};
use zoac::policies::{Linear, LinearConfig};
use zoac::prelude::Policy;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let id = args.next().unwrap_or_else(|| "Hopper-v5".into());
    let steps: u64 = args.next().map_or(Ok(300_000), |s| s.parse())?;
    let every: u64 = args.next().map_or(Ok(50), |s| s.parse())?;
    let factory = zoac::envs::make(&id)?;
    let mut env = factory.make()?;
    let policy = Linear::new(env.obs_dim(), env.act_dim(), &LinearConfig::default())?;
    let config = TrainConfig { eval_every: 0, ..TrainConfig::default() };
    let gamma = 0.99;
    let mut t = Trainer::new(config, factory, policy)?;
    println!("iteration,env_steps,episode_return,mean_bias,mean_abs_bias,mean_v_pi");
    while t.env_steps() < steps {
        t.iterate()?;
        if t.iteration() % every != 0 {
            continue;
        }
        t.flush()?;
        let mut p = t.policy()?;
        let norm = t.normalizer().clone();
        let (od, ad) = (env.obs_dim(), env.act_dim());
        let (mut raw, mut action) = (vec![0.0; od], vec![0.0; ad]);
        let (mut rows, mut rewards) = (Vec::new(), Vec::new());
        env.reset(Some(1234), &mut raw)?;
        loop {
            let mut n = vec![0.0; od];
            norm.normalize(&raw, &mut n)?;
            rows.extend_from_slice(&n);
            p.act(&n, &mut action)?;
            let st = env.step(&action, &mut raw)?;
            rewards.push(st.reward);
            if st.done() {
                break;
            }
        }
        let mut v = vec![0.0; rewards.len()];
        let mut critic = t.critic().ok_or("no critic")?.clone();
        critic.values(&rows, &mut v)?;
        // Discounted reward-to-go (a truncated episode's tail is not counted: a lower bound there).
        let mut g = 0.0;
        let mut vpi = vec![0.0; rewards.len()];
        for i in (0..rewards.len()).rev() {
            g = rewards[i] + gamma * g;
            vpi[i] = g;
        }
        let n = rewards.len() as f64;
        let bias: f64 = v.iter().zip(&vpi).map(|(a, b)| a - b).sum::<f64>() / n;
        let abs: f64 = v.iter().zip(&vpi).map(|(a, b)| (a - b).abs()).sum::<f64>() / n;
        let mean_vpi = vpi.iter().sum::<f64>() / n;
        println!(
            "{},{},{:.1},{bias:.2},{abs:.2},{mean_vpi:.2}",
            t.iteration(),
            t.env_steps(),
            rewards.iter().sum::<f64>()
        );
    }
    Ok(())
}
