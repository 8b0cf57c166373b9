//! Serde helpers: ranges whose bounds may be infinite, written as numbers or `"inf"` / `"-inf"`
//! (JSON cannot hold infinities; TOML and JSON configs both read back what is written).

use serde::Deserialize;
use serde::de::{self, Deserializer};
use serde::ser::{SerializeTuple, Serializer};

#[derive(Deserialize)]
#[serde(untagged)]
enum Num {
    F(f64),
    S(String),
}

fn to_f64<E: de::Error>(n: Num) -> Result<f64, E> {
    match n {
        Num::F(v) => Ok(v),
        Num::S(s) => match s.trim().to_ascii_lowercase().as_str() {
            "inf" | "+inf" | "infinity" | "+infinity" => Ok(f64::INFINITY),
            "-inf" | "-infinity" => Ok(f64::NEG_INFINITY),
            other => other.parse::<f64>().map_err(|_| {
                E::custom(format!("expected a number or \"inf\"/\"-inf\", got {s:?}"))
            }),
        },
    }
}

/// `(f64, f64)` ranges with possibly infinite bounds.
pub(crate) mod range {
    use super::*;

    /// Serializes `(lo, hi)` as a 2-array, infinite bounds as strings.
    pub(crate) fn serialize<S: Serializer>(r: &(f64, f64), s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(2)?;
        for v in [r.0, r.1] {
            if v.is_finite() {
                t.serialize_element(&v)?;
            } else if v > 0.0 {
                t.serialize_element("inf")?;
            } else if v < 0.0 {
                t.serialize_element("-inf")?;
            } else {
                t.serialize_element("nan")?;
            }
        }
        t.end()
    }

    /// Reads a 2-array of numbers or `"inf"`/`"-inf"` strings.
    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<(f64, f64), D::Error> {
        let (a, b) = <(Num, Num)>::deserialize(d)?;
        Ok((to_f64(a)?, to_f64(b)?))
    }
}
