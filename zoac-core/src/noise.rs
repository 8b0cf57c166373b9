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
    /// `size` of 0 or above [`MAX_NOISE_TABLE`](crate::config::MAX_NOISE_TABLE) (2^31, as
    /// `TrainConfig::validate` allows).
    pub fn new(size: usize, seed: u64) -> Result<Self> {
        if size == 0 {
            return Err(Error::invalid("noise_table_size", size, "must be > 0"));
        }
        if size > crate::config::MAX_NOISE_TABLE {
            return Err(Error::invalid(
                "noise_table_size",
                size,
                "must be at most 2^31",
            ));
        }
        let mut rng = rng_for(seed, Stream::NoiseTable, 0, 0, 0);
        let data: Arc<[f32]> = (0..size)
            .map(|_| rng.sample::<f32, _>(StandardNormal))
            .collect();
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
        self.data
            .get(idx..idx.saturating_add(dim))
            .ok_or(Error::LengthMismatch {
                name: "noise slice",
                expected: idx.saturating_add(dim),
                got: self.data.len(),
            })
    }
}

/// Parameters per parallel chunk of [`NoiseTable::weighted_sum`].
const CHUNK: usize = 2048;

impl NoiseTable {
    // ANCHOR: weighted_sum
    /// `out = scale · Σ_j weight_j · sign_j · table[index_j ..][..d]`, `d = out.len()`: the
    /// zeroth-order gradient of Eq. 16 from (noise index, advantage) pairs.
    ///
    /// Summed over `j` in order for every coordinate, in parallel over chunks of coordinates, so
    /// the result is bit-identical whatever the thread count. Entries with weight 0 are skipped.
    ///
    /// # Errors
    /// Mismatched lengths of `index`, `sign`, `weight`, or an index whose slice runs past the end.
    pub fn weighted_sum(
        &self,
        index: &[usize],
        sign: &[f64],
        weight: &[f64],
        scale: f64,
        out: &mut [f64],
    ) -> Result<()> {
        use rayon::prelude::*;
        crate::error::check_len("noise signs", index.len(), sign.len())?;
        crate::error::check_len("noise weights", index.len(), weight.len())?;
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .try_for_each(|(c, g)| {
                let off = c * CHUNK;
                g.iter_mut().for_each(|x| *x = 0.0);
                for j in 0..index.len() {
                    let coef = weight[j] * sign[j];
                    if coef == 0.0 {
                        continue;
                    }
                    let start = index[j].checked_add(off).ok_or(Error::LengthMismatch {
                        name: "noise slice",
                        expected: usize::MAX,
                        got: self.data.len(),
                    })?;
                    let e = self.slice(start, g.len())?;
                    for (x, &v) in g.iter_mut().zip(e) {
                        *x += coef * f64::from(v);
                    }
                }
                g.iter_mut().for_each(|x| *x *= scale);
                Ok(())
            })
    }
    // ANCHOR_END: weighted_sum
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
        assert!(
            mean.abs() < 0.02 && (var - 1.0).abs() < 0.02,
            "mean {mean} var {var}"
        );
        assert!(NoiseTable::new(0, 1).is_err());
        assert!(a.check_dim(100_001).is_err());
        assert!(a.slice(99_999, 2).is_err());
        // The weighted sum against a plain loop.
        let mut g = vec![0.0; 5000];
        let (idx, sign, w) = ([3usize, 90_000, 17], [1.0, -1.0, 1.0], [0.5, 2.0, 0.0]);
        a.weighted_sum(&idx, &sign, &w, 0.1, &mut g).unwrap();
        for (i, gi) in g.iter().enumerate() {
            let e = |j: usize| f64::from(s[idx[j] + i]);
            let want = (0.5 * e(0) + -2.0 * e(1)) * 0.1;
            assert!((gi - want).abs() < 1e-12);
        }
        assert!(
            a.weighted_sum(&[99_000], &[1.0], &[1.0], 1.0, &mut g)
                .is_err()
        );
        let mut rng = rng_for(1, Stream::Perturbation, 0, 0, 0);
        for _ in 0..1000 {
            let i = a.sample_index(100_000, &mut rng);
            assert_eq!(i, 0);
        }
        // Otherwise every start 0..=len−dim is drawn, about evenly: 10 starts of a 5-long slice
        // in a 14-long table, 10 000 draws.
        let small = NoiseTable::new(14, 2).unwrap();
        let mut hits = [0usize; 10];
        for _ in 0..10_000 {
            let i = small.sample_index(5, &mut rng);
            assert!(i <= 9, "{i}");
            hits[i] += 1;
        }
        assert!(hits.iter().all(|&h| (850..1150).contains(&h)), "{hits:?}");
    }
}
