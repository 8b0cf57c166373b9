//! §3.2 of the paper in code: samples of the ES and ZOAC gradient estimators (Eq. 9, 10) at a
//! fixed θ and critic, their variance, and the Theorem 1 bounds (Eq. 11, 12).
//!
//! Both estimators use one trajectory of `N·H` steps per worker. ES perturbs θ once for the
//! whole trajectory and weights ε by the discounted return; ZOAC draws a fresh ε every `N`
//! steps and weights it by the residual `Σ_k γ^k δ_k`, `δ_k = r_k + γ V(s_{k+1}) − V(s_k)`
//! (Eq. 15 with λ = 1) under the critic. [`Estimator::add_trajectory`] does both: with
//! `segment_len = N·H` and no critic (V = 0) the residual sum *is* the discounted return.
//! `examples/variance.rs` measures both on Pendulum-v1.

use crate::critic::Critic;
use crate::env::Env;
use crate::error::Result;
use crate::gae::{segment_advantage, td_residuals};
use crate::noise::NoiseTable;
use crate::normalizer::ObsNormalizer;
use crate::policy::Policy;
use crate::seed::ZRng;

/// Draws estimator samples: the point θ, the frozen normalizer, the noise, the discount, and
/// the task, policy and random stream the trajectories use.
#[derive(Debug)]
pub struct Estimator<'a, E, P> {
    /// The parameters the gradient is estimated at.
    pub theta: &'a [f64],
    /// The observation normalizer, frozen.
    pub normalizer: &'a ObsNormalizer,
    /// Where ε comes from.
    pub noise: &'a NoiseTable,
    /// Parameter-noise std σ.
    pub sigma: f64,
    /// Discount γ.
    pub gamma: f64,
    /// Steps per trajectory, `N·H`.
    pub steps: usize,
    /// The task the trajectories run on.
    pub env: E,
    /// The policy, perturbed around θ.
    pub policy: P,
    /// Draws the noise-table indices.
    pub rng: ZRng,
    /// α and β seen so far.
    pub seen: Extremes,
}

/// The largest |reward| (α) and |critic value| (β) seen, for the Theorem 1 bounds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Extremes {
    /// α = max |r|.
    pub reward: f64,
    /// β = max |V_w(s)|.
    pub value: f64,
}

// ANCHOR: trajectory
impl<E: Env, P: Policy> Estimator<'_, E, P> {
    /// One trajectory of `steps` steps from `env.reset(seed)`, a fresh ε every `segment_len`
    /// steps, each ε weighted by its residual `Σ_k γ^k δ_k` under `critic` (V = 0 without
    /// one): adds `scale · w · ε` to `g` for every segment. Records α and β in `seen`.
    ///
    /// The trajectory stays within one episode: if the episode ends first, its last segment
    /// is cut there (after a termination the next value is 0, after a truncation the critic's
    /// value of the final observation) and the trajectory ends with it. Returns the number of
    /// steps taken.
    ///
    /// # Errors
    /// A task, policy or critic failure; `segment_len` of 0 or above `steps`, `steps` not a
    /// multiple of it, or `g` not of θ's length.
    pub fn add_trajectory<C: Critic + ?Sized>(
        &mut self,
        mut critic: Option<&mut C>,
        seed: u64,
        segment_len: usize,
        scale: f64,
        g: &mut [f64],
    ) -> Result<usize> {
        if segment_len == 0 {
            return Err(crate::Error::invalid("segment_len", 0, "must be >= 1"));
        }
        if segment_len > self.steps {
            return Err(crate::Error::invalid(
                "segment_len",
                segment_len,
                "must be at most steps (one trajectory holds whole segments)",
            ));
        }
        if !self.steps.is_multiple_of(segment_len) {
            return Err(crate::Error::invalid(
                "steps",
                self.steps,
                "must be a multiple of segment_len",
            ));
        }
        let (od, d) = (self.env.obs_dim(), self.theta.len());
        crate::error::check_len("gradient", d, g.len())?;
        let (mut raw, mut s, mut a) = (vec![0.0; od], vec![0.0; od], vec![0.0; self.env.act_dim()]);
        // A segment's values and residuals; a length beyond memory is an error, not an abort.
        let (mut v, mut delta) = (Vec::new(), Vec::new());
        let too_long = |_| crate::Error::invalid("segment_len", segment_len, "too long to hold");
        v.try_reserve_exact(segment_len.saturating_add(1))
            .map_err(too_long)?;
        delta.try_reserve_exact(segment_len).map_err(too_long)?;
        v.resize(segment_len + 1, 0.0);
        delta.resize(segment_len, 0.0);
        let (mut states, mut rewards, mut th) = (Vec::new(), Vec::new(), vec![0.0; d]);
        self.env.reset(Some(seed), &mut raw)?;
        let mut taken = 0;
        for _ in 0..self.steps / segment_len {
            let eps = self
                .noise
                .slice(self.noise.sample_index(d, &mut self.rng), d)?; // ε
            for ((t, &x), &n) in th.iter_mut().zip(self.theta).zip(eps) {
                *t = x + self.sigma * f64::from(n);
            }
            self.policy.set_params(&th)?;
            self.normalizer.normalize(&raw, &mut s)?;
            states.clear();
            rewards.clear();
            states.extend_from_slice(&s);
            let (mut done, mut terminated) = (false, false);
            for _ in 0..segment_len {
                self.policy.act(&s, &mut a)?;
                crate::error::check_finite("action", &a)?;
                let st = self.env.step(&a, &mut raw)?;
                crate::error::check_finite("observation", &raw)?;
                crate::error::check_finite("reward", &[st.reward])?;
                rewards.push(st.reward); // s_0..=s_k, r_0..r_{k−1}
                self.normalizer.normalize(&raw, &mut s)?;
                states.extend_from_slice(&s);
                if st.done() {
                    (done, terminated) = (true, st.terminated);
                    break;
                }
            }
            let k = rewards.len();
            taken += k;
            v.iter_mut().for_each(|x| *x = 0.0);
            if let Some(c) = critic.as_deref_mut() {
                c.values(&states, &mut v[..=k])?; // V(s_0..=s_k); V = 0 without a critic
                crate::error::check_finite("critic values", &v[..=k])?;
            }
            if terminated {
                v[k] = 0.0;
            }
            self.seen.reward = rewards.iter().fold(self.seen.reward, |m, r| m.max(r.abs()));
            self.seen.value = v[..=k].iter().fold(self.seen.value, |m, x| m.max(x.abs()));
            td_residuals(&rewards, &v[..k], &v[1..=k], self.gamma, &mut delta[..k])?;
            let w = scale * segment_advantage(&delta[..k], self.gamma);
            g.iter_mut()
                .zip(eps)
                .for_each(|(g, &n)| *g += w * f64::from(n));
            if done {
                break;
            }
        }
        Ok(taken)
    }
}
// ANCHOR_END: trajectory

