//! Behaviour of the MuJoCo tasks beyond conformance: spaces, seeding, bad input, MuJoCo's
//! instability warnings, snapshots, configs and the registry.
#![cfg(feature = "mujoco")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::Arc;
use zoac_core::{Env, EnvFactory};
use zoac_envs::EnvError;
use zoac_envs::mujoco::*;

/// (id, obs dim, act dim, time limit) of Gymnasium v5.
const DIMS: &[(&str, usize, usize, usize)] = &[
    ("InvertedPendulum-v5", 4, 1, 1000),
    ("InvertedDoublePendulum-v5", 9, 1, 1000),
    ("Hopper-v5", 11, 3, 1000),
    ("Walker2d-v5", 17, 6, 1000),
    ("HalfCheetah-v5", 17, 6, 1000),
    ("Ant-v5", 105, 8, 1000),
    ("Swimmer-v5", 8, 2, 1000),
    ("Reacher-v5", 10, 2, 50),
    ("Humanoid-v5", 348, 17, 1000),
];

fn env_err(e: &zoac_core::Error) -> &EnvError {
    match e {
        zoac_core::Error::Env(b) => b.downcast_ref::<EnvError>().expect("an EnvError"),
        other => panic!("not a task error: {other}"),
    }
}

#[test]
fn registry_builds_every_task_with_gymnasium_sizes() {
    for &(id, obs, act, tl) in DIMS {
        let f = zoac_envs::make(id).unwrap();
        let mut env = f.make().unwrap();
        assert_eq!(env.obs_dim(), obs, "{id}");
        assert_eq!(env.act_dim(), act, "{id}");
        assert_eq!(env.max_episode_steps(), Some(tl), "{id}");
        let mut o = vec![0.0; obs];
        env.reset(Some(3), &mut o).unwrap();
        assert!(o.iter().all(|v| v.is_finite()));
        let a = vec![0.0; act];
        let s = env.step(&a, &mut o).unwrap();
        assert!(s.reward.is_finite(), "{id}");
    }
    assert!(zoac_envs::ids().contains(&"Hopper-v5"));
}

#[test]
fn action_space_is_float32_ctrlrange() {
    let env = Humanoid::factory(HumanoidConfig::default())
        .unwrap()
        .make_env()
        .unwrap();
    let s = env.action_space();
    assert_eq!(s.high[0], 0.4f32 as f64);
    assert_eq!(s.low[0], -(0.4f32 as f64));
    let env = InvertedPendulum::factory(Default::default())
        .unwrap()
        .make_env()
        .unwrap();
    assert_eq!(env.action_space().high, vec![3.0]);
}

#[test]
fn instances_share_one_model() {
    let f = Hopper::factory(HopperConfig::default()).unwrap();
    let a = f.make_env().unwrap();
    let b = f.make_env().unwrap();
    assert!(std::ptr::eq(a.data().model(), b.data().model()));
    assert!(Arc::strong_count(f.model()) >= 3);
}

#[test]
fn seeded_resets_reproduce_and_differ_by_seed() {
    let f = Ant::factory(AntConfig::default()).unwrap();
    let (mut a, mut b) = (f.make_env().unwrap(), f.make_env().unwrap());
    let (mut oa, mut ob) = (vec![0.0; 105], vec![0.0; 105]);
    a.reset(Some(42), &mut oa).unwrap();
    b.reset(Some(42), &mut ob).unwrap();
    assert_eq!(oa, ob);
    b.reset(Some(43), &mut ob).unwrap();
    assert_ne!(oa, ob);
    // Unseeded resets continue the stream: the next episode starts elsewhere.
    let first = oa.clone();
    a.reset(None, &mut oa).unwrap();
    assert_ne!(first, oa);
    // Reset obs has zero contact forces (no mj_rnePostConstraint at reset), and the
    // quaternion is left unnormalised.
    assert!(oa[27..].iter().all(|v| *v == 0.0));
    let q = &a.data().qpos()[3..7];
    let norm: f64 = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() > 1e-4, "quaternion norm {norm}");
}

