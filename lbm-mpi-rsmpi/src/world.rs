//! `MPI_COMM_WORLD` as a [`Transport`], through rsmpi.

use ::mpi::Tag;
use ::mpi::topology::SimpleCommunicator;
use ::mpi::traits::{Communicator, Destination, Source};

use lbm_mpi::Transport;

/// Tag of halo data sent towards the lower rank.
const TO_LOW: Tag = 1;
/// Tag of halo data sent towards the higher rank.
const TO_HIGH: Tag = 2;
/// Tag of a gather part.
const GATHER: Tag = 3;
/// Tag of a broadcast's values.
const BROADCAST: Tag = 4;

/// This process's rank of `MPI_COMM_WORLD`. MPI must be initialised first (`mpi::initialize`,
/// the returned universe kept alive while the run lasts); calls come from the thread that
/// initialised it.
#[derive(Debug, Clone, Copy)]
pub struct World {
    rank: usize,
    size: usize,
}

impl World {
    /// The world communicator's rank and size; `None` before MPI is initialised.
    pub fn new() -> Option<Self> {
        if !::mpi::environment::is_initialized() {
            return None;
        }
        let world = SimpleCommunicator::world();
        Some(Self {
            rank: world.rank() as usize,
            size: world.size() as usize,
        })
    }
}

impl Transport for World {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(
        &mut self,
        [low, high]: [usize; 2],
        to_low: Option<Vec<f64>>,
        to_high: Option<Vec<f64>>,
    ) -> (Option<Vec<f64>>, Option<Vec<f64>>) {
        let world = SimpleCommunicator::world();
        // An empty message stands for `None`: a face always holds values.
        let (to_low, to_high) = (to_low.unwrap_or_default(), to_high.unwrap_or_default());
        let (from_low, from_high) = ::mpi::request::scope(|scope| {
            let low_send = world.process_at_rank(low as i32).immediate_send_with_tag(
                scope,
                &to_low[..],
                TO_LOW,
            );
            let high_send = world.process_at_rank(high as i32).immediate_send_with_tag(
                scope,
                &to_high[..],
                TO_HIGH,
            );
            let (from_high, _) = world
                .process_at_rank(high as i32)
                .receive_vec_with_tag::<f64>(TO_LOW);
            let (from_low, _) = world
                .process_at_rank(low as i32)
                .receive_vec_with_tag::<f64>(TO_HIGH);
            low_send.wait();
            high_send.wait();
            (from_low, from_high)
        });
        let some = |v: Vec<f64>| (!v.is_empty()).then_some(v);
        (some(from_low), some(from_high))
    }

    fn gather(&mut self, values: Vec<f64>) -> Option<Vec<Vec<f64>>> {
        let world = SimpleCommunicator::world();
        if self.rank != 0 {
            world.process_at_rank(0).send_with_tag(&values[..], GATHER);
            return None;
        }
        let mut parts = vec![values];
        for k in 1..self.size {
            let (part, _) = world
                .process_at_rank(k as i32)
                .receive_vec_with_tag::<f64>(GATHER);
            parts.push(part);
        }
        Some(parts)
    }

    fn broadcast(&mut self, values: Vec<f64>) -> Vec<f64> {
        // Point to point, as the gather: the length travels with each message.
        let world = SimpleCommunicator::world();
        if self.rank != 0 {
            let (values, _) = world
                .process_at_rank(0)
                .receive_vec_with_tag::<f64>(BROADCAST);
            return values;
        }
        for k in 1..self.size {
            world
                .process_at_rank(k as i32)
                .send_with_tag(&values[..], BROADCAST);
        }
        values
    }
}

/// MPI's environment: MPI runs while it lives.
pub use ::mpi::environment::Universe;

/// Initialises MPI (once per process; `None` if it was already initialised). Keep the universe
/// alive for as long as ranks exchange: dropping it finalises MPI.
pub fn initialize() -> Option<Universe> {
    ::mpi::initialize()
}
