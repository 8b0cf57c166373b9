//! The generic MuJoCo task runner: [`Task`] (what differs between tasks), [`MujocoEnv`] (one
//! instance: its own `MjData`) and [`MujocoFactory`] (the shared compiled model).

use super::Data;
use crate::error::{EnvError, check_finite, check_len};
use crate::registry::{DynEnvFactory, decode_config};
use mujoco_rs::wrappers::{MjData, MjModel};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Debug;
use std::sync::Arc;
use zoac_core::seed::ZRng;
use zoac_core::{BoxSpace, Env, EnvFactory, EnvSnapshot, Step};

/// `mjSTATE_INTEGRATION`: everything `mj_step` depends on (qpos, qvel, act, warm start, ctrl,
/// applied forces, time, …).
pub(crate) const STATE_INTEGRATION: u32 = 16383;

/// MuJoCo's warning names, by index of `mjData.warning`.
const WARNINGS: [(&str, &str); 7] = [
    ("mjWARN_INERTIA", "a body's inertia is invalid"),
    (
        "mjWARN_CONTACTFULL",
        "MuJoCo ran out of room for contacts and dropped some",
    ),
    (
        "mjWARN_CNSTRFULL",
        "MuJoCo ran out of room for constraints and dropped some",
    ),
    (
        "mjWARN_BADQPOS",
        "the simulation became unstable and MuJoCo reset it",
    ),
    (
        "mjWARN_BADQVEL",
        "the simulation became unstable and MuJoCo reset it",
    ),
    (
        "mjWARN_BADQACC",
        "the simulation became unstable and MuJoCo reset it",
    ),
    (
        "mjWARN_BADCTRL",
        "a control was not finite and MuJoCo zeroed the controls",
    ),
];

// ANCHOR: task_trait
/// What distinguishes one MuJoCo task from another. Implemented by the task types
/// ([`Hopper`](super::Hopper), …); users rarely implement it.
pub trait Task: Clone + Debug + Send + Sync + Sized + 'static {
    /// The task's constructor arguments (Gymnasium's kwargs), with v5 defaults.
    type Config: Clone + Debug + PartialEq + Serialize + DeserializeOwned + Default + Send + Sync;
    /// The Gymnasium id, e.g. `"Hopper-v5"`.
    const ID: &'static str;
    /// The keys of the step info, in Gymnasium's order (`"x_position"`, …, `"reward_ctrl"`);
    /// [`Task::outcome`] writes one value per key. Array entries are flattened as `name[i]`.
    const INFO_KEYS: &'static [&'static str];
    /// The keys of the reset info, in Gymnasium's order (none by default); written by
    /// [`Task::reset_info`].
    const RESET_INFO_KEYS: &'static [&'static str] = &[];

    /// `xml_file` from the config (a name in the assets folder, or a path).
    fn xml_file(config: &Self::Config) -> &str;
    /// `frame_skip` from the config.
    fn frame_skip(config: &Self::Config) -> usize;
    /// The TimeLimit from the config (`None`: no limit).
    fn max_episode_steps(config: &Self::Config) -> Option<usize>;
    /// Checks the config values that do not need the model.
    ///
    /// # Errors
    /// [`EnvError::InvalidConfig`] naming the field.
    fn validate(config: &Self::Config) -> Result<(), EnvError>;
    /// Builds the task for a loaded model: checks the model's sizes, looks up ids.
    ///
    /// # Errors
    /// [`EnvError::ModelMismatch`] or [`EnvError::InvalidConfig`].
    fn build(config: &Self::Config, model: &MjModel) -> Result<Self, EnvError>;
    /// The config this task was built from.
    fn config(&self) -> &Self::Config;
    /// Observation length.
    fn obs_dim(&self) -> usize;
    /// Adds the reset noise: `qpos` holds `qpos0` and `qvel` zeros on entry.
    ///
    /// # Errors
    /// Only on a failure of the noise draw (never in practice).
    fn reset_noise(
        &self,
        rng: &mut ZRng,
        qpos: &mut [f64],
        qvel: &mut [f64],
    ) -> Result<(), EnvError>;
    /// The position the next step's velocity term starts from, read from `data` after a reset
    /// or a step (`[qpos[0], 0]`, the lagged torso `xpos`, the mass centre, …).
    fn vel_pos(&self, data: &Data) -> [f64; 2];
    /// Writes the observation read from `data` (`obs` has [`Task::obs_dim`] entries).
    fn observe(&self, data: &Data, obs: &mut [f64]);
    /// The reward and `terminated` of a step, given the action, the pre-step velocity position
    /// and `dt`; writes the step's info into `info` ([`Task::INFO_KEYS`] entries, in that
    /// order) from the same terms the reward is made of.
    fn outcome(
        &self,
        data: &Data,
        action: &[f64],
        before: [f64; 2],
        dt: f64,
        info: &mut [f64],
    ) -> (f64, bool);
    /// Writes the reset info read from `data` after a reset ([`Task::RESET_INFO_KEYS`]
    /// entries). The default writes nothing (for tasks without reset info).
    fn reset_info(&self, data: &Data, info: &mut [f64]) {
        let _ = (data, info);
    }
}
// ANCHOR_END: task_trait

