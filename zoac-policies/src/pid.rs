//! [`Pid`]: one PID controller per action channel.

use crate::error::{PolicyError, Result, check_len};
use crate::util::{check_act, check_bounds, check_dim, copy_params_in, copy_params_out};
use serde::{Deserialize, Serialize};
use zoac_core::{BoxSpace, Parameterized, Policy};

/// The measurement and setpoint of one action channel: `y = Σ_k weights[k] · s[obs[k]]`,
/// error `e = setpoint − y`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidChannel {
    /// Observation indices summed into the measurement (at least one).
    pub obs: Vec<usize>,
    /// Weights of those entries; empty means all 1.
    pub weights: Vec<f64>,
    /// The setpoint `r` (in the units of the observation the policy sees, i.e. normalized
    /// units when the engine normalizes observations).
    pub setpoint: f64,
}

impl Default for PidChannel {
    fn default() -> Self {
        PidChannel {
            obs: vec![0],
            weights: Vec::new(),
            setpoint: 0.0,
        }
    }
}

/// Options of a [`Pid`] policy.
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `channels` | `[]` | one [`PidChannel`] per action; empty: channel `j` measures observation `j mod obs_dim` with setpoint 0 | `act_dim` entries or none |
/// | `dt` | `1.0` | time step of the integral and the derivative (set the task's control step to get gains in physical units) | finite, > 0 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidConfig {
    /// One channel per action (or none for the default).
    pub channels: Vec<PidChannel>,
    /// Time step.
    pub dt: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        PidConfig {
            channels: Vec::new(),
            dt: 1.0,
        }
    }
}

/// A measurement term after validation.
#[derive(Clone, Debug, PartialEq)]
struct Term {
    index: usize,
    weight: f64,
}

/// One PID controller per action channel `j`:
///
/// ```text
/// e_t = r_j − y_t,           y_t = Σ_k w_k s_t[i_k]
/// I_t = I_{t−1} + e_t · dt   (with anti-windup, see below)
/// D_t = −(y_t − y_{t−1}) / dt   (derivative on the measurement; 0 at the first step)
/// a_j = clamp(kp·e_t + ki·I_t + kd·D_t, low_j, high_j)
/// ```
///
/// **Parameters**: `[kp, ki, kd]` per channel, channel after channel: `3 · act_dim`, zero at
/// construction. Gains may have any sign (the optimizer does not know the plant's sign), so
/// parameters are used as given.
///
/// **Derivative on the measurement**: the derivative term differentiates `−y`, not `e`, so a
/// setpoint change gives no derivative kick.
///
/// **Anti-windup** (conditional integration with a clamp): when the new error would drive the
/// output further past a bound, the integral grows only until the output just reaches that
/// bound (and never shrinks for it); an error that drives the output back is always
/// integrated. So a long saturation does not wind the integral up, and the output leaves the
/// bound as soon as the error changes sign. (With `ki = 0` the integral is plain.)
///
/// **Output saturation**: each action is clamped to the bounds given at construction (an
/// infinite bound does not clamp).
///
/// [`reset`](Policy::reset) clears the integrals and the previous measurements; the rollout
/// calls it at the start of every episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Pid {
    obs_dim: usize,
    act_dim: usize,
    dt: f64,
    /// Measurement terms of every channel, flattened; `term_end[j]` ends channel `j`'s.
    terms: Vec<Term>,
    term_end: Vec<usize>,
    setpoints: Vec<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
    gains: Vec<f64>,
    integral: Vec<f64>,
    prev_y: Vec<f64>,
    has_prev: bool,
}

