//! First-order optimizers: Adam (Kingma & Ba 2015) over a flat parameter vector.
//!
//! The ZOAC actor is updated with Adam on its zeroth-order gradient estimate and the critic
//! with Adam on its back-propagated gradient; both use [`Adam`]. The update is the
//! bias-corrected form of the paper (Algorithm 1), written as PyTorch's `torch.optim.Adam`
//! computes it:
//!
//! ```text
//! m ← β₁ m + (1 − β₁) g
//! v ← β₂ v + (1 − β₂) g²
//! θ ← θ − lr · m̂ / (√v̂ + ε),   m̂ = m / (1 − β₁ᵗ),  v̂ = v / (1 − β₂ᵗ)
//! ```

use crate::error::{Error, Result, check_len};
use num_traits::Float;
use serde::{Deserialize, Serialize};

/// Adam's hyper-parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Learning rate (step size) `lr > 0`.
    pub lr: f64,
    /// Decay rate of the first-moment estimate, `0 ≤ β₁ < 1`.
    pub beta1: f64,
    /// Decay rate of the second-moment estimate, `0 ≤ β₂ < 1`.
    pub beta2: f64,
    /// Term added to the denominator for numerical stability, `ε > 0`.
    pub eps: f64,
}

impl Default for AdamConfig {
    /// The paper's defaults: `lr = 1e-3`, `β₁ = 0.9`, `β₂ = 0.999`, `ε = 1e-8`.
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// `"{prefix}.{leaf}"` as a `&'static str`: a table for the prefixes zoac uses, and a
/// leaked string (only on this error path) for any other prefix.
fn field_name(prefix: &'static str, leaf: &'static str) -> &'static str {
    macro_rules! table {
        ($($p:literal),*) => {
            match (prefix, leaf) {
                $(
                    ($p, "lr") => concat!($p, ".lr"),
                    ($p, "beta1") => concat!($p, ".beta1"),
                    ($p, "beta2") => concat!($p, ".beta2"),
                    ($p, "eps") => concat!($p, ".eps"),
                )*
                _ => Box::leak(format!("{prefix}.{leaf}").into_boxed_str()),
            }
        };
    }
    table!("adam", "actor.adam", "critic.adam")
}

impl AdamConfig {
    /// The defaults with learning rate `lr`.
    pub fn with_lr(lr: f64) -> Self {
        AdamConfig {
            lr,
            ..AdamConfig::default()
        }
    }

    /// Checks `lr > 0` finite, `0 ≤ β₁, β₂ < 1` and `ε > 0` finite.
    ///
    /// `field` prefixes the error's field name, e.g. `"actor.adam"` → `"actor.adam.lr"`.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first bad field and its value.
    pub fn validate(&self, field: &'static str) -> Result<()> {
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(Error::invalid(
                field_name(field, "lr"),
                self.lr,
                "must be finite and > 0",
            ));
        }
        if !(0.0..1.0).contains(&self.beta1) {
            return Err(Error::invalid(
                field_name(field, "beta1"),
                self.beta1,
                "must be in [0, 1)",
            ));
        }
        if !(0.0..1.0).contains(&self.beta2) {
            return Err(Error::invalid(
                field_name(field, "beta2"),
                self.beta2,
                "must be in [0, 1)",
            ));
        }
        if !(self.eps > 0.0 && self.eps.is_finite()) {
            return Err(Error::invalid(
                field_name(field, "eps"),
                self.eps,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// The Adam optimizer's state for a parameter vector of fixed length.
///
/// Serializes its configuration, both moment estimates and the step count, so a resumed run
/// continues exactly; deserialization re-validates the configuration and the lengths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "AdamState<T>",
    bound(serialize = "T: Serialize", deserialize = "T: Deserialize<'de>")
)]
pub struct Adam<T> {
    config: AdamConfig,
    m: Vec<T>,
    v: Vec<T>,
    t: u64,
}

/// The serialized form of [`Adam`], checked on the way in.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AdamState<T> {
    config: AdamConfig,
    m: Vec<T>,
    v: Vec<T>,
    t: u64,
}

impl<T> TryFrom<AdamState<T>> for Adam<T> {
    type Error = Error;