/// The value of `name` in `values` (`names[i]` names `values[i]`).
fn lookup(names: &[&str], values: &[f64], name: &str) -> Option<f64> {
    let i = names.iter().position(|n| *n == name)?;
    values.get(i).copied()
}

/// Reads a size of the model as `usize`.
pub(crate) fn size(n: i64) -> usize {
    usize::try_from(n).unwrap_or(0)
}

/// `low + (high − low) · u`, u uniform in [0, 1) with 53 bits (numpy's `uniform` formula).
#[inline]
pub(crate) fn uniform(rng: &mut ZRng, low: f64, high: f64) -> f64 {
    let u: f64 = rng.random();
    low + (high - low) * u
}

/// A standard normal draw.
#[inline]
pub(crate) fn normal(rng: &mut ZRng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}

/// How a task draws its reset velocities (Gymnasium v5): `U(−s, s)` or `s · N(0, 1)`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum VelNoise {
    /// `qvel += U(−s, s)` (Hopper, Walker2d, Swimmer, Humanoid, InvertedPendulum).
    Uniform,
    /// `qvel += s · N(0, 1)` (HalfCheetah, Ant, InvertedDoublePendulum).
    Normal,
}

/// The reset noise most tasks share: `qpos += U(−s, s)` entry by entry, then `qvel` as `vel`
/// says, in that draw order (the order fixes which draws go where, so it is part of the task).
pub(crate) fn add_reset_noise(
    rng: &mut ZRng,
    s: f64,
    vel: VelNoise,
    qpos: &mut [f64],
    qvel: &mut [f64],
) {
    for q in qpos.iter_mut() {
        *q += uniform(rng, -s, s);
    }
    for v in qvel.iter_mut() {
        *v += match vel {
            VelNoise::Uniform => uniform(rng, -s, s),
            VelNoise::Normal => s * normal(rng),
        };
    }
}

/// Writes `qpos[skip..]` and then `qvel` (each entry clipped to `±vel_clip` if given) to the front of
/// `obs`, the observation of the planar tasks.
#[inline]
pub(crate) fn observe_qpos_qvel(d: &Data, skip: usize, vel_clip: Option<f64>, obs: &mut [f64]) {
    let pos = d.qpos().iter().skip(skip).copied();
    let vel = d
        .qvel()
        .iter()
        .map(|&v| vel_clip.map_or(v, |c| v.clamp(-c, c)));
    for (o, v) in obs.iter_mut().zip(pos.chain(vel)) {
        *o = v;
    }
}

