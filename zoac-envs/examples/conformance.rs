//! Replays Gymnasium reference trajectories against our MuJoCo tasks and prints the report.
//!
//! ```sh
//! cargo run --release -p zoac-envs --example conformance -- [--one-step] [FILE.json ...]
//! ```
//! Without files it replays every fixture in `zoac-envs/tests/fixtures/`. Exits with
//! status 1 when a file fails (obs > 1e-12, reward > 1e-6 relative, or a flag differs).

use std::path::PathBuf;
use zoac_envs::conformance::{Mode, replay_file};

fn main() {
    let mut mode = Mode::Trajectory;
    let mut files: Vec<PathBuf> = Vec::new();
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "--one-step" => mode = Mode::OneStep,
            "--trajectory" => mode = Mode::Trajectory,
            _ => files.push(a.into()),
        }
    }
    if files.is_empty() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
        files = std::fs::read_dir(&dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "json"))
                    .collect()
            })
            .unwrap_or_default();
        files.sort();
    }
    let mut failed = false;
    for f in &files {
        match replay_file(f, mode) {
            Ok(r) => {
                let ok = r.passes(1e-12, 1e-6);
                failed |= !ok;
                println!("{} {r}", if ok { "PASS" } else { "FAIL" });
            }
            Err(e) => {
                failed = true;
                println!("FAIL {}: {e}", f.display());
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
