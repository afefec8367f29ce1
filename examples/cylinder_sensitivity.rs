//! How Schaefer & Turek's cylinder responds to what the benchmark does not fix: where the
//! cylinder sits against the lattice, how long the channel is, which surface rule and which
//! lattice Mach number (docs/accuracy.md, "Schaefer & Turek's cylinder"). The same setup as
//! `conduit validate cylinder` (wet-node Zou-He inlet on the plane x = 0, pressure outlet,
//! halfway walls, TRT), with lbm-core and lbm-boundaries alone.
//!
//! `cargo run --release -p lbm-examples --example cylinder_sensitivity -- [case=2d-1|2d-2]
//! [n=20] [shift=0] [length=2.2] [wall=quadratic|linear|halfway] [u_peak=0.01] [magic=0.1875]`
//!
//! `shift` moves the cylinder downstream by that many cells from (0.2, 0.2); `length` is the
//! channel's length in metres. 2d-1 runs to a steady state and prints cD and cL; 2d-2 runs 16 s
//! and prints cD max and cL max over the second half.

use lbm_boundaries::{
    Boundaries, DomainSides, Face, Obstacle, Profile, Shape, Side, Solid, WallRule,
};
use lbm_core::flags::kind;
use lbm_core::{CellFlags, D2Q9, Grid, Simulation, Trt};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut option = std::collections::HashMap::new();
    for arg in std::env::args().skip(1) {
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| format!("{arg}: options are key=value"))?;
        option.insert(key.to_string(), value.to_string());
    }
    let number = |key: &str, default: f64| -> Result<f64, String> {
        option.get(key).map_or(Ok(default), |v| {
            v.parse()
                .map_err(|_| format!("{key} = {v} is not a number"))
        })
    };
    let periodic = match option.get("case").map_or("2d-1", |s| s.as_str()) {
        "2d-1" => false,
        "2d-2" => true,
        other => return Err(format!("case = {other}: one of 2d-1, 2d-2").into()),
    };
    let wall = match option.get("wall").map_or("quadratic", |s| s.as_str()) {
        "quadratic" => WallRule::Quadratic,
        "linear" => WallRule::Interpolated,
        "halfway" => WallRule::Halfway,
        other => return Err(format!("wall = {other}: one of quadratic, linear, halfway").into()),
    };
    let n = number("n", 20.0)?;
    let (shift, length) = (number("shift", 0.0)?, number("length", 2.2)?);
    let (u_peak, magic) = (number("u_peak", 0.01)?, number("magic", 3.0 / 16.0)?);
    if !(n >= 4.0 && n.fract() == 0.0 && (0.0..0.3).contains(&u_peak) && length >= 0.5) {
        return Err("need an integer n >= 4, 0 < u_peak < 0.3 and length >= 0.5".into());
    }
    let (re, physical_peak) = if periodic { (100.0, 1.5) } else { (20.0, 0.3) };
    // Node i's centre is at i + 1/2; the inlet node's centre is x = 0 (dx = 0.1 / n).
    let nx = (length * 10.0 * n).round() as usize + 1;
    let ny = (4.1 * n).round() as usize;
    let grid = Grid::new_2d(nx, ny)?;
    let centre = [2.0 * n + 0.5 + shift, 2.0 * n];
    let circle = Solid::Circle {
        center: centre,
        radius: 0.5 * n,
    };
    let mut flags = CellFlags::new(grid);
    circle.mark(&mut flags, kind::WALL);
    let u_mean = 2.0 / 3.0 * u_peak;
    let tau = 3.0 * u_mean * n / re + 0.5;
    let flow_through = (4.0 * n / u_mean) as u64;
    let sides = DomainSides::periodic()
        .with_wall(Face::YMin, [0.0; 3])
        .with_wall(Face::YMax, [0.0; 3])
        .with(
            Face::XMin,
            Side::Velocity(Profile::new(Shape::Parabolic, u_peak).ramped(flow_through)),
        )
        .with(Face::XMax, Side::Pressure(1.0));
    let sim = Simulation::<D2Q9, f64, _>::new(grid, Trt::with_magic(tau, magic)?);
    let obstacle = Obstacle::from_flags(&flags, sim.populations(), kind::WALL, [0.0; 3])
        .with_wall_rule(wall, &circle, &flags, sim.populations());
    let mut sim = sim.with_halo(Boundaries::new(sides).with_obstacle(obstacle));
    let coefficient = 2.0 / (u_mean * u_mean * n);
    let started = std::time::Instant::now();
    let label = format!(
        "n {n}, shift {shift}, length {length} m, {wall:?}, u_peak {u_peak}, magic {magic}, tau {tau:.4}"
    );
    if periodic {
        let steps_per_second = physical_peak / u_peak * n / 0.1;
        let (mut cd_max, mut cl_max) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for step in 0..(16.0 * steps_per_second) as u64 {
            sim.step();
            if step as f64 >= 8.0 * steps_per_second {
                let f = sim.halo().obstacles[0].force();
                cd_max = cd_max.max(f[0] * coefficient);
                cl_max = cl_max.max(f[1] * coefficient);
            }
        }
        println!("2D-2 {label}: cD max {cd_max:.5}, cL max {cl_max:.5}");
    } else {
        let mut previous = f64::INFINITY;
        loop {
            sim.run(500);
            let f = sim.halo().obstacles[0].force();
            let cd = f[0] * coefficient;
            if !cd.is_finite() || sim.time() > 200 * flow_through {
                return Err(format!("2D-1 {label}: no steady state (cD {cd})").into());
            }
            if (cd - previous).abs() < 1e-7 * cd.abs() {
                println!("2D-1 {label}: cD {cd:.5}, cL {:.5}", f[1] * coefficient);
                break;
            }
            previous = cd;
        }
    }
    println!(
        "{} steps, {:.1} s",
        sim.time(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
