//! Reset noise against the specification's table (docs: `specs/gymnasium-envs.md` §1.6 and
//! §3.8): which distribution on `qpos` and on `qvel`, at which scale, for every task. The
//! conformance replays load the recorded reset state, so they do not see this; here 400
//! seeded resets per task are compared with the distribution they must come from:
//!
//! * `U(−s, s)`: every deviation within `s`, the largest above `0.97 s`, the standard
//!   deviation `s / √3` within 10 %;
//! * `s · N(0, 1)`: the standard deviation `s` within 10 %, and about a third of the values
//!   beyond `s` (which a uniform never gives).
//!
//! A wrong scale (0.1 for 5e-3), a normal where a uniform belongs (or the reverse), or noise
//! left off a coordinate fails.
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use zoac_core::Env;
use zoac_envs::mujoco::{
    Ant, AntConfig, HalfCheetah, HalfCheetahConfig, Hopper, HopperConfig, Humanoid, HumanoidConfig,
    InvertedDoublePendulum, InvertedDoublePendulumConfig, InvertedPendulum, InvertedPendulumConfig,
    MujocoFactory, Reacher, ReacherConfig, Swimmer, SwimmerConfig, Task, Walker2d, Walker2dConfig,
};

const RESETS: u64 = 400;

#[derive(Clone, Copy, Debug)]
enum Noise {
    Uniform,
    Normal,
}

/// Per reset: `qpos − qpos0` and `qvel`.
fn resets<T: Task>(f: &MujocoFactory<T>) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut env = f.make_env().unwrap();
    let qpos0 = f.model().qpos0().to_vec();
    let mut obs = vec![0.0; env.obs_dim()];
    let (mut dq, mut v) = (Vec::new(), Vec::new());
    for seed in 0..RESETS {
        env.reset(Some(1000 + seed), &mut obs).unwrap();
        let d = env.data();
        dq.push(d.qpos().iter().zip(&qpos0).map(|(q, q0)| q - q0).collect());
        v.push(d.qvel().to_vec());
    }
    (dq, v)
}

/// Checks coordinate `i` of every sample against `noise` at scale `s`.
fn check(what: &str, samples: &[Vec<f64>], cols: std::ops::Range<usize>, noise: Noise, s: f64) {
    for i in cols {
        let x: Vec<f64> = samples.iter().map(|r| r[i]).collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let max = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let beyond = x.iter().filter(|v| v.abs() > s).count() as f64 / n;
        let ctx =
            format!("{what}[{i}]: sd {sd:.3e}, max |x| {max:.3e}, beyond s {beyond:.2}, s {s:e}");
        match noise {
            Noise::Uniform => {
                assert!(max <= s * (1.0 + 1e-12) && max > 0.97 * s, "{ctx}");
                let want = s / 3f64.sqrt();
                assert!((sd / want - 1.0).abs() < 0.1, "{ctx}: want sd {want:.3e}");
            }
            Noise::Normal => {
                assert!((sd / s - 1.0).abs() < 0.1, "{ctx}: want sd {s:e}");
                assert!((0.22..0.42).contains(&beyond), "{ctx}");
            }
        }
    }
}

/// A task whose whole `qpos` and `qvel` get noise of one kind each.
fn whole<T: Task>(name: &str, f: &MujocoFactory<T>, qpos: Noise, qvel: Noise, s: f64) {
    let (dq, v) = resets(f);
    check(&format!("{name} qpos"), &dq, 0..dq[0].len(), qpos, s);
    check(&format!("{name} qvel"), &v, 0..v[0].len(), qvel, s);
}

#[test]
fn reset_noise_follows_the_specification() {
    use Noise::{Normal, Uniform};
    whole(
        "InvertedPendulum",
        &InvertedPendulum::factory(InvertedPendulumConfig::default()).unwrap(),
        Uniform,
        Uniform,
        0.01,
    );
    whole(
        "InvertedDoublePendulum",
        &InvertedDoublePendulum::factory(InvertedDoublePendulumConfig::default()).unwrap(),
        Uniform,
        Normal,
        0.1,
    );
    whole(
        "Hopper",
        &Hopper::factory(HopperConfig::default()).unwrap(),
        Uniform,
        Uniform,
        5e-3,
    );
    whole(
        "Walker2d",
        &Walker2d::factory(Walker2dConfig::default()).unwrap(),
        Uniform,
        Uniform,
        5e-3,
    );
    whole(
        "HalfCheetah",
        &HalfCheetah::factory(HalfCheetahConfig::default()).unwrap(),
        Uniform,
        Normal,
        0.1,
    );
    whole(
        "Ant",
        &Ant::factory(AntConfig::default()).unwrap(),
        Uniform,
        Normal,
        0.1,
    );
    whole(
        "Swimmer",
        &Swimmer::factory(SwimmerConfig::default()).unwrap(),
        Uniform,
        Uniform,
        0.1,
    );
    whole(
        "Humanoid",
        &Humanoid::factory(HumanoidConfig::default()).unwrap(),
        Uniform,
        Uniform,
        1e-2,
    );
    // A non-default scale is the one used.
    whole(
        "Hopper (s = 0.05)",
        &Hopper::factory(HopperConfig {
            reset_noise_scale: 0.05,
            ..HopperConfig::default()
        })
        .unwrap(),
        Uniform,
        Uniform,
        0.05,
    );
}

/// Reacher (§3.8): arm `qpos[0..2] + U(−0.1, 0.1)`, goal `qpos[2..4]` uniform on the disk of
/// radius 0.2 (rejection from the square), arm velocities `U(−0.005, 0.005)`, goal's 0.
#[test]
fn reacher_resets_its_arm_and_draws_its_goal_in_the_disk() {
    let f = Reacher::factory(ReacherConfig::default()).unwrap();
    let (dq, v) = resets(&f);
    check("Reacher arm qpos", &dq, 0..2, Noise::Uniform, 0.1);
    check("Reacher arm qvel", &v, 0..2, Noise::Uniform, 0.005);
    assert!(v.iter().all(|r| r[2] == 0.0 && r[3] == 0.0));
    let qpos0 = f.model().qpos0().to_vec();
    let goals: Vec<(f64, f64)> = dq
        .iter()
        .map(|r| (qpos0[2] + r[2], qpos0[3] + r[3]))
        .collect();
    let radius: Vec<f64> = goals.iter().map(|(x, y)| x.hypot(*y)).collect();
    assert!(radius.iter().all(|&r| r < 0.2), "a goal outside the disk");
    // Uniform on the disk: P(r < 0.1) = 1/4, and the goals reach its edge.
    let inner = radius.iter().filter(|&&r| r < 0.1).count() as f64 / radius.len() as f64;
    assert!((0.18..0.32).contains(&inner), "share within 0.1: {inner}");
    assert!(radius.iter().any(|&r| r > 0.19));
    // Both signs in both coordinates.
    for (k, c) in [(0, "x"), (1, "y")] {
        let pos = goals.iter().filter(|g| [g.0, g.1][k] > 0.0).count() as f64 / goals.len() as f64;
        assert!(
            (0.4..0.6).contains(&pos),
            "goal {c} > 0 in {pos} of the resets"
        );
    }
}
