# Sourced by the experiment scripts (scripts/table1.sh, fig5.sh, fig7.sh, robustness.sh), from
# the repository root: installs MuJoCo and the models if needed, then sets BIN to the zoac
# binary, $ZOAC_BIN when given, else this checkout's release build (built first).
scripts/setup-mujoco.sh >/dev/null
BIN="${ZOAC_BIN:-}"
if [ -z "$BIN" ]; then
  cargo build --release --quiet -p zoac-cli
  BIN=target/release/zoac
fi
