//! Conformance of the pure-Rust classic-control tasks with Gymnasium 1.4.0 (numpy 2.4.6).
//!
//! Replays the reference recordings in `tests/fixtures/` (made by `tools/record_reference.py`,
//! layout in `tests/fixtures/README.md`): start from the recorded initial state, apply the
//! recorded actions, compare every step. Also replays each step from the state recorded before
//! it (one-step mode), and checks snapshot/restore, seeding and input errors.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use serde::Deserialize;
use std::path::PathBuf;
use zoac_core::{Env, EnvSnapshot, Error};
use zoac_envs::classic::{
    MountainCarContinuous, MountainCarContinuousConfig, Pendulum, PendulumConfig, StateDtype,
    classic_factory, classic_ids, make_classic,
};

#[derive(Deserialize)]
struct Meta {
    env_id: String,
    max_episode_steps: Option<usize>,
    make_kwargs: serde_json::Value,
    n_steps: usize,
    state_dtype_init: String,
    state_dtype_steps: String,
    first_terminated: Option<usize>,
    first_truncated: Option<usize>,
    replay_from_state_bitwise_equal: bool,
}

#[derive(Deserialize)]
struct Init {
    state: Vec<f64>,
    obs: Vec<f64>,
}

#[derive(Deserialize)]
struct Rec {
    obs: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
    state: Vec<f64>,
}

#[derive(Deserialize)]
struct Fixture {
    meta: Meta,
    init: Init,
    actions: Vec<Vec<f64>>,
    steps: Vec<Rec>,
}

fn load(name: &str) -> Fixture {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let f: Fixture = serde_json::from_str(&text).unwrap();
    assert_eq!(f.actions.len(), f.meta.n_steps);
    assert_eq!(f.steps.len(), f.meta.n_steps);
    assert!(f.meta.replay_from_state_bitwise_equal);
    f
}

fn dtype(name: &str) -> StateDtype {
    match name {
        "float64" => StateDtype::F64,
        "float32" => StateDtype::F32,
        other => panic!("unknown dtype {other}"),
    }
}

/// The tasks under test, with the state setter the replay needs.
trait Replayable: Env {
    fn from_kwargs(kwargs: &serde_json::Value) -> Self;
    fn put_state(&mut self, state: &[f64], dtype: StateDtype, obs: &mut [f64]);
    fn current_state(&self) -> [f64; 2];
}

impl Replayable for Pendulum {
    fn from_kwargs(kwargs: &serde_json::Value) -> Self {
        Pendulum::new(PendulumConfig::deserialize(kwargs).unwrap()).unwrap()
    }
    fn put_state(&mut self, state: &[f64], dtype: StateDtype, obs: &mut [f64]) {
        assert_eq!(dtype, StateDtype::F64, "Pendulum's state is always float64");
        self.set_state([state[0], state[1]], obs).unwrap();
    }
    fn current_state(&self) -> [f64; 2] {
        self.state()
    }
}

impl Replayable for MountainCarContinuous {
    fn from_kwargs(kwargs: &serde_json::Value) -> Self {
        MountainCarContinuous::new(MountainCarContinuousConfig::deserialize(kwargs).unwrap())
            .unwrap()
    }
    fn put_state(&mut self, state: &[f64], dtype: StateDtype, obs: &mut [f64]) {
        self.set_state([state[0], state[1]], dtype, obs).unwrap();
    }
    fn current_state(&self) -> [f64; 2] {
        self.state()
    }
}

/// Worst differences seen in a replay.
#[derive(Debug, Default)]
struct Diffs {
    max_obs: f64,
    max_reward_rel: f64,
    obs_not_bitwise: usize,
    reward_not_bitwise: usize,
    state_not_bitwise: usize,
}

