#!/usr/bin/env python3
"""Probes of a Hopper run that stands still (docs/results.md, "A floor under the normalizer's
std"): copy a finished `zoac train` run of a linear policy and edit its checkpoint so that a
`zoac train --resume DST --steps S` trains on from the same policy under another setting.

    tools/standing_probe.py copy   SRC DST          # unchanged (the control)
    tools/standing_probe.py renorm SRC DST OTHER    # the normalizer's std set to run OTHER's,
                                                    # W[i, j] *= std'_j / std_j (the same actions
                                                    # before the clip), Adam's m likewise, v by
                                                    # the square; the mean kept
    tools/standing_probe.py bias   SRC DST          # a zero bias added (the same policy), so
                                                    # the resume trains W and b

    tools/standing_probe.py std RUN...              # the normalizer's std of each run's checkpoint

System python3 is enough (json only).
"""
import json
import shutil
import sys


def load(run):
    return json.load(open(run + "/checkpoint.json"))


def save(run, c):
    json.dump(c, open(run + "/checkpoint.json", "w"))


def renorm(c, other):
    s_old, s_new = c["normalizer"]["std"], other["normalizer"]["std"]
    d = len(s_old)
    if len(c["theta"]) % d:
        raise SystemExit("not a linear policy without bias")
    r = [s_new[j] / s_old[j] for j in range(d)]
    for i in range(len(c["theta"]) // d):
        for j in range(d):
            k = i * d + j
            c["theta"][k] *= r[j]
            c["actor_opt"]["m"][k] *= r[j]
            c["actor_opt"]["v"][k] *= r[j] ** 2
    c["obs_stat"]["m2"] = [m * r[j] ** 2 for j, m in enumerate(c["obs_stat"]["m2"])]
    c["normalizer"]["std"] = list(s_new)


def add_bias(c, dst):
    d = len(c["normalizer"]["std"])
    a = len(c["theta"]) // d
    if a * d != len(c["theta"]):
        raise SystemExit("not a linear policy without bias")
    for key in ("theta", "best_theta"):
        c[key] = c[key] + [0.0] * a
    c["actor_opt"]["m"] += [0.0] * a
    c["actor_opt"]["v"] += [0.0] * a
    cfg = open(dst + "/config.toml").read()
    if cfg.count("bias = false") != 1:
        raise SystemExit("config.toml: no single `bias = false`")
    open(dst + "/config.toml", "w").write(cfg.replace("bias = false", "bias = true"))
    run = json.load(open(dst + "/run.json"))
    run["policy"]["bias"] = True
    json.dump(run, open(dst + "/run.json", "w"), indent=2)


def main(argv):
    if len(argv) >= 2 and argv[0] == "std":
        for run in argv[1:]:
            c = load(run)
            print(run, c["env_steps"], " ".join(f"{s:.3f}" for s in c["normalizer"]["std"]))
        return
    if len(argv) < 3 or argv[0] not in ("copy", "renorm", "bias"):
        raise SystemExit(__doc__)
    cmd, src, dst = argv[:3]
    shutil.copytree(src, dst)
    c = load(dst)
    if cmd == "renorm":
        renorm(c, load(argv[3]))
    elif cmd == "bias":
        add_bias(c, dst)
    save(dst, c)


if __name__ == "__main__":
    main(sys.argv[1:])
