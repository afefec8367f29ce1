//! Halfway bounce-back walls on the sides of the domain, through the halo.
//!
//! A wall sits halfway between the last interior cell and the halo cell. Before streaming, the halo
//! cell receives, for every direction c_i pointing into the fluid, the post-collision population
//! the interior cell sent towards the wall, plus Ladd's moving-wall term:
//! f_i(x, t + 1) = f_opp(i)*(x, t) + 2 w_i rho0 (c_i . u_w) / cs^2, rho0 = 1.
//! The pull then delivers exactly halfway bounce-back, with no test inside the kernel.

use lbm_core::{HaloRule, Lattice, Populations, Real};

/// One of the six sides of the domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// x = 0 side.
    XMin,
    /// x = nx side.
    XMax,
    /// y = 0 side (bottom).
    YMin,
    /// y = ny side (top).
    YMax,
    /// z = 0 side (3D only).
    ZMin,
    /// z = nz side (3D only).
    ZMax,
}

impl Face {
    fn slot(self) -> usize {
        self as usize
    }
    fn axis(self) -> usize {
        self.slot() / 2
    }
    /// +1 if the fluid lies in the +axis direction from this face.
    fn inward(self) -> i32 {
        if self.slot().is_multiple_of(2) { 1 } else { -1 }
    }
}

/// What a side of the domain is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Side<T> {
    /// Wraps around to the opposite side.
    Periodic,
    /// Halfway bounce-back wall moving with the given velocity (lattice units, tangential).
    Wall([T; 3]),
}

/// The six sides of a box domain: periodic by default, any of them a (moving) wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomainWalls<T> {
    sides: [Side<T>; 6],
}

impl<T: Real> DomainWalls<T> {
    /// All sides periodic.
    pub fn periodic() -> Self {
        Self {
            sides: [Side::Periodic; 6],
        }
    }

    /// All sides resting walls (a closed box).
    pub fn closed_box() -> Self {
        Self {
            sides: [Side::Wall([T::zero(); 3]); 6],
        }
    }

    /// Makes `face` a wall moving with `velocity` (use zeros for a resting wall).
    pub fn with_wall(mut self, face: Face, velocity: [T; 3]) -> Self {
        self.sides[face.slot()] = Side::Wall(velocity);
        self
    }

    /// What side `face` is.
    pub fn side(&self, face: Face) -> Side<T> {
        self.sides[face.slot()]
    }

    fn fill_face<L: Lattice>(&self, f: &mut Populations<L, T>, face: Face, wall: [T; 3]) {
        let g = *f.grid();
        let axis = face.axis();
        if axis >= L::D {
            return;
        }
        let inward = face.inward();
        let n = [g.nx(), g.ny(), g.nz()];
        let layer = if inward > 0 { 0 } else { n[axis] - 1 };
        // The two axes spanning the face (for 2D the z span is the single layer 0).
        let (a1, a2) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let moving: Vec<(usize, T)> = (0..L::Q)
            .filter(|&i| L::C[i][axis] == inward)
            .map(|i| {
                let cu: f64 = (0..L::D).map(|a| L::C[i][a] as f64 * wall[a].f64()).sum();
                (i, T::c(2.0 * L::W[i] * cu / L::CS2))
            })
            .collect();
        let data_len = f.data().len();
        for p in 0..n[a1] {
            for q in 0..n[a2] {
                let mut cell = [0usize; 3];
                cell[axis] = layer;
                cell[a1] = p;
                cell[a2] = q;
                let [x, y, z] = cell;
                for &(i, ladd) in &moving {
                    let c = L::C[i];
                    let o = L::OPPOSITE[i];
                    let value = f.get(o, x, y, z) + ladd;
                    // Halo coordinates of the cell the pull reads: (x, y, z) - c, shifted by one.
                    let xt = (x as i64 + 1 - c[0] as i64) as usize;
                    let yt = (y as i64 + 1 - c[1] as i64) as usize;
                    let zt = if L::D == 3 {
                        (z as i64 + 1 - c[2] as i64) as usize
                    } else {
                        0
                    };
                    let k = f.index(i, xt, g.line_total(yt, zt));
                    debug_assert!(k < data_len);
                    f.data_mut()[k] = value;
                }
            }
        }
    }
}

