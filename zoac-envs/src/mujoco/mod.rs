//! The Gymnasium v5 MuJoCo tasks, on libmujoco 3.17.0 through mujoco-rs.
//!
//! Each task is the twin of its Gymnasium 1.4.0 `-v5` environment (spec:
//! `specs/gymnasium-envs.md`): the same XML model, the same call sequence
//! (reset: `mj_resetData`, qpos/qvel, `mj_forward`; step: ctrl, `mj_step` × frame_skip,
//! `mj_rnePostConstraint`), the same lagged kinematics, intervals, rewards (numpy's float32 and
//! summation order included) and TimeLimit. Reset noise comes from the task's own
//! [`ZRng`](zoac_core::seed::ZRng), seeded by `reset(Some(seed))`, so seeded resets are
//! reproducible but do not reproduce numpy's streams.
//!
//! Actions arrive as `f64` and go to `ctrl` unchanged (no clipping: MuJoCo clamps to
//! `ctrlrange` itself). Control costs follow numpy 2: an action whose entries are all exactly
//! `float32` values (what a Gymnasium agent passes) is costed in `float32` arithmetic, any other
//! action in `float64`, as Gymnasium does for a `float64` action.
//!
//! One compiled model per task is shared by every instance ([`MujocoFactory`] holds an
//! `Arc<MjModel>`); each instance ([`MujocoEnv`]) owns one `MjData`.
//!
//! Set-up: `scripts/setup-mujoco.sh`. The XML models are looked up in `ZOAC_MUJOCO_ASSETS` (run
//! time), else in the folder that variable named at build time (`third_party/mujoco/assets`).

/// The constructors every task type has: `factory(config)` and the registry entry.
macro_rules! task_constructors {
    ($task:ident, $config:ident) => {
        impl $task {
            /// A factory (one compiled model, shared by its instances) with the given config.
            ///
            /// # Errors
            /// See [`MujocoFactory::new`](crate::mujoco::MujocoFactory::new).
            pub fn factory(
                config: $config,
            ) -> Result<crate::mujoco::MujocoFactory<Self>, crate::error::EnvError> {
                crate::mujoco::MujocoFactory::new(config)
            }

            /// The registry entry: a boxed factory from an optional JSON config.
            ///
            /// # Errors
            /// A bad config or a failed model load.
            pub fn registry_make(
                config: Option<&serde_json::Value>,
            ) -> Result<crate::registry::DynEnvFactory, crate::error::EnvError> {
                crate::mujoco::MujocoFactory::<Self>::registry_make(config)
            }
        }
    };
}

/// The [`Task`] methods that only read the config: `xml_file`, `frame_skip`,
/// `max_episode_steps` (fields every task config has) and `config` (the task's `config` field);
/// with `reset_noise = Uniform | Normal` also `reset_noise`, the shared draw
/// (`env::add_reset_noise`) with the config's `reset_noise_scale`.
macro_rules! config_accessors {
    ($config:ty) => {
        fn xml_file(c: &$config) -> &str {
            &c.xml_file
        }
        fn frame_skip(c: &$config) -> usize {
            c.frame_skip
        }
        fn max_episode_steps(c: &$config) -> Option<usize> {
            c.max_episode_steps
        }
        fn config(&self) -> &$config {
            &self.config
        }
    };
    ($config:ty, reset_noise = $vel:ident) => {
        config_accessors!($config);
        fn reset_noise(
            &self,
            rng: &mut zoac_core::seed::ZRng,
            qpos: &mut [f64],
            qvel: &mut [f64],
        ) -> Result<(), crate::error::EnvError> {
            crate::mujoco::env::add_reset_noise(
                rng,
                self.config.reset_noise_scale,
                crate::mujoco::env::VelNoise::$vel,
                qpos,
                qvel,
            );
            Ok(())
        }
    };
}

mod env;
mod setup;

mod ant;
mod half_cheetah;
mod hopper;
mod humanoid;
mod inverted_double_pendulum;
mod inverted_pendulum;
mod reacher;
mod swimmer;
mod walker2d;

pub use ant::{Ant, AntConfig, BodyRef};
pub use env::{MujocoEnv, MujocoFactory, Task};
pub use half_cheetah::{HalfCheetah, HalfCheetahConfig};
pub use hopper::{Hopper, HopperConfig};
pub use humanoid::{Humanoid, HumanoidConfig};
pub use inverted_double_pendulum::{InvertedDoublePendulum, InvertedDoublePendulumConfig};
pub use inverted_pendulum::{InvertedPendulum, InvertedPendulumConfig};
pub use reacher::{Reacher, ReacherConfig};
pub use setup::{ASSETS_ENV, assets_dir, check_library, load_model};
pub use swimmer::{Swimmer, SwimmerConfig};
pub use walker2d::{Walker2d, Walker2dConfig};

/// The simulation data type used by the tasks: one `MjData` owning a share of the model.
pub type Data = mujoco_rs::wrappers::MjData<std::sync::Arc<mujoco_rs::wrappers::MjModel>>;
