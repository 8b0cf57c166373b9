//! Table 5 of the paper: parameter counts for Hopper (11 obs, 3 act) and HalfCheetah
//! (17 obs, 6 act), checked on the built policies and on `PolicySpec::num_params`.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Parameterized};
use zoac_policies::PolicySpec;

fn count(spec: &str, obs: usize, act: usize) -> usize {
    let spec: PolicySpec = spec.parse().unwrap();
    let mut rng = ZRng::seed_from_u64(0);
    let p = spec
        .build(obs, act, &BoxSpace::uniform(act, -1.0, 1.0), &mut rng)
        .unwrap();
    assert_eq!(spec.num_params(obs, act).unwrap(), p.num_params());
    assert_eq!(p.params().len(), p.num_params());
    p.num_params()
}

#[test]
fn table5_hopper() {
    let (obs, act) = (11, 3);
    assert_eq!(count("toeplitz", obs, act), 13);
    assert_eq!(count("linear", obs, act), 33);
    assert_eq!(count("mlp:64,64", obs, act), 5123);
    assert_eq!(count("mlp:128,128", obs, act), 18435);
    // The quantized net has the same parameters as the full-precision one.
    assert_eq!(count("quantized-mlp:64,64,bits=4", obs, act), 5123);
}

#[test]
fn table5_half_cheetah() {
    let (obs, act) = (17, 6);
    assert_eq!(count("toeplitz", obs, act), 22);
    assert_eq!(count("linear", obs, act), 102);
    assert_eq!(count("mlp:64,64", obs, act), 5702);
    assert_eq!(count("mlp:128,128", obs, act), 19590);
}

#[test]
fn other_counts() {
    // A bias adds act_dim; PID has three gains per action; the default table has 9 cells.
    assert_eq!(count("linear:bias", 11, 3), 36);
    assert_eq!(count("pid", 11, 3), 9);
    assert_eq!(count("decision-table", 11, 3), 27);
    assert_eq!(count("decision-table:learn-thresholds", 11, 3), 27 + 4);
    assert_eq!(
        count("mlp:", 11, 3),
        36,
        "no hidden layer: one affine layer"
    );
}

#[test]
fn absurd_sizes_are_errors_not_panics() {
    let b = BoxSpace::uniform(2, -1.0, 1.0);
    let mut rng = ZRng::seed_from_u64(0);
    let huge: PolicySpec = format!("mlp:{},{}", usize::MAX / 2, 4).parse().unwrap();
    assert!(huge.build(3, 2, &b, &mut rng).is_err());
    assert_eq!(huge.num_params(3, 2).unwrap(), usize::MAX);
    let lin: PolicySpec = "linear".parse().unwrap();
    let wide = BoxSpace::uniform(1, -1.0, 1.0);
    assert!(lin.build(usize::MAX / 2, 3, &wide, &mut rng).is_err());
    // Not an overflow, but past MAX_PARAMS: refused before allocating 16 GiB.
    let big: PolicySpec = "mlp:65536".parse().unwrap();
    assert!(big.build(1 << 15, 2, &b, &mut rng).is_err());
}
