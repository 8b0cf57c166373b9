//! Seed derivation: every random stream is a named PRNG seeded from (seed, stream, indices).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The PRNG used throughout zoac.
pub type ZRng = Xoshiro256PlusPlus;

/// Named random streams, so that no two uses share a seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Drawing noise-table indices for a worker's perturbations.
    Perturbation = 1,
    /// Reset seeds for a worker's training episodes.
    TrainReset = 2,
    /// Reset seeds for evaluation episodes.
    EvalReset = 3,
    /// Minibatch shuffling in the critic.
    Critic = 4,
    /// Initialisation of the critic's weights.
    CriticInit = 5,
    /// The shared noise table.
    NoiseTable = 6,
    /// Extra action noise in training rollouts.
    ActionNoise = 7,
    /// Initialisation of policies.
    PolicyInit = 8,
    /// Robustness tests and other evaluation noise.
    EvalNoise = 9,
}

/// SplitMix64 finaliser: a bijective 64-bit mixer.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Derives a 64-bit seed from the run seed, a stream and up to three indices.
#[inline]
pub fn derive_seed(seed: u64, stream: Stream, a: u64, b: u64, c: u64) -> u64 {
    let mut h = mix64(seed ^ 0x5A0A_C000_0000_0000);
    for x in [stream as u64, a, b, c] {
        h = mix64(h ^ x);
    }
    h
}

/// A PRNG for (seed, stream, a, b, c).
#[inline]
pub fn rng_for(seed: u64, stream: Stream, a: u64, b: u64, c: u64) -> ZRng {
    ZRng::seed_from_u64(derive_seed(seed, stream, a, b, c))
}

/// The four state words of a [`ZRng`], so a task can put its RNG into an
/// [`EnvSnapshot`](crate::EnvSnapshot) and continue the same stream after a restore.
pub fn rng_words(rng: &ZRng) -> Option<[u64; 4]> {
    let value = serde_json::to_value(rng).ok()?;
    let words = value.get("s")?.as_array()?;
    let mut out = [0u64; 4];
    if words.len() != out.len() {
        return None;
    }
    for (o, w) in out.iter_mut().zip(words) {
        *o = w.as_u64()?;
    }
    Some(out)
}

/// The [`ZRng`] with the state words of [`rng_words`]; `None` unless there are exactly four
/// words and not all are zero (no valid state is all zero).
pub fn rng_from_words(words: &[u64]) -> Option<ZRng> {
    if words.len() != 4 || words.iter().all(|&w| w == 0) {
        return None;
    }
    serde_json::from_value(serde_json::json!({ "s": words })).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn rng_words_round_trip_continues_the_stream() {
        let mut a = rng_for(3, Stream::TrainReset, 1, 2, 3);
        a.next_u64();
        let mut b = rng_from_words(&rng_words(&a).unwrap()).unwrap();
        assert_eq!(a.next_u64(), b.next_u64());
        assert!(rng_from_words(&[0, 0, 0, 0]).is_none());
        assert!(rng_from_words(&[1, 2, 3]).is_none());
    }
}
