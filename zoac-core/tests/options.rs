//! The algorithms' options, each checked against a hand replay of one iteration.
//!
//! The task is the bandit of `estimators.rs`: the action is θ itself (`Direct`), the
//! observation is constant, every step pays `r(a) = −|a − target|²`, and an episode is
//! truncated after `len` steps. Without a critic (`V ≡ 0`) every TD residual is the (shifted)
//! reward, so an iteration can be replayed here step by step from the engine's documented
//! streams: the noise table `NoiseTable::new(noise_table_size, seed)`, the start indices drawn
//! by `rng_for(seed, Perturbation, iteration, worker, 0)`, the action noise
//! `rng_for(seed, ActionNoise, iteration, worker, 0)`, and the segment and episode layout of
//! `rollout.rs` (a segment cut short by an episode end; ES / ARS directions `k` with
//! `k % workers == w` on worker `w`, each a (+, −) pair of episodes).
//!
//! The replayed update is then compared with the trainer's to ~1e-10:
//!
//! * ZOAC and ES step with Adam; with `β₁ = β₂ = 0` its first step is exactly
//!   `Δθ = −lr · s / (|s| + ε)` per coordinate for the descent direction `s`, and with
//!   `lr = ε = 100` that is close to `−s` (so every coordinate of `s` is visible, not only its
//!   sign, as in the default Adam's first step `lr · sign`);
//! * ARS adds its step to θ directly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "common/bandit.rs"]
mod bandit;
use bandit::{Bandit, D, Direct, SEED, TABLE, bandit_config, norm, one_iteration, reward};

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal, StandardNormal};
use std::time::Duration;
use zoac_core::noise::NoiseTable;
use zoac_core::optim::AdamConfig;
use zoac_core::seed::{Stream, rng_for};
use zoac_core::trainer::{EpisodeNoise, run_episode};
use zoac_core::{
    Algorithm, ArsConfig, BoxSpace, Control, Env, EsConfig, IterReport, ObsNormalizer,
    Parameterized, Policy, Result, RunLimits, Shaping, SiftBy, Step, StopReason, Trainer,
    ZoacConfig,
};

/// Adam's first step with these is `−lr · s / (|s| + ε)` exactly (no moment decay).
const ADAM: AdamConfig = AdamConfig {
    lr: 100.0,
    beta1: 0.0,
    beta2: 0.0,
    eps: 100.0,
};
/// Episodes longer than any iteration here: none ends.
const ENDLESS: usize = 1_000_000;

/// ZOAC without a critic on 2 workers × 8 segments of 5 steps, raw advantages, `change` applied.
fn zoac(change: impl FnOnce(&mut ZoacConfig)) -> ZoacConfig {
    let mut z = ZoacConfig {
        workers: 2,
        rollout_len: 5,
        segments: 8,
        sigma: 0.1,
        gamma: 0.99,
        lambda: 0.5,
        actor: ADAM,
        use_critic: false,
        shaping: Shaping::None,
        antithetic: true,
        ..ZoacConfig::default()
    };
    change(&mut z);
    z
}

/// One replayed segment (ZOAC) or episode (ES / ARS): its noise `ε`, its sign and its weight
/// (the segment advantage, or the episode's shifted return).
struct Seg {
    eps: Vec<f64>,
    sign: f64,
    weight: f64,
}

/// A replayed iteration: every segment in worker order, the unshifted returns of the
/// episodes completed, and the steps taken.
struct Replay {
    segs: Vec<Seg>,
    completed: Vec<f64>,
    steps: u64,
}

fn noise_table() -> NoiseTable {
    NoiseTable::new(TABLE, SEED).unwrap()
}

fn eps_at(noise: &NoiseTable, idx: usize) -> Vec<f64> {
    noise
        .slice(idx, D)
        .unwrap()
        .iter()
        .map(|&e| f64::from(e))
        .collect()
}

/// `θ + sign σ ε`, as the worker perturbs.
fn perturbed(theta: &[f64], eps: &[f64], sign: f64, sigma: f64) -> Vec<f64> {
    let s = sign * sigma;
    theta.iter().zip(eps).map(|(t, e)| t + s * e).collect()
}

