//! `mpirun -np K zoac train`: K ranks give the one-process result bit for bit, checkpoints move
//! between rank counts, a rank that hangs or dies ends the run in bounded time with the last
//! checkpoint intact, and ranks in two network namespaces train over a real interface.
//!
//! Needs OpenMPI (`scripts/setup-mpi.sh`); the network-namespace test needs root and iproute2.
#![cfg(feature = "mpi")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::{json, metrics_without_time, run_ok, scratch, zoac};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// ZOAC with its critic on Hopper-v5: 4 workers × 4 segments × 20 steps per iteration.
fn config(dir: &Path) -> PathBuf {
    let p = dir.join("hopper.toml");
    std::fs::write(
        &p,
        r#"env = "Hopper-v5"
steps = 6400
checkpoint_every = 2

[policy]
kind = "linear"

[train]
seed = 4
eval_every = 5
eval_episodes = 3

[train.algorithm]
name = "zoac"
workers = 4
rollout_len = 20
segments = 4
sigma = 0.04

[train.algorithm.critic]
hidden = [64, 64]
"#,
    )
    .unwrap();
    p
}

fn mpirun(np: usize) -> Command {
    let mut c = Command::new("mpirun");
    c.args([
        "--allow-run-as-root",
        "--oversubscribe",
        "-np",
        &np.to_string(),
    ])
    .args([
        "--mca",
        "btl",
        "self,tcp",
        "--mca",
        "btl_tcp_if_include",
        "lo",
    ]);
    c.arg(env!("CARGO_BIN_EXE_zoac"));
    c
}

/// `zoac train` in one process (`np = 0`) or on `np` ranks.
fn train(np: usize, args: &[&str]) -> Output {
    let mut c = if np == 0 { zoac() } else { mpirun(np) };
    run_ok(c.args(["train", "--quiet", "--threads", "1"]).args(args))
}

/// The checkpoint without its wall time: θ, optimizer, critic, statistics, workers.
fn state(dir: &Path) -> serde_json::Value {
    let mut c = json(&dir.join("checkpoint.json"));
    c["wall_time_s"] = serde_json::Value::Null;
    c
}

fn same_run(a: &Path, b: &Path) {
    assert_eq!(state(a), state(b), "{} vs {}", a.display(), b.display());
    assert_eq!(metrics_without_time(a), metrics_without_time(b));
    assert_eq!(
        json(&a.join("policy_final.json")),
        json(&b.join("policy_final.json"))
    );
}

fn have_mpirun() {
    let ok = Command::new("mpirun")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "mpirun not found: run scripts/setup-mpi.sh (installs OpenMPI)"
    );
}

