//! Ant-v5.

use super::Data;
use super::env::{
    Task, check_common, check_finite_field, check_range, check_scale, need, size, write_info,
    xy_distance,
};
use crate::error::EnvError;
use crate::numpy::{ctrl_cost, sum_f64};
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [Ant-v5](Ant), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"ant.xml"` | model |
/// | `frame_skip` | 5 | `mj_step` calls per env step (dt = 0.05) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `forward_reward_weight` | 1.0 | weight of the forward velocity reward |
/// | `ctrl_cost_weight` | 0.5 | weight of Σ action² |
/// | `contact_cost_weight` | 5e-4 | weight of Σ clip(cfrc_ext)² |
/// | `healthy_reward` | 1.0 | reward per step while healthy |
/// | `main_body` | 1 | body (id, or name as `"torso"`) whose (lagged) `xpos` gives the velocity (1 = torso) |
/// | `terminate_when_unhealthy` | true | end the episode when unhealthy |
/// | `healthy_z_range` | (0.2, 1.0) | **closed** interval for the torso height `qpos[2]` |
/// | `contact_force_range` | (-1, 1) | clip range of the contact forces |
/// | `reset_noise_scale` | 0.1 | uniform half-width on qpos, normal scale on qvel |
/// | `exclude_current_positions_from_observation` | true | leave `qpos[0..2]` out of the obs |
/// | `include_cfrc_ext_in_observation` | true | append the clipped contact forces |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AntConfig {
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
    /// Healthy reward.
    pub healthy_reward: f64,
    /// Body whose position gives the velocity: an id or a name (Gymnasium's `int | str`).
    pub main_body: BodyRef,
    /// Terminate when unhealthy.
    pub terminate_when_unhealthy: bool,
    /// Healthy z range (closed).
    #[serde(with = "crate::serde_ext::range")]
    pub healthy_z_range: (f64, f64),
    /// Contact force clip range.
    #[serde(with = "crate::serde_ext::range")]
    pub contact_force_range: (f64, f64),
    /// Reset noise scale.
    pub reset_noise_scale: f64,
    /// Leave x and y out of the observation.
    pub exclude_current_positions_from_observation: bool,
    /// Append the contact forces to the observation.
    pub include_cfrc_ext_in_observation: bool,
}

impl Default for AntConfig {
    fn default() -> Self {
        AntConfig {
            xml_file: "ant.xml".into(),
            frame_skip: 5,
            max_episode_steps: Some(1000),
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.5,
            contact_cost_weight: 5e-4,
            healthy_reward: 1.0,
            main_body: BodyRef::Id(1),
            terminate_when_unhealthy: true,
            healthy_z_range: (0.2, 1.0),
            contact_force_range: (-1.0, 1.0),
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            include_cfrc_ext_in_observation: true,
        }
    }
}

/// **Ant-v5**: a four-legged 3D robot (torso on a free joint, 8 hinges) that learns to walk
/// forward. The twin of Gymnasium 1.4.0's `Ant-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (8,), float32)`: hip/ankle torques (gear 150) in actuator order hip_4, ankle_4,
/// hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3.
///
/// ## Observation Space
/// 105 values: `qpos[2..15]` (torso z, quaternion, 8 angles), `qvel` (14), then
/// `clip(cfrc_ext[1..14], contact_force_range)` flattened (13 bodies × [torque, force]).
/// 107 with positions, 27 without contact forces.
///
/// ## Rewards
/// `(x_vel · forward_reward_weight + healthy_reward · healthy) − (ctrl_cost + contact_cost)`
/// with `ctrl_cost = ctrl_cost_weight · Σ action²` and
/// `contact_cost = contact_cost_weight · Σ clip(cfrc_ext)²` (the sum includes the world body);
/// `x_vel` comes from the lagged `xpos[main_body]` before and after the step.
///
/// ## Info
/// Step: `x_position`, `y_position` (`qpos[0]`, `qpos[1]`, not the torso `xpos`),
/// `distance_from_origin` (their norm), `x_velocity`, `y_velocity` (from the lagged
/// `xpos[main_body]`), `reward_forward`, `reward_ctrl`, `reward_contact` (the negated costs),
/// `reward_survive`. Reset: `x_position`, `y_position`, `distance_from_origin`. See
/// [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)` on all 15 entries (the quaternion is left unnormalised, as in
/// Gymnasium), velocities `s · N(0, 1)`, `s = reset_noise_scale`. The reset obs has zero
/// contact forces (no `mj_rnePostConstraint` at reset).
///
/// ## Episode End
/// Terminated (if `terminate_when_unhealthy`) unless `qpos` and `qvel` are finite and
/// `qpos[2]` lies in the closed `healthy_z_range`. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`AntConfig`].
///
/// ## Version History
/// v5 (this): 105-dim obs (contact forces of bodies 1..13), contact cost always, healthy
/// reward only while healthy, `main_body`. v4: 27-dim obs by default (111 with
/// `use_contact_forces`); v2/v3: 111-dim obs.
#[derive(Clone, Debug)]
pub struct Ant {
    config: AntConfig,
    nq: usize,
    nv: usize,
    nbody: usize,
    /// `config.main_body` resolved in the model.
    main_body: usize,
}

/// A body of the model, by id or by name (a config's `main_body = 1` or `main_body = "torso"`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum BodyRef {
    /// The body's id (`0` is the world).
    Id(usize),
    /// The body's name in the XML model.
    Name(String),
}