/// Gymnasium's `x_position` (`qpos[0]`) and `z_distance_from_origin` (`qpos[1] − z0`, `z0` the
/// model's `qpos0[1]`), the position info of Hopper and Walker2d.
#[inline]
pub(crate) fn x_and_z_distance(d: &Data, z0: f64) -> [f64; 2] {
    let q = d.qpos();
    let x = q.first().copied().unwrap_or(f64::NAN);
    let z = q.get(1).copied().unwrap_or(f64::NAN);
    [x, z - z0]
}

/// Gymnasium's `x_position`, `y_position` (`qpos[0]`, `qpos[1]`) and `distance_from_origin`
/// (`np.linalg.norm(qpos[0:2])`, OpenBLAS's FMA order), the position info of the 3D and
/// swimming tasks.
#[inline]
pub(crate) fn xy_distance(d: &Data) -> [f64; 3] {
    let q = d.qpos();
    let x = q.first().copied().unwrap_or(f64::NAN);
    let y = q.get(1).copied().unwrap_or(f64::NAN);
    [x, y, crate::numpy::norm(&[x, y])]
}

/// Copies `values` to the front of `info` (a task's info slice holds exactly its keys' count).
#[inline]
pub(crate) fn write_info(info: &mut [f64], values: &[f64]) {
    for (d, s) in info.iter_mut().zip(values) {
        *d = *s;
    }
}

/// Checks a model size against what a task indexes.
pub(crate) fn need(
    task: &'static str,
    xml: &str,
    what: &str,
    got: usize,
    min: usize,
) -> Result<(), EnvError> {
    if got >= min {
        Ok(())
    } else {
        Err(EnvError::ModelMismatch {
            task,
            xml: xml.to_string(),
            reason: format!("{what} is {got}, the task needs at least {min}"),
        })
    }
}

/// Checks that a range is ordered and not NaN.
pub(crate) fn check_range(field: &'static str, r: (f64, f64)) -> Result<(), EnvError> {
    if r.0.is_nan() || r.1.is_nan() || r.0 > r.1 {
        Err(EnvError::invalid(
            field,
            format!("({}, {})", r.0, r.1),
            "must be (low, high) with low <= high, not NaN",
        ))
    } else {
        Ok(())
    }
}

/// Checks that a weight or scale is finite.
pub(crate) fn check_finite_field(field: &'static str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EnvError::invalid(field, v, "must be finite"))
    }
}

/// Checks that a scale is finite and non-negative.
pub(crate) fn check_scale(field: &'static str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(EnvError::invalid(field, v, "must be finite and >= 0"))
    }
}

/// Checks `frame_skip >= 1` and `max_episode_steps != Some(0)`.
pub(crate) fn check_common(frame_skip: usize, max_steps: Option<usize>) -> Result<(), EnvError> {
    if frame_skip == 0 {
        return Err(EnvError::invalid("frame_skip", frame_skip, "must be >= 1"));
    }
    if max_steps == Some(0) {
        return Err(EnvError::invalid(
            "max_episode_steps",
            0,
            "must be >= 1 (or absent for no limit)",
        ));
    }
    Ok(())
}

/// The [`Env::fingerprint`] of a compiled model: the FNV-1a hash of its MJB bytes.
pub(crate) fn model_fingerprint(model: &MjModel) -> Option<String> {
    let n = model.size();
    if n == 0 {
        return None;
    }
    let mut bytes = vec![0u8; n];
    model.save_to_buffer(&mut bytes).ok()?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in &bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    Some(format!("mjb-fnv1a64:{h:016x}"))
}

/// Makes instances of one MuJoCo task; all share one compiled model.
#[derive(Clone, Debug)]
pub struct MujocoFactory<T: Task> {
    model: Arc<MjModel>,
    task: T,
}

impl<T: Task> MujocoFactory<T> {
    /// Validates `config`, loads and compiles the model once.
    ///
    /// # Errors
    /// A bad config, a missing library or model ([`EnvError::MujocoSetup`]), a model that does
    /// not fit the task.
    pub fn new(config: T::Config) -> Result<Self, EnvError> {
        T::validate(&config)?;
        check_common(T::frame_skip(&config), T::max_episode_steps(&config))?;
        let path = super::setup::resolve_xml(T::xml_file(&config))?;
        let model = super::setup::load_model(&path)?;
        let task = T::build(&config, &model)?;
        Ok(MujocoFactory {
            model: Arc::new(model),
            task,
        })
    }

