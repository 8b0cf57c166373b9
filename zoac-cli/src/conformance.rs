//! `zoac conformance --reference FILE`: replays a recorded Gymnasium reference with zoac-envs.

use crate::error::{CliError, Result};
use std::path::Path;

/// Replays `reference` and fails beyond the tolerances.
///
/// # Errors
/// An unreadable reference, or departures beyond the tolerances.
pub fn conformance(reference: &Path) -> Result<()> {
    Err(CliError::Conformance(format!(
        "{}: not available in this build",
        reference.display()
    )))
}
