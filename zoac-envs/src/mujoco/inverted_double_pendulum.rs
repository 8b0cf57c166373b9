//! InvertedDoublePendulum-v5.

use super::Data;
use super::env::{Task, check_common, check_finite_field, check_scale, need, size, write_info};
use crate::error::EnvError;
use mujoco_rs::wrappers::MjModel;
use serde::{Deserialize, Serialize};

/// Constructor arguments of [InvertedDoublePendulum-v5](InvertedDoublePendulum), with
/// Gymnasium's v5 defaults.
///
/// | field | default | meaning |
/// |---|---|---|
/// | `xml_file` | `"inverted_double_pendulum.xml"` | model |
/// | `frame_skip` | 5 | `mj_step` calls per env step (dt = 0.01 × 5 = 0.05) |
/// | `max_episode_steps` | 1000 | TimeLimit (`None`: no limit) |
/// | `healthy_reward` | 10.0 | reward per step while not terminated |
/// | `reset_noise_scale` | 0.1 | uniform half-width on qpos, normal scale on qvel |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InvertedDoublePendulumConfig {
    /// Model file.
    pub xml_file: String,
    /// `mj_step` calls per env step.
    pub frame_skip: usize,
    /// TimeLimit.
    pub max_episode_steps: Option<usize>,
    /// Alive bonus.
    pub healthy_reward: f64,
    /// Reset noise scale.
    pub reset_noise_scale: f64,
}

impl Default for InvertedDoublePendulumConfig {
    fn default() -> Self {
        InvertedDoublePendulumConfig {
            xml_file: "inverted_double_pendulum.xml".into(),
            frame_skip: 5,
            max_episode_steps: Some(1000),
            healthy_reward: 10.0,
            reset_noise_scale: 0.1,
        }
    }
}

/// **InvertedDoublePendulum-v5**: a cart with two poles stacked on it; keep the tip high. The
/// twin of Gymnasium 1.4.0's `InvertedDoublePendulum-v5`.
///
/// ## Action Space
/// `Box(-1, 1, (1,), float32)`: the force on the cart (gear 500).
///
/// ## Observation Space
/// 9 values: cart position; sin of both pole angles; cos of both; `clip(qvel, -10, 10)` (3);
/// `clip(qfrc_constraint[0], -10, 10)` (the constraint force on the cart).
///
/// ## Rewards
/// `healthy_reward · (not terminated) − (0.01 x² + (z − 2)²) − (1e-3 ω1² + 5e-3 ω2²)`, where
/// `(x, _, z)` is the (lagged) world position of the site `tip` and ω the raw pole velocities.
///
/// ## Info
/// Step: `reward_survive` (the alive bonus), `distance_penalty`, `velocity_penalty` (both
/// negated, as subtracted). No reset info. See [`MujocoEnv::info`](super::MujocoEnv::info).
///
/// ## Starting State
/// `qpos0 + U(−s, s)`, velocities `s · N(0, 1)`, `s = reset_noise_scale`.
///
/// ## Episode End
/// Terminated when the tip's height `z <= 1`. Truncated at 1000 steps.
///
/// ## Arguments
/// See [`InvertedDoublePendulumConfig`].
///
/// ## Version History
/// v5 (this): 9-dim obs (only the cart's constraint force), alive bonus only when not
/// terminated. v4: 11-dim obs (all three constraint forces), bonus on every step.
#[derive(Clone, Debug)]
pub struct InvertedDoublePendulum {
    config: InvertedDoublePendulumConfig,
    nq: usize,
    nv: usize,
}

task_constructors!(InvertedDoublePendulum, InvertedDoublePendulumConfig);

impl Task for InvertedDoublePendulum {
    type Config = InvertedDoublePendulumConfig;
    const ID: &'static str = "InvertedDoublePendulum-v5";
    const INFO_KEYS: &'static [&'static str] =
        &["reward_survive", "distance_penalty", "velocity_penalty"];

    config_accessors!(InvertedDoublePendulumConfig, reset_noise = Normal);
    fn validate(c: &InvertedDoublePendulumConfig) -> Result<(), EnvError> {
        check_common(c.frame_skip, c.max_episode_steps)?;
        check_finite_field("healthy_reward", c.healthy_reward)?;
        check_scale("reset_noise_scale", c.reset_noise_scale)
    }
    fn build(c: &InvertedDoublePendulumConfig, m: &MjModel) -> Result<Self, EnvError> {
        let (nq, nv) = (size(m.nq()), size(m.nv()));
        need(Self::ID, &c.xml_file, "nq", nq, 1)?;
        need(Self::ID, &c.xml_file, "nv", nv, 3)?;
        need(Self::ID, &c.xml_file, "nsite", size(m.nsite()), 1)?;
        Ok(InvertedDoublePendulum {
            config: c.clone(),
            nq,
            nv,
        })
    }
    fn obs_dim(&self) -> usize {
        1 + 2 * (self.nq - 1) + self.nv + 1
    }
    fn vel_pos(&self, _d: &Data) -> [f64; 2] {
        [0.0; 2]
    }
    fn observe(&self, d: &Data, obs: &mut [f64]) {
        let q = d.qpos();
        let angles = q.get(1..).unwrap_or(&[]);
        let it = q
            .iter()
            .take(1)
            .copied()
            .chain(angles.iter().map(|a| a.sin()))
            .chain(angles.iter().map(|a| a.cos()))
            .chain(d.qvel().iter().map(|v| v.clamp(-10.0, 10.0)))
            .chain(
                d.qfrc_constraint()
                    .iter()
                    .take(1)
                    .map(|v| v.clamp(-10.0, 10.0)),
            );
        for (o, v) in obs.iter_mut().zip(it) {
            *o = v;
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
        let tip = d.site_xpos().first().copied().unwrap_or([f64::NAN; 3]);
        let (x, y) = (tip[0], tip[2]);
        let terminated = y <= 1.0;
        let qv = d.qvel();
        let v1 = qv.get(1).copied().unwrap_or(0.0);
        let v2 = qv.get(2).copied().unwrap_or(0.0);
        let dist = 0.01 * (x * x) + (y - 2.0) * (y - 2.0);
        let vel = 1e-3 * (v1 * v1) + 5e-3 * (v2 * v2);
        let alive = self.config.healthy_reward * f64::from(u8::from(!terminated));
        write_info(info, &[alive, -dist, -vel]);
        (alive - dist - vel, terminated)
    }
}
