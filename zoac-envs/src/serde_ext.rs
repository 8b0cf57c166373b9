//! Serde helpers: ranges whose bounds may be infinite, written as numbers or `"inf"` / `"-inf"`
//! (JSON cannot hold infinities; TOML and JSON configs both read back what is written).

use serde::Deserialize;
use serde::de::Deserializer;
use serde::ser::{SerializeTuple, Serializer};
use zoac_core::env::ExtendedF64;

/// `(f64, f64)` ranges with possibly infinite bounds.
pub(crate) mod range {
    use super::*;

    /// Serializes `(lo, hi)` as a 2-array, infinite bounds as strings.
    pub(crate) fn serialize<S: Serializer>(r: &(f64, f64), s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(2)?;
        for v in [r.0, r.1] {
            t.serialize_element(&ExtendedF64(v))?;
        }
        t.end()
    }

    /// Reads a 2-array of numbers or `"inf"`/`"-inf"` strings.
    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
        let (a, b) = <(ExtendedF64, ExtendedF64)>::deserialize(d)?;
        Ok((a.0, b.0))
    }
}
