# Sourced by the experiment scripts (scripts/table1.sh, fig4.sh, fig5.sh, fig7.sh,
# robustness.sh), from the repository root: installs MuJoCo and the models if needed, then
# sets BIN to the zoac binary, $ZOAC_BIN when given, else this checkout's release build (built
# first). $ZOAC_TRAIN_FLAGS, when given, are added to every `zoac train` of train_run.
scripts/setup-mujoco.sh >/dev/null
BIN="${ZOAC_BIN:-}"
if [ -z "$BIN" ]; then
  cargo build --release --quiet -p zoac-cli
  BIN=target/release/zoac
fi

# train_run OUT [zoac train flags…]: trains into OUT unless it holds a finished run
# (summary.json with "completed": true). An interrupted or crashed run (a checkpoint, no
# completed summary) is resumed, not thrown away; anything else in OUT is replaced.
# $ZOAC_TRAIN_FLAGS (e.g. --threads 1) is added to either command.
train_run() {
  local out="$1"
  shift
  if [ -f "$out/summary.json" ] && grep -q '"completed": true' "$out/summary.json"; then
    echo "skip $out (done)"
    return 0
  fi
  if [ -f "$out/checkpoint.json" ] && [ -f "$out/config.toml" ]; then
    echo "== resume $out"
    # shellcheck disable=SC2086
    "$BIN" train --resume "$out" --quiet ${ZOAC_TRAIN_FLAGS:-}
    return
  fi
  rm -rf "$out"
  echo "== $out"
  # shellcheck disable=SC2086
  "$BIN" train "$@" --quiet --out "$out" ${ZOAC_TRAIN_FLAGS:-}
}
