//! Engine behaviour on a tiny pure task: determinism across thread counts, resume, the ES limit,
//! learning, and error reporting.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::{Reach, es_config, lin, zoac_config};
use zoac_core::{
    Algorithm, Checkpoint, IterReport, RunLimits, Shaping, TrainConfig, Trainer, ZoacConfig,
};

fn factory() -> impl Fn() -> zoac_core::Result<Reach> + Send + Sync {
    || Ok(Reach::new(40))
}

fn run_iters(config: &TrainConfig, threads: usize, iters: usize) -> (Vec<f64>, Vec<IterReport>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut t = Trainer::new(config.clone(), factory(), lin()).unwrap();
        let reports: Vec<IterReport> = (0..iters).map(|_| t.iterate().unwrap()).collect();
        (t.theta().to_vec(), reports)
    })
}

fn strip_times(mut r: Vec<IterReport>) -> Vec<IterReport> {
    for x in &mut r {
        x.wall_time_s = 0.0;
        x.iter_time_s = 0.0;
    }
    r
}

/// `zoac_config` with one critic minibatch (126 rows, wide enough for the critic to split its
/// products over a pool) instead of 3 (42 rows). On 1 thread the fit runs before the rollouts,
/// on more it runs beside them on one thread: the numbers must not differ.
fn with_one_minibatch(mut c: TrainConfig) -> TrainConfig {
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.critic.minibatches = 1;
    }
    c
}

#[test]
fn bit_identical_on_1_2_and_8_threads() {
    // On several threads the rollouts run a segment at a time, round robin over the workers:
    // antithetic pairs split between two parts and the action-noise stream carried across
    // parts, and ES's episode-long segments, must give what one thread gives.
    let mut paired = zoac_config(11);
    if let Algorithm::Zoac(z) = &mut paired.algorithm {
        z.antithetic = true;
        z.action_noise = 0.05;
    }
    let mut after_fit = zoac_config(11);
    if let Algorithm::Zoac(z) = &mut after_fit.algorithm {
        z.advantages_after_fit = true;
    }
    for c in [
        zoac_config(11),
        with_one_minibatch(zoac_config(11)),
        paired,
        after_fit.clone(),
        recomputing(after_fit.clone()),
        delayed(after_fit),
        es_config(11, 0.005),
    ] {
        bit_identical_for(&c);
    }
}

/// `c` with `advantages_after_fit` and `recompute_targets`.
fn recomputing(mut c: TrainConfig) -> TrainConfig {
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.advantages_after_fit = true;
        z.recompute_targets = true;
    }
    c
}

/// `c` with `advantages_after_fit` and `delayed_actor_step`.
fn delayed(mut c: TrainConfig) -> TrainConfig {
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.advantages_after_fit = true;
        z.delayed_actor_step = true;
    }
    c
}

fn bit_identical_for(c: &TrainConfig) {
    let c = c.clone();
    let (t1, r1) = run_iters(&c, 1, 6);
    let (t2, r2) = run_iters(&c, 2, 6);
    let (t8, r8) = run_iters(&c, 8, 6);
    assert_eq!(t1, t2);
    assert_eq!(t1, t8);
    let r1 = strip_times(r1);
    assert_eq!(r1, strip_times(r2));
    assert_eq!(r1, strip_times(r8));
    assert!(t1.iter().any(|&x| x != 0.0), "θ moved");
    // Another seed gives another result.
    let mut other = c.clone();
    other.seed += 1;
    let (t3, _) = run_iters(&other, 2, 6);
    assert_ne!(t1, t3);
}

#[test]
fn restart_episodes_starts_each_iteration_with_new_episodes() {
    // Episodes of Reach(100) outlast one iteration (3 workers × 42 steps each) and do not
    // terminate this early, so only episodes that run on across iterations can complete.
    let train_returns = |restart: bool, threads: usize| {
        let mut c = zoac_config(4);
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.restart_episodes = restart;
        }
        c.eval_every = 0;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut t = Trainer::new(c, || Ok(Reach::new(100)), lin()).unwrap();
            let r: Vec<(u64, Option<f64>)> = (0..4)
                .map(|_| t.iterate().map(|r| (r.iter_steps, r.train_return)).unwrap())
                .collect();
            (r, t.theta().to_vec())
        })
    };
    let (cont, theta_cont) = train_returns(false, 1);
    assert!(cont.iter().all(|&(steps, _)| steps <= 126));
    assert!(cont[..2].iter().all(|&(_, r)| r.is_none()));
    assert!(cont[2..].iter().any(|&(_, r)| r.is_some()), "{cont:?}");
    let (restart, theta_restart) = train_returns(true, 1);
    assert!(
        restart
            .iter()
            .all(|&(steps, r)| steps == 126 && r.is_none()),
        "{restart:?}"
    );
    assert_ne!(theta_cont, theta_restart);
    assert_eq!(train_returns(true, 2).1, theta_restart);
}

/// `obs_norm.min_std` floors the normalizer the next iteration's rollouts and the saved
/// policy use: after one iteration (whose rollouts use the identity either way) it is the
/// unfloored normalizer with every std raised to the floor, and from then on the training
/// differs.
#[test]
fn min_std_floors_the_normalizer_the_policy_acts_with() {
    let floored = |min_std: f64| {
        let mut c = zoac_config(3);
        c.obs_norm.min_std = min_std;
        c.eval_every = 0;
        Trainer::new(c, factory(), lin()).unwrap()
    };
    let mut plain = floored(0.0);
    plain.iterate().unwrap();
    let std0 = plain.normalizer().std.clone();
    let mut sorted = std0.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = (sorted[0] + sorted[sorted.len() - 1]) / 2.0;
    assert!(
        sorted[0] < floor && floor < sorted[sorted.len() - 1],
        "the floor raises some std and not all: {std0:?}"
    );
    let mut t = floored(floor);
    t.iterate().unwrap();
    assert_eq!(t.normalizer().mean, plain.normalizer().mean);
    let want: Vec<f64> = std0.iter().map(|s| s.max(floor)).collect();
    assert_eq!(t.normalizer().std, want);
    assert_eq!(t.theta(), plain.theta(), "the first step is the identity's");
    for _ in 0..3 {
        plain.iterate().unwrap();
        t.iterate().unwrap();
    }
    assert!(t.normalizer().std.iter().all(|&s| s >= floor));
    assert_ne!(t.theta(), plain.theta(), "the floor acts on the training");
}

