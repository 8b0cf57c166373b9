//! Nanoseconds per `act` for every kind at Hopper's sizes (11 observations, 3 actions).
//!
//! Run with `cargo bench -p zoac-policies --bench act`. Each kind is timed over `REPS`
//! repetitions of a batch of calls lasting about 0.1 s; printed are the median and best wall
//! time per call, and the median *on-CPU* time per call of the thread (Linux
//! `/proc/thread-self/schedstat`, `-` where unavailable), which other processes on a shared
//! machine do not inflate.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::SeedableRng;
use std::hint::black_box;
use std::time::Instant;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Policy};
use zoac_policies::PolicySpec;

const REPS: usize = 11;

/// Nanoseconds this thread has spent on a CPU, if the kernel says.
fn on_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Runs `f(k)` for k in 0..batch, batch calibrated to ~0.1 s; prints one table row.
fn bench(label: &str, params: &str, mut f: impl FnMut(usize)) {
    let mut batch = 16usize;
    loop {
        let t = Instant::now();
        (0..batch).for_each(&mut f);
        if t.elapsed().as_secs_f64() > 0.1 || batch > 1 << 28 {
            break;
        }
        batch *= 2;
    }
    let (mut wall, mut cpu) = (Vec::with_capacity(REPS), Vec::with_capacity(REPS));
    for _ in 0..REPS {
        let c0 = on_cpu_ns();
        let t = Instant::now();
        (0..batch).for_each(&mut f);
        wall.push(t.elapsed().as_nanos() as f64 / batch as f64);
        if let (Some(a), Some(b)) = (c0, on_cpu_ns()) {
            cpu.push((b - a) as f64 / batch as f64);
        }
    }
    let best = wall.iter().copied().fold(f64::INFINITY, f64::min);
    let cpu = if cpu.len() == REPS {
        format!("{:.1}", median(&mut cpu))
    } else {
        "-".into()
    };
    println!(
        "| {label} | {params} | {:.1} | {best:.1} | {cpu} |",
        median(&mut wall)
    );
}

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
    let d = p.num_params().to_string();
    bench(label, &d, |k| {
        p.act(black_box(&obs[k % 64]), &mut action).unwrap();
        black_box(&action);
    });
}

fn main() {
    println!("ns per act, Hopper sizes (obs 11, act 3); {REPS} repetitions of ~0.1 s");
    println!("| policy | params | median ns | best ns | on-CPU ns (median) |");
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
    // Reference: the 128 tanh calls (64 + 64 hidden units) of a 64×64 MLP's act.
    let xs: Vec<f64> = (0..128).map(|i| (i as f64 - 64.0) / 20.0).collect();
    bench("(reference: 128 × f64::tanh)", "–", |_| {
        let s: f64 = black_box(&xs).iter().map(|x| x.tanh()).sum();
        black_box(s);
    });
}
