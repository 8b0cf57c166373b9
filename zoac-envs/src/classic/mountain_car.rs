//! `MountainCarContinuous-v0`: Gymnasium's continuous mountain car, in pure Rust.

use super::{
    check_finite_setting, check_time_limit, initial_rng, rng_from_words, rng_words, scalar_action,
    snapshot_bool, truncated, uniform,
};
use crate::error::{EnvError, check_finite, check_len};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Env, EnvSnapshot, Step};

const ID: &str = "MountainCarContinuous-v0";
/// Tag in `EnvSnapshot::ints[0]` ("MCAR").
const SNAPSHOT_TAG: u64 = 0x4D43_4152;
const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.45;
const POWER: f64 = 0.0015;

/// A Python float constant as numpy 2 sees it next to a `float32` value: rounded to `f32`.
#[inline]
fn as_f32(x: f64) -> f64 {
    f64::from(x as f32)
}

/// The dtype of the stored state, which decides the arithmetic of the next step.
///
/// Gymnasium stores a `float64` state at reset and a `float32` state after every step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StateDtype {
    /// `float64`, as right after reset.
    F64,
    /// `float32`, as after any step (values are rounded to `f32` when set).
    F32,
}

/// Settings of [`MountainCarContinuous`]: Gymnasium's constructor argument, its reset options
/// and the time limit, each at Gymnasium's default.
///
/// | field | default | meaning | valid |
/// |---|---|---|---|
/// | `goal_velocity` | 0.0 | the velocity needed at the goal (Gymnasium kwarg `goal_velocity`) | finite |
/// | `reset_low` | -0.6 | lower bound of the start position (reset option `low`) | finite, ≤ `reset_high` |
/// | `reset_high` | -0.4 | upper bound of the start position (reset option `high`) | finite |
/// | `max_episode_steps` | `Some(999)` | time limit (TimeLimit wrapper); `None` = none | ≥ 1 |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MountainCarContinuousConfig {
    /// The episode terminates once `position >= 0.45` and `velocity >= goal_velocity`.
    pub goal_velocity: f64,
    /// Lower bound of the uniform start position.
    pub reset_low: f64,
    /// Upper bound of the uniform start position.
    pub reset_high: f64,
    /// Steps after which `truncated` is set; `None` for no limit.
    pub max_episode_steps: Option<usize>,
}

impl Default for MountainCarContinuousConfig {
    fn default() -> Self {
        MountainCarContinuousConfig {
            goal_velocity: 0.0,
            reset_low: -0.6,
            reset_high: -0.4,
            max_episode_steps: Some(999),
        }
    }
}

