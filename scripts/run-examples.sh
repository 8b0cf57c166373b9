#!/usr/bin/env bash
# Runs every example of examples/ to completion on a small budget (release build) and checks that
# each exits 0 and prints its key line; then checks and builds the guide (scripts/check-guide.sh).
# Called by scripts/test.sh; MuJoCo must be set up (scripts/setup-mujoco.sh, which ./run test does
# first).
#
#   scripts/run-examples.sh            # all examples, then the guide
#   scripts/run-examples.sh variance   # only those whose name matches
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
filter="${1:-}"

# name | arguments (the small budget) | a line the output must contain (grep -E)
examples=(
  "mountain_car|20000 0|^stopped .* evaluation return -?[0-9]"
  "compare_algorithms|100000 1|^ars +-?[0-9]"
  "train_mujoco|Hopper-v5 20000 0|^best evaluation return -?[0-9]"
  "pid_inverted_pendulum|20000 0|^evaluation return -?[0-9]"
  "policy_shapes|Hopper-v5 8000 0|^mlp +5123 +-?[0-9]"
  "quantized|4 20000 0|^4-bit MLP, [0-9]+ weights .* distinct values in use"
  "custom_task|20000 0|^Thermostat: evaluation return -?[0-9]"
  "mujoco_xml|20000 0|^long rail: stopped .* evaluation return [0-9]"
  "variance|100 10000|^ZOAC \\(Eq\\. 10\\) +[0-9]"
  "reward_scale|300000 0|^0\.01 +-?[0-9]+\.[0-9] +-?[0-9]"
  "critic_bias|Hopper-v5 6000 2|^[0-9]+,[0-9]+,-?[0-9.]+,-?[0-9]+\.[0-9]+,[0-9]+\.[0-9]+$"
)

echo "== cargo build --release --examples"
cargo build --release --quiet --examples

failed=0
passed=0
total_start=$(date +%s)
for entry in "${examples[@]}"; do
  IFS='|' read -r name args key <<<"$entry"
  if [ -n "$filter" ] && [[ "$name" != *"$filter"* ]]; then
    continue
  fi
  start=$(date +%s)
  out="$(mktemp)"
  # shellcheck disable=SC2086  # the arguments are meant to split
  if cargo run --release --quiet --example "$name" -- $args >"$out" 2>&1; then
    if grep -Eq -- "$key" "$out"; then
      echo "ok   $name ($(( $(date +%s) - start )) s): $(grep -E -m1 -- "$key" "$out")"
      passed=$((passed + 1))
    else
      echo "FAIL $name: exit 0 but no line matching /$key/; output:"
      sed 's/^/     /' "$out"
      failed=$((failed + 1))
    fi
  else
    echo "FAIL $name: exit $?; output:"
    sed 's/^/     /' "$out"
    failed=$((failed + 1))
  fi
  rm -f "$out"
done
echo "== examples ran in $(( $(date +%s) - total_start )) s"
# Then the guide, whose snippets come from these files: its includes and its build with the pinned
# mdBook (scripts/check-guide.sh installs it the first time).
if [ -z "$filter" ] && ! scripts/check-guide.sh; then
  failed=$((failed + 1))
fi
echo "examples: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
