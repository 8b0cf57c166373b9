//! `Env::step` of every MuJoCo task allocates nothing on the Rust heap (MuJoCo's own arena is
//! allocated once with the `MjData`).
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    for id in zoac_envs::ids() {
        let f = zoac_envs::make(id).unwrap();
        let mut env = f.make().unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        let act = vec![0.1; env.act_dim()];
        env.reset(Some(0), &mut obs).unwrap();
        env.step(&act, &mut obs).unwrap();
        COUNT.store(0, Ordering::SeqCst);
        ON.store(true, Ordering::SeqCst);
        for _ in 0..50 {
            std::hint::black_box(env.step(&act, &mut obs).unwrap());
        }
        ON.store(false, Ordering::SeqCst);
        assert_eq!(COUNT.load(Ordering::SeqCst), 0, "{id}: step allocated");
    }
    // The counter works: an allocation while counting is seen.
    ON.store(true, Ordering::SeqCst);
    let v = std::hint::black_box(vec![0u8; 64]);
    ON.store(false, Ordering::SeqCst);
    drop(v);
    assert!(COUNT.load(Ordering::SeqCst) > 0);
}
