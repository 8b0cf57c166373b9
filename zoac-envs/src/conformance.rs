//! Conformance replay: runs a task (the nine MuJoCo tasks, Pendulum-v1,
//! MountainCarContinuous-v0) against a reference trajectory recorded from Python
//! Gymnasium 1.4.0 + MuJoCo 3.17.0 (`tools/record_reference.py`, layout of the spec's §7.1) and
//! reports the largest differences.
//!
//! * [`Mode::Trajectory`] (§7.2): start from the recorded reset state (`mj_resetData`,
//!   qpos/qvel, `mj_forward`) and replay every recorded action; observations should be
//!   bit-identical when linked to the wheel's libmujoco.
//! * [`Mode::OneStep`] (§7.3): before each step, restore the state recorded before it
//!   (`mj_setState(…, mjSTATE_INTEGRATION)` and the lagged velocity position); robust to
//!   ulp-level differences between libmujoco builds.
//!
//! Where the reference holds Gymnasium's numeric `info` (every step, and the reset), each value
//! is compared with ours ([`MujocoEnv::info`](crate::mujoco::MujocoEnv::info), arrays flattened
//! as `name[i]`) by the reward's measure, its bits are compared too, and the two key sets must
//! be equal.
//!
//! ```no_run
//! use zoac_envs::conformance::{Mode, replay_file};
//! let report = replay_file("zoac-envs/tests/fixtures/Hopper-v5.json".as_ref(), Mode::Trajectory)?;
//! println!("{report}");
//! assert!(report.passes(1e-12, 1e-6));
//! # Ok::<(), zoac_envs::EnvError>(())
//! ```

use crate::classic::{MountainCarContinuous, Pendulum, StateDtype};
use crate::error::EnvError;
use crate::mujoco::{
    Ant, HalfCheetah, Hopper, Humanoid, InvertedDoublePendulum, InvertedPendulum, MujocoFactory,
    Reacher, Swimmer, Task, Walker2d,
};
use crate::registry::decode_config;
use serde::{Deserialize, Deserializer};
use std::fmt;
use std::path::Path;
use zoac_core::Env;

/// Replay mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Replay the whole trajectory from the recorded reset state (§7.2).
    Trajectory,
    /// Restore the recorded state before every step (§7.3).
    OneStep,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mode::Trajectory => "trajectory",
            Mode::OneStep => "one-step",
        })
    }
}

/// A float that may be written as `"NaN"`, `"Infinity"` or `"-Infinity"`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F(pub f64);

impl<'de> Deserialize<'de> for F {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            N(f64),
            S(String),
        }
        match Raw::deserialize(d)? {
            Raw::N(v) => Ok(F(v)),
            Raw::S(s) => match s.as_str() {
                "NaN" => Ok(F(f64::NAN)),
                "Infinity" => Ok(F(f64::INFINITY)),
                "-Infinity" => Ok(F(f64::NEG_INFINITY)),
                other => Err(serde::de::Error::custom(format!("not a float: {other:?}"))),
            },
        }
    }
}

fn floats(v: &[F]) -> Vec<f64> {
    v.iter().map(|x| x.0).collect()
}

/// The numeric entries of a recorded Gymnasium `info` dict (their order is not significant): a
/// number (or `"NaN"`, `"Infinity"`, `"-Infinity"`) under its key, an array of numbers
/// flattened as `key[0]`, `key[1]`, …; booleans and other values are left out.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Info(pub Vec<(String, f64)>);

impl Info {
    /// The value recorded under `key` (a flattened name for array entries).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| *v)
    }
}

impl<'de> Deserialize<'de> for Info {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            One(F),
            Many(Vec<F>),
            Other(serde::de::IgnoredAny),
        }
        let map = std::collections::BTreeMap::<String, Raw>::deserialize(d)?;
        let mut out = Vec::new();
        for (k, v) in map {
            match v {
                Raw::One(x) => out.push((k, x.0)),
                Raw::Many(xs) => {
                    out.extend(
                        xs.iter()
                            .enumerate()
                            .map(|(i, x)| (format!("{k}[{i}]"), x.0)),
                    );
                }
                Raw::Other(_) => {}
            }
        }
        Ok(Info(out))
    }
}

