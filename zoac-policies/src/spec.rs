//! [`PolicySpec`]: which controller, with which options, as data; [`build`] makes it.

use crate::decision_table::{DecisionTable, DecisionTableConfig};
use crate::error::{PolicyError, Result};
use crate::linear::{Linear, LinearConfig};
use crate::mlp::{Mlp, MlpConfig};
use crate::pid::{Pid, PidConfig};
use crate::quantized::{QuantizedMlp, QuantizedMlpConfig};
use crate::toeplitz::{Toeplitz, ToeplitzConfig};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use zoac_core::{BoxSpace, Policy};

/// A controller kind and its options (the sizes come from the task: observation and action
/// dimensions and action bounds are given to [`build`]).
///
/// Serialized with a `kind` tag in kebab-case, the names the CLI uses:
///
/// ```
/// use zoac_policies::{MlpConfig, PolicySpec};
/// let spec: PolicySpec =
///     serde_json::from_str(r#"{"kind": "mlp", "hidden": [128, 128]}"#).unwrap();
/// assert_eq!(
///     spec,
///     PolicySpec::Mlp(MlpConfig { hidden: vec![128, 128], ..MlpConfig::default() })
/// );
/// // The short form of `FromStr`: kind, then options after a colon.
/// assert_eq!("mlp:128,128".parse::<PolicySpec>().unwrap(), spec);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PolicySpec {
    /// [`Linear`]: `linear`.
    Linear(LinearConfig),
    /// [`Toeplitz`]: `toeplitz`.
    Toeplitz(ToeplitzConfig),
    /// [`Mlp`]: `mlp`.
    Mlp(MlpConfig),
    /// [`QuantizedMlp`]: `quantized-mlp`.
    QuantizedMlp(QuantizedMlpConfig),
    /// [`Pid`]: `pid`.
    Pid(PidConfig),
    /// [`DecisionTable`]: `decision-table`.
    DecisionTable(DecisionTableConfig),
}

/// The kind names, as in specs and on the command line.
pub const KINDS: [&str; 6] = [
    "linear",
    "toeplitz",
    "mlp",
    "quantized-mlp",
    "pid",
    "decision-table",
];

impl PolicySpec {
    /// The kind's name (`linear`, `toeplitz`, `mlp`, `quantized-mlp`, `pid`, `decision-table`).
    pub fn kind(&self) -> &'static str {
        match self {
            PolicySpec::Linear(_) => "linear",
            PolicySpec::Toeplitz(_) => "toeplitz",
            PolicySpec::Mlp(_) => "mlp",
            PolicySpec::QuantizedMlp(_) => "quantized-mlp",
            PolicySpec::Pid(_) => "pid",
            PolicySpec::DecisionTable(_) => "decision-table",
        }
    }

    /// The kind with its default options.
    ///
    /// # Errors
    /// An unknown name.
    pub fn default_for(kind: &str) -> Result<Self> {
        Ok(match kind {
            "linear" => PolicySpec::Linear(LinearConfig::default()),
            "toeplitz" => PolicySpec::Toeplitz(ToeplitzConfig::default()),
            "mlp" => PolicySpec::Mlp(MlpConfig::default()),
            "quantized-mlp" => PolicySpec::QuantizedMlp(QuantizedMlpConfig::default()),
            "pid" => PolicySpec::Pid(PidConfig::default()),
            "decision-table" => PolicySpec::DecisionTable(DecisionTableConfig::default()),
            other => {
                return Err(PolicyError::Parse {
                    spec: other.to_string(),
                    reason: format!("unknown policy kind; known: {}", KINDS.join(", ")),
                });
            }
        })
    }

    /// Builds the controller (see [`build`]).
    ///
    /// # Errors
    /// See [`build`].
    pub fn build<R: Rng + ?Sized>(
        &self,
        obs_dim: usize,
        act_dim: usize,
        bounds: &BoxSpace,
        rng: &mut R,
    ) -> Result<Box<dyn Policy>> {
        build(self, obs_dim, act_dim, bounds, rng)
    }

    /// The number of parameters the controller has for these sizes, without building it.
    ///
    /// # Errors
    /// A decision table whose inputs are invalid for `obs_dim`.
    pub fn num_params(&self, obs_dim: usize, act_dim: usize) -> Result<usize> {
        Ok(match self {
            PolicySpec::Linear(c) => Linear::count(obs_dim, act_dim, c),
            PolicySpec::Toeplitz(_) => Toeplitz::count(obs_dim, act_dim),
            PolicySpec::Mlp(c) => Mlp::count(obs_dim, act_dim, &c.hidden),
            PolicySpec::QuantizedMlp(c) => QuantizedMlp::count(obs_dim, act_dim, &c.hidden),
            PolicySpec::Pid(_) => Pid::count(act_dim),
            PolicySpec::DecisionTable(c) => DecisionTable::count(obs_dim, act_dim, c)?,
        })
    }
}