    /// The shared compiled model.
    pub fn model(&self) -> &Arc<MjModel> {
        &self.model
    }

    /// The task's config.
    pub fn config(&self) -> &T::Config {
        self.task.config()
    }

    /// Makes a new instance (its own `MjData`).
    ///
    /// # Errors
    /// MuJoCo failing to allocate the data.
    pub fn make_env(&self) -> Result<MujocoEnv<T>, EnvError> {
        MujocoEnv::new(self.model.clone(), self.task.clone())
    }

    /// A boxed factory of boxed envs, for the registry.
    pub fn boxed(self) -> DynEnvFactory {
        Box::new(BoxedFactory(self))
    }

    /// The registry entry point: decodes a JSON config (defaults when `None`) and builds a
    /// boxed factory.
    ///
    /// # Errors
    /// As [`MujocoFactory::new`], plus [`EnvError::BadConfig`].
    pub fn registry_make(config: Option<&serde_json::Value>) -> Result<DynEnvFactory, EnvError> {
        let c: T::Config = decode_config(T::ID, config)?;
        Ok(Self::new(c)?.boxed())
    }
}

impl<T: Task> EnvFactory for MujocoFactory<T> {
    type Env = MujocoEnv<T>;
    fn make(&self) -> zoac_core::Result<MujocoEnv<T>> {
        Ok(self.make_env()?)
    }
}

struct BoxedFactory<T: Task>(MujocoFactory<T>);

impl<T: Task> EnvFactory for BoxedFactory<T> {
    type Env = Box<dyn Env>;
    fn make(&self) -> zoac_core::Result<Box<dyn Env>> {
        Ok(Box::new(self.0.make_env()?))
    }
}

/// One instance of a MuJoCo task, with Gymnasium's `reset` / `step` and TimeLimit semantics.
///
/// * `step` refuses actions of the wrong length and non-finite actions; it does not clip
///   (MuJoCo clamps ctrl to `ctrlrange` internally; the control cost uses the raw action).
/// * A MuJoCo warning during a step (an instability, after which MuJoCo resets the simulation
///   itself) is returned as [`EnvError::MujocoWarning`]; call `reset` after it.
/// * Stepping past `terminated` continues the physics, as in Gymnasium; `truncated` stays true
///   once the step count reaches the time limit.
/// * Gymnasium's numeric `info` is kept, bit for bit: [`MujocoEnv::info`] holds the last step's
///   values (keys [`MujocoEnv::info_names`], the task's [`Task::INFO_KEYS`]) and
///   [`MujocoEnv::reset_info`] the last reset's ([`Task::RESET_INFO_KEYS`]). Both buffers are
///   allocated once; a step writes its info while computing the reward.
#[derive(Debug)]
pub struct MujocoEnv<T: Task> {
    task: T,
    data: Data,
    frame_skip: usize,
    dt: f64,
    max_steps: Option<usize>,
    nu: usize,
    obs_dim: usize,
    rng: ZRng,
    steps: usize,
    vel_pos: [f64; 2],
    was_reset: bool,
    qpos0: Box<[f64]>,
    qpos: Box<[f64]>,
    qvel: Box<[f64]>,
    warnings: [i32; 7],
    action_space: BoxSpace,
    state_size: usize,
    info: Box<[f64]>,
    reset_info: Box<[f64]>,
}

