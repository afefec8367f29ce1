//! Reports of the particle cases: sedimentation by grid refinement, drafting-kissing-tumbling.

use std::path::Path;

use anyhow::{Result, bail};
use serde_json::json;

use super::blank_report;
use super::plot::{Panel, Series};
use super::settling::{DEFAULT_TAU, SettlingCase, settled, terminal_velocity, write_trajectories};
use super::{OperatorArgs, check_above};
use crate::dispatch::{LatticeArg, StreamingArg};
use crate::report::Report;

/// Reference of the sedimentation case.
pub const SEDIMENTATION_REFERENCE: &str = "grid convergence of the terminal velocity (single disk settling in a closed channel, Wan & Turek 2006 style setup, refdata/particle_benchmarks.csv); in the Stokes regime the settled speed against Faxen's (1946) drag on a cylinder midway between two plane walls (Happel & Brenner 1965, Low Reynolds Number Hydrodynamics, sec. 7-5)";
/// Reference of the DKT case.
pub const DKT_REFERENCE: &str = "drafting, kissing and tumbling of two disks (Fortes, Joseph & Lundgren 1987; Glowinski et al. 2001, J. Comput. Phys. 169:363; setup of OpenLB's dkt2d, refdata/particle_benchmarks.csv)";

/// Faxen's drag is the reference where its own settling Reynolds number U d / nu is at most
/// this: a cylinder confined between walls has a regular inertial correction, O(Re), to its
/// Stokes drag (no Oseen paradox), so at Re 0.1 it is of the order of a per cent.
pub const STOKES_REGIME_REYNOLDS: f64 = 0.1;
/// Narrowest channel (in diameters) where Faxen's series is the reference: at k = d / W = 1/3
/// its last term is 3e-4 of the sum, at k = 1/2 it is 15% and the truncation no longer small.
pub const STOKES_NARROWEST_CHANNEL: f64 = 3.0;
/// Largest relative difference between the settled speed and Faxen's Stokes-limit speed
/// (issue 18: 5% at 16 cells per diameter).
pub const STOKES_TOLERANCE: f64 = 0.05;
/// Largest change of the terminal velocity between the two finest grids.
pub const CONVERGENCE_TOLERANCE: f64 = 0.02;
/// Smallest share of the free fall a chosen case must have settled for.
pub const SETTLED_FRACTION: f64 = 0.5;

/// The particle cases run D2Q9 in the case's operator and precision.
fn label_and_judge(report: &mut Report, case: &SettlingCase) {
    report.stamp(
        &crate::report::Provenance::new(
            LatticeArg::D2q9,
            case.operator.operator,
            case.precision,
            case.kernel,
        )
        .with_streaming(case.streaming),
    );
    report.judge();
}