impl Diffs {
    fn add(&mut self, k: usize, obs: &[f64], rec: &Rec, reward: f64, state: [f64; 2]) {
        assert_eq!(obs.len(), rec.obs.len());
        let mut bitwise = true;
        for (a, b) in obs.iter().zip(&rec.obs) {
            self.max_obs = self.max_obs.max((a - b).abs());
            bitwise &= a.to_bits() == b.to_bits();
        }
        self.obs_not_bitwise += usize::from(!bitwise);
        let rel = (reward - rec.reward).abs() / rec.reward.abs().max(1.0);
        self.max_reward_rel = self.max_reward_rel.max(rel);
        self.reward_not_bitwise += usize::from(reward.to_bits() != rec.reward.to_bits());
        let same_state = state
            .iter()
            .zip(&rec.state)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        self.state_not_bitwise += usize::from(!same_state);
        assert!(
            self.max_obs <= 1e-12,
            "step {k}: obs {obs:?} vs {:?}",
            rec.obs
        );
        assert!(
            self.max_reward_rel <= 1e-6,
            "step {k}: reward {reward} vs {}",
            rec.reward
        );
    }

    /// The arithmetic of both tasks is emulated exactly, so on x86-64 Linux (glibc's `sin`/`cos`
    /// are numpy's there) nothing may differ at all.
    fn assert_bitwise(&self, what: &str) {
        assert_eq!(self.obs_not_bitwise, 0, "{what}: {self:?}");
        assert_eq!(self.reward_not_bitwise, 0, "{what}: {self:?}");
        assert_eq!(self.state_not_bitwise, 0, "{what}: {self:?}");
    }
}

/// Trajectory mode (spec §7.2): the recorded initial state, then all recorded actions.
fn replay_trajectory<E: Replayable>(name: &str) -> Diffs {
    let f = load(name);
    let mut env = E::from_kwargs(&f.meta.make_kwargs);
    assert_eq!(env.max_episode_steps(), f.meta.max_episode_steps);
    let mut obs = vec![0.0; env.obs_dim()];
    // Any seed: the recorded state replaces the drawn one.
    env.reset(Some(12345), &mut obs).unwrap();
    env.put_state(&f.init.state, dtype(&f.meta.state_dtype_init), &mut obs);
    assert_eq!(obs, f.init.obs, "{name}: reset obs");

    let mut diffs = Diffs::default();
    let (mut first_term, mut first_trunc) = (None, None);
    for (k, (a, rec)) in f.actions.iter().zip(&f.steps).enumerate() {
        let step = env.step(a, &mut obs).unwrap();
        assert_eq!(
            step.terminated, rec.terminated,
            "{name} step {k}: terminated"
        );
        assert_eq!(step.truncated, rec.truncated, "{name} step {k}: truncated");
        first_term = first_term.or(step.terminated.then_some(k));
        first_trunc = first_trunc.or(step.truncated.then_some(k));
        diffs.add(k, &obs, rec, step.reward, env.current_state());
    }
    assert_eq!(first_term, f.meta.first_terminated, "{name}");
    assert_eq!(first_trunc, f.meta.first_truncated, "{name}");
    eprintln!("{name} trajectory: {diffs:?}");
    diffs
}

/// One-step mode (spec §7.3): every step starts from the state recorded before it.
fn replay_one_step<E: Replayable>(name: &str) -> Diffs {
    let f = load(name);
    let mut env = E::from_kwargs(&f.meta.make_kwargs);
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(99), &mut obs).unwrap();
    let mut diffs = Diffs::default();
    for (k, (a, rec)) in f.actions.iter().zip(&f.steps).enumerate() {
        let (state, dt) = match k.checked_sub(1) {
            None => (&f.init.state, dtype(&f.meta.state_dtype_init)),
            Some(j) => (&f.steps[j].state, dtype(&f.meta.state_dtype_steps)),
        };
        env.put_state(state, dt, &mut obs);
        let step = env.step(a, &mut obs).unwrap();
        assert_eq!(
            step.terminated, rec.terminated,
            "{name} step {k}: terminated"
        );
        assert_eq!(step.truncated, rec.truncated, "{name} step {k}: truncated");
        diffs.add(k, &obs, rec, step.reward, env.current_state());
    }
    eprintln!("{name} one-step: {diffs:?}");
    diffs
}