/// `Var(g)`: the trace of the covariance of independent estimates,
/// `Σ_l E[g_l²] − (E g_l)²` (the paper's definition). 0 for fewer than one estimate.
///
/// # Errors
/// Estimates of different lengths.
pub fn trace_variance(estimates: &[Vec<f64>]) -> Result<f64> {
    let k = estimates.len() as f64;
    let d = estimates.first().map_or(0, Vec::len);
    for e in estimates {
        crate::error::check_len("gradient estimate", d, e.len())?;
    }
    Ok((0..d)
        .map(|l| {
            let m = estimates.iter().map(|g| g[l]).sum::<f64>() / k;
            estimates.iter().map(|g| g[l] * g[l]).sum::<f64>() / k - m * m
        })
        .sum())
}

/// Theorem 1, Eq. 11: `(1 − γ^{NH})² α² d / (n σ² (1 − γ)²)` for ES with `n` trajectories of
/// `steps = N·H` steps, reward bound α and `d` parameters.
pub fn es_variance_bound(
    alpha: f64,
    gamma: f64,
    steps: usize,
    n: usize,
    sigma: f64,
    d: usize,
) -> f64 {
    let s = sigma * (1.0 - gamma);
    (1.0 - gamma.powf(steps as f64)).powi(2) * alpha * alpha * d as f64 / (n as f64 * s * s)
}

/// Theorem 1, Eq. 12: `((1 − γ^N) α + (1 − γ)(1 + γ^N) β)² d / (n H σ² (1 − γ)²)` for ZOAC with
/// `n` trajectories of `H` segments of `N` steps, reward bound α and critic bound β.
#[allow(clippy::too_many_arguments)]
pub fn zoac_variance_bound(
    alpha: f64,
    beta: f64,
    gamma: f64,
    rollout_len: usize,
    segments: usize,
    n: usize,
    sigma: f64,
    d: usize,
) -> f64 {
    let (gn, s) = (gamma.powf(rollout_len as f64), sigma * (1.0 - gamma));
    ((1.0 - gn) * alpha + (1.0 - gamma) * (1.0 + gn) * beta).powi(2) * d as f64
        / (n as f64 * segments as f64 * s * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_variance_by_hand() {
        // Coordinates (1, 3) and (2, 2): variances (E[x²] − (E x)²) 1 and 0, so the trace is 1.
        let v = trace_variance(&[vec![1.0, 2.0], vec![3.0, 2.0]]).unwrap();
        assert!((v - 1.0).abs() < 1e-12, "{v}");
        assert_eq!(trace_variance(&[]).unwrap(), 0.0);
        assert!(trace_variance(&[vec![1.0, 2.0], vec![3.0]]).is_err());
    }

    #[test]
    fn bounds_match_the_papers_comparison() {
        // §3.2: N·H = 1000, γ = 0.99, β = α / (1 − γ): ZOAC − ES ≈ (4/H − 1) · 10⁴ α² d / (n σ²).
        let (alpha, gamma, n, sigma, d) = (1.0, 0.99, 1, 1.0, 1);
        for h in [2usize, 10, 100] {
            let nn = 1000 / h;
            let es = es_variance_bound(alpha, gamma, 1000, n, sigma, d);
            let zo = zoac_variance_bound(alpha, alpha / (1.0 - gamma), gamma, nn, h, n, sigma, d);
            let approx = (4.0 / h as f64 - 1.0) * 1e4;
            assert!(
                ((zo - es) - approx).abs() / approx.abs() < 0.2,
                "H {h}: {} vs {approx}",
                zo - es
            );
        }
    }
}