#[test]
fn bad_actions_are_errors_not_crashes() {
    let mut env = Hopper::factory(HopperConfig::default())
        .unwrap()
        .make_env()
        .unwrap();
    let mut o = vec![0.0; 11];
    let e = env.step(&[0.0; 3], &mut o).unwrap_err();
    assert!(matches!(env_err(&e), EnvError::NotReset));
    env.reset(Some(0), &mut o).unwrap();
    let e = env.step(&[0.0; 2], &mut o).unwrap_err();
    assert!(
        matches!(
            env_err(&e),
            EnvError::LengthMismatch {
                name: "action",
                expected: 3,
                got: 2
            }
        ),
        "{e}"
    );
    let e = env.step(&[0.0, f64::NAN, 0.0], &mut o).unwrap_err();
    assert!(
        matches!(
            env_err(&e),
            EnvError::NonFinite {
                what: "action",
                index: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = env.step(&[f64::INFINITY, 0.0, 0.0], &mut o).unwrap_err();
    assert!(
        matches!(
            env_err(&e),
            EnvError::NonFinite {
                what: "action",
                index: 0,
                ..
            }
        ),
        "{e}"
    );
    let mut short = vec![0.0; 5];
    let e = env.step(&[0.0; 3], &mut short).unwrap_err();
    assert!(
        matches!(env_err(&e), EnvError::LengthMismatch { name: "obs", .. }),
        "{e}"
    );
    // The refused actions did not advance the episode.
    assert_eq!(env.elapsed_steps(), 0);
    // Out-of-range actions are allowed (MuJoCo clamps ctrl; the cost uses the raw action).
    let mut env2 = Hopper::factory(HopperConfig::default())
        .unwrap()
        .make_env()
        .unwrap();
    let mut o2 = vec![0.0; 11];
    env.reset(Some(5), &mut o).unwrap();
    env2.reset(Some(5), &mut o2).unwrap();
    let s1 = env.step(&[2.0, -5.0, 0.5], &mut o).unwrap();
    let s2 = env2.step(&[1.0, -1.0, 0.5], &mut o2).unwrap();
    assert_eq!(o, o2);
    assert!(s1.reward < s2.reward);
}

#[test]
fn mujoco_instability_is_reported() {
    let mut env = Hopper::factory(HopperConfig::default())
        .unwrap()
        .make_env()
        .unwrap();
    let mut o = vec![0.0; 11];
    let qpos = env.data().qpos().to_vec();
    let mut qvel = vec![0.0; 6];
    qvel[3] = 1e12; // beyond MuJoCo's 1e10 limit: mj_step warns and resets the data
    env.reset_to(&qpos, &qvel, &mut o).unwrap();
    let e = env.step(&[0.0; 3], &mut o).unwrap_err();
    match env_err(&e) {
        EnvError::MujocoWarning { warning, step, .. } => {
            assert_eq!(*warning, "mjWARN_BADQVEL");
            assert_eq!(*step, 1);
        }
        other => panic!("expected a MuJoCo warning, got {other}"),
    }
    assert!(e.to_string().contains("unstable"), "{e}");
    // No further steps on the state MuJoCo reset behind our back...
    let e = env.step(&[0.0; 3], &mut o).unwrap_err();
    assert!(matches!(env_err(&e), EnvError::NotReset), "{e}");
    // ...after a reset the task works again.
    env.reset(Some(1), &mut o).unwrap();
    env.step(&[0.0; 3], &mut o).unwrap();
}

fn snapshot_continues_bitwise<T: Task>(config: T::Config, n_before: usize, n_after: usize) {
    let f = MujocoFactory::<T>::new(config).unwrap();
    let mut a = f.make_env().unwrap();
    let nu = a.act_dim();
    let mut o = vec![0.0; a.obs_dim()];
    let act = |k: usize| -> Vec<f64> {
        (0..nu)
            .map(|i| ((k * 7 + i * 3) as f64 * 0.37).sin() as f32 as f64)
            .collect()
    };
    a.reset(Some(9), &mut o).unwrap();
    for k in 0..n_before {
        a.step(&act(k), &mut o).unwrap();
    }
    let snap = a.snapshot().unwrap();
    // Restore into a fresh instance that has run a different episode.
    let mut b = f.make_env().unwrap();
    let mut ob = vec![0.0; b.obs_dim()];
    b.reset(Some(1234), &mut ob).unwrap();
    b.step(&act(99), &mut ob).unwrap();
    b.restore(&snap).unwrap();
    for k in n_before..n_before + n_after {
        let sa = a.step(&act(k), &mut o).unwrap();
        let sb = b.step(&act(k), &mut ob).unwrap();
        assert_eq!(o, ob, "{} step {k}", T::ID);
        assert_eq!(
            sa.reward.to_bits(),
            sb.reward.to_bits(),
            "{} step {k}",
            T::ID
        );
        assert_eq!((sa.terminated, sa.truncated), (sb.terminated, sb.truncated));
    }
    assert_eq!(a.elapsed_steps(), b.elapsed_steps());
    // The RNG travelled too: the next unseeded reset is the same.
    a.reset(None, &mut o).unwrap();
    b.reset(None, &mut ob).unwrap();
    assert_eq!(o, ob);
}

#[test]
fn snapshot_restore_continues_bit_identically() {
    snapshot_continues_bitwise::<Hopper>(Default::default(), 7, 30);
    snapshot_continues_bitwise::<Ant>(Default::default(), 11, 30);
    snapshot_continues_bitwise::<Humanoid>(Default::default(), 5, 20);
    snapshot_continues_bitwise::<HalfCheetah>(Default::default(), 9, 20);
    snapshot_continues_bitwise::<Reacher>(
        ReacherConfig {
            max_episode_steps: Some(12),
            ..Default::default()
        },
        8,
        10,
    );
}

#[test]
fn bad_snapshots_are_refused() {
    let mut env = Hopper::factory(HopperConfig::default())
        .unwrap()
        .make_env()
        .unwrap();
    let mut o = vec![0.0; 11];
    env.reset(Some(0), &mut o).unwrap();
    let mut snap = env.snapshot().unwrap();
    snap.reals.pop();
    assert!(env.restore(&snap).is_err());
    let mut snap = env.snapshot().unwrap();
    snap.ints.clear();
    assert!(env.restore(&snap).is_err());
}

#[test]
fn time_limit_truncates_and_stays_truncated() {
    let cfg = SwimmerConfig {
        max_episode_steps: Some(3),
        ..Default::default()
    };
    let mut env = Swimmer::factory(cfg).unwrap().make_env().unwrap();
    let mut o = vec![0.0; 8];
    env.reset(Some(0), &mut o).unwrap();
    let flags: Vec<bool> = (0..5)
        .map(|_| env.step(&[0.1, -0.1], &mut o).unwrap().truncated)
        .collect();
    assert_eq!(flags, vec![false, false, true, true, true]);
    env.reset(None, &mut o).unwrap();
    assert!(!env.step(&[0.1, -0.1], &mut o).unwrap().truncated);
}

#[test]
fn configs_validate_and_round_trip() {
    let bad = HopperConfig {
        healthy_z_range: (1.0, 0.5),
        ..Default::default()
    };
    let e = Hopper::factory(bad).unwrap_err();
    assert!(e.to_string().contains("healthy_z_range"), "{e}");
    for bad in [
        zoac_envs::mujoco::BodyRef::Id(99),
        "no_such_body".into(),
        "tor\0so".into(),
    ] {
        let e = Ant::factory(AntConfig {
            main_body: bad.clone(),
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("main_body"), "{bad:?}: {e}");
    }
    let e = Walker2d::factory(Walker2dConfig {
        frame_skip: 0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("frame_skip"), "{e}");
    // JSON round trip keeps the infinite bound of Hopper's healthy_z_range.
    let c = HopperConfig::default();
    let s = serde_json::to_string(&c).unwrap();
    assert!(s.contains("\"inf\""), "{s}");
    let back: HopperConfig = serde_json::from_str(&s).unwrap();
    assert_eq!(back, c);
    // Registry arguments: partial objects take the defaults; unknown fields are errors.
    let f = zoac_envs::make_with("Hopper-v5", Some(&serde_json::json!({"frame_skip": 2}))).unwrap();
    drop(f);
    let e = zoac_envs::make_with("Hopper-v5", Some(&serde_json::json!({"no_such": 1})))
        .err()
        .unwrap();
    assert!(e.to_string().contains("no_such"), "{e}");
    // A model file that does not exist names the set-up script.
    let e = Hopper::factory(HopperConfig {
        xml_file: "/nonexistent/hopper.xml".into(),
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("setup-mujoco.sh"), "{e}");
}

#[test]
fn non_default_arguments_change_the_task() {
    // exclude_current_positions_from_observation = false adds x (and y) in front.
    let mut env = Hopper::factory(HopperConfig {
        exclude_current_positions_from_observation: false,
        ..Default::default()
    })
    .unwrap()
    .make_env()
    .unwrap();
    assert_eq!(env.obs_dim(), 12);
    let mut o = vec![0.0; 12];
    env.reset(Some(0), &mut o).unwrap();
    assert_eq!(o[0], env.data().qpos()[0]);
    let f = Ant::factory(AntConfig {
        include_cfrc_ext_in_observation: false,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(f.make_env().unwrap().obs_dim(), 27);
    let f = Humanoid::factory(HumanoidConfig {
        include_cinert_in_observation: false,
        include_cvel_in_observation: false,
        include_qfrc_actuator_in_observation: false,
        include_cfrc_ext_in_observation: false,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(f.make_env().unwrap().obs_dim(), 45);
    // terminate_when_unhealthy = false: a fallen hopper keeps going, unpaid.
    let mut env = Hopper::factory(HopperConfig {
        terminate_when_unhealthy: false,
        ..Default::default()
    })
    .unwrap()
    .make_env()
    .unwrap();
    let mut o = vec![0.0; 11];
    env.reset(Some(0), &mut o).unwrap();
    let key = |env: &zoac_envs::mujoco::MujocoEnv<Hopper>, k: &str| {
        let i = env.info_names().iter().position(|n| *n == k).unwrap();
        env.info()[i]
    };
    let mut unpaid = 0;
    for _ in 0..300 {
        let s = env.step(&[1.0, -1.0, 1.0], &mut o).unwrap();
        assert!(!s.terminated);
        // Unhealthy steps pay no healthy reward: the reward is forward + control alone.
        let survive = key(&env, "reward_survive");
        assert!(survive == 0.0 || survive == 1.0, "{survive}");
        if survive == 0.0 {
            unpaid += 1;
            let parts = key(&env, "reward_forward") + key(&env, "reward_ctrl");
            assert_eq!(s.reward, parts);
        }
    }
    assert!(
        unpaid > 100,
        "the hopper was unhealthy on {unpaid} of 300 steps"
    );
}

/// Gymnasium's `main_body: int | str`: the torso by name is the torso by id, step for step, and
/// a config reads either form.
#[test]
fn ant_main_body_by_name_or_id() {
    let run = |body: zoac_envs::mujoco::BodyRef| {
        let mut env = Ant::factory(AntConfig {
            main_body: body,
            ..Default::default()
        })
        .unwrap()
        .make_env()
        .unwrap();
        let mut o = vec![0.0; 105];
        env.reset(Some(3), &mut o).unwrap();
        let mut out = Vec::new();
        for k in 0..30 {
            let a: Vec<f64> = (0..8).map(|i| ((k * 8 + i) as f64 * 0.37).sin()).collect();
            let s = env.step(&a, &mut o).unwrap();
            out.push((s.reward, env.info().to_vec()));
        }
        out
    };
    let by_id = run(1.into());
    assert_eq!(run("torso".into()), by_id);
    // Another body (a foot: body 2, the first leg body, sits at the torso's origin) gives
    // another forward reward.
    assert_ne!(run(13.into()), by_id);
    for (json, want) in [
        (
            r#"{"main_body": "torso"}"#,
            zoac_envs::mujoco::BodyRef::from("torso"),
        ),
        (r#"{"main_body": 1}"#, 1.into()),
    ] {
        let c: AntConfig = serde_json::from_str(json).unwrap();
        assert_eq!(c.main_body, want);
    }
    // serde_json built with `arbitrary_precision` (a downstream crate may turn it on) hands a
    // number over as this one-entry map; a derived untagged enum refused it.
    let ap = serde_json::json!({"main_body": {"$serde_json::private::Number": "1"}});
    let c: AntConfig = serde_json::from_value(ap).unwrap();
    assert_eq!(c.main_body, 1.into());
    // A negative id, a fraction or another map is refused, naming what a body is.
    for bad in [
        serde_json::json!({"main_body": -1}),
        serde_json::json!({"main_body": 1.5}),
        serde_json::json!({"main_body": {"$serde_json::private::Number": "-1"}}),
        serde_json::json!({"main_body": {"id": 1}}),
    ] {
        let e = serde_json::from_value::<AntConfig>(bad.clone()).unwrap_err();
        assert!(e.to_string().contains("body id"), "{bad}: {e}");
    }
}

/// A model's fingerprint is the same however often and from wherever the file is loaded, and
/// changes with any number of the physics; different tasks have different ones.
#[test]
fn fingerprint_follows_the_compiled_model() {
    let print = |xml_file: &str| {
        let config = HopperConfig {
            xml_file: xml_file.into(),
            ..HopperConfig::default()
        };
        Hopper::factory(config)
            .unwrap()
            .make_env()
            .unwrap()
            .fingerprint()
            .unwrap()
    };
    let default = print("hopper.xml");
    assert!(default.starts_with("mjb-fnv1a64:"), "{default}");
    assert_eq!(default.len(), "mjb-fnv1a64:".len() + 16, "{default}");
    assert_eq!(print("hopper.xml"), default);

    let xml = std::fs::read_to_string(assets_dir().unwrap().join("hopper.xml")).unwrap();
    let dir = std::env::temp_dir().join(format!("zoac-fingerprint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("hopper.xml");
    std::fs::write(&copy, &xml).unwrap();
    assert_eq!(print(copy.to_str().unwrap()), default, "a copy elsewhere");

    let changed = xml.replace(r#"timestep="0.002""#, r#"timestep="0.0025""#);
    assert_ne!(changed, xml);
    let other = dir.join("hopper-timestep.xml");
    std::fs::write(&other, &changed).unwrap();
    assert_ne!(print(other.to_str().unwrap()), default, "another timestep");
    std::fs::remove_dir_all(&dir).unwrap();

    let mut seen = std::collections::BTreeSet::new();
    for &(id, ..) in DIMS {
        let env = zoac_envs::make(id).unwrap().make().unwrap();
        let f = env.fingerprint().unwrap();
        assert!(seen.insert(f.clone()), "{id}: {f} repeats another task's");
    }
}