#[test]
fn resumed_run_equals_uninterrupted() {
    let mut restarting = zoac_config(5);
    if let Algorithm::Zoac(z) = &mut restarting.algorithm {
        z.restart_episodes = true;
    }
    let ars = TrainConfig {
        algorithm: Algorithm::Ars(zoac_core::ArsConfig {
            workers: 3,
            directions: 4,
            top_b: 2,
            ..zoac_core::ArsConfig::default()
        }),
        ..es_config(5, 0.0)
    };
    // Seed 6: a seed whose checkpoint has an episode running (see below) with the floor on.
    let mut floored = zoac_config(6);
    floored.obs_norm.min_std = 0.75;
    // With `delayed_actor_step` the checkpoint holds a step the next iteration applies.
    for (k, mut config) in [
        zoac_config(5),
        restarting,
        floored,
        delayed(zoac_config(5)),
        recomputing(zoac_config(5)),
        es_config(5, 0.005),
        ars,
    ]
    .into_iter()
    .enumerate()
    {
        // Evaluated every other iteration, so the best policy and its origin carry over too.
        config.eval_every = 2;
        config.eval_episodes = 3;
        let mut full = Trainer::new(config.clone(), factory(), lin()).unwrap();
        for _ in 0..6 {
            full.iterate().unwrap();
        }
        let dir = std::env::temp_dir().join(format!(
            "zoac-resume-{}-{}-{k}",
            std::process::id(),
            config.algorithm.name()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ckpt.json");
        let mut first = Trainer::new(config.clone(), factory(), lin()).unwrap();
        let limits = RunLimits {
            max_iterations: Some(3),
            checkpoint_path: Some(path.clone()),
            ..RunLimits::default()
        };
        first.run(&limits, &mut []).unwrap();
        drop(first);
        let ck: Checkpoint<zoac_core::mlp_critic::MlpCritic> = Checkpoint::load(&path).unwrap();
        if k == 2 {
            // The floor binds where the checkpoint is taken (two stds are below 0.75 there).
            assert!(ck.normalizer.std.contains(&0.75), "{:?}", ck.normalizer.std);
        }
        if ck.critic.is_some() {
            // A checkpoint that lost its critic is refused, not resumed with V ≡ 0.
            let broken = Checkpoint {
                critic: None,
                ..ck.clone()
            };
            let e = Trainer::resume(broken, factory(), lin())
                .err()
                .unwrap()
                .to_string();
            assert!(e.contains("critic"), "{e}");
        }
        let delays = matches!(&config.algorithm, Algorithm::Zoac(z) if z.delayed_actor_step);
        assert_eq!(ck.pending_actor_step.is_some(), delays);
        if delays {
            // A pending step the config does not expect is refused.
            let mut other = ck.clone();
            if let Algorithm::Zoac(z) = &mut other.config.algorithm {
                z.delayed_actor_step = false;
            }
            let e = Trainer::resume(other, factory(), lin())
                .err()
                .unwrap()
                .to_string();
            assert!(e.contains("delayed_actor_step"), "{e}");
        }
        // Running episodes were saved mid-way (episodes run across iteration boundaries).
        assert!(ck.workers.iter().any(|w| !w.needs_reset) || config.algorithm.name() != "zoac");
        let mut resumed = Trainer::resume(ck, factory(), lin()).unwrap();
        for _ in 0..3 {
            resumed.iterate().unwrap();
        }
        resumed.flush().unwrap();
        full.flush().unwrap();
        assert_eq!(resumed.theta(), full.theta());
        assert_eq!(resumed.normalizer(), full.normalizer());
        assert_eq!(resumed.critic(), full.critic());
        assert_eq!(resumed.env_steps(), full.env_steps());
        // The best evaluation and where it was taken carry over too.
        assert!(full.best_at().is_some());
        assert_eq!(resumed.best(), full.best());
        assert_eq!(resumed.best_at(), full.best_at());
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn zoac_with_episode_long_segments_and_no_critic_is_es() {
    // §3.3: N = episode length and V ≡ 0 make ZOAC evaluate each perturbation by its whole
    // episode's return: with γ = λ = 1, centered ranks and antithetic pairs it is ES.
    let es = es_config(9, 0.0);
    let Algorithm::Es(e) = &es.algorithm else {
        unreachable!()
    };
    let zoac = TrainConfig {
        algorithm: Algorithm::Zoac(ZoacConfig {
            workers: 3,
            rollout_len: 40,
            segments: 2,
            sigma: e.sigma,
            gamma: 1.0,
            lambda: 1.0,
            actor: e.optimizer,
            use_critic: false,
            shaping: Shaping::CenteredRank,
            antithetic: true,
            ..ZoacConfig::default()
        }),
        ..es.clone()
    };
    let mut a = Trainer::new(es, factory(), lin()).unwrap();
    let mut b = Trainer::new(zoac, factory(), lin()).unwrap();
    for _ in 0..5 {
        let ra = a.iterate().unwrap();
        let rb = b.iterate().unwrap();
        assert_eq!(ra.env_steps, rb.env_steps);
        assert_eq!(ra.train_return, rb.train_return);
        assert_eq!(a.theta(), b.theta());
    }
    assert!(a.theta().iter().any(|&x| x != 0.0));
}

/// ZOAC learns to steer the mass: from the zero policy's ≈ −45 to above 10 in 300 iterations
/// (38k steps; 15.3 when written, 21.9 after 400; steering straight to the target earns
/// ≈ 35). Observation normalization is off: `Reach`'s constant third observation is the
/// linear policy's bias, which normalization would zero (its std is 0).
/// The same with `advantages_after_fit`, and with `delayed_actor_step` too.
#[test]
fn zoac_improves_the_return() {
    for (after_fit, late) in [(false, false), (true, false), (true, true)] {
        let mut c = zoac_config(3);
        c.eval_every = 0;
        c.eval_episodes = 10;
        c.obs_norm.enabled = false;
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = after_fit;
            z.delayed_actor_step = late;
        }
        let mut t = Trainer::new(c, factory(), lin()).unwrap();
        let before: f64 = t.evaluate().unwrap().iter().sum::<f64>() / 10.0;
        for _ in 0..300 {
            t.iterate().unwrap();
        }
        let after: f64 = t.evaluate().unwrap().iter().sum::<f64>() / 10.0;
        assert!(before < -40.0, "the zero policy stays put: {before}");
        assert!(
            after > 10.0,
            "after_fit {after_fit}, delayed {late}: before {before}, after {after}"
        );
    }
}

/// A critic that values every state 0 until its first fit and `100 · s₀` after it; `fitted`
/// starts it as if already fitted.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct StepCritic {
    fitted: bool,
}

impl zoac_core::Critic for StepCritic {
    fn obs_dim(&self) -> usize {
        3
    }
    fn values(&mut self, obs: &[f64], out: &mut [f64]) -> zoac_core::Result<()> {
        for (o, s) in out.iter_mut().zip(obs.chunks_exact(3)) {
            *o = if self.fitted { 100.0 * s[0] } else { 0.0 };
        }
        Ok(())
    }
    fn fit(
        &mut self,
        _obs: &[f64],
        _targets: &[f64],
        _rng: &mut zoac_core::seed::ZRng,
    ) -> zoac_core::Result<zoac_core::FitReport> {
        self.fitted = true;
        Ok(zoac_core::FitReport {
            loss: 1.0,
            steps: 1,
        })
    }
}

/// `advantages_after_fit`: the first actor step uses the critic as this iteration's fit left
/// it. So it equals the step of a run whose critic starts fitted, and differs from the
/// default's, whose first step uses the critic before any fit.
#[test]
fn advantages_after_fit_use_the_fitted_critic() {
    let first_theta = |after_fit: bool, fitted: bool| {
        let mut c = zoac_config(5);
        c.eval_every = 0;
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = after_fit;
        }
        let mut t = Trainer::with_critic(c, factory(), lin(), StepCritic { fitted }).unwrap();
        t.iterate().unwrap();
        t.theta().to_vec()
    };
    let after_fit = first_theta(true, false);
    assert_eq!(after_fit, first_theta(false, true));
    assert_ne!(after_fit, first_theta(false, false));
    // It needs a critic to fit.
    let mut c = zoac_config(5);
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.advantages_after_fit = true;
        z.use_critic = false;
    }
    let e = Trainer::new(c, factory(), lin()).err().unwrap().to_string();
    assert!(e.contains("advantages_after_fit"), "{e}");
}

