//! Moments of the populations and the second-order polynomial equilibrium.
//!
//! The lane-generic helpers take the lattice velocity components as compile-time constants, so
//! products with 0 and +-1 are resolved when the kernel is monomorphised: no multiplication by a
//! zero velocity component survives in the generated code.

use crate::lane::Lane;
use crate::lattice::Lattice;
use crate::real::Real;
use num_traits::{One, Zero};

/// `c_i . u` for direction `i`, built from additions and negations only.
#[inline(always)]
pub fn c_dot<L: Lattice, V: Lane>(i: usize, u: &[V; 3], zero: V) -> V {
    let mut acc: Option<V> = None;
    for a in 0..L::D {
        match L::C[i][a] {
            1 => acc = Some(acc.map_or(u[a], |s| s + u[a])),
            -1 => acc = Some(acc.map_or(-u[a], |s| s - u[a])),
            _ => {}
        }
    }
    acc.unwrap_or(zero)
}

/// Density `sum_i f_i` and momentum `sum_i f_i c_i` of one cell (or one lane block).
#[inline(always)]
pub fn density_momentum<L: Lattice, V: Lane>(f: &L::Pops<V>) -> (V, [V; 3]) {
    let zero = V::splat(f[0].token(), V::Scalar::zero());
    let mut rho: Option<V> = None;
    let mut j: [Option<V>; 3] = [None; 3];
    L::for_each_direction(
        #[inline(always)]
        |i| {
            rho = Some(rho.map_or(f[i], |s| s + f[i]));
            for a in 0..L::D {
                match L::C[i][a] {
                    1 => j[a] = Some(j[a].map_or(f[i], |s| s + f[i])),
                    -1 => j[a] = Some(j[a].map_or(-f[i], |s| s - f[i])),
                    _ => {}
                }
            }
        },
    );
    (rho.unwrap_or(zero), j.map(|c| c.unwrap_or(zero)))
}

/// Density and fluid velocity of one cell (or lane block) before collision: u = sum f c / rho, or
/// (sum f c + F/2) / rho with a body force F (Guo et al. 2002); plus 3 u.F for the Guo source.
#[inline(always)]
pub fn collision_moments<L: Lattice, V: Lane>(
    f: &L::Pops<V>,
    force: Option<&[V; 3]>,
) -> (V, [V; 3], Option<V>) {
    let (rho, mut u) = density_momentum::<L, V>(f);
    let inv_rho = V::splat(rho.token(), V::Scalar::one()) / rho;
    match force {
        Some(force) => {
            let half = V::Scalar::c(0.5);
            for a in 0..L::D {
                u[a] = (u[a] + force[a] * half) * inv_rho;
            }
            let mut u_dot_f = u[0] * force[0];
            for a in 1..L::D {
                u_dot_f += u[a] * force[a];
            }
            (rho, u, Some(u_dot_f * V::Scalar::c(3.0)))
        }
        None => {
            for a in 0..L::D {
                u[a] *= inv_rho;
            }
            (rho, u, None)
        }
    }
}

/// Equilibrium population of direction `i`, given `rho`, `u` and `base = 1 - u.u / (2 cs^2)`:
/// `w_i rho (1 + c.u / cs^2 + (c.u)^2 / (2 cs^4) - u.u / (2 cs^2))` with cs^2 = 1/3.
#[inline(always)]
pub fn equilibrium_i<L: Lattice, V: Lane>(i: usize, rho: V, u: &[V; 3], base: V) -> V {
    let w = V::Scalar::c(L::W[i]);
    if i == 0 && L::C[0] == [0, 0, 0] {
        return rho * w * base;
    }
    let cu = c_dot::<L, V>(i, u, V::splat(base.token(), V::Scalar::zero()));
    let three = V::Scalar::c(3.0);
    let four_half = V::Scalar::c(4.5);
    rho * w * (base + cu * (cu * four_half + three))
}

/// `1 - u.u / (2 cs^2)`, the direction-independent part of the equilibrium.
#[inline(always)]
pub fn equilibrium_base<L: Lattice, V: Lane>(u: &[V; 3]) -> V {
    let mut usq = u[0] * u[0];
    for a in 1..L::D {
        usq += u[a] * u[a];
    }
    -(usq * V::Scalar::c(1.5)) + V::Scalar::one()
}

/// The second-order polynomial equilibrium of one cell.
pub fn equilibrium<L: Lattice, T: Real>(rho: T, u: [T; 3]) -> L::Pops<T> {
    let base = equilibrium_base::<L, T>(&u);
    L::pops_from_fn(|i| equilibrium_i::<L, T>(i, rho, &u, base))
}

/// Density of one cell.
pub fn density<L: Lattice, T: Real>(f: &L::Pops<T>) -> T {
    density_momentum::<L, T>(f).0
}

/// Velocity of one cell from pre-collision populations: `(sum f c + F/2) / rho` (Guo forcing;
/// pass zeros without a force).
pub fn velocity<L: Lattice, T: Real>(f: &L::Pops<T>, force: [T; 3]) -> [T; 3] {
    let (rho, j) = density_momentum::<L, T>(f);
    let half = T::c(0.5);
    [0, 1, 2].map(|a| (j[a] + force[a] * half) / rho)
}

/// Momentum flux tensor `Pi_ab = sum_i f_i c_ia c_ib` of one cell.
pub fn momentum_flux<L: Lattice, T: Real>(f: &L::Pops<T>) -> [[T; 3]; 3] {
    let mut pi = [[T::zero(); 3]; 3];
    for i in 0..L::Q {
        for a in 0..3 {
            for b in 0..3 {
                pi[a][b] += f[i] * T::c((L::C[i][a] * L::C[i][b]) as f64);
            }
        }
    }
    pi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::{D2Q9, D3Q19, D3Q27};

    fn check_equilibrium_moments<L: Lattice>() {
        let rho = 1.07;
        let u = [0.05, -0.03, if L::D == 3 { 0.02 } else { 0.0 }];
        let feq = equilibrium::<L, f64>(rho, u);
        let (r, j) = density_momentum::<L, f64>(&feq);
        assert!((r - rho).abs() < 1e-14);
        for a in 0..3 {
            assert!((j[a] - rho * u[a]).abs() < 1e-14);
        }
        // Pi^eq = rho cs2 I + rho u u (exact for the second-order equilibrium on these lattices).
        let pi = momentum_flux::<L, f64>(&feq);
        for a in 0..L::D {
            for b in 0..L::D {
                let want = rho * u[a] * u[b] + if a == b { rho / 3.0 } else { 0.0 };
                assert!((pi[a][b] - want).abs() < 1e-14, "{} Pi_{a}{b}", L::NAME);
            }
        }
    }

    #[test]
    fn equilibrium_reproduces_moments() {
        check_equilibrium_moments::<D2Q9>();
        check_equilibrium_moments::<D3Q19>();
        check_equilibrium_moments::<D3Q27>();
    }
}
