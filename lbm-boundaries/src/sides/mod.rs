//! The six sides of a box domain: periodic, (moving) wall, Zou-He velocity or pressure, outflow.
//!
//! Every rule is applied before the fused pull, by writing into the halo exactly the populations
//! the boundary nodes will pull:
//! - Wall (halfway bounce-back, Ladd 1994 for a moving wall): the wall sits halfway between the last
//!   node and the halo; the halo receives f_i = f*_opp(i)(x_b) + 2 w_i rho0 (c_i . u_w) / cs^2,
//!   rho0 = 1, for each c_i pointing into the fluid. A link that leaves through an edge or corner
//!   where walls meet crosses the wall exactly there, where the wall velocity jumps (the
//!   lid-driven cavity's corner singularity): it bounces back at the mean of the velocities of
//!   the walls meeting there, so a lid pushes half as hard on that link and every wall writing
//!   the slot writes the same value.
//! - Velocity / pressure (Zou & He 1997, D2Q9): the boundary node lies on the side's first node
//!   layer; from the populations it will pull from inside, the unknown ones are computed so that it
//!   gets the prescribed velocity (or density, with zero tangential velocity), and written to the
//!   halo.
//! - Outflow (do-nothing, zero normal gradient): the unknown populations are those the next node
//!   inside pulls in the same directions.
//!
//! Order and corners: periodic copies first, then walls, then Zou-He and outflow sides, so that
//! these read wall-filled halo values. A Zou-He or outflow node at the end of its side that
//! touches a wall is a wall corner: the wall has already supplied the diagonal population that
//! crosses both sides, so only the normal population and the diagonal leaving the wall remain
//! unknown. For Zou-He these two follow exactly from the prescribed moments: mass and normal
//! momentum give rho (velocity side) or the normal population (pressure side), the wall-normal
//! momentum (zero: no flow through the wall) gives the diagonal. With halfway walls the corner
//! node sits half a cell from the wall, so the profile there is the one the interior carries and
//! a Poiseuille channel stays exact up to its inlet and outlet. A node touching any other
//! non-periodic side (two walls, or a Zou-He side meeting another open side) is treated as a
//! resting wall node: its unknown populations bounce back.

use std::sync::OnceLock;

use lbm_core::{Lattice, Populations, Real, Stored};

use crate::profile::Profile;

mod x_faces;

/// One of the six sides of the domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// x = 0 side (inlet of a channel).
    XMin,
    /// x = nx side (outlet of a channel).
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
    /// All faces, in the order rules are applied within a kind.
    pub const ALL: [Face; 6] = [
        Face::XMin,
        Face::XMax,
        Face::YMin,
        Face::YMax,
        Face::ZMin,
        Face::ZMax,
    ];

    fn slot(self) -> usize {
        self as usize
    }
    /// Axis normal to the face (0 = x, 1 = y, 2 = z).
    pub fn axis(self) -> usize {
        self.slot() / 2
    }
    /// +1 if the fluid lies in the +axis direction from this face, -1 otherwise.
    pub fn inward(self) -> i32 {
        if self.slot().is_multiple_of(2) { 1 } else { -1 }
    }
    fn from_axis(axis: usize, low: bool) -> Face {
        Face::ALL[2 * axis + usize::from(!low)]
    }
}

/// What a side of the domain is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Side<T> {
    /// Wraps around to the opposite side.
    Periodic,
    /// Halfway bounce-back wall moving with the given velocity (lattice units, tangential).
    Wall([T; 3]),
    /// Zou-He velocity inlet with a profile normal to the side (D2Q9).
    Velocity(Profile),
    /// Bounce-back velocity inlet (Ladd 1994's moving-wall rule with the profile's normal
    /// velocity and the node's density): the inlet lies halfway between the halo and the first
    /// node, like a wall; more robust than Zou-He close to tau = 1/2 (D2Q9 and 3D alike).
    Inflow(Profile),
    /// Zou-He pressure boundary holding density rho (p = rho / 3), zero tangential velocity (D2Q9).
    Pressure(T),
    /// Do-nothing outflow: zero normal gradient of the incoming populations.
    Outflow,
    /// Anti-bounce-back pressure outlet holding density rho halfway between the last node and
    /// the halo (Ginzburg, Verhaeghe & d'Humieres 2008, Commun. Comput. Phys. 3:427): f_i =
    /// -f*_opp + 2 w_i rho (1 + (c_i.u)^2 / (2 cs^4) - u^2 / (2 cs^2)), u the node's velocity;
    /// more robust than Zou-He close to tau = 1/2, and the tangential velocity stays free.
    OpenPressure(T),
    /// Filled by another rule: the face of a subdomain whose neighbour across it holds the
    /// next cells (a domain decomposition's halo exchange, run before this rule). The rules of
    /// the other faces treat it as the domain going on, as across a periodic side.
    External,
}

