//! Obstacles inside the domain: halfway bounce-back on their links, and the force and torque the
//! fluid exerts on them by momentum exchange.
//!
//! A link joins a fluid node x_f to a solid node x_f + c_q. Before the pull, the solid node's
//! storage for direction opp(q) (which only x_f reads) receives the bounced population
//! f_opp(q)(x_f, t + 1) = f*_q(x_f) - 2 w_q rho0 (c_q . u_w) / cs^2 (Ladd 1994; rho0 = 1), so the
//! kernel applies the wall without knowing it exists. The same pass adds up the momentum exchanged:
//! - Ladd / Aidun: dF = (f*_q + f_opp(q)(t + 1)) c_q;
//! - Galilean invariant (Wen et al. 2014, J. Comput. Phys. 266:161): dF = f*_q (c_q - u_w) +
//!   f_opp(q)(t + 1) (c_q + u_w), which for a resting wall is the same.

use lbm_core::{CellFlags, Lattice, Populations, Real};

/// Which momentum-exchange formula adds up the force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MomentumExchange {
    /// Galilean-invariant form of Wen et al. (2014): the default.
    #[default]
    GalileanInvariant,
    /// The classic Ladd (1994) form.
    Ladd,
}

#[derive(Clone, Copy, Debug)]
struct Link {
    /// Index of f*_q at the fluid node.
    from: usize,
    /// Index of the solid node's slot opp(q) that the fluid node pulls.
    ghost: usize,
    /// Direction from the fluid node into the solid.
    q: u8,
    /// Halfway point of the link, lattice coordinates.
    midpoint: [f64; 3],
}

/// The links of the solid cells of a flag field, with the force and torque last exchanged.
#[derive(Clone, Debug)]
pub struct Obstacle<T> {
    links: Vec<Link>,
    wall_velocity: [T; 3],
    exchange: MomentumExchange,
    reference: [f64; 3],
    force: [f64; 3],
    torque: [f64; 3],
}

impl<T: Real> Obstacle<T> {
    /// The resting obstacle made of every interior cell flagged `solid`, with links to fluid
    /// (flag `FLUID`) cells. Links to the domain sides are the sides' business. Torques are taken
    /// about `reference` (lattice coordinates).
    pub fn from_flags<L: Lattice>(
        flags: &CellFlags,
        populations: &Populations<L, T>,
        solid: u8,
        reference: [f64; 3],
    ) -> Self {
        Self::from_flags_periodic(flags, populations, solid, reference, [false; 3])
    }

    /// Like [`Self::from_flags`], for an obstacle that may touch sides that are periodic along the
    /// axes where `periodic` is true: a link across such a side writes its bounced population into
    /// the halo copy the fluid node pulls (sides are filled first, obstacles after).
    pub fn from_flags_periodic<L: Lattice>(
        flags: &CellFlags,
        populations: &Populations<L, T>,
        solid: u8,
        reference: [f64; 3],
        periodic: [bool; 3],
    ) -> Self {
        let g = *flags.grid();
        let n = [g.nx() as i64, g.ny() as i64, g.nz() as i64];
        let mut links = Vec::new();
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    if !flags.is_fluid(x, y, z) {
                        continue;
                    }
                    for q in 1..L::Q {
                        let c = L::C[q];
                        let s = [
                            x as i64 + c[0] as i64,
                            y as i64 + c[1] as i64,
                            z as i64 + c[2] as i64,
                        ];
                        let outside = |a: usize| s[a] < 0 || s[a] >= n[a];
                        if (0..L::D).any(|a| outside(a) && !periodic[a]) {
                            continue;
                        }
                        let wrapped = [0, 1, 2].map(|a| s[a].rem_euclid(n[a]) as usize);
                        if flags.get(wrapped[0], wrapped[1], wrapped[2]) != solid {
                            continue;
                        }
                        // Halo coordinates of the (unwrapped) solid neighbour: what the fluid pulls.
                        let g2 = populations.grid();
                        let ht = [0, 1, 2].map(|a| (s[a] + 1) as usize);
                        let zt = if L::D == 3 { ht[2] } else { 0 };
                        links.push(Link {
                            from: populations.index(q, x + 1, g2.line(y, z)),
                            ghost: populations.index(
                                L::OPPOSITE[q],
                                ht[0],
                                g2.line_total(ht[1], zt),
                            ),
                            q: q as u8,
                            midpoint: [
                                x as f64 + 0.5 + 0.5 * c[0] as f64,
                                y as f64 + 0.5 + 0.5 * c[1] as f64,
                                z as f64 + 0.5 + 0.5 * c[2] as f64,
                            ],
                        });
                    }
                }
            }
        }
        Self {
            links,
            wall_velocity: [T::zero(); 3],
            exchange: MomentumExchange::default(),
            reference,
            force: [0.0; 3],
            torque: [0.0; 3],
        }
    }

    /// Selects the momentum-exchange formula.
    pub fn with_exchange(mut self, exchange: MomentumExchange) -> Self {
        self.exchange = exchange;
        self
    }

    /// Moves the whole obstacle with `velocity` (a translating wall).
    pub fn with_velocity(mut self, velocity: [T; 3]) -> Self {
        self.wall_velocity = velocity;
        self
    }

    /// Number of fluid-solid links.
    pub fn link_count(&self) -> usize {
        self.links.len()
    }

    /// Force the fluid exerted on the obstacle during the last streaming (lattice units).
    pub fn force(&self) -> [f64; 3] {
        self.force
    }

    /// Torque about the reference point during the last streaming.
    pub fn torque(&self) -> [f64; 3] {
        self.torque
    }

    /// Writes the bounced populations into the solid nodes and records force and torque.
    pub fn fill<L: Lattice>(&mut self, f: &mut Populations<L, T>) {
        let u_w: [f64; 3] = self.wall_velocity.map(|v| v.f64());
        let mut force = [0.0; 3];
        let mut torque = [0.0; 3];
        let data = f.data_mut();
        for link in &self.links {
            let q = link.q as usize;
            let c = L::C[q].map(|v| v as f64);
            let cu: f64 = (0..3).map(|a| c[a] * u_w[a]).sum();
            let outgoing = data[link.from].f64();
            let bounced = outgoing - 2.0 * L::W[q] * cu / L::CS2;
            data[link.ghost] = T::c(bounced);
            let df: [f64; 3] = match self.exchange {
                MomentumExchange::Ladd => c.map(|ca| (outgoing + bounced) * ca),
                MomentumExchange::GalileanInvariant => {
                    [0, 1, 2].map(|a| outgoing * (c[a] - u_w[a]) + bounced * (c[a] + u_w[a]))
                }
            };
            let r = [0, 1, 2].map(|a| link.midpoint[a] - self.reference[a]);
            for a in 0..3 {
                force[a] += df[a];
            }
            torque[0] += r[1] * df[2] - r[2] * df[1];
            torque[1] += r[2] * df[0] - r[0] * df[2];
            torque[2] += r[0] * df[1] - r[1] * df[0];
        }
        self.force = force;
        self.torque = torque;
    }
}
