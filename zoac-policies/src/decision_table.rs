//! [`DecisionTable`]: observation entries cut by thresholds into cells, one action per cell.

use crate::error::{PolicyError, Result};
use crate::util::{check_act, check_bounds, check_dim, copy_params_out};
use serde::{Deserialize, Serialize};
use zoac_core::{BoxSpace, Parameterized, Policy};

/// Largest number of cells a table may have (cells × actions parameters are allocated).
pub const MAX_CELLS: usize = 1 << 20;

/// One observation entry of a [`DecisionTable`] and the thresholds that cut it into bins.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableInput {
    /// The observation index.
    pub obs: usize,
    /// Thresholds (any order; used sorted). `k` thresholds make `k + 1` bins.
    pub thresholds: Vec<f64>,
}

/// Options of a [`DecisionTable`].
///
/// | name | default | purpose | range |
/// |---|---|---|---|
/// | `inputs` | `[]` | the observation entries and their thresholds; empty: the first `min(2, obs_dim)` entries, each cut at −0.5 and 0.5 (9 cells for two inputs; normalized units) | at most [`MAX_CELLS`] cells in all; finite thresholds |
/// | `learn_thresholds` | `false` | the thresholds are parameters too (after the cell actions) | |
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecisionTableConfig {
    /// The inputs (or none for the default).
    pub inputs: Vec<TableInput>,
    /// Whether the thresholds are trained.
    pub learn_thresholds: bool,
}

/// A decision table: each chosen observation entry `s[i_k]` falls into a bin by its thresholds
/// (bin `b` = how many thresholds are `≤ s[i_k]`, so a value equal to a threshold goes to the
/// upper bin, and NaN to bin 0); the bins select a cell, row-major with the **last** input
/// varying fastest (`cell = Σ_k b_k · Π_{l>k} (n_l + 1)`); the action is that cell's action
/// vector, clamped to the action bounds.
///
/// **Parameters**: the cell actions, cell after cell (`cells · act_dim`, zero at construction),
/// then, when `learn_thresholds`, every input's thresholds in input order.
///
/// **Threshold semantics**: as the [`Parameterized`] contract asks, `params` returns the
/// thresholds exactly as set; they are sorted (per input) when acting (done once in
/// `set_params`), so any finite vector is a valid table.
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionTable {
    obs_dim: usize,
    act_dim: usize,
    learn_thresholds: bool,
    /// Observation index per input.
    obs_index: Vec<usize>,
    /// Threshold ranges of input `k`: `thr_off[k]..thr_off[k + 1]`.
    thr_off: Vec<usize>,
    /// Cell stride per input.
    stride: Vec<usize>,
    /// Cell actions, then (when learned) the raw thresholds.
    theta: Vec<f64>,
    /// Raw thresholds when they are not learned.
    fixed_thresholds: Vec<f64>,
    /// The thresholds used: per input, sorted.
    sorted: Vec<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
}

