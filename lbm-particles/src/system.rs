//! A set of disks advanced in time: leap-frog integration of translation and rotation under the
//! hydrodynamic force, gravity with buoyancy and short-range repulsion, then contacts.
//!
//! Leap-frog (kick-drift): v(t + dt/2) = v(t - dt/2) + dt F(t) / m, x(t + dt) = x(t) +
//! dt v(t + dt/2), and the same for omega and the angle with the torque; velocities therefore live
//! at half steps, which is second order and symplectic for forces that depend on position only.
//! With `substeps` > 1 the particle step is sub-cycled: the hydrodynamic force is held for the fluid
//! step and gravity, repulsion and contacts are re-evaluated every sub-step.
//!
//! Light disks: the explicit coupling is unstable when the fluid's added mass (m_f for a disk)
//! approaches the disk's mass (rho_s / rho_f = 1.25 already diverges at 12 cells per diameter).
//! `virtual_mass` = C adds C m_f a to both sides of m a = F, the right-hand one with the
//! acceleration of the previous step: (m + C m_f) a^n = F^n + C m_f a^(n-1) (and the same with
//! C I_f for rotation), which is consistent (exact at steady motion) and stable for light disks
//! (the virtual-mass stabilisation of Schwarz, Kempe & Froehlich 2015, J. Comput. Phys. 281:591).

use core::marker::PhantomData;

use crate::broad_phase::near_pairs;
use crate::contact::{
    ContactLaw, Impulse, Regime, Repulsion, Wall, collide_pair, collide_wall, separate_pair,
    separate_wall,
};
use crate::disk::Disk;
use crate::effects::{On, Switch};
use crate::lubrication::Lubrication;

/// Most position-correction sweeps per sub-step.
pub const MAX_SEPARATION_SWEEPS: usize = 200;

/// Skin of the contact candidate list, as a fraction of the smallest radius: pairs farther apart
/// than the contact gap plus this skin are not visited by the correction sweeps (a final check
/// catches any that a sweep pushed closer).
pub const CONTACT_SKIN: f64 = 0.25;

/// A contact that produced an impulse.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactEvent {
    /// Simulated time of the sub-step.
    pub time: f64,
    /// Index of the first disk.
    pub first: usize,
    /// Index of the second disk, or `None` for a wall contact.
    pub second: Option<usize>,
    /// Index of the wall for a wall contact.
    pub wall: Option<usize>,
    /// Friction regime.
    pub regime: Regime,
    /// Normal impulse.
    pub normal_impulse: f64,
}

/// Disks, walls and the laws that move them. `R` switches rotation, `K` contacts (collisions and
/// repulsion), `G` gravity with buoyancy; all are on by default.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = ""))]
pub struct Particles<R: Switch = On, K: Switch = On, G: Switch = On> {
    /// The disks.
    pub disks: Vec<Disk>,
    /// Straight walls the disks collide with.
    pub walls: Vec<Wall>,
    /// Restitution and friction.
    pub law: ContactLaw,
    /// Short-range repulsion between disks and from walls, if any.
    pub repulsion: Option<Repulsion>,
    /// Lubrication correction for gaps below the fluid solver's resolution, if any (a resolved
    /// coupling; applied with contacts on).
    #[cfg_attr(feature = "serde", serde(default))]
    pub lubrication: Option<Lubrication>,
    /// Gravitational acceleration.
    pub gravity: [f64; 2],
    /// Density of the surrounding fluid (for buoyancy).
    pub fluid_density: f64,
    /// Particle sub-steps per call of [`Particles::step`].
    pub substeps: u32,
    /// Gap below which an approaching pair is resolved as a contact.
    pub contact_gap: f64,
    /// Smallest gap the position corrections keep between disks and from walls (0: touching is
    /// allowed). A resolved coupling wants a fluid cell between any two surfaces.
    pub min_gap: f64,
    /// Virtual-mass coefficient C (0: off) for light disks.
    pub virtual_mass: f64,
    /// Added-mass coefficient C_m moved to the left-hand side, (m + C_m m_f) dv/dt = F, for force
    /// models whose F leaves out the added-mass reaction (the explicit model); 0 for the resolved
    /// coupling, whose momentum exchange contains it.
    pub added_mass: f64,
    time: f64,
    previous_acceleration: Vec<[f64; 3]>,
    events: Vec<ContactEvent>,
    #[cfg_attr(feature = "serde", serde(skip))]
    contact_seconds: f64,
    _effects: PhantomData<(R, K, G)>,
}

