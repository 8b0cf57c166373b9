//! Replays every committed reference (Gymnasium 1.4.0 + MuJoCo 3.17.0) in both modes:
//! observations within 1e-12 over all 200 steps, rewards within 1e-6 relative, flags identical.
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use zoac_envs::conformance::{Mode, Reference, SUPPORTED, replay, replay_file};

fn fixture(id: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/{id}.json"))
}

fn check(id: &str) {
    for mode in [Mode::Trajectory, Mode::OneStep] {
        let r = replay_file(&fixture(id), mode).unwrap();
        assert_eq!(r.steps, 200, "{r}");
        assert!(r.passes(1e-12, 1e-6), "{r}\n{:?}", r.flag_mismatches);
    }
}

#[test]
fn inverted_pendulum() {
    check("InvertedPendulum-v5");
}
#[test]
fn inverted_double_pendulum() {
    check("InvertedDoublePendulum-v5");
}
#[test]
fn hopper() {
    check("Hopper-v5");
}
#[test]
fn walker2d() {
    check("Walker2d-v5");
}
#[test]
fn half_cheetah() {
    check("HalfCheetah-v5");
}
#[test]
fn ant() {
    check("Ant-v5");
}
#[test]
fn swimmer() {
    check("Swimmer-v5");
}
#[test]
fn reacher() {
    check("Reacher-v5");
}
#[test]
fn humanoid() {
    check("Humanoid-v5");
}

#[test]
fn pendulum() {
    check("Pendulum-v1");
    check("Pendulum-v1.variant");
}
#[test]
fn mountain_car_continuous() {
    check("MountainCarContinuous-v0");
    check("MountainCarContinuous-v0.variant");
}

#[test]
fn every_supported_task_has_a_fixture() {
    for id in SUPPORTED {
        assert!(fixture(id).is_file(), "missing fixture for {id}");
    }
}

/// The replay must notice a difference: a perturbed reference fails, naming the step.
#[test]
fn replay_detects_a_perturbed_reference() {
    let mut r = Reference::load(&fixture("Hopper-v5")).unwrap();
    r.steps[10].state.obs[3].0 += 1e-9;
    r.steps[20].reward.0 += 1e-3;
    r.steps[30].terminated = !r.steps[30].terminated;
    let rep = replay(&r, Mode::Trajectory).unwrap();
    assert!(!rep.passes(1e-12, 1e-6));
    assert_eq!(rep.obs_worst_step, 10);
    assert!(rep.obs_max_abs > 5e-10 && rep.obs_max_abs < 2e-9);
    assert_eq!(rep.reward_worst_step, 20);
    assert_eq!(rep.flag_mismatches.len(), 1);
    assert_eq!(rep.flag_mismatches[0].step, 30);
    assert_eq!(rep.flag_mismatches[0].flag, "terminated");
}
