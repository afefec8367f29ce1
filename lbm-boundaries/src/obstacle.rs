//! Obstacles inside the domain: halfway bounce-back on their links, and the force and torque the
//! fluid exerts on them by momentum exchange.
//!
//! A link joins a fluid node x_f to a solid node x_f + c_q. Before the pull, the solid node's
//! storage for direction opp(q) (which only x_f reads) receives the bounced population
//! f_opp(q)(x_f, t + 1) = f*_q(x_f) - 2 w_q rho0 (c_q . u_w) / cs^2 (Ladd 1994; rho0 = 1), so the
//! kernel applies the wall without knowing it exists. With the wall's position along each link known
//! (q = fraction of the link in the fluid), the linear interpolated bounce-back of Bouzidi,
//! Firdaouss & Lallemand (2001, Phys. Fluids 13:3452) replaces the halfway rule:
//! f_opp = 2q f*_q(x_f) + (1 - 2q) f*_q(x_f - c_q) for q < 1/2, and
//! f_opp = f*_q(x_f) / (2q) + (2q - 1) / (2q) f*_opp(x_f) for q >= 1/2
//! (halfway where the node behind is not fluid). Their quadratic rule (same paper) takes one node
//! more along the link:
//! f_opp = q (1 + 2q) f*_q(x_f) + (1 - 4q^2) f*_q(x_f - c_q) - q (1 - 2q) f*_q(x_f - 2 c_q)
//! for q < 1/2, and
//! f_opp = f*_q(x_f) / (q (2q + 1)) + (2q - 1) / q f*_opp(x_f) - (2q - 1) / (2q + 1) f*_opp(x_f - c_q)
//! for q >= 1/2 (linear where the second node behind is not fluid). The same pass adds up the
//! momentum exchanged:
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

/// How the bounced population is formed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WallRule {
    /// Halfway bounce-back: the wall halfway along every link (staircase geometry).
    #[default]
    Halfway,
    /// Bouzidi-Firdaouss-Lallemand linear interpolation at the true wall position.
    Interpolated,
    /// Bouzidi-Firdaouss-Lallemand quadratic interpolation (three nodes along each link).
    Quadratic,
}

/// A population of a cell as [`Populations::index`] takes it: direction, halo x, line. Kept
/// logical, not as a storage index, since in-place streaming moves values between steps.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Site {
    i: usize,
    xt: usize,
    r: usize,
}

impl Site {
    #[inline]
    fn index<L: Lattice, T: Real>(self, f: &Populations<L, T>) -> usize {
        f.index(self.i, self.xt, self.r)
    }
}

/// Weights of a halfway link: the population bounced as it left, the full moving-wall term.
const HALFWAY: [f64; 4] = [1.0, 0.0, 0.0, 1.0];

#[derive(Clone, Copy, Debug)]
struct Link {
    /// f*_q at the fluid node.
    from: Site,
    /// Second and third populations of the interpolation (equal to `from` where unused).
    others: [Site; 2],
    /// Weights of `from` and `others`, and the factor of the moving-wall term.
    weights: [f64; 4],
    /// The solid node's slot opp(q) that the fluid node pulls.
    ghost: Site,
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
    /// Axes along which the domain wraps: the interpolation reads nodes across them.
    periodic: [bool; 3],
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
                        let from = Site {
                            i: q,
                            xt: x + 1,
                            r: g2.line(y, z),
                        };
                        links.push(Link {
                            from,
                            others: [from; 2],
                            weights: HALFWAY,
                            ghost: Site {
                                i: L::OPPOSITE[q],
                                xt: ht[0],
                                r: g2.line_total(ht[1], zt),
                            },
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
            periodic,
            force: [0.0; 3],
            torque: [0.0; 3],
        }
    }

    /// Uses the linear interpolated (Bouzidi) rule on every link whose wall position `shape`
    /// gives; the node behind the fluid node must be fluid for q < 1/2, otherwise the link stays
    /// halfway.
    pub fn interpolated<L: Lattice>(
        self,
        shape: &crate::Solid,
        flags: &CellFlags,
        populations: &Populations<L, T>,
    ) -> Self {
        self.with_wall_rule(WallRule::Interpolated, shape, flags, populations)
    }

