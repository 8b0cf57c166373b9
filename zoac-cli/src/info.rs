//! `zoac inspect` (a task's sizes and a policy's parameter count) and `zoac list`.

use crate::error::{CliError, Result};
use crate::tasks::{Task, build_policy};
use zoac_core::{EnvFactory, Parameterized};
use zoac_policies::{KINDS, PolicySpec};

/// Policy options given as `inspect` flags.
#[derive(Clone, Debug, Default)]
pub struct PolicyFlags {
    /// `--hidden 64,64`.
    pub hidden: Option<String>,
    /// `--layer-norm true|false`.
    pub layer_norm: Option<bool>,
    /// `--bits K`.
    pub bits: Option<u8>,
    /// `--bias`.
    pub bias: bool,
}

/// Parses hidden sizes: comma-separated integers >= 1 (empty: no hidden layer).
///
/// # Errors
/// A size that is not a positive integer.
pub fn parse_hidden(s: &str) -> Result<Vec<usize>> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| match p.parse::<usize>() {
            Ok(n) if n >= 1 => Ok(n),
            _ => Err(CliError::invalid(
                "--hidden",
                s,
                format!("`{p}` is not a layer size (comma-separated integers >= 1, e.g. 64,64)"),
            )),
        })
        .collect()
}

impl PolicyFlags {
    /// Applies the flags to `spec`, refusing those that do not apply to its kind.
    ///
    /// # Errors
    /// A flag that does not apply, or a bad value.
    pub fn apply(&self, spec: &mut PolicySpec) -> Result<()> {
        let kind = spec.kind();
        let na = |flag: &str, value: &dyn std::fmt::Display| {
            CliError::invalid(flag, value, format!("does not apply to policy `{kind}`"))
        };
        if let Some(h) = &self.hidden {
            let hidden = parse_hidden(h)?;
            match spec {
                PolicySpec::Mlp(c) => c.hidden = hidden,
                PolicySpec::QuantizedMlp(c) => c.hidden = hidden,
                _ => return Err(na("--hidden", h)),
            }
        }
        if let Some(ln) = self.layer_norm {
            match spec {
                PolicySpec::Mlp(c) => c.layer_norm = ln,
                PolicySpec::QuantizedMlp(c) => c.layer_norm = ln,
                _ => return Err(na("--layer-norm", &ln)),
            }
        }
        if let Some(b) = self.bits {
            match spec {
                PolicySpec::QuantizedMlp(c) => c.bits = b,
                _ => return Err(na("--bits", &b)),
            }
        }
        if self.bias {
            match spec {
                PolicySpec::Linear(c) => c.bias = true,
                _ => return Err(na("--bias", &true)),
            }
        }
        Ok(())
    }
}

/// `zoac inspect --env ID --policy KIND [options]`.
///
/// # Errors
/// An unknown task, a bad spec, or a policy that does not fit the task.
pub fn inspect(env_id: &str, policy: &str, flags: &PolicyFlags) -> Result<()> {
    let mut spec: PolicySpec = policy.parse()?;
    flags.apply(&mut spec)?;
    let task = Task::new(env_id, None)?;
    let env = task.make()?;
    let p = build_policy(&spec, &*env, 0)?;
    let space = env.action_space();
    println!("task               {env_id}");
    println!("observation size   {}", env.obs_dim());
    println!("action size        {}", env.act_dim());
    println!(
        "action bounds      low {:?} high {:?}",
        space.low, space.high
    );
    match env.max_episode_steps() {
        Some(t) => println!("time limit         {t} steps"),
        None => println!("time limit         none"),
    }
    println!("policy             {spec}");
    println!("parameters         {}", p.num_params());
    Ok(())
}

/// `zoac list`: tasks, policy kinds and algorithms.
pub fn list() {
    println!("tasks:");
    for id in zoac_envs::ids() {
        println!("  {id}");
    }
    println!("policy kinds:");
    for k in KINDS {
        println!("  {k}");
    }
    println!("algorithms:");
    println!("  zoac  Zeroth-Order Actor-Critic (Lei et al.)");
    println!("  es    Evolution Strategies (Salimans et al. 2017)");
    println!("  ars   Augmented Random Search (Mania et al. 2018)");
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn hidden_sizes() {
        assert_eq!(parse_hidden("64,64").unwrap(), vec![64, 64]);
        assert_eq!(parse_hidden("").unwrap(), Vec::<usize>::new());
        for bad in ["64,x", "0", "-3", "1.5"] {
            let e = parse_hidden(bad).unwrap_err().to_string();
            assert!(e.contains("--hidden"), "{e}");
        }
        let mut s: PolicySpec = "linear".parse().unwrap();
        let f = PolicyFlags {
            hidden: Some("8".into()),
            ..PolicyFlags::default()
        };
        assert!(f.apply(&mut s).is_err());
        let mut s: PolicySpec = "mlp".parse().unwrap();
        f.apply(&mut s).unwrap();
        assert!(matches!(s, PolicySpec::Mlp(c) if c.hidden == vec![8]));
    }
}
