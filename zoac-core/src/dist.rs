//! One run over several processes: the [`Comm`] contract and the engine's wire format.
//!
//! A distributed run is the single-process run with its workers spread over ranks. Worker `w`
//! of `n` lives on the rank whose [`block`] holds `w` (contiguous blocks, so concatenating the
//! ranks' contributions in rank order is worker order). Every rank keeps a full replica of
//! everything that is not a rollout — θ, the actor's optimizer, the critic, the observation
//! statistics — and rebuilds it from what was exchanged, doing exactly the arithmetic the
//! single process does in exactly the same order. Hence a K-rank run gives bit-identical
//! parameters and metrics to the one-process run with the same seed and the same `n`.
//!
//! Per iteration one all-gather carries, for each worker, as §A.2 of the paper prescribes, the
//! noise-table indices, signs and scalar advantages of its segments (never perturbation
//! vectors), its observation statistics (count, mean, M2; merged in worker order, which is the
//! reduction), its step count and completed-episode returns; with a critic also the critic's
//! training data (normalized observations and value targets), since every rank fits its replica
//! of the critic to the whole batch. Evaluation episodes are spread over the ranks too and
//! their returns gathered. A fingerprint of θ, the normalizer and the critic loss travels with
//! every exchange, so replicas that drift apart (different binaries or CPUs) stop the run with
//! an error instead of silently training different policies.
//!
//! [`SingleProcess`] is the default; the `mpi` feature adds `zoac_core::mpi::MpiComm`.

use crate::error::{Error, Result};
use std::ops::Range;

/// A group of processes ("ranks") that run one training run together.
///
/// Implementations must be collective and ordered: every rank calls the same methods in the
/// same order, and a call returns only when every rank has made it.
pub trait Comm: Send + Sync {
    /// This process's rank, `0..size()`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// All-gather: every rank contributes `local`; on return `out` holds all contributions
    /// concatenated in rank order and `lens[r]` is rank `r`'s length in bytes.
    ///
    /// `what` names the exchange for error messages (e.g. `rollouts`).
    ///
    /// # Errors
    /// A failed or timed-out exchange, as [`Error::Distributed`].
    fn all_gather(
        &self,
        what: &'static str,
        local: &[u8],
        out: &mut Vec<u8>,
        lens: &mut Vec<usize>,
    ) -> Result<()>;
}

/// The one-process group: an all-gather returns the local bytes.
#[derive(Clone, Copy, Debug, Default)]
pub struct SingleProcess;

impl Comm for SingleProcess {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_gather(
        &self,
        _what: &'static str,
        local: &[u8],
        out: &mut Vec<u8>,
        lens: &mut Vec<usize>,
    ) -> Result<()> {
        out.clear();
        out.extend_from_slice(local);
        lens.clear();
        lens.push(local.len());
        Ok(())
    }
}

/// Rank `rank`'s share of `n` items over `size` ranks: contiguous blocks, the first
/// `n % size` ranks one item more.
pub fn block(n: usize, size: usize, rank: usize) -> Range<usize> {
    let size = size.max(1);
    let (q, r) = (n / size, n % size);
    let start = rank * q + rank.min(r);
    start..start + q + usize::from(rank < r)
}

/// Sends `bytes` from rank 0 to every rank (the other ranks' `bytes` are ignored).
///
/// # Errors
/// A failed exchange.
pub fn broadcast(comm: &dyn Comm, what: &'static str, bytes: &[u8]) -> Result<Vec<u8>> {
    let local = if comm.rank() == 0 { bytes } else { &[] };
    let (mut out, mut lens) = (Vec::new(), Vec::new());
    comm.all_gather(what, local, &mut out, &mut lens)?;
    check_parts(what, comm.size(), out.len(), &lens)?;
    out.truncate(lens.first().copied().unwrap_or(0));
    Ok(out)
}

/// A [`Comm::all_gather`] result must hold one part per rank, covering its output exactly: a
/// user's `Comm` that returns anything else is reported, not sliced out of range.
pub(crate) fn check_parts(what: &str, size: usize, out_len: usize, lens: &[usize]) -> Result<()> {
    let total = lens.iter().try_fold(0usize, |a, &l| a.checked_add(l));
    if lens.len() == size && total == Some(out_len) {
        return Ok(());
    }
    Err(Error::Distributed(format!(
        "{what}: the all-gather returned {} parts of {} bytes in all for {size} ranks and \
         {out_len} bytes of output",
        lens.len(),
        lens.iter().fold(0usize, |a, &l| a.saturating_add(l)),
    )))
}

