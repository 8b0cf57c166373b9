//! Classic-control tasks in pure Rust, reproducing Gymnasium 1.4.0 bit for bit.
//!
//! * [`Pendulum`]: `Pendulum-v1` (swing up and balance a pendulum; never terminates).
//! * [`MountainCarContinuous`]: `MountainCarContinuous-v0` (drive an under-powered car up a hill).
//!
//! Both follow Gymnasium's arithmetic exactly, including where it runs in `f32` (Gymnasium's
//! actions are `float32`, and numpy 2 keeps `float32` arithmetic in `float32`): replaying a
//! recorded Gymnasium trajectory from its initial state gives bit-identical observations,
//! rewards and flags (see `zoac-envs/tests/classic_conformance.rs`). Actions arrive as `f64`
//! and are rounded to `f32` first, as Gymnasium's `float32` action space does.
//!
//! Differences from Gymnasium, by design:
//! * the reset noise comes from the task's own [`ZRng`] (seeded by `reset(Some(seed))`), not
//!   from numpy's PCG64, so seeded resets give other start states than Gymnasium's (to
//!   reproduce a Gymnasium episode, use the tasks' `set_state`);
//! * Gymnasium's reset `options` are config fields;
//! * the `TimeLimit` wrapper is built in (`max_episode_steps`);
//! * before the first seeded reset, the RNG is seeded with 0 (Gymnasium would use OS entropy).

use crate::error::EnvError;
use rand::Rng;
use rand::SeedableRng;
use zoac_core::seed::ZRng;

pub mod mountain_car;
pub mod pendulum;

pub use mountain_car::{MountainCarContinuous, MountainCarContinuousConfig, StateDtype};
pub use pendulum::{Pendulum, PendulumConfig};

/// A uniform draw in `[low, high)`, computed as numpy's `Generator.uniform` does
/// (`low + (high - low) * u` with a 53-bit `u` in `[0, 1)`), but from our own RNG.
#[inline]
pub(crate) fn uniform(rng: &mut ZRng, low: f64, high: f64) -> f64 {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    let u = (rng.next_u64() >> 11) as f64 * SCALE;
    low + (high - low) * u
}

/// The RNG used before the first seeded reset.
pub(crate) fn initial_rng() -> ZRng {
    ZRng::seed_from_u64(0)
}

pub(crate) use zoac_core::seed::rng_words;

/// An RNG from the four state words of [`rng_words`], or an error naming the task.
pub(crate) fn rng_from_words(task: &'static str, words: &[u64]) -> Result<ZRng, EnvError> {
    zoac_core::seed::rng_from_words(words).ok_or_else(|| EnvError::BadSnapshot {
        task,
        reason: format!("RNG state must be 4 words, not all zero; got {words:?}"),
    })
}

/// Reads a boolean stored as 0/1 in a snapshot.
pub(crate) fn snapshot_bool(task: &'static str, what: &str, x: u64) -> Result<bool, EnvError> {
    match x {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(EnvError::BadSnapshot {
            task,
            reason: format!("{what} flag must be 0 or 1, got {x}"),
        }),
    }
}

/// Validates an optional time limit: `Some(0)` is refused.
pub(crate) fn check_time_limit(limit: Option<usize>) -> Result<(), EnvError> {
    match limit {
        Some(0) => Err(EnvError::invalid(
            "max_episode_steps",
            0,
            "must be at least 1 (or None for no limit)",
        )),
        _ => Ok(()),
    }
}

/// Validates a finite setting.
pub(crate) fn check_finite_setting(field: &'static str, x: f64) -> Result<(), EnvError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(EnvError::invalid(field, x, "must be finite"))
    }
}

/// The one action value of a one-dimensional task, checked and rounded to `f32`.
#[inline]
pub(crate) fn scalar_action(action: &[f64]) -> Result<f32, EnvError> {
    crate::error::check_len("action", 1, action.len())?;
    crate::error::check_finite("action", action)?;
    match action.first() {
        // A finite f64 beyond the f32 range would become ±inf in Gymnasium's float32 space.
        Some(&a) if !(a as f32).is_finite() => Err(EnvError::NonFinite {
            what: "action (rounded to f32)",
            index: 0,
            value: a,
        }),
        Some(&a) => Ok(a as f32),
        None => Err(EnvError::LengthMismatch {
            name: "action",
            expected: 1,
            got: 0,
        }),
    }
}

