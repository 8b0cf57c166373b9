//! `Pendulum-v1`: Gymnasium's inverted pendulum swing-up, in pure Rust.

use super::{
    check_finite_setting, check_time_limit, initial_rng, rng_from_words, rng_words, scalar_action,
    snapshot_bool, truncated, uniform,
};
use crate::error::{EnvError, check_finite, check_len};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Env, EnvSnapshot, Step};

const ID: &str = "Pendulum-v1";
/// Tag in `EnvSnapshot::ints[0]` ("PEND").
const SNAPSHOT_TAG: u64 = 0x5045_4E44;
const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;

/// Settings of [`Pendulum`]: Gymnasium's constructor arguments, its reset options and the time
/// limit, each at Gymnasium's default.
///
/// | field | default | meaning | valid |
/// |---|---|---|---|
/// | `g` | 10.0 | gravitational acceleration (Gymnasium kwarg `g`) | finite |
/// | `x_init` | π | reset bound of the angle: θ ~ U(-x_init, x_init) (reset option `x_init`) | finite, ≥ 0 |
/// | `y_init` | 1.0 | reset bound of the angular velocity: θ̇ ~ U(-y_init, y_init) (reset option `y_init`) | finite, ≥ 0 |
/// | `max_episode_steps` | `Some(200)` | time limit (TimeLimit wrapper); `None` = none | ≥ 1 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PendulumConfig {
    /// Gravitational acceleration, m/s².
    pub g: f64,
    /// Reset bound of the angle θ (radians).
    pub x_init: f64,
    /// Reset bound of the angular velocity θ̇ (rad/s).
    pub y_init: f64,
    /// Steps after which `truncated` is set; `None` for no limit.
    pub max_episode_steps: Option<usize>,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        PendulumConfig {
            g: 10.0,
            x_init: PI,
            y_init: 1.0,
            max_episode_steps: Some(200),
        }
    }
}

impl PendulumConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`EnvError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), EnvError> {
        check_finite_setting("g", self.g)?;
        for (field, x) in [("x_init", self.x_init), ("y_init", self.y_init)] {
            check_finite_setting(field, x)?;
            if x < 0.0 {
                return Err(EnvError::invalid(field, x, "must be >= 0"));
            }
        }
        check_time_limit(self.max_episode_steps)
    }

    /// Sets `g`.
    pub fn with_g(mut self, g: f64) -> Self {
        self.g = g;
        self
    }

    /// Sets `max_episode_steps`.
    pub fn with_max_episode_steps(mut self, limit: Option<usize>) -> Self {
        self.max_episode_steps = limit;
        self
    }
}

/// Gymnasium's `Pendulum-v1` (classic control), bit-exact to Gymnasium 1.4.0 under numpy 2.
///
/// The inverted pendulum swing-up problem: a pendulum is attached at one end to a fixed point,
/// the other end is free. It starts in a random position; the goal is to swing it up and keep
/// it upright (θ = 0) by applying a torque at the free end.
///
/// # Action Space
/// `Box(-2.0, 2.0, (1,), float32)`: the torque. The action is rounded to `f32`, then clipped
/// to [-2, 2].
///
/// # Observation Space
/// `Box([-1, -1, -8], [1, 1, 8], (3,), float32)`: `[cos θ, sin θ, θ̇]`, each rounded to `f32`
/// (and written to the caller's buffer as `f64`).
///
/// # Rewards
/// `r = -(wrap(θ)² + 0.1·θ̇² + 0.001·u²)` with the **pre-step** state, `wrap` mapping into
/// [-π, π) and `u` the clipped torque. The minimum is about -16.27, the maximum 0.
/// As in Gymnasium with a `float32` action, `0.001·u²` and the `3·u` of the dynamics are
/// computed in `f32`, everything else in `f64`.
///
/// Dynamics (semi-implicit Euler, dt = 0.05, m = l = 1):
/// `θ̇' = clip(θ̇ + (3g/2·sin θ + 3u)·dt, -8, 8)`, `θ' = θ + θ̇'·dt`. θ is not wrapped in the
/// state.
///
/// # Starting State
/// θ ~ U(-x_init, x_init) (default ±π), θ̇ ~ U(-y_init, y_init) (default ±1), from the task's
/// own [`ZRng`], reseeded by `reset(Some(seed))`.
///
/// # Episode End
/// Never terminates. Truncated after `max_episode_steps` (default 200) steps.
///
/// # Arguments
/// See [`PendulumConfig`]: `g` (default 10.0), the reset bounds `x_init`/`y_init` (Gymnasium's
/// reset options), `max_episode_steps` (default 200). Gymnasium's `render_mode` has no
/// counterpart (no rendering).
///
/// # Version History
/// * v1: simplified the math (Gymnasium's current version).
/// * v0: initial version.
#[derive(Clone, Debug)]
pub struct Pendulum {
    config: PendulumConfig,
    /// `3g/(2l)` as Gymnasium computes it.
    gravity_coeff: f64,
    theta: f64,
    theta_dot: f64,
    elapsed: usize,
    started: bool,
    rng: ZRng,
}