impl<T> Side<T> {
    /// Whether the domain goes on across this side (periodic, or a neighbouring subdomain).
    pub fn continues(&self) -> bool {
        matches!(self, Side::Periodic | Side::External)
    }
}

/// The six sides of a box domain: periodic by default.
#[derive(Clone, Debug)]
pub struct DomainSides<T> {
    sides: [Side<T>; 6],
    /// The inlet profile's shape at each node of the two x-faces, computed at the first fill.
    x_face_shapes: [OnceLock<x_faces::ShapeTable>; 2],
}

impl<T: PartialEq> PartialEq for DomainSides<T> {
    fn eq(&self, other: &Self) -> bool {
        self.sides == other.sides
    }
}

impl<T: Real> Default for DomainSides<T> {
    fn default() -> Self {
        Self::periodic()
    }
}

impl<T: Real> DomainSides<T> {
    /// All sides periodic.
    pub fn periodic() -> Self {
        Self::from_sides([Side::Periodic; 6])
    }

    /// All sides resting walls (a closed box).
    pub fn closed_box() -> Self {
        Self::from_sides([Side::Wall([T::zero(); 3]); 6])
    }

    fn from_sides(sides: [Side<T>; 6]) -> Self {
        Self {
            sides,
            x_face_shapes: Default::default(),
        }
    }

    /// Sets what `face` is.
    pub fn with(mut self, face: Face, side: Side<T>) -> Self {
        self.sides[face.slot()] = side;
        if face.axis() == 0 {
            self.x_face_shapes[face.slot()] = OnceLock::new();
        }
        self
    }

    /// Makes `face` a wall moving with `velocity` (zeros for a resting wall).
    pub fn with_wall(self, face: Face, velocity: [T; 3]) -> Self {
        self.with(face, Side::Wall(velocity))
    }

    /// What side `face` is.
    pub fn side(&self, face: Face) -> Side<T> {
        self.sides[face.slot()]
    }

    /// Whether every Zou-He side is on a D2Q9 lattice (the only one the formulas here cover).
    pub fn supported_on<L: Lattice>(&self) -> bool {
        let zou_he = self
            .sides
            .iter()
            .any(|s| matches!(s, Side::Velocity(_) | Side::Pressure(_)));
        !zou_he || (L::D == 2 && L::Q == 9)
    }

    /// Applies every side to the halo of `f` at step `time`.
    pub fn fill<L: Lattice, S: Stored<T>>(&self, f: &mut Populations<L, T, S>, time: u64) {
        // Periodic copies only along axes that have a periodic face: on the others every halo slot
        // the interior pulls is written by the face rules below (walls cover the corners).
        let periodic = |a: usize| {
            matches!(self.side(Face::from_axis(a, true)), Side::Periodic)
                || matches!(self.side(Face::from_axis(a, false)), Side::Periodic)
        };
        if periodic(0) {
            f.wrap_x();
        }
        if periodic(1) {
            f.wrap_y();
        }
        if periodic(2) {
            f.wrap_z();
        }
        for face in Face::ALL {
            if face.axis() >= L::D {
                continue;
            }
            if let Side::Wall(u) = self.side(face) {
                self.fill_wall(f, face, u);
            }
        }
        for face in Face::ALL {
            if face.axis() >= L::D {
                continue;
            }
            match self.side(face) {
                Side::Velocity(profile) => {
                    self.fill_zou_he(f, face, ZouHe::Velocity(profile, time))
                }
                Side::Pressure(rho) => self.fill_zou_he(f, face, ZouHe::Pressure(rho.f64())),
                Side::Outflow if L::D == 2 && face.axis() == 0 => self.fill_outflow_x_2d(f, face),
                Side::Outflow => self.fill_outflow(f, face),
                Side::Inflow(profile) if L::D == 2 && face.axis() == 0 => {
                    self.fill_inflow_x_2d(f, face, profile, time)
                }
                Side::Inflow(profile) => self.fill_inflow(f, face, profile, time),
                Side::OpenPressure(rho) => self.fill_open_pressure(f, face, rho.f64()),
                Side::Periodic | Side::External | Side::Wall(_) => {}
            }
        }
    }

