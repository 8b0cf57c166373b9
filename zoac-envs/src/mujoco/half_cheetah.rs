//! HalfCheetah-v5.

use super::Data;
use super::env::{
    Task, check_common, check_finite_field, check_scale, need, observe_qpos_qvel, size, write_info,
};
use crate::error::EnvError;
use crate::numpy::ctrl_cost;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [HalfCheetah-v5](HalfCheetah), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"half_cheetah.xml"` | model |
/// | `frame_skip` | 5 | `mj_step` calls per env step (dt = 0.01 × 5 = 0.05) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.0 | weight of the forward velocity reward |
/// | `ctrl_cost_weight` | 0.1 | weight of Σ action² |
/// | `reset_noise_scale` | 0.1 | scale of the reset noise (uniform on qpos, normal on qvel) |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0]` out of the obs |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HalfCheetahConfig {
    /// Model file.
    pub xml_file: String,
    /// `mj_step` calls per env step.
    pub frame_skip: usize,
    /// TimeLimit.
    pub max_episode_steps: Option<usize>,
    /// Forward reward weight.
    pub forward_reward_weight: f64,
    /// Control cost weight.
    pub ctrl_cost_weight: f64,
    /// Reset noise scale.
    pub reset_noise_scale: f64,
    /// Leave x out of the observation.
    pub exclude_current_positions_from_observation: bool,
}

impl Default for HalfCheetahConfig {
    fn default() -> Self {
        HalfCheetahConfig {
            xml_file: "half_cheetah.xml".into(),
            frame_skip: 5,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.1,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
        }
    }
}

/// **HalfCheetah-v5**: a planar two-legged cat-like robot that learns to run forward. The twin
/// of Gymnasium 1.4.0's `HalfCheetah-v5` (Euler integrator, total mass 14).
///
/// ## Action Space
/// `Box(-1, 1, (6,), float32)`: torques on bthigh, bshin, bfoot, fthigh, fshin, ffoot (gears
/// 120, 90, 60, 120, 60, 30).
///
/// ## Observation Space
/// 17 values: `qpos[1..9]`, then `qvel` (9, not clipped). 18 with
/// `exclude_current_positions_from_observation = false`.
///
/// ## Rewards
/// `forward_reward_weight · x_vel − ctrl_cost_weight · Σ action²`,
/// `x_vel = (qpos[0]_after − qpos[0]_before) / dt`.
///
/// ## Info
/// Step: `x_position` (`qpos[0]`), `x_velocity`, `reward_forward`, `reward_ctrl` (the negated
/// control cost). Reset: `x_position`. See [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)`, velocities `s · N(0, 1)`, `s = reset_noise_scale`.
///
/// ## Episode End
/// Never terminates. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`HalfCheetahConfig`].
///
/// ## Version History
/// v5 (this) and v4 differ only in an info key name; physics, obs and reward are identical.
#[derive(Clone, Debug)]
pub struct HalfCheetah {
    config: HalfCheetahConfig,
    nq: usize,
    nv: usize,
}

task_constructors!(HalfCheetah, HalfCheetahConfig);

impl Task for HalfCheetah {
    type Config = HalfCheetahConfig;
    const ID: &'static str = "HalfCheetah-v5";
    const INFO_KEYS: &'static [&'static str] =
        &["x_position", "x_velocity", "reward_forward", "reward_ctrl"];
    const RESET_INFO_KEYS: &'static [&'static str] = &["x_position"];

    config_accessors!(HalfCheetahConfig, reset_noise = Normal);
    fn validate(c: &HalfCheetahConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &HalfCheetahConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 1)?;
        Ok(HalfCheetah {
            config: c.clone(),
            nq,
            nv,
        })
    }
    fn obs_dim(&self) -> usize {
        let skip = usize::from(self.config.exclude_current_positions_from_observation);
        self.nq - skip + self.nv
    }
    fn vel_pos(&self, d: &Data) -> [f64; 2] {
        [d.qpos().first().copied().unwrap_or(0.0), 0.0]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let skip = usize::from(self.config.exclude_current_positions_from_observation);
        observe_qpos_qvel(d, skip, None, obs);
    }
    fn outcome(
        &self,
        d: &Data,
        action: &[f64],
        before: [f64; 2],
        dt: f64,
        info: &mut [f64],
    ) -> (f64, bool) {
        let c = &self.config;
        let x = d.qpos().first().copied().unwrap_or(0.0);
        let x_vel = (x - before[0]) / dt;
        let forward = c.forward_reward_weight * x_vel;
        let ctrl = ctrl_cost(c.ctrl_cost_weight, action);
        write_info(info, &[x, x_vel, forward, -ctrl]);
        (forward - ctrl, false)
    }
    fn reset_info(&self, d: &Data, info: &mut [f64]) {
        write_info(info, &[d.qpos().first().copied().unwrap_or(0.0)]);
    }
}
