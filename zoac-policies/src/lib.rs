//! # zoac-policies
//!
//! Controllers for zoac. Each implements [`Parameterized`](zoac_core::Parameterized) and
//! [`Policy`](zoac_core::Policy) and so trains with the same ZOAC, ES and ARS code:
//!
//! | kind (spec name) | type | parameters |
//! |---|---|---|
//! | `linear` | [`Linear`] | `act·obs` (`+ act` with a bias) |
//! | `toeplitz` | [`Toeplitz`] | `act + obs − 1` |
//! | `mlp` | [`Mlp`] | `Σ_l (in_l·out_l + out_l)` |
//! | `quantized-mlp` | [`QuantizedMlp`] | as `mlp`; acts with k-bit weights |
//! | `pid` | [`Pid`] | `3·act` (kp, ki, kd per channel) |
//! | `decision-table` | [`DecisionTable`] | `cells·act` (+ thresholds) |
//!
//! # Parameter counts (Table 5 of the paper)
//!
//! Hopper has 11 observations and 3 actions, HalfCheetah 17 and 6:
//!
//! | policy | formula | Hopper | HalfCheetah |
//! |---|---|---|---|
//! | Toeplitz | `m + n − 1` | 3 + 11 − 1 = 13 | 6 + 17 − 1 = 22 |
//! | matrix (no bias) | `m·n` | 3·11 = 33 | 6·17 = 102 |
//! | MLP (64, 64), biases | `(n+1)·64 + 65·64 + 65·m` | 768 + 4160 + 195 = 5123 | 1152 + 4160 + 390 = 5702 |
//! | MLP (128, 128), biases | `(n+1)·128 + 129·128 + 129·m` | 1536 + 16512 + 387 = 18435 | 2304 + 16512 + 774 = 19590 |
//!
//! The paper's counts are matched with biases in every MLP layer and **without** a bias in the
//! linear policy (its default here); they are tested exactly in `tests/table5.rs`.
//!
//! # Building from a spec, saving and loading
//!
//! A [`PolicySpec`] names a kind and its options as data (`{"kind": "mlp", "hidden": [64, 64]}`,
//! or `mlp:64,64` on the command line); [`build`] makes the controller for a task's sizes. A
//! [`SavedPolicy`] holds the spec, sizes, parameters and observation normalizer, and is saved
//! and loaded as JSON.
#![deny(missing_docs)]
#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod decision_table;
pub mod error;
pub mod linear;
pub mod mlp;
mod net;
pub mod pid;
pub mod quantized;
pub mod saved;
pub mod spec;
pub mod toeplitz;
mod util;

/// The most parameters a controller built here may have (2^30, 8 GiB of `f64`); larger sizes
/// are refused with an error instead of failing to allocate.
pub const MAX_PARAMS: usize = 1 << 30;

pub use decision_table::{DecisionTable, DecisionTableConfig, TableInput};
pub use error::{PolicyError, Result};
pub use linear::{Linear, LinearConfig};
pub use mlp::{Mlp, MlpConfig};
pub use pid::{Pid, PidChannel, PidConfig};
pub use quantized::{QuantizedMlp, QuantizedMlpConfig, quantize_symmetric};
pub use saved::{NormalizedPolicy, PolicyOrigin, SAVED_POLICY_FORMAT, SavedPolicy};
pub use spec::{KINDS, PolicySpec, build};
pub use toeplitz::{Toeplitz, ToeplitzConfig};
