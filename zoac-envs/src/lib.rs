//! # zoac-envs
//!
//! Tasks for zoac, with Gymnasium's semantics:
//!
//! * the classic-control tasks in pure Rust (always built): [`classic::Pendulum`]
//!   (`Pendulum-v1`) and [`classic::MountainCarContinuous`] (`MountainCarContinuous-v0`),
//!   bit-exact to Gymnasium 1.4.0.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod classic;
pub mod error;

pub use error::EnvError;
