//! Observation normalization: running mean and standard deviation.
//!
//! Workers each accumulate a [`RunningStat`] over the raw observations they see during an
//! iteration; after the iteration the engine merges them, in worker order, into the global
//! statistic (Chan et al.'s parallel update), and freezes a new [`ObsNormalizer`] for the next
//! iteration. Within an iteration the normalizer does not change.

use crate::error::{Error, Result, check_len};
use serde::{Deserialize, Serialize};

/// Running count, mean and sum of squared deviations (Welford / Chan).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningStat {
    /// Number of samples.
    pub count: u64,
    /// Running mean.
    pub mean: Vec<f64>,
    /// Sum of squared deviations from the mean.
    pub m2: Vec<f64>,
}

impl RunningStat {
    /// An empty statistic over `dim` coordinates.
    pub fn new(dim: usize) -> Self {
        RunningStat {
            count: 0,
            mean: vec![0.0; dim],
            m2: vec![0.0; dim],
        }
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Adds one sample (length `dim`, checked by the caller once per rollout).
    #[inline]
    pub fn push(&mut self, x: &[f64]) {
        self.count += 1;
        let n = self.count as f64;
        for ((m, s), &xi) in self.mean.iter_mut().zip(self.m2.iter_mut()).zip(x) {
            let d = xi - *m;
            *m += d / n;
            *s += d * (xi - *m);
        }
    }

    /// Checks a statistic loaded from elsewhere (a checkpoint, another process): `dim`
    /// coordinates in both vectors, a finite mean, finite non-negative squared deviations.
    ///
    /// # Errors
    /// The first length or value that does not fit.
    pub fn validate(&self, dim: usize) -> Result<()> {
        check_len("running statistic mean", dim, self.mean.len())?;
        check_len("running statistic m2", dim, self.m2.len())?;
        crate::error::check_finite("running statistic mean", &self.mean)?;
        if let Some(v) = self.m2.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(Error::invalid(
                "running statistic m2",
                v,
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }

    /// Merges `other` into `self` (Chan et al. 1979).
    ///
    /// # Errors
    /// A dimension mismatch (of either vector).
    pub fn merge(&mut self, other: &RunningStat) -> Result<()> {
        check_len("running statistic", self.dim(), other.dim())?;
        check_len("running statistic m2", self.dim(), self.m2.len())?;
        check_len("running statistic m2", self.dim(), other.m2.len())?;
        if other.count == 0 {
            return Ok(());
        }
        if self.count == 0 {
            *self = other.clone();
        } else {
            let na = self.count as f64;
            let nb = other.count as f64;
            let n = na + nb;
            for i in 0..self.mean.len() {
                let d = other.mean[i] - self.mean[i];
                self.mean[i] += d * nb / n;
                self.m2[i] += other.m2[i] + d * d * na * nb / n;
            }
            self.count += other.count;
        }
        // Finite observations can still overflow the sums (|x| ≳ 1e154 squared): reported here,
        // once per merge, instead of a normalizer that quietly falls back to std 1.
        crate::error::check_finite("observation statistics: mean", &self.mean)?;
        crate::error::check_finite(
            "observation statistics: m2 (sum of squared deviations)",
            &self.m2,
        )
    }

    /// Clears to empty, keeping the dimension.
    pub fn clear(&mut self) {
        self.count = 0;
        self.mean.iter_mut().for_each(|x| *x = 0.0);
        self.m2.iter_mut().for_each(|x| *x = 0.0);
    }
}

/// A frozen affine normalizer `clip((x − mean) / std, −clip, clip)`, saved with every policy.
///
/// A disabled normalizer is the identity (no clipping either): ARS V1 and the
/// "no observation normalization" ablation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsNormalizer {
    /// Whether normalization is applied at all.
    pub enabled: bool,
    /// Mean subtracted.
    pub mean: Vec<f64>,
    /// Standard deviation divided by (entries below `1e-8` are replaced by 1).
    pub std: Vec<f64>,
    /// Normalized values are clipped to `[-clip, clip]`.
    pub clip: f64,
}

impl ObsNormalizer {
    /// The identity normalizer of `dim` coordinates (mean 0, std 1), enabled or not.
    pub fn identity(dim: usize, enabled: bool, clip: f64) -> Self {
        ObsNormalizer {
            enabled,
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
            clip,
        }
    }

    /// Freezes the statistic into a normalizer. With no samples it is the identity.
    pub fn from_stat(stat: &RunningStat, enabled: bool, clip: f64) -> Self {
        let mut n = ObsNormalizer::identity(stat.dim(), enabled, clip);
        n.set_from_stat(stat);
        n
    }

    /// Freezes the statistic into this normalizer, in place: the same as
    /// [`ObsNormalizer::from_stat`] with this one's `enabled` and `clip`, without allocating
    /// when the dimension stays the same (once per training iteration).
    pub fn set_from_stat(&mut self, stat: &RunningStat) {
        self.set_from_stat_floored(stat, 0.0);
    }

    /// [`ObsNormalizer::set_from_stat`] with every std it would use (a constant
    /// coordinate's 1 included) raised to at least `min_std` (`ObsNormConfig::min_std`,
    /// checked finite and >= 0 with the config; 0: no floor).
    pub fn set_from_stat_floored(&mut self, stat: &RunningStat, min_std: f64) {
        let d = stat.dim();
        self.mean.clear();
        self.std.clear();
        if stat.count == 0 {
            self.mean.resize(d, 0.0);
            self.std.resize(d, 1.0);
            return;
        }
        self.mean.extend_from_slice(&stat.mean);
        let c = stat.count as f64;
        self.std.extend(stat.m2.iter().map(|m2| {
            let sd = (m2 / c).max(0.0).sqrt();
            let sd = if sd.is_finite() && sd >= 1e-8 {
                sd
            } else {
                1.0
            };
            sd.max(min_std)
        }));
    }

    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Normalizes `raw` into `out`.
    ///
    /// # Errors
    /// A length mismatch, or (when enabled) a clip that is not > 0 or std of the wrong length.
    #[inline]
    pub fn normalize(&self, raw: &[f64], out: &mut [f64]) -> Result<()> {
        check_len("observation", self.dim(), raw.len())?;
        check_len("normalized observation", self.dim(), out.len())?;
        if !self.enabled {
            out.copy_from_slice(raw);
            return Ok(());
        }
        check_len("normalizer std", self.dim(), self.std.len())?;
        // `clamp` panics on a NaN or negative bound; the fields are public.
        if self.clip.is_nan() || self.clip <= 0.0 {
            return Err(Error::invalid("normalizer.clip", self.clip, "must be > 0"));
        }
        for (((o, &x), &m), &s) in out.iter_mut().zip(raw).zip(&self.mean).zip(&self.std) {
            *o = ((x - m) / s).clamp(-self.clip, self.clip);
        }
        Ok(())
    }

    /// Checks the fields (used when loading a saved policy).
    ///
    /// # Errors
    /// Mismatched lengths, a non-positive or non-finite std or clip, a non-finite mean.
    pub fn validate(&self) -> Result<()> {
        check_len("normalizer std", self.mean.len(), self.std.len())?;
        crate::error::check_finite("normalizer mean", &self.mean)?;
        if let Some(s) = self.std.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(Error::invalid(
                "normalizer.std",
                s,
                "must be finite and > 0",
            ));
        }
        if self.clip.is_nan() || self.clip <= 0.0 {
            return Err(Error::invalid("normalizer.clip", self.clip, "must be > 0"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_equals_sequential() {
        let xs: Vec<[f64; 2]> = (0..50)
            .map(|i| [i as f64 * 0.3 - 2.0, (i * i) as f64 % 7.0])
            .collect();
        let mut all = RunningStat::new(2);
        xs.iter().for_each(|x| all.push(x));
        let mut a = RunningStat::new(2);
        let mut b = RunningStat::new(2);
        xs[..17].iter().for_each(|x| a.push(x));
        xs[17..].iter().for_each(|x| b.push(x));
        a.merge(&b).unwrap();
        assert_eq!(a.count, 50);
        for i in 0..2 {
            assert!((a.mean[i] - all.mean[i]).abs() < 1e-12);
            assert!((a.m2[i] - all.m2[i]).abs() < 1e-9);
        }
        let n = ObsNormalizer::from_stat(&a, true, 10.0);
        let mut out = [0.0; 2];
        n.normalize(&[1e9, -1e9], &mut out).unwrap();
        assert_eq!(out, [10.0, -10.0]);
    }

    /// `set_from_stat` gives what `from_stat` gives, in place: the trainer refreshes its
    /// normalizer so once per iteration, and it keeps its buffers (no allocation).
    #[test]
    fn set_from_stat_is_from_stat_in_place() {
        let mut stat = RunningStat::new(3);
        let mut n = ObsNormalizer::identity(3, true, 5.0);
        let (pm, ps) = (n.mean.as_ptr(), n.std.as_ptr());
        n.set_from_stat(&stat);
        assert_eq!(n, ObsNormalizer::from_stat(&stat, true, 5.0));
        for i in 0..30 {
            stat.push(&[i as f64, (i as f64 * 0.3).cos(), 1.0]);
            n.set_from_stat(&stat);
            assert_eq!(n, ObsNormalizer::from_stat(&stat, true, 5.0));
        }
        assert_eq!((n.mean.as_ptr(), n.std.as_ptr()), (pm, ps));
    }

    /// `min_std` raises the coordinates whose std is below it to it and leaves the others
    /// (and the mean) alone; 0 is `set_from_stat`.
    #[test]
    fn set_from_stat_floored_raises_small_stds_only() {
        let mut stat = RunningStat::new(3);
        for i in 0..20 {
            let t = i as f64;
            // std ≈ 0.0029, ≈ 5.77, 0 (constant: std 1).
            stat.push(&[1.2 + 0.001 * (t % 10.0), t, 3.0]);
        }
        let plain = ObsNormalizer::from_stat(&stat, true, 10.0);
        let mut n = ObsNormalizer::identity(3, true, 10.0);
        n.set_from_stat_floored(&stat, 0.0);
        assert_eq!(n, plain);
        n.set_from_stat_floored(&stat, 0.05);
        assert_eq!(n.mean, plain.mean);
        assert!(plain.std[0] < 0.01, "{}", plain.std[0]);
        assert_eq!(n.std, vec![0.05, plain.std[1], 1.0]);
        n.set_from_stat_floored(&stat, 2.0);
        assert_eq!(n.std, vec![2.0, plain.std[1], 2.0]);
        n.set_from_stat_floored(&stat, 0.05);
        // A deviation of 0.1 from the mean is 2 floored stds, not ~35 of its own.
        let mut out = [0.0; 3];
        n.normalize(&[plain.mean[0] + 0.1, plain.mean[1], 3.0], &mut out)
            .unwrap();
        assert!((out[0] - 2.0).abs() < 1e-12, "{}", out[0]);
        assert_eq!(out[1..], [0.0, 0.0]);
    }

    /// The normalizer against a two-pass mean and population standard deviation computed here,
    /// and its floor for a constant coordinate.
    #[test]
    fn normalizes_by_the_two_pass_mean_and_population_std() {
        let xs: Vec<[f64; 3]> = (0..40)
            .map(|i| [(i as f64 * 0.37).sin() * 3.0 + 5.0, i as f64, 2.5])
            .collect();
        let mut stat = RunningStat::new(3);
        xs.iter().for_each(|x| stat.push(x));
        let n = xs.len() as f64;
        let mean: Vec<f64> = (0..3)
            .map(|i| xs.iter().map(|x| x[i]).sum::<f64>() / n)
            .collect();
        let sd: Vec<f64> = (0..3)
            .map(|i| (xs.iter().map(|x| (x[i] - mean[i]).powi(2)).sum::<f64>() / n).sqrt())
            .collect();
        // Coordinate 1 is 0..39: mean 19.5, population variance (40² − 1) / 12.
        assert!((mean[1] - 19.5).abs() < 1e-12);
        assert!((sd[1] - (1599.0f64 / 12.0).sqrt()).abs() < 1e-12);
        let norm = ObsNormalizer::from_stat(&stat, true, 5.0);
        for i in 0..2 {
            assert!((norm.mean[i] - mean[i]).abs() < 1e-12, "mean[{i}]");
            assert!((norm.std[i] / sd[i] - 1.0).abs() < 1e-12, "std[{i}]");
        }
        // A constant coordinate keeps std 1 (no division by 0).
        assert_eq!(norm.std[2], 1.0);
        let raw = [6.0, 30.0, 2.5];
        let mut out = [0.0; 3];
        norm.normalize(&raw, &mut out).unwrap();
        for i in 0..2 {
            assert!(
                (out[i] - (raw[i] - mean[i]) / sd[i]).abs() < 1e-12,
                "out[{i}]"
            );
        }
        assert_eq!(out[2], 0.0);
        // Clipped at ±clip; disabled, the identity.
        norm.normalize(&[1e6, -1e6, 2.5], &mut out).unwrap();
        assert_eq!(out, [5.0, -5.0, 0.0]);
        let off = ObsNormalizer::from_stat(&stat, false, 5.0);
        off.normalize(&raw, &mut out).unwrap();
        assert_eq!(out, raw);
    }
}
