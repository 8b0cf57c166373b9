#!/usr/bin/env python3
"""Record reference trajectories from Python Gymnasium for zoac's conformance tests.

The output follows the JSON layout of the task spec (specs/gymnasium-envs.md, section 7.1), and
holds everything both Rust test modes need:

* trajectory mode (spec 7.2): start from the recorded initial state, apply the recorded actions,
  compare every step;
* one-step mode (spec 7.3): every step also records the full state after it
  (`state_integration` = mj_getState(mjSTATE_INTEGRATION) for MuJoCo tasks, the task's `state`
  for classic control), so step k can be replayed from the state recorded after step k-1.

Environment (pinned in tools/requirements.txt):

    python3 -m venv .venv
    .venv/bin/pip install -r tools/requirements.txt

Usage (from the repository root):

    .venv/bin/python tools/record_reference.py --out zoac-envs/tests/fixtures
    .venv/bin/python tools/record_reference.py --out /tmp/ref --only Hopper-v5 --steps 50

Per recording the script:

1. makes the task with `gymnasium.make(id, **kwargs)` (registered wrappers, TimeLimit included);
2. resets it with `seed=0` and stores the initial state, obs and info;
3. draws the actions, by default
   `numpy.random.default_rng(1).uniform(low, high, size=(n_steps, nu)).astype(float32)`;
4. steps through all actions **without resetting** after termination or truncation;
5. self-checks: a second instance is reset with another seed, put into the recorded initial
   state the way the Rust harness does it, and replays the actions; bitwise agreement is
   stored in `meta.replay_from_state_bitwise_equal`. A one-step check (every step replayed from
   the state recorded before it) is stored in `meta.one_step_replay_bitwise_equal`.

Besides the one recording per task that the spec describes (`<Id>.json`), one extra recording
per task exercises the branches random in-range actions and the default settings never reach
(`*.variant.json`, see VARIANTS below): out-of-range actions (clipping; the MuJoCo tasks' costs
on the raw action), non-default kwargs (the MuJoCo tasks' positions in the observation, no
termination, other weights and ranges, observation parts left out), short time limits, and
for MountainCarContinuous reaching the goal (termination, the +100 reward).

Floats are written by Python's `repr` (shortest round-trip form); non-finite values would be
written as the strings "NaN", "Infinity", "-Infinity". Output is deterministic: two runs give
byte-identical files.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import platform
import sys
from typing import Any, Callable

import numpy as np

import gymnasium
import mujoco

MUJOCO_IDS = [
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Ant-v5",
    "Swimmer-v5",
    "Reacher-v5",
    "Humanoid-v5",
]
CLASSIC_IDS = ["Pendulum-v1", "MountainCarContinuous-v0"]

RESET_SEED = 0
ACTION_SEED = 1
REPLAY_RESET_SEED = 12345
N_STEPS = 200
SIG = int(mujoco.mjtState.mjSTATE_INTEGRATION)


# --------------------------------------------------------------------------------------------
# Action sources


def random_actions(seed: int, scale: float = 1.0):
    """`default_rng(seed).uniform(scale*low, scale*high, (n, nu)).astype(float32)`."""

    def make(env, n: int):
        space = env.action_space
        low = space.low.astype(np.float64) * scale
        high = space.high.astype(np.float64) * scale
        acts = np.random.default_rng(seed).uniform(low, high, size=(n, space.shape[0]))
        return acts.astype(np.float32)

    return make


def mountain_car_pump(obs: np.ndarray, k: int) -> np.ndarray:
    """Energy pumping for MountainCarContinuous: push along the velocity.

    The magnitude alternates between an out-of-range 1.3 (from the first step on, so the
    clipped float64 increment meets both the float64 and the float32 state) and an in-range
    0.8 (the float32 increment).
    """
    magnitude = np.float32(1.3) if k % 2 == 0 else np.float32(0.8)
    sign = np.float32(1.0) if obs[1] >= 0 else np.float32(-1.0)
    return np.array([sign * magnitude], dtype=np.float32)


# (file stem, env id, make kwargs, action description, action maker or None, feedback policy)
VARIANTS: list[dict[str, Any]] = [
    {
        "stem": "Pendulum-v1.variant",
        "env_id": "Pendulum-v1",
        "kwargs": {"g": 9.81, "max_episode_steps": 50},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions exercise the clip)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "MountainCarContinuous-v0.variant",
        "env_id": "MountainCarContinuous-v0",
        "kwargs": {"max_episode_steps": 150},
        "actions": "feedback: a_k = float32(sign(obs_k[1]) * (1.3 if k even else 0.8)), "
        "sign(0) = +1, obs_k the obs before step k (reaches the goal; 1.3 is clipped)",
        "policy": mountain_car_pump,
    },
    # MuJoCo: the non-default settings (positions in the observation, no termination,
    # other weights and ranges, observation parts left out, short time limits) and
    # out-of-range actions.
    {
        "stem": "Hopper-v5.variant",
        "env_id": "Hopper-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'terminate_when_unhealthy': False, 'forward_reward_weight': 1.5, 'ctrl_cost_weight': 0.002, 'healthy_reward': 0.5, 'healthy_z_range': (0.8, 2.0), 'healthy_angle_range': (-0.3, 0.3), 'max_episode_steps': 120},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "Walker2d-v5.variant",
        "env_id": "Walker2d-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'terminate_when_unhealthy': False, 'healthy_z_range': (0.9, 2.5), 'healthy_angle_range': (-0.5, 0.5), 'ctrl_cost_weight': 0.01},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "HalfCheetah-v5.variant",
        "env_id": "HalfCheetah-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'forward_reward_weight': 0.5, 'ctrl_cost_weight': 0.2},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "Ant-v5.variant",
        "env_id": "Ant-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'include_cfrc_ext_in_observation': False, 'terminate_when_unhealthy': False, 'contact_cost_weight': 0.001, 'contact_force_range': (-0.5, 0.5), 'healthy_z_range': (0.3, 1.2), 'healthy_reward': 0.5},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "Humanoid-v5.variant",
        "env_id": "Humanoid-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'include_cinert_in_observation': False, 'include_cvel_in_observation': False, 'terminate_when_unhealthy': False, 'contact_cost_range': (-1.0, 5.0), 'healthy_z_range': (1.1, 2.0)},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "Swimmer-v5.variant",
        "env_id": "Swimmer-v5",
        "kwargs": {'exclude_current_positions_from_observation': False, 'forward_reward_weight': 2.0, 'ctrl_cost_weight': 0.001},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "Reacher-v5.variant",
        "env_id": "Reacher-v5",
        "kwargs": {'reward_dist_weight': 2.0, 'reward_control_weight': 0.5, 'max_episode_steps': 30},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "InvertedPendulum-v5.variant",
        "env_id": "InvertedPendulum-v5",
        "kwargs": {'max_episode_steps': 100},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
    {
        "stem": "InvertedDoublePendulum-v5.variant",
        "env_id": "InvertedDoublePendulum-v5",
        "kwargs": {'healthy_reward': 5.0},
        "actions": "numpy.random.default_rng(1).uniform(1.5*low, 1.5*high, size=(n_steps, nu))"
        ".astype(float32) (out-of-range actions: MuJoCo clamps ctrl, the costs see the raw action)",
        "maker": random_actions(ACTION_SEED, 1.5),
    },
]


# --------------------------------------------------------------------------------------------
# JSON helpers


def jnum(x: Any) -> Any:
    """A JSON-ready number: float for finite values, a string for non-finite ones."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return x


