//! KBC entropic multi-relaxation (Karlin, Boesch & Chikatamarla 2014, Phys. Rev. E 90:031302(R)).
//!
//! The non-equilibrium part f - f^eq splits into its shear part Delta s (the deviatoric stress
//! moments N = Pi_xx - Pi_yy and Pi_xy, which set the viscosity) and the rest Delta h (higher
//! moments). The collision f <- f - beta (2 Delta s + gamma Delta h), beta = 1 / (2 tau), relaxes
//! the shear part at the BGK rate and picks gamma in closed form so that the post-collision entropy
//! is maximal to second order:
//! gamma = 1 / beta - (2 - 1 / beta) <Delta s | Delta h> / <Delta h | Delta h>,
//! with the entropic scalar product <X | Y> = sum_i X_i Y_i / f^eq_i. gamma = 2 is BGK; in a
//! resolved flow it stays near 2, in an under-resolved one it damps the higher moments. There is
//! no iterative solve, so every lane of a SIMD block runs the same arithmetic.
//!
//! The shear basis is the one of the paper's D2Q9 "natural moments": Delta s_i = (c_ix^2 - c_iy^2)
//! N / 4 + c_ix c_iy Pi_xy / 4, which carries N and Pi_xy and no other moment up to fourth order.

use core::marker::PhantomData;

use lbm_core::forcing::guo_source;
use lbm_core::moments::{c_dot, density_momentum};
use lbm_core::{Collision, Lane, Lattice, LbmError, Real};

use crate::operator::EntropicError;

/// KBC collision on D2Q9 with the polynomial equilibrium and Guo forcing (shear and conserved
/// parts at the BGK rate 1 / tau, the higher moments at the entropic rate gamma beta).
#[derive(Clone, Copy, Debug)]
pub struct Kbc<T: Real> {
    tau: T,
    beta: T,
    /// 1 - 2 beta, the factor of <Delta s|Delta h> / <Delta h|Delta h> in gamma beta (kept
    /// here: no division per cell).
    ratio_rate: T,
    _t: PhantomData<T>,
}

impl<T: Real> Kbc<T> {
    /// KBC with relaxation time `tau` (> 1/2) on lattice `L` (D2Q9 only: its shear basis).
    pub fn new<L: Lattice>(tau: f64) -> Result<Self, EntropicError> {
        if tau <= 0.5 || !tau.is_finite() {
            return Err(LbmError::RelaxationTime { tau }.into());
        }
        if L::D != 2 || L::Q != 9 {
            return Err(EntropicError::KbcLattice { lattice: L::NAME });
        }
        Ok(Self {
            tau: T::c(tau),
            beta: T::c(0.5 / tau),
            ratio_rate: T::c(1.0 - 1.0 / tau),
            _t: PhantomData,
        })
    }

    /// beta = 1 / (2 tau).
    pub fn beta(&self) -> f64 {
        self.beta.f64()
    }
}

/// The D2Q9 shear basis of direction `i`: (c_x^2 - c_y^2) / 4 and c_x c_y / 4.
#[inline(always)]
fn shear_basis<L: Lattice>(i: usize) -> (f64, f64) {
    let [cx, cy, _] = L::C[i];
    let (cx, cy) = (cx as f64, cy as f64);
    ((cx * cx - cy * cy) * 0.25, cx * cy * 0.25)
}

/// The shear part Delta s_i from N / 4 and Pi_xy / 4. The basis coefficients are 0 or +-1/4,
/// so every direction takes one of the two quarters or its negative (no multiplication left,
/// and no product with a zero coefficient: x * 0 does not fold away in IEEE arithmetic).
#[inline(always)]
fn shear<L: Lattice, V: Lane>(i: usize, normal_quarter: V, off_diagonal_quarter: V, zero: V) -> V {
    let (a, b) = shear_basis::<L>(i);
    let signed = |coefficient: f64, quarter: V| {
        if coefficient > 0.0 { quarter } else { -quarter }
    };
    match (a != 0.0, b != 0.0) {
        (true, false) => signed(a, normal_quarter),
        (false, true) => signed(b, off_diagonal_quarter),
        (true, true) => signed(a, normal_quarter) + signed(b, off_diagonal_quarter),
        (false, false) => zero,
    }
}