impl<R: Switch, K: Switch, G: Switch> Particles<R, K, G> {
    /// Disks in a domain bounded by `walls`, no gravity, default contact law, no repulsion.
    pub fn new(disks: Vec<Disk>, walls: Vec<Wall>) -> Self {
        Self {
            disks,
            walls,
            law: ContactLaw::default(),
            repulsion: None,
            lubrication: None,
            gravity: [0.0; 2],
            fluid_density: 0.0,
            substeps: 1,
            contact_gap: 0.0,
            min_gap: 0.0,
            virtual_mass: 0.0,
            added_mass: 0.0,
            time: 0.0,
            previous_acceleration: Vec::new(),
            events: Vec::new(),
            contact_seconds: 0.0,
            _effects: PhantomData,
        }
    }

    /// Simulated time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Wall-clock seconds spent resolving contacts so far (0 with contacts off).
    pub fn contact_seconds(&self) -> f64 {
        self.contact_seconds
    }

    /// The contacts since the last call (and clears them).
    pub fn take_events(&mut self) -> Vec<ContactEvent> {
        std::mem::take(&mut self.events)
    }

    /// Gravity with buoyancy on `disk`: (m - m_f) g, m_f = rho_f pi r^2.
    pub fn buoyant_weight(&self, disk: &Disk) -> [f64; 2] {
        let excess = disk.mass() - self.fluid_density * disk.area();
        [excess * self.gravity[0], excess * self.gravity[1]]
    }

    /// Advances by `dt` under the hydrodynamic `forces` and `torques` (one per disk, held over the
    /// sub-steps).
    pub fn step(&mut self, dt: f64, forces: &[[f64; 2]], torques: &[f64]) {
        assert_eq!(forces.len(), self.disks.len(), "one force per disk");
        assert_eq!(torques.len(), self.disks.len(), "one torque per disk");
        let sub = dt / f64::from(self.substeps.max(1));
        let mut total: Vec<[f64; 2]> = vec![[0.0; 2]; self.disks.len()];
        for _ in 0..self.substeps.max(1) {
            for (i, d) in self.disks.iter().enumerate() {
                total[i] = forces[i];
                if G::ON {
                    let w = self.buoyant_weight(d);
                    total[i] = [total[i][0] + w[0], total[i][1] + w[1]];
                }
            }
            if K::ON {
                self.add_repulsion(&mut total);
            }
            self.previous_acceleration
                .resize(self.disks.len(), [0.0; 3]);
            let (c, c_m) = (self.virtual_mass, self.added_mass);
            let mut masses = vec![0.0; self.disks.len()];
            for (i, d) in self.disks.iter_mut().enumerate() {
                let displaced = self.fluid_density * d.area();
                let fluid_mass = c * displaced;
                let m = d.mass() + fluid_mass + c_m * displaced;
                masses[i] = m;
                let a_prev = self.previous_acceleration[i];
                let a = [
                    (total[i][0] + fluid_mass * a_prev[0]) / m,
                    (total[i][1] + fluid_mass * a_prev[1]) / m,
                ];
                d.velocity[0] += sub * a[0];
                d.velocity[1] += sub * a[1];
                let mut alpha = 0.0;
                if R::ON {
                    let fluid_inertia = 0.5 * fluid_mass * d.radius * d.radius;
                    alpha =
                        (torques[i] + fluid_inertia * a_prev[2]) / (d.inertia() + fluid_inertia);
                    d.omega += sub * alpha;
                    d.angle += sub * d.omega;
                }
                self.previous_acceleration[i] = [a[0], a[1], alpha];
            }
            // The squeeze resistance is stiff (unbounded as a gap closes): implicit, on the
            // velocities of the kick, before the drift.
            if K::ON
                && let Some(lub) = self.lubrication
            {
                lub.damp(&mut self.disks, &masses, &self.walls, sub);
            }
            for d in &mut self.disks {
                d.center[0] += sub * d.velocity[0];
                d.center[1] += sub * d.velocity[1];
            }
            self.time += sub;
            if K::ON {
                let start = std::time::Instant::now();
                self.resolve_contacts();
                self.contact_seconds += start.elapsed().as_secs_f64();
            }
        }
    }

