//! Replays every committed reference (Gymnasium 1.4.0 + MuJoCo 3.17.0) in both modes, bit for
//! bit over all 200 steps: observations, rewards, qpos/qvel after each step, every numeric info
//! value of the reset and of every step; flags identical, our info keys equal to the recorded
//! ones. With a libmujoco other than the wheel's (a user's own build, `ZOAC_OWN_MUJOCO=1`),
//! the one-step mode within 1e-12 / 1e-6 relative.
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use zoac_envs::conformance::{Mode, Reference, SUPPORTED, replay, replay_file};

fn fixture(id: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/{id}.json"))
}

/// Numeric info values in the fixture (reset and steps); every MuJoCo step records its info.
fn recorded_info_values(id: &str) -> usize {
    let r = Reference::load(&fixture(id)).unwrap();
    let steps: usize = r
        .steps
        .iter()
        .map(|s| s.state.info.as_ref().expect("step info").0.len())
        .sum();
    steps + r.init.info.as_ref().map_or(0, |i| i.0.len())
}

/// Whether the linked libmujoco is the Gymnasium wheel's, which `scripts/setup-mujoco.sh`
/// installs (and checks by sha256) under `third_party/`; a user's own MuJoCo build
/// (`MUJOCO_DYNAMIC_LINK_DIR` elsewhere) may differ from it by an ulp.
fn wheel_library() -> bool {
    let Some(dir) = option_env!("MUJOCO_DYNAMIC_LINK_DIR") else {
        return false;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let wheel = root
        .join("third_party/mujoco/lib/libmujoco.so.3.17.0")
        .canonicalize();
    let linked = PathBuf::from(dir)
        .join("libmujoco.so.3.17.0")
        .canonicalize();
    wheel.is_ok() && wheel.ok() == linked.ok()
}

fn check(id: &str) {
    let exact = wheel_library();
    for mode in [Mode::Trajectory, Mode::OneStep] {
        let r = replay_file(&fixture(id), mode).unwrap();
        assert_eq!(r.steps, 200, "{r}");
        if !exact {
            // Another libmujoco build: the spec's §7.3 one-step mode, within an ulp's reach
            // (trajectories from it drift apart over contact-rich steps).
            if mode == Mode::OneStep {
                assert!(r.passes(1e-12, 1e-6), "{r}");
            } else {
                eprintln!("{id}: not the wheel's libmujoco, trajectory mode: {r}");
            }
            continue;
        }
        // The wheel's libmujoco, and rewards that emulate numpy's arithmetic: the spec's
        // §7.2 asks for the bits. Observations, rewards, info values and the qpos/qvel state
        // after every step exactly equal.
        assert!(
            r.passes(0.0, 0.0),
            "{r}\n{:?}\n{:?}",
            r.flag_mismatches,
            r.info_key_mismatches
        );
        assert_eq!(r.state_max_abs, 0.0, "{r}");
        // Gymnasium's info, bit for bit, every recorded value compared.
        assert_eq!(r.info_bit_mismatches, 0, "{r}");
        assert_eq!(r.info_values, recorded_info_values(id), "{r}");
    }
}

/// This machine links the wheel's library (the default set-up), so the exact checks ran.
#[test]
fn the_default_setup_links_the_wheels_library() {
    if std::env::var_os("ZOAC_OWN_MUJOCO").is_none() {
        assert!(
            wheel_library(),
            "MUJOCO_DYNAMIC_LINK_DIR = {:?} is not the wheel's library; set ZOAC_OWN_MUJOCO=1 \
             when that is intended",
            option_env!("MUJOCO_DYNAMIC_LINK_DIR")
        );
    }
}

#[test]
fn inverted_pendulum() {
    check("InvertedPendulum-v5");
    check("InvertedPendulum-v5.variant");
}
#[test]
fn inverted_double_pendulum() {
    check("InvertedDoublePendulum-v5");
    check("InvertedDoublePendulum-v5.variant");
}
#[test]
fn hopper() {
    check("Hopper-v5");
    check("Hopper-v5.variant");
}
#[test]
fn walker2d() {
    check("Walker2d-v5");
    check("Walker2d-v5.variant");
}
#[test]
fn half_cheetah() {
    check("HalfCheetah-v5");
    check("HalfCheetah-v5.variant");
}
#[test]
fn ant() {
    check("Ant-v5");
    check("Ant-v5.variant");
}
#[test]
fn swimmer() {
    check("Swimmer-v5");
    check("Swimmer-v5.variant");
}
#[test]
fn reacher() {
    check("Reacher-v5");
    check("Reacher-v5.variant");
}
#[test]
fn humanoid() {
    check("Humanoid-v5");
    check("Humanoid-v5.variant");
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

/// The info check notices a changed value (by tolerance and by bits), a key we lack and a key
/// the reference lacks, in the step and the reset info.
#[test]
fn replay_detects_a_perturbed_info() {
    let clean = Reference::load(&fixture("Ant-v5")).unwrap();
    let full = replay(&clean, Mode::Trajectory).unwrap();
    assert!(full.info_values > 200 * 9, "{full}");

    let mut r = clean.clone();
    let info = &mut r.steps[40].state.info.as_mut().unwrap().0;
    info.iter_mut().find(|(k, _)| k == "x_velocity").unwrap().1 += 1e-3;
    let rep = replay(&r, Mode::Trajectory).unwrap();
    assert!(!rep.passes(1e-12, 1e-6), "{rep}");
    assert_eq!(
        (rep.info_worst_step, rep.info_worst_key.as_str()),
        (40, "x_velocity")
    );
    assert_eq!(rep.info_bit_mismatches, 1);
    assert!(rep.info_key_mismatches.is_empty());

    // One ulp passes the tolerance but not the bit check.
    let mut r = clean.clone();
    let v = &mut r.init.info.as_mut().unwrap().0[0].1;
    *v = f64::from_bits(v.to_bits() + 1);
    let rep = replay(&r, Mode::OneStep).unwrap();
    assert!(rep.passes(1e-12, 1e-6), "{rep}");
    assert!(rep.reset_info_max_rel > 0.0);
    assert_eq!(rep.info_bit_mismatches, 1);

    let mut r = clean;
    r.steps[50]
        .state
        .info
        .as_mut()
        .unwrap()
        .0
        .retain(|(k, _)| k != "reward_ctrl");
    r.init.info.as_mut().unwrap().0.push(("bogus".into(), 1.0));
    let rep = replay(&r, Mode::Trajectory).unwrap();
    assert!(!rep.passes(1e-12, 1e-6), "{rep}");
    let m: Vec<_> = rep
        .info_key_mismatches
        .iter()
        .map(|m| (m.info, m.key.as_str(), m.ours_only))
        .collect();
    assert_eq!(
        m,
        [("reset", "bogus", false), ("step", "reward_ctrl", true)]
    );
    assert_eq!(rep.info_values, full.info_values - 1);
}
