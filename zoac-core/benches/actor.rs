//! One actor update: the zeroth-order gradient (Eq. 16) over 1280 segments for d = 5000
//! parameters, plus the Adam step. `cargo bench -p zoac-core --bench actor`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;
use zoac_core::noise::NoiseTable;
use zoac_core::optim::{Adam, AdamConfig};
use zoac_core::seed::{Stream, rng_for};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let (d, segs) = (5000usize, 1280usize);
    let table = NoiseTable::new(25_000_000, 0).unwrap();
    let mut rng = rng_for(0, Stream::Perturbation, 0, 0, 0);
    let idx: Vec<usize> = (0..segs).map(|_| table.sample_index(d, &mut rng)).collect();
    let sign = vec![1.0; segs];
    let weight: Vec<f64> = (0..segs).map(|j| (j as f64 * 0.37).sin()).collect();
    let mut grad = vec![0.0; d];
    let mut theta = vec![0.0; d];
    let mut adam = Adam::new(d, AdamConfig::with_lr(0.005)).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let times: Vec<f64> = pool.install(|| {
            (0..30)
                .map(|_| {
                    let t = Instant::now();
                    table
                        .weighted_sum(&idx, &sign, &weight, 1.0 / (segs as f64 * 0.04), &mut grad)
                        .unwrap();
                    adam.step(&mut theta, &grad).unwrap();
                    t.elapsed().as_secs_f64()
                })
                .collect()
        });
        let m = median(times);
        println!(
            "actor update d={d} segments={segs} threads={threads}: {:.3} ms ({:.2} G multiply-adds/s)",
            m * 1e3,
            (d * segs) as f64 / m / 1e9
        );
    }
}
