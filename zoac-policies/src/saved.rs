//! [`SavedPolicy`]: a trained controller as data (spec, sizes, parameters, normalizer), saved
//! as JSON; and [`NormalizedPolicy`], which acts on raw observations.

use crate::error::{PolicyError, Result, check_finite, check_len};
use crate::spec::PolicySpec;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use zoac_core::normalizer::ObsNormalizer;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Parameterized, Policy};

/// The version of the saved-policy format this crate writes and reads.
pub const SAVED_POLICY_FORMAT: u32 = 1;

/// A trained controller, complete enough to be rebuilt and evaluated later: the spec (kind and
/// options), the task's sizes and action bounds, the parameters, and the observation
/// normalizer it was trained with (the policy acts on normalized observations).
///
/// ```
/// use rand::SeedableRng;
/// use zoac_core::{BoxSpace, Policy, normalizer::ObsNormalizer, seed::ZRng};
/// use zoac_policies::{PolicySpec, SavedPolicy};
/// let spec: PolicySpec = "mlp:8".parse().unwrap();
/// let bounds = BoxSpace::uniform(1, -2.0, 2.0);
/// let policy = spec.build(3, 1, &bounds, &mut ZRng::seed_from_u64(7)).unwrap();
/// let saved = SavedPolicy::from_policy(
///     spec, &*policy, bounds, ObsNormalizer::identity(3, true, 10.0)).unwrap();
/// let path = std::env::temp_dir().join("zoac-doc-saved-policy.json");
/// saved.save(&path).unwrap();
/// let mut back = SavedPolicy::load(&path).unwrap().into_policy().unwrap();
/// let (mut a, mut b) = ([0.0], [0.0]);
/// policy.clone_box().act(&[0.1, 0.2, 0.3], &mut a).unwrap();
/// back.act(&[0.1, 0.2, 0.3], &mut b).unwrap();
/// assert_eq!(a, b);
/// # std::fs::remove_file(&path).ok();
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedPolicy {
    /// Format version ([`SAVED_POLICY_FORMAT`]).
    pub format: u32,
    /// The controller kind and options.
    pub spec: PolicySpec,
    /// Observation length.
    pub obs_dim: usize,
    /// Action length.
    pub act_dim: usize,
    /// Action bounds (the MLPs scale to them, PID and tables clamp to them).
    pub action_space: BoxSpace,
    /// The parameters, as [`Parameterized::params`] returns them.
    pub params: Vec<f64>,
    /// The observation normalizer the policy was trained with.
    pub normalizer: ObsNormalizer,
    /// Where in its training run the policy comes from, when known (records written before
    /// it existed, or policies saved outside a run, have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<PolicyOrigin>,
}

/// Where a saved policy comes from in its training run: the evaluation it was kept for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyOrigin {
    /// Training iterations done when it was evaluated.
    pub iteration: u64,
    /// Training env steps done when it was evaluated.
    pub env_steps: u64,
    /// The mean return of that evaluation.
    pub eval_return: f64,
}

impl std::fmt::Display for PolicyOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "iteration {}, {} env steps, evaluation return {:.2}",
            self.iteration, self.env_steps, self.eval_return
        )
    }
}

impl SavedPolicy {
    /// Captures `policy` (built from `spec` for `action_space`) with its normalizer.
    ///
    /// # Errors
    /// As [`SavedPolicy::validate`].
    pub fn from_policy<P: Policy + ?Sized>(
        spec: PolicySpec,
        policy: &P,
        action_space: BoxSpace,
        normalizer: ObsNormalizer,
    ) -> Result<Self> {
        let mut params = vec![0.0; policy.num_params()];
        policy.params_into(&mut params).map_err(|e| {
            PolicyError::invalid("params", e, "the policy did not give its parameters")
        })?;
        let saved = SavedPolicy {
            format: SAVED_POLICY_FORMAT,
            spec,
            obs_dim: policy.obs_dim(),
            act_dim: policy.act_dim(),
            action_space,
            params,
            normalizer,
            origin: None,
        };
        saved.validate()?;
        Ok(saved)
    }

    /// Checks that the record describes a valid policy: known format, valid action bounds of
    /// `act_dim` coordinates, the right number of finite parameters, a valid normalizer of `obs_dim`
    /// coordinates.
    ///
    /// # Errors
    /// [`PolicyError`] naming what is wrong.
    pub fn validate(&self) -> Result<()> {
        if self.format != SAVED_POLICY_FORMAT {
            return Err(PolicyError::invalid(
                "format",
                self.format,
                "unsupported saved-policy format version",
            ));
        }
        let d = self.spec.num_params(self.obs_dim, self.act_dim)?;
        crate::util::check_bounds(&self.action_space, self.act_dim, false)?;
        check_len("params", d, self.params.len())?;
        check_finite("saved parameters", &self.params)?;
        check_len("normalizer mean", self.obs_dim, self.normalizer.dim())?;
        self.normalizer
            .validate()
            .map_err(|e| PolicyError::invalid("normalizer", e, "invalid normalizer"))?;
        if let Some(o) = &self.origin
            && !o.eval_return.is_finite()
        {
            return Err(PolicyError::invalid(
                "origin.eval_return",
                o.eval_return,
                "must be finite",
            ));
        }
        Ok(())
    }

