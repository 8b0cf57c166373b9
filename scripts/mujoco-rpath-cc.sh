#!/bin/sh
# Linker wrapper set in .cargo/config.toml: links with the system C compiler and writes the
# MuJoCo library folder (MUJOCO_DYNAMIC_LINK_DIR, an absolute path that cargo's [env] sets or
# the user exports) into the run path, so every binary cargo links (tests, examples, benches,
# the `zoac` binary, crates outside the workspace) finds libmujoco.so.3.17.0 without
# LD_LIBRARY_PATH. Run scripts/setup-mujoco.sh once before building.
cc="${ZOAC_LINKER_CC:-cc}"
if [ -n "${MUJOCO_DYNAMIC_LINK_DIR:-}" ]; then
  exec "$cc" "$@" "-Wl,-rpath,${MUJOCO_DYNAMIC_LINK_DIR}"
fi
exec "$cc" "$@"