#[test]
fn fixtures_are_the_expected_tasks() {
    assert_eq!(load("Pendulum-v1.json").meta.env_id, Pendulum::ID);
    assert_eq!(
        load("MountainCarContinuous-v0.json").meta.env_id,
        MountainCarContinuous::ID
    );
    // The variant recordings reach what random in-range actions do not.
    let mc = load("MountainCarContinuous-v0.variant.json");
    assert!(mc.meta.first_terminated.is_some() && mc.meta.first_truncated.is_some());
    assert!(mc.actions.iter().any(|a| a[0].abs() > 1.0));
    assert!(mc.steps.iter().any(|s| s.reward > 90.0));
    let p = load("Pendulum-v1.variant.json");
    assert!(p.actions.iter().any(|a| a[0].abs() > 2.0));
}

#[test]
fn pendulum_trajectory_matches_gymnasium() {
    replay_trajectory::<Pendulum>("Pendulum-v1.json").assert_bitwise("Pendulum-v1");
}

#[test]
fn pendulum_variant_trajectory_matches_gymnasium() {
    // g = 9.81, time limit 50, out-of-range torques.
    replay_trajectory::<Pendulum>("Pendulum-v1.variant.json").assert_bitwise("variant");
}

#[test]
fn pendulum_one_step_matches_gymnasium() {
    for name in ["Pendulum-v1.json", "Pendulum-v1.variant.json"] {
        replay_one_step::<Pendulum>(name).assert_bitwise(name);
    }
}

#[test]
fn mountain_car_trajectory_matches_gymnasium() {
    replay_trajectory::<MountainCarContinuous>("MountainCarContinuous-v0.json")
        .assert_bitwise("MountainCarContinuous-v0");
}

#[test]
fn mountain_car_variant_trajectory_matches_gymnasium() {
    // Goal reached (terminated, +100), clipped actions, speed limit, both walls, time limit 150.
    replay_trajectory::<MountainCarContinuous>("MountainCarContinuous-v0.variant.json")
        .assert_bitwise("variant");
}

#[test]
fn mountain_car_one_step_matches_gymnasium() {
    for name in [
        "MountainCarContinuous-v0.json",
        "MountainCarContinuous-v0.variant.json",
    ] {
        replay_one_step::<MountainCarContinuous>(name).assert_bitwise(name);
    }
}

#[test]
fn mountain_car_float64_state_changes_the_arithmetic() {
    // Gymnasium's state is float32 after a step; carrying on in float64 would drift. The
    // replay must therefore depend on the dtype: stepping the recorded float32 states as if
    // they were float64 must not reproduce every step.
    let f = load("MountainCarContinuous-v0.json");
    let mut env = MountainCarContinuous::default();
    let mut obs = [0.0; 2];
    env.reset(Some(0), &mut obs).unwrap();
    let mut differing = 0;
    for k in 1..f.steps.len() {
        env.set_state(
            [f.steps[k - 1].state[0], f.steps[k - 1].state[1]],
            StateDtype::F64,
            &mut obs,
        )
        .unwrap();
        env.step(&f.actions[k], &mut obs).unwrap();
        differing += usize::from(obs[..] != f.steps[k].obs[..]);
    }
    assert!(differing > 0);
}

// ------------------------------------------------------------------------------------------
// Snapshot / restore

fn actions(n: usize, scale: f64) -> Vec<f64> {
    // Deterministic, varied, some out of range.
    (0..n)
        .map(|i| scale * ((i as f64) * 0.7).sin() * 1.4)
        .collect()
}

fn run<E: Env>(env: &mut E, acts: &[f64]) -> Vec<(Vec<f64>, f64, bool, bool)> {
    let mut obs = vec![0.0; env.obs_dim()];
    acts.iter()
        .map(|&a| {
            let s = env.step(&[a], &mut obs).unwrap();
            (obs.clone(), s.reward, s.terminated, s.truncated)
        })
        .collect()
}

