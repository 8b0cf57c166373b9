//! The run directory: file names, `metrics.csv`, `summary.json`, and reading a finished run.

use crate::config::RunConfig;
use crate::error::{CliError, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use zoac_core::IterReport;
use zoac_policies::SavedPolicy;

/// `config.toml`: the fully resolved config.
pub const CONFIG: &str = "config.toml";
/// `metrics.csv`: one row per iteration.
pub const METRICS: &str = "metrics.csv";
/// `checkpoint.json`: the trainer's state, for `--resume`.
pub const CHECKPOINT: &str = "checkpoint.json";
/// `policy_final.json`: the policy at the end.
pub const POLICY_FINAL: &str = "policy_final.json";
/// `policy_best.json`: the policy at its best evaluation within the run's `steps` (the final policy
/// when none is within them).
pub const POLICY_BEST: &str = "policy_best.json";
/// `summary.json`.
pub const SUMMARY: &str = "summary.json";
/// `run.json`: the resolved config the run was started with (JSON), which `--resume` checks
/// `config.toml` against: only `steps` and `checkpoint_every` may change, and `--steps` /
/// `--checkpoint-every` on a resume rewrite both files.
pub const RUN_LOCK: &str = "run.json";

/// Writes `config.toml` and `run.json` for `cfg` (atomically, each).
///
/// # Errors
/// A file that cannot be written.
pub fn write_config(dir: &Path, cfg: &RunConfig) -> Result<()> {
    write_atomic(&dir.join(CONFIG), cfg.to_toml()?.as_bytes())?;
    let json = serde_json::to_vec_pretty(cfg)
        .map_err(|e| CliError::run_dir(dir, format!("cannot write {RUN_LOCK}: {e}")))?;
    write_atomic(&dir.join(RUN_LOCK), &json)
}

/// The first key path (`policy.kind`, `train.algorithm.sigma`, …) where two JSON values
/// differ, with both values; `None` when they are equal.
pub fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            // A tagged value's tag first: a changed kind explains its other fields.
            keys.sort_by_key(|k| (!matches!(k.as_str(), "kind" | "name"), k.as_str()));
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(u), Some(v)) => first_difference(u, v, &join(k)),
                (u, v) => Some((
                    join(k),
                    u.map_or("(absent)".into(), Value::to_string),
                    v.map_or("(absent)".into(), Value::to_string),
                )),
            })
        }
        _ if a == b => None,
        _ => Some((
            if path.is_empty() {
                "(whole)".into()
            } else {
                path.to_string()
            },
            a.to_string(),
            b.to_string(),
        )),
    }
}

/// Checks the config a resume will use against the run's `run.json` (when the run has one:
/// runs made before it existed have none). `steps` and `checkpoint_every` may differ.
///
/// # Errors
/// A difference, naming the first key and both values; an unreadable `run.json`.
pub fn check_resume_config(dir: &Path, cfg: &RunConfig) -> Result<()> {
    let path = dir.join(RUN_LOCK);
    if !path.is_file() {
        return Ok(());
    }
    let bytes = std::fs::read(&path).map_err(CliError::io(&path))?;
    let bad = |e: serde_json::Error| CliError::run_dir(dir, format!("{RUN_LOCK}: {e}"));
    let mut started: serde_json::Value = serde_json::from_slice(&bytes).map_err(bad)?;
    let mut now = serde_json::to_value(cfg).map_err(bad)?;
    for v in [&mut started, &mut now] {
        if let Some(o) = v.as_object_mut() {
            o.remove("steps");
            o.remove("checkpoint_every");
        }
    }
    match first_difference(&started, &now, "") {
        None => Ok(()),
        Some((key, was, is)) => Err(CliError::run_dir(
            dir,
            format!(
                "{CONFIG} changes `{key}` from {was} (the run's start, {RUN_LOCK}) to {is}; \
                 a resume continues the same run: only steps and checkpoint_every may change"
            ),
        )),
    }
}

/// The columns of `metrics.csv`.
pub const METRICS_HEADER: &str = "iteration,env_steps,wall_time_s,train_return,eval_return,critic_loss,grad_norm,steps_per_s,value_bias,value_pi,theta_norm,step_norm";

/// The versions recorded in `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Versions {
    /// This command's version.
    pub zoac: String,
    /// Checkpoint format.
    pub checkpoint_format: u32,
    /// Saved-policy format.
    pub saved_policy_format: u32,
}

impl Versions {
    /// The versions of this build.
    pub fn current() -> Self {
        Versions {
            zoac: env!("CARGO_PKG_VERSION").to_string(),
            checkpoint_format: zoac_core::trainer::CHECKPOINT_FORMAT,
            saved_policy_format: zoac_policies::SAVED_POLICY_FORMAT,
        }
    }
}