/// The `meta` block of a reference file (fields the replay uses).
#[derive(Clone, Debug, Deserialize)]
pub struct Meta {
    /// Gymnasium id.
    pub env_id: String,
    /// TimeLimit in force.
    pub max_episode_steps: Option<usize>,
    /// Extra `gymnasium.make` arguments (`{}` = defaults).
    #[serde(default)]
    pub make_kwargs: serde_json::Value,
    /// Number of recorded steps.
    pub n_steps: usize,
    /// Classic tasks: dtype of `init.state` (`"float64"` / `"float32"`).
    #[serde(default)]
    pub state_dtype_init: Option<String>,
    /// Classic tasks: dtype of `steps[k].state`.
    #[serde(default)]
    pub state_dtype_steps: Option<String>,
}

/// A recorded MuJoCo state (`init`, or a step's post-step state).
#[derive(Clone, Debug, Deserialize)]
pub struct State {
    /// Observation.
    pub obs: Vec<F>,
    /// `qpos`.
    #[serde(default)]
    pub qpos: Vec<F>,
    /// `qvel`.
    #[serde(default)]
    pub qvel: Vec<F>,
    /// `mj_getState(…, mjSTATE_INTEGRATION)`.
    #[serde(default)]
    pub state_integration: Vec<F>,
    /// Pre-step position of the next velocity term.
    #[serde(default)]
    pub vel_pos: Vec<F>,
    /// Classic tasks: the state (`env.unwrapped.state`).
    #[serde(default)]
    pub state: Vec<F>,
    /// Gymnasium's numeric `info` (the reset info in `init`, the step info in a step); `None`
    /// when the file has none, and then it is not compared.
    #[serde(default)]
    pub info: Option<Info>,
}

/// One recorded step.
#[derive(Clone, Debug, Deserialize)]
pub struct StepRecord {
    /// Post-step state.
    #[serde(flatten)]
    pub state: State,
    /// Reward.
    pub reward: F,
    /// `terminated`.
    pub terminated: bool,
    /// `truncated`.
    pub truncated: bool,
}

/// A reference file.
#[derive(Clone, Debug, Deserialize)]
pub struct Reference {
    /// Metadata.
    pub meta: Meta,
    /// State after `reset(seed=0)`.
    pub init: State,
    /// The actions (exact float32 values as f64).
    pub actions: Vec<Vec<F>>,
    /// The recorded steps.
    pub steps: Vec<StepRecord>,
}

impl Reference {
    /// Reads and decodes a reference file.
    ///
    /// # Errors
    /// [`EnvError::Reference`] on I/O or decode errors.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let err = |reason: String| EnvError::Reference {
            path: path.display().to_string(),
            reason,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        serde_json::from_str(&text).map_err(|e| err(e.to_string()))
    }
}

/// A flag that differs on one step.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FlagMismatch {
    /// 0-based step.
    pub step: usize,
    /// `terminated` or `truncated`.
    pub flag: &'static str,
    /// Our value.
    pub ours: bool,
    /// The reference's value.
    pub reference: bool,
}

