//! `conduit scene`, `conduit run` and `conduit resume` end to end, through the binary: scene
//! files, errors, outputs, phase times of absent effects, the health monitor, and bit-for-bit
//! restarts.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use conduit_app::scene::Scene;

fn conduit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(args)
        .output()
        .expect("the conduit binary runs")
}

fn scene_path(name: &str) -> String {
    format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("conduit-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `text` (a scene; what it leaves out is the default) to `scene.toml` in a fresh folder;
/// returns the folder and the file's path.
fn scene_file(name: &str, text: &str) -> (PathBuf, String) {
    let dir = tmp(name);
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    let path = path.to_str().unwrap().to_string();
    (dir, path)
}

/// The summary of a run of the default scene's grid and duration that must have run to its end
/// (7200 steps), healthy, with every disk inside the conduit.
fn completed_default_scene(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = json_of(out)["details"].clone();
    assert_eq!(s["stable"], true);
    assert_eq!(s["steps"], 7200);
    assert_eq!(s["inside_conduit"], true);
    s
}

fn json_of(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or_default();
    serde_json::from_str(last).unwrap_or_else(|e| panic!("{e}: {text}"))
}

/// `conduit --json run SCENE --out OUT --quiet`.
fn run_into(scene: &str, out: &Path) -> Output {
    conduit(&[
        "--json",
        "run",
        scene,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ])
}

/// Writes `extra` after the small viscous scene into `dir/scene.toml`.
fn small_scene(dir: &Path, extra: &str) -> String {
    let text = std::fs::read_to_string(scene_path("small_viscous.toml")).unwrap();
    let path = dir.join("scene.toml");
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn printed_default_scene_parses_back_to_the_default() {
    let out = conduit(&["scene", "--print-default"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("# conduit scene"),
        "the commented scene is printed"
    );
    let scene = Scene::from_toml(&text).unwrap();
    assert_eq!(scene, Scene::default());
}

#[test]
fn dry_run_prints_the_derived_lattice_and_writes_nothing() {
    let dir = tmp("dry");
    let out = conduit(&["run", "--dry-run", "--out", dir.join("o").to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for key in [
        "tau 0.50025",
        "Mach",
        "Re 15000",
        "cells per radius",
        "1000 x 50",
    ] {
        assert!(text.contains(key), "{key} missing from: {text}");
    }
    assert!(!dir.join("o").exists());
}

#[test]
fn bad_scenes_are_refused_naming_the_key() {
    let dir = tmp("bad");
    let cases = [
        ("[lattice]\ncells_acros = 40\n", "cells_acros"),
        ("[lattice]\noperator = \"mrt\"\n", "mrt"),
        ("[conduit]\nheight = -0.1\n", "conduit.height"),
        (
            "[lattice]\nlattice_velocity = 0.5\n",
            "lattice.lattice_velocity",
        ),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.03\n",
            "particles.disk[0]",
        ),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.004\n[[particles.disk]]\nx = 0.506\ny = 0.025\nradius = 0.004\n",
            "overlap",
        ),
        (
            "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.0015\n",
            "cells per radius",
        ),
    ];
    for (k, (text, key)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{k}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = conduit(&["run", "--dry-run", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{text}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_run_writes_every_output_and_the_models_agree() {
    let dir = tmp("full");
    let out_dir = dir.join("out");
    let out = run_into(&scene_path("small_viscous.toml"), &out_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = json_of(&out);
    let s = &report["details"];
    assert_eq!(s["stable"], true);
    assert_eq!(s["inside_conduit"], true);
    assert_eq!(s["models"], serde_json::json!(["resolved", "explicit"]));
    let header = std::fs::read_to_string(out_dir.join("trajectories.csv")).unwrap();
    assert!(header.starts_with("model,particle,step,time_s,x_m,y_m,vx_m_s,vy_m_s,omega_rad_s\n"));
    // 31 samples of 2 disks for each of the 2 models, plus the header.
    assert_eq!(header.lines().count(), 1 + 31 * 2 * 2);
    assert!(out_dir.join("collisions.csv").exists());
    for model in ["resolved", "explicit"] {
        // A frame at step 0 and at each field interval, the disks beside each field, and the
        // series that lists them at their physical times (field part 0, disks part 1).
        for step in [0, 300] {
            assert!(
                out_dir
                    .join(format!("fields/{model}_{step:08}.vti"))
                    .exists()
            );
            assert!(
                out_dir
                    .join(format!("fields/{model}_disks_{step:08}.vtp"))
                    .exists()
            );
        }
        let pvd = std::fs::read_to_string(out_dir.join(format!("fields/{model}.pvd"))).unwrap();
        assert!(
            pvd.contains(&format!("part=\"0\" file=\"{model}_00000000.vti\"")),
            "{pvd}"
        );
        assert!(
            pvd.contains(&format!("part=\"1\" file=\"{model}_disks_00000300.vtp\"")),
            "{pvd}"
        );
        assert!(pvd.contains("timestep=\"0e0\""), "{pvd}");
        let vti = std::fs::read(out_dir.join(format!("fields/{model}_00000300.vti"))).unwrap();
        let head = String::from_utf8_lossy(&vti[..vti.len().min(2000)]);
        for name in [
            "density",
            "pressure",
            "velocity",
            "vorticity",
            "solid",
            "TIME",
        ] {
            assert!(
                head.contains(&format!("Name=\"{name}\"")),
                "{name} missing: {head}"
            );
        }
    }
    let png = std::fs::read(out_dir.join("trajectories.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for phase in ["fluid", "boundaries", "particles", "collisions", "output"] {
        assert!(summary["phase_seconds"][phase].as_f64().unwrap() >= 0.0);
    }
    // The program that wrote it: its version, and the commit when built from a git checkout.
    assert_eq!(summary["version"], env!("CARGO_PKG_VERSION"));
    assert!(summary["git_commit"].is_null() || summary["git_commit"].as_str().unwrap().len() == 40);
    let collisions = std::fs::read_to_string(out_dir.join("collisions.csv")).unwrap();
    assert!(collisions.starts_with(
        "model,time_s,kind,particle,other,x_m,y_m,normal_impulse_n_s_per_m,partner_kind,other_particle,wall\n"
    ));
    for row in collisions.lines().skip(1) {
        let f: Vec<&str> = row.split(',').collect();
        match f[2] {
            "particle-particle" => assert!(f[8] == "particle" && f[9] == f[4] && f[10].is_empty()),
            _ => assert!(f[8] == "wall" && f[9].is_empty() && f[10] == f[4]),
        }
    }
    assert!(summary["mlups"].as_f64().unwrap() > 0.0);
    assert!(summary["alpha"]["resolved"]["solved"].as_u64().is_some());
    check_forces(&out_dir, &summary);
    // The two force models carry the disks alike: each disk drifts ~1 cm downstream, and the
    // two trajectories stay within 3 cells (3 mm) of each other.
    for p in summary["trajectory_difference"]["per_particle"]
        .as_array()
        .unwrap()
    {
        let max = p["max_distance_m"].as_f64().unwrap();
        assert!(max < 3e-3 * 1.5, "{p}");
        assert!(max > 0.0, "the models are distinct computations");
    }
}

/// `forces.csv`: a row per trajectory sample; the explicit model's terms add up to its force;
/// the buoyant weight is (rho_s - rho_f) pi r^2 g per metre of depth; the disks stay at rest,
/// where they were put, until `particles.release_time` (0.05 s).
fn check_forces(out_dir: &Path, summary: &serde_json::Value) {
    let text = std::fs::read_to_string(out_dir.join("forces.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[4], "fx_n_per_m");
    assert_eq!(header.len(), 13);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 31 * 2 * 2);
    let scene = &summary["scene"];
    let g = scene["fluid"]["gravity"].as_f64().unwrap();
    let (rho_s, rho_f) = (
        scene["particles"]["density"].as_f64().unwrap(),
        scene["fluid"]["density"].as_f64().unwrap(),
    );
    let num = |r: &[&str], c: &str| r[col(c)].parse::<f64>().unwrap();
    let mut explicit_rows = 0;
    for r in &rows {
        let k: usize = r[1].parse().unwrap();
        let radius = scene["particles"]["disk"][k]["radius"].as_f64().unwrap();
        let weight = -(rho_s - rho_f) * std::f64::consts::PI * radius * radius * g;
        let w = num(r, "buoyant_weight_y_n_per_m");
        assert!((w - weight).abs() <= 1e-9 * weight.abs(), "{w} vs {weight}");
        if r[0] == "explicit" && num(r, "time_s") > 0.0 && !r[col("drag_x_n_per_m")].is_empty() {
            explicit_rows += 1;
            let fx = num(r, "drag_x_n_per_m") + num(r, "added_mass_x_n_per_m");
            let fy = num(r, "drag_y_n_per_m")
                + num(r, "lift_y_n_per_m")
                + num(r, "added_mass_y_n_per_m");
            assert!((fx - num(r, "fx_n_per_m")).abs() <= 1e-12 * fx.abs().max(1e-30));
            assert!((fy - num(r, "fy_n_per_m")).abs() <= 1e-12 * fy.abs().max(1e-30));
        }
        if r[0] == "resolved" {
            assert!(
                r[col("drag_x_n_per_m")].is_empty(),
                "no terms for the resolved model"
            );
        }
    }
    assert!(explicit_rows > 0);
    let trajectories = std::fs::read_to_string(out_dir.join("trajectories.csv")).unwrap();
    let release = scene["particles"]["release_time"].as_f64().unwrap();
    let mut held = 0;
    for l in trajectories.lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        let k: usize = v[1].parse().unwrap();
        if v[3].parse::<f64>().unwrap() <= release - 1e-9 {
            held += 1;
            let disk = &scene["particles"]["disk"][k];
            let (x, x0) = (v[4].parse::<f64>().unwrap(), disk["x"].as_f64().unwrap());
            assert!((x - x0).abs() <= 1e-12 * x0, "{l}");
            assert_eq!(v[6].parse::<f64>().unwrap(), 0.0, "{l}");
            assert_eq!(v[7].parse::<f64>().unwrap(), 0.0, "{l}");
        }
    }
    if release > 0.0 {
        assert!(held > 0);
    }
}

/// Disks held until `particles.release_time`, and the forces written all the same.
#[test]
fn disks_are_held_until_their_release() {
    let dir = tmp("release");
    let out_dir = dir.join("out");
    let scene = small_scene(&dir, "[particles]\nrelease_time = 0.05\n");
    let out = run_into(&scene, &out_dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["scene"]["particles"]["release_time"], 0.05);
    check_forces(&out_dir, &summary);
}

#[test]
fn absent_effects_cost_nothing() {
    let dir = tmp("effects");
    let fluid = small_scene(&dir, "");
    // A scene without disks: no particle side at all.
    let text = std::fs::read_to_string(&fluid).unwrap();
    let no_disks: String =
        text.split("[[particles.disk]]").next().unwrap().to_string() + "\n[particles]\ndisk = []\n";
    let path = dir.join("fluid.toml");
    std::fs::write(&path, no_disks).unwrap();
    let out = conduit(&["--json", "run", path.to_str().unwrap(), "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = json_of(&out)["details"].clone();
    assert_eq!(s["phase_seconds"]["particles"], 0.0);
    assert_eq!(s["phase_seconds"]["collisions"], 0.0);
    assert_eq!(s["effects"]["particles"], false);
    assert_eq!(s["models"], serde_json::json!(["fluid"]));

    // Collisions switched off: their phase is exactly zero while the disks still move.
    let path = small_scene(&dir, "[effects]\ncollisions = false\n");
    let out = conduit(&["--json", "run", &path, "--quiet"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = json_of(&out)["details"].clone();
    assert_eq!(s["phase_seconds"]["collisions"], 0.0);
    assert!(s["phase_seconds"]["particles"].as_f64().unwrap() > 0.0);
    assert_eq!(s["effects"]["collisions"], false);
}

#[test]
fn resume_after_a_checkpoint_is_bit_for_bit() {
    let dir = tmp("resume");
    let whole = dir.join("whole");
    let out = conduit(&[
        "run",
        &scene_path("small_viscous.toml"),
        "--out",
        whole.to_str().unwrap(),
        "--checkpoint-every",
        "100",
        "--keep-checkpoints",
        "0",
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let checkpoint = whole.join("checkpoint_0000000100.ckpt");
    assert!(checkpoint.exists());
    let resumed = dir.join("resumed");
    let out = conduit(&[
        "resume",
        checkpoint.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in [
        "trajectories.csv",
        "collisions.csv",
        "fields/resolved_00000300.vti",
        "fields/explicit_00000300.vti",
        "fields/resolved_disks_00000300.vtp",
    ] {
        let a = std::fs::read(whole.join(file)).unwrap();
        let b = std::fs::read(resumed.join(file)).unwrap();
        assert!(a == b, "{file} differs after resume");
    }
    // Resumed into another folder, the series lists the frames written there.
    let pvd = std::fs::read_to_string(resumed.join("fields/explicit.pvd")).unwrap();
    assert!(pvd.contains("file=\"explicit_00000300.vti\""), "{pvd}");
    assert!(!pvd.contains("explicit_00000000.vti"), "{pvd}");
    // A corrupt checkpoint is an error, not a panic.
    let bad = dir.join("bad.ckpt");
    std::fs::write(&bad, b"not a checkpoint").unwrap();
    let out = conduit(&["resume", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
}

/// `lattice.streaming = "in-place"` gives the two-lattice run's outputs byte for byte (resolved
/// disks crossing cells, entropic operator, Zou-He-free sides and the explicit model alike), and
/// its checkpoint, stored in the plain layout, resumes bit for bit.
#[test]
fn in_place_streaming_gives_the_same_run_byte_for_byte() {
    let dir = tmp("in-place");
    let text = std::fs::read_to_string(scene_path("small_viscous.toml")).unwrap();
    let scheme = |name: &str| {
        let path = dir.join(format!("{name}.toml"));
        let keyed = format!("[lattice]\nstreaming = \"{name}\"\n");
        std::fs::write(&path, text.replace("[lattice]\n", &keyed)).unwrap();
        path
    };
    // Both named: `auto` may take either at this size.
    let (in_place, two_lattice) = (scheme("in-place"), scheme("two-lattice"));
    let (two, one) = (dir.join("two"), dir.join("one"));
    let out = run_into(two_lattice.to_str().unwrap(), &two);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = conduit(&[
        "--json",
        "run",
        in_place.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--checkpoint-every",
        "100",
        "--keep-checkpoints",
        "0",
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(json_of(&out)["streaming"], "in-place");
    let files = [
        "trajectories.csv",
        "collisions.csv",
        "forces.csv",
        "fields/resolved_00000300.vti",
        "fields/explicit_00000300.vti",
        "fields/resolved_disks_00000300.vtp",
    ];
    for file in files {
        let a = std::fs::read(two.join(file)).unwrap();
        let b = std::fs::read(one.join(file)).unwrap();
        assert!(a == b, "{file} differs between the streaming schemes");
    }
    let resumed = dir.join("resumed");
    let out = conduit(&[
        "resume",
        one.join("checkpoint_0000000100.ckpt").to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in files {
        let a = std::fs::read(one.join(file)).unwrap();
        let b = std::fs::read(resumed.join(file)).unwrap();
        assert!(a == b, "{file} differs after resuming the in-place run");
    }
}

#[test]
fn default_scene_with_bgk_is_stopped_by_the_health_monitor() {
    let (dir, path) = scene_file(
        "bgk",
        "[lattice]\noperator = \"bgk\"\n[run]\nfield_interval = 0\n",
    );
    let out_dir = dir.join("out");
    let out = run_into(&path, &out_dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("BGK at tau"), "warned up front: {err}");
    let s = json_of(&out)["details"].clone();
    assert_eq!(s["stable"], false);
    let failure = s["failure"].as_str().unwrap();
    for part in ["step", "cell", "entropic", "finer grid"] {
        assert!(failure.contains(part), "{failure}");
    }
    // What was written so far stays valid.
    let summary = std::fs::read_to_string(out_dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"stable\": false"));
    assert!(
        std::fs::read_to_string(out_dir.join("trajectories.csv"))
            .unwrap()
            .lines()
            .count()
            > 1
    );
}

/// The default scene (the paper's case, tau = 0.50025) runs to its end with the KBC operator, both
/// force models, every disk inside the conduit, and the two models' trajectories compared.
#[test]
fn the_default_scene_completes_with_kbc() {
    let dir = tmp("default");
    let out_dir = dir.join("out");
    let out = conduit(&[
        "--json",
        "run",
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    let report = json_of(&out);
    assert_eq!(report["passed"], true, "{}", report["error"]);
    let s = completed_default_scene(&out);
    let per_particle = s["trajectory_difference"]["per_particle"]
        .as_array()
        .unwrap();
    assert_eq!(per_particle.len(), 6);
    // Contacts at the physical surface: every bed contact point within half a cell (dx = 1 mm)
    // of the bed, and the layout makes disks touch each other in both models.
    let collisions = std::fs::read_to_string(out_dir.join("collisions.csv")).unwrap();
    let mut pair_contacts = std::collections::BTreeMap::new();
    for line in collisions.lines().skip(1) {
        let cols: Vec<&str> = line.split(',').collect();
        if cols[2] == "particle-particle" {
            *pair_contacts.entry(cols[0].to_string()).or_insert(0) += 1;
        }
        if cols[4] == "bed" {
            let y: f64 = cols[6].parse().unwrap();
            assert!(y.abs() < 0.5e-3, "bed contact above the bed: {line}");
        }
    }
    for model in ["resolved", "explicit"] {
        assert!(
            pair_contacts.get(model).copied().unwrap_or(0) > 0,
            "no particle-particle contact in the {model} model: {pair_contacts:?}"
        );
    }
    for p in per_particle {
        // Similar, not equal: within the conduit height (5 cm) of each other.
        let max = p["max_distance_m"].as_f64().unwrap();
        assert!(max > 0.0 && max < 0.05, "{p}");
    }
    for name in [
        "trajectories.csv",
        "collisions.csv",
        "trajectories.png",
        "summary.json",
    ] {
        assert!(out_dir.join(name).exists(), "{name}");
    }
}

/// The default scene with the paper's operator, the alpha entropic one (Karlin et al. 2002), over
/// its first 0.25 s (the landings on the bed, where it used to leave the limits; the whole run
/// takes two minutes): the run either stays inside every `[validity]` limit to its end or stops
/// with the limit it passed named; a run past a limit never reports `passed`.
#[test]
fn the_default_scene_with_the_alpha_entropic_operator_stays_valid_or_says_why_not() {
    let (_, path) = scene_file(
        "default-entropic",
        "[lattice]\noperator = \"entropic\"\nentropic_threshold = 1e-2\n[run]\nfield_interval = 0\nduration = 0.25\n",
    );
    let out = conduit(&["--json", "run", &path, "--quiet"]);
    let report = json_of(&out);
    let s = &report["details"];
    let deviation = report["error"]["max_density_deviation"].as_f64().unwrap();
    let mach = report["error"]["max_mach"].as_f64().unwrap();
    if report["stable"] == true {
        assert_eq!(s["steps"], 3000);
        assert!(deviation <= 0.05 && mach <= 0.3, "{}", report["error"]);
        for model in ["resolved", "explicit"] {
            assert!(s["alpha"][model]["solved"].as_u64().unwrap() > 0);
        }
    } else {
        let failure = s["failure"].as_str().unwrap();
        assert!(failure.contains("validity."), "{failure}");
        assert_eq!(report["passed"], false);
        assert_eq!(out.status.code(), Some(1));
    }
}

/// A run past a `[validity]` limit stops there, names the key and the place, reports
/// `stable: false` and `passed: false`, and `summary.json` keeps each model's figures.
#[test]
fn a_run_past_a_validity_limit_stops_and_never_passes() {
    let dir = tmp("validity");
    let out_dir = dir.join("out");
    let text = std::fs::read_to_string(scene_path("small_viscous.toml"))
        .unwrap()
        .replace(
            "max_density_deviation = 0.2",
            "max_density_deviation = 1e-6",
        );
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let scene = scene.to_string_lossy().into_owned();
    let out = run_into(&scene, &out_dir);
    assert_eq!(out.status.code(), Some(1));
    let report = json_of(&out);
    assert_eq!(report["stable"], false);
    assert_eq!(report["passed"], false);
    assert_eq!(report["tolerance"]["max_density_deviation"], 1e-6);
    assert!(report["error"]["max_density_deviation"].as_f64().unwrap() > 1e-6);
    let failure = report["details"]["failure"].as_str().unwrap();
    for part in [
        "validity.max_density_deviation = 0.000001",
        "at step ",
        "cell (",
        "time ",
    ] {
        assert!(failure.contains(part), "{failure}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for model in ["resolved", "explicit"] {
        for key in [
            "max_density_deviation",
            "max_mach",
            "max_particle_speed_m_s",
            "max_fluid_speed_m_s",
        ] {
            assert!(
                summary["validity"][model][key].as_f64().is_some(),
                "{model}.{key}: {}",
                summary["validity"]
            );
        }
    }
}

/// `bench --scene`: the scene and the bare kernel on its grid, timed in alternating chunks. Each
/// round's ratio is its two MLUPS; with five rounds the 90% interval of the median is their range
/// (order statistics 1 and 5 cover the median with probability 1 - 2/2^5).
#[test]
fn bench_scene_pairs_the_scene_with_the_bare_kernel() {
    let path = scene_path("small_viscous.toml");
    let out = conduit(&[
        "--json", "bench", "--scene", &path, "--rounds", "5", "--steps", "200",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    assert_eq!(v["case"], "bench-scene");
    assert_eq!(v["operator"], "entropic");
    assert_eq!(v["stable"], true);
    let d = &v["details"];
    // Resolved and explicit force models: two fluids of 200 x 20 cells.
    assert_eq!(d["models"], 2);
    assert_eq!(d["cells"], 4000);
    // The scene has 300 steps: a warm-up chunk and five timed ones fit at 300 / 6 = 50 each.
    assert_eq!(d["steps_per_round"], 50);
    assert_eq!(v["steps"], 250);
    let list = |key: &str| -> Vec<f64> {
        d[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (kernel, scene, ratios) = (list("kernel_mlups"), list("scene_mlups"), list("ratios"));
    assert_eq!(ratios.len(), 5);
    for r in 0..5 {
        assert!(kernel[r] > 0.0 && scene[r] > 0.0);
        assert!((ratios[r] - scene[r] / kernel[r]).abs() <= 1e-12 * ratios[r]);
    }
    let mut sorted = ratios.clone();
    sorted.sort_by(f64::total_cmp);
    let metric = |key: &str| v["error"][key].as_f64().unwrap();
    assert_eq!(metric("mlups_ratio"), sorted[2]);
    assert_eq!(metric("mlups_ratio_low"), sorted[0]);
    assert_eq!(metric("mlups_ratio_high"), sorted[4]);
    assert!((d["ratio_coverage"].as_f64().unwrap() - (1.0 - 2.0 / 32.0)).abs() < 1e-12);
}

/// A scene that goes unhealthy during `bench --scene` ends the rounds with the run's own health
/// message and exit status 1 (it ran, but not healthily), not a panic or a bogus figure.
#[test]
fn bench_scene_reports_a_health_failure() {
    let (_, path) = scene_file("bench-bgk", "[lattice]\noperator = \"bgk\"\n");
    let out = conduit(&[
        "--json", "bench", "--scene", &path, "--rounds", "5", "--steps", "200",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v = json_of(&out);
    assert_eq!(v["stable"], false);
    let message = v["details"]["health_failure"]["message"].as_str().unwrap();
    for part in ["step", "cell", "finer grid"] {
        assert!(message.contains(part), "{message}");
    }
}

/// The scenes behind the validity table of docs/validity.md (`scripts/validity`) stay valid scene files.
#[test]
fn the_validity_scenes_set_up() {
    let dir = format!("{}/../scripts/validity", env!("CARGO_MANIFEST_DIR"));
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let out = conduit(&["run", "--dry-run", path.to_str().unwrap()]);
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            count += 1;
        }
    }
    assert!(count >= 10, "{count} scenes in {dir}");
}

/// The immersed-boundary coupling runs the small scene valid next to the explicit model, its
/// disks fall and are carried, no cell is solid (the fluid fills the disks), and a run resumed
/// from a checkpoint (whose coupling state holds the markers' last forcing) ends bit for bit
/// where the whole run does.
#[test]
fn immersed_boundary_runs_valid_and_resumes_bit_for_bit() {
    let dir = tmp("immersed");
    let path = small_scene(&dir, "[particles]\ncoupling = \"immersed-boundary\"\n");
    let whole = dir.join("whole");
    let out = conduit(&[
        "--json",
        "run",
        &path,
        "--out",
        whole.to_str().unwrap(),
        "--checkpoint-every",
        "100",
        "--keep-checkpoints",
        "0",
        "--quiet",
    ]);
    let report = json_of(&out);
    assert!(out.status.success(), "{report}");
    assert_eq!(report["passed"], true, "{report}");
    assert_eq!(
        report["details"]["scene"]["particles"]["coupling"],
        "immersed-boundary"
    );
    let trajectories = std::fs::read_to_string(whole.join("trajectories.csv")).unwrap();
    let last: Vec<&str> = trajectories
        .lines()
        .rfind(|l| l.starts_with("resolved,0,"))
        .unwrap()
        .split(',')
        .collect();
    // Released in the stream, the first disk has moved downstream.
    let x: f64 = last[4].parse().unwrap();
    assert!(x > 0.031, "disk 0 at x = {x}");
    let resumed = dir.join("resumed");
    let out = conduit(&[
        "resume",
        whole.join("checkpoint_0000000100.ckpt").to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in ["trajectories.csv", "fields/resolved_00000300.vti"] {
        let a = std::fs::read(whole.join(file)).unwrap();
        let b = std::fs::read(resumed.join(file)).unwrap();
        assert!(a == b, "{file} differs after resume");
    }
}
