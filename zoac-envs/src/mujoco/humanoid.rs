//! Humanoid-v5.

use super::Data;
use super::env::{
    Task, check_common, check_finite_field, check_range, check_scale, need, size, write_info,
    xy_distance,
};
use crate::error::EnvError;
use crate::numpy::{sum_f64, sum_of_squares};
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [Humanoid-v5](Humanoid), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"humanoid.xml"` | model |
/// | `frame_skip` | 5 | `mj_step` calls per env step (dt = 0.003 × 5 = 0.015) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.25 | weight of the mass-centre velocity reward |
/// | `ctrl_cost_weight` | 0.1 | weight of Σ ctrl² |
/// | `contact_cost_weight` | 5e-7 | weight of Σ cfrc_ext² |
/// | `contact_cost_range` | (-inf, 10) | clip range of the contact cost |
/// | `healthy_reward` | 5.0 | reward per step while healthy |
/// | `terminate_when_unhealthy` | true | end the episode when unhealthy |
/// | `healthy_z_range` | (1.0, 2.0) | open interval for the torso height `qpos[2]` |
/// | `reset_noise_scale` | 1e-2 | half-width of the uniform reset noise |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0..2]` out of the obs |
/// | `include_cinert_in_observation` | true | append `cinert[1..]` |
/// | `include_cvel_in_observation` | true | append `cvel[1..]` |
/// | `include_qfrc_actuator_in_observation` | true | append `qfrc_actuator[6..]` |
/// | `include_cfrc_ext_in_observation` | true | append `cfrc_ext[1..]` |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HumanoidConfig {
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
    /// Contact cost weight.
    pub contact_cost_weight: f64,
    /// Contact cost clip range.
    #[serde(with = "crate::serde_ext::range")]
    pub contact_cost_range: (f64, f64),
    /// Healthy reward.
    pub healthy_reward: f64,
    /// Terminate when unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Healthy z range (open).
    #[serde(with = "crate::serde_ext::range")]
    pub healthy_z_range: (f64, f64),
    /// Reset noise scale.
    pub reset_noise_scale: f64,
    /// Leave x and y out of the observation.
    pub exclude_current_positions_from_observation: bool,
    /// Append `cinert[1..]`.
    pub include_cinert_in_observation: bool,
    /// Append `cvel[1..]`.
    pub include_cvel_in_observation: bool,
    /// Append `qfrc_actuator[6..]`.
    pub include_qfrc_actuator_in_observation: bool,
    /// Append `cfrc_ext[1..]`.
    pub include_cfrc_ext_in_observation: bool,
}

impl Default for HumanoidConfig {
    fn default() -> Self {
        HumanoidConfig {
            xml_file: "humanoid.xml".into(),
            frame_skip: 5,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.25,
            ctrl_cost_weight: 0.1,
            contact_cost_weight: 5e-7,
            contact_cost_range: (f64::NEG_INFINITY, 10.0),
            healthy_reward: 5.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (1.0, 2.0),
            reset_noise_scale: 1e-2,
            exclude_current_positions_from_observation: true,
            include_cinert_in_observation: true,
            include_cvel_in_observation: true,
            include_qfrc_actuator_in_observation: true,
            include_cfrc_ext_in_observation: true,
        }
    }
}

