//! The processes of one `zoac train`: one process, or the ranks of an MPI job
//! (`mpirun -np K zoac train …`, with the `mpi` feature).
//!
//! Only rank 0 touches the file system: it reads the config and the checkpoint and shares them,
//! and it alone writes the run directory. The other ranks roll out their share of the workers
//! and keep replicas of the rest (see `zoac_core::dist`).

use crate::error::{CliError, Result};
use std::sync::Arc;
use std::time::Duration;
use zoac_core::dist::{self, Comm, SingleProcess};

/// Environment variables that MPI launchers set in every rank.
const LAUNCHER_VARS: [&str; 4] = [
    "OMPI_COMM_WORLD_SIZE",
    "PMIX_RANK",
    "PMI_SIZE",
    "MPI_LOCALNRANKS",
];

/// Whether this process was started by an MPI launcher.
pub fn launched_by_mpi() -> bool {
    LAUNCHER_VARS.iter().any(|v| std::env::var_os(v).is_some())
}

/// Ranks of this job on this host (1 outside MPI), from the launcher's environment.
pub fn local_ranks() -> usize {
    ["OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS"]
        .iter()
        .find_map(|v| std::env::var(v).ok()?.parse::<usize>().ok())
        .unwrap_or(1)
        .max(1)
}

/// The group of processes of this run.
pub struct Cluster {
    comm: Arc<dyn Comm>,
    #[cfg(feature = "mpi")]
    _universe: Option<mpi::environment::Universe>,
}

impl Cluster {
    /// One process, or (under an MPI launcher) the MPI job, with `timeout` on every exchange.
    ///
    /// # Errors
    /// Started by `mpirun` without the `mpi` feature, or MPI fails to start.
    pub fn start(timeout: Duration) -> Result<Self> {
        if !launched_by_mpi() {
            return Ok(Self::single());
        }
        Self::start_mpi(timeout)
    }

    fn single() -> Self {
        Cluster {
            comm: Arc::new(SingleProcess),
            #[cfg(feature = "mpi")]
            _universe: None,
        }
    }

    #[cfg(feature = "mpi")]
    fn start_mpi(timeout: Duration) -> Result<Self> {
        let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)
            .ok_or_else(|| CliError::Usage("MPI could not be initialized".into()))?;
        let comm = zoac_core::mpi::MpiComm::world(timeout)?;
        Ok(Cluster {
            comm: Arc::new(comm),
            _universe: Some(universe),
        })
    }

    #[cfg(not(feature = "mpi"))]
    fn start_mpi(_timeout: Duration) -> Result<Self> {
        Err(CliError::Usage(
            "started by an MPI launcher, but this zoac was built without the `mpi` feature \
             (build it with `cargo build --release -p zoac-cli --features mpi`)"
                .into(),
        ))
    }

    /// The exchange the trainer uses.
    pub fn comm(&self) -> Arc<dyn Comm> {
        Arc::clone(&self.comm)
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.comm.size()
    }

    /// Whether this is rank 0 (the one that reads and writes files).
    pub fn is_root(&self) -> bool {
        self.comm.rank() == 0
    }

    /// `rank r: ` in a job of several ranks, empty otherwise (prefix of error messages).
    pub fn prefix(&self) -> String {
        if self.size() > 1 {
            format!("rank {}: ", self.comm.rank())
        } else {
            String::new()
        }
    }

    /// Rank 0 runs `read` and every rank gets its bytes, or its error.
    ///
    /// # Errors
    /// `read`'s error (on every rank), or a failed exchange.
    pub fn share(
        &self,
        what: &'static str,
        read: impl FnOnce() -> Result<Vec<u8>>,
    ) -> Result<Vec<u8>> {
        if self.size() == 1 {
            return read();
        }
        let local = if self.is_root() {
            match read() {
                Ok(mut b) => {
                    b.insert(0, 0);
                    b
                }
                Err(e) => {
                    let mut b = e.one_line().into_bytes();
                    b.insert(0, 1);
                    b
                }
            }
        } else {
            Vec::new()
        };
        let mut got = dist::broadcast(&*self.comm, what, &local)?;
        match got.first() {
            Some(0) => {
                got.remove(0);
                Ok(got)
            }
            _ => Err(CliError::Rank0(
                String::from_utf8_lossy(got.get(1..).unwrap_or_default()).into_owned(),
            )),
        }
    }

    /// Ends every rank of the job after an error on this one (a no-op in one process).
    pub fn abort(&self, code: i32) {
        #[cfg(feature = "mpi")]
        if self.size() > 1 {
            use mpi::traits::Communicator;
            mpi::topology::SimpleCommunicator::world().abort(code);
        }
        let _ = code;
    }
}
