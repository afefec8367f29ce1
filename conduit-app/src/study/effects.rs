//! What each effect of a conduit scene costs: the scene with each effect switched off in turn,
//! the time of every phase beside the total.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

use crate::dispatch::OperatorArg;
use crate::run::{Options, Phases, Run};
use crate::scene::{ForceModel, Scene};

/// One variant of the scene.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Short name (`all`, `no-rotation`, ...).
    pub name: &'static str,
    /// What was switched off.
    pub what: &'static str,
    /// The scene.
    pub scene: Scene,
    /// Why this variant may be stopped by the health monitor (None: it must complete).
    pub may_stop: Option<&'static str>,
}

/// The scene as given, then with each effect switched off in turn: rotation, lift, added mass,
/// collisions, gravity, each force model, the particles altogether, and the entropic operator
/// (BGK instead, which the default scene's tau = 0.5005 does not survive: reported as stopped).
pub fn variants(base: &Scene) -> Vec<Variant> {
    let with = |name, what, edit: &dyn Fn(&mut Scene)| {
        let mut scene = base.clone();
        scene.run.field_interval = 0.0;
        edit(&mut scene);
        Variant {
            name,
            what,
            scene,
            may_stop: None,
        }
    };
    let stops = |mut v: Variant, why| {
        v.may_stop = Some(why);
        v
    };
    vec![
        with("all", "nothing", &|_| {}),
        with("no-rotation", "disk rotation", &|s| {
            s.effects.rotation = false
        }),
        with("no-lift", "lift (explicit model)", &|s| {
            s.effects.lift = false
        }),
        with("no-added-mass", "added mass (explicit model)", &|s| {
            s.effects.added_mass = false
        }),
        stops(
            with("no-collisions", "contacts", &|s| {
                s.effects.collisions = false
            }),
            "without contacts the disks sink through the bed and squeeze the fluid under them",
        ),
        with("no-gravity", "gravity and buoyancy", &|s| {
            s.effects.gravity = false
        }),
        with("resolved-only", "the explicit model", &|s| {
            s.particles.force_models = vec![ForceModel::Resolved]
        }),
        with("explicit-only", "the resolved model", &|s| {
            s.particles.force_models = vec![ForceModel::Explicit]
        }),
        with("fluid-only", "the particles", &|s| s.particles.disk.clear()),
        stops(
            with("bgk", "the entropic operator (BGK)", &|s| {
                s.lattice.operator = OperatorArg::Bgk
            }),
            "BGK at tau = 0.5005 on this grid (the entropic operator is what keeps it stable)",
        ),
    ]
}

/// One variant's timing.
#[derive(Clone, Debug, Serialize)]
pub struct EffectRow {
    /// Variant name.
    pub variant: String,
    /// What it switched off.
    pub switched_off: String,
    /// Models run (`resolved`, `explicit`, or `fluid`).
    pub models: Vec<String>,
    /// Steps run.
    pub steps: u64,
    /// Whether it ran to the end.
    pub stable: bool,
    /// Why it may stop early (empty: it must complete).
    pub may_stop: String,
    /// Stepping wall time (s).
    pub wall_seconds: f64,
    /// Time per phase (s).
    pub phases: Phases,
    /// Mean distance (m) between this variant's disk positions and those of the scene with
    /// every effect on, over the samples (model, disk, step) both have; NaN where they share
    /// none (the fluid-only variant has no disks).
    pub shift_m: f64,
}

/// A disk's position (m) in one sample: model name, disk, step, centre.
type Position = (String, usize, u64, [f64; 2]);

/// Mean distance between the positions of `samples` and those of `base` at the same model
/// name, disk and step (NaN where none match).
fn mean_shift(base: &[Position], samples: &[Position]) -> f64 {
    use std::collections::HashMap;
    let at: HashMap<(&str, usize, u64), [f64; 2]> = base
        .iter()
        .map(|(m, k, s, p)| ((m.as_str(), *k, *s), *p))
        .collect();
    let (mut sum, mut count) = (0.0, 0usize);
    for (m, k, s, p) in samples {
        if let Some(q) = at.get(&(m.as_str(), *k, *s)) {
            sum += (p[0] - q[0]).hypot(p[1] - q[1]);
            count += 1;
        }
    }
    if count == 0 {
        f64::NAN
    } else {
        sum / count as f64
    }
}