def jlist(a: Any) -> list:
    return [jnum(v) for v in np.asarray(a, dtype=np.float64).ravel()]


def jinfo(info: dict) -> dict:
    """The numeric entries of an info dict (scalars as numbers, arrays as flat lists)."""
    out = {}
    for key in sorted(info):
        v = info[key]
        if isinstance(v, (bool, np.bool_)):
            out[key] = bool(v)
        elif isinstance(v, (int, float, np.integer, np.floating)):
            out[key] = jnum(v)
        elif isinstance(v, np.ndarray) and v.dtype.kind in "fiu":
            out[key] = jlist(v)
    return out


def bits(a: Any) -> bytes:
    return np.asarray(a, dtype=np.float64).tobytes()


# --------------------------------------------------------------------------------------------
# MuJoCo recording


def xml_facts(env) -> tuple[str, str]:
    path = env.unwrapped.fullpath
    root = os.path.dirname(os.path.dirname(gymnasium.__file__))
    rel = os.path.relpath(path, root).replace(os.sep, "/")
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    return rel, digest


def vel_pos(env_id: str, env) -> np.ndarray:
    """The position the next step's velocity term starts from (empty when there is none)."""
    u = env.unwrapped
    if env_id in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"):
        return u.data.qpos[0:1].copy()
    if env_id == "Swimmer-v5":
        return u.data.qpos[0:2].copy()
    if env_id == "Ant-v5":
        return u.data.body(u._main_body).xpos[:2].copy()
    if env_id == "Humanoid-v5":
        from gymnasium.envs.mujoco.humanoid_v5 import mass_center

        return mass_center(u.model, u.data)
    return np.zeros(0)


