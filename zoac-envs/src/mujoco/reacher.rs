//! Reacher-v5.

use super::Data;
use super::env::{Task, check_common, check_finite_field, need, size, uniform, write_info};
use crate::error::EnvError;
use crate::numpy::{all_f32, norm, sum_f32, sum_of_squares};
use mujoco_rs::wrappers::MjModel;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use serde::{Deserialize, Serialize};
use zoac_core::seed::ZRng;

/// Constructor arguments of [Reacher-v5](Reacher), with Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"reacher.xml"` | model |
/// | `frame_skip` | 2 | `mj_step` calls per env step (dt = 0.02) |
/// | `max_episode_steps` | 50 | TimeLimit (`None`: no limit) |
/// | `reward_dist_weight` | 1.0 | weight of the fingertip–target distance |
/// | `reward_control_weight` | 1.0 | weight of Σ action² |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReacherConfig {
    /// Model file.
    pub xml_file: String,
    /// `mj_step` calls per env step.
    pub frame_skip: usize,
    /// TimeLimit.
    pub max_episode_steps: Option<usize>,
    /// Distance weight.
    pub reward_dist_weight: f64,
    /// Control weight.
    pub reward_control_weight: f64,
}

impl Default for ReacherConfig {
    fn default() -> Self {
        ReacherConfig {
            xml_file: "reacher.xml".into(),
            frame_skip: 2,
            max_episode_steps: Some(50),
            reward_dist_weight: 1.0,
            reward_control_weight: 1.0,
        }
    }
}

/// **Reacher-v5**: a two-link planar arm that moves its fingertip to a random target. The twin
/// of Gymnasium 1.4.0's `Reacher-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (2,), float32)`: torques on the two joints (gear 200).
///
/// ## Observation Space
/// 10 values: `cos(qpos[0..2])`, `sin(qpos[0..2])`, the target position `qpos[2..4]`, the joint
/// velocities `qvel[0..2]`, and `(fingertip − target)[x, y]` from the (lagged) body positions.
///
/// ## Rewards
/// `−‖fingertip − target‖ · reward_dist_weight − Σ action² · reward_control_weight`, computed
/// after the step.
///
/// ## Info
/// Step: `reward_dist`, `reward_ctrl` (the two reward terms). No reset info. See
/// [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// Joint angles `qpos0 + U(−0.1, 0.1)`; the target drawn from `U(−0.2, 0.2)²` until it lies
/// within 0.2 of the origin; joint velocities `U(−0.005, 0.005)`, target velocity 0.
///
/// ## Episode End
/// Never terminates. Truncated at 50 steps.
///
/// ## Arguments
/// See [`ReacherConfig`].
///
/// ## Version History
/// v5 (this): distance reward after the step, 10-dim obs. v4: reward from the state before the
/// step, 11-dim obs (includes the always-zero z of the distance vector).
#[derive(Clone, Debug)]
pub struct Reacher {
    config: ReacherConfig,
    nq: usize,
    fingertip: usize,
    target: usize,
}

task_constructors!(Reacher, ReacherConfig);

impl Reacher {
    fn vec(&self, d: &Data) -> [f64; 3] {
        let x = d.xpos();
        let f = x.get(self.fingertip).copied().unwrap_or([0.0; 3]);
        let t = x.get(self.target).copied().unwrap_or([0.0; 3]);
        [f[0] - t[0], f[1] - t[1], f[2] - t[2]]
    }
}

impl Task for Reacher {
    type Config = ReacherConfig;
    const ID: &'static str = "Reacher-v5";
    const INFO_KEYS: &'static [&'static str] = &["reward_dist", "reward_ctrl"];

    config_accessors!(ReacherConfig);
    fn validate(c: &ReacherConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("reward_dist_weight", c.reward_dist_weight)?;
        check_finite_field("reward_control_weight", c.reward_control_weight)
    }
    fn build(c: &ReacherConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 4)?;
        need(Self::ID, &c.xml_file, "nv", nv, 4)?;
        let body = |name: &str| {
            m.name_to_id(MjtObjBase::mjOBJ_BODY, name)
                .ok_or_else(|| EnvError::ModelMismatch {
                    task: Self::ID,
                    xml: c.xml_file.clone(),
                    reason: format!("no body named `{name}`"),
                })
        };
        Ok(Reacher {
            config: c.clone(),
            nq,
            fingertip: body("fingertip")?,
            target: body("target")?,
        })
    }
    fn obs_dim(&self) -> usize {
        4 + (self.nq - 2) + 2 + 2
    }
    fn reset_noise(
        &self,
        rng: &mut ZRng,
        qpos: &mut [f64],
        qvel: &mut [f64],
    ) -> Result<(), EnvError> {
        for q in qpos.iter_mut() {
            *q += uniform(rng, -0.1, 0.1);
        }
        let mut goal = None;
        for _ in 0..10_000 {
            let g = [uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2)];
            if norm(&g) < 0.2 {
                goal = Some(g);
                break;
            }
        }
        let goal = goal.ok_or(EnvError::BadConfig {
            task: Self::ID.into(),
            reason: "no target inside radius 0.2 after 10000 draws".into(),
        })?;
        let n = qpos.len();
        if let Some(t) = qpos.get_mut(n.saturating_sub(2)..) {
            t.copy_from_slice(&goal);
        }
        for v in qvel.iter_mut() {
            *v += uniform(rng, -0.005, 0.005);
        }
        let n = qvel.len();
        if let Some(t) = qvel.get_mut(n.saturating_sub(2)..) {
            t.fill(0.0);
        }
        Ok(())
    }
    fn vel_pos(&self, _d: &Data) -> [f64; 2] {
        [0.0; 2]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let q = d.qpos();
        let th = q.get(..2).unwrap_or(&[]);
        let v = self.vec(d);
        let it = th
            .iter()
            .map(|a| a.cos())
            .chain(th.iter().map(|a| a.sin()))
            .chain(q.iter().skip(2).copied())
            .chain(d.qvel().iter().take(2).copied())
            .chain(v[..2].iter().copied());
        for (o, x) in obs.iter_mut().zip(it) {
            *o = x;
        }
    }
    fn outcome(
        &self,
        d: &Data,
        action: &[f64],
        _before: [f64; 2],
        _dt: f64,
        info: &mut [f64],
    ) -> (f64, bool) {
        let c = &self.config;
        let reward_dist = -norm(&self.vec(d)) * c.reward_dist_weight;
        // `-np.square(action).sum() * w`: float32 throughout for a float32 action (NEP 50).
        let reward_ctrl = if all_f32(action) {
            let s = sum_f32(action.len(), |i| {
                let a = action.get(i).copied().unwrap_or(0.0) as f32;
                a * a
            });
            ((-s) * (c.reward_control_weight as f32)) as f64
        } else {
            -sum_of_squares(action) * c.reward_control_weight
        };
        write_info(info, &[reward_dist, reward_ctrl]);
        (reward_dist + reward_ctrl, false)
    }
}
