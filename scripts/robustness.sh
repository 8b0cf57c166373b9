#!/usr/bin/env bash
# Tables 2 and 4 of the paper: the robustness of the best policy of every seed's run
# (`zoac robustness RUN --best`: 400 trajectories per condition; observation noise σ = 0.1,
# parameter noise σ = 0.05), for every method and task of scripts/table1.sh. The paper lists
# the average over the 5 policies; scripts/summarize_robustness.py makes that table.
#
# The policy is the best within the task's step budget (Table 1's rule). Since the twenty-third
# session zoac keeps `policy_best.json` within `--steps` and records its env steps there, so a
# run of the budget's length is measured as it is. In runs made before, the last iteration
# overshoots the budget and the best evaluation can be past it; then the run is first made
# again, from its own config.toml, to its last evaluation within the budget
# (runs/table1-budget/<run>; the script checks that its evaluations equal the run's), and that
# run's best policy is measured.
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
budget_for() { # task -> env steps (Table 1's budgets, BUDGET in scripts/summarize_runs.py)
  python3 -c "import sys; sys.path.insert(0, 'scripts'); from summarize_runs import BUDGET; print(BUDGET[sys.argv[1]])" "$1" \
    || { echo "no step budget for task $1" >&2; return 1; }
}
for t in $TASKS; do
  for m in $METHODS; do
    for s in $SEEDS; do
      run="runs/table1/$m-$t-seed$s"
      out="runs/robustness/$m-$t-seed$s.txt"
      if [ -s "$out" ]; then echo "skip $out (done)"; continue; fi
      budget="$(budget_for "$t")"
      steps="$(python3 scripts/summarize_runs.py --rerun-steps "$budget" "$run")"
      if [ -n "$steps" ]; then
        again="runs/table1-budget/$m-$t-seed$s"
        echo "$run: its best evaluation is past $budget env steps; made again to $steps in $again"
        train_run "$again" --config "$run/config.toml" --steps "$steps"
        python3 scripts/summarize_runs.py --same-evals "$steps" "$run" "$again"
        run="$again"
      fi
      echo "== $run"
      if ! "$BIN" robustness "$run" --best > "$out.tmp"; then
        echo "robustness failed for $run (partial output in $out.tmp)" >&2
        exit 1
      fi
      mv "$out.tmp" "$out"
    done
  done
done
