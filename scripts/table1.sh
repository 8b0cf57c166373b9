#!/usr/bin/env bash
# Table 1 of the paper: the maximum average evaluation return (10 deterministic episodes)
# within the paper's budgets, per method, task and seed.
#
#   scripts/table1.sh [METHODS] [TASKS] [SEEDS]
#   e.g. scripts/table1.sh "zoac-linear ars" "idp hopper halfcheetah" "0 1 2"
#
# Each run writes runs/table1/<method>-<task>-seed<k>/ (config, metrics.csv, summary.json);
# scripts/summarize_table1.py turns them into the Markdown table of docs/results.md.
# TABLE1_DIR: another directory for the runs (default runs/table1); ZOAC_TRAIN_FLAGS: extra
# `zoac train` flags (e.g. --threads 1).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
METHODS="${1:-zoac-linear zoac-neural ars es}"
TASKS="${2:-idp hopper halfcheetah}"
SEEDS="${3:-0 1 2}"
. scripts/zoac-bin.sh  # ZOAC_BIN: a prebuilt zoac binary (default: build this checkout's)
config_for() { # method task -> config file
  case "$1" in
    zoac-linear) echo "configs/zoac-$2-linear.toml" ;;
    zoac-neural) echo "configs/zoac-$2-neural.toml" ;;
    ars) echo "configs/ars-$2.toml" ;;
    es) echo "configs/es-$2.toml" ;;
  esac
}
# Evaluation every 10 iterations for ZOAC (every 6-25 k env steps); ARS and ES evaluate at
# least as often in env steps where their iterations allow (every iteration, every 3 for ARS
# on InvertedDoublePendulum), so that Table 1's maximum over evaluations does not favour the
# method that is evaluated more often.
eval_every_for() { # method task -> iterations between evaluations
  case "$1-$2" in
    zoac-*) echo 10 ;;
    ars-idp) echo 3 ;;
    *) echo 1 ;;
  esac
}
for m in $METHODS; do
  for t in $TASKS; do
    for s in $SEEDS; do
      out="${TABLE1_DIR:-runs/table1}/$m-$t-seed$s"
      train_run "$out" --config "$(config_for "$m" "$t")" --seed "$s" --eval-every "$(eval_every_for "$m" "$t")"
    done
  done
done
