//! Lubrication correction for gaps the grid cannot resolve (Nguyen & Ladd 2002, Phys. Rev. E
//! 66:046708, in its 2D form for cylinders).
//!
//! Two cylinders of radii a_1 and a_2 (a wall: a_2 = infinity) with a gap h much smaller than the
//! radii see the gap profile h(x) = h + x^2 / (2 a*), a* = a_1 a_2 / (a_1 + a_2). Reynolds'
//! lubrication equation with the gap closing at the normal speed U gives the pressure
//! dp/dx = -12 mu U x / h(x)^3, whose integral over the gap is the squeeze force per unit length
//!
//! F(h) = 3 sqrt(2) pi mu U (a* / h)^(3/2)
//!
//! (the leading term of Jeffrey & Onishi 1981, Q. J. Mech. Appl. Math. 34:129, for a cylinder and
//! a plane). A lattice Boltzmann fluid resolves the gap flow down to about a cell; below the
//! cut-off gap h_c it misses the singular part, so the correction adds only the difference
//! F(h) - F(h_c), zero at h_c and continuous, as Nguyen & Ladd do for spheres. The force opposes the
//! relative normal motion (it slows approach and separation alike) and is capped at the gap `floor`.
//!
//! The resistance grows without bound as the gap closes, so an explicit step with it overshoots: a
//! disk resting on the bed was kicked back and forth by the correction and the contact, and its
//! velocity settled at a spurious +0.076 m/s (the moving-wall bounce-back pumped the fluid with it)
//! while its position did not move. [`Lubrication::damp`] therefore takes the step implicitly
//! (backward Euler on the relative normal velocity, v' = v / (1 + k dt / m*)): it slows a closing
//! or opening gap by any factor up to stopping it, and never reverses it, for any step.

use crate::broad_phase::near_pairs;
use crate::contact::Wall;
use crate::disk::Disk;

/// The lubrication correction between disks and from walls (lattice or any consistent units).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lubrication {
    /// Dynamic viscosity mu = rho nu of the fluid.
    pub viscosity: f64,
    /// Gap h_c below which the correction acts: the gap the fluid solver still resolves.
    pub cutoff: f64,
    /// Smallest gap used in the formula (the force stays finite at contact).
    pub floor: f64,
}

impl Lubrication {
    /// The squeeze-force coefficient 3 sqrt(2) pi mu (a*)^(3/2) (h^(-3/2) - h_c^(-3/2)) at gap
    /// `gap` for effective radius `effective_radius`: the force is this times the closing speed.
    /// Zero at and beyond the cut-off.
    pub fn resistance(&self, effective_radius: f64, gap: f64) -> f64 {
        // A NaN gap is no gap below the cut-off: no force.
        let below_cutoff = gap.partial_cmp(&self.cutoff) == Some(core::cmp::Ordering::Less);
        if !below_cutoff || self.cutoff <= 0.0 {
            return 0.0;
        }
        let h = gap.max(self.floor).max(f64::MIN_POSITIVE);
        let singular = h.powf(-1.5) - self.cutoff.powf(-1.5);
        3.0 * core::f64::consts::SQRT_2
            * core::f64::consts::PI
            * self.viscosity
            * effective_radius.powf(1.5)
            * singular.max(0.0)
    }

    /// The unit normal from `a` to `b` and the pair's resistance at their gap (None: coincident
    /// centres).
    fn pair(&self, a: &Disk, b: &Disk) -> Option<([f64; 2], f64)> {
        let d = [b.center[0] - a.center[0], b.center[1] - a.center[1]];
        let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if dist == 0.0 {
            return None;
        }
        let effective = a.radius * b.radius / (a.radius + b.radius);
        let k = self.resistance(effective, dist - a.radius - b.radius);
        Some(([d[0] / dist, d[1] / dist], k))
    }

