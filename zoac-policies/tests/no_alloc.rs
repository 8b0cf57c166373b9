//! `act` (and `reset`, `set_params`) must not allocate: checked with a counting global
//! allocator. The counter is per thread, so tests running in parallel do not disturb it.
#![allow(unsafe_code, clippy::unwrap_used)]

use rand::SeedableRng;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Policy};
use zoac_policies::PolicySpec;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards every call to the system allocator; only counts on the side.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(Cell::get)
}

#[test]
fn act_does_not_allocate() {
    let (obs_dim, act_dim) = (11, 3);
    let bounds = BoxSpace::uniform(act_dim, -1.0, 1.0);
    for s in [
        "linear",
        "linear:bias",
        "toeplitz",
        "mlp:64,64",
        "mlp:128,128,no-ln",
        "quantized-mlp:64,64,bits=4",
        "pid",
        "decision-table:learn-thresholds",
    ] {
        let spec: PolicySpec = s.parse().unwrap();
        let mut p = spec
            .build(obs_dim, act_dim, &bounds, &mut ZRng::seed_from_u64(1))
            .unwrap();
        let theta: Vec<f64> = (0..p.num_params())
            .map(|i| ((i * 7919) % 101) as f64 / 50.0 - 1.0)
            .collect();
        let obs: Vec<Vec<f64>> = (0..16)
            .map(|k| (0..obs_dim).map(|i| ((k * 13 + i) as f64).sin()).collect())
            .collect();
        let mut action = vec![0.0; act_dim];
        let before = allocations();
        for round in 0..50 {
            p.set_params(&theta).unwrap();
            p.reset();
            for o in &obs {
                p.act(o, &mut action).unwrap();
            }
            // The error path does not allocate either.
            assert!(p.act(&obs[round % 16][..5], &mut action).is_err());
        }
        let used = allocations() - before;
        assert_eq!(used, 0, "{s}: {used} allocations in act/reset/set_params");
        // The counter does count: a fresh vector is seen.
        let before = allocations();
        let v = std::hint::black_box(vec![0u8; 32]);
        drop(v);
        assert!(allocations() > before);
    }
}
