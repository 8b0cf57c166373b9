//! The run configuration: what a TOML file under `configs/` holds, what `config.toml` in a run
//! directory records (fully resolved), and the command-line overrides.
//!
//! ```toml
//! env = "Hopper-v5"          # Gymnasium id
//! steps = 2000000            # budget: training env steps
//! checkpoint_every = 10      # iterations between checkpoints
//!
//! [env_args]                 # optional: the task's constructor arguments (Gymnasium names)
//!
//! [policy]                   # a zoac-policies spec
//! kind = "linear"
//!
//! [train]                    # zoac-core's TrainConfig
//! seed = 0
//! eval_every = 10
//! eval_episodes = 10
//!
//! [train.algorithm]          # zoac | es | ars, with its settings
//! name = "zoac"
//! sigma = 0.04
//! ```
//!
//! Every table refuses unknown keys, naming them. Values are checked once, by
//! [`RunConfig::validate`], before anything is written.

use crate::error::{CliError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use zoac_core::{Algorithm, ArsConfig, EsConfig, MlpCriticConfig, TrainConfig, ZoacConfig};
use zoac_policies::{LinearConfig, PolicySpec};

/// The default task of `zoac train`.
pub const DEFAULT_ENV: &str = "Hopper-v5";
/// The default budget (the paper's Hopper budget, Table 1).
pub const DEFAULT_STEPS: u64 = 2_000_000;

/// Iterations between evaluations by default (25 600 steps with Table 3's Hopper settings).
pub const DEFAULT_EVAL_EVERY: usize = 20;

/// One training run, as data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Gymnasium task id.
    pub env: String,
    /// Budget in training env steps.
    pub steps: u64,
    /// Iterations between checkpoints (a checkpoint is always written at the end).
    pub checkpoint_every: u64,
    /// The task's constructor arguments.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub env_args: Option<toml::Table>,
    /// The controller.
    pub policy: PolicySpec,
    /// The engine's settings.
    pub train: TrainConfig,
}

impl Default for RunConfig {
    /// ZOAC, linear policy, Hopper-v5, the paper's Table 3 settings but for the critic's
    /// minibatches (see [`HOPPER_LINEAR_MINIBATCHES`]), 2e6 steps, evaluation every 20
    /// iterations: the same run as `configs/zoac-hopper-linear.toml`.
    fn default() -> Self {
        RunConfig {
            env: DEFAULT_ENV.to_string(),
            steps: DEFAULT_STEPS,
            checkpoint_every: 10,
            env_args: None,
            policy: PolicySpec::Linear(LinearConfig::default()),
            train: TrainConfig {
                eval_every: DEFAULT_EVAL_EVERY,
                algorithm: Algorithm::Zoac(ZoacConfig {
                    critic: MlpCriticConfig {
                        minibatches: HOPPER_LINEAR_MINIBATCHES,
                        ..MlpCriticConfig::default()
                    },
                    ..ZoacConfig::default()
                }),
                ..TrainConfig::default()
            },
        }
    }
}

/// Critic minibatches of the default run (Hopper-v5, linear). Table 3's "batch size L = 4", read
/// as 4 minibatches, leaves the critic behind: 3073.51 ± 261.50 over 5 seeds, against the paper's
/// 3333.60. Over seeds 0–14, 20 minibatches of 64 reach 3084.13 ± 580.05 and 64 minibatches
/// reach 3041.73 ± 575.59; over seeds 0–19, 3018.61 and 2847.99. 20 train about 10 % faster
/// (docs/results.md, docs/performance.md).
pub const HOPPER_LINEAR_MINIBATCHES: usize = 20;

/// The algorithms, as `--algo` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Algo {
    /// Zeroth-Order Actor-Critic.
    Zoac,
    /// Evolution Strategies (Salimans et al. 2017).
    Es,
    /// Augmented Random Search (Mania et al. 2018).
    Ars,
}