    fn try_from(s: AdamState<T>) -> Result<Self> {
        s.config.validate("adam")?;
        check_len("adam.v", s.m.len(), s.v.len())?;
        Ok(Adam {
            config: s.config,
            m: s.m,
            v: s.v,
            t: s.t,
        })
    }
}

/// `x` as `T`; `NaN` if it is not representable (never the case for `f32` / `f64`).
#[inline]
fn cast<T: Float>(x: f64) -> T {
    T::from(x).unwrap_or_else(T::nan)
}

impl<T: Float> Adam<T> {
    /// A fresh optimizer (zero moments, no steps taken) for `dim` parameters.
    ///
    /// # Errors
    /// An invalid `config` (fields named `adam.*`).
    pub fn new(dim: usize, config: AdamConfig) -> Result<Self> {
        config.validate("adam")?;
        Ok(Adam {
            config,
            m: vec![T::zero(); dim],
            v: vec![T::zero(); dim],
            t: 0,
        })
    }

    /// Number of parameters this optimizer was built for.
    pub fn dim(&self) -> usize {
        self.m.len()
    }

    /// The hyper-parameters.
    pub fn config(&self) -> &AdamConfig {
        &self.config
    }

    /// Number of steps taken so far (`t` in the paper).
    pub fn steps_taken(&self) -> u64 {
        self.t
    }

    /// One gradient **descent** step: `params -= lr · m̂ / (√v̂ + ε)` (bias-corrected).
    ///
    /// Does not allocate. To ascend (e.g. on a return estimate), pass the negated gradient.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `params` or `grad` does not have length [`dim`](Self::dim);
    /// [`Error::NonFinite`] with `what = "gradient"` if any gradient entry is NaN or infinite.
    /// On error neither the parameters nor the optimizer state change.
    pub fn step(&mut self, params: &mut [T], grad: &[T]) -> Result<()> {
        let k = self.begin_step(params, grad)?;
        k.apply(params, grad, &mut self.m, &mut self.v);
        Ok(())
    }

    /// [`step`](Self::step) with the element-wise update split into blocks of `block`
    /// parameters run on the current rayon pool. Every element gets the same arithmetic, so
    /// the result is bit-identical to `step` whatever the block size or thread count.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn step_par(&mut self, params: &mut [T], grad: &[T], block: usize) -> Result<()>
    where
        T: Send + Sync,
    {
        use rayon::prelude::*;
        let block = block.max(1);
        if block >= params.len() {
            return self.step(params, grad);
        }
        if let Some(index) = crate::error::first_non_finite(grad, block) {
            return Err(non_finite_grad(grad, index));
        }
        let k = self.begin_step_unchecked(params, grad)?;
        params
            .par_chunks_mut(block)
            .zip(grad.par_chunks(block))
            .zip(self.m.par_chunks_mut(block))
            .zip(self.v.par_chunks_mut(block))
            .for_each(|(((p, g), m), v)| k.apply(p, g, m, v));
        Ok(())
    }

    /// For an update applied outside (the `f32` critic's fused SIMD pass): checks the lengths
    /// (not the gradient), counts the step and returns its constants and the moments `(m, v)`.
    pub(crate) fn begin_external(
        &mut self,
        params: &[T],
        grad: &[T],
    ) -> Result<(AdamKernel<T>, &mut [T], &mut [T])> {
        let k = self.begin_step_unchecked(params, grad)?;
        Ok((k, &mut self.m, &mut self.v))
    }

