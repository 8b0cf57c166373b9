#!/usr/bin/env python3
"""Checks that docs/results.md's tables are what the committed data give.

    python3 scripts/check_results.py [RESULTS_MD]   (default docs/results.md)

Recomputes, from the files committed under docs/results/, and compares with the document:
- Table 1: every cell of the rows ZOAC (linear), ZOAC (neural), ARS (linear), ES (neural), from
  docs/results/table1/<method>-<task>-seed<k>.csv, each seed's best evaluation within the task's
  step budget (the rule of scripts/summarize_table1.py), as "mean ± std (k seeds)";
- the "At a glance" table: its ZOAC (linear) rows quote Table 1's cells of the first three tasks
  ("mean ± std (seeds 0–4)"); and the Hopper table below it: each setting's mean best
  evaluation over seeds 0-4, 0-19, 0-29, 0-39 and 0-59 ("not run" where a seed has no rows) and the
  seeds whose best stays below 2000;
- Table 1's variant rows (Hopper): seeds 0-4 and all seeds of
  docs/results/variants/<stem>-seed<k>.csv for each stem in VARIANTS;
- the held-out seeds' table (seeds 5-9 and 10-14, section "Seeds 5–9: held out"): each cell from
  docs/results/seeds5-9/ and docs/results/seeds10-14/ and, for "seeds 0–9" and "seeds 0–14", Table
  1's seeds 0-4 (on Hopper ZOAC (linear), the 64-minibatch runs of that time,
  docs/results/variants/zoac-linear-hopper-mb64-seed<k>.csv), "not run" where a seed has no rows;
- the table of "How often five of our seeds meet the bars": each row's seeds, mean ± std, sets of
  5 reaching the bar and bootstrap interval, from the rows it lists (scripts/seed_subsets.py);
- Fig. 4's, Fig. 5's and Fig. 7's tables: each cell from docs/results/fig4/, fig5/, fig7/ and,
  for the rows that are Table 1 runs, docs/results/table1/ (per seed to one decimal, means of
  the unrounded values; Fig. 5: the best and the last evaluation within 1e6 steps, the
  bracketed figures of earlier sessions' runs, whose rows are not committed, left out);
- Fig. 6's table: the rows scripts/summarize_fig6.py makes of docs/results/fig6/, in order;
- the README's table of the Hopper default and variants: seeds 0-4, 0-19 and 0-29 of each row,
  from the rows of the seed-subset table;
- Tables 2 and 4: every row scripts/summarize_robustness.py makes of docs/results/robustness/
  must appear in the section "Tables 2 and 4" as it is, and that section's table must have no
  other row of a task and method; and an output whose Table 1 run has its best evaluation past
  the budget must come from that run made again to the budget (its header names
  runs/table1-budget/), since `--best` takes the run's best policy.
A row of fewer or more cells than its table's header stops the check with a message naming
the table and the row (the cells are paired with the columns: a missing cell would be skipped).
Prints each departure and exits 1 if there is one. Called by scripts/test.sh (./run test).
Standard library only.
"""
import glob
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from summarize_runs import BUDGET, METHODS, csv_best, csv_returns, mean_std_cell  # noqa: E402
import seed_subsets  # noqa: E402
import summarize_fig6  # noqa: E402
import summarize_robustness  # noqa: E402

TASKS = ["idp", "hopper", "halfcheetah", "ant"]
TASK_HEADER = "| method | InvertedDoublePendulum-v5 (1e6) | Hopper-v5 (2e6) | HalfCheetah-v5 (2e6) | Ant-v5 (2e7) |"
# Table 1's variant rows (Hopper only): label, file stem under docs/results/variants/.
VARIANTS = [("ZOAC (linear), n = 8, N = 10", "zoac-linear-hopper-n8N10H16"),
            ("ZOAC (linear), advantages after the fit", "zoac-linear-hopper-aaf"),
            ("ZOAC (linear), n = 8, N = 10, advantages after the fit", "zoac-linear-hopper-n8N10H16-aaf"),
            ("ZOAC (linear), n = 8, N = 10, advantages after the fit, step one iteration late",
             "zoac-linear-hopper-n8N10H16-aafd"),
            ("ZOAC (linear), std floor 0.05", "zoac-linear-hopper-minstd005"),
            ("ZOAC (linear), n = 8, N = 10, advantages after the fit, std floor 0.05",
             "zoac-linear-hopper-n8N10H16-aaf-minstd005"),
            ("ZOAC (linear), n = 8, N = 10, std floor 0.05", "zoac-linear-hopper-n8N10H16-minstd005")]