def mj_state(u) -> np.ndarray:
    size = mujoco.mj_stateSize(u.model, SIG)
    state = np.empty(size, dtype=np.float64)
    mujoco.mj_getState(u.model, u.data, state, SIG)
    return state


def warnings_of(u) -> dict:
    out = {}
    for name in dir(mujoco.mjtWarning):
        if name.startswith("mjWARN_"):
            n = int(u.data.warning[int(getattr(mujoco.mjtWarning, name))].number)
            if n:
                out[name] = n
    return out


def mj_record(env, env_id: str, actions: np.ndarray) -> tuple[dict, list]:
    u = env.unwrapped
    steps = []
    for a in actions:
        obs, reward, term, trunc, info = env.step(a)
        steps.append(
            {
                "obs": jlist(obs),
                "reward": jnum(reward),
                "terminated": bool(term),
                "truncated": bool(trunc),
                "info": jinfo(info),
                "qpos": jlist(u.data.qpos),
                "qvel": jlist(u.data.qvel),
                "time": jnum(u.data.time),
                "state_integration": jlist(mj_state(u)),
                "vel_pos": jlist(vel_pos(env_id, env)),
            }
        )
    return steps


def mj_replay_check(env_id: str, kwargs: dict, init: dict, actions, steps) -> bool:
    """Trajectory replay the way the Rust harness does it: resetData, set state, forward."""
    env = gymnasium.make(env_id, **kwargs)
    env.reset(seed=REPLAY_RESET_SEED)
    u = env.unwrapped
    mujoco.mj_resetData(u.model, u.data)
    u.set_state(np.array(init["qpos"]), np.array(init["qvel"]))
    ok = bits(u._get_obs()) == bits(init["obs"])
    for a, rec in zip(actions, steps):
        obs, reward, term, trunc, _ = env.step(a)
        ok &= bits(obs) == bits(rec["obs"])
        ok &= bits(reward) == bits(rec["reward"])
        ok &= bool(term) == rec["terminated"] and bool(trunc) == rec["truncated"]
        ok &= bits(u.data.qpos) == bits(rec["qpos"]) and bits(u.data.qvel) == bits(rec["qvel"])
    env.close()
    return bool(ok)


def mj_one_step_check(env_id: str, kwargs: dict, init: dict, actions, steps) -> bool:
    """Every step replayed from the previous recorded state (mj_setState, no mj_forward).

    Compares obs, the terminated flag and the post-step state. The reward is compared too,
    except for Ant and Humanoid, whose pre-step position (stale after mj_setState) is what
    `vel_pos` supplies to the Rust harness.
    """
    env = gymnasium.make(env_id, **kwargs)
    env.reset(seed=REPLAY_RESET_SEED)
    u = env.unwrapped
    ok = True
    prev = init
    for a, rec in zip(actions, steps):
        mujoco.mj_setState(u.model, u.data, np.array(prev["state_integration"]), SIG)
        obs, reward, term, _, _ = u.step(a)
        ok &= bits(obs) == bits(rec["obs"]) and bool(term) == rec["terminated"]
        ok &= bits(mj_state(u)) == bits(rec["state_integration"])
        if env_id not in ("Ant-v5", "Humanoid-v5"):
            ok &= bits(reward) == bits(rec["reward"])
        prev = rec
    env.close()
    return bool(ok)


# --------------------------------------------------------------------------------------------
# Classic-control recording


def classic_state(env) -> np.ndarray:
    return np.asarray(env.unwrapped.state)


def classic_set_state(env, state: list, dtype) -> None:
    env.unwrapped.state = np.array(state, dtype=dtype)