    /// Visits every node of the first layer inside `face` (interior coordinates).
    fn for_each_node(grid: &lbm_core::Grid, face: Face, mut visit: impl FnMut([usize; 3])) {
        let n = [grid.nx(), grid.ny(), grid.nz()];
        let axis = face.axis();
        let layer = if face.inward() > 0 { 0 } else { n[axis] - 1 };
        let (a1, a2) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        for p in 0..n[a1] {
            for q in 0..n[a2] {
                let mut cell = [0usize; 3];
                cell[axis] = layer;
                cell[a1] = p;
                cell[a2] = q;
                visit(cell);
            }
        }
    }

    fn fill_wall<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
        wall: [T; 3],
    ) {
        let (axis, inward) = (face.axis(), face.inward());
        let moving: Vec<(usize, T)> = (0..L::Q)
            .filter(|&i| L::C[i][axis] == inward)
            .map(|i| (i, ladd_term::<L, T>(i, wall.map(|v| v.f64()))))
            .collect();
        let grid = *f.grid();
        if L::D == 2 && axis == 1 {
            // A 2D bed or roof: for each direction the ghost values of the whole face form one
            // contiguous row (the layer's opposite population shifted by c_x), so copy rows.
            let nx = grid.nx();
            let layer = if inward > 0 { 0 } else { grid.ny() - 1 };
            let r_layer = grid.line(layer, 0);
            for &(i, ladd) in &moving {
                let c = L::C[i];
                let r_ghost = (r_layer as i64 - c[1] as i64) as usize;
                let src = f.index(L::OPPOSITE[i], 1, r_layer);
                let dst = f.index(i, (1 - c[0] as i64) as usize, r_ghost);
                // Opposite directions share a weight, so the stored values copy as they are.
                f.data_mut().copy_within(src..src + nx, dst);
                if ladd != T::zero() {
                    for k in dst..dst + nx {
                        let value = f.value_at(i, k) + ladd;
                        f.set_value_at(i, k, value);
                    }
                }
                // The diagonal link at each end of the row crosses the corner point.
                for x in [0, nx - 1] {
                    let cell = [x, layer, 0];
                    if let Some(corner) = self.corner_ladd::<L>(&grid, face, cell, i, wall) {
                        let value = own(f, L::OPPOSITE[i], cell) + corner;
                        f.set_value_at(i, dst + x, value);
                    }
                }
            }
            return;
        }
        Self::for_each_node(&grid, face, |cell| {
            for &(i, ladd) in &moving {
                let ladd = self
                    .corner_ladd::<L>(&grid, face, cell, i, wall)
                    .unwrap_or(ladd);
                let value = own(f, L::OPPOSITE[i], cell) + ladd;
                set_ghost(f, i, cell, value);
            }
        });
    }

    /// The moving-wall term of the link that `cell` pulls population `i` through, where it leaves
    /// through an edge or corner where `face` meets other walls; `None` for a link through the
    /// face alone.
    ///
    /// Such a link crosses the wall exactly at the edge, where the wall velocity jumps between
    /// the walls that meet there (the lid-driven cavity's corner singularity). It bounces back
    /// with the mean of their velocities, so that every wall writing this halo slot writes the
    /// same value whatever the order, and a lid meeting a resting wall pushes half as hard there.
    fn corner_ladd<L: Lattice>(
        &self,
        grid: &lbm_core::Grid,
        face: Face,
        cell: [usize; 3],
        i: usize,
        wall: [T; 3],
    ) -> Option<T> {
        let n = [grid.nx(), grid.ny(), grid.nz()];
        let mut sum = [wall[0].f64(), wall[1].f64(), wall[2].f64()];
        let mut walls = 1usize;
        for b in (0..L::D).filter(|&b| b != face.axis()) {
            // The node pulls population i from cell - c_i: that is where the link leaves.
            let to = cell[b] as i64 - L::C[i][b] as i64;
            let crossed = if to < 0 {
                Face::from_axis(b, true)
            } else if to >= n[b] as i64 {
                Face::from_axis(b, false)
            } else {
                continue;
            };
            if let Side::Wall(v) = self.side(crossed) {
                for a in 0..3 {
                    sum[a] += v[a].f64();
                }
                walls += 1;
            }
        }
        if walls == 1 {
            return None;
        }
        Some(ladd_term::<L, T>(i, sum.map(|s| s / walls as f64)))
    }

    /// What the node `cell` of `face` touches along the other axes.
    fn corner<L: Lattice>(&self, grid: &lbm_core::Grid, face: Face, cell: [usize; 3]) -> Corner {
        let n = [grid.nx(), grid.ny(), grid.nz()];
        let mut touched = (0..L::D).filter(|&a| a != face.axis()).flat_map(|a| {
            let low = (cell[a] == 0).then(|| Face::from_axis(a, true));
            let high = (cell[a] == n[a] - 1).then(|| Face::from_axis(a, false));
            low.into_iter().chain(high)
        });
        let mut walls = touched.by_ref().filter(|&f| !self.side(f).continues());
        match (walls.next(), walls.next()) {
            (None, _) => Corner::None,
            (Some(wall), None) if matches!(self.side(wall), Side::Wall(_)) => Corner::Wall(wall),
            _ => Corner::Closed,
        }
    }

    fn fill_zou_he<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
        rule: ZouHe,
    ) {
        assert!(
            L::D == 2 && L::Q == 9,
            "Zou-He sides are implemented for D2Q9 only (check DomainSides::supported_on)"
        );
        let grid = *f.grid();
        let (axis, inward) = (face.axis(), face.inward());
        let tangential = 1 - axis;
        let height = [grid.nx(), grid.ny()][tangential] as f64;
        let mut normal = [0i32; 3];
        normal[axis] = inward;
        Self::for_each_node(&grid, face, |cell| {
            let unknown = |i: usize| L::C[i][axis] == inward;
            // Known populations: pulled from inside, along the side or from a wall halo.
            let mut known = [0.0f64; 9];
            for (i, k) in known.iter_mut().enumerate() {
                *k = pulled(f, i, cell).f64();
            }
            match self.corner::<L>(&grid, face, cell) {
                Corner::None => {}
                Corner::Wall(wall) => {
                    zou_he_wall_corner::<L, T, S>(
                        f, cell, &known, axis, inward, wall, rule, height,
                    );
                    return;
                }
                Corner::Closed => {
                    for i in (0..L::Q).filter(|&i| unknown(i)) {
                        let value = own(f, L::OPPOSITE[i], cell);
                        set_ghost(f, i, cell, value);
                    }
                    return;
                }
            }
            let pulled_f = |i: usize| known[i];
            let c_n = |i: usize| L::C[i][axis] * inward;
            let mut tangent_sum = 0.0; // sum over c.n = 0 (rest included)
            let mut outgoing = 0.0; // sum over c.n < 0
            for i in 0..L::Q {
                match c_n(i) {
                    0 => tangent_sum += pulled_f(i),
                    -1 => outgoing += pulled_f(i),
                    _ => {}
                }
            }
            let (rho, u) = match rule {
                ZouHe::Velocity(profile, time) => {
                    let s = cell[tangential] as f64 + 0.5;
                    let un = profile.velocity(s, height, time);
                    let rho = (tangent_sum + 2.0 * outgoing) / (1.0 - un);
                    let mut u = [0.0; 3];
                    u[axis] = un * inward as f64;
                    (rho, u)
                }
                ZouHe::Pressure(rho) => {
                    let un = 1.0 - (tangent_sum + 2.0 * outgoing) / rho;
                    let mut u = [0.0; 3];
                    u[axis] = un * inward as f64;
                    (rho, u)
                }
            };
            let u_n = u[axis] * inward as f64;
            for i in (0..L::Q).filter(|&i| unknown(i)) {
                let opp = pulled_f(L::OPPOSITE[i]);
                let t = [L::C[i][0] - normal[0], L::C[i][1] - normal[1], 0];
                let value = if t == [0, 0, 0] {
                    opp + 2.0 / 3.0 * rho * u_n
                } else {
                    let u_t: f64 = (0..2).map(|a| t[a] as f64 * u[a]).sum();
                    let along: f64 = (0..L::Q)
                        .filter(|&j| c_n(j) == 0)
                        .map(|j| {
                            let ct: i32 = (0..2).map(|a| L::C[j][a] * t[a]).sum();
                            ct as f64 * pulled_f(j)
                        })
                        .sum();
                    opp + rho * u_n / 6.0 + 0.5 * rho * u_t - 0.5 * along
                };
                set_ghost(f, i, cell, T::c(value));
            }
        });
    }

    pub(crate) fn fill_inflow<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
        profile: Profile,
        time: u64,
    ) {
        let grid = *f.grid();
        let (axis, inward) = (face.axis(), face.inward());
        let tangential = usize::from(axis == 0);
        let height = [grid.nx(), grid.ny(), grid.nz()][tangential] as f64;
        Self::for_each_node(&grid, face, |cell| {
            // At a wall corner the wall's diagonal stays: it already bounced back.
            let wall = match self.corner::<L>(&grid, face, cell) {
                Corner::Wall(wall) => Some(wall),
                _ => None,
            };
            let from_wall = |i: usize| wall.is_some_and(|w| L::C[i][w.axis()] == w.inward());
            let u_n = profile.velocity(cell[tangential] as f64 + 0.5, height, time);
            // The node's own density (collision conserves it) scales the injected momentum, so
            // the inlet sets the velocity rather than the mass flux rho0 u: with rho0 = 1 and a
            // do-nothing outlet the density would drift up and the velocity down.
            let rho: f64 = (0..L::Q).map(|i| own(f, i, cell).f64()).sum();
            for i in (0..L::Q).filter(|&i| L::C[i][axis] == inward && !from_wall(i)) {
                // c_i . u with u = u_n along the inward normal: c_i[axis] * inward = 1.
                let ladd = 2.0 * L::W[i] * rho * u_n / L::CS2;
                let value = own(f, L::OPPOSITE[i], cell) + T::c(ladd);
                set_ghost(f, i, cell, value);
            }
        });
    }

    fn fill_open_pressure<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
        rho: f64,
    ) {
        let grid = *f.grid();
        let (axis, inward) = (face.axis(), face.inward());
        Self::for_each_node(&grid, face, |cell| {
            let wall = match self.corner::<L>(&grid, face, cell) {
                Corner::Wall(wall) => Some(wall),
                _ => None,
            };
            let from_wall = |i: usize| wall.is_some_and(|w| L::C[i][w.axis()] == w.inward());
            let (mut density, mut momentum) = (0.0, [0.0f64; 3]);
            for i in 0..L::Q {
                let v = own(f, i, cell).f64();
                density += v;
                for a in 0..L::D {
                    momentum[a] += v * L::C[i][a] as f64;
                }
            }
            let u = momentum.map(|m| m / density);
            let u2: f64 = u.iter().map(|v| v * v).sum();
            for i in (0..L::Q).filter(|&i| L::C[i][axis] == inward && !from_wall(i)) {
                let cu: f64 = (0..L::D).map(|a| L::C[i][a] as f64 * u[a]).sum();
                let even = 2.0
                    * L::W[i]
                    * rho
                    * (1.0 + cu * cu / (2.0 * L::CS2 * L::CS2) - u2 / (2.0 * L::CS2));
                let value = T::c(even) - own(f, L::OPPOSITE[i], cell);
                set_ghost(f, i, cell, value);
            }
        });
    }

    pub(crate) fn fill_outflow<L: Lattice, S: Stored<T>>(
        &self,
        f: &mut Populations<L, T, S>,
        face: Face,
    ) {
        let grid = *f.grid();
        let (axis, inward) = (face.axis(), face.inward());
        Self::for_each_node(&grid, face, |cell| {
            let mut inner = cell;
            inner[axis] = (cell[axis] as i64 + inward as i64) as usize;
            // At a wall corner the wall's diagonal stays: it already bounced back.
            let wall = match self.corner::<L>(&grid, face, cell) {
                Corner::Wall(wall) => Some(wall),
                _ => None,
            };
            let from_wall = |i: usize| wall.is_some_and(|w| L::C[i][w.axis()] == w.inward());
            for i in (0..L::Q).filter(|&i| L::C[i][axis] == inward && !from_wall(i)) {
                let value = pulled(f, i, inner);
                set_ghost(f, i, cell, value);
            }
        });
    }
}