impl DecisionTable {
    /// A table with all cell actions zero (clamped to the bounds when acting).
    ///
    /// # Errors
    /// A zero dimension, an observation index out of range, a non-finite threshold, more than
    /// [`MAX_CELLS`] cells, bad bounds.
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        bounds: &BoxSpace,
        config: &DecisionTableConfig,
    ) -> Result<Self> {
        check_dim("obs_dim", obs_dim)?;
        check_dim("act_dim", act_dim)?;
        check_bounds(bounds, act_dim, false)?;
        let inputs = Self::inputs_for(obs_dim, config);
        let cells = Self::cells_of(obs_dim, &inputs)?;
        let mut obs_index = Vec::with_capacity(inputs.len());
        let mut thr_off = vec![0];
        let mut raw = Vec::new();
        for input in &inputs {
            obs_index.push(input.obs);
            raw.extend_from_slice(&input.thresholds);
            thr_off.push(raw.len());
        }
        // Strides, last input fastest.
        let mut stride = vec![1; inputs.len()];
        let mut acc = 1;
        for (s, input) in stride.iter_mut().zip(&inputs).rev() {
            *s = acc;
            acc *= input.thresholds.len() + 1;
        }
        let mut theta = vec![0.0; crate::util::checked_count("act_dim", cells, act_dim, 0)?];
        if config.learn_thresholds {
            theta.extend_from_slice(&raw);
        }
        let mut t = DecisionTable {
            obs_dim,
            act_dim,
            learn_thresholds: config.learn_thresholds,
            obs_index,
            thr_off,
            stride,
            theta,
            fixed_thresholds: raw.clone(),
            sorted: raw,
            low: bounds.low.clone(),
            high: bounds.high.clone(),
        };
        t.resort();
        Ok(t)
    }

    /// The inputs used for `config` (the default ones when it lists none).
    fn inputs_for(obs_dim: usize, config: &DecisionTableConfig) -> Vec<TableInput> {
        if config.inputs.is_empty() {
            (0..obs_dim.min(2))
                .map(|obs| TableInput {
                    obs,
                    thresholds: vec![-0.5, 0.5],
                })
                .collect()
        } else {
            config.inputs.clone()
        }
    }

    /// Validates the inputs and counts the cells.
    fn cells_of(obs_dim: usize, inputs: &[TableInput]) -> Result<usize> {
        let mut cells: usize = 1;
        for input in inputs {
            if input.obs >= obs_dim {
                return Err(PolicyError::invalid(
                    "inputs.obs",
                    input.obs,
                    "observation index out of range",
                ));
            }
            if let Some(t) = input.thresholds.iter().find(|t| !t.is_finite()) {
                return Err(PolicyError::invalid(
                    "inputs.thresholds",
                    t,
                    "must be finite",
                ));
            }
            let more = input.thresholds.len() + 1;
            cells = cells
                .checked_mul(more)
                .filter(|&c| c <= MAX_CELLS)
                .ok_or_else(|| {
                    PolicyError::invalid(
                        "cells",
                        format!("at least {}", cells.saturating_mul(more)),
                        "too many cells (the product of thresholds + 1 over the inputs, max 2^20)",
                    )
                })?;
        }
        Ok(cells)
    }

    /// Number of parameters for these sizes.
    ///
    /// # Errors
    /// As [`DecisionTable::new`] for the inputs.
    pub fn count(obs_dim: usize, act_dim: usize, config: &DecisionTableConfig) -> Result<usize> {
        let inputs = Self::inputs_for(obs_dim, config);
        let cells = Self::cells_of(obs_dim, &inputs)?;
        let thr: usize = inputs.iter().map(|i| i.thresholds.len()).sum();
        Ok(cells
            .saturating_mul(act_dim)
            .saturating_add(if config.learn_thresholds { thr } else { 0 }))
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.theta.len().saturating_sub(self.threshold_len()) / self.act_dim.max(1)
    }

    fn threshold_len(&self) -> usize {
        if self.learn_thresholds {
            self.fixed_thresholds.len()
        } else {
            0
        }
    }

    /// The cell `obs` falls into.
    ///
    /// # Errors
    /// `obs` not of the table's observation size.
    pub fn cell_of(&self, obs: &[f64]) -> zoac_core::Result<usize> {
        zoac_core::error::check_len("observation", self.obs_dim, obs.len())?;
        let mut cell = 0;
        for (k, (&i, &stride)) in self.obs_index.iter().zip(&self.stride).enumerate() {
            let x = obs.get(i).copied().unwrap_or(f64::NAN);
            let (a, b) = (
                self.thr_off.get(k).copied().unwrap_or(0),
                self.thr_off.get(k + 1).copied().unwrap_or(0),
            );
            let thr = self.sorted.get(a..b).unwrap_or(&[]);
            cell += stride * thr.partition_point(|&t| t <= x);
        }
        Ok(cell)
    }

    /// The thresholds in use, per input sorted, all inputs concatenated.
    pub fn sorted_thresholds(&self) -> &[f64] {
        &self.sorted
    }

    /// Sorts each input's thresholds into `sorted` (no allocation).
    fn resort(&mut self) {
        let start = self.theta.len().saturating_sub(self.threshold_len());
        let raw = if self.learn_thresholds {
            self.theta.get(start..).unwrap_or(&[])
        } else {
            &self.fixed_thresholds
        };
        if raw.len() == self.sorted.len() {
            self.sorted.copy_from_slice(raw);
        }
        for w in self.thr_off.windows(2) {
            if let (Some(&a), Some(&b)) = (w.first(), w.get(1))
                && let Some(seg) = self.sorted.get_mut(a..b)
            {
                seg.sort_unstable_by(f64::total_cmp);
            }
        }
    }
}

impl Parameterized for DecisionTable {
    fn num_params(&self) -> usize {
        self.theta.len()
    }
    fn params_into(&self, out: &mut [f64]) -> zoac_core::Result<()> {
        copy_params_out(&self.theta, out)
    }
    fn set_params(&mut self, params: &[f64]) -> zoac_core::Result<()> {
        crate::util::copy_params_in(&mut self.theta, params)?;
        self.resort();
        Ok(())
    }
}

