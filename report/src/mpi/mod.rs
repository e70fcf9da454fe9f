//! discdiag across the ranks of an MPI job (feature `mpi`, rsmpi on the
//! system's MPI): [`series`] splits the snapshots of a series between the
//! ranks, [`snapshot`] the particles of one snapshot. In both, rank 0
//! reduces what every rank measured, so that the numbers equal those of
//! one process, writes every output and names any rank's error in one
//! line; the other ranks write nothing.

use mpi::Threading;
use mpi::collective::SystemOperation;
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

pub mod series;
pub mod snapshot;

pub use series::report;

/// The environment variables by which an MPI launcher (OpenMPI's
/// `mpirun`, Slurm's `srun` with PMI-2 or PMIx, MPICH's Hydra) tells a
/// process that it is one rank of a job.
const LAUNCHED: [&str; 4] = ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"];

/// The MPI job this process is one rank of.
pub struct Mpi {
    pub(crate) world: SimpleCommunicator,
    /// Finalises MPI when dropped.
    _universe: Universe,
}

impl std::fmt::Debug for Mpi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Mpi {{ rank: {}, size: {} }}", self.rank(), self.size())
    }
}

impl Mpi {
    /// Initialises MPI when the process was started by an MPI launcher
    /// (`None` otherwise, or when MPI is already initialised), with only
    /// the main thread making MPI calls.
    pub fn init() -> Option<Mpi> {
        if !LAUNCHED.iter().any(|v| std::env::var_os(v).is_some()) {
            return None;
        }
        let (universe, _) = mpi::initialize_with_threading(Threading::Funneled)?;
        Some(Mpi {
            world: universe.world(),
            _universe: universe,
        })
    }

    /// This process's rank, 0 .. [`Mpi::size`].
    pub fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    /// The number of ranks.
    pub fn size(&self) -> usize {
        self.world.size() as usize
    }

    /// Whether this is rank 0, which writes the outputs.
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// Broadcasts `value` from rank 0 to the other ranks
    /// ([`Mpi::broadcasted`]).
    pub(crate) fn broadcast<T: Serialize>(&self, value: &T) -> Result<()> {
        let mut bytes = encode(value)?;
        let root = self.world.process_at_rank(0);
        let mut len = bytes.len() as u64;
        root.broadcast_into(&mut len);
        root.broadcast_into(&mut bytes[..]);
        Ok(())
    }

    /// What rank 0 broadcasts ([`Mpi::broadcast`]), on another rank.
    pub(crate) fn broadcasted<T: DeserializeOwned>(&self) -> Result<T> {
        let root = self.world.process_at_rank(0);
        let mut len = 0u64;
        root.broadcast_into(&mut len);
        let mut bytes = vec![0u8; len as usize];
        root.broadcast_into(&mut bytes[..]);
        decode(&bytes)
    }

    /// Sends `value` to rank 0.
    pub(crate) fn send_root<T: Serialize>(&self, value: &T) -> Result<()> {
        self.world.process_at_rank(0).send(&encode(value)?[..]);
        Ok(())
    }

    /// The sum of the counts `v` over the ranks, on every rank.
    pub(crate) fn count(&self, v: u64) -> u64 {
        let mut total = 0u64;
        self.world
            .all_reduce_into(&v, &mut total, SystemOperation::sum());
        total
    }

    /// `r` on every rank if it is `Ok` on every rank; else, on every rank,
    /// the error of the lowest rank that failed (as one line).
    pub(crate) fn agree<T>(&self, r: Result<T>) -> Result<T> {
        let mine: Option<String> = r.as_ref().err().map(|e| e.to_string());
        let first = if self.is_root() {
            let mut first = mine;
            for from in 1..self.size() {
                let theirs = decode::<Option<String>>(&self.receive(from));
                first = first.or_else(|| theirs.unwrap_or_else(|e| Some(e.to_string())));
            }
            self.broadcast(&first)?;
            first
        } else {
            self.send_root(&mine)?;
            self.broadcasted()?
        };
        match (r, first) {
            (Err(e), _) => Err(e),
            (Ok(_), Some(why)) => Err(Error::Request(why)),
            (Ok(v), None) => Ok(v),
        }
    }

    /// Receives what rank `from` sent rank 0 ([`Mpi::send_root`]), to
    /// [`decode`].
    pub(crate) fn receive(&self, from: usize) -> Vec<u8> {
        self.world
            .process_at_rank(from as i32)
            .receive_vec::<u8>()
            .0
    }
}

/// The bytes of a message between ranks.
pub(crate) fn encode<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    bincode::serde::encode_to_vec(v, bincode::config::standard())
        .map_err(|e| Error::Request(format!("MPI: cannot encode a message: {e}")))
}

/// The value of a message between ranks ([`encode`]).
pub(crate) fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map(|(v, _)| v)
        .map_err(|e| Error::Request(format!("MPI: cannot decode a message: {e}")))
}