impl Default for Pendulum {
    /// The task with Gymnasium's defaults.
    fn default() -> Self {
        Self::build(PendulumConfig::default())
    }
}

impl Pendulum {
    /// The task id, as registered in Gymnasium.
    pub const ID: &'static str = ID;

    /// Makes the task.
    ///
    /// # Errors
    /// An invalid setting (see [`PendulumConfig::validate`]).
    pub fn new(config: PendulumConfig) -> Result<Self, EnvError> {
        config.validate()?;
        Ok(Self::build(config))
    }

    fn build(config: PendulumConfig) -> Self {
        // Gymnasium: `3 * g / (2 * l)` with l = 1.0, in Python floats.
        let gravity_coeff = 3.0 * config.g / (2.0 * 1.0);
        Pendulum {
            config,
            gravity_coeff,
            theta: 0.0,
            theta_dot: 0.0,
            elapsed: 0,
            started: false,
            rng: initial_rng(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &PendulumConfig {
        &self.config
    }

    /// The state `[θ, θ̇]` (Gymnasium's `env.unwrapped.state`).
    pub fn state(&self) -> [f64; 2] {
        [self.theta, self.theta_dot]
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed
    }

    /// Sets the state `[θ, θ̇]` (like assigning `env.unwrapped.state` in Gymnasium) and writes
    /// the matching observation. The step count is kept; a task never reset counts as reset.
    ///
    /// # Errors
    /// A non-finite state or a wrong `obs` length.
    pub fn set_state(&mut self, state: [f64; 2], obs: &mut [f64]) -> Result<(), EnvError> {
        check_finite("state", &state)?;
        check_len("obs", 3, obs.len())?;
        self.theta = state[0];
        self.theta_dot = state[1];
        self.started = true;
        self.write_obs(obs);
        Ok(())
    }

    #[inline]
    fn write_obs(&self, obs: &mut [f64]) {
        let values = [
            self.theta.cos() as f32,
            self.theta.sin() as f32,
            self.theta_dot as f32,
        ];
        for (o, v) in obs.iter_mut().zip(values) {
            *o = f64::from(v);
        }
    }

    fn try_reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        check_len("obs", 3, obs.len())?;
        self.started = false;
        if let Some(seed) = seed {
            self.rng = ZRng::seed_from_u64(seed);
        }
        let (x, y) = (self.config.x_init, self.config.y_init);
        self.theta = uniform(&mut self.rng, -x, x);
        self.theta_dot = uniform(&mut self.rng, -y, y);
        self.elapsed = 0;
        self.write_obs(obs);
        // Finite bounds near f64::MAX overflow the draw (or the float32 observation).
        check_finite("reset observation (x_init, y_init)", obs)?;
        self.started = true;
        Ok(())
    }

    fn try_step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step, EnvError> {
        let a = scalar_action(action)?;
        check_len("obs", 3, obs.len())?;
        if !self.started {
            return Err(EnvError::NotReset);
        }
        let (th, thdot) = (self.theta, self.theta_dot);
        let u = a.clamp(-MAX_TORQUE, MAX_TORQUE);

        // costs = wrap(th)**2 + 0.1 * thdot**2 + 0.001 * (u**2); the last term is float32.
        let wrapped = (th + PI).rem_euclid(2.0 * PI) - PI;
        let torque_cost = f64::from((0.001f64 as f32) * (u * u));
        let cost = wrapped * wrapped + 0.1 * (thdot * thdot) + torque_cost;

        // newthdot = thdot + (3g/(2l) * sin(th) + 3/(m l^2) * u) * dt; `3.0 * u` is float32.
        let accel = self.gravity_coeff * th.sin() + f64::from(3.0f32 * u);
        let new_thdot = (thdot + accel * DT).clamp(-MAX_SPEED, MAX_SPEED);
        let new_th = th + new_thdot * DT;
        let reward = -cost;
        if !reward.is_finite() {
            return Err(EnvError::NonFinite {
                what: "reward",
                index: 0,
                value: reward,
            });
        }
        check_finite("state", &[new_th, new_thdot])?;

        self.theta = new_th;
        self.theta_dot = new_thdot;
        self.elapsed = self.elapsed.saturating_add(1);
        self.write_obs(obs);
        Ok(Step {
            reward,
            terminated: false,
            truncated: truncated(self.config.max_episode_steps, self.elapsed),
        })
    }

    fn try_restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let bad = |reason: String| EnvError::BadSnapshot { task: ID, reason };
        let (reals, ints) = (&snapshot.reals, &snapshot.ints);
        let (&[theta, theta_dot], &[tag, elapsed, started, ref words @ ..]) =
            (reals.as_slice(), ints.as_slice())
        else {
            return Err(bad(format!(
                "expected 2 reals and 7 ints, got {} reals and {} ints",
                reals.len(),
                ints.len()
            )));
        };
        if tag != SNAPSHOT_TAG {
            return Err(bad(format!("tag {tag:#x} is not Pendulum's")));
        }
        check_finite("state", &[theta, theta_dot])?;
        let started = snapshot_bool(ID, "started", started)?;
        let elapsed = usize::try_from(elapsed).map_err(|_| bad(format!("step count {elapsed}")))?;
        let rng = rng_from_words(ID, words)?;
        self.theta = theta;
        self.theta_dot = theta_dot;
        self.elapsed = elapsed;
        self.started = started;
        self.rng = rng;
        Ok(())
    }
}

impl Env for Pendulum {
    fn obs_dim(&self) -> usize {
        3
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(1, -f64::from(MAX_TORQUE), f64::from(MAX_TORQUE))
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace {
            low: vec![-1.0, -1.0, -MAX_SPEED],
            high: vec![1.0, 1.0, MAX_SPEED],
        }
    }
    fn max_episode_steps(&self) -> Option<usize> {
        self.config.max_episode_steps
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> zoac_core::Result<()> {
        Ok(self.try_reset(seed, obs)?)
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> zoac_core::Result<Step> {
        Ok(self.try_step(action, obs)?)
    }
    fn snapshot(&self) -> Option<EnvSnapshot> {
        let w = rng_words(&self.rng)?;
        Some(EnvSnapshot {
            reals: vec![self.theta, self.theta_dot],
            ints: vec![
                SNAPSHOT_TAG,
                self.elapsed as u64,
                u64::from(self.started),
                w[0],
                w[1],
                w[2],
                w[3],
            ],
        })
    }
    fn restore(&mut self, snapshot: &EnvSnapshot) -> zoac_core::Result<()> {
        Ok(self.try_restore(snapshot)?)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    /// The cost wraps θ into [−π, π): from θ = ±7 (and other angles), at rest, without torque,
    /// the reward is −wrap(θ)², with wrap(±7) = ±(7 − 2π).
    #[test]
    fn the_cost_wraps_the_angle() {
        let mut env = Pendulum::new(PendulumConfig::default()).unwrap();
        let mut obs = [0.0; 3];
        env.reset(Some(0), &mut obs).unwrap();
        for (th, wrapped) in [
            (7.0, 7.0 - 2.0 * PI),
            (-7.0, -(7.0 - 2.0 * PI)),
            (PI, -PI),
            (-PI, -PI),
            (0.5, 0.5),
            (100.0, 100.0 - 32.0 * PI),
        ] {
            env.set_state([th, 0.0], &mut obs).unwrap();
            let s = env.step(&[0.0], &mut obs).unwrap();
            let want: f64 = -(wrapped * wrapped);
            assert!(
                (s.reward - want).abs() < 1e-12 * want.abs().max(1.0),
                "θ = {th}: reward {} vs {want}",
                s.reward
            );
        }
    }

    #[test]
    fn rejects_bad_config() {
        assert!(Pendulum::new(PendulumConfig::default().with_g(f64::NAN)).is_err());
        assert!(Pendulum::new(PendulumConfig::default().with_max_episode_steps(Some(0))).is_err());
        let c = PendulumConfig {
            y_init: -1.0,
            ..PendulumConfig::default()
        };
        let e = Pendulum::new(c).unwrap_err().to_string();
        assert!(e.contains("y_init") && e.contains("-1"), "{e}");
        // Finite bounds whose draw overflows: the reset reports it, and no step follows.
        let mut p = Pendulum::new(PendulumConfig {
            x_init: 1.7e308,
            ..PendulumConfig::default()
        })
        .unwrap();
        let mut obs = [0.0; 3];
        let e = p.reset(Some(0), &mut obs).unwrap_err().to_string();
        assert!(e.contains("x_init"), "{e}");
        assert!(p.step(&[0.0], &mut obs).is_err());
    }
}