/// Where a node of an open side sits relative to the other sides.
#[derive(Clone, Copy)]
enum Corner {
    /// Inside the side: only periodic neighbours.
    None,
    /// At the end of the side next to exactly one wall (and otherwise periodic sides).
    Wall(Face),
    /// Next to two non-periodic sides or to another open side.
    Closed,
}

/// Zou-He at a node that touches `wall`: the unknowns are the normal population and the diagonal
/// leaving the wall (the other diagonal came from the wall). Mass, normal momentum and the
/// wall-normal momentum (zero) fix them and, on a velocity side, rho.
#[allow(clippy::too_many_arguments)]
fn zou_he_wall_corner<L: Lattice, T: Real, S: Stored<T>>(
    f: &mut Populations<L, T, S>,
    cell: [usize; 3],
    known: &[f64; 9],
    axis: usize,
    inward: i32,
    wall: Face,
    rule: ZouHe,
    height: f64,
) {
    let (wall_axis, wall_inward) = (wall.axis(), wall.inward());
    let unknown = |i: usize| L::C[i][axis] == inward && L::C[i][wall_axis] != wall_inward;
    let (mut mass, mut normal_momentum, mut wall_momentum) = (0.0, 0.0, 0.0);
    for (i, &value) in known.iter().enumerate().filter(|&(i, _)| !unknown(i)) {
        mass += value;
        normal_momentum += (L::C[i][axis] * inward) as f64 * value;
        wall_momentum += (L::C[i][wall_axis] * wall_inward) as f64 * value;
    }
    let rho = match rule {
        ZouHe::Velocity(profile, time) => {
            let s = cell[wall_axis] as f64 + 0.5;
            let u_n = profile.velocity(s, height, time);
            // rho (1 - u_n) = mass - normal momentum, the unknowns both carrying c.n = 1.
            (mass - normal_momentum) / (1.0 - u_n)
        }
        ZouHe::Pressure(rho) => rho,
    };
    // The leaving diagonal carries c.w = -1; the wall-normal velocity is zero.
    let diagonal = wall_momentum;
    let normal_population = rho - mass - diagonal;
    for i in (0..L::Q).filter(|&i| unknown(i)) {
        let value = if L::C[i][wall_axis] == 0 {
            normal_population
        } else {
            diagonal
        };
        set_ghost(f, i, cell, T::c(value));
    }
}

