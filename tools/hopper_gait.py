#!/usr/bin/env python3
"""What a saved linear Hopper policy does, run in Gymnasium's own Hopper-v5.

For each `policy_best.json` / `policy_final.json` of a `zoac train` run with a linear policy
(no bias), plays K episodes (reset seeds 1000, 1001, ...) in Gymnasium 1.4.0's Hopper-v5 with
the run's observation normalizer (`clip((o - mean) / std, ±clip)`) and action `W · z`, not
clipped (MuJoCo clamps ctrl; the control cost uses the raw action, as in zoac-envs). Prints per
episode: return, length, forward distance (x of the torso, end minus start), mean torso
height, the largest |action| of the last step, and per actuator (thigh, leg, foot) the share of
steps whose action MuJoCo clamps (|a| > 1). Used in docs/results.md to tell a policy that
stands still from one that starts fast and falls.

Environment (pinned in tools/requirements.txt):

    python3 -m venv .venv && .venv/bin/pip install -r tools/requirements.txt
    .venv/bin/python tools/hopper_gait.py [--episodes K] RUN/policy_best.json ...
"""
import argparse
import json

import gymnasium as gym
import numpy as np


def episodes(path, k):
    d = json.load(open(path))
    if d["spec"].get("kind") != "linear" or d["spec"].get("bias"):
        raise SystemExit(f"{path}: not a linear policy without bias")
    w = np.array(d["params"], dtype=np.float64).reshape(d["act_dim"], d["obs_dim"])
    n = d["normalizer"]
    mean, std, clip = np.array(n["mean"]), np.array(n["std"]), n["clip"]
    env = gym.make("Hopper-v5")
    out = []
    for ep in range(k):
        obs, _ = env.reset(seed=1000 + ep)
        data = env.unwrapped.data
        x0, ret, steps, heights = data.qpos[0], 0.0, 0, []
        clamped = np.zeros(w.shape[0])
        while True:
            z = np.clip((obs - mean) / std, -clip, clip) if n["enabled"] else obs
            a = w @ z
            clamped += np.abs(a) > 1.0
            obs, r, term, trunc, _ = env.step(a)
            ret, steps = ret + r, steps + 1
            heights.append(data.qpos[1])
            if term or trunc:
                break
        out.append((ret, steps, data.qpos[0] - x0, float(np.mean(heights)), float(np.abs(a).max()),
                    clamped / steps))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("policies", nargs="+")
    args = ap.parse_args()
    for p in args.policies:
        print(p)
        for ret, steps, dx, h, amax, clamped in episodes(p, args.episodes):
            shares = " ".join(f"{c:.2f}" for c in clamped)
            print(f"  return {ret:8.1f}  steps {steps:4d}  forward {dx:6.2f} m  "
                  f"height {h:.3f}  max|a| {amax:.2f}  clamped {shares}")


if __name__ == "__main__":
    main()