    /// Checks the lengths and the gradient, counts the step and returns its constants.
    fn begin_step(&mut self, params: &[T], grad: &[T]) -> Result<AdamKernel<T>> {
        check_len("params", self.m.len(), params.len())?;
        check_len("gradient", self.m.len(), grad.len())?;
        check_finite_grad(grad)?;
        self.begin_step_unchecked(params, grad)
    }

    /// As `begin_step` with the gradient already checked for non-finite entries.
    fn begin_step_unchecked(&mut self, params: &[T], grad: &[T]) -> Result<AdamKernel<T>> {
        check_len("params", self.m.len(), params.len())?;
        check_len("gradient", self.m.len(), grad.len())?;
        self.t = self.t.saturating_add(1);
        let c = &self.config;
        // Bias corrections in f64, then the per-step constants in T.
        let t = self.t as f64;
        let bc1 = 1.0 - c.beta1.powf(t);
        let bc2 = 1.0 - c.beta2.powf(t);
        Ok(AdamKernel {
            step_size: cast(c.lr / bc1),
            inv_sqrt_bc2: cast(1.0 / bc2.sqrt()),
            b1: cast(c.beta1),
            b2: cast(c.beta2),
            one_m_b1: cast(1.0 - c.beta1),
            one_m_b2: cast(1.0 - c.beta2),
            eps: cast(c.eps),
        })
    }
}

/// [`Error::NonFinite`] naming the first non-finite entry of `grad`.
fn check_finite_grad<T: Float>(grad: &[T]) -> Result<()> {
    if crate::error::all_finite(grad) {
        return Ok(());
    }
    match grad.iter().position(|g| !g.is_finite()) {
        Some(index) => Err(non_finite_grad(grad, index)),
        None => Ok(()),
    }
}

/// The error for the non-finite gradient entry at `index`.
pub(crate) fn non_finite_grad<T: Float>(grad: &[T], index: usize) -> Error {
    Error::NonFinite {
        what: "gradient",
        index,
        value: grad.get(index).and_then(|g| g.to_f64()).unwrap_or(f64::NAN),
    }
}

/// The constants of one Adam step, applied element-wise.
#[derive(Clone, Copy)]
pub(crate) struct AdamKernel<T> {
    pub(crate) step_size: T,
    pub(crate) inv_sqrt_bc2: T,
    pub(crate) b1: T,
    pub(crate) b2: T,
    pub(crate) one_m_b1: T,
    pub(crate) one_m_b2: T,
    pub(crate) eps: T,
}

impl<T: Float> AdamKernel<T> {
    #[inline]
    fn apply(&self, params: &mut [T], grad: &[T], m: &mut [T], v: &mut [T]) {
        let k = *self;
        for (((p, &g), m), v) in params.iter_mut().zip(grad).zip(m).zip(v) {
            *m = k.b1 * *m + k.one_m_b1 * g;
            *v = k.b2 * *v + k.one_m_b2 * g * g;
            *p = *p - k.step_size * *m / (v.sqrt() * k.inv_sqrt_bc2 + k.eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two steps on one parameter, worked by hand:
    ///
    /// lr = 0.1, β₁ = 0.9, β₂ = 0.999, ε = 1e-8, θ₀ = 1, g₁ = 0.5, g₂ = −0.25.
    ///
    /// Step 1: m = 0.05, v = 0.00025; m̂ = 0.05 / 0.1 = 0.5, v̂ = 0.00025 / 0.001 = 0.25,
    /// √v̂ = 0.5, so θ₁ = 1 − 0.1 · 0.5 / (0.5 + 1e-8) = 1 − 0.1 / (1 + 2e-8).
    ///
    /// Step 2: m = 0.9 · 0.05 − 0.1 · 0.25 = 0.02; v = 0.999 · 0.00025 + 0.001 · 0.0625
    /// = 0.00031225; 1 − β₁² = 0.19, 1 − β₂² = 0.001999; m̂ = 0.02 / 0.19, v̂ = 0.00031225 /
    /// 0.001999, θ₂ = θ₁ − 0.1 · m̂ / (√v̂ + 1e-8).
    #[test]
    fn two_steps_match_hand_computation() {
        let cfg = AdamConfig {
            lr: 0.1,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        };
        let mut adam = Adam::<f64>::new(1, cfg).unwrap();
        let mut p = [1.0_f64];
        adam.step(&mut p, &[0.5]).unwrap();
        let theta1 = 1.0 - 0.1 / (1.0 + 2e-8);
        assert!(
            (p[0] - theta1).abs() < 1e-14,
            "step 1: {} vs {theta1}",
            p[0]
        );
        // 0.9 + 2e-9 to first order in ε: the step is just under lr.
        assert!((p[0] - 0.900_000_002).abs() < 1e-15);
        adam.step(&mut p, &[-0.25]).unwrap();
        let m_hat = 0.02 / 0.19;
        let v_hat = 0.000_312_25 / 0.001_999;
        let theta2 = theta1 - 0.1 * m_hat / (v_hat.sqrt() + 1e-8);
        assert!(
            (p[0] - theta2).abs() < 1e-13,
            "step 2: {} vs {theta2}",
            p[0]
        );
        // m̂ ≈ 0.1052632, √v̂ ≈ 0.3952254: the second step moves θ down by ≈ 0.0266335.
        assert!(
            (p[0] - (0.900_000_002 - 0.026_633_5)).abs() < 1e-6,
            "{}",
            p[0]
        );
        assert_eq!(adam.steps_taken(), 2);
    }

    #[test]
    fn f32_matches_f64_and_descends() {
        let cfg = AdamConfig::with_lr(0.01);
        let mut a64 = Adam::<f64>::new(3, cfg).unwrap();
        let mut a32 = Adam::<f32>::new(3, cfg).unwrap();
        let mut p64 = [0.5_f64, -1.0, 2.0];
        let mut p32 = [0.5_f32, -1.0, 2.0];
        // Minimize ½‖p‖²: the gradient is p itself.
        for _ in 0..200 {
            let g64 = p64;
            let g32 = p32;
            a64.step(&mut p64, &g64).unwrap();
            a32.step(&mut p32, &g32).unwrap();
        }
        for (x, y) in p64.iter().zip(&p32) {
            assert!((x - f64::from(*y)).abs() < 1e-4, "{x} vs {y}");
        }
        assert!(p64.iter().map(|x| x * x).sum::<f64>() < 0.5 * (0.25 + 1.0 + 4.0));
    }

    #[test]
    fn errors_leave_state_unchanged() {
        let mut adam = Adam::<f64>::new(2, AdamConfig::default()).unwrap();
        let mut p = [1.0, 2.0];
        let before = adam.clone();
        assert!(matches!(
            adam.step(&mut p, &[1.0]),
            Err(Error::LengthMismatch {
                name: "gradient",
                expected: 2,
                got: 1
            })
        ));
        assert!(matches!(
            adam.step(&mut [0.0; 3], &[1.0, 1.0]),
            Err(Error::LengthMismatch {
                name: "params",
                expected: 2,
                got: 3
            })
        ));
        match adam.step(&mut p, &[1.0, f64::NAN]) {
            Err(Error::NonFinite {
                what: "gradient",
                index: 1,
                value,
            }) => assert!(value.is_nan()),
            other => panic!("expected NonFinite gradient, got {other:?}"),
        }
        assert_eq!(adam, before);
        assert_eq!(p, [1.0, 2.0]);
    }

    #[test]
    fn step_par_equals_step_and_checks_the_same() {
        let grad = |k: usize| -> Vec<f32> {
            (0..103)
                .map(|i| ((i * 7 + k * 3) % 11) as f32 * 0.1 - 0.5)
                .collect()
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let mut a = Adam::<f32>::new(103, AdamConfig::with_lr(0.01)).unwrap();
        let mut b = a.clone();
        let (mut pa, mut pb) = (vec![0.5f32; 103], vec![0.5f32; 103]);
        for k in 0..5 {
            a.step(&mut pa, &grad(k)).unwrap();
            pool.install(|| b.step_par(&mut pb, &grad(k), 7)).unwrap();
        }
        assert_eq!(a, b);
        assert_eq!(pa, pb);
        // A non-finite entry in a later block: the same error, nothing changed.
        let mut bad = grad(0);
        bad[50] = f32::INFINITY;
        bad[90] = f32::NAN;
        let before = b.clone();
        match pool.install(|| b.step_par(&mut pb, &bad, 7)) {
            Err(Error::NonFinite {
                what: "gradient",
                index: 50,
                ..
            }) => {}
            other => panic!("expected NonFinite gradient at 50, got {other:?}"),
        }
        assert_eq!(b, before);
        assert_eq!(pa, pb);
        assert!(matches!(
            b.step_par(&mut pb, &[1.0; 5], 2),
            Err(Error::LengthMismatch { .. })
        ));
        assert_eq!(b, before);
    }

    #[test]
    fn validate_names_the_field() {
        let bad = [
            (
                AdamConfig {
                    lr: 0.0,
                    ..AdamConfig::default()
                },
                "actor.adam.lr",
            ),
            (
                AdamConfig {
                    lr: f64::NAN,
                    ..AdamConfig::default()
                },
                "actor.adam.lr",
            ),
            (
                AdamConfig {
                    beta1: 1.0,
                    ..AdamConfig::default()
                },
                "actor.adam.beta1",
            ),
            (
                AdamConfig {
                    beta2: -0.1,
                    ..AdamConfig::default()
                },
                "actor.adam.beta2",
            ),
            (
                AdamConfig {
                    eps: 0.0,
                    ..AdamConfig::default()
                },
                "actor.adam.eps",
            ),
        ];
        for (cfg, name) in bad {
            match cfg.validate("actor.adam") {
                Err(Error::InvalidConfig { field, .. }) => assert_eq!(field, name),
                other => panic!("expected InvalidConfig for {name}, got {other:?}"),
            }
        }
        match AdamConfig::with_lr(-1.0).validate("my.opt") {
            Err(e @ Error::InvalidConfig { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("my.opt.lr") && msg.contains("-1"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
        assert!(AdamConfig::default().validate("adam").is_ok());
        assert!(Adam::<f32>::new(4, AdamConfig::with_lr(-1.0)).is_err());
    }

    #[test]
    fn serde_round_trip_and_checks() {
        let mut adam = Adam::<f32>::new(3, AdamConfig::with_lr(0.05)).unwrap();
        let mut p = [0.1_f32, 0.2, 0.3];
        adam.step(&mut p, &[0.3, -0.7, 1.1]).unwrap();
        let json = serde_json::to_string(&adam).unwrap();
        let mut back: Adam<f32> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, adam);
        let mut q = p;
        adam.step(&mut p, &[0.1, 0.1, 0.1]).unwrap();
        back.step(&mut q, &[0.1, 0.1, 0.1]).unwrap();
        assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits));

        let bad_len = r#"{"config":{"lr":0.1},"m":[0.0,0.0],"v":[0.0],"t":1}"#;
        assert!(serde_json::from_str::<Adam<f64>>(bad_len).is_err());
        let bad_lr = r#"{"config":{"lr":-0.1},"m":[0.0],"v":[0.0],"t":1}"#;
        assert!(serde_json::from_str::<Adam<f64>>(bad_lr).is_err());
        let cfg: AdamConfig = serde_json::from_str(r#"{"lr":0.5}"#).unwrap();
        assert_eq!(cfg, AdamConfig::with_lr(0.5));
        assert!(serde_json::from_str::<AdamConfig>(r#"{"lr":0.5,"beta3":1}"#).is_err());
    }
}