impl Pid {
    /// A PID policy with zero gains.
    ///
    /// # Errors
    /// A zero dimension, a channel count other than `act_dim` (or 0), a channel with no
    /// observation, an observation index out of range, weights of the wrong length or not
    /// finite, a non-finite setpoint, `dt` not finite and positive, bad bounds.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        bounds: &BoxSpace,
        config: &PidConfig,
    ) -> Result<Self> {
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        check_bounds(bounds, act_dim, false)?;
        crate::util::checked_count("act_dim", 3, act_dim, 0)?;
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(PolicyError::invalid(
                "dt",
                config.dt,
                "must be finite and > 0",
            ));
        }
        let channels: Vec<PidChannel> = if config.channels.is_empty() {
            (0..act_dim)
                .map(|j| PidChannel {
                    obs: vec![j % obs_dim],
                    ..PidChannel::default()
                })
                .collect()
        } else {
            check_len("channels", act_dim, config.channels.len())?;
            config.channels.clone()
        };
        let mut terms = Vec::new();
        let mut term_end = Vec::with_capacity(act_dim);
        let mut setpoints = Vec::with_capacity(act_dim);
        for ch in &channels {
            if ch.obs.is_empty() {
                return Err(PolicyError::invalid(
                    "channels.obs",
                    "[]",
                    "each channel needs at least one observation index",
                ));
            }
            if !ch.weights.is_empty() {
                check_len("channels.weights", ch.obs.len(), ch.weights.len())?;
            }
            if let Some(w) = ch.weights.iter().find(|w| !w.is_finite()) {
                return Err(PolicyError::invalid(
                    "channels.weights",
                    w,
                    "must be finite",
                ));
            }
            if !ch.setpoint.is_finite() {
                return Err(PolicyError::invalid(
                    "channels.setpoint",
                    ch.setpoint,
                    "must be finite",
                ));
            }
            for (k, &index) in ch.obs.iter().enumerate() {
                if index >= obs_dim {
                    return Err(PolicyError::invalid(
                        "channels.obs",
                        index,
                        "observation index out of range",
                    ));
                }
                let weight = ch.weights.get(k).copied().unwrap_or(1.0);
                terms.push(Term { index, weight });
            }
            term_end.push(terms.len());
            setpoints.push(ch.setpoint);
        }
        Ok(Pid {
            obs_dim,
            act_dim,
            dt: config.dt,
            terms,
            term_end,
            setpoints,
            low: bounds.low.clone(),
            high: bounds.high.clone(),
            gains: vec![0.0; 3 * act_dim],
            integral: vec![0.0; act_dim],
            prev_y: vec![0.0; act_dim],
            has_prev: false,
        })
    }

    /// Number of parameters: `3 · act_dim`.
    pub fn count(act_dim: usize) -> usize {
        act_dim.saturating_mul(3)
    }

    /// The integral state per channel.
    pub fn integral(&self) -> &[f64] {
        &self.integral
    }
}

