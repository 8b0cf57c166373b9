//! # zoac
//!
//! Zeroth-Order Actor-Critic (ZOAC) for any parameterized controller.
//!
//! This facade crate re-exports the three library crates:
//! - [`core`]: the contracts (`Parameterized`, `Policy`, `Env`, `Critic`), the ZOAC solver and
//!   the ES / ARS baselines, the training loop;
//! - [`policies`]: linear, Toeplitz, MLP, quantized MLP, PID and decision-table controllers;
//! - [`envs`]: classic-control tasks in pure Rust and the Gymnasium v5 MuJoCo tasks.
#![deny(missing_docs)]

pub use zoac_core as core;
pub use zoac_envs as envs;
pub use zoac_policies as policies;

/// Everything a typical training script needs.
pub mod prelude {
    pub use zoac_core::prelude::*;
}