/// Builds the controller `spec` describes for a task with `obs_dim` observations, `act_dim`
/// actions and action bounds `bounds`. Randomly initialised kinds (the MLPs) draw from `rng`,
/// the caller's seeded PRNG; the others start at zero.
///
/// ```
/// use rand::SeedableRng;
/// use zoac_core::{BoxSpace, Parameterized, seed::ZRng};
/// use zoac_policies::{PolicySpec, build};
/// let spec: PolicySpec = "toeplitz".parse().unwrap();
/// let mut rng = ZRng::seed_from_u64(0);
/// let policy = build(&spec, 11, 3, &BoxSpace::uniform(3, -1.0, 1.0), &mut rng).unwrap();
/// assert_eq!(policy.num_params(), 13);
/// ```
///
/// # Errors
/// Whatever the kind's constructor refuses: zero sizes, bounds of the wrong length, infinite
/// bounds for the tanh-scaled MLPs, invalid options.
pub fn build<R: Rng + ?Sized>(
    spec: &PolicySpec,
    obs_dim: usize,
    act_dim: usize,
    bounds: &BoxSpace,
    rng: &mut R,
) -> Result<Box<dyn Policy>> {
    Ok(match spec {
        PolicySpec::Linear(c) => Box::new(Linear::new(obs_dim, act_dim, c)?),
        PolicySpec::Toeplitz(c) => Box::new(Toeplitz::new(obs_dim, act_dim, c)?),
        PolicySpec::Mlp(c) => Box::new(Mlp::new(obs_dim, act_dim, bounds, c, rng)?),
        PolicySpec::QuantizedMlp(c) => {
            Box::new(QuantizedMlp::new(obs_dim, act_dim, bounds, c, rng)?)
        }
        PolicySpec::Pid(c) => Box::new(Pid::new(obs_dim, act_dim, bounds, c)?),
        PolicySpec::DecisionTable(c) => Box::new(DecisionTable::new(obs_dim, act_dim, bounds, c)?),
    })
}

fn parse_err(spec: &str, reason: impl Into<String>) -> PolicyError {
    PolicyError::Parse {
        spec: spec.to_string(),
        reason: reason.into(),
    }
}

fn parse_num<T: FromStr>(spec: &str, key: &str, v: &str) -> Result<T> {
    v.parse()
        .map_err(|_| parse_err(spec, format!("`{key}` needs a number, got `{v}`")))
}

/// Parses a spec from the command line.
///
/// * JSON: a string starting with `{` is read as the serialized spec
///   (`{"kind": "pid", "dt": 0.05}`).
/// * Short form: `KIND[:OPT,OPT,…]`, where KIND is one of [`KINDS`] and the options are
///   * numbers: hidden sizes (`mlp`, `quantized-mlp`), e.g. `mlp:128,128`, replacing the
///     default (64, 64); without numbers the default stays (`mlp:no-ln`), and `mlp:` alone
///     has no hidden layer;
///   * `ln` / `no-ln`: LayerNorm on or off (`mlp`, `quantized-mlp`);
///   * `bits=K` (2..=8) or `ternary` (`quantized-mlp`);
///   * `bias` (`linear`);
///   * `dt=X` (`pid`);
///   * `learn-thresholds` (`decision-table`).
///
///   Example: `quantized-mlp:64,64,bits=4,no-ln`.
impl FromStr for PolicySpec {
    type Err = PolicyError;

    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim();
        if s.starts_with('{') {
            return serde_json::from_str(s).map_err(|e| parse_err(s, e.to_string()));
        }
        let (kind, opts) = match s.split_once(':') {
            Some((k, o)) => (k.trim(), Some(o)),
            None => (s, None),
        };
        let mut spec = PolicySpec::default_for(kind).map_err(|_| {
            parse_err(
                s,
                format!("unknown policy kind `{kind}`; known: {}", KINDS.join(", ")),
            )
        })?;
        let Some(opts) = opts else {
            return Ok(spec);
        };
        // Sizes given replace the default hidden layers; `mlp:` alone means none.
        let mut hidden: Vec<usize> = Vec::new();
        let sizes_given = opts.trim().is_empty()
            || opts
                .split(',')
                .map(str::trim)
                .any(|o| !o.is_empty() && o.chars().all(|c| c.is_ascii_digit()));
        for opt in opts.split(',').map(str::trim).filter(|o| !o.is_empty()) {
            let (key, val) = match opt.split_once('=') {
                Some((k, v)) => (k.trim(), Some(v.trim())),
                None => (opt, None),
            };
            let bad = || parse_err(s, format!("option `{opt}` does not apply to `{kind}`"));
            match (&mut spec, key, val) {
                (PolicySpec::Mlp(_) | PolicySpec::QuantizedMlp(_), k, None)
                    if k.chars().all(|c| c.is_ascii_digit()) =>
                {
                    hidden.push(parse_num(s, "hidden size", k)?);
                }
                (PolicySpec::Mlp(c), "ln", None) => c.layer_norm = true,
                (PolicySpec::Mlp(c), "no-ln", None) => c.layer_norm = false,
                (PolicySpec::QuantizedMlp(c), "ln", None) => c.layer_norm = true,
                (PolicySpec::QuantizedMlp(c), "no-ln", None) => c.layer_norm = false,
                (PolicySpec::QuantizedMlp(c), "bits", Some(v)) => c.bits = parse_num(s, "bits", v)?,
                (PolicySpec::QuantizedMlp(c), "ternary", None) => c.bits = 2,
                (PolicySpec::Linear(c), "bias", None) => c.bias = true,
                (PolicySpec::Pid(c), "dt", Some(v)) => c.dt = parse_num(s, "dt", v)?,
                (PolicySpec::DecisionTable(c), "learn-thresholds", None) => {
                    c.learn_thresholds = true;
                }
                _ => return Err(bad()),
            }
        }
        match &mut spec {
            PolicySpec::Mlp(c) if sizes_given => c.hidden = hidden,
            PolicySpec::QuantizedMlp(c) if sizes_given => c.hidden = hidden,
            _ => {}
        }
        Ok(spec)
    }
}