/// The first ZOAC iteration (`V ≡ 0`, so `δ_t = r_t − shift`) replayed step by step.
fn replay_zoac(z: &ZoacConfig, theta: &[f64], len: usize) -> Replay {
    assert!(!z.use_critic);
    let noise = noise_table();
    let gl = if z.use_gae {
        z.gamma * z.lambda
    } else {
        z.gamma
    };
    let act = (z.action_noise > 0.0).then(|| Normal::new(0.0, z.action_noise).unwrap());
    let mut out = Replay {
        segs: Vec::new(),
        completed: Vec::new(),
        steps: 0,
    };
    for w in 0..z.workers as u64 {
        let mut rng = rng_for(SEED, Stream::Perturbation, 0, w, 0);
        let mut act_rng = rng_for(SEED, Stream::ActionNoise, 0, w, 0);
        // Steps and (unshifted) return of the running episode.
        let (mut t, mut ret) = (0usize, 0.0);
        let mut idx = 0;
        for j in 0..z.segments {
            let sign = if z.antithetic && j % 2 == 1 {
                -1.0
            } else {
                idx = noise.sample_index(D, &mut rng);
                1.0
            };
            let eps = eps_at(&noise, idx);
            let p = perturbed(theta, &eps, sign, z.sigma);
            let (mut adv, mut coef) = (0.0, 1.0);
            for _ in 0..z.rollout_len {
                let mut a = p.clone();
                if let Some(n) = &act {
                    for x in &mut a {
                        *x += n.sample(&mut act_rng);
                    }
                }
                let r = reward(&a);
                adv += coef * (r - z.reward_shift);
                coef *= gl;
                ret += r;
                t += 1;
                out.steps += 1;
                if t == len {
                    // The episode ends: so does the segment, and the next one starts anew.
                    out.completed.push(ret);
                    (t, ret) = (0, 0.0);
                    break;
                }
            }
            out.segs.push(Seg {
                eps,
                sign,
                weight: adv,
            });
        }
    }
    out
}

/// The first ES / ARS iteration replayed: `directions` antithetic pairs of `len`-step episodes,
/// direction `k` on worker `k % workers`, pairs in worker order.
fn replay_episodic(
    workers: usize,
    directions: usize,
    sigma: f64,
    shift: f64,
    theta: &[f64],
    len: usize,
) -> Replay {
    let noise = noise_table();
    let mut out = Replay {
        segs: Vec::new(),
        completed: Vec::new(),
        steps: 0,
    };
    for w in 0..workers {
        let mut rng = rng_for(SEED, Stream::Perturbation, 0, w as u64, 0);
        for _ in (0..directions).filter(|k| k % workers == w) {
            let idx = noise.sample_index(D, &mut rng);
            let eps = eps_at(&noise, idx);
            for sign in [1.0, -1.0] {
                let p = perturbed(theta, &eps, sign, sigma);
                let (mut shifted, mut ret) = (0.0, 0.0);
                for _ in 0..len {
                    let r = reward(&p);
                    shifted += r - shift;
                    ret += r;
                    out.steps += 1;
                }
                out.completed.push(ret);
                out.segs.push(Seg {
                    eps: eps.clone(),
                    sign,
                    weight: shifted,
                });
            }
        }
    }
    out
}

/// `scale · Σ_j weight_j sign_j ε_j` over the segments `keep` admits.
fn weighted_sum(segs: &[Seg], keep: impl Fn(usize) -> bool, scale: f64) -> Vec<f64> {
    let mut g = [0.0; D];
    for (_, s) in segs.iter().enumerate().filter(|(j, _)| keep(*j)) {
        for (gi, e) in g.iter_mut().zip(&s.eps) {
            *gi += s.weight * s.sign * e;
        }
    }
    g.iter().map(|x| x * scale).collect()
}

/// Adam's first step (`β₁ = β₂ = 0`) along the descent direction `s`.
fn adam_step(s: &[f64]) -> Vec<f64> {
    s.iter()
        .map(|&x| -ADAM.lr * x / (x.abs() + ADAM.eps))
        .collect()
}