def seed_of(path):
    m = re.search(r"-seed([0-9]+)\.csv$", path)
    return int(m.group(1)) if m else None


def split_cells(line):
    """The cells of a Markdown table line, split at the pipes that are not escaped ("\\|" is a
    pipe inside a cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip()[1:-1])]


def table_after(lines, header, what):
    """The rows (lists of cell strings) of the first Markdown table whose header line is `header`.
    A row with fewer or more cells than the header stops the check, naming the table (`what`)
    and the row: the comparisons pair cells with columns and would skip a missing cell."""
    try:
        i = lines.index(header)
    except ValueError:
        raise SystemExit(f"no table with the header {header!r}")
    width = len(split_cells(header))
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        cells = split_cells(line)
        if len(cells) != width:
            raise SystemExit(f"{what}: the row {cells[0]!r} has {len(cells)} cells, the table's header "
                             f"{width} (a cell is missing or extra): {line}")
        rows.append(cells)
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
    rows = {r[0]: r[1:] for r in table_after(lines, TASK_HEADER, "Table 1")}
    best = {(m, t): bests(sorted(glob.glob(os.path.join(root, "table1", f"{m}-{t}-seed*.csv")), key=seed_of),
                          BUDGET[t])
            for m, _ in METHODS for t in TASKS}
    for m, label in METHODS:
        if label not in rows:
            errors.append(f"Table 1: no row {label!r}")
            continue
        for t, got in zip(TASKS, rows[label]):
            want = mean_std_cell(best[(m, t)])
            if got != want:
                errors.append(f"Table 1, {label}, {t}: the document says {got!r}, the CSVs give {want!r}")
    glance = {"idp": "InvertedDoublePendulum ≥ 9300", "hopper": "Hopper ≥ 3300", "halfcheetah": "HalfCheetah ≥ 5100"}
    at_a_glance = table_after(lines, "| bar (issue #6) | measured | met |", "At a glance")
    for t, bar in glance.items():
        v = best[("zoac-linear", t)]
        quote = f"{statistics.mean(v):.2f} ± {statistics.stdev(v):.2f} (seeds 0–{len(v) - 1})"
        row = next((r for r in at_a_glance if bar in r[0]), None)
        if row is None or quote not in row[1]:
            errors.append(f"At a glance, {bar}: does not quote Table 1's {quote!r}")
    for label, stem in VARIANTS:
        if label not in rows:
            errors.append(f"Table 1: no row {label!r}")
            continue
        files = sorted(glob.glob(os.path.join(root, "variants", f"{stem}-seed*.csv")), key=seed_of)
        vals = dict(zip(map(seed_of, files), bests(files, BUDGET["hopper"])))
        first = [vals[k] for k in range(5) if k in vals]
        every = [vals[k] for k in sorted(vals)]
        if sorted(vals) != list(range(len(vals))):
            errors.append(f"variants: the {stem} seeds are {sorted(vals)}, not 0 to {len(vals) - 1}")
        want = (f"{statistics.mean(first):.2f} ± {statistics.stdev(first):.2f} ({len(first)} seeds; "
                f"{statistics.mean(every):.2f} ± {statistics.stdev(every):.2f} over seeds 0–{len(every) - 1})")
        got = rows[label][TASKS.index("hopper")]
        if got != want:
            errors.append(f"Table 1, {label}, hopper: the document says {got!r}, the CSVs give {want!r}")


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
    rows = {r[0]: r[1:] for r in table_after(lines, HELD_OUT_HEADER, "held-out table")}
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


def seed_files(root, *parts):
    """The rows' files: (folder under docs/results/, file stem, seeds) for each part."""
    return [os.path.join(root, sub, f"{stem}-seed{k}.csv") for sub, stem, ks in parts for k in ks]


