//! End-to-end tests of the `zoac` binary on the pure-Rust tasks (Pendulum-v1,
//! MountainCarContinuous-v0), so they run in seconds.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::{json, metrics_without_time, run_ok, scratch, zoac};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A small, fast ZOAC config on Pendulum-v1 (1280 steps per iteration).
fn quick_config(dir: &Path, steps: u64, extra_algo: &str) -> PathBuf {
    let p = dir.join("quick.toml");
    std::fs::write(
        &p,
        format!(
            r#"env = "Pendulum-v1"
steps = {steps}
checkpoint_every = 1

[policy]
kind = "linear"

[train]
seed = 3
noise_table_size = 200000
eval_every = 2
eval_episodes = 3

[train.algorithm]
name = "zoac"
{extra_algo}

[train.algorithm.critic]
hidden = [32, 32]
"#
        ),
    )
    .unwrap();
    p
}

/// The mean return `zoac eval` printed.
fn eval_mean(text: &str) -> f64 {
    text.split("mean return ")
        .nth(1)
        .and_then(|t| t.split(',').next())
        .unwrap()
        .parse()
        .unwrap()
}

fn train(config: &Path, out: &Path, extra: &[&str]) -> Output {
    run_ok(
        zoac()
            .arg("train")
            .arg("--config")
            .arg(config)
            .arg("--out")
            .arg(out)
            .arg("--quiet")
            .args(extra),
    )
}

fn final_params(dir: &Path) -> Vec<f64> {
    serde_json::from_value(json(&dir.join("policy_final.json"))["params"].clone()).unwrap()
}

