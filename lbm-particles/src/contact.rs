//! Impulse-based collisions of disks with each other and with straight walls, with rotation.
//!
//! At contact the normal n points from the first body to the second; the contact point's relative
//! velocity g = (v_2 + omega_2 x r_2) - (v_1 + omega_1 x r_1) splits into g_n = g . n and
//! g_t = g . t (t = n rotated by +90 degrees). For approaching bodies (g_n < 0) the impulse
//! J = J_n n + J_t t on body 2 (and -J on body 1) gives m (v' - v) = J and I (omega' - omega) =
//! r x J:
//! - normal, restitution e: J_n = -(1 + e) g_n / (1/m_1 + 1/m_2);
//! - tangential, Coulomb friction mu: the sticking impulse J_stick = -g_t / K_t,
//!   K_t = 1/m_1 + 1/m_2 + r_1^2 / I_1 + r_2^2 / I_2, which stops the slip, is used when
//!   |J_stick| <= mu J_n; otherwise the contact slides and J_t = -mu J_n sign(g_t).
//!
//! For disks the normal impulse passes through both centres, so the two parts decouple: each one
//! removes kinetic energy (e <= 1, |J_t| <= |J_stick|) and the pair's momentum is conserved
//! (Brach 1991; Crowe et al. 2011, ch. 5). A wall is a body of infinite mass and inertia.

use crate::disk::{Disk, cross, spin};

/// Restitution and friction of contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactLaw {
    /// Normal coefficient of restitution e in [0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient mu >= 0.
    pub friction: f64,
}

impl Default for ContactLaw {
    /// e = 0.9, mu = 0.3: the DKT contact of OpenLB's dkt2d example (refdata/particle_benchmarks.csv,
    /// kinetic friction).
    fn default() -> Self {
        Self {
            restitution: 0.9,
            friction: 0.3,
        }
    }
}

/// Whether the tangential impulse stuck or slid.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// The bodies were separating or not touching: no impulse.
    None,
    /// Friction stopped the tangential slip.
    Sticking,
    /// Friction was saturated at mu J_n.
    Sliding,
}

/// The impulse applied at one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impulse {
    /// Impulse on the second body (the first receives its opposite), global axes.
    pub impulse: [f64; 2],
    /// Normal part J_n >= 0.
    pub normal: f64,
    /// Tangential part J_t.
    pub tangential: f64,
    /// Friction regime.
    pub regime: Regime,
}

impl Impulse {
    const NONE: Impulse = Impulse {
        impulse: [0.0; 2],
        normal: 0.0,
        tangential: 0.0,
        regime: Regime::None,
    };
}

/// Inverse mass and inertia of a contact body and its lever arm to the contact point.
struct Body {
    inv_mass: f64,
    inv_inertia: f64,
    arm: [f64; 2],
    velocity: [f64; 2],
    omega: f64,
}

fn impulse_between(a: &Body, b: &Body, n: [f64; 2], law: ContactLaw) -> Impulse {
    let t = [-n[1], n[0]];
    let va = {
        let s = spin(a.omega, a.arm);
        [a.velocity[0] + s[0], a.velocity[1] + s[1]]
    };
    let vb = {
        let s = spin(b.omega, b.arm);
        [b.velocity[0] + s[0], b.velocity[1] + s[1]]
    };
    let g = [vb[0] - va[0], vb[1] - va[1]];
    let g_n = g[0] * n[0] + g[1] * n[1];
    if g_n >= 0.0 {
        return Impulse::NONE;
    }
    let g_t = g[0] * t[0] + g[1] * t[1];
    let k_n = a.inv_mass + b.inv_mass;
    let j_n = -(1.0 + law.restitution) * g_n / k_n;
    let arm_t = |arm: [f64; 2]| cross(arm, t);
    let k_t = a.inv_mass
        + b.inv_mass
        + arm_t(a.arm).powi(2) * a.inv_inertia
        + arm_t(b.arm).powi(2) * b.inv_inertia;
    let stick = -g_t / k_t;
    let (j_t, regime) = if stick.abs() <= law.friction * j_n {
        (stick, Regime::Sticking)
    } else {
        (-law.friction * j_n * g_t.signum(), Regime::Sliding)
    };
    Impulse {
        impulse: [j_n * n[0] + j_t * t[0], j_n * n[1] + j_t * t[1]],
        normal: j_n,
        tangential: j_t,
        regime,
    }
}

fn body(d: &Disk, arm: [f64; 2], rotation: bool) -> Body {
    Body {
        inv_mass: 1.0 / d.mass(),
        inv_inertia: if rotation { 1.0 / d.inertia() } else { 0.0 },
        arm,
        velocity: d.velocity,
        omega: d.omega,
    }
}

fn apply(d: &mut Disk, arm: [f64; 2], impulse: [f64; 2], rotation: bool) {
    let m = d.mass();
    d.velocity[0] += impulse[0] / m;
    d.velocity[1] += impulse[1] / m;
    if rotation {
        d.omega += cross(arm, impulse) / d.inertia();
    }
}

