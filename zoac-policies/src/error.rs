//! The one error type of `zoac-policies`.

use std::fmt;

/// Everything that can go wrong when building, loading or saving a controller.
///
/// The hot-path contract errors (a wrong slice length in `act`, a wrong length or a non-finite
/// entry in `set_params`) are reported directly as the core's
/// [`zoac_core::Error::LengthMismatch`] / [`zoac_core::Error::NonFinite`], as the
/// [`Parameterized`](zoac_core::Parameterized) contract says. Everything else is a
/// [`PolicyError`], converted into [`zoac_core::Error::Policy`] by `From` at the trait boundary.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// A configuration value is outside its valid range.
    #[error("invalid policy setting `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// The setting's name, as in the spec.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A slice or vector has the wrong length.
    #[error("length mismatch for `{name}`: expected {expected}, got {got}")]
    LengthMismatch {
        /// What was being passed (e.g. `params`, `action bounds`).
        name: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or infinite number where a finite one is needed.
    #[error("non-finite {what} at index {index}: {value}")]
    NonFinite {
        /// Where it was seen (e.g. `saved parameters`).
        what: &'static str,
        /// Index in the offending vector.
        index: usize,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// A policy spec string (as given on the command line) could not be parsed.
    #[error("cannot parse policy spec `{spec}`: {reason}")]
    Parse {
        /// The text given.
        spec: String,
        /// What was wrong.
        reason: String,
    },
    /// Reading or writing a saved policy failed.
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file concerned.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A saved policy could not be decoded or does not describe a valid policy.
    #[error("corrupt or incompatible saved policy {path}: {reason}")]
    Corrupt {
        /// The file concerned.
        path: String,
        /// What was wrong.
        reason: String,
    },
}

/// `Result` with [`PolicyError`].
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;

impl PolicyError {
    /// Shorthand for [`PolicyError::InvalidConfig`].
    pub fn invalid(field: &'static str, value: impl fmt::Display, reason: &'static str) -> Self {
        PolicyError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        }
    }
}

impl From<PolicyError> for zoac_core::Error {
    fn from(e: PolicyError) -> Self {
        zoac_core::Error::policy(e)
    }
}

/// Checks a length, returning [`PolicyError::LengthMismatch`] on a mismatch.
pub(crate) fn check_len(name: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(PolicyError::LengthMismatch {
            name,
            expected,
            got,
        })
    }
}

/// Checks that every entry is finite, returning [`PolicyError::NonFinite`] on the first bad one.
pub(crate) fn check_finite(what: &'static str, xs: &[f64]) -> Result<()> {
    match xs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        None => Ok(()),
        Some((index, &value)) => Err(PolicyError::NonFinite { what, index, value }),
    }
}
