//! Walker2d-v5.

use super::Data;
use super::Hopper;
use super::env::{
    Task, check_common, check_finite_field, check_range, check_scale, need, observe_qpos_qvel,
    size, write_info, x_and_z_distance,
};
use crate::error::EnvError;
use crate::numpy::ctrl_cost;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [Walker2d-v5](Walker2d), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"walker2d_v5.xml"` | model (not `walker2d.xml`, the v4 model) |
/// | `frame_skip` | 4 | `mj_step` calls per env step (dt = 0.008) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.0 | weight of the forward velocity reward |
/// | `ctrl_cost_weight` | 1e-3 | weight of Σ action² |
/// | `healthy_reward` | 1.0 | reward per step while healthy |
/// | `terminate_when_unhealthy` | true | end the episode when unhealthy |
/// | `healthy_z_range` | (0.8, 2.0) | open interval for the torso height `qpos[1]` |
/// | `healthy_angle_range` | (-1, 1) | open interval for the torso angle `qpos[2]` |
/// | `reset_noise_scale` | 5e-3 | half-width of the uniform reset noise |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0]` out of the obs |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Walker2dConfig {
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
    /// Healthy reward.
    pub healthy_reward: f64,
    /// Terminate when unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Healthy z range (open).
    #[serde(with = "crate::serde_ext::range")]
    pub healthy_z_range: (f64, f64),
    /// Healthy angle range (open).
    #[serde(with = "crate::serde_ext::range")]
    pub healthy_angle_range: (f64, f64),
    /// Reset noise scale.
    pub reset_noise_scale: f64,
    /// Leave x out of the observation.
    pub exclude_current_positions_from_observation: bool,
}

impl Default for Walker2dConfig {
    fn default() -> Self {
        Walker2dConfig {
            xml_file: "walker2d_v5.xml".into(),
            frame_skip: 4,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
        }
    }
}

/// **Walker2d-v5**: a planar biped (torso, two legs of thigh, leg and foot) that learns to walk
/// forward. The twin of Gymnasium 1.4.0's `Walker2d-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (6,), float32)`: torques (gear 100) on the right thigh, leg, foot, then the left
/// ones. Not clipped by the task (MuJoCo clamps ctrl; the cost uses the raw action).
///
/// ## Observation Space
/// 17 values: `qpos[1..9]`, then `clip(qvel, -10, 10)` (9). 18 with
/// `exclude_current_positions_from_observation = false`.
///
/// ## Rewards
/// `(forward_reward_weight · x_vel + healthy_reward · healthy) − ctrl_cost_weight · Σ action²`,
/// `x_vel = (qpos[0]_after − qpos[0]_before) / dt`.
///
/// ## Info
/// As Hopper's. Step: `x_position`, `z_distance_from_origin` (`qpos[1] − qpos0[1]`),
/// `x_velocity`, `reward_forward`, `reward_ctrl`, `reward_survive`. Reset: `x_position`,
/// `z_distance_from_origin`. See [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)`, velocities `U(−s, s)`, `s = reset_noise_scale`.
///
/// ## Episode End
/// Terminated (if `terminate_when_unhealthy`) unless `qpos[1]` is strictly inside
/// `healthy_z_range` and `qpos[2]` strictly inside `healthy_angle_range` (a NaN is unhealthy).
/// Truncated at 1000 steps.
///
/// ## Arguments
/// See [`Walker2dConfig`].
///
/// ## Version History
/// v5 (this): model `walker2d_v5.xml` (both feet friction 1.9), healthy reward only while
/// healthy. v4: `walker2d.xml` (right foot friction 0.9), healthy reward also when terminating.
#[derive(Clone, Debug)]
pub struct Walker2d {
    config: Walker2dConfig,
    nq: usize,
    nv: usize,
    /// `qpos0[1]`, Gymnasium's `init_qpos[1]`.
    z0: f64,
}

task_constructors!(Walker2d, Walker2dConfig);

impl Task for Walker2d {
    type Config = Walker2dConfig;
    const ID: &'static str = "Walker2d-v5";
    const INFO_KEYS: &'static [&'static str] = Hopper::INFO_KEYS;
    const RESET_INFO_KEYS: &'static [&'static str] = Hopper::RESET_INFO_KEYS;

    config_accessors!(Walker2dConfig, reset_noise = Uniform);
    fn validate(c: &Walker2dConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_finite_field("healthy_reward", c.healthy_reward)?;
        check_range("healthy_z_range", c.healthy_z_range)?;
        check_range("healthy_angle_range", c.healthy_angle_range)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &Walker2dConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 3)?;
        Ok(Walker2d {
            config: c.clone(),
            nq,
            nv,
            z0: m.qpos0().get(1).copied().unwrap_or(0.0),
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
        observe_qpos_qvel(d, skip, Some(10.0), obs);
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
        let q = d.qpos();
        let x_vel = (q.first().copied().unwrap_or(0.0) - before[0]) / dt;
        let z = q.get(1).copied().unwrap_or(f64::NAN);
        let a = q.get(2).copied().unwrap_or(f64::NAN);
        let healthy = c.healthy_z_range.0 < z
            && z < c.healthy_z_range.1
            && c.healthy_angle_range.0 < a
            && a < c.healthy_angle_range.1;
        let forward = c.forward_reward_weight * x_vel;
        let survive = f64::from(u8::from(healthy)) * c.healthy_reward;
        let ctrl = ctrl_cost(c.ctrl_cost_weight, action);
        let reward = (forward + survive) - ctrl;
        let [x, z] = x_and_z_distance(d, self.z0);
        write_info(info, &[x, z, x_vel, forward, -ctrl, survive]);
        (reward, !healthy && c.terminate_when_unhealthy)
    }
    fn reset_info(&self, d: &Data, info: &mut [f64]) {
        write_info(info, &x_and_z_distance(d, self.z0));
    }
}
