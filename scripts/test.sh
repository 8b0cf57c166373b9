#!/usr/bin/env bash
# The whole test suite: every crate of the workspace (the test profile is optimized), the
# custom-controller crate that uses zoac as a dependency, and the examples on small budgets.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
echo "== cargo test --workspace (unit, integration and doc tests; examples are built)"
cargo test --workspace "$@"
if [ -f examples/custom-controller/Cargo.toml ]; then
  echo "== examples/custom-controller"
  cargo test --manifest-path examples/custom-controller/Cargo.toml
  cargo run --release --manifest-path examples/custom-controller/Cargo.toml
fi
if [ -x scripts/run-examples.sh ]; then
  echo "== examples"
  scripts/run-examples.sh
fi
echo "== all tests passed"