/// `conduit validate sedimentation`: one run of `case` per resolution (cells per diameter
/// `ns`): the largest and the settled speed, the terminal Reynolds number and drag coefficient,
/// their change with the grid, and in the Stokes regime the error against Faxen's drag.
///
/// `custom` (a case other than the default) is judged by the settled speed and the share of
/// the free fall it covers, the default case by its largest speed, as before.
pub fn sedimentation(
    case: &SettlingCase,
    custom: bool,
    ns: &[usize],
    out: Option<&Path>,
) -> Result<Report> {
    if ns.len() < 2 || ns.windows(2).any(|w| w[1] <= w[0]) {
        bail!("--n = {ns:?} is out of range: at least two increasing resolutions");
    }
    let mut rows = Vec::new();
    let mut speeds = Vec::new();
    let mut settled_speeds = Vec::new();
    let mut report = blank_report(
        "sedimentation",
        "d2q9",
        *ns.last().unwrap_or(&0),
        SEDIMENTATION_REFERENCE,
    );
    let mut stable = true;
    let mut updates = 0.0;
    let u_ref = case.reference_speed();
    let stokes = case.stokes_channel_speed();
    let stokes_reynolds = stokes * case.diameter / case.viscosity;
    let width_diameters = case.width / case.diameter;
    let stokes_judged =
        stokes_reynolds <= STOKES_REGIME_REYNOLDS && width_diameters >= STOKES_NARROWEST_CHANNEL;
    let reynolds = |v: f64| v * case.diameter / case.viscosity;
    let mut last = None;
    let mut histories = Vec::new();
    for &n in ns {
        let run = case.run(n, 10)?;
        if let Some(dir) = out {
            write_trajectories(&dir.join(format!("trajectories_n{n}.csv")), &run)?;
            histories.push(Series::new(
                format!("{n} cells per diameter"),
                run.samples
                    .iter()
                    .filter(|x| x.particle == 0)
                    .map(|x| (x.time, -x.velocity[1]))
                    .collect(),
            ));
        }
        stable &= run.failure.is_none();
        let v = terminal_velocity(&run, 0);
        let part = settled(&run, case, 0);
        let v_settled = part.map_or(f64::NAN, |p| p.speed);
        report.steps += run.steps;
        report.wall_seconds += run.wall_seconds;
        updates += (run.grid[0] * run.grid[1]) as f64 * run.steps as f64;
        speeds.push(v);
        settled_speeds.push(v_settled);
        rows.push(json!({
            "n": n, "grid": run.grid, "steps": run.steps, "dt_s": run.dt,
            "wall_seconds": run.wall_seconds, "terminal_velocity_m_s": v,
            "particle_reynolds": reynolds(v),
            "settled_velocity_m_s": v_settled,
            "terminal_reynolds": reynolds(v_settled),
            "drag_coefficient": (u_ref / v_settled).powi(2),
            "settled_spread": part.map_or(f64::NAN, |p| p.spread),
            "settled_fraction": part.map_or(0.0, |p| p.fraction()),
            "settled_from_s": part.map(|p| p.from), "settled_to_s": part.map(|p| p.to),
            "settled_vs_stokes": v_settled / stokes - 1.0,
            "health_failure": run.failure,
        }));
        last = part;
    }
    report.mlups = updates / report.wall_seconds.max(1e-12) / 1e6;
    report.stable = stable;
    let k = speeds.len();
    let change = |v: &[f64]| ((v[k - 1] - v[k - 2]) / v[k - 1]).abs();
    let v_settled = settled_speeds[k - 1];
    let error = &mut report.error;
    error.insert("terminal_velocity".into(), speeds[k - 1]);
    error.insert("particle_reynolds".into(), reynolds(speeds[k - 1]));
    error.insert("terminal_velocity_change".into(), change(&speeds));
    error.insert("terminal_reynolds".into(), reynolds(v_settled));
    error.insert("drag_coefficient".into(), (u_ref / v_settled).powi(2));
    error.insert("settled_spread".into(), last.map_or(f64::NAN, |p| p.spread));
    error.insert(
        "settled_fraction".into(),
        last.map_or(0.0, |p| p.fraction()),
    );
    error.insert("terminal_reynolds_change".into(), change(&settled_speeds));
    error.insert("settled_vs_stokes".into(), v_settled / stokes - 1.0);
    let tolerance = &mut report.tolerance;
    if custom {
        // A chosen case is judged by its settled speed: the largest one can be a start-up
        // overshoot or a cell-crossing spike (measured at Re 0.09: 1.5-5% above the settled
        // mean), and a case must have settled for the later half of its free fall.
        tolerance.insert("terminal_reynolds_change".into(), CONVERGENCE_TOLERANCE);
        tolerance.insert("settled_fraction_min".into(), SETTLED_FRACTION);
    } else {
        tolerance.insert("terminal_velocity_change".into(), CONVERGENCE_TOLERANCE);
    }
    if let Some(dir) = out {
        // Faxen's Stokes-limit speed as a reference line where it is the reference.
        let end = histories
            .iter()
            .flat_map(|h| h.points.last().map(|p| p.0))
            .fold(0.0, f64::max);
        let markers = if stokes_judged {
            vec![Series::new(
                "Faxen (1946), Stokes limit between two walls",
                (0..=10).map(|i| (end * i as f64 / 10.0, stokes)).collect(),
            )]
        } else {
            Vec::new()
        };
        super::plot::draw(
            &dir.join("settling.png"),
            &format!(
                "A disk settling in a channel {width_diameters:.0} diameters wide: settling speed"
            ),
            &[Panel {
                title: "disk 0".into(),
                x_label: "time (s)".into(),
                y_label: "settling speed -v_y (m/s)".into(),
                lines: histories,
                markers,
            }],
        )?;
    }
    if stokes_judged {
        tolerance.insert("settled_vs_stokes".into(), STOKES_TOLERANCE);
        // Order at which the error against Faxen falls between the two finest grids.
        let e = |v: f64| (v / stokes - 1.0).abs();
        let order = (e(settled_speeds[k - 2]) / e(settled_speeds[k - 1])).ln()
            / (ns[k - 1] as f64 / ns[k - 2] as f64).ln();
        error.insert("stokes_observed_order".into(), order);
    }
    if k >= 3 {
        // Observed order from three grids of constant ratio r: p = ln(|v1 - v2| / |v2 - v3|) / ln r.
        let r = ns[k - 1] as f64 / ns[k - 2] as f64;
        let (d1, d2) = (speeds[k - 2] - speeds[k - 3], speeds[k - 1] - speeds[k - 2]);
        let order = (d1.abs() / d2.abs()).ln() / r.ln();
        error.insert("observed_order".into(), order);
    }
    report.details = json!({
        "runs": rows, "tau": case.operator.tau, "contact": "e 0.9, mu 0.3",
        "density_ratio": case.particle_density / case.fluid_density,
        "width_diameters": width_diameters,
        "length_diameters": case.height / case.diameter,
        "gravity_m_s2": case.gravity, "duration_s": case.duration,
        "reference_speed_m_s": u_ref, "re_ref": reynolds(u_ref),
        "stokes_velocity_m_s": stokes, "stokes_reynolds": stokes_reynolds,
        "stokes_judged": stokes_judged,
        "settled_part": "the free fall (the disk's surface at least one channel width above the bottom) from the first sample within 2% of its largest settling speed",
    });
    label_and_judge(&mut report, case);
    Ok(report)
}

