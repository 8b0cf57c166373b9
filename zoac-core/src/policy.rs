//! The controller contracts: [`Parameterized`] and [`Policy`].

use crate::error::Result;

/// Anything with a flat vector of real parameters.
///
/// This is all a zeroth-order actor needs: it reads θ, writes θ + σε, and measures returns.
/// The controller can be anything inside (a matrix, a network, a rule table).
///
/// # Semantics for controllers that round or clamp
///
/// `set_params` must accept *any* finite vector of the right length. A controller whose
/// internal representation is constrained (quantized weights, ordered thresholds, positive
/// gains) keeps the **given** values as its parameters (so `params` returns exactly what was
/// set) and applies the rounding / clamping / sorting only when it *acts*. The optimizer thus
/// moves in an unconstrained space and the projection is part of the controller. A controller
/// that cannot do so must document what `params` returns after `set_params`.
pub trait Parameterized {
    /// Number of parameters `d`.
    fn num_params(&self) -> usize;

    /// Writes the parameters into `out` (length `num_params()`).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::Error::LengthMismatch) when `out` has the wrong length.
    fn params_into(&self, out: &mut [f64]) -> Result<()>;

    /// Sets the parameters from `params` (length `num_params()`).
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::Error::LengthMismatch) on a wrong length;
    /// [`Error::NonFinite`](crate::Error::NonFinite) when an entry is NaN or infinite.
    fn set_params(&mut self, params: &[f64]) -> Result<()>;

    /// The parameters as a new vector (allocates; not for hot paths). Where `params_into`
    /// fails the vector stays zero: the engine and the saved-policy code call `params_into`
    /// and report its error instead.
    fn params(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.num_params()];
        // The length is right by construction.
        let _ = self.params_into(&mut v);
        v
    }
}

/// A deterministic controller `a = π_θ(s)`.
///
/// `act` must not allocate. Stateful controllers (PID integrators, filters) clear their state
/// in `reset`, which the rollout calls at the start of every episode. The trait is object safe:
/// `Box<dyn Policy>` is itself a `Policy` and is `Clone`.
pub trait Policy: Parameterized + Send + Sync {
    /// Length of the observation `act` expects.
    fn obs_dim(&self) -> usize;

    /// Length of the action `act` writes.
    fn act_dim(&self) -> usize;

    /// Computes the action for `obs` into `action`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::Error::LengthMismatch) when a slice has the wrong length.
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()>;

    /// Clears per-episode state. The default does nothing (stateless controllers).
    fn reset(&mut self) {}

    /// The per-episode internal state (integrators, filters), so a checkpoint taken in the
    /// middle of an episode continues exactly. Stateless controllers keep the default (empty).
    fn episode_state(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Restores a state from [`Policy::episode_state`].
    ///
    /// # Errors
    /// [`Error::LengthMismatch`](crate::Error::LengthMismatch) when the state does not fit.
    fn set_episode_state(&mut self, state: &[f64]) -> Result<()> {
        crate::error::check_len("policy episode state", 0, state.len())
    }

    /// Clones into a box (object-safe `Clone`).
    fn clone_box(&self) -> Box<dyn Policy>;
}

impl Parameterized for Box<dyn Policy> {
    fn num_params(&self) -> usize {
        (**self).num_params()
    }
    fn params_into(&self, out: &mut [f64]) -> Result<()> {
        (**self).params_into(out)
    }
    fn set_params(&mut self, params: &[f64]) -> Result<()> {
        (**self).set_params(params)
    }
}

impl Policy for Box<dyn Policy> {
    fn obs_dim(&self) -> usize {
        (**self).obs_dim()
    }
    fn act_dim(&self) -> usize {
        (**self).act_dim()
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        (**self).act(obs, action)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn episode_state(&self) -> Vec<f64> {
        (**self).episode_state()
    }
    fn set_episode_state(&mut self, state: &[f64]) -> Result<()> {
        (**self).set_episode_state(state)
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        (**self).clone_box()
    }
}

impl Clone for Box<dyn Policy> {
    fn clone(&self) -> Self {
        (**self).clone_box()
    }
}
