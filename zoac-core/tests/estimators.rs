//! The actor updates against the gradient they estimate, computed by hand.
//!
//! The task is a bandit: the action is θ itself (`Direct`), every step pays
//! `r(θ) = −|θ − target|²`, so `∇r = −2 (θ − target)` is known exactly, and for antithetic
//! pairs `r(θ + σε) − r(θ − σε) = 2σ ε·∇r` holds without error (a quadratic). Each estimator
//! then reduces to `(1/P) Σ_p (ε_p·g) ε_p` over its P pairs, whose mean is `g`:
//!
//! * ES (Salimans et al.): `g = ∇J = len · ∇r` for episodes of `len` steps, the reported norm
//!   `|ĝ|` within sampling error of `|g|` (this checks the `1/(2Dσ)` scale), and Adam's first
//!   step `lr · sign(ĝ)` uphill on every coordinate;
//! * ZOAC, Eq. 16 with the segment advantages of Eq. 15: `g = c ∇r` with
//!   `c = Σ_{k<N} (γλ)^k` (the advantage of a segment of N steps without a critic; with the
//!   untrained critic every TD residual is shifted by the same constant, which the pair
//!   cancels), the same checks;
//! * ARS (Mania et al.): the step `α / (b σ_R) Σ (r⁺ − r⁻) δ` along `g`, of length ≈ `2α`
//!   (`σ_R ≈ ν |g|`).
//!
//! With P = 512 pairs in 4 dimensions the sampling error of `|ĝ| / |g|` is about 7 %; the runs
//! are seeded, so the checks are deterministic, and they have room on either side.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/bandit.rs"]
mod bandit;
use bandit::{Bandit, D, Direct, TARGET, bandit_config, norm, one_iteration};

use zoac_core::mlp_critic::MlpCriticConfig;
use zoac_core::optim::AdamConfig;
use zoac_core::{Algorithm, ArsConfig, EsConfig, IterReport, Shaping, ZoacConfig};

/// ∇r at θ = 0.
fn grad_r() -> [f64; D] {
    TARGET.map(|t| 2.0 * t)
}

/// `|ĝ|` is `|g|` within sampling error, and Adam's first step is `lr · sign(g)`: uphill, by
/// `lr`, on every coordinate, so the reported step is `lr √D` long, as is θ (from 0).
fn check_adam_step(what: &str, dtheta: &[f64], r: &IterReport, g: &[f64], lr: f64) {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * y;
    let want = lr * (D as f64).sqrt();
    for (name, x) in [("step_norm", r.step_norm), ("theta_norm", r.theta_norm)] {
        assert!(close(x, want), "{what}: {name} {x}, want {want}");
    }
    let ratio = r.grad_norm / norm(g);
    assert!((0.8..1.2).contains(&ratio), "{what}: |ĝ| / |g| = {ratio}");
    for (i, (&d, &gi)) in dtheta.iter().zip(g).enumerate() {
        assert!(
            (d - lr * gi.signum()).abs() <= 1e-6 * lr,
            "{what}: Δθ[{i}] = {d}, gradient {gi}"
        );
    }
}

#[test]
fn es_estimates_the_gradient_of_the_return() {
    let (len, lr) = (10, 0.01);
    let config = bandit_config(Algorithm::Es(EsConfig {
        workers: 2,
        directions: 512,
        sigma: 0.02,
        optimizer: AdamConfig {
            lr,
            ..AdamConfig::default()
        },
        l2: 0.0,
        shaping: Shaping::None,
        reward_shift: 0.0,
    }));
    let (dtheta, r) = one_iteration(config, [0.0; D], len);
    let g = grad_r().map(|x| x * len as f64);
    check_adam_step("ES", &dtheta, &r, &g, lr);
    assert_eq!(r.iter_steps, 2 * 512 * len as u64);
}

