//! A run spread over ranks equals the one-process run, bit for bit; checkpoints move between
//! rank counts. The ranks here are threads joined by an in-process all-gather, so the engine's
//! side of the exchange is tested without MPI (the MPI transport has its own test in zoac-cli).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::{Reach, es_config, lin, zoac_config};
use std::sync::{Arc, Barrier, Mutex};
use zoac_core::dist::Comm;
use zoac_core::mlp_critic::MlpCritic;
use zoac_core::{
    Algorithm, ArsConfig, Checkpoint, Control, IterReport, Observer, RunLimits, StopReason,
    TrainConfig, Trainer,
};

/// K ranks in one process: each rank's `Comm` shares the slots and a barrier.
struct Threads {
    rank: usize,
    slots: Arc<(Mutex<Vec<Vec<u8>>>, Barrier)>,
}

fn group(k: usize) -> Vec<Threads> {
    let slots = Arc::new((Mutex::new(vec![Vec::new(); k]), Barrier::new(k)));
    (0..k)
        .map(|rank| Threads {
            rank,
            slots: Arc::clone(&slots),
        })
        .collect()
}

impl Comm for Threads {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.slots.0.lock().unwrap().len()
    }
    fn all_gather(
        &self,
        _what: &'static str,
        local: &[u8],
        out: &mut Vec<u8>,
        lens: &mut Vec<usize>,
    ) -> zoac_core::Result<()> {
        self.slots.0.lock().unwrap()[self.rank] = local.to_vec();
        self.slots.1.wait();
        {
            let all = self.slots.0.lock().unwrap();
            out.clear();
            lens.clear();
            for part in all.iter() {
                out.extend_from_slice(part);
                lens.push(part.len());
            }
        }
        self.slots.1.wait();
        Ok(())
    }
}