/// A critic of three epochs that values a state `10 · (1 + k) · s₀` after `k` epochs and
/// records the targets each epoch fits.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct EpochCritic {
    done: usize,
    #[serde(skip)]
    seen: std::sync::Arc<std::sync::Mutex<Vec<Vec<f64>>>>,
}

impl zoac_core::Critic for EpochCritic {
    fn obs_dim(&self) -> usize {
        3
    }
    fn values(&mut self, obs: &[f64], out: &mut [f64]) -> zoac_core::Result<()> {
        for (o, s) in out.iter_mut().zip(obs.chunks_exact(3)) {
            *o = 10.0 * (1 + self.done) as f64 * s[0];
        }
        Ok(())
    }
    fn fit(
        &mut self,
        obs: &[f64],
        targets: &[f64],
        rng: &mut zoac_core::seed::ZRng,
    ) -> zoac_core::Result<zoac_core::FitReport> {
        for e in 0..3 {
            self.fit_epoch(obs, targets, rng, e)?;
        }
        Ok(zoac_core::FitReport {
            loss: 1.0,
            steps: 3,
        })
    }
    fn epochs(&self) -> Option<usize> {
        Some(3)
    }
    fn fit_epoch(
        &mut self,
        _obs: &[f64],
        targets: &[f64],
        _rng: &mut zoac_core::seed::ZRng,
        _epoch: usize,
    ) -> zoac_core::Result<zoac_core::FitReport> {
        self.seen.lock().unwrap().push(targets.to_vec());
        self.done += 1;
        Ok(zoac_core::FitReport {
            loss: 1.0,
            steps: 1,
        })
    }
}

/// `recompute_targets`: epoch `k` of the first fit fits the targets of the critic as `k`
/// epochs left it, i.e. the targets that epoch 0 of a run whose critic starts `k` epochs in
/// fits; without it every epoch fits the targets of the critic before the fit. It needs
/// `advantages_after_fit`, no `delayed_actor_step`, and a critic with epochs.
#[test]
fn recompute_targets_values_the_rows_again_before_each_epoch() {
    let first_fit = |recompute: bool, done: usize| {
        let mut c = zoac_config(5);
        c.eval_every = 0;
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = true;
            z.recompute_targets = recompute;
        }
        let critic = EpochCritic {
            done,
            ..Default::default()
        };
        let seen = std::sync::Arc::clone(&critic.seen);
        let mut t = Trainer::with_critic(c, factory(), lin(), critic).unwrap();
        t.iterate().unwrap();
        let seen = seen.lock().unwrap().clone();
        assert_eq!(seen.len(), 3);
        seen
    };
    let recomputed = first_fit(true, 0);
    for (k, targets) in recomputed.iter().enumerate() {
        assert_eq!(*targets, first_fit(false, k)[0], "epoch {k}");
    }
    assert_ne!(recomputed[1], recomputed[0]);
    let kept = first_fit(false, 0);
    assert!(kept.iter().all(|t| *t == recomputed[0]));
    let refused = |after_fit: bool, late: bool| {
        let mut c = zoac_config(5);
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = after_fit;
            z.delayed_actor_step = late;
            z.recompute_targets = true;
        }
        Trainer::new(c, factory(), lin()).err().unwrap().to_string()
    };
    for e in [refused(false, false), refused(true, true)] {
        assert!(e.contains("recompute_targets"), "{e}");
    }
    let mut c = zoac_config(5);
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.advantages_after_fit = true;
        z.recompute_targets = true;
    }
    let e = Trainer::with_critic(c, factory(), lin(), StepCritic { fitted: false })
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("recompute_targets") && e.contains("epochs"),
        "{e}"
    );
}

/// `recompute_targets` with the MLP critic: with one epoch there is nothing to recompute and
/// the run is `advantages_after_fit`'s bit for bit; with three it differs, and is the same on
/// one and two threads.
#[test]
fn recompute_targets_with_the_mlp_critic() {
    let run = |epochs: usize, recompute: bool, threads: usize| {
        let mut c = zoac_config(7);
        c.eval_every = 0;
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = true;
            z.recompute_targets = recompute;
            z.critic.epochs = epochs;
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut t = Trainer::new(c, factory(), lin()).unwrap();
            let mut losses = Vec::new();
            for _ in 0..4 {
                losses.push(t.iterate().unwrap().critic_loss);
            }
            (t.theta().to_vec(), losses)
        })
    };
    assert_eq!(run(1, true, 1), run(1, false, 1));
    let recomputed = run(3, true, 1);
    assert_ne!(recomputed, run(3, false, 1));
    assert_eq!(recomputed, run(3, true, 2));
}

/// `delayed_actor_step`: the actor's steps are `advantages_after_fit`'s, one iteration late.
/// The first iteration leaves θ as it was; after k + 1 iterations θ is what `advantages_after_fit`
/// gives after k while the data still agree, i.e. for k = 1 (the first iteration's rollouts use
/// the same θ in both runs; the second's do not). Later the runs part, and the delayed one
/// still learns (`zoac_improves_the_return`). It needs `advantages_after_fit`.
#[test]
fn delayed_actor_step_is_the_fitted_critics_step_one_iteration_late() {
    let thetas = |config: TrainConfig, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut t = Trainer::new(config, factory(), lin()).unwrap();
            let mut out = vec![t.theta().to_vec()];
            for _ in 0..3 {
                t.iterate().unwrap();
                out.push(t.theta().to_vec());
            }
            out
        })
    };
    let mut after_fit = zoac_config(6);
    after_fit.eval_every = 0;
    if let Algorithm::Zoac(z) = &mut after_fit.algorithm {
        z.advantages_after_fit = true;
    }
    let plain = thetas(after_fit.clone(), 1);
    for threads in [1, 2] {
        let late = thetas(delayed(after_fit.clone()), threads);
        assert_eq!(late[1], late[0], "the first iteration has no step to apply");
        assert_eq!(late[2], plain[1]);
        assert_ne!(late[3], plain[2]);
        assert_ne!(late[3], late[2]);
    }
    let mut c = zoac_config(6);
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.delayed_actor_step = true;
    }
    let e = Trainer::new(c, factory(), lin()).err().unwrap().to_string();
    assert!(e.contains("delayed_actor_step"), "{e}");
    assert!(e.contains("advantages_after_fit"), "{e}");
}

