//! Nanoseconds per `act` for every kind at Hopper's sizes (11 observations, 3 actions).
//!
//! Run with `cargo bench -p zoac-policies --bench act`. Each kind is timed over 15 repetitions
//! of a batch of calls; the median, min and max ns per call are printed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::SeedableRng;
use std::hint::black_box;
use std::time::Instant;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Policy};
use zoac_policies::PolicySpec;

const REPS: usize = 15;

fn time_kind(label: &str, spec: &str) {
    let (obs_dim, act_dim) = (11, 3);
    let bounds = BoxSpace::uniform(act_dim, -1.0, 1.0);
    let spec: PolicySpec = spec.parse().unwrap();
    let mut p = spec
        .build(obs_dim, act_dim, &bounds, &mut ZRng::seed_from_u64(1))
        .unwrap();
    let theta: Vec<f64> = (0..p.num_params())
        .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
        .collect();
    p.set_params(&theta).unwrap();
    let obs: Vec<Vec<f64>> = (0..64)
        .map(|k| (0..obs_dim).map(|i| ((k * 13 + i) as f64).sin()).collect())
        .collect();
    let mut action = vec![0.0; act_dim];
    // Calibrate the batch to about 20 ms.
    let mut batch = 64usize;
    loop {
        let t = Instant::now();
        for k in 0..batch {
            p.act(black_box(&obs[k % 64]), &mut action).unwrap();
        }
        if t.elapsed().as_secs_f64() > 0.02 || batch > 1 << 26 {
            break;
        }
        batch *= 2;
    }
    let mut ns = Vec::with_capacity(REPS);
    for _ in 0..REPS {
        let t = Instant::now();
        for k in 0..batch {
            p.act(black_box(&obs[k % 64]), &mut action).unwrap();
            black_box(&action);
        }
        ns.push(t.elapsed().as_nanos() as f64 / batch as f64);
    }
    ns.sort_by(f64::total_cmp);
    println!(
        "| {label} | {} | {:.1} | {:.1} | {:.1} |",
        p.num_params(),
        ns[REPS / 2],
        ns[0],
        ns[REPS - 1]
    );
}

/// Reference: the cost of the 128 `f64::tanh` calls a 64×64 MLP makes per `act`.
fn time_tanh() {
    let xs: Vec<f64> = (0..128).map(|i| (i as f64 - 64.0) / 20.0).collect();
    let mut ns = Vec::with_capacity(REPS);
    let batch = 20_000;
    for _ in 0..REPS {
        let t = Instant::now();
        for _ in 0..batch {
            let s: f64 = black_box(&xs).iter().map(|x| x.tanh()).sum();
            black_box(s);
        }
        ns.push(t.elapsed().as_nanos() as f64 / batch as f64);
    }
    ns.sort_by(f64::total_cmp);
    println!(
        "| (reference: 128 × f64::tanh) | – | {:.1} | {:.1} | {:.1} |",
        ns[REPS / 2],
        ns[0],
        ns[REPS - 1]
    );
}

fn main() {
    println!("ns per act, Hopper sizes (obs 11, act 3), median of {REPS} repetitions");
    println!("| policy | params | median ns | min ns | max ns |");
    println!("|---|---|---|---|---|");
    time_kind("linear (matrix)", "linear");
    time_kind("toeplitz", "toeplitz");
    time_kind("mlp 64×64, LayerNorm", "mlp:64,64,ln");
    time_kind("mlp 64×64, no LayerNorm", "mlp:64,64,no-ln");
    time_kind("mlp 128×128, LayerNorm", "mlp:128,128,ln");
    time_kind(
        "quantized mlp 64×64, 4 bit, LayerNorm",
        "quantized-mlp:64,64,bits=4,ln",
    );
    time_kind("pid, 3 channels", "pid");
    time_kind(
        "decision table, 2 inputs × 3 bins (9 cells)",
        "decision-table",
    );
    time_tanh();
}
