//! Env overhead of the MuJoCo tasks: env steps/s through our `Env::step` against a raw loop of
//! `ctrl := action; mj_step × frame_skip` on the same model, the same thread and the same
//! trajectory (both start from the same reset state and get the same actions, so the physics
//! is bit-identical); the loops are interleaved step by step (rotating which goes first) and
//! each step is timed on its own. Per repetition, each loop's rate is taken over its fastest
//! 90 % of steps (preempted steps dropped); the table shows the median of 7 repetitions. A second
//! raw loop on its own `MjData` is the control: its ratio to the first shows the noise floor.
//!
//! ```sh
//! cargo bench -p zoac-envs --bench mujoco_step
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mujoco_rs::wrappers::MjData;
use rand::{RngExt, SeedableRng};
use std::time::Instant;
use zoac_core::Env;
use zoac_core::seed::ZRng;
use zoac_envs::mujoco::*;

const STEPS: usize = 2000;
const REPS: usize = 7;

/// Steps per second from per-step durations, dropping the slowest 10 % of steps of each loop
/// (the machine is shared: a step during which the thread was preempted is not the task's
/// cost). All loops run the same trajectory, so they drop comparable steps.
fn trimmed_rate(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.total_cmp(b));
    let keep = t.len() - t.len() / 10;
    keep as f64 / t[..keep].iter().sum::<f64>()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn bench<T: Task>(config: T::Config) -> (f64, f64, f64) {
    let f = MujocoFactory::<T>::new(config).unwrap();
    let mut env = f.make_env().unwrap();
    let nu = env.act_dim();
    let fs = T::frame_skip(f.config());
    let mut rng = ZRng::seed_from_u64(1);
    let space = env.action_space();
    let actions: Vec<f64> = (0..STEPS * nu)
        .map(|i| {
            let (lo, hi) = (space.low[i % nu], space.high[i % nu]);
            (lo + (hi - lo) * rng.random::<f64>()) as f32 as f64
        })
        .collect();
    let mut raw = MjData::new(f.model().clone());
    // A second raw loop on its own data: the control that shows the noise floor (two MjData
    // of the same model can differ by several percent through memory placement alone).
    let mut raw2 = MjData::new(f.model().clone());
    let mut obs = vec![0.0; env.obs_dim()];
    let (mut env_rates, mut raw_rates, mut raw2_rates) = (Vec::new(), Vec::new(), Vec::new());
    let mut sink = 0.0;
    for rep in 0..REPS {
        env.reset(Some(rep as u64), &mut obs).unwrap();
        let (qpos, qvel) = (env.data().qpos().to_vec(), env.data().qvel().to_vec());
        // Raw MuJoCo on its own data, same start state and actions. The two loops are
        // interleaved step by step (each timed on its own), so load changes on the machine
        // hit both alike.
        raw.reset();
        raw.qpos_mut().copy_from_slice(&qpos);
        raw.qvel_mut().copy_from_slice(&qvel);
        raw.forward();
        raw2.reset();
        raw2.qpos_mut().copy_from_slice(&qpos);
        raw2.qvel_mut().copy_from_slice(&qvel);
        raw2.forward();
        let (mut t_env, mut t_raw, mut t_raw2) = (
            Vec::with_capacity(STEPS),
            Vec::with_capacity(STEPS),
            Vec::with_capacity(STEPS),
        );
        for (k, a) in actions.chunks_exact(nu).enumerate() {
            // Alternate which loop goes first, so neither always finds the caches warm.
            for which in [k % 3, (k + 1) % 3, (k + 2) % 3] {
                let t0 = Instant::now();
                match which {
                    0 => {
                        let s = env.step(a, &mut obs).unwrap();
                        sink += s.reward;
                        t_env.push(t0.elapsed().as_secs_f64());
                    }
                    1 => {
                        raw.ctrl_mut().copy_from_slice(a);
                        for _ in 0..fs {
                            raw.step();
                        }
                        t_raw.push(t0.elapsed().as_secs_f64());
                    }
                    _ => {
                        raw2.ctrl_mut().copy_from_slice(a);
                        for _ in 0..fs {
                            raw2.step();
                        }
                        t_raw2.push(t0.elapsed().as_secs_f64());
                    }
                }
            }
        }
        env_rates.push(trimmed_rate(t_env));
        raw_rates.push(trimmed_rate(t_raw));
        raw2_rates.push(trimmed_rate(t_raw2));
        assert_eq!(
            raw.qpos(),
            env.data().qpos(),
            "{}: the two loops diverged",
            T::ID
        );
        sink += raw.qpos()[0];
    }
    std::hint::black_box(sink);
    (median(env_rates), median(raw_rates), median(raw2_rates))
}

fn main() {
    println!("MuJoCo tasks: env steps/s through Env::step vs raw ctrl + mj_step x frame_skip");
    println!("({STEPS} steps per repetition, median of {REPS}, one thread)\n");
    println!("| task | Env steps/s | raw steps/s | Env / raw | control: raw #2 / raw |");
    println!("|---|---:|---:|---:|---:|");
    let rows = [
        (
            "InvertedPendulum-v5",
            bench::<InvertedPendulum>(Default::default()),
        ),
        (
            "InvertedDoublePendulum-v5",
            bench::<InvertedDoublePendulum>(Default::default()),
        ),
        ("Hopper-v5", bench::<Hopper>(Default::default())),
        ("Walker2d-v5", bench::<Walker2d>(Default::default())),
        ("HalfCheetah-v5", bench::<HalfCheetah>(Default::default())),
        ("Ant-v5", bench::<Ant>(Default::default())),
        ("Swimmer-v5", bench::<Swimmer>(Default::default())),
        (
            "Reacher-v5",
            bench::<Reacher>(ReacherConfig {
                max_episode_steps: None,
                ..Default::default()
            }),
        ),
        ("Humanoid-v5", bench::<Humanoid>(Default::default())),
    ];
    for (id, (e, r, r2)) in rows {
        println!(
            "| {id} | {e:.0} | {r:.0} | {:.1} % | {:.1} % |",
            100.0 * e / r,
            100.0 * r2 / r
        );
    }
}
