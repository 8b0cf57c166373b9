//! The estimators of the ZOAC paper, as pure functions over one worker's contiguous data.
//!
//! Notation: `t` indexes the worker's steps in one iteration; `V_t = V_w(s_t)`;
//! `next_value[t]` is `V_w(s_{t+1})`, **0 after a termination**, `V_w(final observation)` after a
//! truncation (a time limit bootstraps), and the value of the state the next iteration starts
//! from on the worker's last step.

use crate::config::SiftBy;
use crate::error::{Result, check_len};

// ANCHOR: td_residuals
/// One-step TD residuals `δ_t = r_t + γ·next_value_t − V_t`.
///
/// # Errors
/// `values`, `next_values` or `out` not as long as `rewards`.
#[inline]
pub fn td_residuals(
    rewards: &[f64],
    values: &[f64],
    next_values: &[f64],
    gamma: f64,
    out: &mut [f64],
) -> Result<()> {
    check_len("values", rewards.len(), values.len())?;
    check_len("next values", rewards.len(), next_values.len())?;
    check_len("TD residuals", rewards.len(), out.len())?;
    for (((o, &r), &v), &nv) in out.iter_mut().zip(rewards).zip(values).zip(next_values) {
        *o = r + gamma * nv - v;
    }
    Ok(())
}
// ANCHOR_END: td_residuals

// ANCHOR: segment_advantage
/// Eq. 15: the segment advantage `Â = Σ_{k=0}^{N_j−1} (γλ)^k δ_{jN+k}` over one perturbation's
/// steps. The sum restarts at every perturbation boundary and runs forward (so with `γλ = 1` it
/// is exactly the sequential sum of the residuals).
#[inline]
pub fn segment_advantage(deltas: &[f64], gamma_lambda: f64) -> f64 {
    let mut acc = 0.0;
    let mut coef = 1.0;
    for &d in deltas {
        acc += coef * d;
        coef *= gamma_lambda;
    }
    acc
}
// ANCHOR_END: segment_advantage

// ANCHOR: value_targets
/// Eq. 13: value targets `Ĝ_t = V_t + Σ_k (γλ)^k δ_{t+k}` over whole trajectories.
///
/// The sum stops at the end of the episode (`episode_end[t]`, set on the last step of an episode
/// whether it terminated or was truncated; the bootstrap lives in `δ`) and at the end of the
/// worker's data. Computed backwards: `gae_t = δ_t + γλ·(1 − end_t)·gae_{t+1}`.
///
/// # Errors
/// `values`, `episode_end` or `out` not as long as `deltas`.
#[inline]
pub fn value_targets(
    deltas: &[f64],
    values: &[f64],
    episode_end: &[bool],
    gamma_lambda: f64,
    out: &mut [f64],
) -> Result<()> {
    check_len("values", deltas.len(), values.len())?;
    check_len("episode ends", deltas.len(), episode_end.len())?;
    check_len("value targets", deltas.len(), out.len())?;
    let mut gae = 0.0;
    for t in (0..deltas.len()).rev() {
        if episode_end[t] {
            gae = 0.0;
        }
        gae = deltas[t] + gamma_lambda * gae;
        out[t] = values[t] + gae;
    }
    Ok(())
}
// ANCHOR_END: value_targets

/// Centered ranks in `[-0.5, 0.5]` (Salimans et al. 2017): the smallest value gets −0.5, the
/// largest +0.5; ties are broken by position, so the result is deterministic.
///
/// # Errors
/// `out` not as long as `xs`.
pub fn centered_ranks(xs: &[f64], order: &mut Vec<usize>, out: &mut [f64]) -> Result<()> {
    check_len("centered ranks", xs.len(), out.len())?;
    order.clear();
    order.extend(0..xs.len());
    order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]).then(a.cmp(&b)));
    let denom = (xs.len().max(2) - 1) as f64;
    for (rank, &i) in order.iter().enumerate() {
        out[i] = rank as f64 / denom - 0.5;
    }
    Ok(())
}

/// Top-b direction sifting: zeroes all but `b` of `weights` (the highest, or the largest in
/// magnitude, by `by`; ties go to the earlier position, so the result is deterministic).
/// Returns how many are kept, `min(b, len)`. `order` is scratch.
pub fn sift_top_b(weights: &mut [f64], b: usize, by: SiftBy, order: &mut Vec<usize>) -> usize {
    let n = weights.len();
    if b >= n {
        return n;
    }
    let key = |x: f64| match by {
        SiftBy::Advantage => x,
        SiftBy::Magnitude => x.abs(),
    };
    order.clear();
    order.extend(0..n);
    order.sort_by(|&a, &c| key(weights[c]).total_cmp(&key(weights[a])).then(a.cmp(&c)));
    for &i in &order[b..] {
        weights[i] = 0.0;
    }
    b
}

