//! The task contract: [`Env`], with Gymnasium's semantics, and [`EnvFactory`].

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// The outcome of one [`Env::step`], Gymnasium style. The observation is written into the
/// caller's buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The reward of this transition.
    pub reward: f64,
    /// The episode reached a terminal state of the MDP: do **not** bootstrap past it.
    pub terminated: bool,
    /// The episode was cut by a time limit (or another condition outside the MDP): bootstrap.
    pub truncated: bool,
}

impl Step {
    /// `terminated || truncated`.
    #[inline]
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A box `[low, high]` per coordinate (bounds may be infinite; serialized as the strings
/// `"inf"` and `"-inf"`, since JSON has no infinity).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bounds.
    #[serde(with = "bounds_serde")]
    pub low: Vec<f64>,
    /// Upper bounds.
    #[serde(with = "bounds_serde")]
    pub high: Vec<f64>,
}

/// A number that may be infinite, as serde sees it: a JSON/TOML number when finite, else the
/// string `"inf"`, `"-inf"` or `"nan"` (JSON cannot hold them; serde_json would write `null` and
/// not read it back). Reading also takes `"infinity"`, `"+inf"` and numeric strings. Shared by
/// [`BoxSpace`] and the task configs' ranges (zoac-envs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtendedF64(pub f64);

impl Serialize for ExtendedF64 {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self.0 {
            x if x.is_finite() => s.serialize_f64(x),
            x if x > 0.0 => s.serialize_str("inf"),
            x if x < 0.0 => s.serialize_str("-inf"),
            _ => s.serialize_str("nan"),
        }
    }
}

impl<'de> Deserialize<'de> for ExtendedF64 {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Num {
            F(f64),
            S(String),
        }
        match Num::deserialize(d)? {
            Num::F(v) => Ok(ExtendedF64(v)),
            Num::S(s) => match s.trim().to_ascii_lowercase().as_str() {
                "inf" | "+inf" | "infinity" | "+infinity" => Ok(ExtendedF64(f64::INFINITY)),
                "-inf" | "-infinity" => Ok(ExtendedF64(f64::NEG_INFINITY)),
                other => other.parse::<f64>().map(ExtendedF64).map_err(|_| {
                    serde::de::Error::custom(format!(
                        "expected a number or \"inf\"/\"-inf\", got {s:?}"
                    ))
                }),
            },
        }
    }
}

/// `Vec<f64>` as [`ExtendedF64`]s (`#[serde(with = "bounds_serde")]`).
mod bounds_serde {
    use super::ExtendedF64;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|&x| ExtendedF64(x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<ExtendedF64>::deserialize(d)?
            .into_iter()
            .map(|x| x.0)
            .collect())
    }
}

impl BoxSpace {
    /// A box with the same bounds on each of `dim` coordinates.
    pub fn uniform(dim: usize, low: f64, high: f64) -> Self {
        BoxSpace {
            low: vec![low; dim],
            high: vec![high; dim],
        }
    }
    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.low.len()
    }
}

/// The internal state of a task, for exact checkpoints of running episodes.
///
/// Opaque to the engine: the task writes what it needs to continue bit-identically.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnvSnapshot {
    /// Real-valued state (positions, velocities, solver warm start, …).
    pub reals: Vec<f64>,
    /// Integer state (step counters, RNG words, …).
    pub ints: Vec<u64>,
}

/// A reinforcement-learning task with Gymnasium's contract.
///
/// * `reset(seed)` starts an episode; `Some(seed)` reseeds the task's own RNG (a named PRNG
///   owned by the task), `None` continues its stream.
/// * `step(action)` advances one step; the episode ends when `terminated` (a terminal state: no
///   bootstrapping) or `truncated` (a time limit: bootstrap) is set. After either, call `reset`.
///
/// Implementations refuse actions of the wrong length and non-finite actions with an error, and
/// report non-finite observations or rewards as errors instead of returning them.
pub trait Env: Send {
    /// Observation length.
    fn obs_dim(&self) -> usize;
    /// Action length.
    fn act_dim(&self) -> usize;
    /// Action bounds.
    fn action_space(&self) -> BoxSpace;
    /// Observation bounds (often infinite).
    fn observation_space(&self) -> BoxSpace;
    /// The time limit (Gymnasium's `max_episode_steps`), if any.
    fn max_episode_steps(&self) -> Option<usize>;

    /// Starts a new episode and writes the first observation into `obs`.
    ///
    /// # Errors
    /// A length mismatch on `obs`, or a task failure.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()>;

    /// Applies `action` and writes the next observation into `obs`.
    ///
    /// # Errors
    /// A wrong action length, a non-finite action, a non-finite result, or a task failure
    /// (such as a physics instability).
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step>;

    /// The state needed to continue the running episode exactly, or `None` when the task cannot
    /// save it (then a resumed run restarts the episodes that were running).
    fn snapshot(&self) -> Option<EnvSnapshot> {
        None
    }

    /// Restores a state from [`Env::snapshot`].
    ///
    /// # Errors
    /// A snapshot that does not fit this task.
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<()> {
        let _ = snapshot;
        Err(crate::Error::CheckpointMismatch(
            "this task cannot restore snapshots".into(),
        ))
    }
}

impl Env for Box<dyn Env> {
    fn obs_dim(&self) -> usize {
        (**self).obs_dim()
    }
    fn act_dim(&self) -> usize {
        (**self).act_dim()
    }
    fn action_space(&self) -> BoxSpace {
        (**self).action_space()
    }
    fn observation_space(&self) -> BoxSpace {
        (**self).observation_space()
    }
    fn max_episode_steps(&self) -> Option<usize> {
        (**self).max_episode_steps()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<()> {
        (**self).reset(seed, obs)
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step> {
        (**self).step(action, obs)
    }
    fn snapshot(&self) -> Option<EnvSnapshot> {
        (**self).snapshot()
    }
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<()> {
        (**self).restore(snapshot)
    }
}

/// Makes task instances, one per worker (and per evaluation slot).
///
/// Implemented for any `Fn() -> Result<E> + Send + Sync`, so a closure is a factory.
/// Expensive shared data (a compiled MuJoCo model) lives in the factory; instances share it.
pub trait EnvFactory: Send + Sync {
    /// The task type made.
    type Env: Env;
    /// Makes a new, independent instance.
    ///
    /// # Errors
    /// Whatever the task's constructor reports.
    fn make(&self) -> Result<Self::Env>;
}

impl<E: Env, F: Fn() -> Result<E> + Send + Sync> EnvFactory for F {
    type Env = E;
    fn make(&self) -> Result<E> {
        self()
    }
}

impl<E: Env> EnvFactory for Box<dyn EnvFactory<Env = E>> {
    type Env = E;
    fn make(&self) -> Result<E> {
        (**self).make()
    }
}
