#!/usr/bin/env bash
# Throughput of one run in one process vs on 2 MPI ranks, and the bytes exchanged per iteration.
#
#   scripts/bench-mpi.sh [STEPS]     # default 128000 steps per run
#
# Runs `zoac train` (built with --features mpi) on the paper's configs with evaluation and
# checkpoints off, and prints a Markdown table: env steps/s from summary.json (training wall
# time, critic included) and rank 0's bytes sent + received per iteration. Runs go to
# runs/bench-mpi/. For stable timings nothing else should run on the machine.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
STEPS="${1:-128000}"
scripts/setup-mujoco.sh >/dev/null
scripts/setup-mpi.sh
cargo build --release --quiet -p zoac-cli --features mpi
BIN=target/release/zoac
OUT=runs/bench-mpi
rm -rf "$OUT"
mkdir -p "$OUT"
field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
echo "| config | layout | env steps/s | bytes/iteration (rank 0) | exchange ms/iteration (rank 0) |"
echo "|---|---|---:|---:|---:|"
for t in hopper-linear hopper-neural halfcheetah-linear; do
  for layout in "1 process, 1 thread" "1 process, 2 threads" "2 ranks, 1 thread each"; do
    case "$layout" in
      "1 process, 1 thread") launch=("$BIN" --threads 1) ;;
      "1 process, 2 threads") launch=("$BIN" --threads 2) ;;
      *) launch=(mpirun --allow-run-as-root --oversubscribe -np 2 "$BIN" --threads 1) ;;
    esac
    dir="$OUT/$t-$(echo "$layout" | tr -cd 'a-z0-9')"
    "${launch[@]}" train --config "configs/zoac-$t.toml" --steps "$STEPS" --eval-every 0 \
      --checkpoint-every 0 --quiet --out "$dir" >/dev/null
    printf '| zoac-%s | %s | %.0f | %.0f | %.2f |\n' "$t" "$layout" \
      "$(field "$dir/summary.json" steps_per_s)" "$(field "$dir/summary.json" comm_bytes_per_iteration)" \
      "$(python3 -c "import json,sys; print(1e3*json.load(open(sys.argv[1]))['comm_s_per_iteration'])" "$dir/summary.json")"
  done
done
