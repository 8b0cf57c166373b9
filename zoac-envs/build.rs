//! Build script of zoac-envs (feature `mujoco` only): checks that `MUJOCO_DYNAMIC_LINK_DIR`
//! holds MuJoCo 3.17.0, says to run `scripts/setup-mujoco.sh` when it does not, writes the
//! library folder into the run path of this crate's own tests, examples and benches, and bakes
//! the default folder of the XML models (`ZOAC_MUJOCO_ASSETS` at build time) into the crate.

use std::env;
use std::path::Path;

const HINT: &str = "run `scripts/setup-mujoco.sh` from the repository root (it fetches MuJoCo 3.17.0 \
and the Gymnasium models from PyPI), or export MUJOCO_DYNAMIC_LINK_DIR=<absolute path of your own \
MuJoCo 3.17.0 lib folder>";

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=ZOAC_MUJOCO_ASSETS");
    println!("cargo::rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    let dir = match env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(d) if !d.is_empty() => d,
        _ => fail("MUJOCO_DYNAMIC_LINK_DIR is not set"),
    };
    // The versioned file must resolve: the repository's link dir (scripts/mujoco-lib) holds a
    // link to third_party/, which scripts/setup-mujoco.sh fills; a user's own lib folder holds
    // the file itself.
    let lib = Path::new(&dir).join("libmujoco.so.3.17.0");
    println!("cargo::rerun-if-changed={}", lib.display());
    match std::fs::canonicalize(&lib) {
        Ok(p) if p.is_file() => {}
        _ => fail(&format!(
            "{} does not exist (or is a dangling link)",
            lib.display()
        )),
    }
    if !Path::new(&dir).join("libmujoco.so").exists() {
        fail(&format!(
            "{dir} holds no libmujoco.so (mujoco-rs links -lmujoco)"
        ));
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    if let Ok(assets) = env::var("ZOAC_MUJOCO_ASSETS") {
        println!("cargo::rustc-env=ZOAC_MUJOCO_ASSETS_BUILD={assets}");
    }
}

fn fail(what: &str) -> ! {
    eprintln!("error: MuJoCo 3.17.0 not found: {what}.\n{HINT}.");
    std::process::exit(1);
}