impl fmt::Display for PolicySpec {
    /// The spec as JSON (which [`FromStr`] reads back).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match serde_json::to_string(self) {
            Ok(s) => f.write_str(&s),
            Err(_) => f.write_str(self.kind()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_forms() {
        let p = |s: &str| s.parse::<PolicySpec>();
        assert_eq!(
            p("linear").unwrap(),
            PolicySpec::Linear(LinearConfig { bias: false })
        );
        assert_eq!(
            p("linear:bias").unwrap(),
            PolicySpec::Linear(LinearConfig { bias: true })
        );
        let PolicySpec::QuantizedMlp(q) = p("quantized-mlp:32,16,bits=3,no-ln").unwrap() else {
            panic!("wrong kind")
        };
        assert_eq!((q.hidden, q.bits, q.layer_norm), (vec![32, 16], 3, false));
        let PolicySpec::QuantizedMlp(q) = p("quantized-mlp:8,ternary").unwrap() else {
            panic!("wrong kind")
        };
        assert_eq!(q.bits, 2);
        let PolicySpec::Pid(c) = p("pid:dt=0.05").unwrap() else {
            panic!("wrong kind")
        };
        assert_eq!(c.dt, 0.05);
        assert!(matches!(
            p("decision-table:learn-thresholds").unwrap(),
            PolicySpec::DecisionTable(DecisionTableConfig {
                learn_thresholds: true,
                ..
            })
        ));
        assert_eq!(p("mlp").unwrap(), PolicySpec::Mlp(MlpConfig::default()));
        // Options without sizes keep the default hidden layers; `mlp:` alone has none.
        let default_hidden = MlpConfig::default().hidden;
        assert!(!default_hidden.is_empty());
        let PolicySpec::Mlp(m) = p("mlp:no-ln").unwrap() else {
            panic!("wrong kind")
        };
        assert_eq!((m.hidden, m.layer_norm), (default_hidden.clone(), false));
        let PolicySpec::QuantizedMlp(q) = p("quantized-mlp:bits=3").unwrap() else {
            panic!("wrong kind")
        };
        assert_eq!(
            (q.hidden, q.bits),
            (QuantizedMlpConfig::default().hidden, 3)
        );
        let PolicySpec::Mlp(m) = p("mlp:").unwrap() else {
            panic!("wrong kind")
        };
        assert!(m.hidden.is_empty());
        for bad in [
            "nope",
            "linear:bits=3",
            "mlp:64,x",
            "pid:dt=fast",
            "toeplitz:bias",
            "{",
        ] {
            assert!(p(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn json_round_trip_and_kind_names() {
        for kind in KINDS {
            let spec = PolicySpec::default_for(kind).unwrap();
            assert_eq!(spec.kind(), kind);
            let json = serde_json::to_string(&spec).unwrap();
            assert!(json.contains(&format!("\"kind\":\"{kind}\"")), "{json}");
            let back: PolicySpec = serde_json::from_str(&json).unwrap();
            assert_eq!(back, spec);
            assert_eq!(spec.to_string().parse::<PolicySpec>().unwrap(), spec);
        }
        assert!(serde_json::from_str::<PolicySpec>(r#"{"kind":"mlp","hiden":[3]}"#).is_err());
    }
}
