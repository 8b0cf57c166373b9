#!/usr/bin/env python3
"""Checks that docs/results.md's tables are what the committed data give.

    python3 scripts/check_results.py [RESULTS_MD]   (default docs/results.md)

Recomputes, from the files committed under docs/results/, and compares with the document:
- Table 1: every cell of the rows ZOAC (linear), ZOAC (neural), ARS (linear), ES (neural), from
  docs/results/table1/<method>-<task>-seed<k>.csv, each seed's best evaluation within the task's
  step budget (the rule of scripts/summarize_table1.py), as "mean ± std (k seeds)";
- Table 1's row "ZOAC (linear), n = 8, N = 10": seeds 0-4 and seeds 0-19 of
  docs/results/variants/zoac-linear-hopper-n8N10H16-seed<k>.csv;
- the held-out seeds' table (seeds 5-9 and 10-14, section "Seeds 5–9: held out"): each cell from
  docs/results/seeds5-9/ and docs/results/seeds10-14/ and, for "seeds 0–9" and "seeds 0–14", Table
  1's seeds 0-4 (on Hopper ZOAC (linear), the 64-minibatch runs of that time,
  docs/results/variants/zoac-linear-hopper-mb64-seed<k>.csv), "not run" where a seed has no rows;
- Tables 2 and 4: every row scripts/summarize_robustness.py makes of docs/results/robustness/
  must appear in the section "Tables 2 and 4" as it is, and that section's table must have no
  other row of a task and method; and an output whose Table 1 run has its best evaluation past
  the budget must come from that run made again to the budget (its header names
  runs/table1-budget/), since `--best` takes the run's best policy.
Prints each departure and exits 1 if there is one. Called by scripts/test.sh (./run test).
Standard library only.
"""
import glob
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summarize_runs import csv_best, mean_std_cell  # noqa: E402
import summarize_robustness  # noqa: E402

TASKS = ["idp", "hopper", "halfcheetah", "ant"]
TASK_HEADER = "| method | InvertedDoublePendulum-v5 (1e6) | Hopper-v5 (2e6) | HalfCheetah-v5 (2e6) | Ant-v5 (2e7) |"
BUDGET = {"idp": 1_000_000, "hopper": 2_000_000, "halfcheetah": 2_000_000, "ant": 20_000_000}
METHODS = [("zoac-linear", "ZOAC (linear)"), ("zoac-neural", "ZOAC (neural)"),
           ("ars", "ARS (linear)"), ("es", "ES (neural)")]
VARIANT_LABEL = "ZOAC (linear), n = 8, N = 10"


def seed_of(path):
    m = re.search(r"-seed([0-9]+)\.csv$", path)
    return int(m.group(1)) if m else None


def table_after(lines, header):
    """The rows (lists of cell strings) of the first Markdown table whose header line is `header`."""
    try:
        i = lines.index(header)
    except ValueError:
        raise SystemExit(f"no table with the header {header!r}")
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def bests(files, limit):
    out = []
    for f in files:
        v = csv_best(f, limit)
        if v is None:
            raise SystemExit(f"{f}: no evaluation within {limit} env steps")
        out.append(v)
    return out


def check_table1(lines, root, errors):
    rows = {r[0]: r[1:] for r in table_after(lines, TASK_HEADER)}
    for m, label in METHODS:
        if label not in rows:
            errors.append(f"Table 1: no row {label!r}")
            continue
        for t, got in zip(TASKS, rows[label]):
            files = sorted(glob.glob(os.path.join(root, "table1", f"{m}-{t}-seed*.csv")), key=seed_of)
            want = mean_std_cell(bests(files, BUDGET[t]))
            if got != want:
                errors.append(f"Table 1, {label}, {t}: the document says {got!r}, the CSVs give {want!r}")
    if VARIANT_LABEL not in rows:
        errors.append(f"Table 1: no row {VARIANT_LABEL!r}")
        return
    files = sorted(glob.glob(os.path.join(root, "variants", "zoac-linear-hopper-n8N10H16-seed*.csv")),
                   key=seed_of)
    vals = dict(zip(map(seed_of, files), bests(files, BUDGET["hopper"])))
    first = [vals[k] for k in range(5) if k in vals]
    every = [vals[k] for k in sorted(vals)]
    if sorted(vals) != list(range(len(vals))):
        errors.append(f"variants: the n8N10H16 seeds are {sorted(vals)}, not 0 to {len(vals) - 1}")
    want = (f"{statistics.mean(first):.2f} ± {statistics.stdev(first):.2f} ({len(first)} seeds; "
            f"{statistics.mean(every):.2f} ± {statistics.stdev(every):.2f} over seeds 0–{len(every) - 1})")
    got = rows[VARIANT_LABEL][TASKS.index("hopper")]
    if got != want:
        errors.append(f"Table 1, {VARIANT_LABEL}, hopper: the document says {got!r}, the CSVs give {want!r}")


