#!/usr/bin/env bash
# A crate outside this checkout that depends on zoac with its default features (the MuJoCo
# tasks), set up as the README tells a user to: `scripts/setup-mujoco.sh --cargo-config DIR`.
# It must build, find the MuJoCo library at run time and the Gymnasium models, step Hopper-v5
# and train one ZOAC iteration on it. Without the three settings that script writes, such a
# crate fails in mujoco-rs's build script, then at run time (no run path), then on the models.
#
# Usage: scripts/check-outside-crate.sh [DIR]   (default: a new temporary folder, removed after)
# It builds zoac's dependency tree once more in DIR/target (about 2-3 min on two cores): the
# outside crate has no `target-cpu=native`, so nothing is shared with this checkout's target.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ $# -ge 1 ]]; then
  DIR="$1"; mkdir -p "$DIR"
else
  DIR="$(mktemp -d /tmp/zoac-outside-crate.XXXXXX)"
  trap 'rm -rf "$DIR"' EXIT
fi
DIR="$(cd "$DIR" && pwd)"
case "$DIR/" in
  "$ROOT"/*) echo "check-outside-crate: $DIR is inside $ROOT; it must be outside" >&2; exit 2 ;;
esac

# The set-up itself (idempotent), then the crate's config, written afresh.
rm -f "$DIR/.cargo/config.toml"
"$ROOT/scripts/setup-mujoco.sh" --cargo-config "$DIR"

mkdir -p "$DIR/src"
cat > "$DIR/Cargo.toml" <<EOT
[package]
name = "zoac-outside"
version = "0.1.0"
edition = "2024"
publish = false

[workspace]

[dependencies]
zoac = { path = "$ROOT" }
EOT
cp "$ROOT/Cargo.lock" "$DIR/Cargo.lock"
cat > "$DIR/src/main.rs" <<'EOT'
use zoac::core::{Algorithm, Env, EnvFactory, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::policies::{Linear, LinearConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let factory = zoac::envs::make("Hopper-v5")?;
    let mut env = factory.make()?;
    let (od, ad) = (env.obs_dim(), env.act_dim());
    let mut obs = vec![0.0; od];
    env.reset(Some(0), &mut obs)?;
    let step = env.step(&vec![0.0; ad], &mut obs)?;
    let policy = Linear::new(od, ad, &LinearConfig::default())?;
    let config = TrainConfig {
        algorithm: Algorithm::Zoac(ZoacConfig::default()),
        eval_every: 1,
        eval_episodes: 1,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(config, factory, policy)?;
    trainer.run(&RunLimits { max_iterations: Some(1), ..RunLimits::default() }, &mut [])?;
    let best = trainer.best().map_or(f64::NAN, |b| b.0);
    println!("outside crate: Hopper-v5 obs {od} act {ad} first reward {:.6} steps {} best {best:.2}",
        step.reward, trainer.env_steps());
    Ok(())
}
EOT

echo "== outside crate in $DIR: cargo run --release"
out="$(cd "$DIR" && env -u MUJOCO_DYNAMIC_LINK_DIR -u ZOAC_MUJOCO_ASSETS -u LD_LIBRARY_PATH \
  cargo run --release -q 2>&1)" || { echo "$out"; echo "check-outside-crate: FAILED" >&2; exit 1; }
echo "$out"
# Hopper-v5: 11 observations, 3 actions; standing still pays about the healthy reward (1) on the
# first step; one iteration of ZOAC's default is at most 4 workers × 16 segments × 20 steps
# (fewer where a segment ends with its episode).
python3 - "$out" <<'EOT'
import re, sys
m = re.search(r"obs (\d+) act (\d+) first reward (\S+) steps (\d+) best (\S+)", sys.argv[1])
if not m:
    sys.exit("check-outside-crate: no result line")
od, ad, r, steps, best = int(m[1]), int(m[2]), float(m[3]), int(m[4]), float(m[5])
ok = (od, ad) == (11, 3) and 0.9 < r < 1.1 and 0 < steps <= 1280 and best == best and best > 0
if not ok:
    sys.exit(f"check-outside-crate: unexpected {m[0]}")
print("check-outside-crate: ok")
EOT
