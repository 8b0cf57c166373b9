#!/usr/bin/env python3
"""Table 1 from the run directories written by scripts/table1.sh.

    python3 scripts/summarize_table1.py [RUNS_DIR] [OUT_DIR]

Prints the Markdown table (best evaluation return within the budget, mean ± sample std over
seeds, with the seed count) and copies each run's evaluation rows (iteration, env_steps,
wall_time_s, eval_return) to OUT_DIR/<run>.csv, the final evaluation (summary.json) last.
Standard library only.
"""
import csv, json, os, statistics, sys

runs = sys.argv[1] if len(sys.argv) > 1 else "runs/table1"
out = sys.argv[2] if len(sys.argv) > 2 else "docs/results/table1"
os.makedirs(out, exist_ok=True)
TASKS = [("idp", "InvertedDoublePendulum-v5 (1e6)"), ("hopper", "Hopper-v5 (2e6)"),
         ("halfcheetah", "HalfCheetah-v5 (2e6)"), ("ant", "Ant-v5 (2e7)")]
METHODS = [("zoac-linear", "ZOAC (linear)"), ("zoac-neural", "ZOAC (neural)"),
           ("ars", "ARS (linear)"), ("es", "ES (neural)")]
best = {}
for name in sorted(os.listdir(runs)):
    d = os.path.join(runs, name)
    s = os.path.join(d, "summary.json")
    if not os.path.isfile(s):
        continue
    summary = json.load(open(s))
    method, rest = None, None
    for m, _ in METHODS:
        if name.startswith(m + "-"):
            method, rest = m, name[len(m) + 1:]
    task = rest.rsplit("-seed", 1)[0]
    best.setdefault((method, task), []).append(summary["best_eval_return"])
    with open(os.path.join(d, "metrics.csv")) as f, open(os.path.join(out, name + ".csv"), "w", newline="") as g:
        w = csv.writer(g)
        w.writerow(["iteration", "env_steps", "wall_time_s", "eval_return"])
        last = None
        for row in csv.DictReader(f):
            if row["eval_return"]:
                w.writerow([row["iteration"], row["env_steps"], row["wall_time_s"], row["eval_return"]])
                last = int(row["env_steps"])
        # The evaluation at the end of the run is in summary.json only (metrics.csv has a row
        # per iteration, and the final one comes after the last); best_eval_return counts it.
        final = summary.get("final_eval_return")
        if final is not None and (last is None or last < summary["env_steps"]):
            w.writerow([summary["iterations"], summary["env_steps"], summary["wall_time_s"], final])

print("| method | " + " | ".join(t for _, t in TASKS) + " |")
print("|---|" + "---:|" * len(TASKS))
for m, label in METHODS:
    cells = []
    for t, _ in TASKS:
        v = best.get((m, t), [])
        if not v:
            cells.append("not run")
        elif len(v) == 1:
            cells.append(f"{v[0]:.2f} (1 seed)")
        else:
            cells.append(f"{statistics.mean(v):.2f} ± {statistics.stdev(v):.2f} ({len(v)} seeds)")
    print(f"| {label} | " + " | ".join(cells) + " |")
