//! §3.2 measured: the variance of the ES estimator (Eq. 9) and of the ZOAC estimator (Eq. 10) at
//! one fixed θ and one fixed critic on Pendulum-v1, beside the Theorem 1 bounds (Eq. 11, 12).
//!
//! `cargo run --release --example variance -- [estimates] [warm-up steps]`
use zoac::core::seed::{Stream, rng_for};
use zoac::core::theory::{self, Estimator, Extremes};
use zoac::core::{noise::NoiseTable, *};
use zoac::{envs::classic::Pendulum, policies::Linear};
const N: usize = 10; // steps per perturbation (ZOAC); ES runs one perturbation for all N·H steps
const H: usize = 20; // perturbations per trajectory (ZOAC); N·H = 200, Pendulum's episode
const SIGMA: f64 = 0.1; // parameter-noise std
const GAMMA: f64 = 0.99;
const WORKERS: usize = 4; // n trajectories per estimate

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let estimates: usize = args.next().map_or(Ok(500), |s| s.parse())?;
    let warmup: u64 = args.next().map_or(Ok(30_000), |s| s.parse())?;
    // A fixed θ and a fixed critic: wherever a short ZOAC run got to.
    let mut z = ZoacConfig { rollout_len: N, segments: H, sigma: SIGMA, gamma: GAMMA, ..ZoacConfig::default() };
    (z.critic.hidden, z.critic.adam.lr, z.critic.epochs) = (vec![64, 64], 3e-3, 10);
    let config = TrainConfig { algorithm: Algorithm::Zoac(z), eval_every: 0, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, || Ok(Pendulum::default()), Linear::new(3, 1, &Default::default())?)?;
    trainer.run(&RunLimits { max_env_steps: Some(warmup), ..RunLimits::default() }, &mut [])?;
    let (policy, mut critic) = (trainer.policy()?, trainer.critic().cloned().ok_or("no critic")?);
    let (noise, rng) = (&NoiseTable::new(1 << 20, 1)?, rng_for(1, Stream::Perturbation, 0, 0, 0));
    let (theta, normalizer, d) = (trainer.theta(), trainer.normalizer(), trainer.theta().len());
    let (env, seen) = (Pendulum::default(), Extremes::default());
    let mut e =
        Estimator { theta, normalizer, noise, sigma: SIGMA, gamma: GAMMA, steps: N * H, env, policy, rng, seen };
    // ANCHOR: estimators
    // Estimate k sums trajectories n·k .. n·k + n − 1; both estimators start from the same states.
    let (mut es, mut zo) = (vec![vec![0.0; d]; estimates], vec![vec![0.0; d]; estimates]);
    let scale = |segments: usize| 1.0 / ((WORKERS * segments) as f64 * SIGMA); // 1 / (n · #ε · σ)
    for seed in 0..(estimates * WORKERS) as u64 {
        let k = seed as usize / WORKERS;
        // ES, Eq. 9: one ε per trajectory, no critic (V = 0: the weight is the discounted return).
        e.add_trajectory(None::<&mut MlpCritic>, seed, N * H, scale(1), &mut es[k])?;
        // ZOAC, Eq. 10: one ε per N steps, weighted by its N-step residual under the critic.
        e.add_trajectory(Some(&mut critic), seed, N, scale(H), &mut zo[k])?;
    }
    // ANCHOR_END: estimators
    // ANCHOR: report
    let (var_es, var_zo) = (theory::trace_variance(&es)?, theory::trace_variance(&zo)?);
    let (alpha, beta) = (e.seen.reward, e.seen.value);
    let es_bound = theory::es_variance_bound(alpha, GAMMA, N * H, WORKERS, SIGMA, d);
    let zo_bound = theory::zoac_variance_bound(alpha, beta, GAMMA, N, H, WORKERS, SIGMA, d);
    println!("Pendulum-v1, linear policy: d = {d}, n = {WORKERS}, N = {N}, H = {H}, σ = {SIGMA}, γ = {GAMMA}");
    println!("{estimates} estimates of each; α = max|r| = {alpha:.2}, β = max|V_w| = {beta:.2}");
    println!("estimator        measured Var  Theorem 1 bound");
    println!("ES   (Eq. 9)  {var_es:>14.1} {es_bound:>16.1} (Eq. 11)");
    println!("ZOAC (Eq. 10) {var_zo:>14.1} {zo_bound:>16.1} (Eq. 12)");
    println!("ES / ZOAC: measured {:.0}x, bounds {:.0}x", var_es / var_zo, es_bound / zo_bound);
    // ANCHOR_END: report
    Ok(())
}
