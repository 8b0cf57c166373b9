//! # zoac-envs
//!
//! Tasks for zoac, with Gymnasium's semantics:
//!
//! * the MuJoCo v5 tasks (feature `mujoco`, on by default): [`mujoco::InvertedPendulum`],
//!   [`mujoco::InvertedDoublePendulum`], [`mujoco::Hopper`], [`mujoco::Walker2d`],
//!   [`mujoco::HalfCheetah`], [`mujoco::Ant`], [`mujoco::Swimmer`], [`mujoco::Reacher`],
//!   [`mujoco::Humanoid`], each the twin of its Gymnasium 1.4.0 `-v5` environment step for step
//!   (checked by [`conformance`] against recorded Gymnasium trajectories);
//! * the classic-control tasks in pure Rust (always built): [`classic::Pendulum`]
//!   (`Pendulum-v1`) and [`classic::MountainCarContinuous`] (`MountainCarContinuous-v0`),
//!   bit-exact to Gymnasium 1.4.0;
//! * a [`registry`] that builds any task from its Gymnasium id (`"Hopper-v5"`).
//!
//! MuJoCo set-up: run `scripts/setup-mujoco.sh` once (the README's commands do); it puts
//! libmujoco 3.17.0 and the Gymnasium XML models under `third_party/`, and `.cargo/config.toml`
//! points the build there.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod classic;
pub mod error;
#[cfg(feature = "mujoco")]
mod numpy;
pub mod registry;
#[cfg(feature = "mujoco")]
mod serde_ext;

#[cfg(feature = "mujoco")]
pub mod conformance;
#[cfg(feature = "mujoco")]
pub mod mujoco;

pub use error::EnvError;
pub use registry::{DynEnvFactory, ids, make, make_with};