/// An info key that only one side has.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct InfoKeyMismatch {
    /// `"reset"` or `"step"`.
    pub info: &'static str,
    /// The key (array entries as `name[i]`).
    pub key: String,
    /// True when only our info has it, false when only the reference's has it.
    pub ours_only: bool,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// Gymnasium id.
    pub env_id: String,
    /// Mode used.
    pub mode: Mode,
    /// Steps compared.
    pub steps: usize,
    /// max |Δ| of the reset observation.
    pub reset_obs_max_abs: f64,
    /// max |Δobs| over all steps.
    pub obs_max_abs: f64,
    /// Step of `obs_max_abs`.
    pub obs_worst_step: usize,
    /// max |Δreward| / max(1, |reward|) over all steps.
    pub reward_max_rel: f64,
    /// Step of `reward_max_rel`.
    pub reward_worst_step: usize,
    /// max |Δ| of the internal state after each step: qpos and qvel for MuJoCo tasks, the
    /// state for classic ones (tells physics drift apart from observation bugs).
    pub state_max_abs: f64,
    /// Steps on which `terminated` or `truncated` differ.
    pub flag_mismatches: Vec<FlagMismatch>,
    /// max |Δ| / max(1, |value|) over the reset info's values (the reward's measure).
    pub reset_info_max_rel: f64,
    /// max |Δ| / max(1, |value|) over every step's info values.
    pub info_max_rel: f64,
    /// Step of `info_max_rel`.
    pub info_worst_step: usize,
    /// Key of `info_max_rel` (empty while it is 0).
    pub info_worst_key: String,
    /// Info values compared (reset and steps).
    pub info_values: usize,
    /// Compared info values whose bits differ from the reference's (`-0.0` ≠ `0.0`).
    pub info_bit_mismatches: usize,
    /// Keys only one side's info has (each reported once per `reset` / `step`).
    pub info_key_mismatches: Vec<InfoKeyMismatch>,
}

impl Report {
    /// True when the reset and step observations are within `obs_tol`, rewards and info values
    /// within `reward_rel_tol` relative, every flag matches and the info key sets are equal.
    pub fn passes(&self, obs_tol: f64, reward_rel_tol: f64) -> bool {
        self.reset_obs_max_abs <= obs_tol
            && self.obs_max_abs <= obs_tol
            && self.reward_max_rel <= reward_rel_tol
            && self.flag_mismatches.is_empty()
            && self.reset_info_max_rel <= reward_rel_tol
            && self.info_max_rel <= reward_rel_tol
            && self.info_key_mismatches.is_empty()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({}, {} steps): reset obs max|Δ| {:.3e}, obs max|Δ| {:.3e} (step {}), reward max rel|Δ| {:.3e} (step {}), state max|Δ| {:.3e}, flag mismatches {}, reset info max rel|Δ| {:.3e}, info max rel|Δ| {:.3e} (step {}{}{}), info values {} ({} not bit-identical), info key mismatches {}",
            self.env_id,
            self.mode,
            self.steps,
            self.reset_obs_max_abs,
            self.obs_max_abs,
            self.obs_worst_step,
            self.reward_max_rel,
            self.reward_worst_step,
            self.state_max_abs,
            self.flag_mismatches.len(),
            self.reset_info_max_rel,
            self.info_max_rel,
            self.info_worst_step,
            if self.info_worst_key.is_empty() {
                ""
            } else {
                ", "
            },
            self.info_worst_key,
            self.info_values,
            self.info_bit_mismatches,
            self.info_key_mismatches.len()
        )
    }
}

/// The task ids the replay supports: the nine MuJoCo tasks and the two classic ones.
pub const SUPPORTED: &[&str] = &[
    InvertedPendulum::ID,
    InvertedDoublePendulum::ID,
    Hopper::ID,
    Walker2d::ID,
    HalfCheetah::ID,
    Ant::ID,
    Swimmer::ID,
    Reacher::ID,
    Humanoid::ID,
    Pendulum::ID,
    MountainCarContinuous::ID,
];

/// Reads a reference file and replays it.
///
/// # Errors
/// As [`Reference::load`] and [`replay`].
pub fn replay_file(path: &Path, mode: Mode) -> Result<Report, EnvError> {
    replay(&Reference::load(path)?, mode)
}