impl<T: Task> MujocoEnv<T> {
    /// A new instance on a shared model.
    ///
    /// # Errors
    /// MuJoCo failing to allocate the data.
    pub fn new(model: Arc<MjModel>, task: T) -> Result<Self, EnvError> {
        let frame_skip = T::frame_skip(task.config());
        let dt = model.opt().timestep * frame_skip as f64;
        let nu = size(model.nu());
        let nq = size(model.nq());
        let nv = size(model.nv());
        let ranges = model.actuator_ctrlrange();
        let action_space = BoxSpace {
            low: ranges.iter().map(|r| r[0] as f32 as f64).collect(),
            high: ranges.iter().map(|r| r[1] as f32 as f64).collect(),
        };
        let qpos0: Box<[f64]> = model.qpos0().into();
        let state_size = model.state_size(STATE_INTEGRATION);
        let data = MjData::try_new(model).map_err(|e| EnvError::ModelLoad {
            path: T::xml_file(task.config()).to_string(),
            reason: e.to_string(),
        })?;
        Ok(MujocoEnv {
            obs_dim: task.obs_dim(),
            max_steps: T::max_episode_steps(task.config()),
            task,
            data,
            frame_skip,
            dt,
            nu,
            rng: ZRng::seed_from_u64(0),
            steps: 0,
            vel_pos: [0.0; 2],
            was_reset: false,
            qpos0,
            qpos: vec![0.0; nq].into(),
            qvel: vec![0.0; nv].into(),
            warnings: [0; 7],
            action_space,
            state_size,
            info: vec![f64::NAN; T::INFO_KEYS.len()].into(),
            reset_info: vec![f64::NAN; T::RESET_INFO_KEYS.len()].into(),
        })
    }

    /// The task (config and looked-up ids).
    pub fn task(&self) -> &T {
        &self.task
    }