/// `conduit validate dkt`: closest approach, the time the pair's order flips, no overlap.
pub fn dkt(n: usize, duration: f64, out: Option<&Path>) -> Result<Report> {
    dkt_streaming(n, duration, out, StreamingArg::default())
}

/// [`dkt`] with the streaming scheme `streaming`.
pub fn dkt_streaming(
    n: usize,
    duration: f64,
    out: Option<&Path>,
    streaming: StreamingArg,
) -> Result<Report> {
    let case = SettlingCase {
        duration,
        streaming,
        ..SettlingCase::dkt()
    };
    let run = case.run(n, 20)?;
    if let Some(dir) = out {
        write_trajectories(&dir.join("trajectories.csv"), &run)?;
        let path_of = |k: usize, f: fn(&super::settling::Sample) -> (f64, f64)| {
            run.samples
                .iter()
                .filter(|x| x.particle == k)
                .map(f)
                .collect::<Vec<_>>()
        };
        let names = ["disk 0 (starts below)", "disk 1 (starts above)"];
        super::plot::draw(
            &dir.join("dkt.png"),
            "Drafting, kissing and tumbling of two settling disks",
            &[
                Panel {
                    title: "paths".into(),
                    x_label: "x (m)".into(),
                    y_label: "y (m)".into(),
                    lines: (0..2)
                        .map(|k| {
                            Series::new(names[k], path_of(k, |x| (x.position[0], x.position[1])))
                        })
                        .collect(),
                    markers: Vec::new(),
                },
                Panel {
                    title: "heights".into(),
                    x_label: "time (s)".into(),
                    y_label: "y (m)".into(),
                    lines: (0..2)
                        .map(|k| Series::new(names[k], path_of(k, |x| (x.time, x.position[1]))))
                        .collect(),
                    markers: Vec::new(),
                },
            ],
        )?;
    }
    let mut report = blank_report("dkt", "d2q9", n, DKT_REFERENCE);
    report.steps = run.steps;
    report.wall_seconds = run.wall_seconds;
    report.mlups =
        (run.grid[0] * run.grid[1]) as f64 * run.steps as f64 / run.wall_seconds.max(1e-12) / 1e6;
    report.stable = run.failure.is_none();
    // Pair samples by step: particle 0 starts below, particle 1 above.
    let mut closest = (f64::INFINITY, f64::NAN);
    let mut flip = None;
    let mut pairs = run.samples.chunks_exact(2);
    for pair in pairs.by_ref() {
        let (a, b) = (pair[0], pair[1]);
        let gap =
            (a.position[0] - b.position[0]).hypot(a.position[1] - b.position[1]) - case.diameter;
        if gap < closest.0 {
            closest = (gap, a.time);
        }
        if flip.is_none() && b.position[1] < a.position[1] {
            flip = Some(a.time);
        }
    }
    report.error.insert("min_gap_m".into(), run.min_gap);
    report
        .error
        .insert("closest_approach_time_s".into(), closest.1);
    report
        .error
        .insert("order_flip_time_s".into(), flip.unwrap_or(f64::NAN));
    report
        .error
        .insert("tumbled".into(), if flip.is_some() { 1.0 } else { 0.0 });
    // Drafting then kissing then tumbling: the trailing disk overtakes; the disks never overlap.
    report.tolerance.insert("tumbled_min".into(), 1.0);
    // Touching disks sit at zero gap up to round-off; an overlap is more than 1e-9 of a diameter.
    let overlap = (-run.min_gap).max(0.0) / case.diameter;
    report.error.insert("max_overlap_diameters".into(), overlap);
    report
        .tolerance
        .insert("max_overlap_diameters".into(), 1e-9);
    report.details = json!({
        "grid": run.grid, "dt_s": run.dt, "tau": case.operator.tau, "contacts": run.contacts.len(),
        "first_contact_time_s": run.contacts.first().map(|c| c.0),
        "health_failure": run.failure,
    });
    label_and_judge(&mut report, &case);
    Ok(report)
}