impl<L: Lattice, T: Real> HaloRule<L, T> for DomainWalls<T> {
    fn fill(&self, f: &mut Populations<L, T>, _time: u64) {
        // Periodic copies first (they also fill the halo corners walls do not write), then walls.
        f.wrap_x();
        f.wrap_y();
        f.wrap_z();
        for face in [
            Face::XMin,
            Face::XMax,
            Face::YMin,
            Face::YMax,
            Face::ZMin,
            Face::ZMax,
        ] {
            if let Side::Wall(u) = self.sides[face.slot()] {
                self.fill_face(f, face, u);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbm_core::{Bgk, D2Q9, D3Q19, Grid, Simulation, Trt};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Resting halfway bounce-back walls on every side conserve mass exactly (to round-off):
        /// every population sent into a wall comes back.
        #[test]
        fn closed_box_conserves_mass_d2q9(seed in 0u64..1000, tau in 0.51f64..2.0, trt in any::<bool>()) {
            let g = Grid::new_2d(7, 5).unwrap();
            let mass = |f: &Populations<D2Q9, f64>| f.population_sums().iter().sum::<f64>();
            // Round-off scales with the magnitude of what is summed, which an unstable run inflates.
            let magnitude = |f: &Populations<D2Q9, f64>| f.data().iter().map(|v| v.abs()).sum::<f64>();
            let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut rand = move || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                0.02 + 0.2 * ((state >> 11) as f64 / (1u64 << 53) as f64)
            };
            let mut p = Populations::<D2Q9, f64>::new(g);
            for y in 0..5 { for x in 0..7 { for i in 0..9 { p.set(i, x, y, 0, rand()); } } }
            let m0 = mass(&p);
            let (m1, scale) = if trt {
                let mut sim = Simulation::new(g, Trt::<f64>::new(tau).unwrap()).with_halo(DomainWalls::closed_box());
                *sim.populations_mut() = p;
                sim.run(20);
                (mass(sim.populations()), magnitude(sim.populations()))
            } else {
                let mut sim = Simulation::new(g, Bgk::<f64>::new(tau).unwrap()).with_halo(DomainWalls::closed_box());
                *sim.populations_mut() = p;
                sim.run(20);
                (mass(sim.populations()), magnitude(sim.populations()))
            };
            prop_assert!((m1 - m0).abs() < 1e-13 * scale.max(m0), "mass {m0} -> {m1} (scale {scale})");
        }
    }

    #[test]
    fn closed_box_conserves_mass_d3q19() {
        let g = Grid::new_3d(5, 4, 3).unwrap();
        let mut sim = Simulation::<D3Q19, f64, _>::new(g, Bgk::new(0.7).unwrap())
            .with_halo(DomainWalls::closed_box());
        sim.populations_mut().fill_equilibrium(|x, y, z| {
            (
                1.0 + 0.01 * (x + 2 * y + 3 * z) as f64,
                [0.02, -0.01, 0.015],
            )
        });
        let m0: f64 = sim.populations().population_sums().iter().sum();
        sim.run(30);
        let m1: f64 = sim.populations().population_sums().iter().sum();
        assert!((m1 - m0).abs() < 1e-12 * m0);
    }

    #[test]
    fn moving_lid_drives_flow_along_the_lid() {
        let g = Grid::new_2d(16, 16).unwrap();
        let lid = DomainWalls::closed_box().with_wall(Face::YMax, [0.05, 0.0, 0.0]);
        let mut sim = Simulation::<D2Q9, f64, _>::new(g, Bgk::new(0.8).unwrap()).with_halo(lid);
        sim.run(500);
        let (_, top) = sim.macroscopic(8, 15, 0);
        let (_, bottom) = sim.macroscopic(8, 1, 0);
        assert!(top[0] > 0.02, "fluid under the lid follows it: {top:?}");
        assert!(bottom[0] < 0.0, "return flow near the bottom: {bottom:?}");
    }
}
