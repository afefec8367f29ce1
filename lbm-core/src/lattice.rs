//! Lattice descriptors: discrete velocities, weights and their symmetries.
//!
//! Orders (fixed, documented, checked by tests):
//! - D2Q9: 0 rest, 1 E, 2 N, 3 W, 4 S, 5 NE, 6 NW, 7 SW, 8 SE (DESIGN.md section 3).
//! - D3Q19: 0 rest; 1-6 the face neighbours +x, -x, +y, -y, +z, -z; 7-18 the edge neighbours in
//!   pairs (c, -c): (1,1,0), (1,-1,0), (1,0,1), (1,0,-1), (0,1,1), (0,1,-1).
//! - D3Q27: D3Q19 followed by the corners in pairs (c, -c): (1,1,1), (1,1,-1), (1,-1,1), (-1,1,1).

use core::ops::{Index, IndexMut};

/// A DdQq velocity set with the weights of its second-order equilibrium.
///
/// Zero-sized: every property is a compile-time constant, so kernels over `L: Lattice` are
/// monomorphised with `Q` known and their direction loops unrolled.
pub trait Lattice: Copy + Clone + Default + Send + Sync + core::fmt::Debug + 'static {
    /// Spatial dimension (2 or 3).
    const D: usize;
    /// Number of discrete velocities.
    const Q: usize;
    /// Name, e.g. `"d2q9"`.
    const NAME: &'static str;
    /// Discrete velocities, padded to three components (`z = 0` in 2D).
    const C: &'static [[i32; 3]];
    /// Quadrature weights, summing to one.
    const W: &'static [f64];
    /// `OPPOSITE[i]` is the direction with velocity `-C[i]`.
    const OPPOSITE: &'static [usize];
    /// Squared lattice speed of sound, 1/3 for all the standard sets here.
    const CS2: f64 = 1.0 / 3.0;
    /// One cell's populations held in lanes `V` (`[V; Q]`).
    type Pops<V: Copy>: Copy + Index<usize, Output = V> + IndexMut<usize> + AsRef<[V]> + AsMut<[V]>;
    /// Builds a population array from a function of the direction index.
    fn pops_from_fn<V: Copy>(f: impl FnMut(usize) -> V) -> Self::Pops<V>;
    /// Calls `f(0)`, `f(1)`, ..., `f(Q - 1)` as straight-line code: every call sees a constant
    /// direction, so velocity components and opposites fold away in kernels (a plain `for` loop
    /// over 19 or 27 directions is not always unrolled by the compiler).
    fn for_each_direction(f: impl FnMut(usize));
}

/// Index of the direction opposite to each direction, computed at compile time.
const fn opposites<const Q: usize>(c: &[[i32; 3]; Q]) -> [usize; Q] {
    let mut out = [0usize; Q];
    let mut i = 0;
    while i < Q {
        let mut j = 0;
        while j < Q {
            if c[j][0] == -c[i][0] && c[j][1] == -c[i][1] && c[j][2] == -c[i][2] {
                out[i] = j;
            }
            j += 1;
        }
        i += 1;
    }
    out
}

macro_rules! descriptor {
    ($(#[$doc:meta])* $name:ident, $d:expr, $q:expr, $label:expr, $c:ident, $w:ident, [$($i:literal)*]) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct $name;

        impl Lattice for $name {
            const D: usize = $d;
            const Q: usize = $q;
            const NAME: &'static str = $label;
            const C: &'static [[i32; 3]] = &$c;
            const W: &'static [f64] = &$w;
            const OPPOSITE: &'static [usize] = &opposites::<$q>(&$c);
            type Pops<V: Copy> = [V; $q];
            #[inline(always)]
            fn pops_from_fn<V: Copy>(mut f: impl FnMut(usize) -> V) -> [V; $q] {
                // Spelled out rather than `core::array::from_fn`, which is not always inlined
                // into SIMD kernels (each lane operation then becomes an out-of-line call).
                [$(f($i),)*]
            }
            #[inline(always)]
            fn for_each_direction(mut f: impl FnMut(usize)) {
                $(f($i);)*
            }
        }
    };
}

const C_D2Q9: [[i32; 3]; 9] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [-1, 0, 0],
    [0, -1, 0],
    [1, 1, 0],
    [-1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
];
const W_D2Q9: [f64; 9] = [
    4.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 9.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];

const C_D3Q19: [[i32; 3]; 19] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];
const W_D3Q19: [f64; 19] = {
    let mut w = [1.0 / 36.0; 19];
    w[0] = 1.0 / 3.0;
    let mut i = 1;
    while i <= 6 {
        w[i] = 1.0 / 18.0;
        i += 1;
    }
    w
};

const C_D3Q27: [[i32; 3]; 27] = {
    let mut c = [[0i32; 3]; 27];
    let mut i = 0;
    while i < 19 {
        c[i] = C_D3Q19[i];
        i += 1;
    }
    c[19] = [1, 1, 1];
    c[20] = [-1, -1, -1];
    c[21] = [1, 1, -1];
    c[22] = [-1, -1, 1];
    c[23] = [1, -1, 1];
    c[24] = [-1, 1, -1];
    c[25] = [-1, 1, 1];
    c[26] = [1, -1, -1];
    c
};
const W_D3Q27: [f64; 27] = {
    let mut w = [1.0 / 54.0; 27];
    w[0] = 8.0 / 27.0;
    let mut i = 1;
    while i <= 6 {
        w[i] = 2.0 / 27.0;
        i += 1;
    }
    i = 19;
    while i < 27 {
        w[i] = 1.0 / 216.0;
        i += 1;
    }
    w
};

