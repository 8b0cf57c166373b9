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
    #[error("non-finite {what} at index {index}: {value:e}")]
    NonFinite {
        /// Where it was seen (e.g. `observation`, `reward`, `parameters`, `critic value`).
        what: &'static str,
        /// Index in the offending vector (0 for scalars).
        index: usize,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// A failure inside a training rollout, with where it happened: the worker, the iteration,
    /// the worker's episode (its reset seed derives from this number) and the step of that
    /// episode being taken (0 for its reset).
    #[error(
        "in the rollout of worker {worker}, iteration {iteration}, its episode {episode}, step {step}: {source}"
    )]
    Rollout {
        /// The worker.
        worker: usize,
        /// The iteration (0 for the first).
        iteration: u64,
        /// The worker's episode number.
        episode: u64,
        /// Steps of that episode taken before the failing one.
        step: u64,
        /// What went wrong.
        #[source]
        source: Box<Error>,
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
    if all_finite(xs) {
        return Ok(());
    }
    match xs.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite {
            what,
            index,
            value: xs[index],
        }),
    }
}

/// Whether every entry is finite. Without an early exit per element, so the loop vectorizes
/// (a `position` scan runs one element at a time: it was 40 % of an Adam step); blocks of 1024
/// still stop early after a non-finite entry.
pub fn all_finite<T: num_traits::Float>(xs: &[T]) -> bool {
    xs.chunks(1024)
        .all(|c| c.iter().fold(true, |ok, x| ok & x.is_finite()))
}

/// The index of the first non-finite entry of `xs`, scanned in blocks of `block` on the current
/// rayon pool (the first bad block, then that block serially).
pub fn first_non_finite<T: num_traits::Float + Sync>(xs: &[T], block: usize) -> Option<usize> {
    use rayon::prelude::*;
    let block = block.max(1);
    let b = xs.par_chunks(block).position_first(|c| !all_finite(c))?;
    let start = b * block;
    xs.get(start..)?
        .iter()
        .position(|x| !x.is_finite())
        .map(|i| start + i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_and_check_finite_find_the_first_bad_entry() {
        let mut xs = vec![1.0f64; 3000];
        assert!(all_finite(&xs));
        assert!(check_finite("x", &xs).is_ok());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0, 1023, 1024, 2999] {
                xs[at] = bad;
                xs[(at + 7) % 3000] = bad;
                assert!(!all_finite(&xs));
                let first = at.min((at + 7) % 3000);
                match check_finite("x", &xs) {
                    Err(Error::NonFinite {
                        what: "x", index, ..
                    }) => assert_eq!(index, first),
                    other => panic!("{other:?}"),
                }
                xs[at] = 1.0;
                xs[(at + 7) % 3000] = 1.0;
            }
        }
        xs[2500] = f64::NAN;
        xs[2000] = f64::INFINITY;
        assert_eq!(first_non_finite(&xs, 7), Some(2000));
        assert_eq!(first_non_finite(&xs[..2000], 7), None);
        assert!(all_finite::<f32>(&[]));
        assert!(!all_finite(&[f32::MAX, f32::NAN]));
    }
}