def hopper_settings(root, seeds=range(20)):
    """Hopper-v5, ZOAC (linear): the default's and the seven variants' rows of `seeds`, as (key,
    files). The default's seeds come from five sets of runs and stop at 39 (fewer files than
    seeds asked for then); a variant's file may not exist."""
    default = [("table1", "zoac-linear-hopper", range(5)), ("variants", "zoac-linear-hopper-L20", range(5, 15)),
               ("seeds15-19", "zoac-linear-hopper", range(15, 20)), ("seeds20-29", "zoac-linear-hopper", range(20, 30)),
               ("seeds30-39", "zoac-linear-hopper", range(30, 40))]
    default = [(sub, stem, [k for k in ks if k in seeds]) for sub, stem, ks in default]
    return [("default", seed_files(root, *default))] + [
        (stem, seed_files(root, ("variants", f"zoac-linear-hopper-{stem}", seeds)))
        for stem in ("n8N10H16", "aaf", "n8N10H16-aaf", "n8N10H16-aafd", "minstd005", "n8N10H16-aaf-minstd005",
                     "n8N10H16-minstd005")]


def check_seed_subsets(lines, root, errors):
    hopper = dict(hopper_settings(root))
    hopper30 = dict(hopper_settings(root, range(30)))
    hopper40 = dict(hopper_settings(root, range(40)))
    hopper60 = dict(hopper_settings(root, range(60)))
    # The default HalfCheetah config's rows, by five seeds.
    halfcheetah = [(sub, "zoac-linear-halfcheetah", range(k, k + 5))
                   for sub, k in (("table1", 0), ("seeds5-9", 5), ("seeds10-14", 10), ("seeds15-19", 15))]
    rows = [("Hopper-v5 (bar 3300)", 3300, "hopper", hopper["default"]),
            ("Hopper-v5, seeds 20–29 added (thirty-first session)", 3300, "hopper", hopper30["default"]),
            ("Hopper-v5, n = 8, N = 10 (eighteenth session)", 3300, "hopper", hopper["n8N10H16"]),
            ("Hopper-v5, advantages after the fit (twenty-fifth session)", 3300, "hopper", hopper["aaf"]),
            ("Hopper-v5, advantages after the fit, seeds 20–29 added (thirty-eighth session)", 3300, "hopper",
             hopper30["aaf"]),
            ("Hopper-v5, advantages after the fit, seeds 30–39 added (thirty-ninth session)", 3300, "hopper",
             hopper40["aaf"]),
            ("Hopper-v5, advantages after the fit, seeds 40–49 added (thirty-ninth session)", 3300, "hopper",
             dict(hopper_settings(root, range(50)))["aaf"]),
            ("Hopper-v5, n = 8, N = 10 and advantages after the fit (twenty-sixth session)", 3300, "hopper",
             hopper["n8N10H16-aaf"]),
            ("Hopper-v5, the same with the step one iteration late (twenty-ninth session)", 3300, "hopper",
             hopper["n8N10H16-aafd"]),
            ("Hopper-v5, n = 8, N = 10 and advantages after the fit, seeds 20–29 added (thirtieth session)", 3300,
             "hopper", hopper30["n8N10H16-aaf"]),
            ("Hopper-v5, the same with the step one iteration late, seeds 20–29 added (thirtieth session)", 3300,
             "hopper", hopper30["n8N10H16-aafd"]),
            ("Hopper-v5, seeds 30–39 added (thirty-second session)", 3300, "hopper", hopper40["default"]),
            ("Hopper-v5, n = 8, N = 10 and advantages after the fit, seeds 30–39 added (thirty-second session)", 3300,
             "hopper", hopper40["n8N10H16-aaf"]),
            ("Hopper-v5, n = 8, N = 10 and advantages after the fit, seeds 40–59 added (thirty-third session)", 3300,
             "hopper", hopper60["n8N10H16-aaf"]),
            ("Hopper-v5, a floor of 0.05 under the normalizer's std (thirty-fifth and thirty-sixth sessions)", 3300, "hopper",
             hopper["minstd005"]),
            ("Hopper-v5, n = 8, N = 10, advantages after the fit and that floor (thirty-fifth and thirty-sixth sessions)", 3300,
             "hopper", hopper["n8N10H16-aaf-minstd005"]),
            ("Hopper-v5, that floor, seeds 20–39 added (thirty-seventh session)", 3300, "hopper", hopper40["minstd005"]),
            ("Hopper-v5, n = 8, N = 10 and that floor (thirty-seventh session)", 3300, "hopper",
             hopper["n8N10H16-minstd005"]),
            ("HalfCheetah-v5 (bar 5100)", 5100, "halfcheetah", seed_files(root, *halfcheetah[:3])),
            ("HalfCheetah-v5, seeds 15–19 added (twenty-seventh session)", 5100, "halfcheetah",
             seed_files(root, *halfcheetah)),
            ("HalfCheetah-v5, seeds 20–29 added (thirty-first session)", 5100, "halfcheetah",
             seed_files(root, *halfcheetah, ("seeds20-29", "zoac-linear-halfcheetah", range(20, 30)))),
            ("HalfCheetah-v5, `reward_scale` = 0.1 (twenty-seventh session)", 5100, "halfcheetah",
             seed_files(root, ("variants", "zoac-linear-halfcheetah-rs01", range(20)))),
            ("HalfCheetah-v5, `reward_scale` = 0.1, seeds 20–29 added (thirtieth session)", 5100, "halfcheetah",
             seed_files(root, ("variants", "zoac-linear-halfcheetah-rs01", range(30))))]
    def thousands(x):
        return f"{x:,}".replace(",", " ")

    want = {}
    for label, bar, task, fs in rows:
        r = seed_subsets.subsets(bests(fs, BUDGET[task]), 5, bar, 20000)
        want[label] = [f"0–{r['n'] - 1}", f"{r['mean']:.2f} ± {r['std']:.2f}",
                       f"{thousands(r['hit'])} of {thousands(r['sets'])} ({100 * r['hit'] / r['sets']:.1f} %)",
                       f"[{r['lo']:.2f}, {r['hi']:.2f}]"]
    check_cells(lines, "| task | seeds | mean ± std | sets of 5 with mean ≥ bar | bootstrap 95 % interval of the mean "
                "| paper (5 seeds) |", want, "How often five seeds meet the bars", errors)