impl Algo {
    /// The name as in `[train.algorithm] name`.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Zoac => "zoac",
            Algo::Es => "es",
            Algo::Ars => "ars",
        }
    }

    /// The algorithm with its default settings.
    pub fn defaults(self) -> Algorithm {
        match self {
            Algo::Zoac => Algorithm::Zoac(ZoacConfig::default()),
            Algo::Es => Algorithm::Es(EsConfig::default()),
            Algo::Ars => Algorithm::Ars(ArsConfig::default()),
        }
    }
}

/// Command-line values that override the file.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--env`.
    pub env: Option<String>,
    /// `--policy` (a spec: `mlp:64,64`, or JSON).
    pub policy: Option<String>,
    /// `--algo`.
    pub algo: Option<Algo>,
    /// `--steps`.
    pub steps: Option<u64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--eval-every`.
    pub eval_every: Option<usize>,
    /// `--eval-episodes`.
    pub eval_episodes: Option<usize>,
    /// `--checkpoint-every`.
    pub checkpoint_every: Option<u64>,
}

/// The repository's task configs (`configs/*.toml`, built into the binary): the base of a run
/// given `--env`, `--policy` or `--algo` without `--config`.
const PRESETS: [(&str, &str); 16] = [
    (
        "zoac-idp-linear",
        include_str!("../../configs/zoac-idp-linear.toml"),
    ),
    (
        "zoac-idp-neural",
        include_str!("../../configs/zoac-idp-neural.toml"),
    ),
    (
        "zoac-hopper-linear",
        include_str!("../../configs/zoac-hopper-linear.toml"),
    ),
    (
        "zoac-hopper-neural",
        include_str!("../../configs/zoac-hopper-neural.toml"),
    ),
    (
        "zoac-halfcheetah-linear",
        include_str!("../../configs/zoac-halfcheetah-linear.toml"),
    ),
    (
        "zoac-halfcheetah-neural",
        include_str!("../../configs/zoac-halfcheetah-neural.toml"),
    ),
    (
        "zoac-ant-linear",
        include_str!("../../configs/zoac-ant-linear.toml"),
    ),
    (
        "zoac-ant-neural",
        include_str!("../../configs/zoac-ant-neural.toml"),
    ),
    ("ars-idp", include_str!("../../configs/ars-idp.toml")),
    ("ars-hopper", include_str!("../../configs/ars-hopper.toml")),
    (
        "ars-halfcheetah",
        include_str!("../../configs/ars-halfcheetah.toml"),
    ),
    ("ars-ant", include_str!("../../configs/ars-ant.toml")),
    ("es-idp", include_str!("../../configs/es-idp.toml")),
    ("es-hopper", include_str!("../../configs/es-hopper.toml")),
    (
        "es-halfcheetah",
        include_str!("../../configs/es-halfcheetah.toml"),
    ),
    ("es-ant", include_str!("../../configs/es-ant.toml")),
];

/// The short task name of the presets for a Gymnasium id.
fn preset_task(env: &str) -> Option<&'static str> {
    match env {
        "InvertedDoublePendulum-v5" => Some("idp"),
        "Hopper-v5" => Some("hopper"),
        "HalfCheetah-v5" => Some("halfcheetah"),
        "Ant-v5" => Some("ant"),
        _ => None,
    }
}

impl Overrides {
    /// The config a run without `--config` starts from, before the overrides: for the paper's
    /// four tasks, the repository's config of the task (`configs/<algo>-<task>[-linear|-neural].toml`;
    /// for ZOAC the neural one when `--policy` is a network, `mlp` or `quantized-mlp`, else the
    /// linear one), so that `--env HalfCheetah-v5 --policy mlp` trains with the paper's
    /// HalfCheetah settings for networks; for other tasks [`RunConfig::default`].
    ///
    /// # Errors
    /// A `--policy` spec that does not parse.
    pub fn base(&self) -> Result<RunConfig> {
        let env = self.env.as_deref().unwrap_or(DEFAULT_ENV);
        let Some(task) = preset_task(env) else {
            return Ok(RunConfig::default());
        };
        let network = match &self.policy {
            Some(p) => matches!(
                p.parse::<PolicySpec>()?,
                PolicySpec::Mlp(_) | PolicySpec::QuantizedMlp(_)
            ),
            None => false,
        };
        let name = match self.algo.unwrap_or(Algo::Zoac) {
            Algo::Zoac if network => format!("zoac-{task}-neural"),
            Algo::Zoac => format!("zoac-{task}-linear"),
            a => format!("{}-{task}", a.name()),
        };
        match PRESETS.iter().find(|p| p.0 == name) {
            Some((n, text)) => RunConfig::from_toml(text, &format!("configs/{n}.toml (built in)")),
            None => Ok(RunConfig::default()),
        }
    }

    /// Applies the overrides to `cfg`. `--algo` keeps the file's settings when it names the
    /// same algorithm, and takes the named algorithm's defaults otherwise.
    ///
    /// # Errors
    /// A `--policy` spec that does not parse.
    pub fn apply(&self, cfg: &mut RunConfig) -> Result<()> {
        if let Some(e) = &self.env {
            cfg.env.clone_from(e);
        }
        if let Some(p) = &self.policy {
            cfg.policy = p.parse::<PolicySpec>()?;
        }
        if let Some(a) = self.algo
            && cfg.train.algorithm.name() != a.name()
        {
            cfg.train.algorithm = a.defaults();
        }
        if let Some(s) = self.steps {
            cfg.steps = s;
        }
        if let Some(s) = self.seed {
            cfg.train.seed = s;
        }
        if let Some(e) = self.eval_every {
            cfg.train.eval_every = e;
        }
        if let Some(e) = self.eval_episodes {
            cfg.train.eval_episodes = e;
        }
        if let Some(c) = self.checkpoint_every {
            cfg.checkpoint_every = c;
        }
        Ok(())
    }

    /// The first override set, as its flag name and value (for `--resume`, which refuses them).
    pub fn first_set(&self) -> Option<(&'static str, String)> {
        [
            ("--env", self.env.clone()),
            ("--policy", self.policy.clone()),
            ("--algo", self.algo.map(|a| a.name().to_string())),
            ("--seed", self.seed.map(|v| v.to_string())),
            ("--eval-every", self.eval_every.map(|v| v.to_string())),
            ("--eval-episodes", self.eval_episodes.map(|v| v.to_string())),
        ]
        .into_iter()
        .find_map(|(name, value)| value.map(|v| (name, v)))
    }
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()
        .iter()
        .take(at)
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line to report for a decoding error at byte `at`. A table read through a tagged enum
/// (`[train.algorithm]`, `[policy]`) reports its unknown keys at the table, so for "unknown
/// field `k`" the first line from `at` on that sets `k` is named instead, when there is one.
fn error_line(text: &str, at: usize, message: &str) -> usize {
    let start = line_of(text, at);
    let key = message
        .split_once("unknown field `")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map(|(k, _)| k);
    let Some(key) = key else { return start };
    text.lines()
        .enumerate()
        .skip(start - 1)
        .find(|(_, l)| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|r| r.trim_start().starts_with('='))
        })
        .map_or(start, |(i, _)| i + 1)
}

/// A TOML value as JSON for the task registry. TOML's `inf`, `-inf` and `nan` become the
/// strings `"inf"`, `"-inf"` and `"nan"`, which the tasks' range fields read (JSON has no
/// such numbers: `serde_json` would make them `null`, and the task's error would name
/// neither the field nor the value).
///
/// # Errors
/// A date or time, which JSON cannot hold.
fn toml_to_json(v: &toml::Value) -> Result<serde_json::Value> {
    use serde_json::Value as J;
    Ok(match v {
        toml::Value::String(s) => J::String(s.clone()),
        toml::Value::Integer(i) => J::from(*i),
        toml::Value::Float(f) if f.is_finite() => J::from(*f),
        toml::Value::Float(f) => J::String(
            if f.is_nan() {
                "nan"
            } else if *f > 0.0 {
                "inf"
            } else {
                "-inf"
            }
            .into(),
        ),
        toml::Value::Boolean(b) => J::Bool(*b),
        toml::Value::Datetime(d) => {
            return Err(CliError::invalid(
                "env_args",
                d,
                "a date or time is no task argument",
            ));
        }
        toml::Value::Array(a) => J::Array(a.iter().map(toml_to_json).collect::<Result<_>>()?),
        toml::Value::Table(t) => table_to_json(t)?,
    })
}

/// A TOML table as a JSON object ([`toml_to_json`] on each value).
fn table_to_json(t: &toml::Table) -> Result<serde_json::Value> {
    Ok(serde_json::Value::Object(
        t.iter()
            .map(|(k, v)| Ok((k.clone(), toml_to_json(v)?)))
            .collect::<Result<_>>()?,
    ))
}

impl RunConfig {
    /// Decodes a config from TOML text; `path` names the source in errors.
    ///
    /// # Errors
    /// [`CliError::ConfigFile`] with the line and the decoder's message (unknown keys and wrong
    /// types are named).
    pub fn from_toml(text: &str, path: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| CliError::ConfigFile {
            path: path.to_string(),
            line: e
                .span()
                .map(|s| format!(" line {}", error_line(text, s.start, e.message())))
                .unwrap_or_default(),
            message: e.message().trim().replace('\n', "; "),
        })
    }

    /// Reads a config file.
    ///
    /// # Errors
    /// A missing or unreadable file, or as [`RunConfig::from_toml`].
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(CliError::io(path))?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// The config as TOML.
    ///
    /// # Errors
    /// A value TOML cannot hold (not expected for a valid config).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(self).map_err(|e| CliError::ConfigFile {
            path: "config.toml".to_string(),
            line: String::new(),
            message: format!("cannot write the resolved config: {e}"),
        })
    }

    /// The task arguments as JSON, as the task registry takes them.
    ///
    /// # Errors
    /// Arguments that JSON cannot hold (dates).
    pub fn env_args_json(&self) -> Result<Option<serde_json::Value>> {
        match &self.env_args {
            None => Ok(None),
            Some(t) => table_to_json(t).map(Some),
        }
    }

    /// Checks every setting that does not need the task (the task-dependent checks are in
    /// [`crate::tasks::Setup::new`]).
    ///
    /// # Errors
    /// The first invalid setting, by name and value.
    pub fn validate(&self) -> Result<()> {
        if self.env.trim().is_empty() {
            return Err(CliError::invalid("env", "\"\"", "must be a task id"));
        }
        if self.steps == 0 {
            return Err(CliError::invalid("steps", 0, "must be >= 1"));
        }
        self.train.validate()?;
        Ok(())
    }

    /// A short name for run directories: `<env>-<policy>-<algo>`.
    pub fn run_name(&self) -> String {
        format!(
            "{}-{}-{}",
            self.env,
            self.policy.kind(),
            self.train.algorithm.name()
        )
    }

    /// A label for plots: `<env> <policy> <algo>`.
    pub fn label(&self) -> String {
        format!(
            "{} {} {}",
            self.env,
            self.policy.kind(),
            self.train.algorithm.name()
        )
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    /// An unknown key inside a tagged table is reported at its own line, not the table's
    /// (the decoder's span points at the table); other errors keep the decoder's line.
    #[test]
    fn unknown_keys_are_reported_at_their_line() {
        let text = "env = \"Pendulum-v1\"\n[train.algorithm]\nname = \"zoac\"\n\nsigmaa = 0.1\n";
        let e = RunConfig::from_toml(text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml line 5: unknown field `sigmaa`"), "{e}");
        let text = "env = \"Pendulum-v1\"\n[policy]\nkind = \"linear\"\nbias = 3\n";
        let e = RunConfig::from_toml(text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml line "), "{e}");
        let text = "env = \"Pendulum-v1\"\nsteps = \"many\"\n";
        let e = RunConfig::from_toml(text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml line 2:"), "{e}");
    }

    #[test]
    fn default_is_the_papers_hopper_linear() {
        let c = RunConfig::default();
        let Algorithm::Zoac(z) = &c.train.algorithm else {
            panic!("not zoac")
        };
        assert_eq!((z.workers, z.rollout_len, z.segments), (4, 20, 16));
        // The minibatches differ from Table 3's "L = 4" (docs/results.md says why).
        assert_eq!(z.sigma, 0.04);
        assert_eq!((z.critic.minibatches, z.critic.epochs), (20, 3));
        assert_eq!(z.critic.hidden, vec![256, 256]);
        assert_eq!(z.actor.lr, 0.005);
        assert_eq!(z.critic.adam.lr, 3e-4);
        assert_eq!((z.gamma, z.lambda), (0.99, 0.95));
        assert_eq!(c.env, "Hopper-v5");
        assert_eq!(c.steps, 2_000_000);
    }

    fn configs_dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
    }

    #[test]
    fn every_config_file_parses_and_validates() {
        let mut n = 0;
        for entry in std::fs::read_dir(configs_dir()).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let c = RunConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
                c.validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                // Nothing is lost or defaulted silently: the resolved form reads back equal.
                assert_eq!(RunConfig::from_toml(&c.to_toml().unwrap(), "x").unwrap(), c);
                n += 1;
            }
        }
        assert!(n >= 16, "only {n} configs");
    }

    #[test]
    fn table3_cells_in_the_configs() {
        let zoac = |name: &str| -> ZoacConfig {
            let c = RunConfig::load(&configs_dir().join(name)).unwrap();
            let Algorithm::Zoac(z) = c.train.algorithm else {
                panic!("{name} is not zoac")
            };
            z
        };
        let z = |name: &str| {
            let z = zoac(name);
            (
                z.workers,
                z.rollout_len,
                z.segments,
                z.sigma,
                z.critic.minibatches,
                z.critic.epochs,
            )
        };
        assert_eq!(z("zoac-idp-linear.toml"), (4, 10, 16, 0.02, 6, 1));
        assert_eq!(z("zoac-hopper-neural.toml"), (8, 10, 32, 0.04, 12, 3));
        assert_eq!(z("zoac-halfcheetah-neural.toml"), (8, 20, 16, 0.06, 12, 3));
        assert_eq!(z("zoac-ant-linear.toml"), (8, 20, 256, 0.02, 28, 1));
        // Ant's "L = 28" is read as rows per minibatch for both policies (docs/results.md).
        for name in ["zoac-ant-linear.toml", "zoac-ant-neural.toml"] {
            assert_eq!(zoac(name).critic.minibatch_size, Some(28), "{name}");
        }
        let c = RunConfig::load(&configs_dir().join("ars-ant.toml")).unwrap();
        assert_eq!(
            c.train.algorithm,
            Algorithm::Ars(ArsConfig {
                workers: 4,
                directions: 60,
                top_b: 20,
                sigma: 0.025,
                step_size: 0.015,
                reward_shift: 1.0
            })
        );
        let c = RunConfig::load(&configs_dir().join("es-hopper.toml")).unwrap();
        assert!(matches!(c.policy, PolicySpec::Mlp(ref m) if m.hidden == vec![64, 64]));
        assert!(matches!(c.train.algorithm, Algorithm::Es(ref e)
            if e.sigma == 0.02 && e.optimizer.lr == 0.01 && e.l2 == 0.005));
    }

    #[test]
    fn runs_without_a_config_start_from_the_tasks_config() {
        let base = |env: Option<&str>, policy: Option<&str>, algo: Option<Algo>| {
            let o = Overrides {
                env: env.map(str::to_string),
                policy: policy.map(str::to_string),
                algo,
                ..Overrides::default()
            };
            let mut c = o.base().unwrap();
            o.apply(&mut c).unwrap();
            c
        };
        let file = |name: &str| RunConfig::load(&configs_dir().join(name)).unwrap();
        assert_eq!(base(None, None, None), RunConfig::default());
        assert_eq!(
            base(Some("HalfCheetah-v5"), Some("mlp"), None),
            file("zoac-halfcheetah-neural.toml")
        );
        assert_eq!(
            base(Some("HalfCheetah-v5"), None, None),
            file("zoac-halfcheetah-linear.toml")
        );
        assert_eq!(
            base(Some("Ant-v5"), None, None),
            file("zoac-ant-linear.toml")
        );
        assert_eq!(
            base(
                Some("InvertedDoublePendulum-v5"),
                Some("mlp"),
                Some(Algo::Zoac)
            ),
            file("zoac-idp-neural.toml")
        );
        assert_eq!(
            base(None, Some("mlp"), None),
            file("zoac-hopper-neural.toml")
        );
        assert_eq!(
            base(Some("Hopper-v5"), None, Some(Algo::Ars)),
            file("ars-hopper.toml")
        );
        assert_eq!(
            base(Some("Ant-v5"), None, Some(Algo::Es)),
            file("es-ant.toml")
        );
        // Other policies take the linear settings, with their own policy.
        let t = base(Some("HalfCheetah-v5"), Some("toeplitz"), None);
        assert_eq!(t.train, file("zoac-halfcheetah-linear.toml").train);
        assert_eq!(t.policy.kind(), "toeplitz");
        // A task without a config: the default run's settings on it.
        let p = base(Some("Pendulum-v1"), None, None);
        assert_eq!(p.env, "Pendulum-v1");
        assert_eq!(p.train, RunConfig::default().train);
        // Every built-in preset parses, and is the file of its name.
        for (name, text) in PRESETS {
            assert_eq!(
                RunConfig::from_toml(text, name).unwrap(),
                file(&format!("{name}.toml"))
            );
        }
        // …and every task config of the repository is built in.
        for entry in std::fs::read_dir(configs_dir()).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            let stem = name.trim_end_matches(".toml");
            if ["idp", "hopper", "halfcheetah", "ant"]
                .iter()
                .any(|t| stem.contains(&format!("-{t}")))
            {
                assert!(
                    PRESETS.iter().any(|p| p.0 == stem),
                    "{name} is not built in"
                );
            }
        }
        assert!(
            Overrides {
                policy: Some("nonsense".into()),
                ..Overrides::default()
            }
            .base()
            .is_err()
        );
    }

    #[test]
    fn the_default_run_is_the_hopper_linear_config() {
        let c = RunConfig::load(&configs_dir().join("zoac-hopper-linear.toml")).unwrap();
        assert_eq!(c, RunConfig::default());
    }

    #[test]
    fn round_trip_through_toml() {
        let mut c = RunConfig {
            policy: "mlp:64,64".parse().unwrap(),
            ..RunConfig::default()
        };
        c.train.algorithm = Algo::Ars.defaults();
        let text = c.to_toml().unwrap();
        assert_eq!(RunConfig::from_toml(&text, "x").unwrap(), c);
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let e = RunConfig::from_toml(
            "env = \"Pendulum-v1\"\n[train.algorithm]\nname = \"zoac\"\nsigmaa = 0.1\n",
            "f.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("sigmaa") && e.starts_with("f.toml"), "{e}");
        assert!(!e.contains('\n'));
    }

    #[test]
    fn algo_override_keeps_same_algorithm_settings() {
        let mut c = RunConfig::default();
        if let Algorithm::Zoac(z) = &mut c.train.algorithm {
            z.sigma = 0.5;
        }
        let o = Overrides {
            algo: Some(Algo::Zoac),
            ..Overrides::default()
        };
        o.apply(&mut c).unwrap();
        assert!(matches!(&c.train.algorithm, Algorithm::Zoac(z) if z.sigma == 0.5));
        let o = Overrides {
            algo: Some(Algo::Es),
            ..Overrides::default()
        };
        o.apply(&mut c).unwrap();
        assert_eq!(c.train.algorithm, Algorithm::Es(EsConfig::default()));
    }
}