    fn add_repulsion(&self, total: &mut [[f64; 2]]) {
        let Some(rep) = self.repulsion else {
            return;
        };
        for (i, j) in near_pairs(&self.disks, rep.range) {
            let (a, b) = (&self.disks[i], &self.disks[j]);
            let d = [b.center[0] - a.center[0], b.center[1] - a.center[1]];
            let dist = (d[0] * d[0] + d[1] * d[1]).sqrt().max(f64::MIN_POSITIVE);
            let f = rep.magnitude(dist - a.radius - b.radius);
            for k in 0..2 {
                total[i][k] -= f * d[k] / dist;
                total[j][k] += f * d[k] / dist;
            }
        }
        for (i, d) in self.disks.iter().enumerate() {
            for w in &self.walls {
                let f = rep.magnitude(w.distance(d.center) - d.radius);
                total[i][0] += f * w.normal[0];
                total[i][1] += f * w.normal[1];
            }
        }
    }

    /// Impulses for approaching contacts, then position corrections so that nothing overlaps.
    ///
    /// One broad-phase pass with a skin gives the candidate pairs and disk-wall contacts; impulses
    /// and the correction sweeps visit only those, so the phase stays O(N). A final broad-phase
    /// pass checks that no pair outside the candidates overlaps (a disk pushed further than the
    /// skin), and refreshes the candidates if one does.
    fn resolve_contacts(&mut self) {
        let smallest = self
            .disks
            .iter()
            .map(|d| d.radius)
            .fold(f64::INFINITY, f64::min);
        let skin = CONTACT_SKIN * smallest.min(1e300);
        let min_gap = self.min_gap.max(0.0);
        let margin = self.contact_gap.max(min_gap) + skin;
        let mut pairs = near_pairs(&self.disks, margin);
        let mut wall_contacts = self.wall_candidates(margin);
        for &(i, j) in &pairs {
            let (head, tail) = self.disks.split_at_mut(j);
            let out = collide_pair(
                &mut head[i],
                &mut tail[0],
                self.law,
                self.contact_gap,
                R::ON,
            );
            self.record(out, i, Some(j), None);
        }
        for &(i, k) in &wall_contacts {
            let out = collide_wall(
                &mut self.disks[i],
                &self.walls[k],
                self.law,
                self.contact_gap,
                R::ON,
            );
            self.record(out, i, None, Some(k));
        }
        // Sweeps settle chains of overlaps (each sweep fixes every pair it sees; pushing one pair
        // apart can make a neighbour overlap, so repeat until none is left, within a bound).
        let mut sweeps = 0;
        while sweeps < MAX_SEPARATION_SWEEPS {
            let mut moved = false;
            for &(i, j) in &pairs {
                let (head, tail) = self.disks.split_at_mut(j);
                moved |= separate_pair(&mut head[i], &mut tail[0], min_gap);
            }
            for &(i, k) in &wall_contacts {
                moved |= separate_wall(&mut self.disks[i], &self.walls[k], min_gap);
            }
            sweeps += 1;
            if moved {
                continue;
            }
            let overlapping = near_pairs(&self.disks, min_gap);
            let missed = overlapping.iter().any(|p| pairs.binary_search(p).is_err());
            let wall_missed = self
                .wall_candidates(min_gap)
                .iter()
                .any(|c| !wall_contacts.contains(c));
            if !missed && !wall_missed {
                break;
            }
            pairs = near_pairs(&self.disks, margin);
            wall_contacts = self.wall_candidates(margin);
        }
    }

    /// Keeps a contact that produced an impulse as an event.
    fn record(&mut self, out: Impulse, first: usize, second: Option<usize>, wall: Option<usize>) {
        if out.regime != Regime::None {
            self.events.push(ContactEvent {
                time: self.time,
                first,
                second,
                wall,
                regime: out.regime,
                normal_impulse: out.normal,
            });
        }
    }

    /// (disk, wall) pairs whose gap is below `margin`.
    fn wall_candidates(&self, margin: f64) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (i, d) in self.disks.iter().enumerate() {
            for (k, w) in self.walls.iter().enumerate() {
                if w.distance(d.center) - d.radius < margin {
                    out.push((i, k));
                }
            }
        }
        out
    }
}