/// `policy_best.json` is the best evaluation within `steps` (the paper's "max return within T
/// steps"): the last iteration overshoots 6000 steps to 6400, and the final evaluation there
/// does not count. Both saved policies say where in the run they come from, and `zoac eval`
/// of the best policy gives that evaluation's return again.
#[test]
fn the_best_policy_is_the_best_evaluation_within_the_steps() {
    let d = scratch("best-within");
    let cfg = quick_config(&d, 6000, "");
    let run = d.join("run");
    // Seed 6: the final evaluation, past the steps, is the best of all (so the rule matters).
    train(&cfg, &run, &["--seed", "6"]);
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let evals: Vec<(u64, u64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let r: Vec<&str> = l.split(',').collect();
            let e = r[4].parse().ok()?;
            Some((r[0].parse().unwrap(), r[1].parse().unwrap(), e))
        })
        .collect();
    // Evaluated at iterations 2 and 4 (2560 and 5120 steps); the run stops at 6400.
    assert_eq!(
        evals.iter().map(|e| e.0).collect::<Vec<_>>(),
        [2, 4],
        "{text}"
    );
    let best = evals
        .iter()
        .copied()
        .fold(evals[0], |b, e| if e.2 > b.2 { e } else { b });
    let s = json(&run.join("summary.json"));
    assert_eq!(s["env_steps"], 6400);
    assert!(s["final_eval_return"].as_f64().unwrap() > best.2, "{s}");
    assert_eq!(s["best_eval_return"].as_f64(), Some(best.2), "{s}");
    assert_eq!(s["best_iteration"], best.0, "{s}");
    assert_eq!(s["best_env_steps"], best.1, "{s}");
    let origin = |f: &str| json(&run.join(f))["origin"].clone();
    let o = origin("policy_best.json");
    assert_eq!(
        (
            o["iteration"].as_u64(),
            o["env_steps"].as_u64(),
            o["eval_return"].as_f64()
        ),
        (Some(best.0), Some(best.1), Some(best.2)),
        "{o}"
    );
    let o = origin("policy_final.json");
    assert_eq!(
        (o["iteration"].as_u64(), o["env_steps"].as_u64()),
        (Some(5), Some(6400))
    );
    assert_eq!(o["eval_return"], s["final_eval_return"]);
    // The saved best policy is the one evaluated: its evaluation gives the same mean.
    let out = run_ok(zoac().arg("eval").arg(&run).arg("--best"));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(&format!(
            "best policy of iteration {}, {} env steps, evaluation return {:.2}",
            best.0, best.1, best.2
        )),
        "{text}"
    );
    let mean = eval_mean(&text);
    assert!((mean - best.2).abs() < 1e-3, "{mean} vs {}", best.2);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn quick_train_writes_the_whole_run_directory() {
    let d = scratch("quick");
    let cfg = quick_config(&d, 6400, "");
    let run = d.join("run");
    train(&cfg, &run, &[]);
    for f in [
        "config.toml",
        "metrics.csv",
        "checkpoint.json",
        "policy_final.json",
        "policy_best.json",
        "summary.json",
    ] {
        assert!(run.join(f).is_file(), "missing {f}");
    }
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "iteration,env_steps,wall_time_s,train_return,eval_return,critic_loss,grad_norm,steps_per_s,\
         value_bias,value_pi,theta_norm,step_norm"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5, "6400 steps at 1280 per iteration");
    let mut prev_norm: Option<f64> = None;
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 12);
        // ‖θ‖ and the step's length: every iteration steps, and ‖θ‖ moves by at most the step.
        let (norm, step): (f64, f64) = (r[10].parse().unwrap(), r[11].parse().unwrap());
        assert!(
            norm.is_finite() && step > 0.0 && step.is_finite(),
            "row {i}: {r:?}"
        );
        if let Some(p) = prev_norm {
            assert!((norm - p).abs() <= step + 1e-12, "row {i}: {r:?}");
        }
        prev_norm = Some(norm);
        assert_eq!(r[0], (i + 1).to_string());
        assert_eq!(r[1], (1280 * (i + 1)).to_string());
        // Evaluated every 2 iterations, empty otherwise.
        assert_eq!(r[4].is_empty(), (i + 1) % 2 != 0, "row {i}: {r:?}");
        // Pendulum's 200-step episodes all end at the time limit, and with γ = 0.99 no state
        // is 459 steps before it: the critic's bias has no state to be measured on.
        assert!(r[8].is_empty() && r[9].is_empty(), "row {i}: {r:?}");
    }
    let s = json(&run.join("summary.json"));
    assert_eq!(s["env_steps"], 6400);
    assert_eq!(s["seed"], 3);
    assert_eq!(s["completed"], true);
    for k in [
        "best_eval_return",
        "final_eval_return",
        "wall_time_s",
        "steps_per_s",
    ] {
        assert!(s[k].as_f64().is_some(), "{k}: {s}");
    }
    assert!(s["versions"]["zoac"].is_string());
    assert!(s["best_eval_return"].as_f64() >= s["final_eval_return"].as_f64());
    // The resolved config reads back and holds the file's values.
    let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(resolved.contains("noise_table_size = 200000"), "{resolved}");
    assert!(resolved.contains("rollout_len = 20"), "{resolved}");

    // `zoac eval` uses the engine's evaluation seeds: its mean is the final evaluation.
    let out = run_ok(zoac().arg("eval").arg(&run));
    let text = String::from_utf8_lossy(&out.stdout);
    let mean = eval_mean(&text);
    let fin = s["final_eval_return"].as_f64().unwrap();
    assert!((mean - fin).abs() < 1e-3, "{mean} vs {fin}");

    // Robustness: the table with its three conditions.
    let out = run_ok(
        zoac()
            .arg("robustness")
            .arg(&run)
            .args(["--trajectories", "12"]),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "(final policy of iteration 5, 6400 env steps, evaluation return ",
        "clean",
        "observation noise σ=0.1",
        "parameter noise σ=0.05",
        "%",
    ] {
        assert!(text.contains(needle), "{text}");
    }

    // Learning curves, SVG and PNG, over two "seeds" of the same label.
    let run2 = d.join("run2");
    train(&cfg, &run2, &["--seed", "4"]);
    for name in ["curves.svg", "curves.png"] {
        let out = d.join(name);
        run_ok(
            zoac()
                .arg("plot")
                .arg(&run)
                .arg(&run2)
                .arg("--out")
                .arg(&out),
        );
        assert!(std::fs::metadata(&out).unwrap().len() > 1000);
    }
    let svg = std::fs::read_to_string(d.join("curves.svg")).unwrap();
    assert!(svg.contains("Pendulum-v1 linear zoac (n=2)"));
    // Another column; one these runs have no value of; one that does not exist.
    let out = d.join("loss.svg");
    run_ok(
        zoac()
            .arg("plot")
            .arg(&run)
            .args(["--metric", "critic_loss", "--out"])
            .arg(&out),
    );
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("critic loss")
    );
    for (metric, needle) in [
        ("value_bias", "no `value_bias` value"),
        ("loss", "--metric"),
    ] {
        let o = zoac()
            .arg("plot")
            .arg(&run)
            .args(["--metric", metric, "--out"])
            .arg(d.join("x.svg"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{metric}: {err}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// The rows `zoac robustness` printed: condition name -> (mean, std, relative drop), as printed.
fn robustness_rows(text: &str) -> Vec<(String, String, String, String)> {
    let names = ["clean", "observation noise σ=", "parameter noise σ="];
    text.lines()
        .filter_map(|l| {
            let name = names.iter().find(|n| l.starts_with(**n))?;
            // The name is padded to 28 characters; its level (e.g. "0.05") ends at a space.
            let (name, rest) = l.split_at(l[name.len()..].find(' ')? + name.len());
            let cells: Vec<&str> = rest.split_whitespace().collect();
            let [mean, std, drop @ ..] = cells.as_slice() else {
                return None;
            };
            Some((
                name.to_string(),
                (*mean).to_string(),
                (*std).to_string(),
                drop.join(" "),
            ))
        })
        .collect()
}

/// Mean and population std of `n` episodes of `run`'s final policy on Pendulum-v1, replayed
/// through the library without `run_episode` along `zoac robustness`'s documented seed stream
/// (zoac-cli/src/evaluate.rs): episode `i` resets with `derive_seed(seed, EvalNoise, 0, i, 0)`;
/// its observation noise (on the normalized observation, every step) comes from
/// `rng_for(seed, EvalNoise, 1, i, 0)`, its parameter noise (every parameter, once) from
/// `rng_for(seed, EvalNoise, 2, i, 0)`.
fn replay_robustness(run: &Path, seed: u64, n: u64, obs_std: f64, param_std: f64) -> (f64, f64) {
    use zoac_core::seed::{Stream, derive_seed, rng_for};
    let gauss = rand_distr::StandardNormal;
    let saved = zoac_policies::SavedPolicy::load(run.join("policy_final.json")).unwrap();
    let mut policy = saved.to_policy().unwrap();
    let mut env = zoac_envs::make("Pendulum-v1").unwrap().make().unwrap();
    let max_steps = env.max_episode_steps().unwrap();
    let (mut raw, mut x) = (vec![0.0; env.obs_dim()], vec![0.0; env.obs_dim()]);
    let mut a = vec![0.0; env.act_dim()];
    let mut rets = Vec::new();
    for i in 0..n {
        if param_std > 0.0 {
            let mut rng = rng_for(seed, Stream::EvalNoise, 2, i, 0);
            let noisy: Vec<f64> = saved
                .params
                .iter()
                .map(|t| {
                    let z: f64 = rand::RngExt::sample(&mut rng, gauss);
                    t + param_std * z
                })
                .collect();
            policy.set_params(&noisy).unwrap();
        }
        let mut rng = rng_for(seed, Stream::EvalNoise, 1, i, 0);
        env.reset(
            Some(derive_seed(seed, Stream::EvalNoise, 0, i, 0)),
            &mut raw,
        )
        .unwrap();
        policy.reset();
        let mut ret = 0.0;
        for _ in 0..max_steps {
            saved.normalizer.normalize(&raw, &mut x).unwrap();
            if obs_std > 0.0 {
                for v in &mut x {
                    let z: f64 = rand::RngExt::sample(&mut rng, gauss);
                    *v += obs_std * z;
                }
            }
            policy.act(&x, &mut a).unwrap();
            let st = env.step(&a, &mut raw).unwrap();
            ret += st.reward;
            if st.done() {
                break;
            }
        }
        rets.push(ret);
    }
    let m = rets.iter().sum::<f64>() / rets.len() as f64;
    let v = rets.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / rets.len() as f64;
    (m, v.sqrt())
}

/// `zoac robustness`'s numbers (Tables 2 and 4), not only its labels: with zero noise levels the
/// two noisy rows are the clean row (drop 0.00 %); with the default levels (observation σ = 0.1,
/// parameter σ = 0.05) both differ from the clean row, and each of the three rows is what an
/// independent replay through the library gives with the documented seed streams. Catches noise
/// that is dropped on the way (observation noise in `run_episode`, parameter noise in
/// `evaluate.rs`) and a changed seed stream.
#[test]
fn robustness_rows_are_the_clean_row_without_noise_and_the_replayed_episodes_with_it() {
    let d = scratch("robustness-numbers");
    let cfg = quick_config(&d, 2560, "");
    let run = d.join("run");
    train(&cfg, &run, &[]);
    let seed = json(&run.join("summary.json"))["seed"].as_u64().unwrap();
    let n = 16;
    let robustness = |extra: &[&str]| {
        let out = run_ok(
            zoac()
                .arg("robustness")
                .arg(&run)
                .args(["--trajectories", &n.to_string()])
                .args(extra),
        );
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let rows = robustness_rows(&text);
        assert_eq!(rows.len(), 3, "{text}");
        (rows, text)
    };

    // No noise: every row is the clean row.
    let (rows, text) = robustness(&["--obs-noise", "0", "--param-noise", "0"]);
    let names: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(
        names,
        ["clean", "observation noise σ=0", "parameter noise σ=0"],
        "{text}"
    );
    let clean = &rows[0];
    assert_eq!(clean.3, "—", "{text}");
    for r in &rows[1..] {
        assert_eq!((&r.1, &r.2), (&clean.1, &clean.2), "{text}");
        assert_eq!(r.3, "0.00 %", "{text}");
    }

    // The default noise levels: both noisy rows differ from the clean one and are the replay's.
    let (rows, text) = robustness(&[]);
    let names: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(
        names,
        ["clean", "observation noise σ=0.1", "parameter noise σ=0.05"],
        "{text}"
    );
    assert_eq!((&rows[0].1, &rows[0].2), (&clean.1, &clean.2), "{text}");
    for r in &rows[1..] {
        assert_ne!(r.1, clean.1, "{}: no effect on the mean\n{text}", r.0);
        assert_ne!(r.2, clean.2, "{}: no effect on the std\n{text}", r.0);
    }
    let replayed = [(0.0, 0.0), (0.1, 0.0), (0.0, 0.05)]
        .map(|(obs, param)| replay_robustness(&run, seed, n, obs, param));
    let clean_m = replayed[0].0;
    for (i, (r, (m, s))) in rows.iter().zip(replayed).enumerate() {
        let drop = if i == 0 {
            "—".to_string()
        } else {
            format!("{:.2} %", 100.0 * (clean_m - m) / clean_m.abs())
        };
        assert_eq!(
            (r.1.clone(), r.2.clone(), r.3.clone()),
            (format!("{m:.2}"), format!("{s:.2}"), drop),
            "{}: printed vs replayed\n{text}",
            r.0
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

/// `zoac train --eval-episodes 5 --checkpoint-every 4` overrides the config file's 3 and 1: the
/// resolved config (config.toml, run.json) and the summary hold them, each evaluation and
/// `zoac eval`'s default count are 5 episodes (and `zoac eval` gives the final evaluation
/// again), and while the 10 iterations run, `checkpoint.json` only ever holds iterations 4 and 8
/// (then the final 10).
#[test]
fn eval_episodes_and_checkpoint_every_flags_override_the_config() {
    let d = scratch("train-flags");
    let cfg = quick_config(&d, 12_800, "");
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(text.contains("checkpoint_every = 1") && text.contains("eval_episodes = 3"));
    let run = d.join("run");
    let mut child = zoac()
        .arg("train")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&run)
        .args(["--quiet", "--eval-episodes", "5", "--checkpoint-every", "4"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let ckpt = run.join("checkpoint.json");
    let mut seen = Vec::new();
    let t0 = Instant::now();
    let status = loop {
        if let Ok(text) = std::fs::read_to_string(&ckpt)
            && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
            && let Some(it) = v["iteration"].as_u64()
            && seen.last() != Some(&it)
        {
            seen.push(it);
        }
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "the run hangs");
        std::thread::sleep(Duration::from_millis(2));
    };
    if !status.success() {
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        panic!("{status}: {err}");
    }
    // The effects first: checkpoints every 4 iterations during the run, and one at its end;
    // evaluations of 5 episodes.
    assert_eq!(json(&ckpt)["iteration"], 10);
    assert!(
        seen.iter().all(|&i| i % 4 == 0 || i == 10),
        "checkpoints seen at iterations {seen:?}"
    );
    let s = json(&run.join("summary.json"));
    assert_eq!(s["iterations"], 10, "{s}");
    assert_eq!(s["eval_episodes"], 5, "{s}");
    // The resolved config says so.
    let resolved = json(&run.join("run.json"));
    assert_eq!(resolved["train"]["eval_episodes"], 5, "{resolved}");
    assert_eq!(resolved["checkpoint_every"], 4, "{resolved}");
    let toml = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(toml.contains("checkpoint_every = 4"), "{toml}");
    assert!(toml.contains("eval_episodes = 5"), "{toml}");
    // `zoac eval` takes the run's 5 episodes and gives its final evaluation again.
    let out = run_ok(zoac().arg("eval").arg(&run));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(": 5 episodes, mean return "), "{text}");
    let fin = s["final_eval_return"].as_f64().unwrap();
    assert!((eval_mean(&text) - fin).abs() < 1e-3, "{text} vs {fin}");
    // With 3 episodes (the file's), the mean is another one.
    let out = run_ok(zoac().arg("eval").arg(&run).args(["--episodes", "3"]));
    let three = eval_mean(&String::from_utf8_lossy(&out.stdout));
    assert!((three - fin).abs() > 1e-3, "{three} vs {fin}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn same_seed_same_metrics_and_threads_do_not_matter() {
    let d = scratch("determinism");
    let cfg = quick_config(&d, 5120, "");
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    train(&cfg, &a, &["--threads", "1"]);
    train(&cfg, &b, &["--threads", "1"]);
    train(&cfg, &c, &["--threads", "2"]);
    let ma = metrics_without_time(&a);
    assert_eq!(ma.len(), 4);
    assert_eq!(ma, metrics_without_time(&b), "same seed, same metrics");
    assert_eq!(ma, metrics_without_time(&c), "--threads 1 vs 2");
    assert_eq!(final_params(&a), final_params(&b));
    assert_eq!(final_params(&a), final_params(&c));
    // Another seed gives another run (the comparison above can fail).
    let e = d.join("e");
    train(&cfg, &e, &["--seed", "9"]);
    assert_ne!(final_params(&a), final_params(&e));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn kill_9_then_resume_ends_with_the_same_parameters() {
    let d = scratch("resume");
    // 100 iterations; a checkpoint after each.
    let cfg = quick_config(&d, 128_000, "");
    let full = d.join("full");
    train(&cfg, &full, &[]);

    let killed = d.join("killed");
    let mut child = zoac()
        .arg("train")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&killed)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ckpt = killed.join("checkpoint.json");
    let t0 = Instant::now();
    // Wait for a checkpoint past the third iteration, then kill -9.
    loop {
        if let Ok(text) = std::fs::read_to_string(&ckpt)
            && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
            && v["iteration"].as_u64().unwrap_or(0) >= 3
        {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at = json(&ckpt)["iteration"].as_u64().unwrap();
    assert!(at < 100, "the run finished before it was killed");
    assert!(!killed.join("summary.json").exists());

    run_ok(
        zoac()
            .arg("train")
            .arg("--resume")
            .arg(&killed)
            .arg("--quiet"),
    );
    assert_eq!(final_params(&killed), final_params(&full));
    // No duplicated or missing rows either.
    assert_eq!(metrics_without_time(&killed), metrics_without_time(&full));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn ctrl_c_checkpoints_and_exits_cleanly() {
    let d = scratch("sigint");
    let cfg = quick_config(&d, 1_000_000, "");
    let run = d.join("run");
    let child = zoac()
        .arg("train")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&run)
        .arg("--quiet")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !run.join("checkpoint.json").exists() {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // 130, as a shell reports SIGINT: a script running several trainings stops here.
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("--resume"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    let s = json(&run.join("summary.json"));
    assert_eq!(s["completed"], false);
    let it = json(&run.join("checkpoint.json"))["iteration"]
        .as_u64()
        .unwrap();
    assert_eq!(Some(it), s["iterations"].as_u64());
    assert!(s["env_steps"].as_u64().unwrap() < 1_000_000);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn resume_keeps_a_new_budget_and_refuses_a_changed_run() {
    let d = scratch("resume-budget");
    let cfg = quick_config(&d, 2560, "");
    let run = d.join("run");
    train(&cfg, &run, &[]);
    // A larger budget given on --resume is the run's from then on.
    run_ok(
        zoac()
            .args(["train", "--quiet", "--steps", "5120", "--resume"])
            .arg(&run),
    );
    let toml = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(toml.contains("steps = 5120"), "{toml}");
    assert_eq!(json(&run.join("summary.json"))["env_steps"], 5120);
    // So a plain --resume later has nothing left to do and keeps 5120.
    run_ok(zoac().args(["train", "--quiet", "--resume"]).arg(&run));
    assert_eq!(json(&run.join("summary.json"))["env_steps"], 5120);
    // `zoac train --quiet ARGS --resume run`, which must fail: its stderr.
    let refused = |args: &[&str]| {
        let out = zoac()
            .args(["train", "--quiet"])
            .args(args)
            .arg("--resume")
            .arg(&run)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    // A budget below the steps done is refused, and the run's files stay as they were.
    let summary = std::fs::read_to_string(run.join("summary.json")).unwrap();
    let err = refused(&["--steps", "2560"]);
    assert!(
        err.contains("--steps") && err.contains("2560") && err.contains("5120 env steps"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(run.join("config.toml")).unwrap(),
        toml
    );
    assert_eq!(
        std::fs::read_to_string(run.join("summary.json")).unwrap(),
        summary
    );
    // A setting that cannot change on --resume is named with its value.
    let err = refused(&["--seed", "7"]);
    assert!(err.contains("`--seed` = 7"), "{err}");
    // Editing the controller (same parameter count) of a run is refused, naming the key.
    let edited = toml
        .replace("kind = \"linear\"", "kind = \"toeplitz\"")
        .replace("bias = false\n", "");
    assert_ne!(edited, toml);
    std::fs::write(run.join("config.toml"), edited).unwrap();
    let err = refused(&["--steps", "7680"]);
    assert!(
        err.contains("policy.kind") && err.contains("toeplitz"),
        "{err}"
    );
    // A changed [train] setting names the setting.
    std::fs::write(run.join("config.toml"), &toml).unwrap();
    std::fs::remove_file(run.join("run.json")).unwrap();
    let changed = toml.replace("eval_episodes = 3", "eval_episodes = 4");
    assert_ne!(changed, toml);
    std::fs::write(run.join("config.toml"), changed).unwrap();
    let err = refused(&[]);
    assert!(err.contains("train.eval_episodes"), "{err}");
    // An absurd episode count is refused, not a capacity-overflow panic.
    let out = zoac()
        .args(["eval", "--episodes", "4611686018427387904"])
        .arg(&run)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("episodes"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn several_seeds_check_every_directory_before_training() {
    let d = scratch("seeds-occupied");
    let cfg = quick_config(&d, 2560, "");
    let out = d.join("multi");
    train(&cfg, &out.join("seed2"), &[]);
    let res = zoac()
        .args(["train", "--quiet", "--seeds", "1,2", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success());
    assert!(
        err.contains("seed2") && err.contains("already holds a run"),
        "{err}"
    );
    assert!(
        !out.join("seed1").exists(),
        "seed 1 must not have trained first"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn several_seeds_make_one_directory_each() {
    let d = scratch("seeds");
    let cfg = quick_config(&d, 2560, "");
    let out = d.join("multi");
    train(&cfg, &out, &["--seeds", "1,2"]);
    for s in [1, 2] {
        let summary = json(&out.join(format!("seed{s}")).join("summary.json"));
        assert_eq!(summary["seed"], s);
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn es_and_ars_run_from_flags() {
    let d = scratch("algos");
    let cfg = quick_config(&d, 3000, "");
    for algo in ["es", "ars"] {
        let run = d.join(algo);
        train(&cfg, &run, &["--algo", algo]);
        let s = json(&run.join("summary.json"));
        assert_eq!(s["algorithm"], algo);
        assert!(s["env_steps"].as_u64().unwrap() >= 3000);
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn plot_policy_draws_mountain_car() {
    let d = scratch("mcc");
    let cfg = d.join("mcc.toml");
    std::fs::write(
        &cfg,
        r#"env = "MountainCarContinuous-v0"
steps = 2560
[policy]
kind = "linear"
bias = true
[train]
noise_table_size = 200000
eval_every = 1
eval_episodes = 2
[train.algorithm]
name = "zoac"
sigma = 0.1
[train.algorithm.critic]
hidden = [16]
"#,
    )
    .unwrap();
    let run = d.join("run");
    train(&cfg, &run, &[]);
    for name in ["map.png", "map.svg"] {
        let out = d.join(name);
        run_ok(
            zoac()
                .arg("plot-policy")
                .arg(&run)
                .arg("--out")
                .arg(&out)
                .args(["--trajectories", "2"]),
        );
        assert!(std::fs::metadata(&out).unwrap().len() > 1000);
    }
    // Pendulum has three observations: refused with one line.
    let pend = d.join("pend");
    train(&quick_config(&d, 1280, ""), &pend, &[]);
    let out = zoac()
        .arg("plot-policy")
        .arg(&pend)
        .arg("--out")
        .arg(d.join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("two"));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_task_without_a_config_trains_with_its_papers_settings() {
    // --env and --policy without --config start from the task's config (built in).
    let out = run_ok(zoac().args([
        "train",
        "--env",
        "HalfCheetah-v5",
        "--policy",
        "mlp",
        "--dry-run",
    ]));
    let text = String::from_utf8_lossy(&out.stdout);
    let want = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/zoac-halfcheetah-neural.toml"),
    )
    .unwrap();
    for key in [
        "workers = 8",
        "sigma = 0.06",
        "layer_norm = true",
        "minibatches = 12",
    ] {
        assert!(want.contains(key), "{key} not in the config file");
        assert!(text.contains(key), "{key} not in\n{text}");
    }
}

#[test]
fn inspect_and_list() {
    let out = run_ok(zoac().args([
        "inspect",
        "--env",
        "Pendulum-v1",
        "--policy",
        "mlp",
        "--hidden",
        "64,64",
    ]));
    let text = String::from_utf8_lossy(&out.stdout);
    // (3 + 1)·64 + 65·64 + 65·1.
    assert!(text.contains("parameters         4481"), "{text}");
    assert!(text.contains("observation size   3"), "{text}");
    assert!(text.contains("action size        1"), "{text}");
    let out = run_ok(zoac().args(["inspect", "--env", "Pendulum-v1", "--policy", "toeplitz"]));
    assert!(String::from_utf8_lossy(&out.stdout).contains("parameters         3"));
    let out = run_ok(zoac().arg("list"));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "Pendulum-v1",
        "MountainCarContinuous-v0",
        "quantized-mlp",
        "decision-table",
        "ars",
    ] {
        assert!(text.contains(needle), "{text}");
    }
}

/// A run directory for `zoac plot`: the config `zoac train ARGS` resolves (`--dry-run`) and a
/// `metrics.csv` of evaluations at 1000, 2000 and 3000 steps.
fn plot_run(dir: &Path, name: &str, train_args: &[&str], returns: [f64; 3]) -> PathBuf {
    let run = dir.join(name);
    std::fs::create_dir_all(&run).unwrap();
    let out = run_ok(zoac().args(["train", "--dry-run"]).args(train_args));
    std::fs::write(run.join("config.toml"), &out.stdout).unwrap();
    let rows: String = returns
        .iter()
        .enumerate()
        .map(|(i, r)| format!("{},{},0.1,0,{r},,0,1,,\n", i + 1, 1000 * (i + 1)))
        .collect();
    std::fs::write(
        run.join("metrics.csv"),
        format!(
            "iteration,env_steps,wall_time_s,train_return,eval_return,critic_loss,grad_norm,\
             steps_per_s,value_bias,value_pi\n{rows}"
        ),
    )
    .unwrap();
    run
}

/// Runs `zoac plot ARGS --out curves.svg` in `dir`: the SVG and stderr.
fn plot_svg(dir: &Path, args: &[&Path]) -> (String, String) {
    let out = run_ok(
        zoac()
            .current_dir(dir)
            .arg("plot")
            .args(args)
            .args(["--out", "curves.svg"]),
    );
    (
        std::fs::read_to_string(dir.join("curves.svg")).unwrap(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs are one curve only when their resolved configs agree but for the seed, the budget,
/// checkpoints and the evaluation's settings; curves that would share a label are told apart
/// by their settings; a seed given twice is warned about. CSV rows keep their file-name labels.
#[test]
fn plot_draws_one_curve_per_config() {
    let d = scratch("plot-configs");
    let ip = ["--env", "InvertedPendulum-v5", "--seed"];
    let args = |seed: &'static str, more: &[&'static str]| {
        let mut a: Vec<&str> = ip.to_vec();
        a.push(seed);
        a.extend_from_slice(more);
        a
    };
    let small = plot_run(
        &d,
        "small",
        &args("0", &["--policy", "mlp:8"]),
        [1.0, 2.0, 3.0],
    );
    let large = plot_run(
        &d,
        "large",
        &args("0", &["--policy", "mlp:32"]),
        [1.0, 5.0, 9.0],
    );
    // Another seed of the small network, with another budget and evaluation spacing.
    let small1 = plot_run(
        &d,
        "small1",
        &args(
            "1",
            &[
                "--policy",
                "mlp:8",
                "--steps",
                "5000",
                "--eval-every",
                "3",
                "--eval-episodes",
                "4",
                "--checkpoint-every",
                "2",
            ],
        ),
        [2.0, 3.0, 4.0],
    );
    let (svg, err) = plot_svg(&d, &[&small, &large, &small1]);
    assert!(
        svg.contains("\nInvertedPendulum-v5 mlp zoac (hidden=[8]) (n=2)\n"),
        "{svg}"
    );
    assert!(
        svg.contains("\nInvertedPendulum-v5 mlp zoac (hidden=[32]) (n=1)\n"),
        "{svg}"
    );
    assert!(!svg.contains("mlp zoac (n="), "{svg}");
    assert!(!err.contains("warning"), "{err}");
    // One config, one label: no settings appended.
    let (svg, _) = plot_svg(&d, &[&small, &small1]);
    assert!(
        svg.contains("\nInvertedPendulum-v5 mlp zoac (n=2)\n"),
        "{svg}"
    );
    // A seed twice in one curve is no independent trial.
    let again = d.join("again");
    std::fs::create_dir_all(&again).unwrap();
    for f in ["config.toml", "metrics.csv"] {
        std::fs::copy(small.join(f), again.join(f)).unwrap();
    }
    let (svg, err) = plot_svg(&d, &[&small, &again, &large]);
    assert!(svg.contains("(hidden=[8]) (n=2)"), "{svg}");
    assert!(
        err.contains("warning: `InvertedPendulum-v5 mlp zoac (hidden=[8])` holds seed 0 twice")
            && err.contains("again"),
        "{err}"
    );
    // Seed 0 of the small and of the large network are in different curves: no warning.
    let (_, err) = plot_svg(&d, &[&small, &large]);
    assert!(!err.contains("warning"), "{err}");
    // --label-by-dir: directory names, still one curve per config.
    let v0 = plot_run(
        &d,
        "v-seed0",
        &args("0", &["--policy", "mlp:8"]),
        [1.0, 2.0, 3.0],
    );
    let v1 = plot_run(
        &d,
        "v-seed1",
        &args("1", &["--policy", "mlp:8"]),
        [2.0, 2.0, 3.0],
    );
    let v2 = plot_run(
        &d,
        "v-seed2",
        &args("2", &["--policy", "mlp:32"]),
        [2.0, 2.0, 3.0],
    );
    let label_by_dir = |runs: &[&Path]| {
        let out = run_ok(zoac().current_dir(&d).arg("plot").args(runs).args([
            "--label-by-dir",
            "--out",
            "dirs.svg",
        ]));
        assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
        std::fs::read_to_string(d.join("dirs.svg")).unwrap()
    };
    let svg = label_by_dir(&[&v0, &v1, &small]);
    assert!(
        svg.contains("\nv (n=2)\n") && svg.contains("\nsmall (n=1)\n"),
        "{svg}"
    );
    let svg = label_by_dir(&[&v0, &v1, &v2]);
    assert!(
        svg.contains("\nv (hidden=[8]) (n=2)\n") && svg.contains("\nv (hidden=[32]) (n=1)\n"),
        "{svg}"
    );
    // Committed CSV rows: labelled by file name without `-seed<k>`, grouped by label.
    let table1 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results/table1");
    let csvs: Vec<PathBuf> = (0..5)
        .map(|k| table1.join(format!("ars-hopper-seed{k}.csv")))
        .collect();
    let refs: Vec<&Path> = csvs.iter().map(PathBuf::as_path).collect();
    let (svg, err) = plot_svg(&d, &refs);
    assert!(svg.contains("\nars-hopper (n=5)\n"), "{svg}");
    assert!(!err.contains("warning"), "{err}");
    // The same file twice is one seed twice.
    let (svg, err) = plot_svg(&d, &[refs[0], refs[1], refs[0]]);
    assert!(svg.contains("\nars-hopper (n=3)\n"), "{svg}");
    assert!(err.contains("holds seed 0 twice"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

/// An output file in a folder that does not exist is refused by name before anything is drawn
/// (the backends' own error named neither).
#[test]
fn plot_into_a_missing_folder_names_it() {
    let d = scratch("plot-nodir");
    let run = plot_run(
        &d,
        "run",
        &["--env", "Pendulum-v1", "--seed", "0"],
        [1.0, 2.0, 3.0],
    );
    let run = run.to_str().unwrap();
    for name in ["a.png", "a.svg"] {
        bad(
            &d,
            &["plot", run, "--out", &format!("nodir/{name}")],
            &format!("invalid setting `--out` = nodir/{name}: its folder nodir does not exist"),
        );
    }
    std::fs::write(d.join("file"), "").unwrap();
    bad(
        &d,
        &["plot", run, "--out", "file/a.png"],
        "file is not a folder",
    );
    assert!(!d.join("nodir").exists());
    // plot-policy checks the same before it loads the run.
    bad(
        &d,
        &["plot-policy", run, "--out", "nodir/map.svg"],
        "its folder nodir does not exist",
    );
    // A file name without a folder is in the working directory.
    run_ok(zoac().current_dir(&d).args(["plot", run, "--out", "a.svg"]));
    assert!(d.join("a.svg").is_file());
    std::fs::remove_dir_all(&d).ok();
}

/// Runs `zoac` with `args` in `dir`; expects a failure with exactly one line on stderr that
/// contains `needle` and no panic.
fn bad(dir: &Path, args: &[&str], needle: &str) {
    let out = zoac().current_dir(dir).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(
        !err.contains("panicked") && !err.contains("backtrace"),
        "{err}"
    );
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line:\n{err}"
    );
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
}

#[test]
fn bad_input_gives_one_clear_line() {
    let d = scratch("bad");
    let w = |name: &str, text: &str| {
        std::fs::write(d.join(name), text).unwrap();
        name.to_string()
    };
    let neg = w(
        "neg.toml",
        "env = \"Pendulum-v1\"\n[train.algorithm]\nname = \"zoac\"\nsigma = -0.1\n",
    );
    bad(
        &d,
        &["train", "--config", &neg],
        "invalid setting `sigma` = -0.1: must be finite and > 0",
    );
    let unk = w("unk.toml", "env = \"Pendulum-v1\"\nstepz = 10\n");
    bad(&d, &["train", "--config", &unk], "unknown field `stepz`");
    let nested = w(
        "nested.toml",
        "env = \"Pendulum-v1\"\n[train.algorithm]\nname = \"zoac\"\nsigmaa = 0.1\n",
    );
    bad(&d, &["train", "--config", &nested], "sigmaa");
    // Settings only the trainer can judge (they need the policy) fail in --dry-run too.
    let short = w(
        "short.toml",
        "env = \"Pendulum-v1\"\n[train]\nnoise_table_size = 2\n",
    );
    bad(
        &d,
        &["train", "--dry-run", "--config", &short],
        "`noise_table_size` = 2",
    );
    let many = w(
        "many.toml",
        "env = \"Pendulum-v1\"\n[train.algorithm]\nname = \"zoac\"\nworkers = 1000000000\n",
    );
    bad(
        &d,
        &["train", "--dry-run", "--config", &many],
        "`workers` = 1000000000",
    );
    let ty = w("type.toml", "env = \"Pendulum-v1\"\nsteps = \"lots\"\n");
    bad(&d, &["train", "--config", &ty], "invalid type");
    let syntax = w("syntax.toml", "env = \"Pendulum-v1\n");
    bad(&d, &["train", "--config", &syntax], "syntax.toml");
    bad(&d, &["train", "--config", "missing.toml"], "missing.toml");
    bad(
        &d,
        &["train", "--env", "NoSuchTask-v0"],
        "unknown task id `NoSuchTask-v0`",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--algo", "sgd"],
        "sgd",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--threads", "0"],
        "--threads",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--threads", "two"],
        "two",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--steps", "0"],
        "`steps` = 0",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--policy", "transformer"],
        "transformer",
    );
    bad(
        &d,
        &["train", "--env", "Pendulum-v1", "--policy", "mlp:64,x"],
        "mlp:64,x",
    );
    let unfit = w(
        "unfit.toml",
        "env = \"Pendulum-v1\"\n[policy]\nkind = \"decision-table\"\ninputs = [{ obs = 7, thresholds = [0.0] }]\n",
    );
    bad(
        &d,
        &["train", "--config", &unfit],
        "cannot be built for the task (3 observations, 1 action): invalid policy setting \
         `inputs.obs` = 7: observation index out of range",
    );
    // A setting wrong on any task names itself, beside the task.
    bad(
        &d,
        &["train", "--env=Pendulum-v1", "--policy=mlp:0", "--dry-run"],
        "invalid policy setting `hidden` = 0",
    );
    bad(
        &d,
        &[
            "inspect",
            "--env",
            "Pendulum-v1",
            "--policy",
            "mlp",
            "--hidden",
            "64,x",
        ],
        "--hidden",
    );
    bad(
        &d,
        &[
            "inspect",
            "--env",
            "Pendulum-v1",
            "--policy",
            "linear",
            "--hidden",
            "8",
        ],
        "`--hidden` = 8: does not apply to policy `linear`",
    );
    bad(&d, &["eval", "no-such-run"], "no config.toml");
    // A corrupt checkpoint.
    let cfg = quick_config(&d, 1280, "");
    let run = d.join("run");
    train(&cfg, &run, &[]);
    std::fs::write(
        run.join("checkpoint.json"),
        "{\"format_version\": 1, \"theta\": [",
    )
    .unwrap();
    bad(&d, &["train", "--resume", "run"], "corrupt");
    // A policy larger than the noise table is refused from its sizes, before it is built (an
    // MLP of 20000 × 20000 would take hours to initialise and gigabytes to hold).
    bad(
        &d,
        &[
            "train",
            "--env",
            "Pendulum-v1",
            "--policy",
            "mlp:20000,20000",
            "--dry-run",
        ],
        "noise_table_size",
    );
    // A repeated seed is refused before any run starts (it would train, then find its
    // directory taken).
    bad(
        &d,
        &[
            "train",
            "--env",
            "Pendulum-v1",
            "--steps",
            "2000",
            "--seeds",
            "0,1,0",
            "--out",
            "dup",
        ],
        "`--seeds` = 0,1,0: lists seed 0 twice (entries 1 and 3)",
    );
    assert!(!d.join("dup").exists());
    bad(&d, &["--threads", "5000", "list"], "--threads");
    // A CSV that plotters cannot put on an axis is refused, not drawn forever.
    let nan = w("nan.csv", "env_steps,eval_return\nnan,1\n10,2\n");
    bad(&d, &["plot", &nan, "--out", "nan.svg"], "cannot be plotted");
    let huge = w("huge.csv", "env_steps,eval_return\n0,1\n1e308,2\n");
    bad(
        &d,
        &["plot", &huge, "--out", "huge.svg"],
        "cannot be plotted",
    );
    // A finished run cannot be overwritten, and --resume refuses changed settings.
    bad(
        &d,
        &["train", "--config", "quick.toml", "--out", "run"],
        "already holds a run",
    );
    bad(
        &d,
        &[
            "train",
            "--resume",
            "run",
            "--env",
            "MountainCarContinuous-v0",
        ],
        "--env",
    );
    // A saved policy that does not fit the task.
    let cfg_text = std::fs::read_to_string(run.join("config.toml")).unwrap();
    std::fs::write(
        run.join("config.toml"),
        cfg_text.replace("Pendulum-v1", "MountainCarContinuous-v0"),
    )
    .unwrap();
    bad(&d, &["eval", "run"], "policy does not fit the task");
    bad(&d, &["plot", "run", "--out", "curves.gif"], ".png or .svg");
    bad(
        &d,
        &["robustness", "run", "--trajectories", "0"],
        "--trajectories",
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn conformance_passes_on_the_fixture_and_fails_on_a_tampered_one() {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../zoac-envs/tests/fixtures/Hopper-v5.json");
    let out = run_ok(zoac().arg("conformance").arg("--reference").arg(&fixture));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.matches("PASS").count(), 2, "{text}");
    let d = scratch("conformance");
    let mut v = json(&fixture);
    let r = v["steps"][5]["reward"].as_f64().unwrap();
    v["steps"][5]["reward"] = serde_json::json!(r + 0.5);
    let tampered = d.join("tampered.json");
    std::fs::write(&tampered, serde_json::to_string(&v).unwrap()).unwrap();
    let out = zoac()
        .arg("conformance")
        .arg("--reference")
        .arg(&tampered)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: conformance:") && err.contains("reward"),
        "{err}"
    );
    // A tampered info value alone fails too, naming the key.
    let mut v = json(&fixture);
    let x = v["steps"][7]["info"]["x_velocity"].as_f64().unwrap();
    v["steps"][7]["info"]["x_velocity"] = serde_json::json!(x + 0.5);
    std::fs::write(&tampered, serde_json::to_string(&v).unwrap()).unwrap();
    let out = zoac()
        .arg("conformance")
        .arg("--reference")
        .arg(&tampered)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("worst `x_velocity` at step 7"), "{err}");
    bad(
        &d,
        &["conformance", "--reference", "nope.json"],
        "nope.json",
    );
    std::fs::remove_dir_all(&d).ok();
}

/// A MuJoCo run records its model's fingerprint: resuming it on another model file of the same
/// name (another `ZOAC_MUJOCO_ASSETS`, or an edited XML) is refused, naming the fingerprint;
/// the same file resumes.
#[test]
fn resume_on_another_model_file_is_refused() {
    let d = scratch("fingerprint");
    let assets = d.join("assets");
    std::fs::create_dir_all(&assets).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../third_party/mujoco/assets");
    let xml = std::fs::read_to_string(shipped.join("inverted_pendulum.xml")).unwrap();
    std::fs::write(assets.join("inverted_pendulum.xml"), &xml).unwrap();
    let run = d.join("run");
    let with_assets = |args: &[&str]| {
        let mut c = zoac();
        c.env("ZOAC_MUJOCO_ASSETS", &assets).args(args);
        c
    };
    run_ok(
        with_assets(&[
            "train",
            "--quiet",
            "--env",
            "InvertedPendulum-v5",
            "--algo",
            "ars",
            "--steps",
            "2000",
            "--eval-every",
            "0",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&run),
    );
    let ckpt = json(&run.join("checkpoint.json"));
    let print = ckpt["task_fingerprint"].as_str().unwrap().to_string();
    assert!(print.starts_with("mjb-fnv1a64:"), "{print}");
    // Another timestep under the same file name is another task.
    let edited = xml.replace(r#"timestep="0.02""#, r#"timestep="0.01""#);
    assert_ne!(edited, xml, "the model's timestep attribute moved");
    std::fs::write(assets.join("inverted_pendulum.xml"), &edited).unwrap();
    let out = with_assets(&["train", "--quiet", "--steps", "4000", "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("fingerprint") && err.contains(&print), "{err}");
    std::fs::write(assets.join("inverted_pendulum.xml"), &xml).unwrap();
    run_ok(with_assets(&["train", "--quiet", "--steps", "4000", "--resume"]).arg(&run));
    assert!(
        json(&run.join("summary.json"))["env_steps"]
            .as_u64()
            .unwrap()
            >= 4000
    );
    std::fs::remove_dir_all(&d).ok();
}

/// TOML's `inf` in `[env_args]` reaches the task as Gymnasium's infinity (JSON has none), so a
/// task's own default `healthy_z_range = [0.7, inf]` can be written out in a config.
#[test]
fn env_args_take_tomls_inf() {
    let d = scratch("env-args-inf");
    let cfg = d.join("inf.toml");
    std::fs::write(
        &cfg,
        "env = \"Hopper-v5\"\nsteps = 1000\n[env_args]\nhealthy_z_range = [0.7, inf]\nhealthy_angle_range = [-0.2, 0.2]\n",
    )
    .unwrap();
    let out = run_ok(zoac().args(["train", "--dry-run", "--config"]).arg(&cfg));
    let toml = String::from_utf8_lossy(&out.stdout);
    let flat: String = toml.chars().filter(|c| !c.is_whitespace()).collect();
    assert!(flat.contains("healthy_z_range=[0.7,inf"), "{toml}");
    std::fs::write(
        &cfg,
        "env = \"Hopper-v5\"\nsteps = 1000\n[env_args]\nhealthy_z_range = [nan, 1.0]\n",
    )
    .unwrap();
    let out = zoac()
        .args(["train", "--dry-run", "--config"])
        .arg(&cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("healthy_z_range") && err.contains("NaN"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).ok();
}
