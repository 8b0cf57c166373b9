//! The one error type of the `zoac` command. Every variant prints as one line naming what was
//! wrong; `main` prints it after `error: ` and exits non-zero.

use std::path::Path;

/// Everything that can go wrong in a `zoac` command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A config file could not be decoded (syntax, unknown key, wrong type).
    #[error("{path}{line}: {message}")]
    ConfigFile {
        /// The file.
        path: String,
        /// ` line N` when known, else empty.
        line: String,
        /// The decoder's message.
        message: String,
    },
    /// A setting given on the command line or in a file is invalid.
    #[error("invalid setting `{field}` = {value}: {reason}")]
    Invalid {
        /// The setting (flag or key).
        field: String,
        /// The value given.
        value: String,
        /// What it must satisfy.
        reason: String,
    },
    /// The command line itself is wrong (clap's message, on one line).
    #[error("{0}")]
    Usage(String),
    /// Engine failures (invalid algorithm settings, size mismatches, checkpoints, …).
    #[error(transparent)]
    Core(#[from] zoac_core::Error),
    /// Policy failures (specs, saved policies).
    #[error(transparent)]
    Policy(#[from] zoac_policies::PolicyError),
    /// Task failures (unknown ids, MuJoCo set-up).
    #[error(transparent)]
    Env(#[from] zoac_envs::EnvError),
    /// A file-system failure.
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file or folder concerned.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A run directory lacks a file or holds a broken one.
    #[error("run directory {dir}: {reason}")]
    RunDir {
        /// The run directory.
        dir: String,
        /// What is wrong.
        reason: String,
    },
    /// Drawing a plot failed.
    #[error("plot {path}: {reason}")]
    Plot {
        /// The output file.
        path: String,
        /// The backend's message.
        reason: String,
    },
    /// The conformance check found departures beyond the tolerances.
    #[error("conformance: {0}")]
    Conformance(String),
    /// Rank 0 of a distributed run failed while reading what it shares (the message is its).
    #[error("{0}")]
    Rank0(String),
    /// Ctrl-C stopped the command (exit status 130); what was left undone.
    #[error("interrupted: {0}")]
    Interrupted(String),
}

/// `Result` with [`CliError`].
pub type Result<T, E = CliError> = std::result::Result<T, E>;

impl CliError {
    /// Shorthand for [`CliError::Invalid`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        CliError::Invalid {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Shorthand for [`CliError::Io`].
    pub fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
        move |source| CliError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// Shorthand for [`CliError::RunDir`].
    pub fn run_dir(dir: &Path, reason: impl Into<String>) -> Self {
        CliError::RunDir {
            dir: dir.display().to_string(),
            reason: reason.into(),
        }
    }

    /// The message on one line (inner line breaks become `; `).
    pub fn one_line(&self) -> String {
        let s = self.to_string();
        s.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; ")
    }
}