/// `got` equals `want` to 1e-10 relative to the larger of 1 and `|want|`.
fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}");
    let tol = 1e-10 * norm(want).max(1.0);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tol,
            "{what}: [{i}] is {g}, by hand {w} (all: {got:?} vs {want:?})"
        );
    }
}

fn assert_close1(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= 1e-10 * want.abs().max(1.0),
        "{what}: {got}, by hand {want}"
    );
}

/// Compares a ZOAC iteration with the replay: Δθ is Adam's step along `−g`, `g` the Eq. 16
/// sum over the segments `keep` admits, divided by `count σ`; `grad_norm` is `|g|`.
fn check_zoac_step(
    what: &str,
    z: &ZoacConfig,
    replay: &Replay,
    keep: impl Fn(usize) -> bool,
    count: usize,
    dtheta: &[f64],
    report: &IterReport,
) {
    let g = weighted_sum(&replay.segs, keep, 1.0 / (count as f64 * z.sigma));
    let s: Vec<f64> = g.iter().map(|x| -x).collect();
    assert_close(&format!("{what}: Δθ"), dtheta, &adam_step(&s));
    assert_close1(&format!("{what}: grad_norm"), report.grad_norm, norm(&g));
    assert_eq!(report.iter_steps, replay.steps, "{what}: iter_steps");
}

/// The indices of the `b` largest `key`s, ties to the earlier index.
fn top_indices(keys: &[f64], b: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|&i, &j| keys[j].total_cmp(&keys[i]).then(i.cmp(&j)));
    order.truncate(b);
    order.sort_unstable();
    order
}

/// `use_gae = false`: the segment advantage is `Σ_k γ^k δ_k` (no λ inside a segment). On the
/// bandit each segment's reward is constant, so its advantage is `r · Σ_{k<5} γ^k` = 4.90 r
/// instead of the GAE weighting's `r · Σ (γλ)^k` = 1.92 r (λ = 0.5); the update is checked
/// against the replay with the γ weights, and with GAE against the γλ weights.
#[test]
fn zoac_without_gae_weights_the_segment_by_gamma() {
    for use_gae in [false, true] {
        let z = zoac(|z| z.use_gae = use_gae);
        let (dtheta, r) =
            one_iteration(bandit_config(Algorithm::Zoac(z.clone())), [0.0; D], ENDLESS);
        let replay = replay_zoac(&z, &[0.0; D], ENDLESS);
        let n = replay.segs.len();
        assert_eq!(n, 16);
        check_zoac_step(
            &format!("use_gae {use_gae}"),
            &z,
            &replay,
            |_| true,
            n,
            &dtheta,
            &r,
        );
    }
}

/// ZOAC's `top_b = b` keeps only the `b` segments with the highest advantage (`top_b_by =
/// Advantage`) or the largest |advantage| (`Magnitude`) and divides by `b σ`: half of the 16
/// segments here, with a reward shift that gives advantages of both signs so the two choices
/// differ.
#[test]
fn zoac_top_b_keeps_the_best_segments() {
    let b = 8;
    let mut kept_sets = Vec::new();
    for by in [SiftBy::Advantage, SiftBy::Magnitude] {
        let z = zoac(|z| {
            z.sigma = 0.3;
            z.reward_shift = -1.4;
            z.top_b = Some(b);
            z.top_b_by = by;
        });
        let theta0 = [0.1, 0.0, -0.1, 0.2];
        let (dtheta, r) = one_iteration(bandit_config(Algorithm::Zoac(z.clone())), theta0, ENDLESS);
        let replay = replay_zoac(&z, &theta0, ENDLESS);
        let keys: Vec<f64> = replay
            .segs
            .iter()
            .map(|s| match by {
                SiftBy::Advantage => s.weight,
                SiftBy::Magnitude => s.weight.abs(),
            })
            .collect();
        let kept = top_indices(&keys, b);
        check_zoac_step(
            &format!("top_b {b} by {by:?}"),
            &z,
            &replay,
            |j| kept.contains(&j),
            b,
            &dtheta,
            &r,
        );
        kept_sets.push(kept);
    }
    assert_ne!(
        kept_sets[0], kept_sets[1],
        "the two criteria should keep different segments"
    );
}