README_HOPPER = "| Hopper-v5, ZOAC (linear) | seeds 0–4 | seeds 0–19 | seeds 0–29 | speed on two threads |"
# The README table's rows: the start of the row's label, the key in hopper_settings.
README_ROWS = [("the default (Table 3)", "default"), ("n = 8, N = 10 (", "n8N10H16"),
               ("Table 3 with the advantages after the critic's fit", "aaf"), ("both (", "n8N10H16-aaf"),
               ("both, each actor step applied one iteration late", "n8N10H16-aafd"),
               ("the default with a floor of 0.05 under the normalizer's std", "minstd005"),
               ("both with that floor", "n8N10H16-aaf-minstd005"),
               ("n = 8, N = 10 with that floor", "n8N10H16-minstd005")]


def check_readme(readme, root, errors):
    """The README's table of the Hopper default and variants: each row's mean best evaluation
    over seeds 0-4, 0-19 and 0-29 ("not run" where a seed has no rows), from the same rows as
    the seed-subset table (bold marks ignored)."""
    rows = table_after(open(readme, encoding="utf-8").read().splitlines(), README_HOPPER, "README")
    hopper = hopper_bests(root)
    if len(rows) != len(README_ROWS):
        errors.append(f"README, Hopper table: {len(rows)} rows, the check knows {len(README_ROWS)}")
    for (start, key), row in zip(README_ROWS, rows):
        if not row[0].startswith(start):
            errors.append(f"README, Hopper table: the row {row[0]!r} is not the expected {start!r}…")
            continue
        for col, n in ((1, 5), (2, 20), (3, 30)):
            want = mean_over(hopper[key], n)
            got = row[col].replace("**", "")
            if got != want:
                errors.append(f"README, Hopper table, {row[0]!r}, column {col + 1}: the README says {got!r}, "
                              f"the CSVs give {want!r}")