/// `reward_scale` multiplies the rewards the actor and critic learn from. The actor's
/// advantages are z-scored, so without a critic a scale of 4 (a power of two: every product,
/// sum, mean and std scales exactly) leaves the update the same but for the z-score's 1e-8
/// added to the std; with the critic it changes the training, because the critic's Adam steps
/// do not scale. Bad values are refused by name.
#[test]
fn reward_scale_acts_through_the_critic_only() {
    let with = |scale: f64, critic: bool| {
        let mut c = zoac_config(3);
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.reward_scale = scale;
            z.use_critic = critic;
        }
        c.eval_every = 0;
        run_iters(&c, 1, 3)
    };
    let (plain, plain_reports) = with(1.0, false);
    let (scaled, scaled_reports) = with(4.0, false);
    for (a, b) in plain.iter().zip(&scaled) {
        // The std's 1e-8 moves the scaled run's advantages by about 1e-8 / std relatively.
        assert!((a - b).abs() <= 1e-7 * a.abs(), "no critic: {a} vs {b}");
    }
    // The training returns are the task's own, whatever the scale (the first iteration's
    // rollouts are the same policy's).
    assert!(plain_reports[0].train_return.is_some());
    assert_eq!(
        plain_reports[0].train_return,
        scaled_reports[0].train_return
    );
    let (critic1, _) = with(1.0, true);
    let (critic4, reports4) = with(4.0, true);
    assert_ne!(
        critic1, critic4,
        "with a critic the scale changes the training"
    );
    assert_ne!(critic1, plain, "the critic takes part");
    assert!(
        reports4
            .iter()
            .all(|r| r.critic_loss.is_none_or(f64::is_finite))
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let mut c = zoac_config(1);
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.reward_scale = bad;
        }
        let e = Trainer::new(c, factory(), lin()).err().unwrap().to_string();
        assert!(e.contains("`reward_scale`"), "{e}");
    }
}

#[test]
fn errors_are_reported_not_carried() {
    // A size mismatch between policy and task.
    let e = Trainer::new(zoac_config(1), || Ok(WideEnv(Reach::new(10))), lin())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("observation size"), "{e}");
    // A NaN reward in a rollout.
    let mut t = Trainer::new(
        zoac_config(1),
        || {
            let mut r = Reach::new(40);
            r.nan_at = Some(3);
            Ok(r)
        },
        lin(),
    )
    .unwrap();
    let e = t.iterate().unwrap_err().to_string();
    assert!(e.contains("non-finite reward"), "{e}");
    // Where: every worker's first episode pays NaN on its third step; the lowest worker's
    // error is the one reported.
    assert!(
        e.starts_with("in the rollout of worker 0, iteration 0, its episode 0, step 2:"),
        "{e}"
    );
    // Invalid settings.
    let mut c = zoac_config(1);
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.sigma = -1.0;
    }
    let e = Trainer::new(c, factory(), lin()).err().unwrap().to_string();
    assert!(e.contains("`sigma` = -1"), "{e}");
    let mut c = zoac_config(1);
    c.noise_table_size = 3;
    let e = Trainer::new(c, factory(), lin()).err().unwrap().to_string();
    assert!(e.contains("noise_table_size"), "{e}");
    // A table as long as θ has one perturbation to give: refused, with the count needed.
    let d = zoac_core::Parameterized::num_params(&lin());
    let mut c = zoac_config(1);
    let drawn = c.algorithm.perturbations();
    c.noise_table_size = d;
    let e = Trainer::new(c.clone(), factory(), lin())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains(&format!(
            "`noise_table_size` = {d} (1 distinct perturbations"
        )),
        "{e}"
    );
    // The smallest table that gives every perturbation of an iteration its own slice trains.
    c.noise_table_size = d - 1 + drawn;
    assert!(Trainer::new(c, factory(), lin()).is_ok());
}

#[test]
fn the_lowest_failing_worker_is_reported_on_any_pool() {
    // Worker 0 (the first task made) pays NaN late in its first episode, at its 30th step;
    // workers 1 and 2 at their first step. On several threads the rollouts go round robin, so
    // workers 1 and 2 fail long before worker 0 does; the error must still be worker 0's, as
    // on one thread, where the workers run in order.
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let made = std::sync::atomic::AtomicUsize::new(0);
            let factory = move || {
                let k = made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let mut r = Reach::new(40);
                r.nan_at = Some(if k == 0 { 30 } else { 1 });
                Ok(r)
            };
            let mut t = Trainer::new(zoac_config(1), factory, lin()).unwrap();
            t.iterate().unwrap_err().to_string()
        })
    };
    let one = run(1);
    assert!(
        one.starts_with("in the rollout of worker 0, iteration 0, its episode 0, step 29:"),
        "{one}"
    );
    for threads in [2, 3] {
        for _ in 0..20 {
            assert_eq!(run(threads), one, "{threads} threads");
        }
    }
}

/// `Reach` that breaks the `Env` contract as a user's task might: `obs_dim` observations (the
/// extra ones 0), a declared time limit it may not keep (`truncate: false`), observations
/// scaled by `scale`.
struct Faulty {
    inner: Reach,
    obs_dim: usize,
    limit: Option<usize>,
    truncate: bool,
    scale: f64,
}

impl Faulty {
    fn new() -> Self {
        Faulty {
            inner: Reach::new(40),
            obs_dim: 3,
            limit: Some(40),
            truncate: true,
            scale: 1.0,
        }
    }
    fn write(&self, inner: &[f64; 3], obs: &mut [f64]) {
        obs.iter_mut().for_each(|o| *o = 0.0);
        for (o, &x) in obs.iter_mut().zip(inner) {
            *o = self.scale * x;
        }
    }
}