    /// Takes the correction over a step `dt` implicitly on the velocities of `disks` (`masses`: the
    /// inertia each disk's translation carries, added mass included): for each pair and each
    /// disk-wall gap below the cut-off the relative normal velocity v becomes v / (1 + k dt / m*),
    /// k the resistance, m* the reduced mass (the disk's mass for a wall), by equal and opposite
    /// impulses along the line of centres (pairs in order, then walls: Gauss-Seidel).
    pub fn damp(&self, disks: &mut [Disk], masses: &[f64], walls: &[Wall], dt: f64) {
        assert_eq!(masses.len(), disks.len(), "one mass per disk");
        for (i, j) in near_pairs(disks, self.cutoff) {
            let Some((n, k)) = self.pair(&disks[i], &disks[j]) else {
                continue;
            };
            let (a, b) = (&disks[i], &disks[j]);
            if k == 0.0 {
                continue;
            }
            let opening =
                (b.velocity[0] - a.velocity[0]) * n[0] + (b.velocity[1] - a.velocity[1]) * n[1];
            let reduced = masses[i] * masses[j] / (masses[i] + masses[j]);
            // Impulse on b along n that takes the opening speed to opening / (1 + k dt / m*).
            let impulse = -reduced * opening * (k * dt / reduced) / (1.0 + k * dt / reduced);
            for c in 0..2 {
                disks[i].velocity[c] -= impulse * n[c] / masses[i];
                disks[j].velocity[c] += impulse * n[c] / masses[j];
            }
        }
        for (i, d) in disks.iter_mut().enumerate() {
            for w in walls {
                let k = self.resistance(d.radius, w.distance(d.center) - d.radius);
                if k == 0.0 {
                    continue;
                }
                let opening = d.velocity[0] * w.normal[0] + d.velocity[1] * w.normal[1];
                let change = -opening * (k * dt / masses[i]) / (1.0 + k * dt / masses[i]);
                d.velocity[0] += change * w.normal[0];
                d.velocity[1] += change * w.normal[1];
            }
        }
    }

