//! InvertedPendulum-v5.

use super::Data;
use super::env::{Task, check_common, check_scale, need, size, write_info};
use crate::error::EnvError;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [InvertedPendulum-v5](InvertedPendulum), with Gymnasium's v5
/// defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"inverted_pendulum.xml"` | model |
/// | `frame_skip` | 2 | `mj_step` calls per env step (dt = 0.02 × 2 = 0.04) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `reset_noise_scale` | 0.01 | half-width of the uniform reset noise |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InvertedPendulumConfig {
    /// Model file.
    pub xml_file: String,
    /// `mj_step` calls per env step.
    pub frame_skip: usize,
    /// TimeLimit.
    pub max_episode_steps: Option<usize>,
    /// Reset noise scale.
    pub reset_noise_scale: f64,
}

impl Default for InvertedPendulumConfig {
    fn default() -> Self {
        InvertedPendulumConfig {
            xml_file: "inverted_pendulum.xml".into(),
            frame_skip: 2,
            max_episode_steps: Some(1000),
            reset_noise_scale: 0.01,
        }
    }
}

/// **InvertedPendulum-v5**: a cart on a rail with a pole hinged on it; push the cart to keep
/// the pole upright. Gymnasium's continuous cart-pole; the twin of Gymnasium 1.4.0's
/// `InvertedPendulum-v5`.
///
/// ## Action Space
/// `Box(-3, 3, (1,), float32)`: the force on the cart (gear 100).
///
/// ## Observation Space
/// 4 values: cart position, pole angle, cart velocity, pole angular velocity
/// (`qpos`, `qvel`, not clipped).
///
/// ## Rewards
/// 1 per step while the pole is up, 0 on the terminating step.
///
/// ## Info
/// Step: `reward_survive` (the reward). No reset info. See
/// [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)`, velocities `U(−s, s)`, `s = reset_noise_scale`.
///
/// ## Episode End
/// Terminated when `|pole angle| > 0.2` (strictly) or the observation is not finite.
/// Truncated at 1000 steps.
///
/// ## Arguments
/// See [`InvertedPendulumConfig`].
///
/// ## Version History
/// v5 (this): reward 0 on the terminating step, `reset_noise_scale` argument. v4: reward 1 on
/// every step, no arguments; same model and frame_skip.
#[derive(Clone, Debug)]
pub struct InvertedPendulum {
    config: InvertedPendulumConfig,
    nq: usize,
    nv: usize,
}

task_constructors!(InvertedPendulum, InvertedPendulumConfig);

// ANCHOR: inverted_pendulum_task
impl Task for InvertedPendulum {
    type Config = InvertedPendulumConfig;
    const ID: &'static str = "InvertedPendulum-v5";
    const INFO_KEYS: &'static [&'static str] = &["reward_survive"];

    config_accessors!(InvertedPendulumConfig, reset_noise = Uniform);
    fn validate(c: &InvertedPendulumConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &InvertedPendulumConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 2)?;
        Ok(InvertedPendulum {
            config: c.clone(),
            nq,
            nv,
        })
    }
    fn obs_dim(&self) -> usize {
        self.nq + self.nv
    }
    fn vel_pos(&self, _d: &Data) -> [f64; 2] {
        [0.0; 2]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        for (o, v) in obs.iter_mut().zip(d.qpos().iter().chain(d.qvel())) {
            *o = *v;
        }
    }
    fn outcome(
        &self,
        d: &Data,
        _action: &[f64],
        _before: [f64; 2],
        _dt: f64,
        info: &mut [f64],
    ) -> (f64, bool) {
        let finite = d.qpos().iter().chain(d.qvel()).all(|v| v.is_finite());
        let angle = d.qpos().get(1).copied().unwrap_or(f64::NAN);
        let terminated = !finite || angle.abs() > 0.2;
        let reward = if terminated { 0.0 } else { 1.0 };
        write_info(info, &[reward]);
        (reward, terminated)
    }
}
// ANCHOR_END: inverted_pendulum_task