/// ZOAC's `action_noise`: every action gets `N(0, action_noise²)` noise from the stream
/// `rng_for(seed, ActionNoise, iteration, worker, 0)`, one draw per coordinate and step, so the
/// rewards (and the update) follow the replay with that noise, not the noise-free one.
#[test]
fn zoac_action_noise_follows_its_stream() {
    let z = zoac(|z| z.action_noise = 0.3);
    let (dtheta, r) = one_iteration(bandit_config(Algorithm::Zoac(z.clone())), [0.0; D], ENDLESS);
    let replay = replay_zoac(&z, &[0.0; D], ENDLESS);
    check_zoac_step("action_noise 0.3", &z, &replay, |_| true, 16, &dtheta, &r);
    // Without the noise the antithetic pairs would give another step (the test has teeth).
    let clean = replay_zoac(&zoac(|_| {}), &[0.0; D], ENDLESS);
    let g = |rep: &Replay| weighted_sum(&rep.segs, |_| true, 1.0);
    assert!(
        norm(
            &g(&replay)
                .iter()
                .zip(g(&clean))
                .map(|(a, b)| a - b)
                .collect::<Vec<_>>()
        ) > 0.1
    );
}

/// `reward_shift` is subtracted from every training reward: with independent (not
/// antithetic) segments and `V ≡ 0` each advantage moves by `−shift · Σ (γλ)^k`, which does
/// not cancel in Eq. 16, so the update follows the replay with shifted rewards.
#[test]
fn zoac_reward_shift_is_subtracted_from_training_rewards() {
    let z = zoac(|z| {
        z.antithetic = false;
        z.reward_shift = 2.5;
    });
    let (dtheta, r) = one_iteration(bandit_config(Algorithm::Zoac(z.clone())), [0.0; D], ENDLESS);
    let replay = replay_zoac(&z, &[0.0; D], ENDLESS);
    check_zoac_step("reward_shift 2.5", &z, &replay, |_| true, 16, &dtheta, &r);
}

/// ES's `l2` weight decay: from θ₀ ≠ 0 the descent direction is `−g + l2 θ₀` (`g` the
/// antithetic estimate `(1 / 2Pσ) Σ (R⁺ − R⁻) ε` over P pairs), and `grad_norm` is `|g|`
/// alone.
#[test]
fn es_l2_decays_the_parameters() {
    let theta0 = [0.3, -0.2, 0.1, 0.4];
    let (len, directions, sigma, l2) = (3, 8, 0.05, 2.0);
    let e = EsConfig {
        workers: 2,
        directions,
        sigma,
        optimizer: ADAM,
        l2,
        shaping: Shaping::None,
        reward_shift: 0.0,
    };
    let (dtheta, r) = one_iteration(bandit_config(Algorithm::Es(e)), theta0, len);
    let replay = replay_episodic(2, directions, sigma, 0.0, &theta0, len);
    let g = weighted_sum(
        &replay.segs,
        |_| true,
        1.0 / (2.0 * directions as f64 * sigma),
    );
    let s: Vec<f64> = g.iter().zip(theta0).map(|(g, t)| -g + l2 * t).collect();
    assert_close("ES l2: Δθ", &dtheta, &adam_step(&s));
    assert_close1("ES l2: grad_norm", r.grad_norm, norm(&g));
}

