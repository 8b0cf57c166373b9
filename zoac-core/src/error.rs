//! The one error type of `zoac-core`.

use std::fmt;

/// Everything that can go wrong in `zoac-core`. Messages name the field and the bad value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is outside its valid range.
    #[error("invalid setting `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// The setting's name, as in the config file.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A slice or vector has the wrong length.
    #[error("length mismatch for `{name}`: expected {expected}, got {got}")]
    LengthMismatch {
        /// What was being passed (e.g. `action`, `params`).
        name: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or infinite number came out of a task, a policy or the critic.
    #[error("non-finite {what} at index {index}: {value}")]
    NonFinite {
        /// Where it was seen (e.g. `observation`, `reward`, `parameters`, `critic value`).
        what: &'static str,
        /// Index in the offending vector (0 for scalars).
        index: usize,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// Policy and task disagree on sizes.
    #[error("policy does not fit the task: policy {what} is {policy}, task has {env}")]
    SizeMismatch {
        /// `observation size` or `action size`.
        what: &'static str,
        /// The policy's value.
        policy: usize,
        /// The task's value.
        env: usize,
    },
    /// An error raised by a task (environment) implementation.
    #[error("task error: {0}")]
    Env(#[source] BoxError),
    /// An error raised by a policy implementation.
    #[error("policy error: {0}")]
    Policy(#[source] BoxError),
    /// Reading or writing a checkpoint or record failed.
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file concerned.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint or record could not be decoded.
    #[error("corrupt or incompatible file {path}: {reason}")]
    Corrupt {
        /// The file concerned.
        path: String,
        /// What was wrong.
        reason: String,
    },
    /// A run was asked to resume from a checkpoint whose config differs in a way that matters.
    #[error("checkpoint mismatch: {0}")]
    CheckpointMismatch(String),
    /// A distributed run failed: an exchange timed out or broke, or the ranks disagree.
    #[error("distributed run: {0}")]
    Distributed(String),
}

/// A boxed error from a plug-in (task or policy) crate.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Shorthand for [`Error::InvalidConfig`].
    pub fn invalid(field: &'static str, value: impl fmt::Display, reason: &'static str) -> Self {
        Error::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        }
    }

    /// Wraps any task error.
    pub fn env<E: std::error::Error + Send + Sync + 'static>(e: E) -> Self {
        Error::Env(Box::new(e))
    }

    /// Wraps any policy error.
    pub fn policy<E: std::error::Error + Send + Sync + 'static>(e: E) -> Self {
        Error::Policy(Box::new(e))
    }
}

/// Checks a length, returning [`Error::LengthMismatch`] on a mismatch.
#[inline]
pub fn check_len(name: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::LengthMismatch {
            name,
            expected,
            got,
        })
    }
}

/// Checks that every entry is finite, returning [`Error::NonFinite`] naming the first bad one.
#[inline]
pub fn check_finite(what: &'static str, xs: &[f64]) -> Result<()> {
    match xs.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite {
            what,
            index,
            value: xs[index],
        }),
    }
}