/// FNV-1a over bytes: the replicas' fingerprint (stable across builds and platforms).
pub fn fingerprint(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Little-endian encoder of the exchanged records.
pub(crate) struct Enc<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> Enc<'a> {
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        Enc { buf }
    }
    fn put(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
    pub fn u64(&mut self, x: u64) {
        self.put(&x.to_le_bytes());
    }
    pub fn f64(&mut self, x: f64) {
        self.put(&x.to_bits().to_le_bytes());
    }
    pub fn f64s(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f64(x);
        }
    }
    pub fn usizes(&mut self, xs: &[usize]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.u64(x as u64);
        }
    }
}

/// Decoder matching [`Enc`]; every read is bounds-checked.
pub(crate) struct Dec<'a> {
    buf: &'a [u8],
    pos: usize,
    what: &'static str,
    rank: usize,
}

impl<'a> Dec<'a> {
    pub fn new(buf: &'a [u8], what: &'static str, rank: usize) -> Self {
        Dec {
            buf,
            pos: 0,
            what,
            rank,
        }
    }
    fn bad(&self, why: &str) -> Error {
        Error::Distributed(format!(
            "malformed `{}` record from rank {} at byte {}: {why}",
            self.what, self.rank, self.pos
        ))
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| self.bad("truncated"))?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    pub fn u64(&mut self) -> Result<u64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    pub fn f64(&mut self) -> Result<f64> {
        self.u64().map(f64::from_bits)
    }
    fn len(&mut self, elem: usize) -> Result<usize> {
        let n = self.u64()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n.saturating_mul(elem) <= self.buf.len() - self.pos)
            .ok_or_else(|| self.bad("length exceeds the record"))
    }
    /// Appends a length-prefixed run of floats to `out`.
    pub fn f64s_into(&mut self, out: &mut Vec<f64>) -> Result<usize> {
        let n = self.len(8)?;
        for _ in 0..n {
            out.push(self.f64()?);
        }
        Ok(n)
    }
    /// Reads a length-prefixed run of floats into `out` of exactly that length.
    pub fn f64s_exact(&mut self, out: &mut [f64]) -> Result<()> {
        let n = self.len(8)?;
        if n != out.len() {
            return Err(self.bad(&format!("expected {} values, got {n}", out.len())));
        }
        for o in out {
            *o = self.f64()?;
        }
        Ok(())
    }
    pub fn usizes_into(&mut self, out: &mut Vec<usize>) -> Result<usize> {
        let n = self.len(8)?;
        for _ in 0..n {
            let x = self.u64()?;
            out.push(usize::try_from(x).map_err(|_| self.bad("index out of range"))?);
        }
        Ok(n)
    }
    pub fn finish(&self) -> Result<()> {
        if self.pos == self.buf.len() {
            Ok(())
        } else {
            Err(self.bad("trailing bytes"))
        }
    }
}

/// The parts of an all-gather's output, one slice per rank.
pub(crate) fn parts<'a>(out: &'a [u8], lens: &[usize]) -> Result<Vec<&'a [u8]>> {
    let mut v = Vec::with_capacity(lens.len());
    let mut at = 0usize;
    for &l in lens {
        let end = at
            .checked_add(l)
            .filter(|&e| e <= out.len())
            .ok_or_else(|| Error::Distributed("all-gather lengths exceed its output".into()))?;
        v.push(&out[at..end]);
        at = end;
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_in_order() {
        for n in 0..20 {
            for k in 1..7 {
                let mut next = 0;
                for r in 0..k {
                    let b = block(n, k, r);
                    assert_eq!(b.start, next);
                    assert!(b.len() == n / k || b.len() == n / k + 1);
                    next = b.end;
                }
                assert_eq!(next, n);
            }
        }
    }

    #[test]
    fn codec_round_trips_bits_and_rejects_truncation() {
        let mut buf = Vec::new();
        let mut e = Enc::new(&mut buf);
        e.u64(7);
        e.f64s(&[1.5, -0.0, f64::MIN_POSITIVE]);
        e.usizes(&[3, 9]);
        let mut d = Dec::new(&buf, "test", 1);
        assert_eq!(d.u64().unwrap(), 7);
        let mut xs = Vec::new();
        d.f64s_into(&mut xs).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&xs), bits(&[1.5, -0.0, f64::MIN_POSITIVE]));
        let mut is = Vec::new();
        d.usizes_into(&mut is).unwrap();
        assert_eq!(is, [3, 9]);
        d.finish().unwrap();
        let mut d = Dec::new(&buf[..12], "test", 1);
        d.u64().unwrap();
        let err = d.f64s_into(&mut xs).unwrap_err().to_string();
        assert!(err.contains("rank 1"), "{err}");
    }

    #[test]
    fn single_process_gathers_itself() {
        let (mut out, mut lens) = (Vec::new(), Vec::new());
        SingleProcess
            .all_gather("x", b"hello", &mut out, &mut lens)
            .unwrap();
        assert_eq!((out.as_slice(), lens.as_slice()), (&b"hello"[..], &[5][..]));
        assert_eq!(broadcast(&SingleProcess, "x", b"hi").unwrap(), b"hi");
    }
}
