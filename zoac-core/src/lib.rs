//! # zoac-core
//!
//! The contracts every controller and task implements, and the engine that trains them:
//! Zeroth-Order Actor-Critic (ZOAC, Lei et al.) and the ES (Salimans et al. 2017) and ARS
//! (Mania et al. 2018) baselines, in one framework.
//!
//! * [`Parameterized`] / [`Policy`]: anything with a flat parameter vector that maps
//!   observations to actions. No gradient is needed: the actor is updated zeroth-order.
//! * [`Env`] / [`EnvFactory`]: tasks with Gymnasium's `reset` / `step` contract.
//! * [`Critic`]: a value function trained first-order; [`MlpCritic`] is the default.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod config;
pub mod critic;
pub mod dist;
pub mod env;
pub mod error;
pub mod gae;
pub mod init;
pub mod mlp_critic;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod noise;
pub mod normalizer;
pub mod optim;
pub mod policy;
pub mod rollout;
pub mod seed;
#[doc(hidden)] // the critic's SIMD kernel, public only for the benchmarks
pub mod simd;
pub mod theory;
pub mod trainer;

pub use config::{
    Algorithm, ArsConfig, EsConfig, ObsNormConfig, Shaping, SiftBy, TrainConfig, ZoacConfig,
};
pub use critic::{Critic, FitReport};
pub use dist::{Comm, SingleProcess};
pub use env::{BoxSpace, Env, EnvFactory, EnvSnapshot, Step};
pub use error::{Error, Result};
pub use mlp_critic::{CriticInit, MlpCritic, MlpCriticConfig};
pub use normalizer::ObsNormalizer;
pub use optim::{Adam, AdamConfig};
pub use policy::{Parameterized, Policy};
pub use trainer::{
    BestAt, Checkpoint, Control, IterReport, Observer, PastBudgetEval, PendingStep, RunLimits,
    StopReason, Trainer,
};

/// The items a training script needs.
pub mod prelude {
    pub use crate::config::{Algorithm, ArsConfig, EsConfig, Shaping, TrainConfig, ZoacConfig};
    pub use crate::critic::Critic;
    pub use crate::env::{BoxSpace, Env, EnvFactory, Step};
    pub use crate::error::{Error, Result};
    pub use crate::mlp_critic::MlpCriticConfig;
    pub use crate::optim::AdamConfig;
    pub use crate::policy::{Parameterized, Policy};
    pub use crate::trainer::{Checkpoint, Control, IterReport, RunLimits, Trainer};
}