fn check_snapshot_restore<E: Env>(mut a: E, mut b: E, scale: f64) {
    let mut obs = vec![0.0; a.obs_dim()];
    a.reset(Some(3), &mut obs).unwrap();
    let acts = actions(300, scale);
    run(&mut a, &acts[..40]);
    let snap: EnvSnapshot = a.snapshot().unwrap();

    // A snapshot survives serialisation (checkpoints are written as JSON).
    let snap: EnvSnapshot = serde_json::from_str(&serde_json::to_string(&snap).unwrap()).unwrap();
    let expected = run(&mut a, &acts[40..]);
    let mut expected_reset = vec![0.0; a.obs_dim()];
    a.reset(None, &mut expected_reset).unwrap();

    // `b` is in another state (other seed, other steps) before the restore.
    b.reset(Some(77), &mut obs).unwrap();
    run(&mut b, &acts[..5]);
    b.restore(&snap).unwrap();
    let got = run(&mut b, &acts[40..]);
    assert_eq!(got, expected, "continuation after restore");
    // The time limit and the RNG continue too: the next unseeded reset is the same.
    assert!(
        expected.iter().any(|s| s.3),
        "the run reaches the time limit"
    );
    let mut got_reset = vec![0.0; b.obs_dim()];
    b.reset(None, &mut got_reset).unwrap();
    assert_eq!(got_reset, expected_reset, "RNG state restored");
}

#[test]
fn pendulum_snapshot_restore_continues_exactly() {
    check_snapshot_restore(Pendulum::default(), Pendulum::default(), 1.6);
}

#[test]
fn mountain_car_snapshot_restore_continues_exactly() {
    let cfg = MountainCarContinuousConfig::default().with_max_episode_steps(Some(200));
    check_snapshot_restore(
        MountainCarContinuous::new(cfg.clone()).unwrap(),
        MountainCarContinuous::new(cfg).unwrap(),
        1.0,
    );
}

#[test]
fn restore_refuses_foreign_or_damaged_snapshots() {
    let mut p = Pendulum::default();
    let mut m = MountainCarContinuous::default();
    let mut obs3 = [0.0; 3];
    let mut obs2 = [0.0; 2];
    p.reset(Some(1), &mut obs3).unwrap();
    m.reset(Some(1), &mut obs2).unwrap();
    let ps = p.snapshot().unwrap();
    let ms = m.snapshot().unwrap();
    assert!(m.restore(&ps).is_err());
    assert!(p.restore(&ms).is_err());
    let mut bad = ps.clone();
    bad.reals[0] = f64::NAN;
    assert!(p.restore(&bad).is_err());
    let mut bad = ps.clone();
    bad.ints.truncate(4);
    let e = p.restore(&bad).unwrap_err().to_string();
    assert!(e.contains("Pendulum-v1"), "{e}");
    // A failed restore leaves the task as it was.
    assert_eq!(p.snapshot().unwrap(), ps);
}

// ------------------------------------------------------------------------------------------
// Resets, errors, registry