GLANCE_HOPPER = "| Hopper-v5, ZOAC (linear) | seeds 0–4 | seeds 0–19 | seeds 0–29 | seeds 0–39 | seeds 0–59 | seeds below 2000 |"
# hopper_settings' keys, as the At a glance Hopper table and scripts/gait_counts.py name them.
HOPPER_LABELS = {"default": "the default (Table 3)", "n8N10H16": "n = 8, N = 10", "aaf": "advantages after the fit",
                 "n8N10H16-aaf": "both", "n8N10H16-aafd": "both, step one iteration late",
                 "minstd005": "the default, std floor 0.05", "n8N10H16-aaf-minstd005": "both, std floor 0.05",
                 "n8N10H16-minstd005": "n = 8, N = 10, std floor 0.05"}


def hopper_bests(root):
    """Each Hopper setting's best evaluation within the budget by seed, over the committed rows
    of seeds 0-59 (hopper_settings' keys)."""
    out = {}
    for key, files in hopper_settings(root, range(60)):
        files = [f for f in files if os.path.exists(f)]
        out[key] = dict(zip(map(seed_of, files), bests(files, BUDGET["hopper"])))
    return out


def mean_over(vals, n):
    """The mean of `vals` (seed -> best) over seeds 0..n-1 as a cell, "not run" if one is missing."""
    if not all(k in vals for k in range(n)):
        return "not run"
    return f"{statistics.mean(vals[k] for k in range(n)):.2f}"


def glance_hopper_rows(root):
    """The cells of the At a glance Hopper table, by row label."""
    want = {}
    for key, vals in hopper_bests(root).items():
        lost = [k for k in sorted(vals) if vals[k] < 2000]
        want[HOPPER_LABELS[key]] = [mean_over(vals, n) for n in (5, 20, 30, 40, 60)] + [
            f"{len(lost)} of {len(vals)}" + (f" ({', '.join(map(str, lost))})" if lost else "")]
    return want


def one(x):
    return f"{x:.1f}"


def check_cells(lines, header, want, what, errors, first_number=()):
    """Compares the table under `header` with `want` (row label -> expected cells). Columns in
    `first_number` are compared by the text before the first " (" only."""
    rows = {r[0]: r[1:] for r in table_after(lines, header, what)}
    for label, cells in want.items():
        if label not in rows:
            errors.append(f"{what}: no row {label!r}")
            continue
        for col, (got, exp) in enumerate(zip(rows[label], cells)):
            if col in first_number:
                got = got.split(" (")[0]
            if got != exp:
                errors.append(f"{what}, {label!r}, column {col + 2}: the document says {got!r}, "
                              f"the CSVs give {exp!r}")


