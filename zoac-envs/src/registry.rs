//! Builds tasks from their Gymnasium ids.
//!
//! ```no_run
//! use zoac_core::{Env, EnvFactory};
//! let factory = zoac_envs::make("Hopper-v5")?;
//! let mut env = factory.make()?;
//! let mut obs = vec![0.0; env.obs_dim()];
//! env.reset(Some(0), &mut obs)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Adding a task is one line in [`TASKS`]: its id and a function that builds its factory from
//! an optional JSON object of constructor arguments (see [`TaskEntry`]).

use crate::error::EnvError;
use zoac_core::{Env, EnvFactory};

/// A factory of boxed tasks, as the registry returns it.
pub type DynEnvFactory = Box<dyn EnvFactory<Env = Box<dyn Env>>>;

/// One registered task.
#[derive(Clone, Copy, Debug)]
pub struct TaskEntry {
    /// Gymnasium id, e.g. `"Hopper-v5"`.
    pub id: &'static str,
    /// Builds the factory. The argument is the task's config as a JSON object (missing fields
    /// take their Gymnasium defaults; unknown fields are an error), or `None` for all defaults.
    pub make: fn(Option<&serde_json::Value>) -> Result<DynEnvFactory, EnvError>,
}

/// Every task id this build knows, with its builder.
pub const TASKS: &[TaskEntry] = &[
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "InvertedPendulum-v5",
        make: crate::mujoco::InvertedPendulum::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "InvertedDoublePendulum-v5",
        make: crate::mujoco::InvertedDoublePendulum::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Hopper-v5",
        make: crate::mujoco::Hopper::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Walker2d-v5",
        make: crate::mujoco::Walker2d::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "HalfCheetah-v5",
        make: crate::mujoco::HalfCheetah::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Ant-v5",
        make: crate::mujoco::Ant::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Swimmer-v5",
        make: crate::mujoco::Swimmer::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Reacher-v5",
        make: crate::mujoco::Reacher::registry_make,
    },
    #[cfg(feature = "mujoco")]
    TaskEntry {
        id: "Humanoid-v5",
        make: crate::mujoco::Humanoid::registry_make,
    },
    TaskEntry {
        id: "Pendulum-v1",
        make: crate::classic::Pendulum::registry_make,
    },
    TaskEntry {
        id: "MountainCarContinuous-v0",
        make: crate::classic::MountainCarContinuous::registry_make,
    },
];

/// The registered ids, in registry order.
pub fn ids() -> Vec<&'static str> {
    TASKS.iter().map(|t| t.id).collect()
}

/// The factory for `id` with Gymnasium's default arguments.
///
/// # Errors
/// [`EnvError::UnknownTask`] for an unregistered id, or whatever building the task reports
/// (for MuJoCo tasks: a missing library or model, see [`EnvError::MujocoSetup`]).
pub fn make(id: &str) -> Result<DynEnvFactory, EnvError> {
    make_with(id, None)
}

/// The factory for `id` with constructor arguments given as a JSON object (field names as in
/// Gymnasium, e.g. `{"ctrl_cost_weight": 0.01}`).
///
/// # Errors
/// As [`make`], plus [`EnvError::BadConfig`] / [`EnvError::InvalidConfig`] for bad arguments.
pub fn make_with(id: &str, config: Option<&serde_json::Value>) -> Result<DynEnvFactory, EnvError> {
    match TASKS.iter().find(|t| t.id == id) {
        Some(t) => (t.make)(config),
        None => Err(EnvError::UnknownTask {
            id: id.to_string(),
            known: ids().join(", "),
        }),
    }
}

/// Decodes an optional JSON config into `C` (defaults when `None`), for [`TaskEntry::make`]
/// functions.
///
/// # Errors
/// [`EnvError::BadConfig`] naming the task and the decoder's message.
pub fn decode_config<C: serde::de::DeserializeOwned + Default>(
    task: &str,
    config: Option<&serde_json::Value>,
) -> Result<C, EnvError> {
    match config {
        None => Ok(C::default()),
        Some(v) => serde_json::from_value(v.clone()).map_err(|e| EnvError::BadConfig {
            task: task.to_string(),
            reason: e.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_id_lists_known_ids() {
        let e = make("NoSuchTask-v0").err().unwrap();
        let msg = e.to_string();
        assert!(msg.contains("NoSuchTask-v0"));
        for id in ids() {
            assert!(msg.contains(id));
        }
    }

    #[test]
    fn ids_are_unique() {
        let mut v = ids();
        v.sort_unstable();
        let n = v.len();
        v.dedup();
        assert_eq!(v.len(), n);
    }
}
