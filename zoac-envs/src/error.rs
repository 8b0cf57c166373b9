//! The one error type of `zoac-envs`.
//!
//! Every task reports its failures as an [`EnvError`]; at the [`zoac_core::Env`] trait boundary
//! it becomes [`zoac_core::Error::Env`] (through `From`, i.e. [`zoac_core::Error::env`]).
//! The enum is `#[non_exhaustive]` so that variants can be added without breaking users.

/// Everything that can go wrong in a task of `zoac-envs`. Messages name the field and the bad
/// value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A configuration value is outside its valid range.
    #[error("invalid task setting `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// The setting's name, as in the config struct.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A slice has the wrong length (an action, an observation buffer, a state).
    #[error("length mismatch for `{name}`: expected {expected}, got {got}")]
    LengthMismatch {
        /// What was being passed (e.g. `action`, `obs`).
        name: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or infinite number was passed in or came out of the task.
    #[error("non-finite {what} at index {index}: {value:e}")]
    NonFinite {
        /// Where it was seen (e.g. `action`, `reward`, `state`).
        what: &'static str,
        /// Index in the offending vector (0 for scalars).
        index: usize,
        /// The value (NaN or ±inf).
        value: f64,
    },
    /// `step` was called before the first `reset` (Gymnasium's `ResetNeeded`).
    #[error("step called before reset")]
    NotReset,
    /// No task is registered under this id.
    #[error("unknown task id `{id}`; known ids: {known}")]
    UnknownTask {
        /// The id asked for.
        id: String,
        /// The registered ids, comma separated.
        known: String,
    },
    /// A snapshot does not fit the task it is restored into.
    #[error("task `{task}`: snapshot does not fit: {reason}")]
    BadSnapshot {
        /// The task's id.
        task: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// Task settings given as data (e.g. JSON) could not be decoded.
    #[error("task `{task}`: cannot decode settings: {reason}")]
    BadConfig {
        /// The task's id.
        task: String,
        /// The decoder's message.
        reason: String,
    },
    /// MuJoCo (the library, its version, or the models) is missing or wrong.
    #[error(
        "{what}; run `scripts/setup-mujoco.sh` from the repository root (or point MUJOCO_DYNAMIC_LINK_DIR / ZOAC_MUJOCO_ASSETS to your own MuJoCo 3.17.0 and Gymnasium 1.4.0 models)"
    )]
    MujocoSetup {
        /// What is missing or wrong.
        what: String,
    },
    /// MuJoCo could not load or compile a model.
    #[error("MuJoCo could not load {path}: {reason}")]
    ModelLoad {
        /// The XML file.
        path: String,
        /// MuJoCo's message.
        reason: String,
    },
    /// The loaded model does not have the structure the task needs.
    #[error("model {xml} does not fit {task}: {reason}")]
    ModelMismatch {
        /// The task id.
        task: &'static str,
        /// The XML file.
        xml: String,
        /// What does not fit.
        reason: String,
    },
    /// MuJoCo raised a warning during a step: the step's physics is not the task's (after
    /// `BADQPOS`/`BADQVEL`/`BADQACC` MuJoCo has even reset the simulation itself). The task
    /// refuses further steps until `reset`.
    #[error(
        "MuJoCo warning {warning} during step {step} (count {count}, info {info}): {meaning}; call reset()"
    )]
    MujocoWarning {
        /// The warning's name (`mjWARN_BADQACC`, …).
        warning: &'static str,
        /// What it means for the step.
        meaning: &'static str,
        /// The env step (since reset, 1-based) during which it happened.
        step: usize,
        /// MuJoCo's counter for that warning.
        count: i32,
        /// MuJoCo's `lastinfo` for that warning (the offending index, usually).
        info: i32,
    },
    /// A reference file (conformance) could not be read or decoded.
    #[error("reference file {path}: {reason}")]
    Reference {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
}

impl EnvError {
    /// Shorthand for [`EnvError::InvalidConfig`].
    pub fn invalid(
        field: &'static str,
        value: impl std::fmt::Display,
        reason: &'static str,
    ) -> Self {
        EnvError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        }
    }
}

impl From<EnvError> for zoac_core::Error {
    fn from(e: EnvError) -> Self {
        zoac_core::Error::env(e)
    }
}

/// Checks a length, returning [`EnvError::LengthMismatch`] on a mismatch.
#[inline]
pub(crate) fn check_len(name: &'static str, expected: usize, got: usize) -> Result<(), EnvError> {
    if expected == got {
        Ok(())
    } else {
        Err(EnvError::LengthMismatch {
            name,
            expected,
            got,
        })
    }
}

/// Checks that every entry is finite, returning [`EnvError::NonFinite`] naming the first bad one.
#[inline]
pub(crate) fn check_finite(what: &'static str, xs: &[f64]) -> Result<(), EnvError> {
    for (index, &value) in xs.iter().enumerate() {
        if !value.is_finite() {
            return Err(EnvError::NonFinite { what, index, value });
        }
    }
    Ok(())
}