HELD_OUT_HEADER = "| method | InvertedDoublePendulum-v5 (1e6) | Hopper-v5 (2e6) | HalfCheetah-v5 (2e6) |"
HELD_OUT_ROWS = [("ZOAC (linear)", "zoac-linear", range(5, 10)), ("ZOAC (linear)", "zoac-linear", range(0, 10)),
                 ("ZOAC (linear)", "zoac-linear", range(10, 15)), ("ZOAC (linear)", "zoac-linear", range(0, 15)),
                 ("ZOAC (neural)", "zoac-neural", range(5, 10)), ("ARS (linear)", "ars", range(5, 10)),
                 ("ES (neural)", "es", range(5, 10))]


def held_out_csv(root, m, t, k):
    """The committed rows of seed k of method m on task t, as the held-out table takes them."""
    if k < 5:
        if (m, t) == ("zoac-linear", "hopper"):
            return os.path.join(root, "variants", f"zoac-linear-hopper-mb64-seed{k}.csv")
        return os.path.join(root, "table1", f"{m}-{t}-seed{k}.csv")
    sub = "seeds5-9" if k < 10 else "seeds10-14"
    return os.path.join(root, sub, f"{m}-{t}-seed{k}.csv")


def check_held_out(lines, root, errors):
    rows = {r[0]: r[1:] for r in table_after(lines, HELD_OUT_HEADER)}
    for label, m, seeds in HELD_OUT_ROWS:
        name = f"{label}, seeds {seeds[0]}–{seeds[-1]}"
        if name not in rows:
            errors.append(f"held-out table: no row {name!r}")
            continue
        for t, got in zip(TASKS, rows[name]):
            files = [held_out_csv(root, m, t, k) for k in seeds]
            if not all(os.path.isfile(f) for f in files):
                want = "not run"   # (for all the seeds of the row)
            else:
                v = bests(files, BUDGET[t])
                want = f"{statistics.mean(v):.2f} ± {statistics.stdev(v):.2f}"
            if got != want:
                errors.append(f"held-out table, {name}, {t}: the document says {got!r}, the CSVs give {want!r}")


def check_robustness(lines, root, errors):
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith("## Tables 2 and 4"))
    except StopIteration:
        errors.append("no section 'Tables 2 and 4'")
        return
    section = lines[start:]
    section = section[:next((i for i, l in enumerate(section[1:], 1) if l.startswith("## ")), len(section))]
    want = summarize_robustness.table_rows(os.path.join(root, "robustness"))
    header = summarize_robustness.HEADER[0]
    if header not in section:
        errors.append("Tables 2 and 4: no table with the header of scripts/summarize_robustness.py")
        return
    documented = section[section.index(header) + 2:]
    documented = documented[:next((i for i, l in enumerate(documented) if not l.startswith("|")),
                                  len(documented))]
    for row in want:
        if row not in documented:
            errors.append(f"Tables 2 and 4: the outputs give the row {row!r}, not in the document")
    for row in documented:
        if row not in want:
            errors.append(f"Tables 2 and 4: the document's row {row!r} is not what the outputs give")
    for out in sorted(glob.glob(os.path.join(root, "robustness", "*-seed*.txt"))):
        name = os.path.basename(out)[:-4]
        task = name.rsplit("-seed", 1)[0].rsplit("-", 1)[-1]
        rows = os.path.join(root, "table1", name + ".csv")
        if task not in BUDGET or not os.path.isfile(rows):
            continue
        if csv_best(rows) != csv_best(rows, BUDGET[task]):
            with open(out, encoding="utf-8") as f:
                header = f.readline()
            if f"runs/table1-budget/{name} " not in header:
                errors.append(f"{out}: the best policy of runs/table1/{name} is an evaluation past the "
                              f"budget; measure it on the run made again to the budget (runs/table1-budget/)")


def main():
    md = sys.argv[1] if len(sys.argv) > 1 else "docs/results.md"
    root = os.path.join(os.path.dirname(md), "results")
    lines = open(md, encoding="utf-8").read().splitlines()
    errors = []
    check_table1(lines, root, errors)
    check_held_out(lines, root, errors)
    check_robustness(lines, root, errors)
    for e in errors:
        print(e, file=sys.stderr)
    if errors:
        sys.exit(1)
    print(f"{md}: Table 1, the held-out seeds' table and Tables 2/4 equal what the committed data give")


if __name__ == "__main__":
    main()