/// Runs `f` on `k` ranks, one thread each; the results in rank order.
fn on_ranks<R: Send>(k: usize, f: impl Fn(Threads) -> R + Sync) -> Vec<R> {
    std::thread::scope(|s| {
        let f = &f;
        let hs: Vec<_> = group(k)
            .into_iter()
            .map(|c| s.spawn(move || f(c)))
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

type T = Trainer<fn() -> zoac_core::Result<Reach>, common::Lin, MlpCritic>;

fn make() -> zoac_core::Result<Reach> {
    Ok(Reach::new(40))
}

/// What must agree: θ, critic, normalizer, counters and the reports without times and traffic.
#[derive(Debug, PartialEq)]
struct Outcome {
    theta: Vec<f64>,
    critic: Option<MlpCritic>,
    normalizer: zoac_core::ObsNormalizer,
    env_steps: u64,
    best: Option<f64>,
    reports: Vec<IterReport>,
}

fn outcome(t: &mut T, reports: Vec<IterReport>) -> Outcome {
    t.flush().unwrap();
    Outcome {
        theta: t.theta().to_vec(),
        critic: t.critic().cloned(),
        normalizer: t.normalizer().clone(),
        env_steps: t.env_steps(),
        best: t.best().map(|b| b.0),
        reports: reports
            .into_iter()
            .map(|mut r| {
                (r.wall_time_s, r.iter_time_s, r.comm_bytes, r.comm_time_s) = (0.0, 0.0, 0, 0.0);
                r
            })
            .collect(),
    }
}

/// Runs `iters` iterations on `k` ranks, starting from `start` (a new run when `None`); every
/// rank's outcome, and rank 0's checkpoint at the end.
fn run_on(
    k: usize,
    config: &TrainConfig,
    start: Option<&Checkpoint<MlpCritic>>,
    iters: usize,
) -> (Vec<Outcome>, Checkpoint<MlpCritic>) {
    let results = on_ranks(k, |comm| {
        let t: T = match start {
            Some(c) => Trainer::resume(c.clone(), make as fn() -> _, lin()),
            None => Trainer::new(config.clone(), make as fn() -> _, lin()),
        }
        .unwrap();
        let mut t = t.distribute(Arc::new(comm)).unwrap();
        let reports: Vec<IterReport> = (0..iters).map(|_| t.iterate().unwrap()).collect();
        if k > 1 {
            assert!(reports.iter().all(|r| r.comm_bytes > 0));
        }
        let ck = t.checkpoint().unwrap();
        (outcome(&mut t, reports), ck)
    });
    let ck = results[0].1.clone();
    (results.into_iter().map(|r| r.0).collect(), ck)
}

fn ars_config(seed: u64) -> TrainConfig {
    TrainConfig {
        seed,
        algorithm: Algorithm::Ars(ArsConfig {
            workers: 3,
            directions: 5,
            top_b: 3,
            sigma: 0.1,
            ..ArsConfig::default()
        }),
        noise_table_size: 10_000,
        eval_every: 2,
        eval_episodes: 5,
        ..TrainConfig::default()
    }
}

#[test]
fn k_ranks_equal_one_process() {
    for config in [zoac_config(21), es_config(21, 0.005), ars_config(21)] {
        let (one, _) = run_on(1, &config, None, 5);
        assert!(one[0].theta.iter().any(|&x| x != 0.0));
        for k in [2, 3] {
            let (many, _) = run_on(k, &config, None, 5);
            for (r, o) in many.iter().enumerate() {
                assert_eq!(
                    o,
                    &one[0],
                    "{} on {k} ranks, rank {r}",
                    config.algorithm.name()
                );
            }
        }
    }
}

#[test]
fn checkpoints_move_between_rank_counts() {
    let config = zoac_config(8);
    let (full, _) = run_on(1, &config, None, 6);
    // 3 iterations on 2 ranks, then 3 on 3 ranks; and 3 on 3 ranks, then 3 in one process.
    for (k1, k2) in [(2, 3), (3, 1)] {
        let (_, ck) = run_on(k1, &config, None, 3);
        assert_eq!(
            ck.workers.len(),
            3,
            "the checkpoint holds every rank's workers"
        );
        let (rest, _) = run_on(k2, &config, Some(&ck), 3);
        assert_eq!(rest[0].theta, full[0].theta, "{k1} then {k2} ranks");
        assert_eq!(rest[0].critic, full[0].critic);
        assert_eq!(rest[0].normalizer, full[0].normalizer);
        assert_eq!(rest[0].env_steps, full[0].env_steps);
    }
}

#[test]
fn ranks_that_disagree_are_refused() {
    // More ranks than workers.
    let t: T = Trainer::new(zoac_config(1), make as fn() -> _, lin()).unwrap();
    let mut g = group(1);
    let lone = g.pop().unwrap();
    assert!(t.distribute(Arc::new(lone)).is_ok());
    let errors = on_ranks(4, |c| {
        let t: T = Trainer::new(zoac_config(1), make as fn() -> _, lin()).unwrap();
        t.distribute(Arc::new(c)).err().unwrap().to_string()
    });
    assert!(
        errors[0].contains("3 workers cannot be spread over 4 ranks"),
        "{}",
        errors[0]
    );
    // Rank 1 started with another seed.
    let errors = on_ranks(2, |c| {
        let seed = if c.rank == 1 { 2 } else { 1 };
        let t: T = Trainer::new(zoac_config(seed), make as fn() -> _, lin()).unwrap();
        t.distribute(Arc::new(c)).err().unwrap().to_string()
    });
    assert!(
        errors[0].contains("rank 1 started from a different config"),
        "{}",
        errors[0]
    );
}

/// Stops after iteration `at` (on one rank only).
struct StopAt(Option<u64>);
impl Observer for StopAt {
    fn observe(&mut self, r: &IterReport) -> zoac_core::Result<Control> {
        Ok(if Some(r.iteration) == self.0 {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

#[test]
fn a_stop_on_one_rank_stops_every_rank_at_the_same_iteration() {
    let stopped = on_ranks(3, |c| {
        let rank = c.rank;
        let t: T = Trainer::new(zoac_config(3), make as fn() -> _, lin()).unwrap();
        let mut t = t.distribute(Arc::new(c)).unwrap();
        let mut obs = StopAt((rank == 1).then_some(2));
        let limits = RunLimits {
            max_iterations: Some(6),
            ..RunLimits::default()
        };
        let reason = t.run(&limits, &mut [&mut obs]).unwrap();
        (reason, t.iteration(), t.theta().to_vec())
    });
    for s in &stopped {
        assert_eq!((s.0, s.1), (StopReason::Requested, 2));
        assert_eq!(s.2, stopped[0].2);
    }
    // One process stops at the same point.
    let mut t: T = Trainer::new(zoac_config(3), make as fn() -> _, lin()).unwrap();
    let limits = RunLimits {
        max_iterations: Some(6),
        ..RunLimits::default()
    };
    assert_eq!(
        t.run(&limits, &mut [&mut StopAt(Some(2))]).unwrap(),
        StopReason::Requested
    );
    assert_eq!((t.iteration(), t.theta()), (2, stopped[0].2.as_slice()));
}

/// A `Comm` that claims two ranks but returns only its own part, or one byte too many: the
/// engine reports the exchange by name instead of slicing out of range or keeping stale data.
#[test]
fn a_comm_returning_the_wrong_parts_is_reported() {
    struct Liar {
        extra: bool,
    }
    impl Comm for Liar {
        fn rank(&self) -> usize {
            0
        }
        fn size(&self) -> usize {
            2
        }
        fn all_gather(
            &self,
            _what: &'static str,
            local: &[u8],
            out: &mut Vec<u8>,
            lens: &mut Vec<usize>,
        ) -> zoac_core::Result<()> {
            out.clear();
            lens.clear();
            out.extend_from_slice(local);
            lens.push(local.len());
            if self.extra {
                // Two parts, but the output is one byte longer than they are.
                out.extend_from_slice(local);
                out.push(0);
                lens.push(local.len());
            }
            Ok(())
        }
    }
    for extra in [false, true] {
        let e = Trainer::new(zoac_config(2), || Ok(Reach::new(40)), lin())
            .unwrap()
            .distribute(Arc::new(Liar { extra }))
            .and_then(|mut t| t.iterate().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the all-gather returned") && e.contains("for 2 ranks"),
            "{e}"
        );
    }
}