    /// The record with `origin` set (where in its run the policy comes from).
    #[must_use]
    pub fn with_origin(mut self, origin: Option<PolicyOrigin>) -> Self {
        self.origin = origin;
        self
    }

    /// Rebuilds the policy with the saved parameters.
    ///
    /// # Errors
    /// An invalid record ([`SavedPolicy::validate`]) or a spec that does not build.
    pub fn to_policy(&self) -> Result<Box<dyn Policy>> {
        self.validate()?;
        // The initialisation is overwritten by the saved parameters.
        let mut rng = ZRng::seed_from_u64(0);
        let mut policy =
            self.spec
                .build(self.obs_dim, self.act_dim, &self.action_space, &mut rng)?;
        policy.set_params(&self.params).map_err(|e| {
            PolicyError::invalid("params", e, "the saved parameters do not fit the policy")
        })?;
        Ok(policy)
    }

    /// Rebuilds the policy with the saved parameters (consumes the record).
    ///
    /// # Errors
    /// As [`SavedPolicy::to_policy`].
    pub fn into_policy(self) -> Result<Box<dyn Policy>> {
        self.to_policy()
    }

    /// Rebuilds the policy wrapped with its normalizer, to act on raw observations.
    ///
    /// # Errors
    /// As [`SavedPolicy::to_policy`].
    pub fn into_normalized(self) -> Result<NormalizedPolicy<Box<dyn Policy>>> {
        let policy = self.to_policy()?;
        NormalizedPolicy::new(policy, self.normalizer)
    }

    /// Writes the record as JSON to `path`: to a temporary file beside it first, then renamed
    /// over `path`, so a crash never leaves a half-written file.
    ///
    /// # Errors
    /// An invalid record, or an I/O failure naming the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.validate()?;
        let json = serde_json::to_string_pretty(self).map_err(|e| PolicyError::Corrupt {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        zoac_core::trainer::write_atomic(path, json.as_bytes()).map_err(|source| PolicyError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads and validates a record written by [`SavedPolicy::save`].
    ///
    /// # Errors
    /// An I/O failure, undecodable JSON, or a record that fails [`SavedPolicy::validate`]
    /// (all as errors naming the file).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let name = || path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PolicyError::Io {
            path: name(),
            source,
        })?;
        let saved: SavedPolicy = serde_json::from_str(&text).map_err(|e| PolicyError::Corrupt {
            path: name(),
            reason: e.to_string(),
        })?;
        saved.validate().map_err(|e| PolicyError::Corrupt {
            path: name(),
            reason: e.to_string(),
        })?;
        Ok(saved)
    }
}

/// A policy behind its observation normalizer: `act` normalizes the raw observation into a
/// scratch buffer it owns (no allocation), then calls the inner policy. Its parameters are the
/// inner policy's.
#[derive(Clone, Debug)]
pub struct NormalizedPolicy<P> {
    inner: P,
    normalizer: ObsNormalizer,
    scratch: Vec<f64>,
}

impl<P: Policy> NormalizedPolicy<P> {
    /// Wraps `inner` behind `normalizer`.
    ///
    /// # Errors
    /// A normalizer that is invalid or not of the policy's observation size.
    pub fn new(inner: P, normalizer: ObsNormalizer) -> Result<Self> {
        check_len("normalizer mean", inner.obs_dim(), normalizer.dim())?;
        normalizer
            .validate()
            .map_err(|e| PolicyError::invalid("normalizer", e, "invalid normalizer"))?;
        let scratch = vec![0.0; inner.obs_dim()];
        Ok(NormalizedPolicy {
            inner,
            normalizer,
            scratch,
        })
    }

    /// The inner policy.
    pub fn inner(&self) -> &P {
        &self.inner
    }

    /// The normalizer.
    pub fn normalizer(&self) -> &ObsNormalizer {
        &self.normalizer
    }

    /// Unwraps into the policy and the normalizer.
    pub fn into_parts(self) -> (P, ObsNormalizer) {
        (self.inner, self.normalizer)
    }
}

impl<P: Policy> Parameterized for NormalizedPolicy<P> {
    fn num_params(&self) -> usize {
        self.inner.num_params()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac_core::Result<()> {
        self.inner.params_into(out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac_core::Result<()> {
        self.inner.set_params(params)
    }
}

impl<P: Policy + Clone + 'static> Policy for NormalizedPolicy<P> {
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        self.normalizer.normalize(obs, &mut self.scratch)?;
        self.inner.act(&self.scratch, action)
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
    fn episode_state(&self) -> Vec<f64> {
        self.inner.episode_state()
    }
    fn set_episode_state(&mut self, state: &[f64]) -> zoac_core::Result<()> {
        self.inner.set_episode_state(state)
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
