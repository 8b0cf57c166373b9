//! The critic contract: a state-value function `V_w(s)` trained first-order.

use crate::error::{Error, Result};
use crate::seed::ZRng;

/// What one [`Critic::fit`] call reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FitReport {
    /// Mean of ½(V − Ĝ)² over the minibatches of the last epoch.
    pub loss: f64,
    /// Number of gradient steps taken.
    pub steps: usize,
}

/// A value function over (normalized) observations, fitted by regression to targets.
///
/// Observations come as a row-major batch: `obs.len() == rows * obs_dim()`.
pub trait Critic: Send + Sync {
    /// Observation length.
    fn obs_dim(&self) -> usize;

    /// Writes `V_w(s)` for each row of `obs` into `out` (length `rows`).
    ///
    /// `&mut self` lets the critic reuse its own scratch buffers; the weights do not change.
    ///
    /// # Errors
    /// A length mismatch, or a non-finite value (reported as
    /// [`Error::NonFinite`](crate::Error::NonFinite) with `what = "critic value"`).
    fn values(&mut self, obs: &[f64], out: &mut [f64]) -> Result<()>;

    /// Fits the critic to `targets` (one per row of `obs`) by minimizing ½(V − Ĝ)², with
    /// minibatches shuffled by `rng`.
    ///
    /// # Errors
    /// A length mismatch, non-finite targets, or a non-finite loss or weight after an update.
    fn fit(&mut self, obs: &[f64], targets: &[f64], rng: &mut ZRng) -> Result<FitReport>;

    /// As [`fit`](Self::fit), with the same result, but on the calling thread only: the
    /// trainer calls this when it runs the fit beside the next iteration's rollouts (Algorithm
    /// 1 lets them overlap: the rollouts need only the new θ). Default: `fit`.
    ///
    /// # Errors
    /// As [`fit`](Self::fit).
    fn fit_on_this_thread(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
    ) -> Result<FitReport> {
        self.fit(obs, targets, rng)
    }

    /// The number of epochs `M` one [`fit`](Self::fit) runs, when the critic can also run
    /// them one at a time ([`fit_epoch`](Self::fit_epoch)); `None` (the default) when it
    /// cannot. `ZoacConfig::recompute_targets` needs it.
    fn epochs(&self) -> Option<usize> {
        None
    }

    /// Epoch `epoch` (0-based, below [`epochs`](Self::epochs)) of a fit. The calls for epochs
    /// 0, 1, …, M − 1, with the same `obs`, `targets` and `rng`, leave the critic as one
    /// [`fit`](Self::fit) does; between them the caller may change `targets` (the trainer
    /// recomputes them from the critic as it is). Reports that epoch's loss and steps.
    ///
    /// # Errors
    /// As [`fit`](Self::fit); an epoch out of range, or one after 0 that follows no epoch on
    /// the same rows; by default (a critic without [`epochs`](Self::epochs)) always.
    fn fit_epoch(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut ZRng,
        epoch: usize,
    ) -> Result<FitReport> {
        let _ = (obs, targets, rng);
        Err(Error::invalid(
            "critic epoch",
            epoch,
            "this critic fits all its epochs at once (Critic::epochs is None)",
        ))
    }
}
