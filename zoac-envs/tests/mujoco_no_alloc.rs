//! `Env::step` of every MuJoCo task allocates nothing on the Rust heap (MuJoCo's own arena is
//! allocated once with the `MjData`), nor does reading the step and reset info. The counter is per thread: only the stepping thread's
//! allocations count, not the test harness's own (its main thread may print or allocate while
//! the test runs; that made a fresh-clone run fail once with 4 allocations).
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use zoac_core::Env;
use zoac_envs::mujoco::{
    Ant, HalfCheetah, Hopper, Humanoid, InvertedDoublePendulum, InvertedPendulum, MujocoFactory,
    Reacher, Swimmer, Task, Walker2d,
};

struct Counting;

thread_local! {
    /// Allocations by this thread while `ON`.
    static COUNT: Cell<usize> = const { Cell::new(0) };
    static ON: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if ON.with(Cell::get) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, new_size) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Steps one task 50 times reading its info after each step; returns the allocations counted.
fn step_and_read_info<T: Task>() -> usize {
    let f = MujocoFactory::<T>::new(T::Config::default()).unwrap();
    let mut env = f.make_env().unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    let act = vec![0.1; env.act_dim()];
    env.reset(Some(0), &mut obs).unwrap();
    env.step(&act, &mut obs).unwrap();
    let first = *T::INFO_KEYS.first().unwrap();
    let reset_key = T::RESET_INFO_KEYS.first().copied().unwrap_or("none");
    COUNT.with(|c| c.set(0));
    ON.with(|c| c.set(true));
    let mut sum = 0.0;
    for _ in 0..50 {
        std::hint::black_box(env.step(&act, &mut obs).unwrap());
        sum += env.info().iter().sum::<f64>() + env.reset_info().iter().sum::<f64>();
        sum += env.info_value(first).unwrap() + env.reset_info_value(reset_key).unwrap_or(0.0);
    }
    ON.with(|c| c.set(false));
    assert!(sum.is_finite(), "{}: info {:?}", T::ID, env.info());
    assert_eq!(env.info().len(), env.info_names().len());
    assert_eq!(env.reset_info().len(), env.reset_info_names().len());
    COUNT.with(Cell::get)
}

#[test]
fn step_with_info_does_not_allocate() {
    let counts = [
        (
            InvertedPendulum::ID,
            step_and_read_info::<InvertedPendulum>(),
        ),
        (
            InvertedDoublePendulum::ID,
            step_and_read_info::<InvertedDoublePendulum>(),
        ),
        (Hopper::ID, step_and_read_info::<Hopper>()),
        (Walker2d::ID, step_and_read_info::<Walker2d>()),
        (HalfCheetah::ID, step_and_read_info::<HalfCheetah>()),
        (Ant::ID, step_and_read_info::<Ant>()),
        (Swimmer::ID, step_and_read_info::<Swimmer>()),
        (Reacher::ID, step_and_read_info::<Reacher>()),
        (Humanoid::ID, step_and_read_info::<Humanoid>()),
    ];
    for (id, n) in counts {
        assert_eq!(n, 0, "{id}: step or info read allocated");
    }
}

#[test]
fn step_does_not_allocate() {
    for id in zoac_envs::ids() {
        let f = zoac_envs::make(id).unwrap();
        let mut env = f.make().unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        let act = vec![0.1; env.act_dim()];
        env.reset(Some(0), &mut obs).unwrap();
        env.step(&act, &mut obs).unwrap();
        COUNT.with(|c| c.set(0));
        ON.with(|c| c.set(true));
        for _ in 0..50 {
            std::hint::black_box(env.step(&act, &mut obs).unwrap());
        }
        ON.with(|c| c.set(false));
        assert_eq!(COUNT.with(Cell::get), 0, "{id}: step allocated");
    }
    // The counter works: an allocation while counting is seen.
    ON.with(|c| c.set(true));
    let v = std::hint::black_box(vec![0u8; 64]);
    ON.with(|c| c.set(false));
    drop(v);
    assert!(COUNT.with(Cell::get) > 0);
}