/// Runs every variant of `base` to its end (`duration` overrides the scene's run length).
pub fn run(base: &Scene, duration: Option<f64>) -> Result<Vec<EffectRow>> {
    let mut rows = Vec::new();
    let mut baseline: Option<Vec<Position>> = None;
    for mut v in variants(base) {
        if let Some(d) = duration {
            v.scene.run.duration = d;
        }
        let mut run =
            Run::new(v.scene.clone()).with_context(|| format!("effects variant {}", v.name))?;
        run.run_to_end(&Options::default())?;
        let o = run.outcome();
        crate::errln!(
            "effects: {}: {} steps, {:.3} s{}",
            v.name,
            o.steps,
            o.wall_seconds,
            if o.failure.is_some() {
                " (stopped by the health monitor)"
            } else {
                ""
            }
        );
        let positions: Vec<Position> = o
            .samples
            .iter()
            .map(|x| (o.models[x.model].clone(), x.particle, x.step, x.position))
            .collect();
        // The first variant switches nothing off: the others are measured against it.
        let shift_m = match &baseline {
            Some(b) => mean_shift(b, &positions),
            None => 0.0,
        };
        baseline.get_or_insert(positions);
        rows.push(EffectRow {
            shift_m,
            variant: v.name.into(),
            switched_off: v.what.into(),
            models: o.models.clone(),
            steps: o.steps,
            stable: o.failure.is_none(),
            may_stop: v.may_stop.unwrap_or_default().into(),
            wall_seconds: o.wall_seconds,
            phases: o.phases,
        });
    }
    Ok(rows)
}

/// Header of `effects.csv`.
pub const CSV_HEADER: &str = "variant,switched_off,models,steps,stable,wall_seconds,fluid_s,boundaries_s,particles_s,collisions_s,output_s,shift_m";

/// Writes `effects.csv`.
pub fn write_csv(path: &Path, rows: &[EffectRow]) -> Result<()> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        let p = r.phases;
        writeln!(
            text,
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6e}",
            r.variant,
            r.switched_off,
            r.models.join("+"),
            r.steps,
            r.stable,
            r.wall_seconds,
            p.fluid,
            p.boundaries,
            p.particles,
            p.collisions,
            p.output,
            r.shift_m
        )
        .expect("writing to a String");
    }
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// The markdown table: per variant, steps, total and phase times, and the total per step against
/// the scene with every effect on.
pub fn markdown(rows: &[EffectRow]) -> String {
    let mut s = String::from(
        "## What each effect costs (phase times in s, summed over the force models)\n\n\
         | switched off | models | steps | stable | total | fluid | boundaries | particles | collisions | ms per step | vs all | moves the disks by (mm) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let per_step = |r: &EffectRow| 1e3 * r.wall_seconds / r.steps.max(1) as f64;
    let all = rows.first().map(per_step).unwrap_or(f64::NAN);
    for r in rows {
        let p = r.phases;
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {} |\n",
            r.switched_off,
            r.models.join(", "),
            r.steps,
            r.stable,
            r.wall_seconds,
            p.fluid,
            p.boundaries,
            p.particles,
            p.collisions,
            per_step(r),
            per_step(r) / all,
            if r.shift_m.is_finite() {
                format!("{:.3}", 1e3 * r.shift_m)
            } else {
                "-".into()
            }
        ));
    }
    for r in rows.iter().filter(|r| !r.stable && !r.may_stop.is_empty()) {
        s.push_str(&format!(
            "\n{} stopped at step {}: {}.",
            r.variant, r.steps, r.may_stop
        ));
    }
    s.push_str("\nms per step is the comparable figure where a variant stopped early.\n");
    s
}