/// Adds direction `i`'s `x` to the sums along the two shear basis vectors with the sign of
/// the basis coefficient (each is 0 or +-1/4 times a whole number: no multiplication).
#[inline(always)]
fn project_on_shear<L: Lattice, V: Lane>(i: usize, x: V, normal: &mut V, off_diagonal: &mut V) {
    let (a, b) = shear_basis::<L>(i);
    if a > 0.0 {
        *normal += x;
    } else if a < 0.0 {
        *normal -= x;
    }
    if b > 0.0 {
        *off_diagonal += x;
    } else if b < 0.0 {
        *off_diagonal -= x;
    }
}

/// The conserved (momentum) part of the non-equilibrium, 3 w_i c_i . j_neq (zero without force).
#[inline(always)]
fn conserved<L: Lattice, V: Lane>(i: usize, momentum_neq: Option<&[V; 3]>, zero: V) -> V {
    match momentum_neq {
        Some(j) => c_dot::<L, V>(i, j, zero) * V::Scalar::c(3.0 * L::W[i]),
        None => zero,
    }
}

impl<L: Lattice, T: Real> Collision<L, T> for Kbc<T> {
    fn name(&self) -> &'static str {
        "kbc"
    }

    fn relaxation_time(&self) -> T {
        self.tau
    }

    #[inline(always)]
    fn collide<V: Lane<Scalar = T>>(&self, f: &mut L::Pops<V>, force: Option<&[V; 3]>) {
        let (rho, mut j) = density_momentum::<L, V>(f);
        let token = rho.token();
        let splat = |x: f64| V::splat(token, T::c(x));
        let zero = splat(0.0);
        // Guo's velocity holds half the force: j + F/2.
        if let Some(force) = force {
            for a in 0..L::D {
                j[a] = force[a].mul_add(splat(0.5), j[a]);
            }
        }
        let inv_rho = splat(1.0) / rho;
        // The polynomial equilibrium as f^eq_i = (w_i / rho) G_i with
        // G_i = rho^2 - 3/2 j.j + c_i.j (3 rho + 9/2 c_i.j): polynomial in rho and j, so the
        // entropic weights 1 / f^eq_i (up to the common factor rho) need not wait for 1 / rho.
        let mut base = rho * rho;
        for ja in j.iter().take(L::D) {
            base = (*ja * T::c(-1.5)).mul_add(*ja, base);
        }
        let (three_rho, four_half) = (rho * T::c(3.0), splat(4.5));
        let g = L::pops_from_fn(
            #[inline(always)]
            |i| {
                if L::C[i] == [0, 0, 0] {
                    base
                } else {
                    let cj = c_dot::<L, V>(i, &j, zero);
                    cj.mul_add(cj.mul_add(four_half, three_rho), base)
                }
            },
        );
        // f^eq_i itself is only ever subtracted: f_i - f^eq_i in one fused step.
        let w_over_rho = L::pops_from_fn(
            #[inline(always)]
            |i| inv_rho * T::c(L::W[i]),
        );
        let forcing = force.map(|force| {
            let mut u = [zero; 3];
            for a in 0..L::D {
                u[a] = j[a] * inv_rho;
            }
            let mut u_dot_f = u[0] * force[0];
            for a in 1..L::D {
                u_dot_f += u[a] * force[a];
            }
            (force, u, u_dot_f * T::c(3.0))
        });
        // Non-equilibrium part and its deviatoric stress.
        let mut neq = g;
        let (mut normal, mut off_diagonal) = (zero, zero);
        L::for_each_direction(
            #[inline(always)]
            |i| {
                let d = (-g[i]).mul_add(w_over_rho[i], f[i]);
                neq[i] = d;
                project_on_shear::<L, V>(i, d, &mut normal, &mut off_diagonal);
            },
        );
        // With a body force f - f^eq carries the momentum -F/2 (u holds half the force); that
        // conserved part relaxes at the BGK rate as well, so Guo's source keeps its BGK form.
        let momentum_neq = force.map(|_| {
            let mut j = [zero; 3];
            L::for_each_direction(
                #[inline(always)]
                |i| {
                    for (a, ja) in j.iter_mut().enumerate().take(L::D) {
                        let c = L::C[i][a];
                        if c != 0 {
                            *ja += neq[i] * T::c(c as f64);
                        }
                    }
                },
            );
            j
        });
        let conserved_i = |i: usize| conserved::<L, V>(i, momentum_neq.as_ref(), zero);
        let (normal_quarter, off_diagonal_quarter) =
            (normal * T::c(0.25), off_diagonal * T::c(0.25));
        let shear_i = |i: usize| shear::<L, V>(i, normal_quarter, off_diagonal_quarter, zero);
        // Entropic scalar products <Delta s | Delta h> and <Delta h | Delta h>, both with the
        // weights 1 / f^eq_i (f^eq floored at a tiny positive value: a lattice far beyond its
        // Mach range can make the polynomial f^eq negative).
        let tiny = T::c(1e-30);
        let floor = zero + tiny;
        // rho / f^eq_i = (1 / w_i) / G_i: nine independent divisions. (Products of the other
        // directions' G_j give the same ratio without them, and measured no faster.)
        let weights = L::pops_from_fn(
            #[inline(always)]
            |i| splat(1.0 / L::W[i]) / g[i].max(floor),
        );
        // Delta h_i, kept in place of the non-equilibrium part. <Delta s | Delta h> is summed
        // per shear component, each direction's Delta s being +-N/4 or +-Pi_xy/4.
        let mut higher = neq;
        let (mut along_normal, mut along_off_diagonal, mut hh) = (zero, zero, [zero; 3]);
        L::for_each_direction(
            #[inline(always)]
            |i| {
                let h = neq[i] - shear_i(i) - conserved_i(i);
                higher[i] = h;
                let hw = h * weights[i];
                project_on_shear::<L, V>(i, hw, &mut along_normal, &mut along_off_diagonal);
                hh[i % 3] = h.mul_add(hw, hh[i % 3]);
            },
        );
        let sh = normal_quarter.mul_add(along_normal, off_diagonal_quarter * along_off_diagonal);
        let hh = hh[0] + hh[1] + hh[2];
        // gamma beta = 1 - (2 beta - 1) <Delta s|Delta h> / <Delta h|Delta h>; the tiny floor
        // keeps it finite at equilibrium, where Delta h (and its weight in the collision)
        // vanishes anyway; Cauchy-Schwarz bounds gamma Delta h by |Delta s| otherwise.
        let gamma_beta = (sh / (hh + tiny)).mul_add(V::splat(token, self.ratio_rate), splat(1.0));
        let beta = self.beta;
        let two_beta = beta * T::c(2.0);
        let one = T::one();
        let (normal_rate, off_diagonal_rate) =
            (normal_quarter * two_beta, off_diagonal_quarter * two_beta);
        L::for_each_direction(
            #[inline(always)]
            |i| {
                let relaxed_shear = shear::<L, V>(i, normal_rate, off_diagonal_rate, zero);
                // The higher moments keep 1 - gamma beta of their deviation (gamma = 2 is BGK).
                let mut post = (-higher[i]).mul_add(gamma_beta, f[i] - relaxed_shear);
                if let Some((force, u, u_dot_f3)) = &forcing {
                    post -= conserved_i(i) * two_beta;
                    // Guo source at the BGK rate omega = 2 beta: (1 - beta) S_i.
                    let src = guo_source::<L, V>(i, u, force, *u_dot_f3, zero);
                    post += src * ((one - beta) * T::c(L::W[i]));
                }
                f[i] = post;
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbm_core::moments::{density_momentum, equilibrium, momentum_flux};
    use lbm_core::{Bgk, D2Q9, D3Q19};

    fn collide(op: &Kbc<f64>, f: &mut [f64; 9], force: Option<&[f64; 3]>) {
        <Kbc<f64> as Collision<D2Q9, f64>>::collide::<f64>(op, f, force);
    }

    fn perturbed() -> [f64; 9] {
        let mut f = equilibrium::<D2Q9, f64>(1.02, [0.04, -0.03, 0.0]);
        let kick = [0.0, 3e-3, -2e-3, 1e-3, 2e-3, -1e-3, 2e-3, -1.5e-3, 1e-3];
        for (fi, k) in f.iter_mut().zip(kick) {
            *fi += k;
        }
        f
    }

    /// KBC written out directly (Karlin, Boesch & Chikatamarla 2014, Eqs. 11-13): Delta s from
    /// N and Pi_xy, Delta h = f - f^eq - Delta s, and the entropic products with 1 / f^eq_i.
    fn kbc_reference(tau: f64, f: &[f64; 9]) -> [f64; 9] {
        let (rho, j) = density_momentum::<D2Q9, f64>(f);
        let feq = equilibrium::<D2Q9, f64>(rho, [j[0] / rho, j[1] / rho, 0.0]);
        let neq: Vec<f64> = (0..9).map(|i| f[i] - feq[i]).collect();
        let pi = |a: usize, b: usize| -> f64 {
            (0..9)
                .map(|i| neq[i] * (D2Q9::C[i][a] * D2Q9::C[i][b]) as f64)
                .sum()
        };
        let (n, pxy) = (pi(0, 0) - pi(1, 1), pi(0, 1));
        let ds: Vec<f64> = (0..9)
            .map(|i| {
                let [cx, cy, _] = D2Q9::C[i];
                let (cx, cy) = (cx as f64, cy as f64);
                (cx * cx - cy * cy) * n / 4.0 + cx * cy * pxy / 4.0
            })
            .collect();
        let dh: Vec<f64> = (0..9).map(|i| neq[i] - ds[i]).collect();
        let sh: f64 = (0..9).map(|i| ds[i] * dh[i] / feq[i]).sum();
        let hh: f64 = (0..9).map(|i| dh[i] * dh[i] / feq[i]).sum();
        let beta = 0.5 / tau;
        let gamma = 1.0 / beta - (2.0 - 1.0 / beta) * sh / hh;
        let mut out = *f;
        for i in 0..9 {
            out[i] = f[i] - beta * (2.0 * ds[i] + gamma * dh[i]);
        }
        out
    }

    #[test]
    fn matches_kbc_written_out_with_the_entropic_weights() {
        // The kernel takes the weights 1 / f^eq_i up to the common factor rho; gamma,
        // and so every post-collision population, must be that of the formula as written.
        for tau in [0.5005, 0.53, 0.8] {
            let op = Kbc::<f64>::new::<D2Q9>(tau).unwrap();
            let before = perturbed();
            let mut after = before;
            collide(&op, &mut after, None);
            let want = kbc_reference(tau, &before);
            for i in 0..9 {
                assert!(
                    (after[i] - want[i]).abs() < 1e-15,
                    "tau {tau}, direction {i}: {} against {}",
                    after[i],
                    want[i]
                );
            }
        }
    }

    #[test]
    fn rejects_other_lattices_and_bad_tau() {
        assert!(matches!(
            Kbc::<f64>::new::<D3Q19>(0.8),
            Err(EntropicError::KbcLattice { .. })
        ));
        assert!(Kbc::<f64>::new::<D2Q9>(0.5).is_err());
    }

    #[test]
    fn shear_basis_carries_only_the_deviatoric_stress() {
        // Moments up to fourth order of the basis vectors: only N (resp. Pi_xy) is nonzero.
        for pick in 0..2 {
            let v: Vec<f64> = (0..9)
                .map(|i| {
                    let (a, b) = shear_basis::<D2Q9>(i);
                    if pick == 0 { 4.0 * a } else { 4.0 * b }
                })
                .collect();
            let m = |p: i32, q: i32| -> f64 {
                (0..9)
                    .map(|i| {
                        let [cx, cy, _] = D2Q9::C[i];
                        v[i] * (cx as f64).powi(p) * (cy as f64).powi(q)
                    })
                    .sum()
            };
            for (p, q) in [(0, 0), (1, 0), (0, 1), (2, 1), (1, 2), (2, 2)] {
                assert_eq!(m(p, q), 0.0, "moment ({p},{q})");
            }
            let n = m(2, 0) - m(0, 2);
            let xy = m(1, 1);
            let trace = m(2, 0) + m(0, 2);
            assert_eq!(trace, 0.0);
            if pick == 0 {
                assert_eq!((n, xy), (4.0 * 4.0 / 4.0, 0.0));
            } else {
                assert_eq!((n, xy), (0.0, 4.0 * 4.0 / 4.0));
            }
        }
    }

    #[test]
    fn conserves_mass_and_momentum_and_relaxes_stress_at_the_bgk_rate() {
        let tau = 0.53;
        let op = Kbc::<f64>::new::<D2Q9>(tau).unwrap();
        let before = perturbed();
        let mut after = before;
        collide(&op, &mut after, None);
        let (rho0, j0) = density_momentum::<D2Q9, f64>(&before);
        let (rho1, j1) = density_momentum::<D2Q9, f64>(&after);
        assert!((rho0 - rho1).abs() < 1e-15);
        assert!((j0[0] - j1[0]).abs() < 1e-15 && (j0[1] - j1[1]).abs() < 1e-15);
        // The deviatoric stress relaxes exactly as in BGK: Pi_neq' = (1 - 1/tau) Pi_neq.
        let u = [j0[0] / rho0, j0[1] / rho0, 0.0];
        let eq = momentum_flux::<D2Q9, f64>(&equilibrium::<D2Q9, f64>(rho0, u));
        let (p0, p1) = (
            momentum_flux::<D2Q9, f64>(&before),
            momentum_flux::<D2Q9, f64>(&after),
        );
        let keep = 1.0 - 1.0 / tau;
        let n = |p: [[f64; 3]; 3]| p[0][0] - p[1][1];
        assert!(((n(p1) - n(eq)) - keep * (n(p0) - n(eq))).abs() < 1e-15);
        assert!(((p1[0][1] - eq[0][1]) - keep * (p0[0][1] - eq[0][1])).abs() < 1e-15);
    }

    #[test]
    fn entropy_of_kbc_is_not_below_bgk() {
        // KBC's gamma maximises the post-collision entropy -H (to second order) along Delta h;
        // BGK is gamma = 2 on the same line, so KBC's H is not larger.
        use crate::h_function::entropy;
        let tau = 0.5005;
        let kbc = Kbc::<f64>::new::<D2Q9>(tau).unwrap();
        let bgk = Bgk::<f64>::new(tau).unwrap();
        let mut a = perturbed();
        let mut b = a;
        collide(&kbc, &mut a, None);
        <Bgk<f64> as Collision<D2Q9, f64>>::collide::<f64>(&bgk, &mut b, None);
        assert!(entropy(&a, D2Q9::W) <= entropy(&b, D2Q9::W) + 1e-15);
    }

    #[test]
    fn equals_bgk_when_only_the_shear_part_is_out_of_equilibrium() {
        // f = f^eq + Delta s: Delta h = 0, so KBC is BGK exactly.
        let tau = 0.7;
        let kbc = Kbc::<f64>::new::<D2Q9>(tau).unwrap();
        let bgk = Bgk::<f64>::new(tau).unwrap();
        let rho = 1.0;
        let mut f = equilibrium::<D2Q9, f64>(rho, [0.0; 3]);
        for (i, fi) in f.iter_mut().enumerate() {
            let (a, b) = shear_basis::<D2Q9>(i);
            *fi += 2e-3 * a - 1e-3 * b;
        }
        let mut g = f;
        collide(&kbc, &mut f, None);
        <Bgk<f64> as Collision<D2Q9, f64>>::collide::<f64>(&bgk, &mut g, None);
        for i in 0..9 {
            assert!((f[i] - g[i]).abs() < 1e-15, "direction {i}");
        }
    }

    #[test]
    fn body_force_adds_its_momentum() {
        let op = Kbc::<f64>::new::<D2Q9>(0.6).unwrap();
        let mut f = perturbed();
        let (_, j0) = density_momentum::<D2Q9, f64>(&f);
        let force = [1e-4, -2e-4, 0.0];
        collide(&op, &mut f, Some(&force));
        let (_, j1) = density_momentum::<D2Q9, f64>(&f);
        assert!((j1[0] - j0[0] - force[0]).abs() < 1e-15);
        assert!((j1[1] - j0[1] - force[1]).abs() < 1e-15);
    }
}
