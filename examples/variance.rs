//! §3.2 measured: the variance of the ES estimator (Eq. 9) and of the ZOAC estimator (Eq. 10) at
//! one fixed θ and one fixed critic on Pendulum-v1, beside the Theorem 1 bounds (Eq. 11, 12).
//!
//! `cargo run --release --example variance -- [estimates] [warm-up steps]`
use zoac::core::gae::{segment_advantage, td_residuals};
use zoac::core::seed::{Stream, rng_for};
use zoac::core::{noise::NoiseTable, *};
use zoac::envs::classic::Pendulum;
use zoac::policies::{Linear, LinearConfig};
const N: usize = 10; // steps per perturbation (ZOAC); ES runs one perturbation for all N·H steps
const H: usize = 20; // perturbations per trajectory (ZOAC); N·H = 200, Pendulum's episode
const SIGMA: f64 = 0.1; // parameter-noise std
const GAMMA: f64 = 0.99;
const WORKERS: usize = 4; // n trajectories per estimate
/// Weighs one perturbation from its normalized states s_0..=s_len and rewards.
type Weigh<'a> = &'a mut dyn FnMut(&[f64], &[f64]) -> Result<f64>;

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let estimates: usize = args.next().map_or(Ok(500), |s| s.parse())?;
    let warmup: u64 = args.next().map_or(Ok(30_000), |s| s.parse())?;
    // A fixed θ and a fixed critic: wherever a short ZOAC run got to.
    let mut z = ZoacConfig { rollout_len: N, segments: H, sigma: SIGMA, gamma: GAMMA, ..ZoacConfig::default() };
    (z.critic.hidden, z.critic.adam.lr, z.critic.epochs) = (vec![64, 64], 3e-3, 10);
    let config = TrainConfig { algorithm: Algorithm::Zoac(z), eval_every: 0, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, || Ok(Pendulum::default()), Linear::new(3, 1, &LinearConfig::default())?)?;
    trainer.run(&RunLimits { max_env_steps: Some(warmup), ..RunLimits::default() }, &mut [])?;
    let (theta, nz, mut policy) = (trainer.theta().to_vec(), trainer.normalizer().clone(), trainer.policy()?);
    let mut critic = trainer.critic().cloned().ok_or("no critic")?;
    let (table, mut rng, mut env, d) =
        (NoiseTable::new(1 << 20, 1)?, rng_for(1, Stream::Perturbation, 0, 0, 0), Pendulum::default(), theta.len());
    // ANCHOR: trajectory
    // One trajectory of N·H steps from reset(seed) with a fresh ε every `len` steps; adds
    // weigh(normalized states s_0..=s_len, rewards) · ε to g for each perturbation.
    let mut trajectory = |seed, len, g: &mut [f64], weigh: Weigh<'_>| -> Result<()> {
        let (mut raw, mut s, mut a, mut pert, mut obs, mut rew) =
            ([0.0; 3], [0.0; 3], [0.0], vec![0.0; d], vec![], vec![]);
        env.reset(Some(seed), &mut raw)?;
        for _ in 0..N * H / len {
            let e = table.slice(table.sample_index(d, &mut rng), d)?; // ε, from the shared noise table
            pert.iter_mut().zip(&theta).zip(e).for_each(|((p, t), &e)| *p = t + SIGMA * f64::from(e));
            policy.set_params(&pert)?;
            rew.clear();
            nz.normalize(&raw, &mut s)?;
            obs.clear();
            obs.extend_from_slice(&s);
            for _ in 0..len {
                policy.act(&s, &mut a)?;
                rew.push(env.step(&a, &mut raw)?.reward);
                nz.normalize(&raw, &mut s)?;
                obs.extend_from_slice(&s);
            }
            let w = weigh(&obs, &rew)?;
            g.iter_mut().zip(e).for_each(|(g, &e)| *g += w * f64::from(e));
        }
        Ok(())
    };
    // ANCHOR_END: trajectory
    let (mut alpha, mut beta, mut es, mut zo, mut v, mut dl) =
        (0.0f64, 0.0f64, vec![], vec![], vec![0.0; N + 1], vec![0.0; N]);
    for k in 0..estimates as u64 {
        let (mut g_es, mut g_zo) = (vec![0.0; d], vec![0.0; d]);
        for seed in k * WORKERS as u64..(k + 1) * WORKERS as u64 {
            // ANCHOR: estimators
            // ES, Eq. 9: one ε per trajectory, weighted by its discounted return over N·H steps.
            trajectory(seed, N * H, &mut g_es, &mut |_, r| {
                alpha = r.iter().fold(alpha, |m, r| m.max(r.abs()));
                Ok(segment_advantage(r, GAMMA) / (WORKERS as f64 * SIGMA))
            })?;
            // ZOAC, Eq. 10: one ε per N steps, weighted by its N-step residual
            // Σ γ^k r_k + γ^N V(s_N) − V(s_0) = Σ γ^k δ_k (Eq. 15 with λ = 1), the critic fixed.
            trajectory(seed, N, &mut g_zo, &mut |s, r| {
                critic.values(s, &mut v)?;
                beta = v.iter().fold(beta, |m, x| m.max(x.abs()));
                td_residuals(r, &v[..N], &v[1..], GAMMA, &mut dl);
                Ok(segment_advantage(&dl, GAMMA) / ((WORKERS * H) as f64 * SIGMA))
            })?;
            // ANCHOR_END: estimators
        }
        es.push(g_es);
        zo.push(g_zo);
    }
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