#[derive(Clone, Copy)]
enum ZouHe {
    Velocity(Profile, u64),
    Pressure(f64),
}

/// Halo coordinates (x, line) of the cell `cell - c_i`.
fn source<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    i: usize,
    cell: [usize; 3],
) -> (usize, usize) {
    let c = L::C[i];
    let xt = (cell[0] as i64 + 1 - c[0] as i64) as usize;
    let yt = (cell[1] as i64 + 1 - c[1] as i64) as usize;
    let zt = if L::D == 3 {
        (cell[2] as i64 + 1 - c[2] as i64) as usize
    } else {
        0
    };
    (xt, f.grid().line_total(yt, zt))
}

/// Ladd's moving-wall term 2 w_i rho0 (c_i . u_w) / cs^2 (rho0 = 1) of direction `i`.
fn ladd_term<L: Lattice, T: Real>(i: usize, wall: [f64; 3]) -> T {
    let cu: f64 = (0..L::D).map(|a| L::C[i][a] as f64 * wall[a]).sum();
    T::c(2.0 * L::W[i] * cu / L::CS2)
}

/// Population `i` the node `cell` will pull (post-collision value at `cell - c_i`).
pub(crate) fn pulled<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    i: usize,
    cell: [usize; 3],
) -> T {
    let (xt, r) = source(f, i, cell);
    f.value_at(i, f.index(i, xt, r))
}

/// Writes the value node `cell` will pull as population `i`.
pub(crate) fn set_ghost<L: Lattice, T: Real, S: Stored<T>>(
    f: &mut Populations<L, T, S>,
    i: usize,
    cell: [usize; 3],
    value: T,
) {
    let (xt, r) = source(f, i, cell);
    let k = f.index(i, xt, r);
    f.set_value_at(i, k, value);
}

/// The node's own post-collision population `i`.
fn own<L: Lattice, T: Real, S: Stored<T>>(
    f: &Populations<L, T, S>,
    i: usize,
    cell: [usize; 3],
) -> T {
    f.get(i, cell[0], cell[1], cell[2])
}