def classic_replay_check(env_id, kwargs, init, actions, steps, init_dtype) -> bool:
    env = gymnasium.make(env_id, **kwargs)
    env.reset(seed=REPLAY_RESET_SEED)
    classic_set_state(env, init["state"], init_dtype)
    ok = True
    for a, rec in zip(actions, steps):
        obs, reward, term, trunc, _ = env.step(a)
        ok &= bits(obs) == bits(rec["obs"]) and bits(reward) == bits(rec["reward"])
        ok &= bool(term) == rec["terminated"] and bool(trunc) == rec["truncated"]
        ok &= bits(classic_state(env)) == bits(rec["state"])
    env.close()
    return bool(ok)


def classic_one_step_check(env_id, kwargs, init, actions, steps, dtypes) -> bool:
    env = gymnasium.make(env_id, **kwargs)
    env.reset(seed=REPLAY_RESET_SEED)
    ok = True
    prev, dtype = init, dtypes[0]
    for a, rec in zip(actions, steps):
        classic_set_state(env, prev["state"], dtype)
        obs, reward, term, _, _ = env.unwrapped.step(a)
        ok &= bits(obs) == bits(rec["obs"]) and bits(reward) == bits(rec["reward"])
        ok &= bool(term) == rec["terminated"]
        prev, dtype = rec, dtypes[1]
    env.close()
    return bool(ok)


# --------------------------------------------------------------------------------------------
# One recording


def first_index(steps: list, key: str):
    for k, s in enumerate(steps):
        if s[key]:
            return k
    return None


def record(env_id: str, kwargs: dict, n_steps: int, action_desc: str,
           maker: Callable | None, policy: Callable | None) -> dict:
    classic = env_id in CLASSIC_IDS
    env = gymnasium.make(env_id, **kwargs)
    u = env.unwrapped
    obs0, info0 = env.reset(seed=RESET_SEED)

    meta: dict[str, Any] = {
        "env_id": env_id,
        "gymnasium_version": gymnasium.__version__,
        "mujoco_version": mujoco.__version__,
        "numpy_version": np.__version__,
        "python_version": platform.python_version(),
    }
    if classic:
        meta.update({"xml_file": None, "xml_sha256": None, "frame_skip": None, "timestep": None})
        meta["dt"] = float(u.dt) if hasattr(u, "dt") else None
        meta.update({"nq": None, "nv": None})
    else:
        xml, digest = xml_facts(env)
        meta.update({"xml_file": xml, "xml_sha256": digest, "frame_skip": int(u.frame_skip),
                     "timestep": float(u.model.opt.timestep), "dt": float(u.dt),
                     "nq": int(u.model.nq), "nv": int(u.model.nv)})
    meta.update({
        "nu": int(env.action_space.shape[0]),
        "obs_dim": int(env.observation_space.shape[0]),
        "action_low": jlist(env.action_space.low),
        "action_high": jlist(env.action_space.high),
        "max_episode_steps": env.spec.max_episode_steps,
        "make_kwargs": {k: v for k, v in kwargs.items()},
        "reset_seed": RESET_SEED,
        "action_rng": action_desc,
        "n_steps": n_steps,
    })

    if classic:
        init_state = classic_state(env).copy()
        init = {"state": jlist(init_state), "obs": jlist(obs0)}
    else:
        init = {
            "qpos": jlist(u.data.qpos),
            "qvel": jlist(u.data.qvel),
            "time": jnum(u.data.time),
            "state_integration": jlist(mj_state(u)),
            "vel_pos": jlist(vel_pos(env_id, env)),
            "obs": jlist(obs0),
            "info": jinfo(info0),
        }

    # Actions: drawn up front, or from a feedback policy (then stepping happens here).
    steps: list = []
    if policy is not None:
        acts = []
        obs = obs0
        for k in range(n_steps):
            a = policy(obs, k)
            acts.append(a)
            obs, reward, term, trunc, info = env.step(a)
            steps.append({"obs": jlist(obs), "reward": jnum(reward), "terminated": bool(term),
                          "truncated": bool(trunc), "info": jinfo(info),
                          "state": jlist(classic_state(env))})
        actions = np.array(acts, dtype=np.float32)
    else:
        actions = maker(env, n_steps)
        if classic:
            for a in actions:
                obs, reward, term, trunc, info = env.step(a)
                steps.append({"obs": jlist(obs), "reward": jnum(reward),
                              "terminated": bool(term), "truncated": bool(trunc),
                              "info": jinfo(info), "state": jlist(classic_state(env))})
        else:
            steps = mj_record(env, env_id, actions)

    meta["stepped_past_termination"] = True
    meta["first_terminated"] = first_index(steps, "terminated")
    meta["first_truncated"] = first_index(steps, "truncated")
    if classic:
        after = classic_state(env)
        dtypes = (init_state.dtype, after.dtype)
        meta["state_dtype_init"] = str(dtypes[0])
        meta["state_dtype_steps"] = str(dtypes[1])
        meta["replay_from_state_bitwise_equal"] = classic_replay_check(
            env_id, kwargs, init, actions, steps, dtypes[0])
        meta["one_step_replay_bitwise_equal"] = classic_one_step_check(
            env_id, kwargs, init, actions, steps, dtypes)
        meta.update({"mujoco_warnings": None, "state_integration_sig": None,
                     "state_integration_size": None})
        meta["replay_procedure"] = (
            "trajectory: state := init.state (dtype meta.state_dtype_init), then step "
            "f32(actions[k]) for k in 0..n_steps, truncated = (k+1) >= max_episode_steps; "
            "one-step: state := steps[k-1].state (dtype meta.state_dtype_steps; init.state for "
            "k = 0), then step f32(actions[k])")
    else:
        meta["replay_from_state_bitwise_equal"] = mj_replay_check(
            env_id, kwargs, init, actions, steps)
        meta["one_step_replay_bitwise_equal"] = mj_one_step_check(
            env_id, kwargs, init, actions, steps)
        meta["mujoco_warnings"] = warnings_of(u)
        meta["state_integration_sig"] = SIG
        meta["state_integration_size"] = int(mujoco.mj_stateSize(u.model, SIG))
        meta["replay_procedure"] = (
            "trajectory: mj_resetData; qpos := init.qpos; qvel := init.qvel; mj_forward; then "
            "for k in 0..n_steps: ctrl := f32(actions[k]); mj_step x frame_skip; "
            "mj_rnePostConstraint; truncated = (k+1) >= max_episode_steps. one-step: "
            "mj_setState(prev.state_integration, state_integration_sig) with prev = init for "
            "k = 0 else steps[k-1], pre-step velocity position := prev.vel_pos, one step")
    env.close()

    return {
        "meta": meta,
        "init": init,
        "actions": [jlist(a) for a in actions],
        "steps": steps,
    }