/// **Humanoid-v5**: a 3D bipedal humanoid (17 actuated joints) that learns to walk forward
/// without falling. The twin of Gymnasium 1.4.0's `Humanoid-v5` (PGS solver, 50 iterations).
///
/// ## Action Space
/// `Box(-0.4, 0.4, (17,), float32)` (the float32 bound 0.4000000059604645): torques in
/// actuator order abdomen_y, abdomen_z, abdomen_x, right hip x/z/y, right knee, left hip
/// x/z/y, left knee, right shoulder 1/2, right elbow, left shoulder 1/2, left elbow.
///
/// ## Observation Space
/// 348 values: `qpos[2..]` (22), `qvel` (23), `cinert[1..]` (13 × 10), `cvel[1..]`
/// (13 × 6), `qfrc_actuator[6..]` (17), `cfrc_ext[1..]` (13 × 6), read unclipped from the
/// (lagged) MuJoCo data.
///
/// ## Rewards
/// `(forward_reward_weight · x_vel + healthy_reward · healthy) − (ctrl_cost + contact_cost)`
/// with `ctrl_cost = ctrl_cost_weight · Σ ctrl²` and
/// `contact_cost = clip(contact_cost_weight · Σ cfrc_ext², contact_cost_range)`; `x_vel` comes
/// from the mass centre (`Σ body_mass · xipos / Σ body_mass`, lagged) before and after the step.
///
/// ## Info
/// Step: `x_position`, `y_position` (`qpos[0]`, `qpos[1]`), the two tendons' lengths and
/// velocities flattened as `tendon_length[0]`, `tendon_length[1]`, `tendon_velocity[0]`,
/// `tendon_velocity[1]` (Gymnasium's arrays `ten_length`, `ten_velocity`; a model with fewer
/// tendons reports NaN for the missing ones, one with more reports the first two),
/// `distance_from_origin` (norm of `qpos[0..2]`), `x_velocity`, `y_velocity` (of the mass
/// centre), `reward_survive`, `reward_forward`, `reward_ctrl`, `reward_contact` (the negated
/// costs). Reset: `x_position`, `y_position`, the four tendon entries,
/// `distance_from_origin`. See [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)` (quaternion unnormalised), velocities `U(−s, s)`,
/// `s = reset_noise_scale`.
///
/// ## Episode End
/// Terminated (if `terminate_when_unhealthy`) unless `qpos[2]` is strictly inside
/// `healthy_z_range`. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`HumanoidConfig`].
///
/// ## Version History
/// v5 (this): 348-dim obs (no world-body rows, `qfrc_actuator` without the root), contact
/// cost, healthy reward only while healthy. v4: 376-dim obs, no contact cost.
#[derive(Clone, Debug)]
pub struct Humanoid {
    config: HumanoidConfig,
    nq: usize,
    nv: usize,
    nbody: usize,
    mass: Vec<f64>,
    total_mass: f64,
}

task_constructors!(Humanoid, HumanoidConfig);

/// Entries of [`Humanoid::position_info`].
const POSITION_INFO: usize = 7;

impl Humanoid {
    /// The reset info, also the front of the step info: `x_position`, `y_position`, the first
    /// two tendon lengths and velocities (NaN where the model has fewer), `distance_from_origin`.
    fn position_info(d: &Data) -> [f64; POSITION_INFO] {
        let [x, y, dist] = xy_distance(d);
        let tendon = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let (len, vel) = (d.ten_length(), d.ten_velocity());
        [
            x,
            y,
            tendon(len, 0),
            tendon(len, 1),
            tendon(vel, 0),
            tendon(vel, 1),
            dist,
        ]
    }
}

