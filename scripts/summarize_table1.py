#!/usr/bin/env python3
"""Table 1 from the run directories written by scripts/table1.sh.

    python3 scripts/summarize_table1.py [RUNS_DIR] [OUT_DIR]   (default runs/table1 docs/results/table1)

Prints the Markdown table: per task and method, the mean ± sample std over seeds (with the
seed count) of each run's best evaluation return within the task's step budget, the largest
return of its evaluations with env_steps <= 1e6 on InvertedDoublePendulum, 2e6 on Hopper and
HalfCheetah, 2e7 on Ant. A run's last iteration usually ends past the budget; evaluations there,
the final one (summary.json) included, do not count. Copies all of each run's evaluation rows
(iteration, env_steps, wall_time_s, eval_return) to OUT_DIR/<run>.csv, the final evaluation
last. Runs without summary.json (unfinished) or with "completed": false (interrupted) are
skipped. Standard library only.
"""
import json, os, sys

from summarize_runs import BUDGET, METHODS, eval_rows, mean_std_cell, write_csv

runs = sys.argv[1] if len(sys.argv) > 1 else "runs/table1"
out = sys.argv[2] if len(sys.argv) > 2 else "docs/results/table1"
os.makedirs(out, exist_ok=True)
TASKS = [("idp", "InvertedDoublePendulum-v5 (1e6)"), ("hopper", "Hopper-v5 (2e6)"),
         ("halfcheetah", "HalfCheetah-v5 (2e6)"), ("ant", "Ant-v5 (2e7)")]
best = {}
for name in sorted(os.listdir(runs)):
    d = os.path.join(runs, name)
    s = os.path.join(d, "summary.json")
    if not os.path.isfile(s):
        continue
    method, rest = None, None
    for m, _ in METHODS:
        if name.startswith(m + "-"):
            method, rest = m, name[len(m) + 1:]
    task = rest.rsplit("-seed", 1)[0] if rest is not None else None
    if task not in BUDGET:
        print(f"skip {name}: not a <method>-<task>-seed<k> run of Table 1", file=sys.stderr)
        continue
    if not json.load(open(s)).get("completed", False):
        print(f"skip {name}: interrupted (resume it: zoac train --resume {d})", file=sys.stderr)
        continue
    within = eval_rows(d, BUDGET[task])[0]
    if not within:
        sys.exit(f"{name}: no evaluation within {BUDGET[task]:g} env steps")
    best.setdefault((method, task), []).append(max(float(r[3]) for r in within))
    write_csv(os.path.join(out, name + ".csv"), eval_rows(d)[0])

print("| method | " + " | ".join(t for _, t in TASKS) + " |")
print("|---|" + "---:|" * len(TASKS))
for m, label in METHODS:
    cells = [mean_std_cell(best.get((m, t), [])) for t, _ in TASKS]
    print(f"| {label} | " + " | ".join(cells) + " |")