fn one() -> usize {
    1
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Task id.
    pub env: String,
    /// Policy kind.
    pub policy: String,
    /// Algorithm name.
    pub algorithm: String,
    /// Run seed.
    pub seed: u64,
    /// `false` when stopped early (Ctrl-C).
    pub completed: bool,
    /// Why training stopped.
    pub stop_reason: String,
    /// Iterations done.
    pub iterations: u64,
    /// Training env steps done.
    pub env_steps: u64,
    /// Wall time of the run (all sessions), seconds.
    pub wall_time_s: f64,
    /// `env_steps / wall_time_s`.
    pub steps_per_s: f64,
    /// Best mean evaluation return within the step budget (`steps`): the training
    /// evaluations within it, and the final one when the run ended within it. When none is
    /// within it (`eval_every = 0`, or a first evaluation past it), the final evaluation's,
    /// and `best_env_steps` shows it is past the budget.
    pub best_eval_return: Option<f64>,
    /// Iteration of that evaluation (absent in summaries written before it was recorded).
    #[serde(default)]
    pub best_iteration: Option<u64>,
    /// Training env steps of that evaluation (absent as `best_iteration`).
    #[serde(default)]
    pub best_env_steps: Option<u64>,
    /// Mean return of the final evaluation.
    pub final_eval_return: f64,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Processes the run was spread over (MPI ranks; 1 without MPI).
    #[serde(default = "one")]
    pub ranks: usize,
    /// Bytes rank 0 sent plus received per iteration in this session (0 in one process).
    #[serde(default)]
    pub comm_bytes_per_iteration: f64,
    /// Seconds rank 0 spent per iteration in exchanges (waiting for slower ranks included).
    #[serde(default)]
    pub comm_s_per_iteration: f64,
    /// Versions.
    pub versions: Versions,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

/// One `metrics.csv` row for a report.
pub fn metrics_row(r: &IterReport) -> String {
    let sps = if r.iter_time_s > 0.0 {
        r.iter_steps as f64 / r.iter_time_s
    } else {
        0.0
    };
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{}\n",
        r.iteration,
        r.env_steps,
        r.wall_time_s,
        opt(r.train_return),
        opt(r.eval_return),
        opt(r.critic_loss),
        r.grad_norm,
        sps,
        opt(r.value_bias),
        opt(r.value_pi),
        r.theta_norm,
        r.step_norm
    )
}

/// Writes `bytes` to `path` through a temporary file and a rename.
///
/// # Errors
/// [`CliError::Io`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    zoac_core::trainer::write_atomic(path, bytes).map_err(CliError::io(path))
}

/// Keeps the header and the rows of iterations `<= iteration` (rows written after the last
/// checkpoint, before a crash, are dropped so that a resumed run does not duplicate them).
/// Creates the file with its header when missing. A file written by an older version, whose
/// columns are the first ones of [`METRICS_HEADER`], gets the current header and its rows get
/// empty cells for the columns added since, so that every row has every column.
///
/// # Errors
/// I/O failures.
pub fn truncate_metrics(path: &Path, iteration: u64) -> Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(CliError::io(path)(e)),
    };
    let columns = METRICS_HEADER.split(',').count();
    let old = text.lines().next().unwrap_or(METRICS_HEADER);
    let old_columns = old.split(',').count();
    let pad = if old_columns < columns && METRICS_HEADER.starts_with(&format!("{old},")) {
        columns - old_columns
    } else {
        0
    };
    let mut out = String::with_capacity(text.len());
    out.push_str(METRICS_HEADER);
    out.push('\n');
    for line in text.lines().skip(1) {
        let it = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
        if it.is_some_and(|i| i <= iteration) {
            out.push_str(line);
            if line.split(',').count() == old_columns {
                (0..pad).for_each(|_| out.push(','));
            }
            out.push('\n');
        }
    }
    write_atomic(path, out.as_bytes())
}

/// Appends rows to `metrics.csv`, flushing each.
pub struct MetricsWriter {
    path: PathBuf,
    file: std::fs::File,
}

