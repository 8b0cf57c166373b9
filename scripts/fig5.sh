#!/usr/bin/env bash
# Fig. 5 of the paper: ablations of ZOAC on Hopper-v5 (linear policy unless noted), each a change of
# configs/zoac-hopper-linear.toml (or -neural for the layer norm):
#   no-critic (V ≡ 0), no-obs-norm, no-gae, top-b (the 32 of the 64 segments with the highest
#   advantage, as the paper's §4.2), top-b-magnitude (the 32 with the largest |Â|),
#   action-noise (σ_a = 0.1), neural-no-layer-norm. The full algorithm's curves (linear and
#   neural) are the first STEPS steps of the Table 1 runs of the same seed (runs/table1/).
#
#   scripts/fig5.sh [STEPS] [SEEDS]     (default 1000000 "0"; runs go to runs/fig5/<variant>-seed<k>)
# ZOAC_BIN: a prebuilt zoac binary; ZOAC_TRAIN_FLAGS: extra `zoac train` flags (scripts/zoac-bin.sh).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
STEPS="${1:-1000000}"
SEEDS="${2:-0}"
. scripts/zoac-bin.sh
mkdir -p runs/fig5
lin=configs/zoac-hopper-linear.toml
neu=configs/zoac-hopper-neural.toml
variant() { # name base sed-expression
  sed "$3" "$2" > "runs/fig5/$1.toml"
}
variant no-critic "$lin" 's/^name = "zoac"/name = "zoac"\nuse_critic = false/'
variant no-obs-norm "$lin" 's/^enabled = true/enabled = false/'
variant no-gae "$lin" 's/^name = "zoac"/name = "zoac"\nuse_gae = false/'
variant top-b "$lin" 's/^name = "zoac"/name = "zoac"\ntop_b = 32/'
variant top-b-magnitude "$lin" 's/^name = "zoac"/name = "zoac"\ntop_b = 32\ntop_b_by = "magnitude"/'
variant action-noise "$lin" 's/^name = "zoac"/name = "zoac"\naction_noise = 0.1/'
variant neural-no-layer-norm "$neu" 's/^layer_norm = true/layer_norm = false/'
for v in no-critic no-obs-norm no-gae top-b top-b-magnitude action-noise neural-no-layer-norm; do
  for s in $SEEDS; do
    out="runs/fig5/$v-seed$s"
    train_run "$out" --config "runs/fig5/$v.toml" --seed "$s" --steps "$STEPS" --eval-every 10
  done
done