/// ARS with `top_b = b < directions` keeps the `b` directions with the largest
/// `max(R⁺, R⁻)` and steps `α / (b σ_R) Σ (R⁺ − R⁻) δ` over them, `σ_R` the (population) std
/// of their `2b` returns; 5 of 16 directions on 3 workers here.
#[test]
fn ars_top_b_keeps_the_best_directions() {
    let theta0 = [0.2, 0.1, -0.3, 0.0];
    let (len, directions, b, sigma, alpha) = (4, 16, 5, 0.2, 0.05);
    let a = ArsConfig {
        workers: 3,
        directions,
        top_b: b,
        sigma,
        step_size: alpha,
        reward_shift: 0.0,
    };
    let (dtheta, r) = one_iteration(bandit_config(Algorithm::Ars(a)), theta0, len);
    let replay = replay_episodic(3, directions, sigma, 0.0, &theta0, len);
    let pair = |p: usize| (&replay.segs[2 * p], &replay.segs[2 * p + 1]);
    let best: Vec<f64> = (0..directions)
        .map(|p| pair(p).0.weight.max(pair(p).1.weight))
        .collect();
    let kept = top_indices(&best, b);
    let returns: Vec<f64> = kept
        .iter()
        .flat_map(|&p| [pair(p).0.weight, pair(p).1.weight])
        .collect();
    let m = returns.len() as f64;
    let mean = returns.iter().sum::<f64>() / m;
    let sd = (returns.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / m).sqrt();
    assert!(sd > 1e-3, "σ_R = {sd}");
    let mut want = [0.0; D];
    for &p in &kept {
        let (plus, minus) = pair(p);
        for (w, e) in want.iter_mut().zip(&plus.eps) {
            *w += alpha / (b as f64 * sd) * (plus.weight - minus.weight) * e;
        }
    }
    assert_close("ARS top_b: Δθ", &dtheta, &want);
    assert_close1("ARS top_b: grad_norm", r.grad_norm, norm(&want));
}

/// `train_return` is the mean (not the sum) of the unshifted returns of the training
/// episodes completed in the iteration: for ES the 2P perturbed episodes, for ZOAC the
/// episodes of 12 steps that end inside the iteration (segments of 5, 5 and 2 steps, the last
/// cut at the episode end: 2 per worker, the third still running at the end of the 8
/// segments and not counted), with a reward shift that must not enter it.
#[test]
fn train_return_is_the_mean_of_the_completed_episodes() {
    let theta0 = [0.3, -0.2, 0.1, 0.4];
    let e = EsConfig {
        workers: 2,
        directions: 5,
        sigma: 0.1,
        optimizer: ADAM,
        l2: 0.0,
        shaping: Shaping::CenteredRank,
        reward_shift: 0.7,
    };
    let (_, r) = one_iteration(bandit_config(Algorithm::Es(e)), theta0, 3);
    let replay = replay_episodic(2, 5, 0.1, 0.7, &theta0, 3);
    assert_eq!(replay.completed.len(), 10);
    let mean = replay.completed.iter().sum::<f64>() / 10.0;
    assert_close1("ES train_return", r.train_return.unwrap(), mean);

    let z = zoac(|z| z.reward_shift = 0.7);
    let (_, r) = one_iteration(bandit_config(Algorithm::Zoac(z.clone())), theta0, 12);
    let replay = replay_zoac(&z, &theta0, 12);
    assert_eq!(replay.completed.len(), 4);
    assert_eq!(replay.steps, 2 * (5 + 5 + 2 + 5 + 5 + 2 + 5 + 5));
    let mean = replay.completed.iter().sum::<f64>() / 4.0;
    assert_close1("ZOAC train_return", r.train_return.unwrap(), mean);
    assert_eq!(r.iter_steps, replay.steps);
}

/// `RunLimits::time_limit` stops the run: a limit of zero before the first iteration, and a
/// 300 ms limit after the first iteration when its observer takes 400 ms (both with
/// `max_iterations = 5` that would otherwise stop later; the margins leave room for a loaded
/// machine).
#[test]
fn time_limit_stops_the_run() {
    let make = || {
        let z = zoac(|_| {});
        Trainer::new(
            bandit_config(Algorithm::Zoac(z)),
            || Ok(Bandit { t: 0, len: ENDLESS }),
            Direct([0.0; D]),
        )
        .unwrap()
    };
    let mut t = make();
    let limits = RunLimits {
        max_iterations: Some(5),
        time_limit: Some(Duration::ZERO),
        ..RunLimits::default()
    };
    assert_eq!(t.run(&limits, &mut []).unwrap(), StopReason::TimeLimit);
    assert_eq!(t.iteration(), 0);

    let mut t = make();
    let limits = RunLimits {
        max_iterations: Some(5),
        time_limit: Some(Duration::from_millis(300)),
        ..RunLimits::default()
    };
    let mut slow = |_: &IterReport| {
        std::thread::sleep(Duration::from_millis(400));
        Ok(Control::Continue)
    };
    assert_eq!(
        t.run(&limits, &mut [&mut slow]).unwrap(),
        StopReason::TimeLimit
    );
    assert_eq!(t.iteration(), 1);
}