/// `validate sedimentation` options. Without any of `--density-ratio`, `--width`, `--length`,
/// `--re-ref` the case is the default one (a 2.5 mm disk, rho_s / rho_f 1.25, in a 2 cm x 6 cm
/// box of water of nu 1e-5 m^2/s under g 9.81 m/s^2); each option changes one quantity of it.
#[derive(Debug, Clone, clap::Args)]
pub struct SedimentationArgs {
    /// Cells per diameter of each grid, coarse to fine (comma separated).
    #[arg(long, value_delimiter = ',', default_values_t = [8usize, 12, 18], value_parser = super::count, allow_negative_numbers = true)]
    pub n: Vec<usize>,
    /// Write `trajectories_n<N>.csv` (the position and velocity history) for each grid here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Density ratio rho_s / rho_f of disk to water, > 1 [default: 1.25].
    #[arg(long, allow_negative_numbers = true)]
    pub density_ratio: Option<f64>,
    /// Channel width in diameters [default: 8].
    #[arg(long, allow_negative_numbers = true)]
    pub width: Option<f64>,
    /// Channel length (the box's height) in diameters; the disk starts at rest on the
    /// centreline at 2/3 of it [default: 24].
    #[arg(long, allow_negative_numbers = true)]
    pub length: Option<f64>,
    /// Reynolds number u_ref d / nu with u_ref = sqrt(pi d (rho_s / rho_f - 1) g / 2); sets g
    /// [default: 24.5, from g = 9.81 m/s^2].
    #[arg(long, allow_negative_numbers = true)]
    pub re_ref: Option<f64>,
    /// Simulated time (s); the run also stops once the disk's surface is one diameter above the
    /// bottom [default: 0.4 s for the default case; with the options above, the shorter of three
    /// fall times at min(Stokes speed, u_ref) and six viscous times (W/2)^2 / nu].
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Relaxation time (diffusive scaling: dt = (tau - 1/2) dx^2 / (3 nu)).
    #[arg(long, default_value_t = DEFAULT_TAU, allow_negative_numbers = true)]
    pub tau: f64,
    /// Operator options.
    #[command(flatten)]
    pub op: OperatorArgs,
}

impl Default for SedimentationArgs {
    fn default() -> Self {
        Self {
            n: vec![8, 12, 18],
            out: None,
            density_ratio: None,
            width: None,
            length: None,
            re_ref: None,
            duration: None,
            tau: DEFAULT_TAU,
            op: OperatorArgs::default(),
        }
    }
}

impl SedimentationArgs {
    /// Whether any option changes the default case's physics or geometry.
    pub fn is_custom(&self) -> bool {
        self.density_ratio.is_some()
            || self.width.is_some()
            || self.length.is_some()
            || self.re_ref.is_some()
    }

    /// The settling case these options describe.
    pub fn case(&self) -> Result<SettlingCase> {
        let mut case = SettlingCase::sedimentation();
        let d = case.diameter;
        let custom = self.is_custom();
        if let Some(r) = self.density_ratio {
            let r = check_above(
                "--density-ratio",
                r,
                1.0,
                "rho_s / rho_f (a disk that settles)",
            )?;
            case.particle_density = r * case.fluid_density;
        }
        let width = check_above(
            "--width",
            self.width.unwrap_or(case.width / d),
            1.0,
            "the channel width in diameters",
        )?;
        let length = self.length.unwrap_or(case.height / d);
        let shortest = 1.5 * (width + 1.0);
        if !(length > shortest && length.is_finite()) {
            bail!(
                "--length = {length} is out of range: more than 1.5 (width + 1) = {shortest} diameters, so that the disk starts (at 2/3 of the length) more than one width above the bottom"
            );
        }
        if self.width.is_some() || self.length.is_some() {
            case.width = width * d;
            case.height = length * d;
            case.centers = vec![[0.5 * case.width, 2.0 / 3.0 * case.height]];
        }
        if let Some(re) = self.re_ref {
            let re = check_above("--re-ref", re, 0.0, "u_ref d / nu")?;
            let u_ref = re * case.viscosity / d;
            let excess = case.particle_density / case.fluid_density - 1.0;
            case.gravity = 2.0 * u_ref * u_ref / (std::f64::consts::PI * d * excess);
        }
        case.operator = self.op.spec(self.tau, "--tau")?;
        case.precision = self.op.precision;
        case.kernel = self.op.kernel;
        case.streaming = self.op.streaming;
        case.duration = match self.duration {
            Some(t) => check_above("--duration", t, 0.0, "the simulated time in seconds")?,
            None if custom => {
                let fall = case.centers[0][1] - 1.5 * d;
                let speed = case.stokes_channel_speed().min(case.reference_speed());
                let viscous = (0.5 * case.width).powi(2) / case.viscosity;
                (3.0 * fall / speed).min(6.0 * viscous)
            }
            None => case.duration,
        };
        Ok(case)
    }
}

