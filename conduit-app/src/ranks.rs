//! The MPI ranks this process runs among: under `mpirun` with the `mpi` feature, the ranks of
//! `MPI_COMM_WORLD`; otherwise one rank. `bench` cuts its box into one slab per rank (lbm-mpi);
//! only rank 0 prints.

/// The MPI world when there are several ranks (feature `mpi`, run under `mpirun -n K`, K > 1).
#[cfg(feature = "mpi")]
pub fn world() -> Option<lbm_mpi::mpi::World> {
    use lbm_mpi::Transport;
    lbm_mpi::mpi::World::new().filter(|w| w.size() > 1)
}

/// Number of ranks (1 without MPI).
pub fn count() -> usize {
    #[cfg(feature = "mpi")]
    {
        use lbm_mpi::Transport;
        world().map_or(1, |w| w.size())
    }
    #[cfg(not(feature = "mpi"))]
    {
        1
    }
}

/// Whether this process prints and writes: rank 0, or the only one.
pub fn is_root() -> bool {
    #[cfg(feature = "mpi")]
    {
        use lbm_mpi::Transport;
        world().is_none_or(|w| w.rank() == 0)
    }
    #[cfg(not(feature = "mpi"))]
    {
        true
    }
}