    /// Adds the correction to `total` (one force per disk) as explicit forces at the present
    /// velocities (a diagnostic: [`Lubrication::damp`] is what a time step should use): every pair and every disk-wall gap
    /// below the cut-off, along the line of centres (the wall's normal).
    pub fn add_forces(&self, disks: &[Disk], walls: &[Wall], total: &mut [[f64; 2]]) {
        for (i, j) in near_pairs(disks, self.cutoff) {
            let Some((n, resistance)) = self.pair(&disks[i], &disks[j]) else {
                continue;
            };
            let (a, b) = (&disks[i], &disks[j]);
            let closing =
                -((b.velocity[0] - a.velocity[0]) * n[0] + (b.velocity[1] - a.velocity[1]) * n[1]);
            let f = resistance * closing;
            for k in 0..2 {
                total[i][k] -= f * n[k];
                total[j][k] += f * n[k];
            }
        }
        for (i, d) in disks.iter().enumerate() {
            for w in walls {
                let gap = w.distance(d.center) - d.radius;
                let closing = -(d.velocity[0] * w.normal[0] + d.velocity[1] * w.normal[1]);
                let f = self.resistance(d.radius, gap) * closing;
                total[i][0] += f * w.normal[0];
                total[i][1] += f * w.normal[1];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The squeeze force from Reynolds' equation by quadrature: F = 12 mu U int x^2 / h(x)^3 dx.
    fn reynolds_quadrature(mu: f64, u: f64, a: f64, h: f64) -> f64 {
        // x = sqrt(2 a h) tan(theta) maps the real line onto (-pi/2, pi/2).
        let n = 200_000;
        let scale = (2.0 * a * h).sqrt();
        let mut sum = 0.0;
        for k in 0..n {
            let theta =
                -core::f64::consts::FRAC_PI_2 + (k as f64 + 0.5) * core::f64::consts::PI / n as f64;
            let x = scale * theta.tan();
            let dx = scale / theta.cos().powi(2) * core::f64::consts::PI / n as f64;
            let gap = h + x * x / (2.0 * a);
            sum += x * x / gap.powi(3) * dx;
        }
        12.0 * mu * u * sum
    }

    #[test]
    fn the_squeeze_force_matches_reynolds_lubrication_theory() {
        let lub = Lubrication {
            viscosity: 0.7,
            cutoff: f64::INFINITY,
            floor: 0.0,
        };
        for (a, h) in [(3.0, 0.05), (10.0, 0.01), (1.0, 0.2)] {
            let closed_form = lub.resistance(a, h) * 1.3;
            let quadrature = reynolds_quadrature(0.7, 1.3, a, h);
            assert!(
                (closed_form / quadrature - 1.0).abs() < 1e-6,
                "a = {a}, h = {h}: {closed_form} against {quadrature}"
            );
        }
    }

    #[test]
    fn the_implicit_step_slows_a_gap_without_reversing_it_for_any_step() {
        let lub = Lubrication {
            viscosity: 0.1,
            cutoff: 1.0,
            floor: 1e-3,
        };
        let bed = Wall::box_walls(100.0, 100.0)[2];
        for dt in [1e-3, 1.0, 1e3] {
            // A disk nearly touching the bed and approaching it.
            let mut d = [Disk::at_rest([10.0, 3.01], 3.0, 2.5)];
            d[0].velocity = [0.2, -0.5];
            let m = [d[0].mass()];
            lub.damp(&mut d, &m, &[bed], dt);
            let k = lub.resistance(3.0, 0.01);
            let expected = -0.5 / (1.0 + k * dt / m[0]);
            assert!(
                (d[0].velocity[1] - expected).abs() < 1e-12,
                "dt {dt}: {:?}",
                d[0]
            );
            assert!(d[0].velocity[1] < 0.0 && d[0].velocity[1] > -0.5);
            assert_eq!(
                d[0].velocity[0], 0.2,
                "the tangential velocity is untouched"
            );
            // Two disks separating: the opening speed shrinks, momentum is kept.
            let mut pair = [
                Disk::at_rest([0.0, 0.0], 3.0, 2.5),
                Disk::at_rest([5.2, 0.0], 2.0, 2.5),
            ];
            pair[0].velocity = [-0.3, 0.1];
            pair[1].velocity = [0.4, 0.0];
            let masses = [pair[0].mass(), pair[1].mass()];
            let before = masses[0] * pair[0].velocity[0] + masses[1] * pair[1].velocity[0];
            lub.damp(&mut pair, &masses, &[], dt);
            let after = masses[0] * pair[0].velocity[0] + masses[1] * pair[1].velocity[0];
            let opening = pair[1].velocity[0] - pair[0].velocity[0];
            assert!(opening > 0.0 && opening < 0.7, "dt {dt}: {opening}");
            assert!((after - before).abs() < 1e-12 * before.abs().max(1.0));
            assert_eq!(pair[0].velocity[1], 0.1);
        }
    }

    #[test]
    fn the_correction_vanishes_at_the_cutoff_and_opposes_the_motion() {
        let lub = Lubrication {
            viscosity: 0.1,
            cutoff: 1.0,
            floor: 0.01,
        };
        assert_eq!(lub.resistance(3.0, 1.0), 0.0);
        assert_eq!(lub.resistance(3.0, 2.0), 0.0);
        assert!(lub.resistance(3.0, 0.999) > 0.0);
        assert_eq!(lub.resistance(3.0, 0.0), lub.resistance(3.0, 0.01));
        // Two disks closing at speed 2: each is pushed away from the other, equal and opposite.
        let mut a = Disk::at_rest([0.0, 0.0], 3.0, 2.5);
        let mut b = Disk::at_rest([6.5, 0.0], 3.0, 2.5);
        a.velocity = [1.0, 0.0];
        b.velocity = [-1.0, 0.0];
        let mut total = vec![[0.0; 2]; 2];
        lub.add_forces(&[a, b], &[], &mut total);
        assert!(total[0][0] < 0.0 && total[1][0] > 0.0);
        assert!((total[0][0] + total[1][0]).abs() < 1e-12);
        assert!((total[1][0] - lub.resistance(1.5, 0.5) * 2.0).abs() < 1e-12);
        // A disk leaving a wall is held back.
        let mut d = Disk::at_rest([10.0, 3.2], 3.0, 2.5);
        d.velocity = [0.0, 0.5];
        let bed = Wall::box_walls(100.0, 100.0)[2];
        let mut total = vec![[0.0; 2]];
        lub.add_forces(&[d], &[bed], &mut total);
        assert!(total[0][1] < 0.0, "{total:?}");
    }
}
