//! Hopper-v5.

use super::Data;
use super::env::{
    Task, check_common, check_finite_field, check_range, check_scale, need, observe_qpos_qvel,
    size, write_info, x_and_z_distance,
};
use crate::error::EnvError;
use crate::numpy::ctrl_cost;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [Hopper-v5](Hopper), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"hopper.xml"` | model: a name in the assets folder, or a path starting with `/` or `.` |
/// | `frame_skip` | 4 | `mj_step` calls per env step (dt = 0.002 × 4 = 0.008) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.0 | weight of the forward velocity reward |
/// | `ctrl_cost_weight` | 1e-3 | weight of Σ action² |
/// | `healthy_reward` | 1.0 | reward per step while healthy |
/// | `terminate_when_unhealthy` | true | end the episode when unhealthy |
/// | `healthy_state_range` | (-100, 100) | open interval for every entry of `qpos[2:]` and `qvel` |
/// | `healthy_z_range` | (0.7, inf) | open interval for the torso height `qpos[1]` |
/// | `healthy_angle_range` | (-0.2, 0.2) | open interval for the torso angle `qpos[2]` |
/// | `reset_noise_scale` | 5e-3 | half-width of the uniform reset noise |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0]` (x) out of the obs |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HopperConfig {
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
    /// Healthy state range (open).
    #[serde(with = "crate::serde_ext::range")]
    pub healthy_state_range: (f64, f64),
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

impl Default for HopperConfig {
    fn default() -> Self {
        HopperConfig {
            xml_file: "hopper.xml".into(),
            frame_skip: 4,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_state_range: (-100.0, 100.0),
            healthy_z_range: (0.7, f64::INFINITY),
            healthy_angle_range: (-0.2, 0.2),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
        }
    }
}

/// **Hopper-v5**: a one-legged planar robot (torso, thigh, leg, foot) that learns to hop
/// forward. The twin of Gymnasium 1.4.0's `Hopper-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (3,), float32)`: torques on the thigh, leg and foot hinges (gear 200). Actions
/// are not clipped (MuJoCo clamps ctrl to the range; the control cost uses the raw action).
///
/// ## Observation Space
/// 11 values: `qpos[1..6]` (torso z, torso angle, thigh, leg, foot angles), then
/// `clip(qvel[0..6], -10, 10)`. 12 with `exclude_current_positions_from_observation = false`
/// (`qpos[0]` first).
///
/// ## Rewards
/// `(forward_reward_weight · x_vel + healthy_reward · healthy) − ctrl_cost_weight · Σ action²`,
/// with `x_vel = (qpos[0]_after − qpos[0]_before) / dt`. v5 pays the healthy reward only
/// while healthy. The control cost of a float32 action is computed in float32 as numpy does.
///
/// ## Info
/// Step: `x_position` (`qpos[0]`), `z_distance_from_origin` (`qpos[1] − qpos0[1]`),
/// `x_velocity`, `reward_forward`, `reward_ctrl` (the negated control cost), `reward_survive`.
/// Reset: `x_position`, `z_distance_from_origin`. See [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)` and `U(−s, s)` velocities, `s = reset_noise_scale`.
///
/// ## Episode End
/// Terminated (if `terminate_when_unhealthy`) when unhealthy: healthy needs every entry of
/// `qpos[2:]` and the unclipped `qvel` strictly inside `healthy_state_range`,
/// `qpos[1]` strictly inside `healthy_z_range` and `qpos[2]` strictly inside
/// `healthy_angle_range`. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`HopperConfig`].
///
/// ## Version History
/// v5 (this): healthy reward only while healthy, all kwargs. v4: healthy reward also on the
/// terminating step; same model, obs and frame_skip.
#[derive(Clone, Debug)]
pub struct Hopper {
    config: HopperConfig,
    nq: usize,
    nv: usize,
    /// `qpos0[1]`, Gymnasium's `init_qpos[1]`.
    z0: f64,
}

task_constructors!(Hopper, HopperConfig);

impl Hopper {
    fn healthy(&self, d: &Data) -> bool {
        let c = &self.config;
        let (lo, hi) = c.healthy_state_range;
        let inside = |v: &f64| lo < *v && *v < hi;
        let q = d.qpos();
        let state_ok = q.iter().skip(2).all(inside) && d.qvel().iter().all(inside);
        let z = q.get(1).copied().unwrap_or(f64::NAN);
        let a = q.get(2).copied().unwrap_or(f64::NAN);
        let z_ok = c.healthy_z_range.0 < z && z < c.healthy_z_range.1;
        let a_ok = c.healthy_angle_range.0 < a && a < c.healthy_angle_range.1;
        state_ok && z_ok && a_ok
    }
}

impl Task for Hopper {
    type Config = HopperConfig;
    const ID: &'static str = "Hopper-v5";
    const INFO_KEYS: &'static [&'static str] = &[
        "x_position",
        "z_distance_from_origin",
        "x_velocity",
        "reward_forward",
        "reward_ctrl",
        "reward_survive",
    ];
    const RESET_INFO_KEYS: &'static [&'static str] = &["x_position", "z_distance_from_origin"];

    config_accessors!(HopperConfig, reset_noise = Uniform);
    fn validate(c: &HopperConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_finite_field("healthy_reward", c.healthy_reward)?;
        check_range("healthy_state_range", c.healthy_state_range)?;
        check_range("healthy_z_range", c.healthy_z_range)?;
        check_range("healthy_angle_range", c.healthy_angle_range)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &HopperConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 3)?;
        need(Self::ID, &c.xml_file, "nv", nv, 1)?;
        Ok(Hopper {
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
        let x_after = d.qpos().first().copied().unwrap_or(0.0);
        let x_vel = (x_after - before[0]) / dt;
        let healthy = self.healthy(d);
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
