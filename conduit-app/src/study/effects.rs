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
}

/// Runs every variant of `base` to its end (`duration` overrides the scene's run length).
pub fn run(base: &Scene, duration: Option<f64>) -> Result<Vec<EffectRow>> {
    let mut rows = Vec::new();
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
        rows.push(EffectRow {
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
pub const CSV_HEADER: &str = "variant,switched_off,models,steps,stable,wall_seconds,fluid_s,boundaries_s,particles_s,collisions_s,output_s";

/// Writes `effects.csv`.
pub fn write_csv(path: &Path, rows: &[EffectRow]) -> Result<()> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        let p = r.phases;
        writeln!(
            text,
            "{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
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
            p.output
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
         | switched off | models | steps | stable | total | fluid | boundaries | particles | collisions | ms per step | vs all |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let per_step = |r: &EffectRow| 1e3 * r.wall_seconds / r.steps.max(1) as f64;
    let all = rows.first().map(per_step).unwrap_or(f64::NAN);
    for r in rows {
        let p = r.phases;
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} |\n",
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
            per_step(r) / all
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