    /// Places the wall on every link by `rule` where `shape` gives its position: halfway, or
    /// Bouzidi's linear or quadratic interpolation, each falling back to the next simpler rule
    /// on a link whose nodes behind the fluid node are not fluid.
    pub fn with_wall_rule<L: Lattice>(
        mut self,
        rule: WallRule,
        shape: &crate::Solid,
        flags: &CellFlags,
        populations: &Populations<L, T>,
    ) -> Self {
        if rule == WallRule::Halfway {
            return self;
        }
        let g = *populations.grid();
        let n = [g.nx() as i64, g.ny() as i64, g.nz() as i64];
        let periodic = self.periodic;
        for link in &mut self.links {
            let q = link.q as usize;
            let c = L::C[q].map(|v| v as f64);
            // Fluid node centre from the link midpoint.
            let p = [0, 1, 2].map(|a| link.midpoint[a] - 0.5 * c[a]);
            let Some(delta) = shape.wall_fraction(p, c) else {
                continue;
            };
            let delta = delta.clamp(1e-6, 1.0);
            // The fluid node `k` links behind this one, if it is fluid.
            let behind = |k: i64| -> Option<Site> {
                let cell = [0, 1, 2].map(|a| {
                    let c = (p[a] - 0.5).round() as i64 - k * L::C[q][a] as i64;
                    if periodic[a] { c.rem_euclid(n[a]) } else { c }
                });
                let inside = (0..L::D).all(|a| cell[a] >= 0 && cell[a] < n[a]);
                let z = if L::D == 3 { cell[2] as usize } else { 0 };
                (inside && flags.is_fluid(cell[0] as usize, cell[1] as usize, z)).then(|| Site {
                    i: q,
                    xt: cell[0] as usize + 1,
                    r: g.line(cell[1] as usize, z),
                })
            };
            let opposite = |s: Site| Site {
                i: L::OPPOSITE[q],
                ..s
            };
            let (one, two) = (behind(1), behind(2));
            let (d, from) = (delta, link.from);
            match (rule, one, two) {
                (WallRule::Quadratic, Some(one), Some(two)) if d < 0.5 => {
                    link.others = [one, two];
                    link.weights = [
                        d * (1.0 + 2.0 * d),
                        1.0 - 4.0 * d * d,
                        -d * (1.0 - 2.0 * d),
                        1.0,
                    ];
                }
                (WallRule::Quadratic, Some(one), _) if d >= 0.5 => {
                    let w = 1.0 / (d * (2.0 * d + 1.0));
                    link.others = [opposite(from), opposite(one)];
                    link.weights = [
                        w,
                        (2.0 * d - 1.0) / d,
                        -(2.0 * d - 1.0) / (2.0 * d + 1.0),
                        w,
                    ];
                }
                (_, Some(one), _) if d < 0.5 => {
                    link.others = [one, from];
                    link.weights = [2.0 * d, 1.0 - 2.0 * d, 0.0, 1.0];
                }
                _ if d >= 0.5 => {
                    let w = 1.0 / (2.0 * d);
                    link.others = [opposite(from), from];
                    link.weights = [w, (2.0 * d - 1.0) / (2.0 * d), 0.0, w];
                }
                _ => {}
            }
        }
        self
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

    /// Number of links using interpolated bounce-back.
    pub fn interpolated_link_count(&self) -> usize {
        self.links.iter().filter(|l| l.weights != HALFWAY).count()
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
        for link in &self.links {
            let q = link.q as usize;
            let c = L::C[q].map(|v| v as f64);
            let cu: f64 = (0..3).map(|a| c[a] * u_w[a]).sum();
            let (from, second, third, ghost) = (
                link.from.index(f),
                link.others[0].index(f),
                link.others[1].index(f),
                link.ghost.index(f),
            );
            let data = f.data_mut();
            let outgoing = data[from].f64();
            let [w_from, w_second, w_third, w_wall] = link.weights;
            let bounced =
                w_from * outgoing + w_second * data[second].f64() + w_third * data[third].f64()
                    - w_wall * 2.0 * L::W[q] * cu / L::CS2;
            data[ghost] = T::c(bounced);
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