impl Parameterized for Pid {
    fn num_params(&self) -> usize {
        self.gains.len()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac_core::Result<()> {
        copy_params_out(&self.gains, out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac_core::Result<()> {
        copy_params_in(&mut self.gains, params)
    }
}

impl Policy for Pid {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.obs_dim, self.act_dim, obs, action)?;
        // A NaN would stay in the integral for the rest of the episode.
        zoac_core::error::check_finite("observation", obs)?;
        let dt = self.dt;
        let mut start = 0;
        for (j, a) in action.iter_mut().enumerate() {
            let end = self.term_end.get(j).copied().unwrap_or(start);
            let y: f64 = self
                .terms
                .get(start..end)
                .unwrap_or(&[])
                .iter()
                .map(|t| t.weight * obs.get(t.index).copied().unwrap_or(0.0))
                .sum();
            start = end;
            let (kp, ki, kd) = match self.gains.get(3 * j..3 * j + 3) {
                Some(&[kp, ki, kd]) => (kp, ki, kd),
                _ => (0.0, 0.0, 0.0),
            };
            let r = self.setpoints.get(j).copied().unwrap_or(0.0);
            let lo = self.low.get(j).copied().unwrap_or(f64::NEG_INFINITY);
            let hi = self.high.get(j).copied().unwrap_or(f64::INFINITY);
            let (Some(integral), Some(prev)) = (self.integral.get_mut(j), self.prev_y.get_mut(j))
            else {
                continue;
            };
            let e = r - y;
            let d = if self.has_prev {
                -(y - *prev) / dt
            } else {
                0.0
            };
            *prev = y;
            let p_part = kp * e + kd * d;
            let candidate = *integral + e * dt;
            if ki != 0.0 {
                // Work with the integral's contribution c = ki·I to the output.
                let c = ki * *integral;
                let c_new = ki * candidate;
                if p_part + c_new > hi && c_new > c {
                    // Saturating upwards: grow only until the output reaches the bound.
                    *integral = c.max(hi - p_part) / ki;
                } else if p_part + c_new < lo && c_new < c {
                    *integral = c.min(lo - p_part) / ki;
                } else {
                    *integral = candidate;
                }
            } else {
                *integral = candidate;
            }
            *a = (p_part + ki * *integral).clamp(lo, hi);
        }
        self.has_prev = true;
        Ok(())
    }
    fn reset(&mut self) {
        self.integral.iter_mut().for_each(|x| *x = 0.0);
        self.prev_y.iter_mut().for_each(|x| *x = 0.0);
        self.has_prev = false;
    }
    /// Integrators, previous measurements and the "has previous" flag (1 or 0), so a
    /// checkpoint taken mid-episode continues exactly.
    fn episode_state(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(2 * self.integral.len() + 1);
        s.extend_from_slice(&self.integral);
        s.extend_from_slice(&self.prev_y);
        s.push(if self.has_prev { 1.0 } else { 0.0 });
        s
    }
    fn set_episode_state(&mut self, state: &[f64]) -> zoac_core::Result<()> {
        let (ni, np) = (self.integral.len(), self.prev_y.len());
        zoac_core::error::check_len("pid episode state", ni + np + 1, state.len())?;
        zoac_core::error::check_finite("pid episode state", state)?;
        self.integral.copy_from_slice(&state[..ni]);
        self.prev_y.copy_from_slice(&state[ni..ni + np]);
        self.has_prev = state[ni + np] != 0.0;
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_channel(kp: f64, ki: f64, kd: f64, dt: f64) -> Pid {
        let cfg = PidConfig {
            channels: vec![PidChannel {
                obs: vec![0, 1],
                weights: vec![1.0, 2.0],
                setpoint: 1.0,
            }],
            dt,
        };
        let mut p = Pid::new(2, 1, &BoxSpace::uniform(1, -1.0, 1.0), &cfg).unwrap();
        p.set_params(&[kp, ki, kd]).unwrap();
        p
    }

    #[test]
    fn hand_computed_steps() {
        let mut p = one_channel(0.5, 0.2, 0.1, 0.5);
        let mut a = [0.0];
        // y = 0.2 + 2·0.1 = 0.4, e = 0.6, I = 0.3, D = 0 (first step).
        p.act(&[0.2, 0.1], &mut a).unwrap();
        assert!((a[0] - (0.5 * 0.6 + 0.2 * 0.3)).abs() < 1e-12);
        // y = 0.6, e = 0.4, I = 0.3 + 0.2 = 0.5, D = −(0.6 − 0.4)/0.5 = −0.4.
        p.act(&[0.4, 0.1], &mut a).unwrap();
        assert!((a[0] - (0.5 * 0.4 + 0.2 * 0.5 + 0.1 * -0.4)).abs() < 1e-12);
    }

    #[test]
    fn output_saturates() {
        let mut p = one_channel(10.0, 0.0, 0.0, 1.0);
        let mut a = [0.0];
        p.act(&[-5.0, 0.0], &mut a).unwrap();
        assert_eq!(a, [1.0]);
        p.act(&[5.0, 0.0], &mut a).unwrap();
        assert_eq!(a, [-1.0]);
    }

    #[test]
    fn anti_windup_stops_the_integral() {
        // Pure I controller, error 10 for 100 steps: the output saturates at 1 after a step;
        // without anti-windup I would reach 1000.
        let mut p = one_channel(0.0, 1.0, 0.0, 1.0);
        let mut a = [0.0];
        for _ in 0..100 {
            p.act(&[-9.0, 0.0], &mut a).unwrap();
        }
        assert_eq!(a, [1.0]);
        assert!(
            (p.integral()[0] - 1.0).abs() < 1e-12,
            "integral {}",
            p.integral()[0]
        );
        // Error turns negative: the output leaves saturation at once.
        p.act(&[1.5, 0.0], &mut a).unwrap();
        assert!(a[0] < 1.0, "{a:?}");
    }

    #[test]
    fn derivative_is_on_the_measurement() {
        // Only kd: a setpoint change gives no kick, a measurement change does.
        let mk = |setpoint| {
            let cfg = PidConfig {
                channels: vec![PidChannel {
                    obs: vec![0],
                    weights: vec![],
                    setpoint,
                }],
                dt: 0.1,
            };
            let mut p = Pid::new(1, 1, &BoxSpace::uniform(1, -100.0, 100.0), &cfg).unwrap();
            p.set_params(&[0.0, 0.0, 1.0]).unwrap();
            p
        };
        let (mut p, mut q) = (mk(0.0), mk(5.0));
        let (mut a, mut b) = ([0.0], [0.0]);
        for s in [0.3, 0.3, 0.5] {
            p.act(&[s], &mut a).unwrap();
            q.act(&[s], &mut b).unwrap();
            assert_eq!(a, b, "the setpoint does not enter the derivative");
        }
        // Last step: y went 0.3 → 0.5 in 0.1: D = −2.
        assert!((a[0] + 2.0).abs() < 1e-12);
    }

    #[test]
    fn episode_state_round_trips() {
        let mut p = one_channel(0.3, 0.1, 1.0, 1.0);
        let mut a = [0.0];
        for s in [0.1, 0.5, -0.3] {
            p.act(&[s, 0.0], &mut a).unwrap();
        }
        let mut q = p.clone();
        q.reset();
        q.set_episode_state(&p.episode_state()).unwrap();
        let (mut x, mut y) = ([0.0], [0.0]);
        for s in [0.2, -0.4, 0.9] {
            p.act(&[s, 0.0], &mut x).unwrap();
            q.act(&[s, 0.0], &mut y).unwrap();
            assert_eq!(x, y);
        }
        assert!(q.set_episode_state(&[1.0]).is_err());
    }

    #[test]
    fn a_nan_observation_is_refused_not_integrated() {
        let mut p = one_channel(0.3, 0.1, 1.0, 1.0);
        let mut a = [0.0];
        p.act(&[0.1, 0.0], &mut a).unwrap();
        let before = p.integral()[0];
        let e = p.act(&[f64::NAN, 0.0], &mut a).unwrap_err().to_string();
        assert!(e.contains("non-finite observation"), "{e}");
        assert_eq!(p.integral()[0], before);
    }

    #[test]
    fn a_normalized_pid_keeps_its_episode_state() {
        use crate::NormalizedPolicy;
        let norm = zoac_core::ObsNormalizer::identity(2, true, 10.0);
        let mut p = NormalizedPolicy::new(one_channel(0.3, 0.1, 1.0, 1.0), norm).unwrap();
        let mut a = [0.0];
        for s in [0.1, 0.5, -0.3] {
            p.act(&[s, 0.0], &mut a).unwrap();
        }
        let state = p.episode_state();
        assert!(
            !state.is_empty(),
            "the wrapper forwards the PID's integrators"
        );
        let mut q = p.clone();
        q.reset();
        q.set_episode_state(&state).unwrap();
        let (mut x, mut y) = ([0.0], [0.0]);
        p.act(&[0.2, 0.0], &mut x).unwrap();
        q.act(&[0.2, 0.0], &mut y).unwrap();
        assert_eq!(x, y);
    }

    #[test]
    fn reset_clears_state() {
        let mut p = one_channel(0.0, 0.1, 1.0, 1.0);
        let mut fresh = p.clone();
        let mut a = [0.0];
        for s in [0.1, 0.5, -0.3] {
            p.act(&[s, 0.0], &mut a).unwrap();
        }
        assert!(p.integral()[0] != 0.0);
        p.reset();
        assert_eq!(p.integral()[0], 0.0);
        let mut b = [0.0];
        p.act(&[0.2, 0.0], &mut a).unwrap();
        fresh.act(&[0.2, 0.0], &mut b).unwrap();
        assert_eq!(a, b, "after reset it acts as a fresh controller");
    }

    #[test]
    fn refuses_bad_config() {
        let b = BoxSpace::uniform(1, -1.0, 1.0);
        let bad = |cfg: PidConfig| Pid::new(2, 1, &b, &cfg).is_err();
        assert!(bad(PidConfig {
            dt: 0.0,
            ..PidConfig::default()
        }));
        let ch = |obs: Vec<usize>, weights: Vec<f64>| PidConfig {
            channels: vec![PidChannel {
                obs,
                weights,
                setpoint: 0.0,
            }],
            dt: 1.0,
        };
        assert!(bad(ch(vec![2], vec![])));
        assert!(bad(ch(vec![], vec![])));
        assert!(bad(ch(vec![0, 1], vec![1.0])));
        assert!(bad(ch(vec![0], vec![f64::NAN])));
        assert!(!bad(ch(vec![0, 1], vec![])));
        assert!(Pid::new(2, 2, &BoxSpace::uniform(2, -1.0, 1.0), &ch(vec![0], vec![])).is_err());
    }
}