/// Replays a reference in the given mode.
///
/// # Errors
/// [`EnvError::UnknownTask`] for an id outside [`SUPPORTED`], a task that cannot be built,
/// a reference whose sizes do not fit the task, or a task error during a step.
pub fn replay(r: &Reference, mode: Mode) -> Result<Report, EnvError> {
    match r.meta.env_id.as_str() {
        InvertedPendulum::ID => run::<InvertedPendulum>(r, mode),
        InvertedDoublePendulum::ID => run::<InvertedDoublePendulum>(r, mode),
        Hopper::ID => run::<Hopper>(r, mode),
        Walker2d::ID => run::<Walker2d>(r, mode),
        HalfCheetah::ID => run::<HalfCheetah>(r, mode),
        Ant::ID => run::<Ant>(r, mode),
        Swimmer::ID => run::<Swimmer>(r, mode),
        Reacher::ID => run::<Reacher>(r, mode),
        Humanoid::ID => run::<Humanoid>(r, mode),
        Pendulum::ID => {
            let mut env =
                Pendulum::new(config::<crate::classic::PendulumConfig>(Pendulum::ID, r)?)?;
            compare(&mut env, Pendulum::ID, r, mode)
        }
        MountainCarContinuous::ID => {
            let c = config::<crate::classic::MountainCarContinuousConfig>(
                MountainCarContinuous::ID,
                r,
            )?;
            let mut env = MountainCarContinuous::new(c)?;
            compare(&mut env, MountainCarContinuous::ID, r, mode)
        }
        other => Err(EnvError::UnknownTask {
            id: other.to_string(),
            known: SUPPORTED.join(", "),
        }),
    }
}

fn max_abs_diff(a: &[f64], b: &[F]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter().zip(b).fold(0.0, |m, (x, y)| {
        let d = (x - y.0).abs();
        if d.is_nan() || d > m {
            if d.is_nan() { f64::INFINITY } else { d }
        } else {
            m
        }
    })
}

