//! Finding libmujoco and the XML models, and loading a model.

use crate::error::EnvError;
use mujoco_rs::wrappers::MjModel;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The environment variable naming the folder of the Gymnasium XML models at run time.
pub const ASSETS_ENV: &str = "ZOAC_MUJOCO_ASSETS";

/// The MuJoCo version mujoco-rs 7.0.0 is built for.
const MUJOCO_VERSION: &str = "3.17.0";

/// The folder of the XML models: `$ZOAC_MUJOCO_ASSETS` if set, else the folder that variable
/// named when this crate was built (`third_party/mujoco/assets` of the repository, set by
/// `.cargo/config.toml`).
///
/// # Errors
/// [`EnvError::MujocoSetup`] when neither is known.
pub fn assets_dir() -> Result<PathBuf, EnvError> {
    if let Some(d) = std::env::var_os(ASSETS_ENV).filter(|d| !d.is_empty()) {
        return Ok(PathBuf::from(d));
    }
    match option_env!("ZOAC_MUJOCO_ASSETS_BUILD") {
        Some(d) => Ok(PathBuf::from(d)),
        None => Err(EnvError::MujocoSetup {
            what: format!(
                "the folder of the MuJoCo XML models is unknown ({ASSETS_ENV} is not set)"
            ),
        }),
    }
}

/// Checks that the linked libmujoco is version 3.17.0.
///
/// # Errors
/// [`EnvError::MujocoSetup`] naming the version found.
pub fn check_library() -> Result<(), EnvError> {
    let v = mujoco_rs::mujoco_version();
    if v == MUJOCO_VERSION {
        Ok(())
    } else {
        Err(EnvError::MujocoSetup {
            what: format!(
                "linked libmujoco is version {v}, but mujoco-rs 7.0.0 needs {MUJOCO_VERSION}"
            ),
        })
    }
}

/// Routes MuJoCo's log messages (warnings) to the `log` crate instead of `MUJOCO_LOG.TXT`,
/// once per process, before the first model is loaded. Instability warnings are still seen:
/// every step reads MuJoCo's warning counters and reports them as errors.
fn install_log_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        // SAFETY: mujoco-rs requires that no other thread uses MuJoCo during this call. It runs
        // once, before this crate loads its first model; zoac's tasks only reach MuJoCo through
        // models loaded by `load_model`, so no simulation of ours can be running yet.
        #[allow(unsafe_code)]
        unsafe {
            mujoco_rs::prelude::install_logging_hook();
        }
    });
}

/// Resolves a Gymnasium `xml_file` argument: a name is looked up in [`assets_dir`]; a path that
/// starts with `/` or `.` is used as given (Gymnasium's rule).
///
/// # Errors
/// [`EnvError::MujocoSetup`] when the assets folder is unknown.
pub(crate) fn resolve_xml(xml_file: &str) -> Result<PathBuf, EnvError> {
    if xml_file.starts_with('/') || xml_file.starts_with('.') {
        Ok(PathBuf::from(xml_file))
    } else {
        Ok(assets_dir()?.join(xml_file))
    }
}

/// Checks the library, then loads and compiles an XML model.
///
/// # Errors
/// [`EnvError::MujocoSetup`] for a wrong library or a missing default model,
/// [`EnvError::ModelLoad`] when MuJoCo rejects the file.
pub fn load_model(path: &Path) -> Result<MjModel, EnvError> {
    check_library()?;
    let shown = path.display().to_string();
    if shown.contains('\0') {
        return Err(EnvError::ModelLoad {
            path: shown,
            reason: "the path contains a NUL byte".into(),
        });
    }
    if !path.is_file() {
        return Err(EnvError::MujocoSetup {
            what: format!("MuJoCo model {shown} does not exist"),
        });
    }
    install_log_hook();
    MjModel::from_xml(path).map_err(|e| EnvError::ModelLoad {
        path: shown,
        reason: e.to_string(),
    })
}