impl zoac_core::Env for Faulty {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> zoac_core::BoxSpace {
        self.inner.action_space()
    }
    fn observation_space(&self) -> zoac_core::BoxSpace {
        zoac_core::BoxSpace::uniform(self.obs_dim, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        self.limit
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> zoac_core::Result<()> {
        let mut o = [0.0; 3];
        self.inner.reset(seed, &mut o)?;
        self.write(&o, obs);
        Ok(())
    }
    fn step(&mut self, a: &[f64], obs: &mut [f64]) -> zoac_core::Result<zoac_core::Step> {
        let mut o = [0.0; 3];
        // Far from the box's edge: the mass is kept inside, so only a time limit ends it.
        self.inner.x = self.inner.x.map(|x| x.clamp(-2.0, 2.0));
        let mut st = self.inner.step(a, &mut o)?;
        self.write(&o, obs);
        st.truncated &= self.truncate;
        Ok(st)
    }
}

/// Tasks and critics that break their contracts are reported by name, never a panic, a NaN
/// carried on, or an endless loop.
#[test]
fn contract_breaking_tasks_are_reported() {
    let make = |f: fn(&mut Faulty)| {
        move || {
            let mut e = Faulty::new();
            f(&mut e);
            Ok(e)
        }
    };
    let err = |c: TrainConfig, f: fn(&mut Faulty)| -> String {
        match Trainer::new(c, make(f), lin()) {
            Err(e) => e.to_string(),
            Ok(mut t) => t.iterate().unwrap_err().to_string(),
        }
    };
    // The contract kept: the same trainings run.
    let fine: fn(&mut Faulty) = |_| {};
    assert!(
        Trainer::new(es_config(1, 0.005), make(fine), lin())
            .unwrap()
            .iterate()
            .is_ok()
    );
    // An episode-wise rollout (ES, ARS) on a task that declares a limit and never truncates
    // stops at the limit with an error, instead of looping and filling memory.
    let e = err(es_config(1, 0.005), |f| f.truncate = false);
    assert!(e.contains("max_episode_steps") && e.contains("40"), "{e}");
    // A time limit of zero steps.
    let e = err(zoac_config(1), |f| f.limit = Some(0));
    assert!(e.contains("max_episode_steps"), "{e}");
    // Finite observations whose squares overflow the running statistic.
    let e = err(zoac_config(1), |f| f.scale = 1e200);
    assert!(e.contains("observation statistics"), "{e}");
    // A factory whose later tasks differ in size from the first.
    use std::sync::atomic::{AtomicUsize, Ordering};
    let made = AtomicUsize::new(0);
    let e = Trainer::new(
        zoac_config(1),
        || {
            let mut e = Faulty::new();
            if made.fetch_add(1, Ordering::SeqCst) > 0 {
                e.obs_dim = 4;
            }
            Ok(e)
        },
        lin(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("observation size of a later task"), "{e}");
    // A run whose target return is NaN.
    let mut t = Trainer::new(zoac_config(1), factory(), lin()).unwrap();
    let limits = RunLimits {
        target_return: Some(f64::NAN),
        max_iterations: Some(1),
        ..RunLimits::default()
    };
    let e = t.run(&limits, &mut []).unwrap_err().to_string();
    assert!(e.contains("target_return"), "{e}");
}

struct WideEnv(Reach);
impl zoac_core::Env for WideEnv {
    fn obs_dim(&self) -> usize {
        4
    }
    fn act_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> zoac_core::BoxSpace {
        self.0.action_space()
    }
    fn observation_space(&self) -> zoac_core::BoxSpace {
        zoac_core::BoxSpace::uniform(4, -1.0, 1.0)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        Some(10)
    }
    fn reset(&mut self, _: Option<u64>, _: &mut [f64]) -> zoac_core::Result<()> {
        Ok(())
    }
    fn step(&mut self, _: &[f64], _: &mut [f64]) -> zoac_core::Result<zoac_core::Step> {
        Ok(zoac_core::Step {
            reward: 0.0,
            terminated: true,
            truncated: false,
        })
    }
}

/// `Reach` without a time limit (it still terminates when the mass leaves the box).
struct Unlimited(Reach);
impl zoac_core::Env for Unlimited {
    fn obs_dim(&self) -> usize {
        self.0.obs_dim()
    }
    fn act_dim(&self) -> usize {
        self.0.act_dim()
    }
    fn action_space(&self) -> zoac_core::BoxSpace {
        self.0.action_space()
    }
    fn observation_space(&self) -> zoac_core::BoxSpace {
        self.0.observation_space()
    }
    fn max_episode_steps(&self) -> Option<usize> {
        None
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> zoac_core::Result<()> {
        self.0.reset(seed, obs)
    }
    fn step(&mut self, a: &[f64], obs: &mut [f64]) -> zoac_core::Result<zoac_core::Step> {
        let mut st = self.0.step(a, obs)?;
        st.truncated = false;
        Ok(st)
    }
}

#[test]
fn a_task_without_a_time_limit_trains_but_is_not_evaluated() {
    let unlimited = || Ok(Unlimited(Reach::new(40)));
    // Evaluation would run until the episode ends, which it need not: refused up front.
    let e = Trainer::new(zoac_config(1), unlimited, lin())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("eval_every") && e.contains("time limit"), "{e}");
    // Without evaluation ZOAC trains (its segments need no episode end)...
    let mut c = zoac_config(1);
    c.eval_every = 0;
    let mut t = Trainer::new(c, unlimited, lin()).unwrap();
    let r = t.iterate().unwrap();
    assert!(r.env_steps > 0 && r.eval_return.is_none());
    // ...and an explicit evaluation is an error, not an endless loop.
    let e = t.evaluate().unwrap_err().to_string();
    assert!(e.contains("time limit"), "{e}");
    // ES perturbs per episode and needs the limit whatever the evaluation.
    let mut es = es_config(1, 0.0);
    es.eval_every = 0;
    let e = Trainer::new(es, unlimited, lin())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("algorithm"), "{e}");
    // `run_episode` itself reports an episode that outlasts its step cap on such a task.
    let mut env = Unlimited(Reach::new(40));
    let mut still = common::Lin { w: vec![0.0; 6] };
    let norm = zoac_core::ObsNormalizer::identity(3, false, 10.0);
    let noise = zoac_core::trainer::EpisodeNoise {
        obs_std: 0.0,
        rng: None,
    };
    let e = zoac_core::trainer::run_episode(&mut env, &mut still, &norm, 1, 50, noise)
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_steps") && e.contains("50"), "{e}");
    // Bad episode settings are named: negative or unseeded observation noise, a std of 0.
    let mut env = Reach::new(40);
    let episode = |env: &mut Reach, norm: &zoac_core::ObsNormalizer, obs_std: f64| {
        let mut still = common::Lin { w: vec![0.0; 6] };
        let noise = zoac_core::trainer::EpisodeNoise { obs_std, rng: None };
        zoac_core::trainer::run_episode(env, &mut still, norm, 1, 50, noise)
            .map_err(|e| e.to_string())
    };
    assert!(episode(&mut env, &norm, 0.0).is_ok());
    for (std, want) in [
        (-0.1, "obs_std"),
        (f64::NAN, "obs_std"),
        (0.1, "needs an RNG"),
    ] {
        let e = episode(&mut env, &norm, std).unwrap_err();
        assert!(e.contains(want), "{std}: {e}");
    }
    let mut zero = zoac_core::ObsNormalizer::identity(3, true, 10.0);
    zero.std[1] = 0.0;
    let e = episode(&mut env, &zero, 0.0).unwrap_err();
    assert!(e.contains("normalizer.std"), "{e}");
}

/// `run` with a step budget keeps the best evaluation within it: the last iteration overshoots
/// the budget, and its evaluation (the paper's "max return within T steps" leaves it out) is
/// reported but not kept, even where it is the best one.
#[test]
fn the_best_is_the_best_evaluation_within_the_step_budget() {
    let mut c = zoac_config(3);
    c.eval_every = 1;
    struct Log(Vec<IterReport>);
    impl zoac_core::Observer for Log {
        fn observe(&mut self, r: &IterReport) -> zoac_core::Result<zoac_core::Control> {
            self.0.push(r.clone());
            Ok(zoac_core::Control::Continue)
        }
    }
    let best_of = |reports: &[IterReport], within: u64| {
        reports
            .iter()
            .filter(|r| r.env_steps <= within)
            .filter_map(|r| r.eval_return.map(|e| (e, r.iteration, r.env_steps)))
            .fold(None, |b: Option<(f64, u64, u64)>, x| match b {
                Some(b) if b.0 >= x.0 => Some(b),
                _ => Some(x),
            })
            .unwrap()
    };
    // An iteration is at most 3 workers × 42 steps. Budgets ending inside iterations 2..=8:
    // the best is always the best report within the budget, and with some budget the
    // overshooting evaluation is the best of all reports (so the rule changes what is kept).
    let mut excluded_a_better_one = false;
    for iters in 1..8u64 {
        let budget = iters * 126 + 17;
        let mut t = Trainer::new(c.clone(), factory(), lin()).unwrap();
        let mut log = Log(Vec::new());
        let limits = RunLimits {
            max_env_steps: Some(budget),
            ..RunLimits::default()
        };
        t.run(&limits, &mut [&mut log]).unwrap();
        // The run's budget applied while it ran; the trainer's own setting (none) is back.
        assert_eq!(t.best_budget(), None);
        let last = log.0.last().unwrap();
        assert!(last.env_steps >= budget && last.eval_return.is_some());
        let (ret, iteration, env_steps) = best_of(&log.0, budget);
        assert_eq!(t.best().map(|b| b.0), Some(ret));
        let at = t.best_at().unwrap();
        assert_eq!((at.iteration, at.env_steps), (iteration, env_steps));
        assert!(at.env_steps <= budget);
        excluded_a_better_one |= best_of(&log.0, u64::MAX).0 > ret;
    }
    assert!(
        excluded_a_better_one,
        "no budget cut off a better evaluation"
    );
    // Without a budget (iterate alone) every evaluation counts.
    let mut t = Trainer::new(c, factory(), lin()).unwrap();
    let reports: Vec<IterReport> = (0..7).map(|_| t.iterate().unwrap()).collect();
    assert_eq!(t.best_budget(), None);
    let (ret, iteration, _) = best_of(&reports, u64::MAX);
    assert_eq!(t.best().map(|b| b.0), Some(ret));
    assert_eq!(t.best_at().map(|a| a.iteration), Some(iteration));
}

/// A run stopped at one step budget and resumed with a larger one keeps the same best as a run
/// straight to the larger budget: the first session's overshooting evaluation, left out under
/// its budget, counts under the larger one, also through a checkpoint file.
#[test]
fn a_resumed_run_with_more_steps_keeps_the_straight_runs_best() {
    use zoac_core::mlp_critic::MlpCritic;
    let mut c = zoac_config(3);
    c.eval_every = 1;
    let full_budget = 8 * 126 + 17;
    let run_to = |t: &mut Trainer<_, _>, budget: u64| {
        let limits = RunLimits {
            max_env_steps: Some(budget),
            ..RunLimits::default()
        };
        t.run(&limits, &mut []).unwrap();
    };
    let mut straight = Trainer::new(c.clone(), factory(), lin()).unwrap();
    run_to(&mut straight, full_budget);
    let want = straight
        .best()
        .map(|(r, th, n)| (r, th.to_vec(), n.clone()));
    let dir = std::env::temp_dir().join(format!("zoac-best-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut carried_one = false;
    for iters in 1..8u64 {
        let mut first = Trainer::new(c.clone(), factory(), lin()).unwrap();
        run_to(&mut first, iters * 126 + 17);
        let kept = first.past_budget_evals().to_vec();
        let path = dir.join(format!("ckpt-{iters}.json"));
        first.checkpoint().unwrap().save(&path).unwrap();
        let ck: Checkpoint<MlpCritic> = Checkpoint::load(&path).unwrap();
        assert_eq!(ck.best_past_budget, kept);
        let mut resumed = Trainer::resume(ck, factory(), lin()).unwrap();
        run_to(&mut resumed, full_budget);
        let got = resumed.best().map(|(r, th, n)| (r, th.to_vec(), n.clone()));
        assert_eq!(got, want, "stopped at {iters} iterations");
        assert_eq!(resumed.best_at(), straight.best_at(), "{iters}");
        // Did the kept evaluation decide it? (Some first budget must, or this tests nothing.)
        carried_one |= kept
            .first()
            .is_some_and(|k| Some(k.at) == straight.best_at());
    }
    assert!(
        carried_one,
        "no first session's past-budget evaluation was the best"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_checkpoint_is_checked_before_it_is_resumed() {
    use zoac_core::mlp_critic::MlpCritic;
    let mut t = Trainer::new(zoac_config(1), factory(), lin()).unwrap();
    for _ in 0..2 {
        t.iterate().unwrap();
    }
    let ck: Checkpoint<MlpCritic> = t.checkpoint().unwrap();
    assert!(Trainer::resume(ck.clone(), factory(), lin()).is_ok());
    let refused = |ck: Checkpoint<MlpCritic>| {
        Trainer::resume(ck, factory(), lin())
            .err()
            .expect("refused")
            .to_string()
    };
    // Its config is validated as a new run's is (a clip of −1 would panic in `clamp`).
    let mut bad = ck.clone();
    bad.config.obs_norm.clip = -1.0;
    let e = refused(bad);
    assert!(e.contains("obs_norm.clip"), "{e}");
    let mut bad = ck.clone();
    if let Algorithm::Zoac(z) = &mut bad.config.algorithm {
        z.rollout_len = 0;
    }
    assert!(refused(bad).contains("rollout_len"));
    // The running statistic, the actor's optimizer and the best policy fit the run.
    let mut bad = ck.clone();
    bad.obs_stat.m2.pop();
    assert!(refused(bad).contains("m2"));
    let mut bad = ck.clone();
    bad.obs_stat.mean[1] = f64::NAN;
    assert!(refused(bad).contains("non-finite"));
    let mut bad = ck.clone();
    bad.actor_opt =
        Some(zoac_core::optim::Adam::new(5, zoac_core::optim::AdamConfig::default()).unwrap());
    assert!(refused(bad).contains("actor optimizer"));
    let mut bad = ck.clone();
    let other = zoac_core::optim::AdamConfig {
        lr: 0.5,
        ..zoac_core::optim::AdamConfig::default()
    };
    bad.actor_opt = Some(zoac_core::optim::Adam::new(6, other).unwrap());
    assert!(refused(bad).contains("actor optimizer's settings"));
    let mut bad = ck.clone();
    bad.best_theta = Some(vec![0.0; 5]);
    bad.best_normalizer = Some(ck.normalizer.clone());
    assert!(refused(bad).contains("best theta"));
    let mut bad = ck.clone();
    bad.best_theta = Some(vec![0.0; 6]);
    bad.best_normalizer = None;
    assert!(refused(bad).contains("together"));
    // The best evaluation cannot come after the checkpoint, nor without its return.
    assert_eq!(ck.best_at.map(|a| a.iteration), Some(2));
    let mut bad = ck.clone();
    bad.best_at = Some(zoac_core::BestAt {
        iteration: 3,
        env_steps: ck.env_steps,
    });
    assert!(refused(bad).contains("later than the checkpoint"));
    let mut bad = ck.clone();
    bad.best_eval = None;
    bad.best_theta = None;
    bad.best_normalizer = None;
    assert!(refused(bad).contains("without its return"));
    // Kept past-budget evaluations fit the run, are finite, in order, and not later than it.
    let kept = |eval_return: f64, theta_len: usize, env_steps: u64| zoac_core::PastBudgetEval {
        eval_return,
        theta: vec![0.0; theta_len],
        normalizer: ck.normalizer.clone(),
        at: zoac_core::BestAt {
            iteration: 2,
            env_steps,
        },
    };
    let mut good = ck.clone();
    good.best_past_budget = vec![kept(1.0, 6, 1), kept(2.0, 6, ck.env_steps)];
    assert!(Trainer::resume(good, factory(), lin()).is_ok());
    for (list, want) in [
        (vec![kept(1.0, 5, 1)], "past-budget theta"),
        (vec![kept(f64::NAN, 6, 1)], "past-budget evaluation return"),
        (vec![kept(1.0, 6, 2), kept(2.0, 6, 1)], "out of order"),
        (
            vec![kept(1.0, 6, ck.env_steps + 1)],
            "later than the checkpoint",
        ),
    ] {
        let mut bad = ck.clone();
        bad.best_past_budget = list;
        let e = refused(bad);
        assert!(e.contains(want), "{want}: {e}");
    }
    // A checkpoint that JSON cannot hold (a non-finite number would be written as `null`)
    // is refused when saved, and nothing is written.
    let mut bad = ck.clone();
    bad.workers[0].episode_return = f64::INFINITY;
    let path = std::env::temp_dir().join(format!("zoac-bad-ckpt-{}.json", std::process::id()));
    let e = bad.save(&path).unwrap_err().to_string();
    assert!(e.contains("would not load back"), "{e}");
    assert!(!path.exists());
    ck.save(&path).unwrap();
    assert_eq!(Checkpoint::<MlpCritic>::load(&path).unwrap(), ck);
    std::fs::remove_file(&path).ok();
    // A normalizer with a bad clip is refused by `normalize` too, never a panic.
    let mut n = ck.normalizer.clone();
    n.clip = f64::NAN;
    let mut out = vec![0.0; 3];
    assert!(n.normalize(&[0.0, 1.0, 2.0], &mut out).is_err());
}

/// ZOAC with γ = 0.5 (so a state 7 steps before the 40-step time limit already counts towards
/// the critic's bias: 0.5⁷ ≤ 0.01 < 0.5⁶), evaluated every iteration.
fn bias_config() -> TrainConfig {
    let mut c = zoac_config(5);
    if let Algorithm::Zoac(z) = &mut c.algorithm {
        z.gamma = 0.5;
    }
    c.eval_every = 1;
    c
}

#[test]
fn critic_bias_equals_a_direct_computation() {
    use zoac_core::seed::{Stream, derive_seed};
    use zoac_core::{Critic, Env, Policy};
    let gamma: f64 = 0.5;
    // With a reward shift and scale the critic learns `(r − shift) · scale`: V^π is of the
    // same rewards, while the evaluation return stays the task's.
    for (shift, scale) in [(0.0, 1.0), (0.7, 1.0), (0.7, 3.0)] {
        let mut c = bias_config();
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.reward_shift = shift;
            z.reward_scale = scale;
        }
        let mut t = Trainer::new(c.clone(), factory(), lin()).unwrap();
        let mut seen = 0;
        for _ in 0..5 {
            let r = t.iterate().unwrap();
            // The engine flushed the fit on this iteration's data before evaluating.
            assert_eq!(t.flush().unwrap(), None);
            let mut critic = t.critic().unwrap().clone();
            let mut policy = t.policy().unwrap();
            let norm = t.normalizer().clone();
            // Replay the evaluation episodes (their seeds are the engine's evaluation seeds).
            let (mut diff, mut vpi, mut count) = (0.0, 0.0, 0usize);
            let mut rets = Vec::new();
            for j in 0..c.eval_episodes {
                let mut env = Reach::new(40);
                let (mut raw, mut x, mut a) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 2]);
                env.reset(
                    Some(derive_seed(c.seed, Stream::EvalReset, j as u64, 0, 0)),
                    &mut raw,
                )
                .unwrap();
                let (mut states, mut rewards) = (Vec::new(), Vec::new());
                let terminated = loop {
                    norm.normalize(&raw, &mut x).unwrap();
                    states.extend_from_slice(&x);
                    policy.act(&x, &mut a).unwrap();
                    let st = env.step(&a, &mut raw).unwrap();
                    rewards.push(st.reward);
                    if st.done() {
                        break st.terminated;
                    }
                };
                rets.push(rewards.iter().sum::<f64>());
                let n = rewards.len();
                let mut v = vec![0.0; n];
                critic.values(&states, &mut v).unwrap();
                for (s, &vs) in v.iter().enumerate() {
                    // V^π by the definition, forward: Σ_k γ^k r_{s+k} over the episode.
                    let g: f64 = (s..n)
                        .map(|k| gamma.powi((k - s) as i32) * ((rewards[k] - shift) * scale))
                        .sum();
                    // A truncated episode's state counts when the unseen rewards weigh ≤ 1 %.
                    if terminated || gamma.powi((n - s) as i32) <= 0.01 {
                        diff += vs - g;
                        vpi += g;
                        count += 1;
                    }
                }
            }
            let mean = rets.iter().sum::<f64>() / rets.len() as f64;
            assert!(
                (r.eval_return.unwrap() - mean).abs() < 1e-9,
                "the replay is the evaluation"
            );
            assert!(count > 0);
            let (bias, value) = (r.value_bias.unwrap(), r.value_pi.unwrap());
            assert!(
                (bias - diff / count as f64).abs() < 1e-9,
                "{bias} vs {}",
                diff / count as f64
            );
            assert!((value - vpi / count as f64).abs() < 1e-9);
            seen += 1;
        }
        assert_eq!(seen, 5);
    }
    let c = bias_config();
    // γ = 0.99 and 40-step episodes that (almost) never terminate: no state's value is known
    // to 1 %, so there is no bias to report rather than a wrong one.
    let mut c99 = c.clone();
    if let Algorithm::Zoac(z) = &mut c99.algorithm {
        z.gamma = 0.99;
    }
    let mut t = Trainer::new(c99, factory(), lin()).unwrap();
    let r = t.iterate().unwrap();
    assert!(r.eval_return.is_some());
    assert_eq!((r.value_bias, r.value_pi), (None, None));
    // No critic, no bias.
    let mut es = es_config(1, 0.0);
    es.eval_every = 1;
    let mut t = Trainer::new(es, factory(), lin()).unwrap();
    let r = t.iterate().unwrap();
    assert!(r.eval_return.is_some() && r.value_bias.is_none());
}

#[test]
fn evaluating_does_not_change_the_training() {
    let with = bias_config();
    let mut without = with.clone();
    without.eval_every = 0;
    for threads in [1, 2] {
        let (ta, ra) = run_iters(&with, threads, 6);
        let (tb, rb) = run_iters(&without, threads, 6);
        assert_eq!(ta, tb, "θ on {threads} threads");
        for (a, b) in ra.iter().zip(&rb) {
            assert!(a.eval_return.is_some() && a.value_bias.is_some());
            assert_eq!(a.critic_loss, b.critic_loss);
            assert_eq!(a.train_return, b.train_return);
        }
    }
}

/// A checkpoint records the task's fingerprint; a resume on a task with another one (another
/// model file, say) is refused, while checkpoints without one (older ones, tasks without a
/// fingerprint) resume as before.
#[test]
fn resume_refuses_a_task_with_another_fingerprint() {
    let on = |print: Option<&'static str>| {
        move || {
            let mut r = Reach::new(40);
            r.fingerprint = print.map(String::from);
            Ok(r)
        }
    };
    let mut t = Trainer::new(zoac_config(5), on(Some("model-a")), lin()).unwrap();
    t.iterate().unwrap();
    let ck = t.checkpoint().unwrap();
    assert_eq!(ck.task_fingerprint.as_deref(), Some("model-a"));
    let json = serde_json::to_string(&ck).unwrap();
    let back: Checkpoint<zoac_core::mlp_critic::MlpCritic> = serde_json::from_str(&json).unwrap();
    assert_eq!(back, ck);
    Trainer::resume(ck.clone(), on(Some("model-a")), lin()).unwrap();
    for other in [Some("model-b"), None] {
        let e = Trainer::resume(ck.clone(), on(other), lin())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("fingerprint"), "{e}");
        assert!(e.contains("model-a"), "{e}");
        assert!(e.contains(other.unwrap_or("absent")), "{e}");
    }
    // Older checkpoints have no fingerprint and resume on any task.
    let old = Checkpoint {
        task_fingerprint: None,
        ..ck
    };
    Trainer::resume(old, on(Some("model-b")), lin()).unwrap();
    // A task without one writes none.
    let mut t = Trainer::new(zoac_config(5), factory(), lin()).unwrap();
    t.iterate().unwrap();
    let json = serde_json::to_string(&t.checkpoint().unwrap()).unwrap();
    assert!(!json.contains("task_fingerprint"), "{json}");
}

/// Evaluation episodes run in chunks of a few slots per thread (not one task instance per
/// episode); each episode depends only on its seed, so the returns and the critic's bias are
/// the same on any thread count, and a longer evaluation begins with a shorter one's returns.
#[test]
fn many_evaluation_episodes_do_not_depend_on_the_chunking() {
    let run = |threads: usize, episodes: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut config = TrainConfig {
                eval_every: 1,
                eval_episodes: episodes,
                ..zoac_config(5)
            };
            if let Algorithm::Zoac(z) = &mut config.algorithm {
                z.gamma = 0.5; // a short horizon, so the 40-step episodes have counted states
            }
            let mut t = Trainer::new(config, factory(), lin()).unwrap();
            let reports: Vec<IterReport> = (0..2).map(|_| t.iterate().unwrap()).collect();
            (t.evaluate().unwrap(), strip_times(reports))
        })
    };
    let (rets, reports) = run(1, 70); // chunks of 16 slots
    assert_eq!(rets.len(), 70);
    assert!(reports.iter().all(|r| r.value_bias.is_some()));
    assert_eq!(run(2, 70), (rets.clone(), reports.clone()));
    assert_eq!(run(8, 70), (rets.clone(), reports)); // chunks of 32
    assert_eq!(run(1, 10).0, rets[..10]);
}