/// Resolves a contact between disks `a` and `b` if they touch within `gap_tolerance` and approach;
/// without `rotation` the disks' spin is neither used nor changed (infinite inertia).
pub fn collide_pair(
    a: &mut Disk,
    b: &mut Disk,
    law: ContactLaw,
    gap_tolerance: f64,
    rotation: bool,
) -> Impulse {
    let d = [b.center[0] - a.center[0], b.center[1] - a.center[1]];
    let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if dist - a.radius - b.radius > gap_tolerance || dist == 0.0 {
        return Impulse::NONE;
    }
    let n = [d[0] / dist, d[1] / dist];
    let arm_a = [a.radius * n[0], a.radius * n[1]];
    let arm_b = [-b.radius * n[0], -b.radius * n[1]];
    let out = impulse_between(&body(a, arm_a, rotation), &body(b, arm_b, rotation), n, law);
    if out.regime != Regime::None {
        apply(b, arm_b, out.impulse, rotation);
        apply(a, arm_a, [-out.impulse[0], -out.impulse[1]], rotation);
    }
    out
}

/// A straight resting wall: the points p with (p - point) . normal >= 0 are fluid.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// A point on the wall.
    pub point: [f64; 2],
    /// Unit normal pointing into the fluid.
    pub normal: [f64; 2],
}

impl Wall {
    /// Signed distance of `p` from the wall (positive on the fluid side).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.point[0]) * self.normal[0] + (p[1] - self.point[1]) * self.normal[1]
    }

    /// The four walls of the box [0, lx] x [0, ly].
    pub fn box_walls(lx: f64, ly: f64) -> [Wall; 4] {
        [
            Wall {
                point: [0.0, 0.0],
                normal: [1.0, 0.0],
            },
            Wall {
                point: [lx, 0.0],
                normal: [-1.0, 0.0],
            },
            Wall {
                point: [0.0, 0.0],
                normal: [0.0, 1.0],
            },
            Wall {
                point: [0.0, ly],
                normal: [0.0, -1.0],
            },
        ]
    }
}

/// Resolves a contact between `disk` and `wall` if the disk touches it within `gap_tolerance` and
/// moves towards it.
pub fn collide_wall(
    disk: &mut Disk,
    wall: &Wall,
    law: ContactLaw,
    gap_tolerance: f64,
    rotation: bool,
) -> Impulse {
    if wall.distance(disk.center) - disk.radius > gap_tolerance {
        return Impulse::NONE;
    }
    // Normal from the wall (body 1, immovable) to the disk (body 2).
    let n = wall.normal;
    let arm = [-disk.radius * n[0], -disk.radius * n[1]];
    let fixed = Body {
        inv_mass: 0.0,
        inv_inertia: 0.0,
        arm: [0.0; 2],
        velocity: [0.0; 2],
        omega: 0.0,
    };
    let out = impulse_between(&fixed, &body(disk, arm, rotation), n, law);
    if out.regime != Regime::None {
        apply(disk, arm, out.impulse, rotation);
    }
    out
}

/// Gap left by a position correction, relative to the sum of the radii: resolved pairs end a hair
/// apart, so that sweeps through a dense packing converge in a few passes instead of chasing
/// round-off overlaps (12 against 200+ sweeps on the benchmark packing).
pub const SEPARATION_SLACK: f64 = 1e-6;

/// Moves disks closer than `min_gap` apart along their line of centres, in inverse proportion to
/// their masses, so that they are `min_gap` plus SEPARATION_SLACK apart (momentum is untouched: a
/// position correction only).
pub fn separate_pair(a: &mut Disk, b: &mut Disk, min_gap: f64) -> bool {
    let d = [b.center[0] - a.center[0], b.center[1] - a.center[1]];
    let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let overlap = a.radius + b.radius + min_gap - dist;
    if overlap <= 0.0 {
        return false;
    }
    let n = if dist > 0.0 {
        [d[0] / dist, d[1] / dist]
    } else {
        [1.0, 0.0]
    };
    let (wa, wb) = (1.0 / a.mass(), 1.0 / b.mass());
    // A hair more than the overlap, so that the result is not within round-off of touching.
    let push = overlap * (1.0 + 1e-12) + SEPARATION_SLACK * (a.radius + b.radius);
    let (sa, sb) = (push * wa / (wa + wb), push * wb / (wa + wb));
    for k in 0..2 {
        a.center[k] -= sa * n[k];
        b.center[k] += sb * n[k];
    }
    true
}

/// Moves a disk closer than `min_gap` to `wall` back to `min_gap` plus SEPARATION_SLACK r.
pub fn separate_wall(disk: &mut Disk, wall: &Wall, min_gap: f64) -> bool {
    let overlap = disk.radius + min_gap - wall.distance(disk.center);
    if overlap <= 0.0 {
        return false;
    }
    let push = overlap * (1.0 + 1e-12) + SEPARATION_SLACK * disk.radius;
    disk.center[0] += push * wall.normal[0];
    disk.center[1] += push * wall.normal[1];
    true
}

/// Short-range repulsion (Glowinski et al. 2001, J. Comput. Phys. 169:363, eq. 2.8 style): a force of
/// magnitude stiffness ((range - gap) / range)^2 along the line of centres when the gap is below
/// `range`, zero beyond, so that approaching disks are slowed before they can overlap.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repulsion {
    /// Gap below which the force acts (about one lattice cell).
    pub range: f64,
    /// Force at zero gap.
    pub stiffness: f64,
}

impl Repulsion {
    /// Force magnitude at `gap` (>= 0 when repelling).
    pub fn magnitude(&self, gap: f64) -> f64 {
        if gap >= self.range {
            0.0
        } else {
            let s = ((self.range - gap) / self.range).min(2.0);
            self.stiffness * s * s
        }
    }
}