/// Read by hand rather than as an untagged enum, whose buffering does not understand
/// serde_json's `arbitrary_precision` numbers (a feature a downstream crate may turn on).
impl<'de> Deserialize<'de> for BodyRef {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(BodyRefVisitor)
    }
}

struct BodyRefVisitor;

impl<'de> serde::de::Visitor<'de> for BodyRefVisitor {
    type Value = BodyRef;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a body id (an integer ≥ 0) or a body name")
    }

    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<BodyRef, E> {
        usize::try_from(v)
            .map(BodyRef::Id)
            .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
    }

    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<BodyRef, E> {
        usize::try_from(v)
            .map(BodyRef::Id)
            .map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &self))
    }

    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<BodyRef, E> {
        Ok(BodyRef::Name(v.to_string()))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<BodyRef, A::Error> {
        let text = zoac_core::env::arbitrary_precision_number(map, &self)?;
        text.parse::<usize>()
            .map(BodyRef::Id)
            .map_err(|_| serde::de::Error::invalid_value(serde::de::Unexpected::Str(&text), &self))
    }
}

impl From<usize> for BodyRef {
    fn from(id: usize) -> Self {
        BodyRef::Id(id)
    }
}

impl From<&str> for BodyRef {
    fn from(name: &str) -> Self {
        BodyRef::Name(name.to_string())
    }
}

impl std::fmt::Display for BodyRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BodyRef::Id(id) => write!(f, "{id}"),
            BodyRef::Name(name) => write!(f, "{name:?}"),
        }
    }
}

/// The id of `body` in `m`.
fn body_id(body: &BodyRef, m: &MjModel, nbody: usize) -> Result<usize, EnvError> {
    let id = match body {
        BodyRef::Id(id) => Some(*id).filter(|&id| id < nbody),
        // A NUL byte cannot be in a MuJoCo name (and mujoco-rs would panic on it).
        BodyRef::Name(name) if name.contains('\0') => None,
        BodyRef::Name(name) => {
            m.name_to_id(mujoco_rs::wrappers::mj_model::MjtObjBase::mjOBJ_BODY, name)
        }
    };
    id.ok_or_else(|| {
        EnvError::invalid(
            "main_body",
            body,
            "must be a body id below nbody or the name of a body of the model",
        )
    })
}

task_constructors!(Ant, AntConfig);

impl Ant {
    fn clip(&self, v: f64) -> f64 {
        let (lo, hi) = self.config.contact_force_range;
        v.clamp(lo, hi)
    }
}

