#!/usr/bin/env bash
# Fig. 4 of the paper: ZOAC (linear) on HalfCheetah-v5 with rollout length N in {5, 10, 20, 50}
# (everything else as configs/zoac-halfcheetah-linear.toml, H = 16), beside ARS from Table 1.
#
#   scripts/fig4.sh [SEEDS]      (default "0"; runs go to runs/fig4/N<N>-seed<k>)
# ZOAC_BIN: a prebuilt zoac binary; ZOAC_TRAIN_FLAGS: extra `zoac train` flags (scripts/zoac-bin.sh).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SEEDS="${1:-0}"
. scripts/zoac-bin.sh
mkdir -p runs/fig4
for n in 5 10 20 50; do
  cfg="runs/fig4/halfcheetah-N$n.toml"
  sed "s/^rollout_len = .*/rollout_len = $n/" configs/zoac-halfcheetah-linear.toml > "$cfg"
  for s in $SEEDS; do
    out="runs/fig4/N$n-seed$s"
    train_run "$out" --config "$cfg" --seed "$s" --eval-every 10
  done
done
