//! How ranks exchange halo data: the [`Transport`] trait, and [`Threads`], ranks as threads of
//! one process (for tests and machines without MPI; MPI itself is `lbm_mpi_rsmpi::World`).

use std::sync::Mutex;
use std::sync::mpsc::{Receiver, Sender, channel};

/// The ranks of a decomposed run, as one rank sees them. Values travel as f64, which holds f32
/// and f64 populations exactly.
pub trait Transport: Send + Sync {
    /// This rank, `0..size`.
    fn rank(&self) -> usize;

    /// Number of ranks.
    fn size(&self) -> usize;

    /// Sends `to_low` to rank `neighbours[0]` and `to_high` to rank `neighbours[1]` and returns
    /// what those ranks sent towards this one: (from the low neighbour, from the high
    /// neighbour). A `None` side sends nothing, and receives nothing where the neighbour sends
    /// nothing towards it. The neighbours are this rank's along one axis of a decomposition
    /// ([`crate::Blocks::neighbours`]): each names this rank as its own high and low
    /// neighbour, and every rank along the axis calls this at the same point.
    fn exchange(
        &mut self,
        neighbours: [usize; 2],
        to_low: Option<Vec<f64>>,
        to_high: Option<Vec<f64>>,
    ) -> (Option<Vec<f64>>, Option<Vec<f64>>);

    /// Every rank's `values` on rank 0, in rank order; `None` on the other ranks.
    fn gather(&mut self, values: Vec<f64>) -> Option<Vec<Vec<f64>>>;

    /// Rank 0's `values` on every rank (what the other ranks pass is ignored).
    fn broadcast(&mut self, values: Vec<f64>) -> Vec<f64>;

    /// Every rank's `values` on every rank, in rank order (a gather, then a broadcast).
    fn all_gather(&mut self, values: Vec<f64>) -> Vec<Vec<f64>> {
        // Rank 0 sends the parts' lengths first, then their values.
        let flat = self
            .gather(values)
            .map(|parts| {
                let lengths = parts.iter().map(|p| p.len() as f64);
                lengths.chain(parts.concat()).collect()
            })
            .unwrap_or_default();
        let flat = self.broadcast(flat);
        let (lengths, mut rest) = flat.split_at(self.size());
        lengths
            .iter()
            .map(|&len| {
                let (part, tail) = rest.split_at(len as usize);
                rest = tail;
                part.to_vec()
            })
            .collect()
    }
}

impl<X: Transport + ?Sized> Transport for Box<X> {
    fn rank(&self) -> usize {
        (**self).rank()
    }

    fn size(&self) -> usize {
        (**self).size()
    }

    fn exchange(
        &mut self,
        neighbours: [usize; 2],
        to_low: Option<Vec<f64>>,
        to_high: Option<Vec<f64>>,
    ) -> (Option<Vec<f64>>, Option<Vec<f64>>) {
        (**self).exchange(neighbours, to_low, to_high)
    }

    fn gather(&mut self, values: Vec<f64>) -> Option<Vec<Vec<f64>>> {
        (**self).gather(values)
    }

    fn broadcast(&mut self, values: Vec<f64>) -> Vec<f64> {
        (**self).broadcast(values)
    }
}

/// One rank's transport shared by several users in turn (the halo rules of successive runs,
/// the gathers between them): clones are handles to the same rank.
#[derive(Clone)]
pub struct Shared {
    rank: usize,
    size: usize,
    inner: std::sync::Arc<Mutex<Box<dyn Transport>>>,
}

impl Shared {
    /// A shared handle to `transport`.
    pub fn new(transport: impl Transport + 'static) -> Self {
        Self {
            rank: transport.rank(),
            size: transport.size(),
            inner: std::sync::Arc::new(Mutex::new(Box::new(transport))),
        }
    }

    fn with<R>(&self, job: impl FnOnce(&mut dyn Transport) -> R) -> R {
        // A rank's transport is only ever used by that rank's thread, one call at a time; a
        // poisoned lock means a call panicked, and the panic was already reported.
        let mut transport = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        job(transport.as_mut())
    }
}

impl std::fmt::Debug for Shared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shared")
            .field("rank", &self.rank)
            .field("size", &self.size)
            .finish()
    }
}

impl Transport for Shared {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(
        &mut self,
        neighbours: [usize; 2],
        to_low: Option<Vec<f64>>,
        to_high: Option<Vec<f64>>,
    ) -> (Option<Vec<f64>>, Option<Vec<f64>>) {
        self.with(|t| t.exchange(neighbours, to_low, to_high))
    }

    fn gather(&mut self, values: Vec<f64>) -> Option<Vec<Vec<f64>>> {
        self.with(|t| t.gather(values))
    }

    fn broadcast(&mut self, values: Vec<f64>) -> Vec<f64> {
        self.with(|t| t.broadcast(values))
    }
}

/// A message between two ranks: its kind and its values.
type Message = (Tag, Option<Vec<f64>>);

/// What a message carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tag {
    /// Halo data sent towards the lower rank.
    ToLow,
    /// Halo data sent towards the higher rank.
    ToHigh,
    /// A part of a gather.
    Gather,
    /// Rank 0's values of a broadcast.
    Broadcast,
}