/// Counters near `u64::MAX` (a hand-edited checkpoint) stop the run with an error naming the
/// counter instead of wrapping around to iteration 0 and reusing its random streams.
#[test]
fn counters_that_would_overflow_are_errors() {
    let mut t = Trainer::new(zoac_config(5), factory(), lin()).unwrap();
    t.iterate().unwrap();
    let ck = t.checkpoint().unwrap();
    for (iteration, env_steps, needle) in
        [(u64::MAX, 0, "iteration"), (1, u64::MAX - 3, "env_steps")]
    {
        let edited = Checkpoint {
            iteration,
            env_steps,
            ..ck.clone()
        };
        let mut r = Trainer::resume(edited, factory(), lin()).unwrap();
        let e = r.iterate().unwrap_err().to_string();
        assert!(e.contains(needle) && e.contains("overflow"), "{e}");
    }
}

/// `critic_loss` reports the fit on the previous iteration's data in every mode: none in the
/// first row, then a finite loss in each. The first iteration's rollouts are the same with and
/// without `advantages_after_fit` (both use θ₀), and so is the critic fitted on them, so the
/// second row's loss is equal in both modes; by the third the actors differ, and so do the
/// data and the loss.
#[test]
fn critic_loss_is_the_fit_on_the_previous_iterations_data() {
    let losses = |aaf: bool| {
        let mut c = zoac_config(3);
        c.eval_every = 0;
        if let Algorithm::Zoac(z) = &mut c.algorithm {
            z.advantages_after_fit = aaf;
        }
        let (_, reports) = run_iters(&c, 1, 3);
        reports.iter().map(|r| r.critic_loss).collect::<Vec<_>>()
    };
    let (before, after) = (losses(false), losses(true));
    for l in [&before, &after] {
        assert_eq!(l[0], None);
        assert!(
            l[1..].iter().all(|x| x.is_some_and(f64::is_finite)),
            "{l:?}"
        );
    }
    assert_eq!(before[1], after[1]);
    assert_ne!(before[2], after[2]);
}