/// `effects.png`: per variant, the time per step against the scene with every effect on, and how
/// far switching the effect off moves the disks (mean distance, mm).
pub fn draw(path: &Path, rows: &[EffectRow]) -> Result<()> {
    use plotters::prelude::*;
    crate::canvas::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw {}: {e}", path.display());
    let root = crate::canvas::Canvas::new(path, (1400, 120 + 44 * rows.len().max(1) as u32))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(
            "What each effect costs and what it changes (the scene with the effect switched off)",
            ("sans-serif", 18),
        )
        .map_err(|e| err(&e))?;
    let per_step = |r: &EffectRow| 1e3 * r.wall_seconds / r.steps.max(1) as f64;
    let all = rows.first().map(per_step).unwrap_or(1.0);
    let names: Vec<String> = rows
        .iter()
        .map(|r| {
            if r.stable {
                r.switched_off.clone()
            } else {
                format!("{} (stopped at step {})", r.switched_off, r.steps)
            }
        })
        .collect();
    let n = rows.len() as f64;
    let panels = root.split_evenly((1, 2));
    type Measure = Box<dyn Fn(&EffectRow) -> f64>;
    let columns: [(&str, Measure); 2] = [
        (
            "time per step / time with every effect on (-)",
            Box::new(move |r: &EffectRow| per_step(r) / all),
        ),
        (
            "mean distance the disks move (mm)",
            Box::new(|r: &EffectRow| 1e3 * r.shift_m),
        ),
    ];
    for (k, (panel, (label, value))) in panels.iter().zip(columns.iter()).enumerate() {
        let hi = rows
            .iter()
            .map(value)
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max)
            .max(1e-9)
            * 1.15;
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(if k == 0 { 330 } else { 10 })
            .build_cartesian_2d(0.0..hi, -0.5..n - 0.5)
            .map_err(|e| err(&e))?;
        let names = names.clone();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc(*label)
            .y_labels(rows.len())
            .y_label_formatter(&move |v| {
                let i = v.round();
                if k == 0 && (v - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_label_formatter(&|v| format!("{v:.2}"))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        let colour = if k == 0 { BLUE } else { RGBColor(200, 90, 20) };
        chart
            .draw_series(rows.iter().enumerate().filter_map(|(i, r)| {
                let v = value(r);
                v.is_finite().then(|| {
                    Rectangle::new(
                        [(0.0, i as f64 - 0.3), (v, i as f64 + 0.3)],
                        colour.mix(0.7).filled(),
                    )
                })
            }))
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The rows of an `effects.csv` written by [`write_csv`] (files written before `shift_m`
/// existed read as NaN there); errors name the file and line.
pub fn read_csv(path: &Path) -> Result<Vec<EffectRow>> {
    use super::{field, read_rows};
    let older = CSV_HEADER.trim_end_matches(",shift_m");
    let first = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read {}", path.display()))?
        .lines()
        .next()
        .map(|l| l.trim().to_string());
    let rows = if first.as_deref() == Some(older) {
        read_rows(path, older, 11..=11)?
    } else {
        read_rows(path, CSV_HEADER, 12..=12)?
    };
    rows.into_iter()
        .map(|(line, f)| {
            let get = |k: usize, column: &str| field::<f64>(path, line, &f, k, column);
            Ok(EffectRow {
                variant: f[0].clone(),
                switched_off: f[1].clone(),
                models: f[2].split('+').map(String::from).collect(),
                steps: field(path, line, &f, 3, "steps")?,
                stable: field(path, line, &f, 4, "stable")?,
                may_stop: String::new(),
                wall_seconds: get(5, "wall_seconds")?,
                phases: Phases {
                    fluid: get(6, "fluid_s")?,
                    boundaries: get(7, "boundaries_s")?,
                    particles: get(8, "particles_s")?,
                    collisions: get(9, "collisions_s")?,
                    output: get(10, "output_s")?,
                },
                shift_m: if f.len() > 11 {
                    get(11, "shift_m")?
                } else {
                    f64::NAN
                },
            })
        })
        .collect()
}