/// Z-score normalization in place: `(x − mean) / (std + 1e-8)`.
pub fn z_normalize(xs: &mut [f64]) {
    if xs.is_empty() {
        return;
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let sd = var.sqrt() + 1e-8;
    xs.iter_mut().for_each(|x| *x = (*x - mean) / sd);
}

#[cfg(test)]
mod tests {
    use super::*;

    // A worker's data with N = 2: steps 0..5. Episode A: steps 0,1,2 (step 2 terminated).
    // Episode B: steps 3,4 (step 4 truncated, final obs value 10). Then step 5 is the first
    // step of episode C, and the iteration ends after it (bootstrap value 7).
    // Segments: [0,1], [2] (cut short by termination), [3,4] (ends at truncation), [5].
    const R: [f64; 6] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    const V: [f64; 6] = [0.5, 1.5, 2.5, 3.5, 4.5, 5.5];
    const NEXT: [f64; 6] = [1.5, 2.5, 0.0, 4.5, 10.0, 7.0];
    const END: [bool; 6] = [false, false, true, false, true, false];
    const G: f64 = 0.9;
    const L: f64 = 0.8;

    fn deltas() -> [f64; 6] {
        let mut d = [0.0; 6];
        td_residuals(&R, &V, &NEXT, G, &mut d).unwrap();
        d
    }

    #[test]
    fn residuals_bootstrap_through_truncation_not_termination() {
        let d = deltas();
        let by_hand = [
            1.0 + 0.9 * 1.5 - 0.5,  // 1.85
            2.0 + 0.9 * 2.5 - 1.5,  // 2.75
            3.0 - 2.5,              // terminated: no bootstrap, 0.5
            4.0 + 0.9 * 4.5 - 3.5,  // 4.55
            5.0 + 0.9 * 10.0 - 4.5, // truncated: bootstrap from V(final obs) = 9.5
            6.0 + 0.9 * 7.0 - 5.5,  // iteration end: bootstrap, 6.8
        ];
        for (a, b) in d.iter().zip(by_hand) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn eq15_restarts_at_each_segment() {
        let d = deltas();
        let gl = G * L; // 0.72
        assert!((segment_advantage(&d[0..2], gl) - (1.85 + 0.72 * 2.75)).abs() < 1e-12);
        assert!((segment_advantage(&d[2..3], gl) - 0.5).abs() < 1e-12);
        assert!((segment_advantage(&d[3..5], gl) - (4.55 + 0.72 * 9.5)).abs() < 1e-12);
        assert!((segment_advantage(&d[5..6], gl) - 6.8).abs() < 1e-12);
        // With γλ = 1 it is the plain sum.
        assert_eq!(segment_advantage(&[1.0, 2.0, 3.0], 1.0), 6.0);
    }

    #[test]
    fn eq13_targets_stop_at_episode_ends() {
        let d = deltas();
        let gl = G * L;
        let mut out = [0.0; 6];
        value_targets(&d, &V, &END, gl, &mut out).unwrap();
        let by_hand = [
            0.5 + 1.85 + gl * 2.75 + gl * gl * 0.5, // episode A
            1.5 + 2.75 + gl * 0.5,
            2.5 + 0.5,
            3.5 + 4.55 + gl * 9.5, // episode B, truncated
            4.5 + 9.5,
            5.5 + 6.8, // episode C, cut by the iteration end
        ];
        for (a, b) in out.iter().zip(by_hand) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn ranks_and_zscore() {
        let mut order = Vec::new();
        let mut out = [0.0; 4];
        centered_ranks(&[3.0, -1.0, 10.0, 0.0], &mut order, &mut out).unwrap();
        assert_eq!(
            out,
            [1.0 / 3.0 - 0.5 + 1.0 / 3.0, -0.5, 0.5, 1.0 / 3.0 - 0.5]
        );
        let mut z = [1.0, 2.0, 3.0];
        z_normalize(&mut z);
        assert!((z.iter().sum::<f64>()).abs() < 1e-12);
        assert!((z[2] - 1.224744871391589).abs() < 1e-6);
    }

    #[test]
    fn top_b_keeps_the_highest_or_the_largest() {
        let w = [0.5, -2.0, 1.5, -0.1, 1.5, 0.0];
        let mut order = Vec::new();
        // The highest advantages (the paper's): 1.5, 1.5, 0.5.
        let mut a = w;
        assert_eq!(sift_top_b(&mut a, 3, SiftBy::Advantage, &mut order), 3);
        assert_eq!(a, [0.5, 0.0, 1.5, 0.0, 1.5, 0.0]);
        // By magnitude: -2.0, then the two 1.5s.
        let mut m = w;
        assert_eq!(sift_top_b(&mut m, 3, SiftBy::Magnitude, &mut order), 3);
        assert_eq!(m, [0.0, -2.0, 1.5, 0.0, 1.5, 0.0]);
        // A tie at the cut goes to the earlier position.
        let mut t = w;
        sift_top_b(&mut t, 1, SiftBy::Advantage, &mut order);
        assert_eq!(t, [0.0, 0.0, 1.5, 0.0, 0.0, 0.0]);
        // b at or above the count keeps everything.
        let mut all = w;
        assert_eq!(sift_top_b(&mut all, 9, SiftBy::Advantage, &mut order), 6);
        assert_eq!(all, w);
    }
}
