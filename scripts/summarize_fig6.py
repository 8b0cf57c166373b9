#!/usr/bin/env python3
"""The critic's bias (the paper's Fig. 6) from ZOAC runs' metrics.csv.

    python3 scripts/summarize_fig6.py [DIR]   (default runs/table1-bias)

DIR holds zoac-<linear|neural>-<task>-seed<k>/ run directories (scripts/table1.sh with
TABLE1_DIR), or their committed rows zoac-<linear|neural>-<task>-seed<k>.csv
(docs/results/fig6/). Per task and policy, over its seeds: the mean `value_bias` at the evaluation
nearest 10 %, 50 % and 100 % of the longest run (the mean `value_pi` there in brackets), the
share of all evaluations with a negative bias, and the mean of value_bias / value_pi over the
evaluations in the second half of training. Prints Markdown table rows. Standard library only.
"""
import csv, glob, os, statistics, sys


def rows_of(path):
    """(env_steps, value_bias, value_pi) of the evaluations of a run directory or a CSV."""
    f = path if path.endswith(".csv") else os.path.join(path, "metrics.csv")
    with open(f) as h:
        return [(int(x["env_steps"]), float(x["value_bias"]), float(x["value_pi"]))
                for x in csv.DictReader(h) if x.get("value_bias")]


def table_rows(root):
    """The table's Markdown rows for the runs (or CSVs) in `root`."""
    out = []
    for task in ["idp", "hopper", "halfcheetah", "ant"]:
        for pol in ["linear", "neural"]:
            runs = sorted(p for p in glob.glob(f"{root}/zoac-{pol}-{task}-seed*")
                          if os.path.isdir(p) or p.endswith(".csv"))
            per = [r for r in map(rows_of, runs) if r]
            if not per:
                continue
            budget = max(p[-1][0] for p in per)

            def at(frac):
                near = [min(p, key=lambda q: abs(q[0] - frac * budget)) for p in per]
                return (statistics.mean(q[1] for q in near), statistics.mean(q[2] for q in near))

            evals = [q for p in per for q in p]
            negative = sum(q[1] < 0 for q in evals) / len(evals)
            rel = [q[1] / q[2] for q in evals if q[0] > budget / 2 and q[2] > 0]
            cells = " | ".join("%.1f (%.1f)" % at(f) for f in (0.1, 0.5, 1.0))
            out.append(f"| {task} | {pol} | {len(per)} | {cells} | {100 * negative:.0f} % | "
                       f"{100 * statistics.mean(rel):+.1f} % |")
    return out


if __name__ == "__main__":
    print("\n".join(table_rows(sys.argv[1] if len(sys.argv) > 1 else "runs/table1-bias")))