/// One rank of a set of ranks that are threads of one process, joined by channels (one per
/// ordered pair of ranks, so messages between two ranks keep their order).
#[derive(Debug)]
pub struct Threads {
    rank: usize,
    to: Vec<Sender<Message>>,
    from: Vec<Mutex<Receiver<Message>>>,
}

impl Threads {
    /// `size` ranks, rank k at index k: give each to its own thread.
    pub fn world(size: usize) -> Vec<Threads> {
        assert!(size > 0, "at least one rank");
        // channels[a][b] carries messages from a to b.
        let mut senders: Vec<Vec<Sender<Message>>> = (0..size).map(|_| Vec::new()).collect();
        let mut receivers: Vec<Vec<Mutex<Receiver<Message>>>> =
            (0..size).map(|_| Vec::new()).collect();
        for sender in &mut senders {
            // In order of the sender, so that receivers[b][a] receives from a.
            for receiver in &mut receivers {
                let (tx, rx) = channel();
                sender.push(tx);
                receiver.push(Mutex::new(rx));
            }
        }
        senders
            .into_iter()
            .zip(receivers)
            .enumerate()
            .map(|(rank, (to, from))| Threads { rank, to, from })
            .collect()
    }

    fn send(&self, rank: usize, message: Message) {
        self.to[rank]
            .send(message)
            .expect("a rank stopped while its neighbours still exchange");
    }

    fn receive(&self, rank: usize, tag: Tag) -> Option<Vec<f64>> {
        let (got, values) = self.from[rank]
            .lock()
            .expect("a rank's receiver is used by that rank only")
            .recv()
            .expect("a rank stopped while its neighbours still exchange");
        assert_eq!(got, tag, "rank {} expected {tag:?} from {rank}", self.rank);
        values
    }
}

impl Transport for Threads {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.to.len()
    }

    fn exchange(
        &mut self,
        [low, high]: [usize; 2],
        to_low: Option<Vec<f64>>,
        to_high: Option<Vec<f64>>,
    ) -> (Option<Vec<f64>>, Option<Vec<f64>>) {
        // Every rank sends both messages, `None` included, before it receives: no rank waits
        // on one that waits on it.
        self.send(low, (Tag::ToLow, to_low));
        self.send(high, (Tag::ToHigh, to_high));
        // With two ranks (or one) the low and high neighbour are the same rank, which sent its
        // message towards its low side first.
        let from_high = self.receive(high, Tag::ToLow);
        let from_low = self.receive(low, Tag::ToHigh);
        (from_low, from_high)
    }

    fn gather(&mut self, values: Vec<f64>) -> Option<Vec<Vec<f64>>> {
        self.send(0, (Tag::Gather, Some(values)));
        (self.rank == 0).then(|| {
            (0..self.size())
                .map(|k| self.receive(k, Tag::Gather).expect("a gather part"))
                .collect()
        })
    }

    fn broadcast(&mut self, values: Vec<f64>) -> Vec<f64> {
        if self.rank != 0 {
            return self.receive(0, Tag::Broadcast).expect("broadcast values");
        }
        for k in 1..self.size() {
            self.send(k, (Tag::Broadcast, Some(values.clone())));
        }
        values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parts of different lengths for the all-gather: rank r sends r + 1 values.
    fn t_rank_len(r: f64) -> usize {
        r as usize + 1
    }

    /// Each rank gets its low neighbour's message for it from the low side and its high
    /// neighbour's from the high side, for 1, 2 and 5 ranks; the gather is in rank order; a
    /// broadcast gives every rank rank 0's values, an all-gather every rank's.
    #[test]
    fn neighbours_receive_what_was_sent_towards_them() {
        for size in [1, 2, 5] {
            let results: Vec<_> = std::thread::scope(|s| {
                let handles: Vec<_> = Threads::world(size)
                    .into_iter()
                    .map(|mut t| {
                        s.spawn(move || {
                            let r = t.rank() as f64;
                            let rank = t.rank();
                            let around = [(rank + size - 1) % size, (rank + 1) % size];
                            let got = t.exchange(around, Some(vec![r, -1.0]), Some(vec![r, 1.0]));
                            let gathered = t.gather(vec![r]);
                            let mut shared = Shared::new(t);
                            let broadcast = shared.clone().broadcast(vec![r + 10.0]);
                            let everyone = shared.all_gather(vec![r; t_rank_len(r)]);
                            let expected: Vec<Vec<f64>> = (0..size)
                                .map(|k| vec![k as f64; t_rank_len(k as f64)])
                                .collect();
                            assert_eq!(everyone, expected, "all_gather, {size} ranks");
                            let again = shared.gather(vec![r]);
                            assert_eq!(again, gathered, "a shared handle gathers alike");
                            (shared.rank(), got, gathered, broadcast)
                        })
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for (rank, (from_low, from_high), gathered, broadcast) in results {
                assert_eq!(broadcast, vec![10.0], "{size} ranks: rank 0's values");
                let (low, high) = ((rank + size - 1) % size, (rank + 1) % size);
                assert_eq!(from_low, Some(vec![low as f64, 1.0]), "{size} ranks");
                assert_eq!(from_high, Some(vec![high as f64, -1.0]), "{size} ranks");
                let expected = (0..size).map(|k| vec![k as f64]).collect::<Vec<_>>();
                assert_eq!(gathered, (rank == 0).then_some(expected));
            }
        }
    }
}
