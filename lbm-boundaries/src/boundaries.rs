//! The complete boundary set of a domain: its sides and its obstacles, as one halo rule.

use lbm_core::{HaloRule, Lattice, Populations, Real, Stored};

use crate::obstacle::Obstacle;
use crate::sides::DomainSides;

/// Sides of the box plus any number of obstacles, applied before each fused pull.
#[derive(Clone, Debug)]
pub struct Boundaries<T> {
    /// The six sides.
    pub sides: DomainSides<T>,
    /// Obstacles inside the domain.
    pub obstacles: Vec<Obstacle<T>>,
}

impl<T: Real> Default for Boundaries<T> {
    fn default() -> Self {
        Self::new(DomainSides::periodic())
    }
}

impl<T: Real> Boundaries<T> {
    /// Only sides, no obstacle.
    pub fn new(sides: DomainSides<T>) -> Self {
        Self {
            sides,
            obstacles: Vec::new(),
        }
    }

    /// Adds an obstacle.
    pub fn with_obstacle(mut self, obstacle: Obstacle<T>) -> Self {
        self.obstacles.push(obstacle);
        self
    }
}

/// The sides alone work on populations in any storage precision.
impl<L: Lattice, T: Real, S: Stored<T>> HaloRule<L, T, S> for DomainSides<T> {
    fn fill(&mut self, f: &mut Populations<L, T, S>, time: u64) {
        DomainSides::fill(self, f, time);
    }
}

impl<L: Lattice, T: Real> HaloRule<L, T> for Boundaries<T> {
    fn fill(&mut self, f: &mut Populations<L, T>, time: u64) {
        self.sides.fill(f, time);
        for obstacle in &mut self.obstacles {
            obstacle.fill(f);
        }
    }
}