/// `true` when the time limit is reached after `elapsed` steps.
#[inline]
pub(crate) fn truncated(limit: Option<usize>, elapsed: usize) -> bool {
    limit.is_some_and(|m| elapsed >= m)
}

/// The ids of the classic-control tasks, in registry order.
pub fn classic_ids() -> &'static [&'static str] {
    &[Pendulum::ID, MountainCarContinuous::ID]
}

/// Decodes optional settings given as a JSON object (missing fields take Gymnasium's defaults,
/// unknown fields are an error) and validates them.
fn decode<C: serde::de::DeserializeOwned + Default>(
    task: &'static str,
    settings: Option<&serde_json::Value>,
) -> Result<C, EnvError> {
    match settings {
        None => Ok(C::default()),
        Some(v) => C::deserialize(v).map_err(|e| EnvError::BadConfig {
            task: task.to_string(),
            reason: e.to_string(),
        }),
    }
}

/// Makes a classic-control task from its Gymnasium id, with settings given as an optional JSON
/// object of its config fields (e.g. `{"g": 9.81}` for `Pendulum-v1`; `None` = all defaults).
///
/// ```
/// use zoac_core::Env;
/// let mut env = zoac_envs::classic::make_classic("Pendulum-v1", None)?;
/// let mut obs = vec![0.0; env.obs_dim()];
/// env.reset(Some(7), &mut obs)?;
/// let step = env.step(&[0.5], &mut obs)?;
/// assert!(step.reward <= 0.0 && !step.terminated);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`EnvError::UnknownTask`] for another id, [`EnvError::BadConfig`] for settings that do not
/// decode, [`EnvError::InvalidConfig`] for values out of range.
pub fn make_classic(
    id: &str,
    settings: Option<&serde_json::Value>,
) -> Result<Box<dyn zoac_core::Env>, EnvError> {
    if id == Pendulum::ID {
        Ok(Box::new(Pendulum::new(decode(Pendulum::ID, settings)?)?))
    } else if id == MountainCarContinuous::ID {
        Ok(Box::new(MountainCarContinuous::new(decode(
            MountainCarContinuous::ID,
            settings,
        )?)?))
    } else {
        Err(EnvError::UnknownTask {
            id: id.to_string(),
            known: classic_ids().join(", "),
        })
    }
}

/// A factory of boxed tasks, as the crate's registry hands them out.
pub type ClassicFactory = Box<dyn zoac_core::EnvFactory<Env = Box<dyn zoac_core::Env>>>;

/// The factory for a classic task: settings are decoded and validated once, here; every
/// `make()` then builds a fresh instance from the decoded config.
///
/// # Errors
/// As [`make_classic`].
pub fn classic_factory(
    id: &str,
    settings: Option<&serde_json::Value>,
) -> Result<ClassicFactory, EnvError> {
    if id == Pendulum::ID {
        let config: PendulumConfig = decode(Pendulum::ID, settings)?;
        config.validate()?;
        let make = move || -> zoac_core::Result<Box<dyn zoac_core::Env>> {
            Ok(Box::new(Pendulum::new(config.clone())?))
        };
        Ok(Box::new(make))
    } else if id == MountainCarContinuous::ID {
        let config: MountainCarContinuousConfig = decode(MountainCarContinuous::ID, settings)?;
        config.validate()?;
        let make = move || -> zoac_core::Result<Box<dyn zoac_core::Env>> {
            Ok(Box::new(MountainCarContinuous::new(config.clone())?))
        };
        Ok(Box::new(make))
    } else {
        Err(EnvError::UnknownTask {
            id: id.to_string(),
            known: classic_ids().join(", "),
        })
    }
}

impl Pendulum {
    /// Registry entry point: the factory for `Pendulum-v1` with JSON settings.
    ///
    /// # Errors
    /// As [`make_classic`].
    pub fn registry_make(settings: Option<&serde_json::Value>) -> Result<ClassicFactory, EnvError> {
        classic_factory(Self::ID, settings)
    }
}

impl MountainCarContinuous {
    /// Registry entry point: the factory for `MountainCarContinuous-v0` with JSON settings.
    ///
    /// # Errors
    /// As [`make_classic`].
    pub fn registry_make(settings: Option<&serde_json::Value>) -> Result<ClassicFactory, EnvError> {
        classic_factory(Self::ID, settings)
    }
}