impl Policy for DecisionTable {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.act_dim
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> zoac_core::Result<()> {
        check_act(self.obs_dim, self.act_dim, obs, action)?;
        let c = self.cell_of(obs)?;
        let m = self.act_dim;
        let cell = self.theta.get(c * m..c * m + m).unwrap_or(&[]);
        for (((a, &v), &lo), &hi) in action.iter_mut().zip(cell).zip(&self.low).zip(&self.high) {
            *a = v.clamp(lo, hi);
        }
        Ok(())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(learn: bool) -> DecisionTable {
        let cfg = DecisionTableConfig {
            inputs: vec![
                TableInput {
                    obs: 2,
                    thresholds: vec![0.0],
                },
                TableInput {
                    obs: 0,
                    thresholds: vec![1.0, -1.0],
                },
            ],
            learn_thresholds: learn,
        };
        DecisionTable::new(3, 1, &BoxSpace::uniform(1, -20.0, 20.0), &cfg).unwrap()
    }

    #[test]
    fn cell_lookup() {
        let mut t = table(false);
        assert_eq!(t.cells(), 6);
        assert_eq!(t.num_params(), 6);
        // Cell = 3 · bin(s[2]) + bin(s[0]); bins of s[0] by sorted thresholds [-1, 1].
        t.set_params(&[10.0, 11.0, 12.0, 13.0, 14.0, 15.0]).unwrap();
        let mut a = [0.0];
        for (obs, cell) in [
            ([-2.0, 9.0, -0.5], 0),
            ([-1.0, 9.0, -0.5], 1), // equal to a threshold: upper bin
            ([0.5, 9.0, -0.5], 1),
            ([1.5, 9.0, -0.5], 2),
            ([-2.0, 9.0, 0.0], 3),
            ([0.0, 9.0, 3.0], 4),
            ([7.0, 9.0, 3.0], 5),
            ([f64::NAN, 9.0, 3.0], 3),
        ] {
            assert_eq!(t.cell_of(&obs).unwrap(), cell, "{obs:?}");
            t.act(&obs, &mut a).unwrap();
            assert_eq!(a[0], (10 + cell) as f64);
        }
        // A short observation is an error, not bin 0.
        assert!(t.cell_of(&[0.5, 9.0]).is_err());
        // Clamped to the bounds.
        t.set_params(&[99.0, 0.0, 0.0, 0.0, 0.0, -99.0]).unwrap();
        t.act(&[-2.0, 0.0, -1.0], &mut a).unwrap();
        assert_eq!(a, [20.0]);
        t.act(&[2.0, 0.0, 1.0], &mut a).unwrap();
        assert_eq!(a, [-20.0]);
    }

    #[test]
    fn learned_thresholds_are_kept_as_set_and_sorted_for_acting() {
        let mut t = table(true);
        assert_eq!(t.num_params(), 6 + 3);
        let p = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 0.5, 2.0, -3.0];
        t.set_params(&p).unwrap();
        assert_eq!(t.params(), p.to_vec());
        assert_eq!(t.sorted_thresholds(), &[0.5, -3.0, 2.0]);
        let mut a = [0.0];
        // s[2] = 0.7 ≥ 0.5: bin 1; s[0] = 0: between -3 and 2: bin 1. Cell 4.
        t.act(&[0.0, 0.0, 0.7], &mut a).unwrap();
        assert_eq!(a, [4.0]);
    }

    #[test]
    fn default_inputs_and_limits() {
        let cfg = DecisionTableConfig::default();
        let t = DecisionTable::new(11, 3, &BoxSpace::uniform(3, -1.0, 1.0), &cfg).unwrap();
        assert_eq!(t.cells(), 9);
        assert_eq!(t.num_params(), 27);
        assert_eq!(DecisionTable::count(11, 3, &cfg).unwrap(), 27);
        let huge = DecisionTableConfig {
            inputs: (0..30)
                .map(|_| TableInput {
                    obs: 0,
                    thresholds: vec![0.0],
                })
                .collect(),
            learn_thresholds: false,
        };
        assert!(DecisionTable::new(1, 1, &BoxSpace::uniform(1, -1.0, 1.0), &huge).is_err());
        let bad = DecisionTableConfig {
            inputs: vec![TableInput {
                obs: 5,
                thresholds: vec![],
            }],
            learn_thresholds: false,
        };
        assert!(DecisionTable::new(3, 1, &BoxSpace::uniform(1, -1.0, 1.0), &bad).is_err());
    }
}
