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

    /// Fraction t in [0, 1] of the link from `p` (outside) to `p + c` (inside) at which it crosses
    /// the surface, or `None` if it does not (a circle is a cylinder along z in 3D).
    pub fn wall_fraction(&self, p: [f64; 3], c: [f64; 3]) -> Option<f64> {
        match *self {
            Solid::Circle { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                let a = c[0] * c[0] + c[1] * c[1];
                if a == 0.0 {
                    return None;
                }
                let b = 2.0 * (d[0] * c[0] + d[1] * c[1]);
                let k = d[0] * d[0] + d[1] * d[1] - radius * radius;
                let disc = b * b - 4.0 * a * k;
                if disc < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / (2.0 * a);
                (0.0..=1.0).contains(&t).then_some(t)
            }
            Solid::Rectangle { min, max } => {
                // Slab method: entry parameter of the ray into the box.
                let mut t_enter: f64 = 0.0;
                let mut t_exit: f64 = 1.0;
                for a in 0..3 {
                    if c[a] == 0.0 {
                        if p[a] < min[a] || p[a] > max[a] {
                            return None;
                        }
                        continue;
                    }
                    let (t0, t1) = ((min[a] - p[a]) / c[a], (max[a] - p[a]) / c[a]);
                    t_enter = t_enter.max(t0.min(t1));
                    t_exit = t_exit.min(t0.max(t1));
                }
                (t_enter <= t_exit).then_some(t_enter)
            }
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
    fn wall_fractions_are_where_the_surface_is() {
        let circle = Solid::Circle {
            center: [0.0, 0.0],
            radius: 1.0,
        };
        let t = circle
            .wall_fraction([1.25, 0.0, 0.0], [-1.0, 0.0, 0.0])
            .unwrap();
        assert!((t - 0.25).abs() < 1e-15);
        let diag = circle
            .wall_fraction([1.0, 1.0, 0.0], [-1.0, -1.0, 0.0])
            .unwrap();
        assert!((diag - (1.0 - 0.5f64.sqrt())).abs() < 1e-15);
        let rect = Solid::Rectangle {
            min: [0.0, 0.0, 0.0],
            max: [2.0, 2.0, 1.0],
        };
        let t = rect
            .wall_fraction([2.7, 1.0, 0.5], [-1.0, 0.0, 0.0])
            .unwrap();
        assert!((t - 0.7).abs() < 1e-12);
        assert!(
            rect.wall_fraction([5.0, 1.0, 0.5], [-1.0, 0.0, 0.0])
                .is_none()
        );
    }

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
