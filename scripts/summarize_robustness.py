#!/usr/bin/env python3
"""Tables 2 and 4 from the outputs of scripts/robustness.sh.

    python3 scripts/summarize_robustness.py [DIR]   (default runs/robustness)

Per task and method: the mean over its policies (one per seed) of the mean return in each
condition, the relative drop of those means against clean (as the paper lists them), and the
range of the per-policy drops. Prints Markdown rows. Standard library only.
"""
import glob, os, re, statistics, sys

TASKS = [("halfcheetah", "HalfCheetah-v5"), ("hopper", "Hopper-v5"),
         ("idp", "InvertedDoublePendulum-v5"), ("ant", "Ant-v5")]
METHODS = [("zoac-linear", "ZOAC (linear)"), ("zoac-neural", "ZOAC (neural)"),
           ("ars", "ARS (linear)"), ("es", "ES (neural)")]


def parse(path):
    vals = {}
    for line in open(path, encoding="utf-8"):
        for key, name in (("clean", "clean"), ("observation noise", "obs"),
                          ("parameter noise", "param")):
            if line.startswith(key):
                nums = re.findall(r"-?[0-9]+\.[0-9]+", line.replace("−", "-"))
                vals[name] = float(nums[-2] if name == "clean" else nums[-3])
    return vals


HEADER = ["| task | method | policies | clean | obs. noise σ = 0.1 | param. noise σ = 0.05 |",
          "|---|---|---:|---:|---:|---:|"]


def table_rows(root):
    """The table's rows (Markdown lines) for the robustness outputs in directory `root`."""
    out = []
    for t, tname in TASKS:
        for m, mname in METHODS:
            files = sorted(glob.glob(os.path.join(root, f"{m}-{t}-seed*.txt")))
            rows = [parse(f) for f in files]
            rows = [r for r in rows if len(r) == 3]
            if not rows:
                continue
            mean = {k: statistics.mean(r[k] for r in rows) for k in ("clean", "obs", "param")}
            cells = []
            for k in ("obs", "param"):
                drops = [100 * (r[k] / r["clean"] - 1) for r in rows if r["clean"] != 0]
                rel = 100 * (mean[k] / mean["clean"] - 1)
                cells.append(f"{mean[k]:.1f} ({rel:+.1f} %; per policy {min(drops):+.0f} to {max(drops):+.0f} %)")
            out.append(f"| {tname} | {mname} | {len(rows)} | {mean['clean']:.1f} | {cells[0]} | {cells[1]} |")
    return out


if __name__ == "__main__":
    root = sys.argv[1] if len(sys.argv) > 1 else "runs/robustness"
    print("\n".join(HEADER + table_rows(root)))
