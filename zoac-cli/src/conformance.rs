//! `zoac conformance --reference FILE`: replays a recorded Gymnasium reference
//! (`tools/record_reference.py`; fixtures in `zoac-envs/tests/fixtures/`) with zoac-envs's
//! replay, in trajectory mode (spec §7.2), one-step mode (§7.3) or both, and fails when a
//! difference exceeds the tolerances.

use crate::error::{CliError, Result};
use std::path::Path;
use zoac_envs::conformance::{Mode, Reference, replay};

/// Which replay modes to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Modes {
    /// The whole trajectory from the recorded reset state.
    Trajectory,
    /// The recorded state restored before every step.
    OneStep,
    /// Both.
    Both,
}

/// Replays `reference` and fails beyond `obs_tol` (max |Δobs|, reset included) or
/// `reward_tol` (max |Δr| / max(1, |r|)), or on any flag mismatch.
///
/// # Errors
/// An unreadable reference, a task the replay does not support, bad tolerances, or departures
/// beyond the tolerances.
pub fn conformance(reference: &Path, modes: Modes, obs_tol: f64, reward_tol: f64) -> Result<()> {
    for (flag, v) in [("--obs-tol", obs_tol), ("--reward-tol", reward_tol)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(CliError::invalid(flag, v, "must be finite and >= 0"));
        }
    }
    let r = Reference::load(reference)?;
    let modes: &[Mode] = match modes {
        Modes::Trajectory => &[Mode::Trajectory],
        Modes::OneStep => &[Mode::OneStep],
        Modes::Both => &[Mode::Trajectory, Mode::OneStep],
    };
    let mut failures = Vec::new();
    for &mode in modes {
        let report = replay(&r, mode)?;
        let ok = report.passes(obs_tol, reward_tol);
        println!("{} {report}", if ok { "PASS" } else { "FAIL" });
        if !ok {
            failures.push(format!(
                "{} {mode}: obs max|Δ| {:.3e} (reset {:.3e}), reward max rel|Δ| {:.3e}, {} flag mismatches, info max rel|Δ| {:.3e} (reset {:.3e}; worst `{}` at step {}), {} info key mismatches",
                report.env_id,
                report.obs_max_abs,
                report.reset_obs_max_abs,
                report.reward_max_rel,
                report.flag_mismatches.len(),
                report.info_max_rel,
                report.reset_info_max_rel,
                report.info_worst_key,
                report.info_worst_step,
                report.info_key_mismatches.len()
            ));
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(CliError::Conformance(format!(
            "{} departs beyond the tolerances (obs {obs_tol:e}, reward {reward_tol:e}): {}",
            reference.display(),
            failures.join("; ")
        )))
    }
}