#[test]
fn ranks_equal_one_process_and_resume_on_another_count() {
    have_mpirun();
    let d = scratch("mpi-equal");
    let cfg = config(&d);
    let cfg = cfg.to_str().unwrap();
    let one = d.join("one");
    train(0, &["--config", cfg, "--out", one.to_str().unwrap()]);
    for np in [2, 3] {
        let many = d.join(format!("np{np}"));
        train(np, &["--config", cfg, "--out", many.to_str().unwrap()]);
        same_run(&one, &many);
        let s = json(&many.join("summary.json"));
        assert_eq!(s["ranks"], np);
        assert!(s["comm_bytes_per_iteration"].as_f64().unwrap() > 0.0);
    }
    // Half on 2 ranks, the rest in one process; half in one process, the rest on 3 ranks.
    for (first, then) in [(2, 0), (0, 3)] {
        let dir = d.join(format!("resume-{first}-{then}"));
        let out = dir.to_str().unwrap();
        train(first, &["--config", cfg, "--out", out, "--steps", "3200"]);
        train(then, &["--resume", out, "--steps", "6400"]);
        assert_eq!(
            state(&one)["theta"],
            state(&dir)["theta"],
            "{first} then {then}"
        );
        assert_eq!(state(&one)["critic"], state(&dir)["critic"]);
        assert_eq!(metrics_without_time(&one), metrics_without_time(&dir));
    }
    // A rank with at most 5 rows to value (one worker of 2 segments × 2 steps, plus its
    // bootstrap state): the critic values them as one process values the whole batch.
    let tiny = d.join("tiny.toml");
    let mut text = std::fs::read_to_string(cfg).unwrap();
    for (from, to) in [
        ("Hopper-v5", "Pendulum-v1"),
        ("steps = 6400", "steps = 400"),
        ("workers = 4", "workers = 2"),
        ("rollout_len = 20", "rollout_len = 2"),
        ("segments = 4", "segments = 2"),
        ("hidden = [64, 64]", "hidden = [16, 16]"),
    ] {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    std::fs::write(&tiny, text).unwrap();
    let tiny = tiny.to_str().unwrap();
    let (one, two) = (d.join("tiny-one"), d.join("tiny-np2"));
    train(0, &["--config", tiny, "--out", one.to_str().unwrap()]);
    train(2, &["--config", tiny, "--out", two.to_str().unwrap()]);
    same_run(&one, &two);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_rank_that_hangs_or_dies_ends_the_run_with_the_checkpoint_intact() {
    have_mpirun();
    let d = scratch("mpi-faults");
    let cfg = config(&d);
    for fault in ["hang", "die"] {
        let dir = d.join(fault);
        let t0 = Instant::now();
        let out = mpirun(2)
            .env("ZOAC_FAULT", format!("1:5:{fault}"))
            .args(["train", "--quiet", "--threads", "1", "--comm-timeout", "4"])
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        let took = t0.elapsed();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{fault}: the run must fail\n{err}");
        assert!(took < Duration::from_secs(60), "{fault}: took {took:?}");
        if fault == "hang" {
            assert!(err.contains("did not complete within 4.0 s"), "{err}");
        }
        // The last checkpoint (iteration 4: every 2) is intact and resumes to the end.
        let ck = json(&dir.join("checkpoint.json"));
        assert_eq!(ck["iteration"], 4, "{fault}");
        train(0, &["--resume", dir.to_str().unwrap()]);
        assert!(
            json(&dir.join("summary.json"))["env_steps"]
                .as_u64()
                .unwrap()
                >= 6400
        );
    }
    std::fs::remove_dir_all(&d).ok();
}

/// Two network namespaces joined by a veth pair, removed on drop.
struct Netns {
    names: [String; 2],
}

impl Netns {
    fn ip(args: &[&str]) {
        let out = Command::new("ip")
            .args(args)
            .output()
            .expect("iproute2 `ip` not found");
        assert!(
            out.status.success(),
            "ip {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    fn new(tag: &str) -> Self {
        let names = [format!("zoac{tag}a"), format!("zoac{tag}b")];
        for n in &names {
            let _ = Command::new("ip").args(["netns", "del", n]).output();
        }
        let (va, vb) = (format!("vz{tag}a"), format!("vz{tag}b"));
        Self::ip(&["netns", "add", &names[0]]);
        let ns = Netns { names };
        Self::ip(&["netns", "add", &ns.names[1]]);
        Self::ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
        for (i, (v, addr)) in [(&va, "10.231.7.1/24"), (&vb, "10.231.7.2/24")]
            .into_iter()
            .enumerate()
        {
            let n = &ns.names[i];
            Self::ip(&["link", "set", v, "netns", n]);
            Self::ip(&["-n", n, "addr", "add", addr, "dev", v]);
            Self::ip(&["-n", n, "link", "set", v, "up"]);
            Self::ip(&["-n", n, "link", "set", "lo", "up"]);
        }
        ns
    }

    /// Bytes received plus sent by namespace `i`'s veth end.
    fn veth_bytes(&self, i: usize, tag: &str) -> u64 {
        let v = format!("vz{tag}{}", if i == 0 { "a" } else { "b" });
        ["rx_bytes", "tx_bytes"]
            .iter()
            .map(|f| {
                let out = Command::new("ip")
                    .args(["netns", "exec", &self.names[i], "cat"])
                    .arg(format!("/sys/class/net/{v}/statistics/{f}"))
                    .output()
                    .unwrap();
                String::from_utf8_lossy(&out.stdout)
                    .trim()
                    .parse::<u64>()
                    .unwrap()
            })
            .sum()
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).output();
        }
    }
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// Two ranks, one in each of two network namespaces, train over a veth pair: the run is the
/// one-process run, and the bytes that crossed the pair are at least half of what rank 0
/// counted. Needs root, so it is `#[ignore]`d (a plain `cargo test` lists it as ignored instead
/// of passing it without running); scripts/test.sh runs it with `--ignored` as root or when
/// `ZOAC_REQUIRE_NETNS` is set (CI: .ci/run), and then it fails, not skips, without root.
#[test]
#[ignore = "needs root (network namespaces); scripts/test.sh runs it as root and in CI"]
fn ranks_in_two_network_namespaces_train_over_a_veth_pair() {
    have_mpirun();
    assert!(
        is_root(),
        "network namespaces need root: run this test as root (CI does, with ZOAC_REQUIRE_NETNS=1)"
    );
    let d = scratch("mpi-netns");
    let cfg = config(&d);
    let one = d.join("one");
    train(
        0,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            one.to_str().unwrap(),
        ],
    );
    let tag = format!("{}", std::process::id() % 1000);
    let ns = Netns::new(&tag);
    // mpirun (rank 0) runs in namespace a; it starts rank 1's daemon in namespace b through
    // this launch agent, which stands in for ssh. Each namespace has its own host name.
    let agent = d.join("netns-agent.sh");
    std::fs::write(
        &agent,
        format!(
            "#!/bin/sh\n# ssh stand-in: [options] HOST COMMAND...\nwhile [ \"${{1#-}}\" != \"$1\" ]; do shift; done\n\
             host=$1; shift\n[ \"$host\" = 10.231.7.2 ] || {{ echo \"unknown host $host\" >&2; exit 1; }}\n\
             exec ip netns exec {} unshare --uts sh -c \"hostname zoac-b; $*\"\n",
            ns.names[1]
        ),
    )
    .unwrap();
    run_ok(Command::new("chmod").arg("+x").arg(&agent));
    let before = ns.veth_bytes(1, &tag);
    let many = d.join("netns");
    let script = format!(
        "hostname zoac-a; exec mpirun --allow-run-as-root -np 2 --host 10.231.7.1:1,10.231.7.2:1 \
         --mca plm_rsh_agent {agent} --mca btl self,tcp --mca btl_tcp_if_include 10.231.7.0/24 \
         --mca oob_tcp_if_include 10.231.7.0/24 {bin} train --quiet --threads 1 --config {cfg} --out {out}",
        agent = agent.display(),
        bin = env!("CARGO_BIN_EXE_zoac"),
        cfg = cfg.display(),
        out = many.display(),
    );
    run_ok(
        Command::new("ip")
            .args([
                "netns",
                "exec",
                &ns.names[0],
                "unshare",
                "--uts",
                "sh",
                "-c",
            ])
            .arg(&script),
    );
    let crossed = ns.veth_bytes(1, &tag) - before;
    same_run(&one, &many);
    let s = json(&many.join("summary.json"));
    let per_iter = s["comm_bytes_per_iteration"].as_f64().unwrap();
    let iters = s["iterations"].as_f64().unwrap();
    // Rank 0 counts its part twice (sent, and in the gathered result): the wire carries at
    // least half of what it counted.
    assert!(
        crossed as f64 >= 0.5 * per_iter * iters,
        "only {crossed} bytes crossed the veth pair; rank 0 exchanged {} bytes",
        per_iter * iters
    );
    eprintln!(
        "{crossed} bytes crossed the veth pair ({per_iter:.0} bytes per iteration at rank 0)"
    );
    std::fs::remove_dir_all(&d).ok();
}