impl MountainCarContinuousConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`EnvError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), EnvError> {
        check_finite_setting("goal_velocity", self.goal_velocity)?;
        check_finite_setting("reset_low", self.reset_low)?;
        check_finite_setting("reset_high", self.reset_high)?;
        if self.reset_low > self.reset_high {
            return Err(EnvError::invalid(
                "reset_low",
                self.reset_low,
                "must be <= reset_high",
            ));
        }
        check_time_limit(self.max_episode_steps)
    }

    /// Sets `goal_velocity`.
    pub fn with_goal_velocity(mut self, goal_velocity: f64) -> Self {
        self.goal_velocity = goal_velocity;
        self
    }

    /// Sets `max_episode_steps`.
    pub fn with_max_episode_steps(mut self, limit: Option<usize>) -> Self {
        self.max_episode_steps = limit;
        self
    }
}

/// Gymnasium's `MountainCarContinuous-v0` (classic control), bit-exact to Gymnasium 1.4.0
/// under numpy 2.
///
/// A car is placed at the bottom of a sinusoidal valley; its engine is too weak to climb the
/// right hill directly, so it must build momentum by rocking back and forth, and reach the
/// flag at position 0.45 on the right hilltop.
///
/// # Action Space
/// `Box(-1.0, 1.0, (1,), float32)`: the engine force, rounded to `f32`. The dynamics use it
/// clipped to [-1, 1]; the reward uses it unclipped.
///
/// # Observation Space
/// `Box([-1.2, -0.07], [0.6, 0.07], (2,), float32)`: `[position, velocity]`, the `float32`
/// state (written to the caller's buffer as `f64`).
///
/// # Rewards
/// `-0.1·a²` every step (unclipped action, in `f64`), plus 100 on the step that reaches the
/// goal.
///
/// Dynamics: `v ← clip(v + force·0.0015 − 0.0025·cos(3p), ±0.07)`, `p ← clip(p + v, -1.2, 0.6)`,
/// and `v ← 0` when `p = -1.2` and `v < 0` (an inelastic wall on the left only). Like Gymnasium,
/// the state is `float64` after reset and `float32` after every step, and the arithmetic
/// follows numpy 2's promotion rules: the first step runs in `f64` with an `f32` increment,
/// later steps in `f32` (comparisons against `f32`-rounded constants, the cosine in `f64` of an
/// `f32` argument); an out-of-range action makes the increment `f64`, since Gymnasium then
/// clips it to a Python float. See [`StateDtype`].
///
/// # Starting State
/// Position ~ U(reset_low, reset_high) (default U(-0.6, -0.4)), velocity 0, from the task's
/// own [`ZRng`], reseeded by `reset(Some(seed))`.
///
/// # Episode End
/// Terminated when `position >= 0.45` and `velocity >= goal_velocity`. Truncated after
/// `max_episode_steps` (default 999) steps.
///
/// # Arguments
/// See [`MountainCarContinuousConfig`]: `goal_velocity` (default 0), the reset bounds
/// `reset_low`/`reset_high` (Gymnasium's reset options `low`/`high`), `max_episode_steps`
/// (default 999). Gymnasium's `render_mode` has no counterpart (no rendering).
///
/// # Version History
/// * v0: initial version release (Gymnasium's current and only version).
#[derive(Clone, Debug)]
pub struct MountainCarContinuous {
    config: MountainCarContinuousConfig,
    position: f64,
    velocity: f64,
    /// The stored state is `float32` (after a step) rather than `float64` (after reset).
    f32_state: bool,
    elapsed: usize,
    started: bool,
    rng: ZRng,
}

impl Default for MountainCarContinuous {
    /// The task with Gymnasium's defaults.
    fn default() -> Self {
        Self::build(MountainCarContinuousConfig::default())
    }
}

/// A number together with the dtype it has in Gymnasium's step (numpy `float32`, or a Python
/// or numpy `float64`): it decides how the number is compared with Python constants.
#[derive(Clone, Copy)]
struct Num {
    x: f64,
    f32: bool,
}

impl Num {
    /// The constant `c` as numpy compares it with this number.
    #[inline]
    fn cmp_const(self, c: f64) -> f64 {
        if self.f32 { as_f32(c) } else { c }
    }
}

impl MountainCarContinuous {
    /// The task id, as registered in Gymnasium.
    pub const ID: &'static str = ID;

    /// Makes the task.
    ///
    /// # Errors
    /// An invalid setting (see [`MountainCarContinuousConfig::validate`]).
    pub fn new(config: MountainCarContinuousConfig) -> Result<Self, EnvError> {
        config.validate()?;
        Ok(Self::build(config))
    }

    fn build(config: MountainCarContinuousConfig) -> Self {
        MountainCarContinuous {
            config,
            position: 0.0,
            velocity: 0.0,
            f32_state: false,
            elapsed: 0,
            started: false,
            rng: initial_rng(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &MountainCarContinuousConfig {
        &self.config
    }

    /// The state `[position, velocity]` (Gymnasium's `env.unwrapped.state`).
    pub fn state(&self) -> [f64; 2] {
        [self.position, self.velocity]
    }

    /// The dtype of the stored state.
    pub fn state_dtype(&self) -> StateDtype {
        if self.f32_state {
            StateDtype::F32
        } else {
            StateDtype::F64
        }
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.elapsed
    }

    /// Sets the state `[position, velocity]` with its dtype (like assigning
    /// `env.unwrapped.state` in Gymnasium; [`StateDtype::F32`] rounds the values to `f32`) and
    /// writes the matching observation. The step count is kept; a task never reset counts as
    /// reset.
    ///
    /// # Errors
    /// A non-finite state or a wrong `obs` length.
    pub fn set_state(
        &mut self,
        state: [f64; 2],
        dtype: StateDtype,
        obs: &mut [f64],
    ) -> Result<(), EnvError> {
        check_len("obs", 2, obs.len())?;
        let [p, v] = state;
        let f32_state = dtype == StateDtype::F32;
        let stored = if f32_state {
            [as_f32(p), as_f32(v)]
        } else {
            [p, v]
        };
        // Checked after rounding: a finite f64 beyond the f32 range would become infinite.
        check_finite("state", &stored)?;
        self.f32_state = f32_state;
        [self.position, self.velocity] = stored;
        self.started = true;
        self.write_obs(obs);
        Ok(())
    }

    #[inline]
    fn write_obs(&self, obs: &mut [f64]) {
        for (o, v) in obs.iter_mut().zip([self.position, self.velocity]) {
            *o = as_f32(v);
        }
    }

    fn try_reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        check_len("obs", 2, obs.len())?;
        self.started = false;
        if let Some(seed) = seed {
            self.rng = ZRng::seed_from_u64(seed);
        }
        self.position = uniform(&mut self.rng, self.config.reset_low, self.config.reset_high);
        self.velocity = 0.0;
        self.f32_state = false;
        self.elapsed = 0;
        self.write_obs(obs);
        // Finite settings beyond the f32 range give an infinite float32 observation.
        check_finite("reset observation (reset_low, reset_high)", obs)?;
        self.started = true;
        Ok(())
    }

    /// One step of the physics with Gymnasium's dtypes: the new (unrounded) position and
    /// velocity and the terminated flag.
    fn physics(&self, a: f32) -> (f64, f64, bool) {
        let (p, v, f32_state) = (self.position, self.velocity, self.f32_state);

        // `math.cos(3 * position)`: `3 * position` is float32 once the state is.
        let arg = if f32_state {
            f64::from(3.0f32 * (p as f32))
        } else {
            3.0 * p
        };
        let gravity = 0.0025 * arg.cos();

        // `velocity += force * power - 0.0025 * cos(..)`. `min(max(a, -1.0), 1.0)` keeps the
        // float32 action when it is in range (float32 increment) and yields a Python float
        // otherwise (float64 increment).
        let velocity = if (-1.0..=1.0).contains(&a) {
            let increment = a * (POWER as f32) - (gravity as f32);
            if f32_state {
                f64::from((v as f32) + increment)
            } else {
                v + f64::from(increment)
            }
        } else {
            let force = if a > 1.0 { 1.0 } else { -1.0 };
            let increment = force * POWER - gravity;
            if f32_state {
                f64::from((v as f32) + (increment as f32))
            } else {
                v + increment
            }
        };
        let mut vel = Num {
            x: velocity,
            f32: f32_state,
        };
        if vel.x > vel.cmp_const(MAX_SPEED) {
            vel = Num {
                x: MAX_SPEED,
                f32: false,
            };
        }
        if vel.x < vel.cmp_const(-MAX_SPEED) {
            vel = Num {
                x: -MAX_SPEED,
                f32: false,
            };
        }

        // `position += velocity` (float32 once the state is: a Python float is rounded first).
        let mut pos = Num {
            x: if f32_state {
                f64::from((p as f32) + (vel.x as f32))
            } else {
                p + vel.x
            },
            f32: f32_state,
        };
        if pos.x > pos.cmp_const(MAX_POSITION) {
            pos = Num {
                x: MAX_POSITION,
                f32: false,
            };
        }
        if pos.x < pos.cmp_const(MIN_POSITION) {
            pos = Num {
                x: MIN_POSITION,
                f32: false,
            };
        }
        if pos.x == pos.cmp_const(MIN_POSITION) && vel.x < 0.0 {
            vel = Num { x: 0.0, f32: false };
        }

        let terminated = pos.x >= pos.cmp_const(GOAL_POSITION)
            && vel.x >= vel.cmp_const(self.config.goal_velocity);
        (pos.x, vel.x, terminated)
    }

    fn try_step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step, EnvError> {
        let a = scalar_action(action)?;
        check_len("obs", 2, obs.len())?;
        if !self.started {
            return Err(EnvError::NotReset);
        }
        let (position, velocity, terminated) = self.physics(a);
        // `reward = (100.0 if terminated else 0) - math.pow(action[0], 2) * 0.1`.
        let a64 = f64::from(a);
        let bonus = if terminated { 100.0 } else { 0.0 };
        let reward = bonus - a64 * a64 * 0.1;
        if !reward.is_finite() {
            return Err(EnvError::NonFinite {
                what: "reward",
                index: 0,
                value: reward,
            });
        }

        // `self.state = np.array([position, velocity], dtype=np.float32)`.
        self.position = as_f32(position);
        self.velocity = as_f32(velocity);
        self.f32_state = true;
        self.elapsed = self.elapsed.saturating_add(1);
        self.write_obs(obs);
        Ok(Step {
            reward,
            terminated,
            truncated: truncated(self.config.max_episode_steps, self.elapsed),
        })
    }

    fn try_restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let bad = |reason: String| EnvError::BadSnapshot { task: ID, reason };
        let (reals, ints) = (&snapshot.reals, &snapshot.ints);
        let (&[position, velocity], &[tag, elapsed, started, f32_state, ref words @ ..]) =
            (reals.as_slice(), ints.as_slice())
        else {
            return Err(bad(format!(
                "expected 2 reals and 8 ints, got {} reals and {} ints",
                reals.len(),
                ints.len()
            )));
        };
        if tag != SNAPSHOT_TAG {
            return Err(bad(format!("tag {tag:#x} is not MountainCarContinuous's")));
        }
        check_finite("state", &[position, velocity])?;
        let started = snapshot_bool(ID, "started", started)?;
        let f32_state = snapshot_bool(ID, "float32 state", f32_state)?;
        let elapsed = usize::try_from(elapsed).map_err(|_| bad(format!("step count {elapsed}")))?;
        let rng = rng_from_words(ID, words)?;
        self.position = position;
        self.velocity = velocity;
        self.f32_state = f32_state;
        self.elapsed = elapsed;
        self.started = started;
        self.rng = rng;
        Ok(())
    }
}

impl Env for MountainCarContinuous {
    fn obs_dim(&self) -> usize {
        2
    }
    fn act_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::uniform(1, -1.0, 1.0)
    }
    fn observation_space(&self) -> BoxSpace {
        // Gymnasium's float32 bounds, widened.
        BoxSpace {
            low: vec![as_f32(MIN_POSITION), as_f32(-MAX_SPEED)],
            high: vec![as_f32(MAX_POSITION), as_f32(MAX_SPEED)],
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
            reals: vec![self.position, self.velocity],
            ints: vec![
                SNAPSHOT_TAG,
                self.elapsed as u64,
                u64::from(self.started),
                u64::from(self.f32_state),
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

    #[test]
    fn rejects_bad_config() {
        let c = MountainCarContinuousConfig {
            reset_low: -0.3,
            ..MountainCarContinuousConfig::default()
        };
        let e = MountainCarContinuous::new(c).unwrap_err().to_string();
        assert!(e.contains("reset_low") && e.contains("-0.3"), "{e}");
        let c = MountainCarContinuousConfig::default().with_goal_velocity(f64::INFINITY);
        assert!(MountainCarContinuous::new(c).is_err());
        // Finite start bounds beyond the f32 range: the reset reports the infinite float32
        // observation, and no step follows.
        let mut m = MountainCarContinuous::new(MountainCarContinuousConfig {
            reset_low: -1e39,
            reset_high: -1e39,
            ..MountainCarContinuousConfig::default()
        })
        .unwrap();
        let mut obs = [0.0; 2];
        let e = m.reset(Some(0), &mut obs).unwrap_err().to_string();
        assert!(e.contains("reset_low"), "{e}");
        assert!(m.step(&[0.0], &mut obs).is_err());
    }

    #[test]
    fn left_wall_stops_the_car() {
        let mut env = MountainCarContinuous::default();
        let mut obs = [0.0; 2];
        env.set_state([-1.19, -0.05], StateDtype::F32, &mut obs)
            .unwrap();
        let step = env.step(&[-1.0], &mut obs).unwrap();
        assert_eq!(obs[0], as_f32(MIN_POSITION));
        assert_eq!(obs[1], 0.0);
        assert!(!step.terminated);
        assert_eq!(step.reward, -0.1);
    }
}
