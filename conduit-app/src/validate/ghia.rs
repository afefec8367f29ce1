//! Ghia, Ghia & Shin (1982), J. Comput. Phys. 48:387-411: the lid-driven cavity's centreline
//! velocities (Tables I and II) as the cavity case compares with them, with the entries left out
//! and the tolerance at each Reynolds number.

/// Reynolds numbers Ghia tabulates.
pub const GHIA_RE: [u32; 7] = [100, 400, 1000, 3200, 5000, 7500, 10000];

/// Table entries left out of the comparison, as (table, Re, coordinate): each breaks the trend
/// of its neighbours (see the data files' notes); they are still listed in the report's points.
pub(super) const GHIA_SUSPECT: [(Table, u32, f64); 1] = [(Table::V, 400, 0.9063)];

/// Which of Ghia's two tables.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Table {
    /// Table I: u / U along the vertical centreline.
    U,
    /// Table II: v / U along the horizontal centreline.
    V,
}

impl Table {
    /// The key the report uses for the table.
    pub(super) fn name(self) -> &'static str {
        match self {
            Table::U => "u_vertical_centerline",
            Table::V => "v_horizontal_centerline",
        }
    }
}

/// Whether Ghia's entry at `s` of `table` for `re` is one of the suspect ones.
pub(super) fn suspect(table: Table, re: u32, s: f64) -> bool {
    GHIA_SUSPECT
        .iter()
        .any(|&(t, r, at)| t == table && r == re && (at - s).abs() < 1e-6)
}

/// The tolerance on the centreline differences at `re`: Ghia's 129-point grid (257 from
/// Re 5000 on) resolves the thin wall layers of the higher Reynolds numbers less well.
pub fn ghia_tolerance(re: u32) -> f64 {
    match re {
        ..1000 => 0.02,
        1000 => 0.03,
        _ => 0.05,
    }
}

pub(super) const GHIA_U: &str = include_str!("../../data/ghia1982_u_vertical_centerline.csv");
pub(super) const GHIA_V: &str = include_str!("../../data/ghia1982_v_horizontal_centerline.csv");

/// Ghia's points `(coordinate, value)` for `re` from one of the two tables.
pub fn ghia_table(table: &str, re: u32) -> Option<Vec<(f64, f64)>> {
    let column = GHIA_RE.iter().position(|&r| r == re)? + 2;
    let rows = table
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("grid"))
        .filter_map(|l| {
            let cols: Vec<f64> = l.split(',').filter_map(|c| c.trim().parse().ok()).collect();
            (cols.len() > column).then(|| (cols[1], cols[column]))
        })
        .collect();
    Some(rows)
}

/// Linear interpolation of node values at (k + 1/2) / n with wall values at 0 and 1.
pub fn interpolate(nodes: &[f64], low_wall: f64, high_wall: f64, s: f64) -> f64 {
    let n = nodes.len();
    let pos = s * n as f64 - 0.5; // in node units
    if pos <= 0.0 {
        let t = (s * n as f64) / 0.5;
        return low_wall + (nodes[0] - low_wall) * t.clamp(0.0, 1.0);
    }
    if pos >= (n - 1) as f64 {
        let t = ((1.0 - s) * n as f64) / 0.5;
        return high_wall + (nodes[n - 1] - high_wall) * t.clamp(0.0, 1.0);
    }
    let k = pos.floor() as usize;
    let t = pos - k as f64;
    nodes[k] * (1.0 - t) + nodes[k + 1] * t
}