def check_figures(lines, root, errors):
    def seeds(files, limit):
        v = bests(files, limit)
        return v, statistics.mean(v)

    # Fig. 4
    want = {}
    for label, stem in [("5", "fig4/N5"), ("10", "fig4/N10"), ("20 (Table 3)", "fig4/N20"),
                        ("50", "fig4/N50"),
                        ("ARS (Table 1, evaluated every iteration)", "table1/ars-halfcheetah")]:
        v, m = seeds([os.path.join(root, f"{stem}-seed{k}.csv") for k in (0, 1)], BUDGET["halfcheetah"])
        want[label] = [one(v[0]), one(v[1]), one(m)]
    check_cells(lines, "| N | seed 0 | seed 1 | mean |", want, "Fig. 4", errors)
    # Fig. 5
    want = {}
    for label, stem in [("ZOAC (linear), full", "zoac-linear-hopper"), ("no critic (V ≡ 0)", "no-critic"),
                        ("no observation normalization", "no-obs-norm"),
                        ("no GAE (λ = 1 inside a segment)", "no-gae"),
                        ("top-b sifting, the 32 of 64 segments with the highest Â (the paper's)", "top-b"),
                        ("top-b sifting, the 32 with the largest \\|Â\\|", "top-b-magnitude"),
                        ("extra action noise (σ_a = 0.1)", "action-noise"),
                        ("ZOAC (neural, MLP(64, 64) + LayerNorm), full", "zoac-neural-hopper"),
                        ("neural without LayerNorm", "neural-no-layer-norm")]:
        f = os.path.join(root, "fig5", f"{stem}-seed0.csv")
        within = csv_returns(f, 1_000_000)
        want[label] = [one(max(within)), one(within[-1])]
    check_cells(lines, "| variant | best eval return ≤ 1e6 steps (64; 4 minibatches) | last eval return |",
                want, "Fig. 5", errors, first_number=(0,))
    # Fig. 6
    header = "| task | policy | seeds | bias at 10 % | at 50 % | at 100 % | evaluations < 0 | relative, 2nd half |"
    documented = ["| " + " | ".join(r) + " |" for r in table_after(lines, header, "Fig. 6")]
    made = summarize_fig6.table_rows(os.path.join(root, "fig6"))
    if documented != made:
        errors.append("Fig. 6: the document's rows\n  " + "\n  ".join(documented) +
                      "\nare not what scripts/summarize_fig6.py makes of docs/results/fig6/:\n  " +
                      "\n  ".join(made))
    # Fig. 7
    want = {}
    for label, stem in [("Toeplitz (22 / 13)", "fig7/toeplitz"), ("matrix (102 / 33; Table 1)", "table1/zoac-linear"),
                        ("MLP(64, 64) (5702 / 5123; Table 1)", "table1/zoac-neural"),
                        ("MLP(128, 128) (19 590 / 18 435)", "fig7/mlp128"),
                        ("4-bit quantized MLP(64, 64) (5702 / 5123)", "fig7/quantized4")]:
        cells = []
        for task, ks in (("halfcheetah", range(4)), ("hopper", range(3))):
            v, m = seeds([os.path.join(root, f"{stem}-{task}-seed{k}.csv") for k in ks], BUDGET[task])
            cells += [", ".join(map(one, v)), one(m)]
        want[label] = cells
    check_cells(lines, "| policy (parameters) | HalfCheetah-v5, seeds 0–3 | mean | Hopper-v5, seeds 0–2 | mean |",
                want, "Fig. 7", errors)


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
        with open(out, encoding="utf-8") as f:
            header = f.readline()
        # Outputs of policies that record where they come from say it in the header.
        origin = re.search(r"policy of iteration [0-9]+, ([0-9]+) env steps", header)
        if origin:
            if int(origin.group(1)) > BUDGET[task]:
                errors.append(f"{out}: its policy comes from {origin.group(1)} env steps, past the "
                              f"budget of {BUDGET[task]:g}")
            continue
        if csv_best(rows) != csv_best(rows, BUDGET[task]):
            if f"runs/table1-budget/{name} " not in header:
                errors.append(f"{out}: the best policy of runs/table1/{name} is an evaluation past the "
                              f"budget; measure it on the run made again to the budget (runs/table1-budget/)")


def check_gait_counts(lines, root, errors):
    """The tables of scripts/gait_counts.py (seeds 0-19, 0-39, 0-59), each line as the script
    prints it, in results.md's section "A floor under the normalizer's std"."""
    import gait_counts  # here: it imports this module
    have = set(lines)
    for seeds in (20, 40, 60):
        for row in gait_counts.table(root, seeds)[2:]:
            if row not in have:
                errors.append(f"gait counts, seeds 0-{seeds - 1}: results.md has no line {row!r} "
                              f"(python3 scripts/gait_counts.py --seeds {seeds})")


def main():
    md = sys.argv[1] if len(sys.argv) > 1 else "docs/results.md"
    root = os.path.join(os.path.dirname(md), "results")
    lines = open(md, encoding="utf-8").read().splitlines()
    errors = []
    check_table1(lines, root, errors)
    check_held_out(lines, root, errors)
    check_seed_subsets(lines, root, errors)
    check_figures(lines, root, errors)
    check_robustness(lines, root, errors)
    check_gait_counts(lines, root, errors)
    check_cells(lines, GLANCE_HOPPER, glance_hopper_rows(root), "At a glance, Hopper table", errors)
    readme = os.path.join(os.path.dirname(os.path.abspath(md)), "..", "README.md")
    if os.path.exists(readme):
        check_readme(readme, root, errors)
    else:
        print(f"{readme}: not found; the README's table is not checked", file=sys.stderr)
    for e in errors:
        print(e, file=sys.stderr)
    if errors:
        sys.exit(1)
    print(f"{md}: Table 1, At a glance, the held-out seeds', seed-subset and gait-count tables, Tables 2/4 and Figs. 4-7, "
          "and the README's Hopper table equal what the committed data give")


if __name__ == "__main__":
    main()
