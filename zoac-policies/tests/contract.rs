//! The `Parameterized` / `Policy` contract, checked for every kind: parameter round trips,
//! refusal of wrong lengths and non-finite values, serde round trips that give identical
//! actions, save/load validation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use rand::{RngExt, SeedableRng};
use zoac_core::normalizer::ObsNormalizer;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Error, Parameterized, Policy};
use zoac_policies::{NormalizedPolicy, PolicyError, PolicySpec, SavedPolicy};

const OBS: usize = 11;
const ACT: usize = 3;

fn specs() -> Vec<PolicySpec> {
    [
        "linear",
        "linear:bias",
        "toeplitz",
        "mlp:16,16",
        "mlp:8,no-ln",
        "quantized-mlp:16,16,bits=4",
        "quantized-mlp:8,ternary",
        "pid",
        r#"{"kind":"pid","dt":0.05,"channels":[{"obs":[0,1],"weights":[1,-2],"setpoint":0.5},{"obs":[4]},{"obs":[10],"setpoint":-1}]}"#,
        "decision-table",
        r#"{"kind":"decision-table","inputs":[{"obs":3,"thresholds":[0.2,-0.4,1.0]},{"obs":7,"thresholds":[0.0]}],"learn_thresholds":true}"#,
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect()
}

fn bounds() -> BoxSpace {
    BoxSpace {
        low: vec![-1.0, -2.0, 0.0],
        high: vec![1.0, 0.5, 3.0],
    }
}

fn random_vec(rng: &mut ZRng, n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|_| scale * (rng.random::<f64>() * 2.0 - 1.0))
        .collect()
}

/// Actions along a fixed observation sequence (with a reset in the middle).
fn trace(p: &mut dyn Policy, seed: u64) -> Vec<f64> {
    let mut rng = ZRng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut a = vec![0.0; p.act_dim()];
    p.reset();
    for t in 0..40 {
        if t == 20 {
            p.reset();
        }
        let s = random_vec(&mut rng, p.obs_dim(), 2.0);
        p.act(&s, &mut a).unwrap();
        assert!(a.iter().all(|x| x.is_finite()));
        out.extend_from_slice(&a);
    }
    out
}

fn build(spec: &PolicySpec, seed: u64) -> Box<dyn Policy> {
    spec.build(OBS, ACT, &bounds(), &mut ZRng::seed_from_u64(seed))
        .unwrap()
}

#[test]
fn params_round_trip() {
    let mut rng = ZRng::seed_from_u64(1);
    for spec in specs() {
        let mut p = build(&spec, 2);
        let d = p.num_params();
        assert!(d > 0, "{}", spec.kind());
        for _ in 0..20 {
            let theta = random_vec(&mut rng, d, 5.0);
            p.set_params(&theta).unwrap();
            assert_eq!(p.params(), theta, "{}", spec.kind());
            let mut out = vec![0.0; d];
            p.params_into(&mut out).unwrap();
            assert_eq!(out, theta);
        }
    }
}

#[test]
fn refuses_wrong_lengths_and_non_finite() {
    let mut rng = ZRng::seed_from_u64(3);
    for spec in specs() {
        let mut p = build(&spec, 4);
        let d = p.num_params();
        let theta = random_vec(&mut rng, d, 1.0);
        p.set_params(&theta).unwrap();
        for n in [0, d - 1, d + 1] {
            let r = p.set_params(&vec![0.0; n]);
            assert!(
                matches!(r, Err(Error::LengthMismatch { expected, got, .. }) if expected == d && got == n)
            );
            assert!(matches!(
                p.params_into(&mut vec![0.0; n]),
                Err(Error::LengthMismatch { .. })
            ));
        }
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let i = rng.random_range(0..d);
            let mut v = theta.clone();
            v[i] = bad;
            let r = p.set_params(&v);
            assert!(
                matches!(r, Err(Error::NonFinite { index, .. }) if index == i),
                "{}: {r:?}",
                spec.kind()
            );
        }
        assert_eq!(p.params(), theta, "a refused set_params changes nothing");
        let mut a = vec![0.0; ACT];
        assert!(matches!(
            p.act(&[0.0; OBS - 1], &mut a),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            p.act(&[0.0; OBS], &mut [0.0; ACT + 1]),
            Err(Error::LengthMismatch { .. })
        ));
        p.act(&[0.0; OBS], &mut a).unwrap();
    }
}

