#!/usr/bin/env bash
# The whole test suite: every crate of the workspace (the test profile is optimized), the
# custom-controller crate that uses zoac as a dependency, a crate outside the checkout set up for
# the MuJoCo tasks as the README says (scripts/check-outside-crate.sh), the examples on small
# budgets and the guide's build (mdBook, pinned and installed on first use by
# scripts/check-guide.sh), and docs/results.md's tables against the committed data
# (scripts/check_results.py).
# The zoac binary is tested with its `mpi` feature (mpirun with 2 and 3 ranks, faults, ranks in
# two network namespaces, the last as root only); scripts/setup-mpi.sh (called by ./run test)
# installs OpenMPI.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
echo "== docs/results.md against docs/results/ (scripts/check_results.py)"
python3 scripts/check_results.py
echo "== cargo test --workspace (unit, integration and doc tests; examples are built; MPI tests)"
cargo test --workspace --features zoac-cli/mpi "$@"
# The test of ranks in two network namespaces needs root: it is #[ignore]d, so that a plain
# `cargo test` reports it as ignored rather than as passed. It runs here as root, and whenever
# ZOAC_REQUIRE_NETNS is set (CI, .ci/run), where it then fails without root instead of skipping.
if [ -n "${ZOAC_REQUIRE_NETNS:-}" ] || [ "$(id -u)" = 0 ]; then
  echo "== the MPI test across two network namespaces (root; #[ignore]d in plain cargo test)"
  cargo test --workspace --features zoac-cli/mpi --test mpi -- --ignored --exact \
    ranks_in_two_network_namespaces_train_over_a_veth_pair
fi
if [ -f examples/custom-controller/Cargo.toml ]; then
  echo "== examples/custom-controller"
  cargo test --manifest-path examples/custom-controller/Cargo.toml
  cargo run --release --manifest-path examples/custom-controller/Cargo.toml
fi
echo "== a crate outside this checkout with the MuJoCo tasks (scripts/check-outside-crate.sh)"
scripts/check-outside-crate.sh
if [ -x scripts/run-examples.sh ]; then
  echo "== examples"
  scripts/run-examples.sh
fi
echo "== all tests passed"
