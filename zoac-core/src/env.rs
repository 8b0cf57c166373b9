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
        d.deserialize_any(ExtendedF64Visitor)
    }
}

/// The key under which serde_json, built with its `arbitrary_precision` feature (which a
/// downstream crate may turn on for the whole build), hands a number to `deserialize_any`: a
/// one-entry map `{KEY: "<the number's text>"}`. Shared with zoac-envs' readers.
#[doc(hidden)]
pub const SERDE_JSON_NUMBER_TOKEN: &str = "$serde_json::private::Number";

/// Reads one entry of a map given where a number was expected: the number's text if the map
/// is serde_json's `arbitrary_precision` form of a number ([`SERDE_JSON_NUMBER_TOKEN`]), else
/// `invalid_type`. Shared with zoac-envs' readers.
#[doc(hidden)]
pub fn arbitrary_precision_number<'de, A: serde::de::MapAccess<'de>>(
    mut map: A,
    expected: &dyn serde::de::Expected,
) -> std::result::Result<String, A::Error> {
    use serde::de::Error;
    match map.next_key::<String>()?.as_deref() {
        Some(SERDE_JSON_NUMBER_TOKEN) => {
            let text = map.next_value::<String>()?;
            match map.next_key::<serde::de::IgnoredAny>()? {
                None => Ok(text),
                Some(_) => Err(A::Error::invalid_type(serde::de::Unexpected::Map, expected)),
            }
        }
        _ => Err(A::Error::invalid_type(serde::de::Unexpected::Map, expected)),
    }
}

/// A number, or a string `"inf"`, `"-inf"`, `"infinity"`, `"nan"` or a number's text.
/// Written out by hand rather than as an untagged enum, whose buffering does not understand
/// serde_json's `arbitrary_precision` numbers.
struct ExtendedF64Visitor;

impl ExtendedF64Visitor {
    fn parse<E: serde::de::Error>(s: &str) -> std::result::Result<ExtendedF64, E> {
        match s.trim().to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "infinity" | "+infinity" => Ok(ExtendedF64(f64::INFINITY)),
            "-inf" | "-infinity" => Ok(ExtendedF64(f64::NEG_INFINITY)),
            other => other.parse::<f64>().map(ExtendedF64).map_err(|_| {
                E::custom(format!("expected a number or \"inf\"/\"-inf\", got {s:?}"))
            }),
        }
    }
}

impl<'de> serde::de::Visitor<'de> for ExtendedF64Visitor {
    type Value = ExtendedF64;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a number or \"inf\"/\"-inf\"")
    }

    fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<ExtendedF64, E> {
        Ok(ExtendedF64(v))
    }

    fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<ExtendedF64, E> {
        Ok(ExtendedF64(v as f64))
    }

    fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<ExtendedF64, E> {
        Ok(ExtendedF64(v as f64))
    }

    fn visit_str<E: serde::de::Error>(self, s: &str) -> std::result::Result<ExtendedF64, E> {
        Self::parse(s)
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        map: A,
    ) -> std::result::Result<ExtendedF64, A::Error> {
        let text = arbitrary_precision_number(map, &self)?;
        Self::parse(&text)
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

    /// What identifies the task's dynamics beyond its config, or `None` (the default) when
    /// the config says it all. A task that reads data at run time (a model file, a table)
    /// returns a digest of that data here, e.g. zoac-envs' MuJoCo tasks give one of the
    /// compiled model.
    ///
    /// A checkpoint records it, and [`Trainer::resume`](crate::Trainer::resume) refuses a
    /// task whose fingerprint differs from the recorded one, so a run cannot continue on other
    /// dynamics unnoticed. Called when a trainer is built, not on the hot path.
    fn fingerprint(&self) -> Option<String> {
        None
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
    fn fingerprint(&self) -> Option<String> {
        (**self).fingerprint()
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn read(v: serde_json::Value) -> std::result::Result<f64, String> {
        serde_json::from_value::<ExtendedF64>(v)
            .map(|x| x.0)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn extended_f64_reads_numbers_strings_and_arbitrary_precision_numbers() {
        assert_eq!(read(json!(1.5)), Ok(1.5));
        assert_eq!(read(json!(-3)), Ok(-3.0));
        assert_eq!(read(json!(7u64)), Ok(7.0));
        assert_eq!(read(json!("inf")), Ok(f64::INFINITY));
        assert_eq!(read(json!(" -Infinity ")), Ok(f64::NEG_INFINITY));
        assert_eq!(read(json!("0.25")), Ok(0.25));
        assert!(read(json!("nan")).unwrap().is_nan());
        // serde_json with `arbitrary_precision` hands numbers over as this one-entry map.
        assert_eq!(
            read(json!({ SERDE_JSON_NUMBER_TOKEN: "0.1" })),
            Ok(0.1),
            "the arbitrary_precision form"
        );
        assert_eq!(read(json!({ SERDE_JSON_NUMBER_TOKEN: "-12" })), Ok(-12.0));
        // Anything else is refused, saying what was expected.
        for bad in [
            json!("minus-inf"),
            json!(true),
            json!(null),
            json!([1.0]),
            json!({"x": "1"}),
            json!({ SERDE_JSON_NUMBER_TOKEN: "1", "x": "2" }),
        ] {
            let e = read(bad.clone()).unwrap_err();
            assert!(e.contains("inf"), "{bad}: {e}");
        }
        // In TOML (the configs) integers and floats both read.
        #[derive(Deserialize)]
        struct T {
            a: ExtendedF64,
            b: ExtendedF64,
            c: ExtendedF64,
        }
        let t: T = toml::from_str("a = 2\nb = 0.5\nc = \"-inf\"").unwrap();
        assert_eq!((t.a.0, t.b.0, t.c.0), (2.0, 0.5, f64::NEG_INFINITY));
    }

    #[test]
    fn box_space_round_trips_through_json() {
        let b = BoxSpace {
            low: vec![f64::NEG_INFINITY, -1.0],
            high: vec![f64::INFINITY, 2.5],
        };
        let s = serde_json::to_string(&b).unwrap();
        assert_eq!(s, r#"{"low":["-inf",-1.0],"high":["inf",2.5]}"#);
        assert_eq!(serde_json::from_str::<BoxSpace>(&s).unwrap(), b);
    }
}