/// Observation after step `t`: `(t, 1 + t / 2)`; reward `3 a₀ − a₁`; truncated after 6 steps.
struct Ramp {
    t: usize,
}

impl Ramp {
    fn write(&self, obs: &mut [f64]) {
        obs[0] = self.t as f64;
        obs[1] = 1.0 + 0.5 * self.t as f64;
    }
}

impl Env for Ramp {
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(2, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(6)
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        self.t = 0;
        self.write(obs);
        Ok(())
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        self.t += 1;
        self.write(obs);
        Ok(Step {
            reward: 3.0 * action[0] - action[1],
            terminated: false,
            truncated: self.t >= 6,
        })
    }
}

/// `a = observation`, no parameters used.
#[derive(Clone)]
struct Echo;

impl Parameterized for Echo {
    fn num_params(&self) -> usize {
        1
    }
    fn params_into(&self, out: &mut [f64]) -> Result<()> {
        out.fill(0.0);
        Ok(())
    }
    fn set_params(&mut self, _p: &[f64]) -> Result<()> {
        Ok(())
    }
}

impl Policy for Echo {
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        action.copy_from_slice(obs);
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

/// `run_episode` with observation noise σ adds `σ z` to the *normalized* observation at every
/// step, `z` standard normal drawn from the caller's RNG (the CLI's
/// `rng_for(seed, EvalNoise, 1, i, 0)`) coordinate by coordinate: the return equals the hand
/// replay, the RNG has advanced by exactly those draws, and the noise-free return differs.
#[test]
fn run_episode_adds_observation_noise_to_the_normalized_observation() {
    let normalizer = ObsNormalizer {
        enabled: true,
        mean: vec![1.0, -2.0],
        std: vec![2.0, 0.5],
        clip: 100.0,
    };
    let sigma = 0.7;
    let mut rng = rng_for(SEED, Stream::EvalNoise, 1, 3, 0);
    let mut replay_rng = rng.clone();
    let (ret, steps) = run_episode(
        &mut Ramp { t: 0 },
        &mut Echo,
        &normalizer,
        5,
        100,
        EpisodeNoise {
            obs_std: sigma,
            rng: Some(&mut rng),
        },
    )
    .unwrap();
    assert_eq!(steps, 6);
    let (mut want, mut clean) = (0.0, 0.0);
    for t in 0..6 {
        let raw = [t as f64, 1.0 + 0.5 * t as f64];
        let norm: Vec<f64> = (0..2)
            .map(|i| (raw[i] - normalizer.mean[i]) / normalizer.std[i])
            .collect();
        let noisy: Vec<f64> = norm
            .iter()
            .map(|x| x + sigma * replay_rng.sample::<f64, _>(StandardNormal))
            .collect();
        want += 3.0 * noisy[0] - noisy[1];
        clean += 3.0 * norm[0] - norm[1];
    }
    assert_close1("noisy return", ret, want);
    assert_eq!(rng.next_u64(), replay_rng.next_u64(), "draws taken");
    assert!((want - clean).abs() > 0.1, "noise {want} vs clean {clean}");
    // Without noise, the clean return; no RNG needed.
    let (ret0, _) = run_episode(
        &mut Ramp { t: 0 },
        &mut Echo,
        &normalizer,
        5,
        100,
        EpisodeNoise::default(),
    )
    .unwrap();
    assert_close1("clean return", ret0, clean);
}