#[test]
fn bounded_kinds_stay_in_bounds() {
    let b = bounds();
    let mut rng = ZRng::seed_from_u64(5);
    for spec in specs() {
        if matches!(spec, PolicySpec::Linear(_) | PolicySpec::Toeplitz(_)) {
            continue; // unclipped by design: the task clips
        }
        let mut p = build(&spec, 6);
        let theta = random_vec(&mut rng, p.num_params(), 50.0);
        p.set_params(&theta).unwrap();
        let a = trace(&mut *p, 7);
        for chunk in a.chunks(ACT) {
            for ((x, lo), hi) in chunk.iter().zip(&b.low).zip(&b.high) {
                assert!(
                    *lo <= *x && *x <= *hi,
                    "{}: {x} outside [{lo}, {hi}]",
                    spec.kind()
                );
            }
        }
    }
}

/// Bounds near `f64::MAX` are finite, so they are accepted; the bounded kinds' actions then
/// stay finite and inside them (the middle of such bounds must not overflow).
#[test]
fn huge_finite_bounds_give_finite_actions() {
    let b = BoxSpace {
        low: vec![1e308, -1.7e308, -8e307],
        high: vec![1.7e308, -1e308, 8e307],
    };
    let mut rng = ZRng::seed_from_u64(8);
    for spec in specs() {
        if matches!(spec, PolicySpec::Linear(_) | PolicySpec::Toeplitz(_)) {
            continue;
        }
        let mut p = spec
            .build(OBS, ACT, &b, &mut ZRng::seed_from_u64(9))
            .unwrap();
        for scale in [0.0, 1.0, 50.0] {
            let theta = random_vec(&mut rng, p.num_params(), scale);
            p.set_params(&theta).unwrap();
            let a = trace(&mut *p, 10); // asserts every action is finite
            for chunk in a.chunks(ACT) {
                for ((x, lo), hi) in chunk.iter().zip(&b.low).zip(&b.high) {
                    assert!(
                        *lo <= *x && *x <= *hi,
                        "{}: {x} outside [{lo}, {hi}]",
                        spec.kind()
                    );
                }
            }
        }
    }
}

#[test]
fn serde_round_trip_gives_identical_actions() {
    let mut rng = ZRng::seed_from_u64(8);
    for spec in specs() {
        let mut p = build(&spec, 9);
        let theta = random_vec(&mut rng, p.num_params(), 3.0);
        p.set_params(&theta).unwrap();
        let mut norm = ObsNormalizer::identity(OBS, true, 10.0);
        norm.mean[2] = 0.25;
        norm.std[4] = 3.0;
        let saved = SavedPolicy::from_policy(spec.clone(), &*p, bounds(), norm).unwrap();
        let json = serde_json::to_string(&saved).unwrap();
        let back: SavedPolicy = serde_json::from_str(&json).unwrap();
        assert_eq!(back, saved);
        let mut q = back.into_policy().unwrap();
        assert_eq!(q.params(), theta);
        assert_eq!(trace(&mut *q, 10), trace(&mut *p, 10), "{}", spec.kind());
        // A clone acts the same too.
        let mut c = p.clone();
        assert_eq!(trace(&mut *c, 11), trace(&mut *p, 11));
    }
}

