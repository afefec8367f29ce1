//! The MPI ranks this process runs among: under `mpirun` in a binary built with MPI (`conduit`
//! with the `mpi` feature, or `conduit-mpi`), the ranks of `MPI_COMM_WORLD` the binary installed
//! with [`install_world`]; otherwise one rank. `bench` cuts its box into one block per rank, the
//! validations and `run` their domain (lbm-mpi); only rank 0 prints and writes.

use std::sync::OnceLock;

use lbm_mpi::{Shared, Transport};

/// The ranks of this process's world, installed once by the binary before any command runs.
static WORLD: OnceLock<Shared> = OnceLock::new();

/// Makes `transport` the ranks every later command of this process runs among (a binary built
/// with MPI installs `MPI_COMM_WORLD` at start). A world of one rank installs nothing; false
/// where a world was installed already.
pub fn install_world(transport: impl Transport + 'static) -> bool {
    transport.size() <= 1 || WORLD.set(Shared::new(transport)).is_ok()
}

/// The installed world when it has several ranks.
pub fn world() -> Option<Shared> {
    WORLD.get().cloned()
}

/// Number of ranks (1 without MPI).
pub fn count() -> usize {
    Ranks::world().count()
}

/// Whether this process prints and writes: rank 0, or the only one.
pub fn is_root() -> bool {
    Ranks::world().is_root()
}

/// The ranks a decomposed computation runs on, as this process sees them: one (the whole
/// domain here), or this process's rank of several, each holding one slab. Clones are handles
/// to the same rank.
#[derive(Clone, Debug, Default)]
pub struct Ranks(Option<Shared>);

impl Ranks {
    /// One rank: no decomposition.
    pub fn one() -> Self {
        Self(None)
    }

    /// The rank `transport` is (one rank where it has a single one): for running ranks as
    /// threads of one process (tests), or over another transport.
    pub fn of(transport: impl Transport + 'static) -> Self {
        Self((transport.size() > 1).then(|| Shared::new(transport)))
    }

    /// This process's rank of the installed world ([`install_world`]: `MPI_COMM_WORLD` under
    /// `mpirun -n K`, K > 1); one rank otherwise.
    pub fn world() -> Self {
        Self(world())
    }

    /// Number of ranks.
    pub fn count(&self) -> usize {
        self.0.as_ref().map_or(1, Transport::size)
    }

    /// This rank, `0..count`.
    pub fn rank(&self) -> usize {
        self.0.as_ref().map_or(0, Transport::rank)
    }

    /// Whether this is rank 0, the one that prints and writes.
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }

    /// The transport to the other ranks; `None` for one rank.
    pub fn transport(&self) -> Option<Shared> {
        self.0.clone()
    }

    /// Whether `here` holds on any rank (every rank calls this at the same point).
    pub fn any(&self, here: bool) -> bool {
        match self.transport() {
            None => here,
            Some(mut t) => t
                .all_gather(vec![f64::from(u8::from(here))])
                .iter()
                .any(|v| v == &[1.0]),
        }
    }

    /// `here` where every rank's step succeeded; otherwise, on every rank, the error of the first
    /// rank (in rank order) that failed, as an [`Agreed`] refusal: a failure that only one rank
    /// meets (its own file, folder or memory) stops every rank, and rank 0 prints it once (every
    /// rank calls this at the same point).
    pub fn agree<T>(&self, here: anyhow::Result<T>) -> anyhow::Result<T> {
        if self.count() == 1 {
            return here;
        }
        match self.first_message(here.as_ref().err().map(|e| format!("{e:#}"))) {
            None => here,
            Some((rank, message)) => Err(Agreed {
                rank,
                ranks: self.count(),
                message,
            }
            .into()),
        }
    }

    /// The message of the first rank (in rank order) whose `here` holds one, with that rank:
    /// every rank learns what failed where, though only rank 0 prints (every rank calls this at
    /// the same point).
    pub fn first_message(&self, here: Option<String>) -> Option<(usize, String)> {
        let Some(mut t) = self.transport() else {
            return here.map(|m| (0, m));
        };
        // The text travels as its bytes, one value each, after a flag for whether there is one.
        let own: Vec<f64> = match &here {
            Some(m) => std::iter::once(1.0)
                .chain(m.bytes().map(f64::from))
                .collect(),
            None => vec![0.0],
        };
        t.all_gather(own)
            .into_iter()
            .enumerate()
            .find(|(_, v)| v.first() == Some(&1.0))
            .map(|(rank, v)| {
                let bytes: Vec<u8> = v[1..].iter().map(|&b| b as u8).collect();
                (rank, String::from_utf8_lossy(&bytes).into_owned())
            })
    }
}

/// A refusal every rank returns alike after [`Ranks::agree`]: rank 0 prints it (naming the rank
/// that met it), the others exit without repeating it.
#[derive(Clone, Debug, PartialEq)]
pub struct Agreed {
    /// The first rank that failed.
    pub rank: usize,
    /// How many ranks ran.
    pub ranks: usize,
    /// That rank's error.
    pub message: String,
}

impl std::fmt::Display for Agreed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.rank == 0 {
            f.write_str(&self.message)
        } else {
            write!(f, "rank {}: {}", self.rank, self.message)
        }
    }
}

impl std::error::Error for Agreed {}

/// Whether `e` is (or was caused by) a refusal the ranks agreed on: rank 0 prints those.
pub fn is_agreed(e: &anyhow::Error) -> bool {
    e.chain()
        .any(|cause| cause.downcast_ref::<Agreed>().is_some())
}