impl Task for Humanoid {
    type Config = HumanoidConfig;
    const ID: &'static str = "Humanoid-v5";
    const INFO_KEYS: &'static [&'static str] = &[
        "x_position",
        "y_position",
        "tendon_length[0]",
        "tendon_length[1]",
        "tendon_velocity[0]",
        "tendon_velocity[1]",
        "distance_from_origin",
        "x_velocity",
        "y_velocity",
        "reward_survive",
        "reward_forward",
        "reward_ctrl",
        "reward_contact",
    ];
    /// The front of the step info (both made by `position_info`).
    const RESET_INFO_KEYS: &'static [&'static str] = Self::INFO_KEYS.split_at(POSITION_INFO).0;

    config_accessors!(HumanoidConfig, reset_noise = Uniform);
    fn validate(c: &HumanoidConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_finite_field("contact_cost_weight", c.contact_cost_weight)?;
        check_finite_field("healthy_reward", c.healthy_reward)?;
        check_range("contact_cost_range", c.contact_cost_range)?;
        check_range("healthy_z_range", c.healthy_z_range)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &HumanoidConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv, nbody) = (size(m.nq()), size(m.nv()), size(m.nbody()));
        need(Self::ID, &c.xml_file, "nq", nq, 3)?;
        need(Self::ID, &c.xml_file, "nv", nv, 6)?;
        need(Self::ID, &c.xml_file, "nbody", nbody, 1)?;
        let mass = m.body_mass().to_vec();
        let total_mass = sum_f64(mass.len(), |i| mass.get(i).copied().unwrap_or(0.0));
        if total_mass.is_nan() || total_mass <= 0.0 {
            return Err(EnvError::ModelMismatch {
                task: Self::ID,
                xml: c.xml_file.clone(),
                reason: format!("total body mass is {total_mass}"),
            });
        }
        Ok(Humanoid {
            config: c.clone(),
            nq,
            nv,
            nbody,
            mass,
            total_mass,
        })
    }
    fn obs_dim(&self) -> usize {
        let c = &self.config;
        let skip = if c.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        let rows = self.nbody - 1;
        let mut n = self.nq - skip + self.nv;
        if c.include_cinert_in_observation {
            n += rows * 10;
        }
        if c.include_cvel_in_observation {
            n += rows * 6;
        }
        if c.include_qfrc_actuator_in_observation {
            n += self.nv - 6;
        }
        if c.include_cfrc_ext_in_observation {
            n += rows * 6;
        }
        n
    }
    fn vel_pos(&self, d: &Data) -> [f64; 2] {
        let mut num = [0.0f64; 2];
        for (m, x) in self.mass.iter().zip(d.xipos()) {
            num[0] += m * x[0];
            num[1] += m * x[1];
        }
        [num[0] / self.total_mass, num[1] / self.total_mass]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let c = &self.config;
        let skip = if c.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        let take = |on: bool| if on { usize::MAX } else { 0 };
        let cinert = d
            .cinert()
            .iter()
            .skip(1)
            .take(take(c.include_cinert_in_observation))
            .flatten();
        let cvel = d
            .cvel()
            .iter()
            .skip(1)
            .take(take(c.include_cvel_in_observation))
            .flatten();
        let qfrc = d
            .qfrc_actuator()
            .iter()
            .skip(6)
            .take(take(c.include_qfrc_actuator_in_observation));
        let cfrc = d
            .cfrc_ext()
            .iter()
            .skip(1)
            .take(take(c.include_cfrc_ext_in_observation))
            .flatten();
        let it = d
            .qpos()
            .iter()
            .skip(skip)
            .chain(d.qvel())
            .chain(cinert)
            .chain(cvel)
            .chain(qfrc)
            .chain(cfrc);
        for (o, v) in obs.iter_mut().zip(it) {
            *o = *v;
        }
    }
    fn outcome(
        &self,
        d: &Data,
        _action: &[f64],
        before: [f64; 2],
        dt: f64,
        info: &mut [f64],
    ) -> (f64, bool) {
        let c = &self.config;
        let after = self.vel_pos(d);
        let x_vel = (after[0] - before[0]) / dt;
        let y_vel = (after[1] - before[1]) / dt;
        let z = d.qpos().get(2).copied().unwrap_or(f64::NAN);
        let healthy = c.healthy_z_range.0 < z && z < c.healthy_z_range.1;
        let ctrl = c.ctrl_cost_weight * sum_of_squares(d.ctrl());
        let cf = d.cfrc_ext();
        let raw = c.contact_cost_weight
            * sum_f64(cf.len() * 6, |i| {
                let v = cf.get(i / 6).map_or(0.0, |r| r[i % 6]);
                v * v
            });
        let contact = raw.max(c.contact_cost_range.0).min(c.contact_cost_range.1);
        let forward = c.forward_reward_weight * x_vel;
        let survive = f64::from(u8::from(healthy)) * c.healthy_reward;
        let [x, y, l0, l1, v0, v1, dist] = Self::position_info(d);
        let values = [
            x, y, l0, l1, v0, v1, dist, x_vel, y_vel, survive, forward, -ctrl, -contact,
        ];
        write_info(info, &values);
        (
            (forward + survive) - (ctrl + contact),
            !healthy && c.terminate_when_unhealthy,
        )
    }
    fn reset_info(&self, d: &Data, info: &mut [f64]) {
        write_info(info, &Self::position_info(d));
    }
}