impl MetricsWriter {
    /// Opens `path` for appending.
    ///
    /// # Errors
    /// I/O failures.
    pub fn append(path: &Path) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(path)
            .map_err(CliError::io(path))?;
        Ok(MetricsWriter {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Writes one report's row.
    ///
    /// # Errors
    /// I/O failures, as the engine's error (observers report those).
    pub fn write(&mut self, r: &IterReport) -> zoac_core::Result<()> {
        self.file
            .write_all(metrics_row(r).as_bytes())
            .and_then(|()| self.file.flush())
            .map_err(|source| zoac_core::Error::Io {
                path: self.path.display().to_string(),
                source,
            })
    }
}

/// A `metrics.csv`, parsed: `(column names, rows)` with empty cells as `None`.
pub struct Metrics {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<Option<f64>>>,
}

impl Metrics {
    /// Reads `metrics.csv` from a run directory.
    ///
    /// # Errors
    /// A missing file or a cell that is not a number.
    pub fn load(dir: &Path) -> Result<Self> {
        Self::load_file(&dir.join(METRICS))
    }

    /// Reads a metrics file: `metrics.csv` or any CSV with a header row and numeric cells
    /// (such as the evaluation rows committed under docs/results/).
    ///
    /// # Errors
    /// A missing file or a cell that is not a number.
    pub fn load_file(path: &Path) -> Result<Self> {
        let name = path
            .file_name()
            .map_or_else(|| METRICS.into(), |n| n.to_string_lossy());
        let text = std::fs::read_to_string(path).map_err(CliError::io(path))?;
        let mut lines = text.lines();
        let columns: Vec<String> = lines
            .next()
            .unwrap_or_default()
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let row = line
                .split(',')
                .map(|c| {
                    let c = c.trim();
                    if c.is_empty() {
                        Ok(None)
                    } else {
                        c.parse::<f64>().map(Some).map_err(|_| {
                            CliError::run_dir(
                                path,
                                format!("{name} line {}: `{c}` is not a number", n + 2),
                            )
                        })
                    }
                })
                .collect::<Result<Vec<_>>>()?;
            rows.push(row);
        }
        Ok(Metrics { columns, rows })
    }

    /// The index of a column.
    ///
    /// # Errors
    /// A missing column.
    pub fn column(&self, dir: &Path, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| CliError::run_dir(dir, format!("{METRICS} has no `{name}` column")))
    }
}

/// Reads a run directory's resolved config.
///
/// # Errors
/// A missing or broken `config.toml`.
pub fn load_config(dir: &Path) -> Result<RunConfig> {
    let path = dir.join(CONFIG);
    if !path.is_file() {
        return Err(CliError::run_dir(
            dir,
            format!("no {CONFIG} (not a run directory?)"),
        ));
    }
    RunConfig::load(&path)
}

/// Reads a run directory's final (or best) policy.
///
/// # Errors
/// A missing or broken policy file.
pub fn load_policy(dir: &Path, best: bool) -> Result<SavedPolicy> {
    let name = if best { POLICY_BEST } else { POLICY_FINAL };
    let path = dir.join(name);
    if !path.is_file() {
        return Err(CliError::run_dir(
            dir,
            format!("no {name} (has the run finished?)"),
        ));
    }
    Ok(SavedPolicy::load(&path)?)
}

/// Reads `summary.json` from a run directory; `None` when the run has not finished (no file).
///
/// # Errors
/// I/O failures other than a missing file, a malformed summary.
pub fn load_summary(dir: &Path) -> Result<Option<Summary>> {
    let path = dir.join(SUMMARY);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(CliError::io(&path)(e)),
    };
    serde_json::from_slice(&bytes)
        .map(Some)
        .map_err(|e| CliError::run_dir(dir, format!("malformed {SUMMARY}: {e}")))
}

/// `YYYYmmdd-HHMMSS` (UTC) of the current time.
pub fn timestamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

/// Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(19_723), (2024, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn truncation_drops_rows_after_the_checkpoint() {
        let dir = std::env::temp_dir().join(format!("zoac-cli-trunc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(METRICS);
        std::fs::write(
            &p,
            format!("{METRICS_HEADER}\n1,10,0.1,,,,0,1\n2,20,0.2,,,,0,1\n3,30,0.3,,,,0,1\n"),
        )
        .unwrap();
        truncate_metrics(&p, 2).unwrap();
        let t = std::fs::read_to_string(&p).unwrap();
        assert_eq!(t.lines().count(), 3);
        assert!(!t.contains("\n3,"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn truncation_gives_an_older_files_rows_the_new_columns() {
        let dir = std::env::temp_dir().join(format!("zoac-cli-trunc-old-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(METRICS);
        // The header of the fifth to thirty-seventh sessions: no theta_norm, step_norm.
        let old = "iteration,env_steps,wall_time_s,train_return,eval_return,critic_loss,\
                   grad_norm,steps_per_s,value_bias,value_pi";
        std::fs::write(
            &p,
            format!(
                "{old}\n1,10,0.1,5,,,0.5,1,,\n2,20,0.2,6,7,0.3,0.4,1,1.5,2.5\n3,30,0.3,,,,0,1,,\n"
            ),
        )
        .unwrap();
        truncate_metrics(&p, 2).unwrap();
        let t = std::fs::read_to_string(&p).unwrap();
        let columns = METRICS_HEADER.split(',').count();
        assert_eq!(columns, 12);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], METRICS_HEADER);
        assert_eq!(lines[1], "1,10,0.1,5,,,0.5,1,,,,");
        assert_eq!(lines[2], "2,20,0.2,6,7,0.3,0.4,1,1.5,2.5,,");
        assert_eq!(lines.len(), 3);
        assert!(lines.iter().all(|l| l.split(',').count() == columns));
        // A current file is kept as it is.
        let row = "1,10,0.1,5,,,0.5,1,,,0.25,0.01";
        std::fs::write(&p, format!("{METRICS_HEADER}\n{row}\n")).unwrap();
        truncate_metrics(&p, 2).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            format!("{METRICS_HEADER}\n{row}\n")
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
