//! Swimmer-v5.

use super::env::{
    Task, check_common, check_finite_field, check_scale, need, observe_qpos_qvel, size, write_info,
    xy_distance,
};
use super::{Ant, Data};
use crate::error::EnvError;
use crate::numpy::ctrl_cost;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [Swimmer-v5](Swimmer), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"swimmer.xml"` | model |
/// | `frame_skip` | 4 | `mj_step` calls per env step (dt = 0.04) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.0 | weight of the forward velocity reward |
/// | `ctrl_cost_weight` | 1e-4 | weight of Σ action² |
/// | `reset_noise_scale` | 0.1 | half-width of the uniform reset noise |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0..2]` (x, y) out of the obs |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwimmerConfig {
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
    /// Leave x and y out of the observation.
    pub exclude_current_positions_from_observation: bool,
}

impl Default for SwimmerConfig {
    fn default() -> Self {
        SwimmerConfig {
            xml_file: "swimmer.xml".into(),
            frame_skip: 4,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-4,
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
        }
    }
}

/// **Swimmer-v5**: a three-segment swimmer in a viscous fluid that learns to swim forward. The
/// twin of Gymnasium 1.4.0's `Swimmer-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (2,), float32)`: torques on the two rotors (gear 150).
///
/// ## Observation Space
/// 8 values: `qpos[2..5]` (body angle, two joint angles), then `qvel` (5, not clipped). 10 with
/// `exclude_current_positions_from_observation = false`.
///
/// ## Rewards
/// `forward_reward_weight · x_vel − ctrl_cost_weight · Σ action²`,
/// `x_vel = (qpos[0]_after − qpos[0]_before) / dt`.
///
/// ## Info
/// Step: `x_position`, `y_position` (`qpos[0]`, `qpos[1]`), `distance_from_origin` (their
/// norm), `x_velocity`, `y_velocity`, `reward_forward`, `reward_ctrl` (the negated control
/// cost). Reset: `x_position`, `y_position`, `distance_from_origin`. See
/// [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)`, velocities `U(−s, s)`, `s = reset_noise_scale`.
///
/// ## Episode End
/// Never terminates. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`SwimmerConfig`].
///
/// ## Version History
/// v5 (this) behaves as v4 (some info keys differ); v2 hard-coded the reset noise.
#[derive(Clone, Debug)]
pub struct Swimmer {
    config: SwimmerConfig,
    nq: usize,
    nv: usize,
}

task_constructors!(Swimmer, SwimmerConfig);

impl Task for Swimmer {
    type Config = SwimmerConfig;
    const ID: &'static str = "Swimmer-v5";
    const INFO_KEYS: &'static [&'static str] = &[
        "x_position",
        "y_position",
        "distance_from_origin",
        "x_velocity",
        "y_velocity",
        "reward_forward",
        "reward_ctrl",
    ];
    const RESET_INFO_KEYS: &'static [&'static str] = Ant::RESET_INFO_KEYS;

    config_accessors!(SwimmerConfig, reset_noise = Uniform);
    fn validate(c: &SwimmerConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &SwimmerConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 2)?;
        Ok(Swimmer {
            config: c.clone(),
            nq,
            nv,
        })
    }
    fn obs_dim(&self) -> usize {
        let skip = if self.config.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        self.nq - skip + self.nv
    }
    fn vel_pos(&self, d: &Data) -> [f64; 2] {
        let q = d.qpos();
        [
            q.first().copied().unwrap_or(0.0),
            q.get(1).copied().unwrap_or(0.0),
        ]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let skip = if self.config.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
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
        let [x, y, dist] = xy_distance(d);
        let x_vel = (x - before[0]) / dt;
        let y_vel = (y - before[1]) / dt;
        let forward = c.forward_reward_weight * x_vel;
        let ctrl = ctrl_cost(c.ctrl_cost_weight, action);
        write_info(info, &[x, y, dist, x_vel, y_vel, forward, -ctrl]);
        (forward - ctrl, false)
    }
    fn reset_info(&self, d: &Data, info: &mut [f64]) {
        write_info(info, &xy_distance(d));
    }
}
