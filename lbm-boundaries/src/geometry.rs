//! Marking cells inside simple shapes (cell centres at (i + 1/2, j + 1/2[, k + 1/2])).

use lbm_core::CellFlags;

/// A solid shape in lattice coordinates (the domain spans [0, nx] x [0, ny] x [0, nz]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solid {
    /// A disk (2D) or a cylinder along z (3D) of `radius` around `center`.
    Circle {
        /// Centre (x, y).
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// An axis-aligned box.
    Rectangle {
        /// Lower corner.
        min: [f64; 3],
        /// Upper corner.
        max: [f64; 3],
    },
}

impl Solid {
    /// Whether the point `p` lies inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match *self {
            Solid::Circle { center, radius } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                dx * dx + dy * dy < radius * radius
            }
            Solid::Rectangle { min, max } => (0..3).all(|a| p[a] >= min[a] && p[a] <= max[a]),
        }
    }

    /// Sets `flag` on every cell whose centre lies inside; returns how many cells it marked.
    pub fn mark(&self, flags: &mut CellFlags, flag: u8) -> usize {
        let g = *flags.grid();
        let mut marked = 0;
        for z in 0..g.nz() {
            for y in 0..g.ny() {
                for x in 0..g.nx() {
                    let centre = [x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5];
                    if self.contains(centre) {
                        flags.set(x, y, z, flag);
                        marked += 1;
                    }
                }
            }
        }
        marked
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lbm_core::{Grid, flags::kind};

    #[test]
    fn circle_area_is_close_to_pi_r_squared() {
        let mut flags = CellFlags::new(Grid::new_2d(64, 64).unwrap());
        let n = Solid::Circle {
            center: [32.0, 32.0],
            radius: 20.0,
        }
        .mark(&mut flags, kind::WALL);
        let area = std::f64::consts::PI * 400.0;
        assert!((n as f64 / area - 1.0).abs() < 0.01, "{n} cells vs {area}");
        assert_eq!(flags.count(kind::WALL), n);
    }
}