/// A task the replay can put into a recorded state.
trait Replayable: Env {
    /// Trajectory start: the recorded reset state; writes the reset observation.
    fn start(&mut self, r: &Reference, obs: &mut [f64]) -> Result<(), EnvError>;
    /// One-step mode: the state recorded before step `k`.
    fn restore_before(
        &mut self,
        r: &Reference,
        k: usize,
        scratch: &mut [f64],
    ) -> Result<(), EnvError>;
    /// max |Δ| of the internal state after a step.
    fn state_diff(&self, rec: &State) -> f64;
    /// The keys and values of the last step's info.
    fn step_info(&self) -> (&[&'static str], &[f64]) {
        (&[], &[])
    }
    /// The keys and values of the last reset's info.
    fn start_info(&self) -> (&[&'static str], &[f64]) {
        (&[], &[])
    }
}

fn prev(r: &Reference, k: usize) -> Result<&State, EnvError> {
    if k == 0 {
        Ok(&r.init)
    } else {
        r.steps
            .get(k - 1)
            .map(|s| &s.state)
            .ok_or_else(|| EnvError::Reference {
                path: r.meta.env_id.clone(),
                reason: format!("no step {}", k - 1),
            })
    }
}

impl<T: Task> Replayable for crate::mujoco::MujocoEnv<T> {
    fn start(&mut self, r: &Reference, obs: &mut [f64]) -> Result<(), EnvError> {
        self.reset_to(&floats(&r.init.qpos), &floats(&r.init.qvel), obs)
    }
    fn restore_before(
        &mut self,
        r: &Reference,
        k: usize,
        _scratch: &mut [f64],
    ) -> Result<(), EnvError> {
        let p = prev(r, k)?;
        self.set_integration_state(&floats(&p.state_integration), &floats(&p.vel_pos))
    }
    fn state_diff(&self, rec: &State) -> f64 {
        max_abs_diff(self.data().qpos(), &rec.qpos).max(max_abs_diff(self.data().qvel(), &rec.qvel))
    }
    fn step_info(&self) -> (&[&'static str], &[f64]) {
        (self.info_names(), self.info())
    }
    fn start_info(&self) -> (&[&'static str], &[f64]) {
        (self.reset_info_names(), self.reset_info())
    }
}

fn state2(s: &State, id: &str) -> Result<[f64; 2], EnvError> {
    match s.state[..] {
        [a, b] => Ok([a.0, b.0]),
        _ => Err(EnvError::Reference {
            path: id.to_string(),
            reason: format!("state has {} values, expected 2", s.state.len()),
        }),
    }
}

impl Replayable for Pendulum {
    fn start(&mut self, r: &Reference, obs: &mut [f64]) -> Result<(), EnvError> {
        self.set_state(state2(&r.init, Pendulum::ID)?, obs)
    }
    fn restore_before(
        &mut self,
        r: &Reference,
        k: usize,
        scratch: &mut [f64],
    ) -> Result<(), EnvError> {
        self.set_state(state2(prev(r, k)?, Pendulum::ID)?, scratch)
    }
    fn state_diff(&self, rec: &State) -> f64 {
        max_abs_diff(&self.state(), &rec.state)
    }
}

fn dtype(s: &Option<String>) -> StateDtype {
    if s.as_deref() == Some("float32") {
        StateDtype::F32
    } else {
        StateDtype::F64
    }
}

impl Replayable for MountainCarContinuous {
    fn start(&mut self, r: &Reference, obs: &mut [f64]) -> Result<(), EnvError> {
        let s = state2(&r.init, MountainCarContinuous::ID)?;
        self.set_state(s, dtype(&r.meta.state_dtype_init), obs)
    }
    fn restore_before(
        &mut self,
        r: &Reference,
        k: usize,
        scratch: &mut [f64],
    ) -> Result<(), EnvError> {
        let d = if k == 0 {
            &r.meta.state_dtype_init
        } else {
            &r.meta.state_dtype_steps
        };
        self.set_state(
            state2(prev(r, k)?, MountainCarContinuous::ID)?,
            dtype(d),
            scratch,
        )
    }
    fn state_diff(&self, rec: &State) -> f64 {
        max_abs_diff(&self.state(), &rec.state)
    }
}

/// The task config from the reference's `make_kwargs` and time limit.
fn config<C: serde::de::DeserializeOwned + Default>(
    id: &str,
    r: &Reference,
) -> Result<C, EnvError> {
    let mut kwargs = match &r.meta.make_kwargs {
        serde_json::Value::Object(m) => m.clone(),
        _ => serde_json::Map::new(),
    };
    kwargs.insert(
        "max_episode_steps".into(),
        match r.meta.max_episode_steps {
            Some(m) => serde_json::Value::from(m),
            None => serde_json::Value::Null,
        },
    );
    decode_config(id, Some(&serde_json::Value::Object(kwargs)))
}

fn run<T: Task>(r: &Reference, mode: Mode) -> Result<Report, EnvError> {
    let factory = MujocoFactory::<T>::new(config::<T::Config>(T::ID, r)?)?;
    let mut env = factory.make_env()?;
    compare(&mut env, T::ID, r, mode)
}

fn compare<E: Replayable>(
    env: &mut E,
    id: &str,
    r: &Reference,
    mode: Mode,
) -> Result<Report, EnvError> {
    let n = r.meta.n_steps.min(r.steps.len()).min(r.actions.len());
    let mut obs = vec![0.0; env.obs_dim()];
    let mut scratch = vec![0.0; env.obs_dim()];
    env.start(r, &mut obs)?;
    let mut report = Report {
        env_id: id.to_string(),
        mode,
        steps: n,
        reset_obs_max_abs: max_abs_diff(&obs, &r.init.obs),
        obs_max_abs: 0.0,
        obs_worst_step: 0,
        reward_max_rel: 0.0,
        reward_worst_step: 0,
        state_max_abs: 0.0,
        flag_mismatches: Vec::new(),
        reset_info_max_rel: 0.0,
        info_max_rel: 0.0,
        info_worst_step: 0,
        info_worst_key: String::new(),
        info_values: 0,
        info_bit_mismatches: 0,
        info_key_mismatches: Vec::new(),
    };
    if let Some(want) = &r.init.info {
        let (names, values) = env.start_info();
        let worst = compare_info(&mut report, "reset", names, values, want);
        report.reset_info_max_rel = worst.0;
    }
    let mut action = vec![0.0; env.act_dim()];
    for k in 0..n {
        let (Some(a), Some(rec)) = (r.actions.get(k), r.steps.get(k)) else {
            break;
        };
        if mode == Mode::OneStep {
            env.restore_before(r, k, &mut scratch)?;
        }
        crate::error::check_len("actions[k]", action.len(), a.len())?;
        for (d, s) in action.iter_mut().zip(a) {
            *d = s.0 as f32 as f64;
        }
        let step = env
            .step(&action, &mut obs)
            .map_err(|e| EnvError::Reference {
                path: format!("{id} step {k}"),
                reason: e.to_string(),
            })?;
        let d = max_abs_diff(&obs, &rec.state.obs);
        if d > report.obs_max_abs {
            report.obs_max_abs = d;
            report.obs_worst_step = k;
        }
        let want = rec.reward.0;
        let rel = (step.reward - want).abs() / want.abs().max(1.0);
        let rel = if rel.is_nan() { f64::INFINITY } else { rel };
        if rel > report.reward_max_rel {
            report.reward_max_rel = rel;
            report.reward_worst_step = k;
        }
        report.state_max_abs = report.state_max_abs.max(env.state_diff(&rec.state));
        if let Some(want) = &rec.state.info {
            let (names, values) = env.step_info();
            let (rel, key) = compare_info(&mut report, "step", names, values, want);
            if rel > report.info_max_rel {
                report.info_max_rel = rel;
                report.info_worst_step = k;
                report.info_worst_key = key.to_string();
            }
        }
        for (flag, ours, theirs) in [
            ("terminated", step.terminated, rec.terminated),
            ("truncated", step.truncated, rec.truncated),
        ] {
            if ours != theirs {
                report.flag_mismatches.push(FlagMismatch {
                    step: k,
                    flag,
                    ours,
                    reference: theirs,
                });
            }
        }
    }
    Ok(report)
}

/// `|ours − want| / max(1, |want|)`, the reward's measure; 0 for equal bits, infinite for a NaN.
fn rel_diff(ours: f64, want: f64) -> f64 {
    if ours.to_bits() == want.to_bits() {
        return 0.0;
    }
    let rel = (ours - want).abs() / want.abs().max(1.0);
    if rel.is_nan() { f64::INFINITY } else { rel }
}

/// Compares our info (`names[i]` = `values[i]`) with a recorded one: counts the values and
/// those whose bits differ, notes keys only one side has (once per `which`), and returns the
/// largest relative difference and its key.
fn compare_info<'a>(
    report: &mut Report,
    which: &'static str,
    names: &[&'static str],
    values: &[f64],
    want: &'a Info,
) -> (f64, &'a str) {
    let mut worst = (0.0, "");
    let mut only = Vec::new();
    for (key, w) in &want.0 {
        let ours = names
            .iter()
            .position(|n| n == key)
            .and_then(|i| values.get(i));
        let Some(&ours) = ours else {
            only.push((key.as_str(), false));
            continue;
        };
        let rel = rel_diff(ours, *w);
        if rel > worst.0 {
            worst = (rel, key.as_str());
        }
        report.info_values += 1;
        report.info_bit_mismatches += usize::from(ours.to_bits() != w.to_bits());
    }
    only.extend(
        names
            .iter()
            .filter(|n| want.get(n).is_none())
            .map(|n| (*n, true)),
    );
    for (key, ours_only) in only {
        let m = InfoKeyMismatch {
            info: which,
            key: key.to_string(),
            ours_only,
        };
        if !report.info_key_mismatches.contains(&m) {
            report.info_key_mismatches.push(m);
        }
    }
    worst
}
