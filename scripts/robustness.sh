#!/usr/bin/env bash
# Tables 2 and 4 of the paper: the robustness of the best policy of every seed's run
# (`zoac robustness RUN --best`: 400 trajectories per condition; observation noise σ = 0.1,
# parameter noise σ = 0.05), for every method and task of scripts/table1.sh. The paper lists
# the average over the 5 policies; scripts/summarize_robustness.py makes that table.
#
#   scripts/robustness.sh [METHODS] [TASKS] [SEEDS]   (output: runs/robustness/<run>.txt)
# ZOAC_BIN: a prebuilt zoac binary.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
METHODS="${1:-zoac-linear zoac-neural ars es}"
TASKS="${2:-halfcheetah hopper idp}"
SEEDS="${3:-0 1 2 3 4}"
. scripts/zoac-bin.sh
mkdir -p runs/robustness
for t in $TASKS; do
  for m in $METHODS; do
    for s in $SEEDS; do
      run="runs/table1/$m-$t-seed$s"
      out="runs/robustness/$m-$t-seed$s.txt"
      if [ -s "$out" ]; then echo "skip $out (done)"; continue; fi
      echo "== $run"
      if ! "$BIN" robustness "$run" --best > "$out.tmp"; then
        echo "robustness failed for $run (partial output in $out.tmp)" >&2
        exit 1
      fi
      mv "$out.tmp" "$out"
    done
  done
done