/// `theta_norm` and `step_norm` are the lengths of θ after the iteration and of what the
/// iteration changed in it, for ZOAC, ES and a resumed run alike; with the actor's step one
/// iteration late the first iteration applies none.
#[test]
fn theta_and_step_norms_measure_theta() {
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let cases = [
        ("zoac", zoac_config(3)),
        ("delayed", delayed(zoac_config(3))),
        ("es", es_config(3, 0.0)),
    ];
    for (what, c) in cases {
        let mut t = Trainer::new(c, factory(), lin()).unwrap();
        for i in 0..4 {
            let before = t.theta().to_vec();
            let r = t.iterate().unwrap();
            let after = t.theta();
            let step = norm(&mut after.iter().zip(&before).map(|(a, b)| a - b));
            let length = norm(&mut after.iter().copied());
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.max(1e-300);
            assert!(
                close(r.step_norm, step),
                "{what} {i}: {} vs {step}",
                r.step_norm
            );
            assert!(
                close(r.theta_norm, length),
                "{what} {i}: {} vs {length}",
                r.theta_norm
            );
            if what == "delayed" && i == 0 {
                assert_eq!(r.step_norm, 0.0, "{what}: no step before the first fit");
            } else {
                assert!(r.step_norm > 0.0, "{what} {i}");
            }
        }
        // A resumed trainer measures its first step from the checkpoint's θ.
        let ckpt = t.checkpoint().unwrap();
        let before = t.theta().to_vec();
        let mut resumed = Trainer::resume(ckpt, factory(), lin()).unwrap();
        let r = resumed.iterate().unwrap();
        let step = norm(&mut resumed.theta().iter().zip(&before).map(|(a, b)| a - b));
        assert!((r.step_norm - step).abs() <= 1e-12 * step, "{what} resumed");
    }
}
