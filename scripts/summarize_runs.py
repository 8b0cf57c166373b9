#!/usr/bin/env python3
"""Best and final evaluation return of run directories, optionally within a step budget.

    python3 scripts/summarize_runs.py [--steps N] [--csv OUT_DIR] RUN_DIR...
    python3 scripts/summarize_runs.py --rerun-steps N RUN_DIR
    python3 scripts/summarize_runs.py --same-evals N RUN_A RUN_B

For each run: the maximum evaluation return over its evaluations with env_steps <= N (all of
them without --steps), and the last evaluated return. The evaluations are metrics.csv's rows
with an eval_return and, last, the evaluation at the end of the run, which is in summary.json
only. Prints a Markdown table; with --csv, copies each run's evaluations (iteration,
env_steps, wall_time_s, eval_return) to OUT_DIR/<run>.csv.

--rerun-steps N: when the run's best policy is an evaluation past N env steps (policy_best.json
says so where it records its env steps, as since the twenty-third session, where zoac keeps the
best within `--steps`; for older runs, when the best evaluation is past N), so it is not the
best within the budget N, prints the env steps of its last evaluation within N: the
same run made again with `--steps` that many stops there, so its best policy is the best within
N; prints nothing otherwise. --same-evals N: exit 1 unless the two runs' evaluations within N env
steps (iteration, env steps, return) are the same. Used by scripts/robustness.sh. Standard
library only.
"""
import csv, json, os, statistics, sys


def eval_rows(d, limit=None):
    """(evaluations as [iteration, env_steps, wall_time_s, eval_return] strings, env steps
    reached) of run directory `d`, within `limit` env steps if given."""
    rows, steps = [], 0
    with open(os.path.join(d, "metrics.csv")) as f:
        for row in csv.DictReader(f):
            s = int(row["env_steps"])
            if limit is not None and s > limit:
                return rows, steps
            steps = s
            if row["eval_return"]:
                rows.append([row["iteration"], row["env_steps"], row["wall_time_s"], row["eval_return"]])
    # The evaluation after the last iteration (the run's `final_eval_return`) comes after the
    # last metrics row, unless that row was evaluated already.
    path = os.path.join(d, "summary.json")
    if os.path.isfile(path):
        summary = json.load(open(path))
        final, at = summary.get("final_eval_return"), summary.get("env_steps", 0)
        last = int(rows[-1][1]) if rows else None
        if final is not None and (limit is None or at <= limit) and (last is None or last < at):
            rows.append([str(summary["iterations"]), str(at), str(summary["wall_time_s"]), str(final)])
            steps = max(steps, at)
    return rows, steps


# Table 1's step budgets (env steps) and methods, shared by the scripts that summarize or check it.
BUDGET = {"idp": 1_000_000, "hopper": 2_000_000, "halfcheetah": 2_000_000, "ant": 20_000_000}
METHODS = [("zoac-linear", "ZOAC (linear)"), ("zoac-neural", "ZOAC (neural)"),
           ("ars", "ARS (linear)"), ("es", "ES (neural)")]


def csv_returns(path, limit=None):
    """The eval_return values, in order, of a committed evaluation CSV (as write_csv writes
    them), over the rows at env_steps <= `limit` if given."""
    with open(path) as f:
        return [float(r["eval_return"]) for r in csv.DictReader(f)
                if r.get("eval_return") and (limit is None or int(r["env_steps"]) <= limit)]


def csv_best(path, limit=None):
    """The largest of csv_returns(path, limit); None if there is none."""
    vals = csv_returns(path, limit)
    return max(vals) if vals else None


def mean_std_cell(values):
    """A table cell as Table 1 gives it: "mean ± sample std (k seeds)", "x (1 seed)" or "not run"."""
    if not values:
        return "not run"
    if len(values) == 1:
        return f"{values[0]:.2f} (1 seed)"
    return f"{statistics.mean(values):.2f} ± {statistics.stdev(values):.2f} ({len(values)} seeds)"


def write_csv(path, rows):
    with open(path, "w", newline="") as g:
        w = csv.writer(g)
        w.writerow(["iteration", "env_steps", "wall_time_s", "eval_return"])
        w.writerows(rows)


def best_origin_steps(d):
    """Env steps of the evaluation run `d`'s policy_best.json comes from (its "origin"), or
    None for a policy saved before zoac recorded it."""
    path = os.path.join(d, "policy_best.json")
    if not os.path.isfile(path):
        return None
    origin = json.load(open(path, encoding="utf-8")).get("origin")
    return None if origin is None else int(origin["env_steps"])


def rerun_steps(d, limit):
    """Env steps of run `d`'s last evaluation within `limit` if its best policy is an
    evaluation past `limit`, else None. A policy_best.json that records its env steps says so
    itself; for older ones, the best of all evaluations is compared with the best within."""
    origin = best_origin_steps(d)
    if origin is not None and origin <= limit:
        return None
    every = eval_rows(d)[0]
    within = eval_rows(d, limit)[0]
    if not within or not every:
        raise SystemExit(f"{d}: no evaluation within {limit:g} env steps")
    if max(float(r[3]) for r in every) == max(float(r[3]) for r in within):
        return None
    return int(within[-1][1])


def main(args):
    if args[:1] == ["--rerun-steps"] and len(args) == 3:
        steps = rerun_steps(args[2], float(args[1]))
        if steps is not None:
            print(steps)
        return
    if args[:1] == ["--same-evals"] and len(args) == 4:
        key = lambda d: [(r[0], r[1], r[3]) for r in eval_rows(d, float(args[1]))[0]]
        if key(args[2]) != key(args[3]):
            sys.exit(f"{args[2]} and {args[3]}: their evaluations within {args[1]} env steps differ")
        return
    limit = None
    if args[:1] == ["--steps"]:
        limit, args = float(args[1]), args[2:]
    out = None
    if args[:1] == ["--csv"]:
        out, args = args[1], args[2:]
        os.makedirs(out, exist_ok=True)
    print("| run | best eval return | last eval return | env steps |")
    print("|---|---:|---:|---:|")
    for d in args:
        rows, steps = eval_rows(d, limit)
        returns = [float(r[3]) for r in rows]
        best = max(returns) if returns else None
        last = returns[-1] if returns else None
        if out:
            write_csv(os.path.join(out, os.path.basename(d.rstrip("/")) + ".csv"), rows)
        fmt = lambda x: "—" if x is None else f"{x:.1f}"
        print(f"| {os.path.basename(d.rstrip('/'))} | {fmt(best)} | {fmt(last)} | {steps} |")


if __name__ == "__main__":
    main(sys.argv[1:])