    /// The MuJoCo data, read-only (positions, velocities, contact forces, …).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// `model.opt.timestep * frame_skip`.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps taken since the last reset.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// The keys of the step info, in Gymnasium's order ([`Task::INFO_KEYS`]; Humanoid's
    /// tendon arrays flattened as `tendon_length[0]`, …).
    pub fn info_names(&self) -> &'static [&'static str] {
        T::INFO_KEYS
    }

    /// The last step's info, one value per [`MujocoEnv::info_names`] entry, exactly Gymnasium's
    /// numbers (e.g. Hopper: `x_position`, `z_distance_from_origin`, `x_velocity`,
    /// `reward_forward`, `reward_ctrl`, `reward_survive`). NaN before the first step after a
    /// reset, after a step that failed with a MuJoCo warning, and after
    /// [`MujocoEnv::set_integration_state`] / `restore`.
    pub fn info(&self) -> &[f64] {
        &self.info
    }

    /// The last step's value of one info key (`None` for a key the task does not have).
    pub fn info_value(&self, name: &str) -> Option<f64> {
        lookup(T::INFO_KEYS, &self.info, name)
    }

    /// The keys of the reset info, in Gymnasium's order ([`Task::RESET_INFO_KEYS`]; empty for
    /// InvertedPendulum, InvertedDoublePendulum and Reacher).
    pub fn reset_info_names(&self) -> &'static [&'static str] {
        T::RESET_INFO_KEYS
    }

    /// The last reset's info, one value per [`MujocoEnv::reset_info_names`] entry (e.g.
    /// Hopper: `x_position`, `z_distance_from_origin`). NaN before the first reset and after
    /// [`MujocoEnv::set_integration_state`] / `restore`, which do not start an episode.
    pub fn reset_info(&self) -> &[f64] {
        &self.reset_info
    }

    /// The last reset's value of one reset-info key (`None` for a key the task does not have).
    pub fn reset_info_value(&self, name: &str) -> Option<f64> {
        lookup(T::RESET_INFO_KEYS, &self.reset_info, name)
    }

    /// Starts an episode from an exact state, as Gymnasium's `set_state` after a reset:
    /// `mj_resetData`, qpos/qvel written, `mj_forward`. Used by the conformance replay.
    ///
    /// # Errors
    /// Length mismatches.
    pub fn reset_to(
        &mut self,
        qpos: &[f64],
        qvel: &[f64],
        obs: &mut [f64],
    ) -> Result<(), EnvError> {
        check_len("qpos", self.qpos.len(), qpos.len())?;
        check_len("qvel", self.qvel.len(), qvel.len())?;
        check_len("obs", self.obs_dim, obs.len())?;
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(qpos);
        self.data.qvel_mut().copy_from_slice(qvel);
        self.data.forward();
        self.after_reset();
        self.task.observe(&self.data, obs);
        Ok(())
    }

    /// Puts the simulation into a recorded `mj_getState(…, mjSTATE_INTEGRATION)` vector, with the
    /// pre-step position of the velocity term (which `mj_setState` does not restore), keeping the
    /// step counter. Used by the one-step conformance mode.
    ///
    /// # Errors
    /// Length mismatches.
    pub fn set_integration_state(
        &mut self,
        state: &[f64],
        vel_pos: &[f64],
    ) -> Result<(), EnvError> {
        check_len("state_integration", self.state_size, state.len())?;
        if vel_pos.len() > 2 {
            return Err(EnvError::LengthMismatch {
                name: "vel_pos",
                expected: 2,
                got: vel_pos.len(),
            });
        }
        self.data
            .set_state(state, STATE_INTEGRATION)
            .map_err(|e| EnvError::BadSnapshot {
                task: T::ID,
                reason: e.to_string(),
            })?;
        self.vel_pos = [0.0; 2];
        for (d, s) in self.vel_pos.iter_mut().zip(vel_pos) {
            *d = *s;
        }
        self.was_reset = true;
        self.info.fill(f64::NAN);
        self.reset_info.fill(f64::NAN);
        self.sync_warnings();
        Ok(())
    }

    fn after_reset(&mut self) {
        self.steps = 0;
        self.was_reset = true;
        self.vel_pos = self.task.vel_pos(&self.data);
        self.info.fill(f64::NAN);
        self.task.reset_info(&self.data, &mut self.reset_info);
        self.sync_warnings();
    }

    fn sync_warnings(&mut self) {
        for (w, s) in self.warnings.iter_mut().zip(self.data.warning()) {
            *w = s.number;
        }
    }

    /// Returns the first warning whose counter grew since the last check.
    fn new_warning(&mut self) -> Option<EnvError> {
        let mut found = None;
        for (i, (w, s)) in self
            .warnings
            .iter_mut()
            .zip(self.data.warning())
            .enumerate()
        {
            if s.number != *w {
                if found.is_none() {
                    let (warning, meaning) = WARNINGS
                        .get(i)
                        .copied()
                        .unwrap_or(("mjWARN_?", "an unknown MuJoCo warning"));
                    found = Some(EnvError::MujocoWarning {
                        warning,
                        meaning,
                        step: self.steps,
                        count: s.number,
                        info: s.lastinfo,
                    });
                }
                *w = s.number;
            }
        }
        found
    }

    fn try_reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> Result<(), EnvError> {
        check_len("obs", self.obs_dim, obs.len())?;
        if let Some(s) = seed {
            self.rng = ZRng::seed_from_u64(s);
        }
        self.qpos.copy_from_slice(&self.qpos0);
        self.qvel.fill(0.0);
        self.task
            .reset_noise(&mut self.rng, &mut self.qpos, &mut self.qvel)?;
        self.data.reset();
        self.data.qpos_mut().copy_from_slice(&self.qpos);
        self.data.qvel_mut().copy_from_slice(&self.qvel);
        self.data.forward();
        self.after_reset();
        self.task.observe(&self.data, obs);
        check_finite("observation", obs)
    }

    fn try_step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<Step, EnvError> {
        if !self.was_reset {
            return Err(EnvError::NotReset);
        }
        check_len("action", self.nu, action.len())?;
        check_len("obs", self.obs_dim, obs.len())?;
        check_finite("action", action)?;
        self.data.ctrl_mut().copy_from_slice(action);
        for _ in 0..self.frame_skip {
            self.data.step();
        }
        self.data.rne_post_constraint();
        self.steps += 1;
        if let Some(e) = self.new_warning() {
            // MuJoCo's own reset zeroes its counters before it counts the warning, so a second
            // one before our reset could go unseen: no steps until `reset`.
            self.was_reset = false;
            self.info.fill(f64::NAN);
            return Err(e);
        }
        self.task.observe(&self.data, obs);
        let (reward, terminated) =
            self.task
                .outcome(&self.data, action, self.vel_pos, self.dt, &mut self.info);
        self.vel_pos = self.task.vel_pos(&self.data);
        check_finite("observation", obs)?;
        if !reward.is_finite() {
            return Err(EnvError::NonFinite {
                what: "reward",
                index: 0,
                value: reward,
            });
        }
        let truncated = self.max_steps.is_some_and(|m| self.steps >= m);
        Ok(Step {
            reward,
            terminated,
            truncated,
        })
    }

    fn rng_words(&self) -> Option<[u64; 4]> {
        zoac_core::seed::rng_words(&self.rng)
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn act_dim(&self) -> usize {
        self.nu
    }
    fn action_space(&self) -> BoxSpace {
        self.action_space.clone()
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::uniform(self.obs_dim, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn max_episode_steps(&self) -> Option<usize> {
        self.max_steps
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f64]) -> zoac_core::Result<()> {
        Ok(self.try_reset(seed, obs)?)
    }
    fn step(&mut self, action: &[f64], obs: &mut [f64]) -> zoac_core::Result<Step> {
        Ok(self.try_step(action, obs)?)
    }

    /// The full integration state (`mj_getState(…, mjSTATE_INTEGRATION)`: qpos, qvel, warm
    /// start, ctrl, time, …) plus the lagged velocity position; the step counter, the reset
    /// flag and the RNG words.
    fn snapshot(&self) -> Option<EnvSnapshot> {
        let mut reals = vec![0.0; self.state_size + 2];
        let n = self.data.read_state_into(STATE_INTEGRATION, &mut reals);
        if n != self.state_size {
            return None;
        }
        if let Some(tail) = reals.get_mut(self.state_size..) {
            tail.copy_from_slice(&self.vel_pos);
        }
        let w = self.rng_words()?;
        let ints = vec![
            self.steps as u64,
            u64::from(self.was_reset),
            w[0],
            w[1],
            w[2],
            w[3],
        ];
        Some(EnvSnapshot { reals, ints })
    }

    /// `mjb-fnv1a64:` and the 64-bit FNV-1a hash of the compiled model saved as MJB
    /// (`mj_saveModel`): every number of the model, so another XML file (or the same name in
    /// another `ZOAC_MUJOCO_ASSETS`) with any change that reaches the physics gives another
    /// value. `None` only when MuJoCo reports no model size.
    fn fingerprint(&self) -> Option<String> {
        model_fingerprint(self.data.model())
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> zoac_core::Result<()> {
        let bad = |reason: String| EnvError::BadSnapshot {
            task: T::ID,
            reason,
        };
        if snapshot.reals.len() != self.state_size + 2 {
            return Err(bad(format!(
                "reals has {} values, expected {}",
                snapshot.reals.len(),
                self.state_size + 2
            ))
            .into());
        }
        let [steps, was_reset, w0, w1, w2, w3] = snapshot.ints[..] else {
            return Err(bad(format!(
                "ints has {} values, expected 6",
                snapshot.ints.len()
            ))
            .into());
        };
        let rng: ZRng = zoac_core::seed::rng_from_words(&[w0, w1, w2, w3])
            .ok_or_else(|| bad(format!("rng words {:?}", [w0, w1, w2, w3])))?;
        let (state, vel) = snapshot.reals.split_at(self.state_size);
        self.set_integration_state(state, vel)?;
        self.steps = usize::try_from(steps).map_err(|_| bad(format!("step count {steps}")))?;
        self.was_reset = was_reset != 0;
        self.rng = rng;
        Ok(())
    }
}