def write(doc: dict, path: str) -> int:
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
        f.write("\n")
    return len(text) + 1


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="output folder (created if missing)")
    parser.add_argument("--only", action="append", default=[],
                        help="record only this id or variant stem (repeatable)")
    parser.add_argument("--steps", type=int, default=N_STEPS, help="steps per recording (200)")
    parser.add_argument("--no-variants", action="store_true",
                        help="skip the extra *.variant.json classic recordings")
    args = parser.parse_args(argv)

    jobs = []
    for env_id in MUJOCO_IDS + CLASSIC_IDS:
        desc = (f"numpy.random.default_rng({ACTION_SEED}).uniform(low, high, "
                "size=(n_steps, nu)).astype(float32)")
        jobs.append((env_id, env_id, {}, desc, random_actions(ACTION_SEED), None))
    if not args.no_variants:
        for v in VARIANTS:
            jobs.append((v["stem"], v["env_id"], v["kwargs"], v["actions"], v.get("maker"),
                         v.get("policy")))
    if args.only:
        jobs = [j for j in jobs if j[0] in args.only or j[1] in args.only]
        if not jobs:
            parser.error(f"no recording matches {args.only}")

    os.makedirs(args.out, exist_ok=True)
    failed = False
    for stem, env_id, kwargs, desc, maker, policy in jobs:
        doc = record(env_id, kwargs, args.steps, desc, maker, policy)
        size = write(doc, os.path.join(args.out, f"{stem}.json"))
        m = doc["meta"]
        ok = m["replay_from_state_bitwise_equal"] and m["one_step_replay_bitwise_equal"]
        failed |= not ok or bool(m["mujoco_warnings"])
        print(f"{stem:34s} {size:9d} B  first_terminated={m['first_terminated']}  "
              f"first_truncated={m['first_truncated']}  "
              f"replay={m['replay_from_state_bitwise_equal']}  "
              f"one_step={m['one_step_replay_bitwise_equal']}  "
              f"warnings={m['mujoco_warnings']}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