descriptor!(
    /// Two-dimensional, nine-velocity lattice: rest, four axis and four diagonal links.
    D2Q9, 2, 9, "d2q9", C_D2Q9, W_D2Q9, [0 1 2 3 4 5 6 7 8]
);
descriptor!(
    /// Three-dimensional, nineteen-velocity lattice: rest, six face and twelve edge links.
    D3Q19, 3, 19, "d3q19", C_D3Q19, W_D3Q19,
    [0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18]
);
descriptor!(
    /// Three-dimensional, twenty-seven-velocity lattice: D3Q19 plus the eight corner links.
    D3Q27, 3, 27, "d3q27", C_D3Q27, W_D3Q27,
    [0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26]
);

/// The direction whose velocity is `C[i]` mirrored along axis `axis` (0 = x, 1 = y, 2 = z).
pub fn mirrored<L: Lattice>(i: usize, axis: usize) -> usize {
    let mut target = L::C[i];
    target[axis] = -target[axis];
    L::C.iter()
        .position(|c| *c == target)
        .expect("standard velocity sets are closed under mirroring")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kron(a: usize, b: usize) -> f64 {
        if a == b { 1.0 } else { 0.0 }
    }

    /// Isotropy up to fourth order (e.g. Krueger et al., The Lattice Boltzmann Method, 2017, sec. 3.4.7):
    /// sum w = 1, sum w c = 0, sum w c c = cs2 I, sum w c c c = 0, sum w cccc = cs4 (dd + dd + dd).
    fn check_isotropy<L: Lattice>() {
        assert_eq!(L::C.len(), L::Q);
        assert_eq!(L::W.len(), L::Q);
        let cs2 = L::CS2;
        let tol = 1e-15;
        let sum_w: f64 = L::W.iter().sum();
        assert!((sum_w - 1.0).abs() < tol, "{}: sum w = {sum_w}", L::NAME);
        let d = L::D;
        let c = |i: usize, a: usize| L::C[i][a] as f64;
        for a in 0..d {
            let m1: f64 = (0..L::Q).map(|i| L::W[i] * c(i, a)).sum();
            assert!(m1.abs() < tol);
            for b in 0..d {
                let m2: f64 = (0..L::Q).map(|i| L::W[i] * c(i, a) * c(i, b)).sum();
                assert!(
                    (m2 - cs2 * kron(a, b)).abs() < tol,
                    "{} second moment",
                    L::NAME
                );
                for g in 0..d {
                    let m3: f64 = (0..L::Q)
                        .map(|i| L::W[i] * c(i, a) * c(i, b) * c(i, g))
                        .sum();
                    assert!(m3.abs() < tol);
                    for e in 0..d {
                        let m4: f64 = (0..L::Q)
                            .map(|i| L::W[i] * c(i, a) * c(i, b) * c(i, g) * c(i, e))
                            .sum();
                        let iso = cs2
                            * cs2
                            * (kron(a, b) * kron(g, e)
                                + kron(a, g) * kron(b, e)
                                + kron(a, e) * kron(b, g));
                        assert!(
                            (m4 - iso).abs() < tol,
                            "{} fourth moment {a}{b}{g}{e}",
                            L::NAME
                        );
                    }
                }
            }
        }
        for i in 0..L::Q {
            let o = L::OPPOSITE[i];
            assert_eq!(L::OPPOSITE[o], i);
            for a in 0..3 {
                assert_eq!(L::C[o][a], -L::C[i][a]);
            }
            assert_eq!(L::W[o], L::W[i]);
            if d == 2 {
                assert_eq!(L::C[i][2], 0);
            }
        }
        // All velocities distinct.
        for i in 0..L::Q {
            for j in 0..i {
                assert_ne!(L::C[i], L::C[j]);
            }
        }
    }

    #[test]
    fn d2q9_isotropic_and_ordered_as_designed() {
        check_isotropy::<D2Q9>();
        assert_eq!(D2Q9::C[1], [1, 0, 0]);
        assert_eq!(D2Q9::C[6], [-1, 1, 0]);
        assert_eq!(D2Q9::OPPOSITE, &[0, 3, 4, 1, 2, 7, 8, 5, 6]);
    }

    #[test]
    fn d3q19_isotropic() {
        check_isotropy::<D3Q19>();
    }

    #[test]
    fn d3q27_isotropic() {
        check_isotropy::<D3Q27>();
    }

    #[test]
    fn for_each_direction_visits_every_direction_once() {
        let mut seen = Vec::new();
        D3Q27::for_each_direction(|i| seen.push(i));
        assert_eq!(seen, (0..27).collect::<Vec<_>>());
    }

    #[test]
    fn mirror_maps_d2q9_east_to_west() {
        assert_eq!(mirrored::<D2Q9>(1, 0), 3);
        assert_eq!(mirrored::<D2Q9>(5, 1), 8);
    }
}