/// `validate dkt` options.
#[derive(Debug, Clone, clap::Args)]
pub struct DktArgs {
    /// Cells per diameter.
    #[arg(long, default_value_t = 10, value_parser = super::count, allow_negative_numbers = true)]
    pub n: usize,
    /// Simulated time (s).
    #[arg(long, default_value_t = 6.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Write trajectories.csv here.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// Streaming scheme (the same results bit for bit).
    #[arg(long, value_enum, default_value_t = StreamingArg::default())]
    pub streaming: StreamingArg,
}

/// `conduit validate sedimentation`.
pub fn sedimentation_command(a: &SedimentationArgs) -> Result<Report> {
    sedimentation(&a.case()?, a.is_custom(), &a.n, a.out.as_deref())
}

/// `conduit validate dkt`.
pub fn dkt_command(a: &DktArgs) -> Result<Report> {
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        bail!(
            "--duration = {} is out of range: a finite value > 0 s",
            a.duration
        );
    }
    dkt_streaming(a.n, a.duration, a.out.as_deref(), a.streaming)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(args: SedimentationArgs, key: &str) {
        let e = args.case().expect_err("refused").to_string();
        assert!(e.contains(key) && e.contains("out of range"), "{e}");
    }

    /// Each option's bad values are refused with the option's name and its range.
    #[test]
    fn bad_sedimentation_options_are_refused_by_name() {
        let d = SedimentationArgs::default;
        refused(
            SedimentationArgs {
                density_ratio: Some(0.9),
                ..d()
            },
            "--density-ratio",
        );
        refused(
            SedimentationArgs {
                density_ratio: Some(f64::NAN),
                ..d()
            },
            "--density-ratio",
        );
        refused(
            SedimentationArgs {
                width: Some(0.5),
                ..d()
            },
            "--width",
        );
        refused(
            SedimentationArgs {
                width: Some(4.0),
                length: Some(7.0),
                ..d()
            },
            "--length",
        );
        refused(
            SedimentationArgs {
                re_ref: Some(-1.0),
                ..d()
            },
            "--re-ref",
        );
        refused(
            SedimentationArgs {
                duration: Some(0.0),
                ..d()
            },
            "--duration",
        );
        refused(SedimentationArgs { tau: 0.5, ..d() }, "--tau");
    }

    /// Without options the case is the default one; with them each changes one quantity: the
    /// width and length in diameters, the start on the centreline at 2/3 of the length, g from
    /// the reference Reynolds number.
    #[test]
    fn the_options_change_one_quantity_each() {
        let default = SedimentationArgs::default().case().unwrap();
        let plain = SettlingCase::sedimentation();
        assert_eq!(default.centers, plain.centers);
        assert_eq!((default.gravity, default.duration), (9.81, 0.4));
        let c = SedimentationArgs {
            density_ratio: Some(1.5),
            width: Some(4.0),
            length: Some(12.0),
            re_ref: Some(2.0),
            ..SedimentationArgs::default()
        }
        .case()
        .unwrap();
        let d = c.diameter;
        assert!((c.width / d - 4.0).abs() < 1e-12 && (c.height / d - 12.0).abs() < 1e-12);
        assert!((c.centers[0][0] - 2.0 * d).abs() < 1e-12);
        assert!((c.centers[0][1] - 8.0 * d).abs() < 1e-12);
        let re_ref = c.reference_speed() * d / c.viscosity;
        assert!((re_ref - 2.0).abs() < 1e-12, "Re_ref {re_ref}");
        assert!((c.particle_density / c.fluid_density - 1.5).abs() < 1e-12);
    }
}