impl Task for Ant {
    type Config = AntConfig;
    const ID: &'static str = "Ant-v5";
    const INFO_KEYS: &'static [&'static str] = &[
        "x_position",
        "y_position",
        "distance_from_origin",
        "x_velocity",
        "y_velocity",
        "reward_forward",
        "reward_ctrl",
        "reward_contact",
        "reward_survive",
    ];
    const RESET_INFO_KEYS: &'static [&'static str] =
        &["x_position", "y_position", "distance_from_origin"];

    config_accessors!(AntConfig, reset_noise = Normal);
    fn validate(c: &AntConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("forward_reward_weight", c.forward_reward_weight)?;
        check_finite_field("ctrl_cost_weight", c.ctrl_cost_weight)?;
        check_finite_field("contact_cost_weight", c.contact_cost_weight)?;
        check_finite_field("healthy_reward", c.healthy_reward)?;
        check_range("healthy_z_range", c.healthy_z_range)?;
        check_range("contact_force_range", c.contact_force_range)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &AntConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv, nbody) = (size(m.nq()), size(m.nv()), size(m.nbody()));
        need(Self::ID, &c.xml_file, "nq", nq, 3)?;
        need(Self::ID, &c.xml_file, "nbody", nbody, 2)?;
        let main_body = body_id(&c.main_body, m, nbody)?;
        Ok(Ant {
            config: c.clone(),
            nq,
            nv,
            nbody,
            main_body,
        })
    }
    fn obs_dim(&self) -> usize {
        let c = &self.config;
        let skip = if c.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        let cf = if c.include_cfrc_ext_in_observation {
            (self.nbody - 1) * 6
        } else {
            0
        };
        self.nq - skip + self.nv + cf
    }
    fn vel_pos(&self, d: &Data) -> [f64; 2] {
        let p = d.xpos().get(self.main_body).copied().unwrap_or([0.0; 3]);
        [p[0], p[1]]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let c = &self.config;
        let skip = if c.exclude_current_positions_from_observation {
            2
        } else {
            0
        };
        let cf = d.cfrc_ext();
        let ncf = if c.include_cfrc_ext_in_observation {
            cf.len()
        } else {
            0
        };
        let forces = cf.iter().take(ncf).skip(1).flatten().map(|v| self.clip(*v));
        let it = d
            .qpos()
            .iter()
            .skip(skip)
            .chain(d.qvel())
            .copied()
            .chain(forces);
        for (o, v) in obs.iter_mut().zip(it) {
            *o = v;
        }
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
        let after = self.vel_pos(d);
        let x_vel = (after[0] - before[0]) / dt;
        let y_vel = (after[1] - before[1]) / dt;
        let q = d.qpos();
        let z = q.get(2).copied().unwrap_or(f64::NAN);
        let finite = q.iter().chain(d.qvel()).all(|v| v.is_finite());
        let healthy = finite && c.healthy_z_range.0 <= z && z <= c.healthy_z_range.1;
        let cf = d.cfrc_ext();
        let contact = c.contact_cost_weight
            * sum_f64(cf.len() * 6, |i| {
                let v = self.clip(cf.get(i / 6).map_or(0.0, |r| r[i % 6]));
                v * v
            });
        let forward = x_vel * c.forward_reward_weight;
        let survive = f64::from(u8::from(healthy)) * c.healthy_reward;
        let ctrl = ctrl_cost(c.ctrl_cost_weight, action);
        let costs = ctrl + contact;
        let [x, y, dist] = xy_distance(d);
        write_info(
            info,
            &[x, y, dist, x_vel, y_vel, forward, -ctrl, -contact, survive],
        );
        (
            (forward + survive) - costs,
            !healthy && c.terminate_when_unhealthy,
        )
    }
    fn reset_info(&self, d: &Data, info: &mut [f64]) {
        write_info(info, &xy_distance(d));
    }
}