#[test]
fn zoac_estimates_the_segment_advantage_gradient() {
    let (n, lr) = (5usize, 0.005);
    let (gamma, lambda): (f64, f64) = (0.99, 0.95);
    let c: f64 = (0..n).map(|k| (gamma * lambda).powi(k as i32)).sum();
    let g = grad_r().map(|x| x * c);
    for use_critic in [false, true] {
        let config = bandit_config(Algorithm::Zoac(ZoacConfig {
            workers: 2,
            rollout_len: n,
            segments: 512,
            sigma: 0.02,
            gamma,
            lambda,
            actor: AdamConfig {
                lr,
                ..AdamConfig::default()
            },
            critic: MlpCriticConfig {
                hidden: vec![8, 8],
                ..MlpCriticConfig::default()
            },
            use_critic,
            shaping: Shaping::None,
            antithetic: true,
            ..ZoacConfig::default()
        }));
        // Episodes outlast the iteration (512 segments of 5 steps), so no segment is cut.
        let (dtheta, r) = one_iteration(config, [0.0; D], 10_000);
        let what = format!("ZOAC, critic {use_critic}");
        check_adam_step(&what, &dtheta, &r, &g, lr);
        assert_eq!(r.iter_steps, 2 * 512 * n as u64, "{what}");
    }
}

#[test]
fn ars_steps_along_the_gradient() {
    let (len, alpha) = (10, 0.01);
    let config = bandit_config(Algorithm::Ars(ArsConfig {
        workers: 2,
        directions: 512,
        top_b: 512,
        sigma: 0.02,
        step_size: alpha,
        reward_shift: 0.0,
    }));
    let (dtheta, r) = one_iteration(config, [0.0; D], len);
    let g = grad_r();
    let cos = dtheta.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>() / (norm(&dtheta) * norm(&g));
    assert!(cos > 0.95, "cos(Δθ, g) = {cos}");
    let ratio = norm(&dtheta) / (2.0 * alpha);
    assert!((0.8..1.2).contains(&ratio), "|Δθ| / 2α = {ratio}");
    assert!((r.grad_norm - norm(&dtheta)).abs() < 1e-12);
    assert!((r.step_norm - norm(&dtheta)).abs() < 1e-15);
    assert!((r.theta_norm - norm(&dtheta)).abs() < 1e-15, "from θ = 0");
}

/// The theory module's estimator refuses segment lengths it cannot run: longer than the
/// trajectory, or too long to hold (an error, not an allocation abort), and a noise table
/// beyond the configs' limit is refused the same way.
#[test]
fn estimator_and_noise_table_refuse_absurd_sizes() {
    use rand::SeedableRng;
    use zoac_core::noise::NoiseTable;
    use zoac_core::normalizer::ObsNormalizer;
    use zoac_core::theory::{Estimator, Extremes};
    let e = NoiseTable::new(1 << 40, 0).unwrap_err().to_string();
    assert!(e.contains("noise_table_size"), "{e}");
    let noise = NoiseTable::new(1000, 0).unwrap();
    let theta = [0.0; D];
    let normalizer = ObsNormalizer::identity(1, false, 10.0);
    for (steps, segment, needle) in [(10, 20, "at most steps"), (1 << 60, 1 << 60, "too long")] {
        let mut est = Estimator {
            theta: &theta,
            normalizer: &normalizer,
            noise: &noise,
            sigma: 0.1,
            gamma: 0.99,
            steps,
            env: Bandit { t: 0, len: 10 },
            policy: Direct([0.0; D]),
            rng: zoac_core::seed::ZRng::seed_from_u64(0),
            seen: Extremes::default(),
        };
        let mut g = [0.0; D];
        let e = est
            .add_trajectory::<zoac_core::mlp_critic::MlpCritic>(None, 1, segment, 1.0, &mut g)
            .unwrap_err()
            .to_string();
        assert!(e.contains("segment_len") && e.contains(needle), "{e}");
    }
}
