//! The shared noise table (Salimans et al. 2017, §A.2 of the ZOAC paper).
//!
//! One table of standard-normal `f32` values is made from the run seed before training; a
//! perturbation is a contiguous slice `ε = table[idx .. idx + d]`. Workers hand back the index,
//! never the vector, so the only data that travels is an integer and a scalar per segment.

use crate::error::{Error, Result};
use crate::seed::{Stream, ZRng, rng_for};
use rand::RngExt;
use rand_distr::StandardNormal;
use std::sync::Arc;

/// A shared, seeded table of N(0, 1) values. Cloning shares the storage.
#[derive(Clone, Debug)]
pub struct NoiseTable {
    data: Arc<[f32]>,
    seed: u64,
}

impl NoiseTable {
    /// Makes a table of `size` values from `seed` (stream [`Stream::NoiseTable`]).
    ///
    /// # Errors
    /// `size == 0`.
    pub fn new(size: usize, seed: u64) -> Result<Self> {
        if size == 0 {
            return Err(Error::invalid("noise_table_size", size, "must be > 0"));
        }
        let mut rng = rng_for(seed, Stream::NoiseTable, 0, 0, 0);
        let data: Arc<[f32]> = (0..size).map(|_| rng.sample::<f32, _>(StandardNormal)).collect();
        Ok(NoiseTable { data, seed })
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether the table is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The seed it was made from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Checks that a `dim`-long slice fits.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] on `noise_table_size` when the table is shorter than `dim`.
    pub fn check_dim(&self, dim: usize) -> Result<()> {
        if dim == 0 || dim > self.data.len() {
            return Err(Error::invalid(
                "noise_table_size",
                self.data.len(),
                "must be at least the number of policy parameters (and the policy must have some)",
            ));
        }
        Ok(())
    }

    /// Draws a start index for a `dim`-long slice, uniformly over the valid range.
    #[inline]
    pub fn sample_index(&self, dim: usize, rng: &mut ZRng) -> usize {
        let hi = self.data.len().saturating_sub(dim);
        rng.random_range(0..=hi)
    }

    /// The slice `table[idx .. idx + dim]`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] when it runs past the end.
    #[inline]
    pub fn slice(&self, idx: usize, dim: usize) -> Result<&[f32]> {
        self.data.get(idx..idx.saturating_add(dim)).ok_or(Error::LengthMismatch {
            name: "noise slice",
            expected: idx.saturating_add(dim),
            got: self.data.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_seeded_and_standard_normal() {
        let a = NoiseTable::new(100_000, 7).unwrap();
        let b = NoiseTable::new(100_000, 7).unwrap();
        let c = NoiseTable::new(100_000, 8).unwrap();
        assert_eq!(a.slice(0, 100_000).unwrap(), b.slice(0, 100_000).unwrap());
        assert_ne!(a.slice(0, 10).unwrap(), c.slice(0, 10).unwrap());
        let s = a.slice(0, 100_000).unwrap();
        let mean = s.iter().map(|&x| x as f64).sum::<f64>() / s.len() as f64;
        let var = s.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / s.len() as f64;
        assert!(mean.abs() < 0.02 && (var - 1.0).abs() < 0.02, "mean {mean} var {var}");
        assert!(NoiseTable::new(0, 1).is_err());
        assert!(a.check_dim(100_001).is_err());
        assert!(a.slice(99_999, 2).is_err());
        let mut rng = rng_for(1, Stream::Perturbation, 0, 0, 0);
        for _ in 0..1000 {
            let i = a.sample_index(100_000, &mut rng);
            assert_eq!(i, 0);
        }
    }
}