#[test]
fn seeded_resets_are_reproducible_and_in_bounds() {
    let mut env = Pendulum::default();
    let mut a = [0.0; 3];
    let mut b = [0.0; 3];
    env.reset(Some(5), &mut a).unwrap();
    env.reset(Some(5), &mut b).unwrap();
    assert_eq!(a, b);
    env.reset(Some(6), &mut b).unwrap();
    assert_ne!(a, b);
    for seed in 0..200 {
        env.reset(Some(seed), &mut a).unwrap();
        let [th, thdot] = env.state();
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&th));
        assert!((-1.0..1.0).contains(&thdot));
    }

    let mut car = MountainCarContinuous::default();
    let mut o = [0.0; 2];
    for seed in 0..200 {
        car.reset(Some(seed), &mut o).unwrap();
        let [p, v] = car.state();
        assert!((-0.6..-0.4).contains(&p) && v == 0.0, "{p} {v}");
        assert_eq!(car.state_dtype(), StateDtype::F64);
        assert_eq!(o[0], f64::from(p as f32));
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mut env = Pendulum::default();
    let mut obs = [0.0; 3];
    let e = env.step(&[0.0], &mut obs).unwrap_err().to_string();
    assert!(e.contains("reset"), "{e}");
    env.reset(Some(0), &mut obs).unwrap();
    let before = env.state();
    let e = env.step(&[0.0, 1.0], &mut obs).unwrap_err().to_string();
    assert!(e.contains("action") && e.contains('2'), "{e}");
    let e = env.step(&[f64::NAN], &mut obs).unwrap_err().to_string();
    assert!(e.contains("action") && e.contains("NaN"), "{e}");
    let e = env.step(&[1e300], &mut obs).unwrap_err().to_string();
    assert!(e.contains("action"), "{e}");
    let e = env.step(&[0.0], &mut [0.0; 2]).unwrap_err().to_string();
    assert!(e.contains("obs"), "{e}");
    assert!(env.reset(None, &mut [0.0; 4]).is_err());
    assert_eq!(env.state(), before, "failed steps do not move the state");
    assert!(matches!(
        env.step(&[f64::INFINITY], &mut obs),
        Err(Error::Env(_))
    ));

    let mut car = MountainCarContinuous::default();
    let mut o = [0.0; 2];
    car.reset(Some(0), &mut o).unwrap();
    assert!(car.step(&[f64::NEG_INFINITY], &mut o).is_err());
    assert!(car.step(&[], &mut o).is_err());
    assert!(car.step(&[0.5], &mut o).is_ok());
}

#[test]
fn registry_builds_both_tasks_with_settings() {
    assert_eq!(
        classic_ids(),
        &["Pendulum-v1", "MountainCarContinuous-v0"][..]
    );
    for id in classic_ids() {
        let env = make_classic(id, None).unwrap();
        assert_eq!(env.act_dim(), 1);
    }
    let env = make_classic("Pendulum-v1", None).unwrap();
    assert_eq!(env.max_episode_steps(), Some(200));
    assert_eq!(env.obs_dim(), 3);
    let env = make_classic("MountainCarContinuous-v0", None).unwrap();
    assert_eq!(env.max_episode_steps(), Some(999));
    assert_eq!(env.obs_dim(), 2);

    let settings = serde_json::json!({"g": 9.81, "max_episode_steps": 50});
    let factory = classic_factory("Pendulum-v1", Some(&settings)).unwrap();
    let env = factory.make().unwrap();
    assert_eq!(env.max_episode_steps(), Some(50));

    let e = make_classic("Pendulum-v1", Some(&serde_json::json!({"gravity": 1.0})))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("gravity"), "{e}");
    let e = make_classic(
        "Pendulum-v1",
        Some(&serde_json::json!({"max_episode_steps": 0})),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("max_episode_steps"), "{e}");
    let e = make_classic("CartPole-v1", None).err().unwrap().to_string();
    assert!(
        e.contains("CartPole-v1") && e.contains("Pendulum-v1"),
        "{e}"
    );
}

#[test]
fn set_state_refuses_states_beyond_f32() {
    let mut car = MountainCarContinuous::default();
    let mut o = [0.0; 2];
    car.reset(Some(0), &mut o).unwrap();
    let before = car.state();
    assert!(
        car.set_state([1e300, 0.0], StateDtype::F32, &mut o)
            .is_err()
    );
    assert!(
        car.set_state([f64::NAN, 0.0], StateDtype::F64, &mut o)
            .is_err()
    );
    assert_eq!(car.state(), before);
    car.set_state([1e300, 0.0], StateDtype::F64, &mut o)
        .unwrap();
    let mut p = Pendulum::default();
    assert!(p.set_state([0.0, f64::INFINITY], &mut [0.0; 3]).is_err());
}
