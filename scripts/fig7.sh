#!/usr/bin/env bash
# Fig. 7 of the paper (Appendix A.6): ZOAC with different policy parameterizations at the
# paper's budget (2e6 steps). Toeplitz uses the linear settings of Table 3
# (configs/zoac-<task>-linear.toml), the networks the neural settings
# (configs/zoac-<task>-neural.toml); the dense matrix and MLP(64, 64) are the Table 1 runs
# (scripts/table1.sh). The 4-bit quantized MLP(64, 64) (ZOAC perturbs and
# updates full-precision latent weights, the forward pass uses their quantized copy) is ours,
# not the paper's.
#
#   scripts/fig7.sh [TASKS] [SEEDS]   (defaults "halfcheetah hopper", "0 1";
#                                      runs go to runs/fig7/<policy>-<task>-seed<k>)
# ZOAC_BIN: a prebuilt zoac binary; ZOAC_TRAIN_FLAGS: extra `zoac train` flags (e.g. --threads 1).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
TASKS="${1:-halfcheetah hopper}"
SEEDS="${2:-0 1}"
. scripts/zoac-bin.sh
mkdir -p runs/fig7
for t in $TASKS; do
  for p in toeplitz mlp128 quantized4; do
    case "$p" in
      toeplitz) cfg="configs/zoac-$t-linear.toml"; spec="toeplitz" ;;
      mlp128) cfg="configs/zoac-$t-neural.toml"; spec="mlp:128,128,ln" ;;
      quantized4) cfg="configs/zoac-$t-neural.toml"; spec="quantized-mlp:64,64,bits=4,ln" ;;
    esac
    for s in $SEEDS; do
      out="runs/fig7/$p-$t-seed$s"
      train_run "$out" --config "$cfg" --policy "$spec" --seed "$s" --eval-every 10
    done
  done
done
