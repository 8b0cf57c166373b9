//! [`MpiComm`]: the [`Comm`] of an MPI job (feature `mpi`).
//!
//! The caller initializes MPI (`mpi::initialize_with_threading`) and keeps the returned
//! `Universe` alive for the whole run; only the thread that drives the trainer calls MPI
//! (`Threading::Funneled` is enough).
//!
//! MPI collectives block forever when a peer hangs. Every exchange here is therefore guarded
//! by a watchdog thread: if one does not complete within the timeout, the watchdog prints which
//! exchange, at which rank, timed out and ends this process with exit code
//! [`TIMEOUT_EXIT_CODE`]; `mpirun` then ends the other ranks. Checkpoints are written
//! atomically (temporary file, then rename), so the last one stays intact. A rank that dies is
//! noticed by `mpirun` itself, which ends the job.

use crate::dist::Comm;
use crate::error::{Error, Result};
use mpi::Count;
use mpi::datatype::PartitionMut;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Exit code of a rank whose exchange timed out.
pub const TIMEOUT_EXIT_CODE: i32 = 75;

#[derive(Debug)]
struct Armed {
    what: &'static str,
    since: Instant,
}

/// The world communicator of a running MPI job, with a bounded wait on every exchange.
#[derive(Debug)]
pub struct MpiComm {
    rank: usize,
    size: usize,
    timeout: Duration,
    armed: Arc<Mutex<Option<Armed>>>,
}

impl MpiComm {
    /// `MPI_COMM_WORLD` of an initialized MPI environment. `timeout` bounds each exchange
    /// (it must cover the slowest rank's rollouts, which the others wait for).
    ///
    /// # Errors
    /// MPI not initialized, or a zero timeout.
    pub fn world(timeout: Duration) -> Result<Self> {
        if !mpi::environment::is_initialized() || mpi::environment::is_finalized() {
            return Err(Error::Distributed(
                "MPI is not initialized (initialize it before making an MpiComm)".into(),
            ));
        }
        if timeout.is_zero() {
            return Err(Error::invalid(
                "comm_timeout",
                "0 s",
                "must be a positive duration",
            ));
        }
        let world = SimpleCommunicator::world();
        let (rank, size) = (world.rank(), world.size());
        let comm = MpiComm {
            rank: usize::try_from(rank).unwrap_or(0),
            size: usize::try_from(size).unwrap_or(1),
            timeout,
            armed: Arc::new(Mutex::new(None)),
        };
        let (armed, rank) = (Arc::clone(&comm.armed), comm.rank);
        std::thread::Builder::new()
            .name("zoac-mpi-watchdog".into())
            .spawn(move || watchdog(&armed, timeout, rank))
            .map_err(|e| Error::Distributed(format!("cannot start the watchdog thread: {e}")))?;
        Ok(comm)
    }

    /// The timeout of each exchange.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    fn arm(&self, what: &'static str) {
        *self.armed.lock().unwrap_or_else(PoisonError::into_inner) = Some(Armed {
            what,
            since: Instant::now(),
        });
    }

    fn disarm(&self) {
        *self.armed.lock().unwrap_or_else(PoisonError::into_inner) = None;
    }
}

fn watchdog(armed: &Mutex<Option<Armed>>, timeout: Duration, rank: usize) {
    let tick = (timeout / 20).clamp(Duration::from_millis(10), Duration::from_millis(500));
    loop {
        std::thread::sleep(tick);
        let guard = armed.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(a) = guard.as_ref()
            && a.since.elapsed() > timeout
        {
            eprintln!(
                "error: distributed run: rank {rank}: the `{}` exchange did not complete within \
                 {:.1} s: another rank died or hangs; stopping this rank (exit code \
                 {TIMEOUT_EXIT_CODE}); the last checkpoint is intact",
                a.what,
                timeout.as_secs_f64()
            );
            std::process::exit(TIMEOUT_EXIT_CODE);
        }
    }
}

fn count(what: &'static str, n: usize) -> Result<Count> {
    Count::try_from(n).map_err(|_| {
        Error::Distributed(format!(
            "the `{what}` exchange of {n} bytes exceeds MPI's count limit ({} bytes)",
            Count::MAX
        ))
    })
}

impl MpiComm {
    fn gather(
        &self,
        what: &'static str,
        local: &[u8],
        out: &mut Vec<u8>,
        lens: &mut Vec<usize>,
    ) -> Result<()> {
        let world = SimpleCommunicator::world();
        let mut sizes = vec![0u64; self.size];
        world.all_gather_into(&(local.len() as u64), &mut sizes[..]);
        lens.clear();
        let (mut counts, mut displs) =
            (Vec::with_capacity(self.size), Vec::with_capacity(self.size));
        let mut total = 0usize;
        for &s in &sizes {
            let s = usize::try_from(s).map_err(|_| {
                Error::Distributed(format!("the `{what}` exchange announced {s} bytes"))
            })?;
            lens.push(s);
            counts.push(count(what, s)?);
            displs.push(count(what, total)?);
            total += s;
        }
        out.clear();
        out.resize(total, 0);
        let mut part = PartitionMut::new(&mut out[..], counts, displs);
        world.all_gather_varcount_into(local, &mut part);
        Ok(())
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn all_gather(
        &self,
        what: &'static str,
        local: &[u8],
        out: &mut Vec<u8>,
        lens: &mut Vec<usize>,
    ) -> Result<()> {
        // Checked before the exchange: a rank with an oversized record fails alone.
        count(what, local.len())?;
        self.arm(what);
        let r = self.gather(what, local, out, lens);
        self.disarm();
        r
    }
}