#[test]
fn save_and_load_files() {
    let dir = std::env::temp_dir().join(format!("zoac-policies-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = ZRng::seed_from_u64(12);
    for (k, spec) in specs().into_iter().enumerate() {
        let mut p = build(&spec, 13);
        p.set_params(&random_vec(&mut rng, p.num_params(), 1.0))
            .unwrap();
        let norm = ObsNormalizer::identity(OBS, true, 5.0);
        let saved = SavedPolicy::from_policy(spec, &*p, bounds(), norm).unwrap();
        let path = dir.join(format!("p{k}.json"));
        saved.save(&path).unwrap();
        let loaded = SavedPolicy::load(&path).unwrap();
        assert_eq!(loaded, saved);
        // The normalized wrapper normalizes then acts.
        let mut n = loaded.into_normalized().unwrap();
        let raw: Vec<f64> = (0..OBS).map(|i| i as f64 * 3.0).collect();
        let clipped: Vec<f64> = raw.iter().map(|x| x.min(5.0)).collect();
        let (mut a, mut b) = ([0.0; ACT], [0.0; ACT]);
        n.act(&raw, &mut a).unwrap();
        p.reset();
        p.act(&clipped, &mut b).unwrap();
        assert_eq!(a, b);
    }
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| n.ends_with(".json")), "{names:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `NormalizedPolicy` (built directly, and by `SavedPolicy::into_normalized`) acts on
/// `clip((raw − mean) / std)`: with a non-zero mean, stds other than 1 and observations of
/// which some coordinates pass the clip, its actions along a sequence are, for every kind, the
/// inner policy's on the observations normalized by hand (the identity normalizer of
/// `save_and_load_files` would not see a normalizer that only clips).
#[test]
fn normalized_policy_subtracts_the_mean_and_divides_by_the_std_before_clipping() {
    let mut rng = ZRng::seed_from_u64(21);
    let clip = 3.0;
    let norm = ObsNormalizer {
        enabled: true,
        mean: (0..OBS).map(|i| 0.7 * i as f64 - 3.0).collect(),
        std: (0..OBS).map(|i| 0.3 + 0.45 * i as f64).collect(),
        clip,
    };
    let (mut inside, mut clipped) = (0, 0);
    for spec in specs() {
        let mut p = build(&spec, 22);
        p.set_params(&random_vec(&mut rng, p.num_params(), 1.0))
            .unwrap();
        let saved = SavedPolicy::from_policy(spec.clone(), &*p, bounds(), norm.clone()).unwrap();
        let mut wrapped = [
            saved.into_normalized().unwrap(),
            NormalizedPolicy::new(p.clone(), norm.clone()).unwrap(),
        ];
        for w in &mut wrapped {
            w.reset();
        }
        p.reset();
        for _ in 0..30 {
            let raw = random_vec(&mut rng, OBS, 6.0);
            let x: Vec<f64> = raw
                .iter()
                .zip(&norm.mean)
                .zip(&norm.std)
                .map(|((r, m), s)| ((r - m) / s).clamp(-clip, clip))
                .collect();
            for v in &x {
                if v.abs() < clip {
                    inside += 1;
                } else {
                    clipped += 1;
                }
            }
            let mut want = [0.0; ACT];
            p.act(&x, &mut want).unwrap();
            for w in &mut wrapped {
                let mut got = [0.0; ACT];
                w.act(&raw, &mut got).unwrap();
                assert_eq!(got, want, "{}", spec.kind());
            }
        }
    }
    assert!(
        inside > 100 && clipped > 100,
        "{inside} inside, {clipped} clipped"
    );
}

#[test]
fn load_validates() {
    let dir = std::env::temp_dir().join(format!("zoac-policies-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec: PolicySpec = "linear".parse().unwrap();
    let p = build(&spec, 0);
    let good = SavedPolicy::from_policy(
        spec,
        &*p,
        bounds(),
        ObsNormalizer::identity(OBS, true, 10.0),
    )
    .unwrap();
    let write = |name: &str, v: &serde_json::Value| {
        let path = dir.join(name);
        std::fs::write(&path, serde_json::to_string(v).unwrap()).unwrap();
        path
    };
    let base = serde_json::to_value(&good).unwrap();
    let mut cases: Vec<(&str, serde_json::Value)> = Vec::new();
    let mut v = base.clone();
    v["params"].as_array_mut().unwrap().pop();
    cases.push(("short-params", v));
    let mut v = base.clone();
    v["obs_dim"] = 12.into();
    cases.push(("obs-dim", v));
    let mut v = base.clone();
    v["normalizer"]["std"][3] = (-1.0).into();
    cases.push(("negative-std", v));
    let mut v = base.clone();
    v["normalizer"]["mean"].as_array_mut().unwrap().pop();
    v["normalizer"]["std"].as_array_mut().unwrap().pop();
    cases.push(("normalizer-dim", v));
    let mut v = base.clone();
    v["format"] = 99.into();
    cases.push(("format", v));
    let mut v = base.clone();
    v["spec"]["kind"] = "spline".into();
    cases.push(("kind", v));
    let mut v = base.clone();
    v["action_space"]["low"][0] = 5.0.into();
    cases.push(("bounds", v));
    for (name, v) in &cases {
        let path = write(&format!("{name}.json"), v);
        let r = SavedPolicy::load(&path);
        assert!(
            matches!(r, Err(PolicyError::Corrupt { .. })),
            "{name}: {r:?}"
        );
        let msg = r.unwrap_err().to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
    }
    let path = dir.join("garbage.json");
    std::fs::write(&path, "{ not json").unwrap();
    assert!(matches!(
        SavedPolicy::load(&path),
        Err(PolicyError::Corrupt { .. })
    ));
    let path = dir.join("nan.json");
    let text = serde_json::to_string(&base).unwrap();
    assert!(text.contains("\"params\":[0.0"));
    let text = text.replacen("\"params\":[0.0", "\"params\":[1e999", 1);
    std::fs::write(&path, text).unwrap();
    assert!(SavedPolicy::load(&path).is_err());
    assert!(matches!(
        SavedPolicy::load(dir.join("missing.json")),
        Err(PolicyError::Io { .. })
    ));
    // Where the policy comes from in its run: optional (records written before it existed
    // have none and still load), saved and read back, and its return must be finite.
    assert!(base.get("origin").is_none());
    let origin = zoac_policies::PolicyOrigin {
        iteration: 7,
        env_steps: 8960,
        eval_return: -153.25,
    };
    let with = good.clone().with_origin(Some(origin));
    let path = dir.join("origin.json");
    with.save(&path).unwrap();
    let back = SavedPolicy::load(&path).unwrap();
    assert_eq!(back.origin, Some(origin));
    assert_eq!(
        origin.to_string(),
        "iteration 7, 8960 env steps, evaluation return -153.25"
    );
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("-153.25"));
    let bad = good.clone().with_origin(Some(zoac_policies::PolicyOrigin {
        eval_return: f64::NAN,
        ..origin
    }));
    let msg = bad.validate().unwrap_err().to_string();
    assert!(
        msg.contains("origin.eval_return") && msg.contains("NaN"),
        "{msg}"
    );
    assert!(bad.save(&path).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

/// A policy on an unbounded action box (a user task's `(-inf, inf)`) saves and loads: JSON has
/// no infinity, so the bounds are written as `"inf"` / `"-inf"`; finite bounds stay numbers.
#[test]
fn infinite_action_bounds_save_and_load() {
    let dir = std::env::temp_dir().join(format!("zoac-policies-inf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let open = BoxSpace {
        low: vec![f64::NEG_INFINITY, -2.0, f64::NEG_INFINITY],
        high: vec![f64::INFINITY, 0.5, 3.0],
    };
    for kind in ["linear", "toeplitz", "pid"] {
        let spec: PolicySpec = kind.parse().unwrap();
        let p = spec
            .build(OBS, ACT, &open, &mut ZRng::seed_from_u64(2))
            .unwrap();
        let saved = SavedPolicy::from_policy(
            spec,
            &*p,
            open.clone(),
            ObsNormalizer::identity(OBS, true, 10.0),
        )
        .unwrap();
        let path = dir.join(format!("{kind}.json"));
        saved.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("\"-inf\"") && text.contains("\"inf\""),
            "{text}"
        );
        assert!(text.contains("-2.0") && text.contains("0.5"), "{text}");
        let back = SavedPolicy::load(&path).unwrap();
        assert_eq!(back.action_space, open, "{kind}");
        assert_eq!(back, saved, "{kind}");
    }
    // A bound that is neither a number nor ±inf is refused, by name.
    let text = std::fs::read_to_string(dir.join("linear.json")).unwrap();
    let path = dir.join("bad.json");
    std::fs::write(&path, text.replacen("\"-inf\"", "\"minus-inf\"", 1)).unwrap();
    let msg = SavedPolicy::load(&path).unwrap_err().to_string();
    assert!(msg.contains("minus-inf"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}
