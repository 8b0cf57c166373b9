//! §3.2 measured: the variance of the ES estimator (Eq. 9) and of the ZOAC estimator (Eq. 10) at
//! one fixed θ and one fixed critic on Pendulum-v1, beside the Theorem 1 bounds (Eq. 11, 12).
//!
//! `cargo run --release --example variance -- [estimates] [warm-up steps]`
use zoac::core::gae::{segment_advantage, td_residuals};
use zoac::core::seed::{Stream, rng_for};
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
    let (theta, nz, mut policy) = (trainer.theta(), trainer.normalizer(), trainer.policy()?);
    let (mut critic, table) = (trainer.critic().cloned().ok_or("no critic")?, NoiseTable::new(1 << 20, 1)?);
    let (mut rng, mut env, d) = (rng_for(1, Stream::Perturbation, 0, 0, 0), Pendulum::default(), theta.len());
    let (mut alpha, mut beta) = (0.0f64, 0.0f64); // max |r| and max |V_w| seen
    // ANCHOR: trajectory
    // One trajectory of N·H steps from reset(seed), a fresh ε every `len` steps, each ε weighted by its
    // residual Σ_k γ^k δ_k, δ_k = r_k + γ V(s_{k+1}) − V(s_k) (Eq. 15 with λ = 1), under the fixed critic
    // or, without one, V = 0: then the weight is the discounted return. Adds w · ε / (n σ · #ε) to g.
    let mut trajectory = |seed, len, mut critic: Option<&mut MlpCritic>, g: &mut [f64]| -> Result<()> {
        let (mut raw, mut s, mut a, mut v, mut dl) = ([0.0; 3], [0.0; 3], [0.0], vec![0.0; len + 1], vec![0.0; len]);
        env.reset(Some(seed), &mut raw)?;
        for _ in 0..N * H / len {
            let e = table.slice(table.sample_index(d, &mut rng), d)?; // ε, from the shared noise table
            policy.set_params(&theta.iter().zip(e).map(|(t, &e)| t + SIGMA * f64::from(e)).collect::<Vec<_>>())?;
            nz.normalize(&raw, &mut s)?;
            let (mut states, mut rewards) = (s.to_vec(), vec![]); // s_0..=s_len, r_0..r_{len−1}
            for _ in 0..len {
                policy.act(&s, &mut a)?;
                rewards.push(env.step(&a, &mut raw)?.reward);
                nz.normalize(&raw, &mut s)?;
                states.extend_from_slice(&s);
            }
            if let Some(c) = critic.as_deref_mut() {
                c.values(&states, &mut v)?; // V(s_0..=s_len); v stays 0 without a critic
            }
            alpha = rewards.iter().fold(alpha, |m: f64, r| m.max(r.abs()));
            beta = v.iter().fold(beta, |m: f64, x| m.max(x.abs()));
            td_residuals(&rewards, &v[..len], &v[1..], GAMMA, &mut dl);
            let w = segment_advantage(&dl, GAMMA) / ((WORKERS * N * H / len) as f64 * SIGMA);
            g.iter_mut().zip(e).for_each(|(g, &e)| *g += w * f64::from(e));
        }
        Ok(())
    };
    // ANCHOR_END: trajectory
    // ANCHOR: estimators
    // Estimate k sums trajectories n·k .. n·k + n − 1; both estimators start from the same states.
    let (mut es, mut zo) = (vec![vec![0.0; d]; estimates], vec![vec![0.0; d]; estimates]);
    for seed in 0..(estimates * WORKERS) as u64 {
        let k = seed as usize / WORKERS;
        trajectory(seed, N * H, None, &mut es[k])?; // ES, Eq. 9: one ε per trajectory, no critic
        trajectory(seed, N, Some(&mut critic), &mut zo[k])?; // ZOAC, Eq. 10: one ε per N steps
    }
    // ANCHOR_END: estimators
    // ANCHOR: report
    // Var(g) = trace of the covariance = Σ_l E[g_l²] − (E g_l)², over the independent estimates.
    let mean = |gs: &[Vec<f64>], f: &dyn Fn(&Vec<f64>) -> f64| gs.iter().map(f).sum::<f64>() / gs.len() as f64;
    let var = |gs: &[Vec<f64>]| (0..d).map(|l| mean(gs, &|g| g[l] * g[l]) - mean(gs, &|g| g[l]).powi(2)).sum::<f64>();
    let (nf, df, gn, s2) = (WORKERS as f64, d as f64, GAMMA.powi(N as i32), (SIGMA * (1.0 - GAMMA)).powi(2));
    let es_bound = (1.0 - GAMMA.powi((N * H) as i32)).powi(2) * alpha * alpha * df / (nf * s2);
    let zo_bound = ((1.0 - gn) * alpha + (1.0 - GAMMA) * (1.0 + gn) * beta).powi(2) * df / (nf * H as f64 * s2);
    println!("Pendulum-v1, linear policy: d = {d}, n = {WORKERS}, N = {N}, H = {H}, σ = {SIGMA}, γ = {GAMMA}");
    println!("{estimates} estimates of each; α = max|r| = {alpha:.2}, β = max|V_w| = {beta:.2}");
    println!("estimator        measured Var  Theorem 1 bound");
    println!("ES   (Eq. 9)  {:>14.1} {:>16.1} (Eq. 11)", var(&es), es_bound);
    println!("ZOAC (Eq. 10) {:>14.1} {:>16.1} (Eq. 12)", var(&zo), zo_bound);
    println!("ES / ZOAC: measured {:.0}x, bounds {:.0}x", var(&es) / var(&zo), es_bound / zo_bound);
    // ANCHOR_END: report
    Ok(())
}
