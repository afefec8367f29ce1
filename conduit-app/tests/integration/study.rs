//! `conduit study`: error against time, the series' observed order, and the effect costs.

use std::path::PathBuf;
use std::process::{Command, Output};

fn conduit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(args)
        .output()
        .expect("conduit runs")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("conduit-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn json_of(out: &Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().expect("a JSON line");
    serde_json::from_str(last).expect("valid JSON")
}

/// `conduit study CASE --quick --json --out DIR`, which must succeed; its report.
fn quick_study(case: &str, dir: &std::path::Path) -> serde_json::Value {
    let out = conduit(&[
        "study",
        case,
        "--quick",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    json_of(&out)
}

/// Taylor-Green in diffusive scaling converges at second order (refdata/
/// lbm_analytical_and_accuracy.csv); the study must show it for every operator and precision.
#[test]
fn taylor_green_study_shows_second_order_in_every_series() {
    let dir = temp("tg");
    let v = quick_study("taylor-green", &dir);
    assert_eq!(v["case"], "study-taylor-green");
    assert_eq!(v["passed"], true);
    let series = v["details"]["series"].as_array().unwrap();
    assert_eq!(series.len(), 6, "bgk, trt, entropic in f32 and f64");
    for s in series {
        let order = s["order"].as_f64().unwrap();
        assert!(
            (order - 2.0).abs() <= 0.15,
            "{}: order {order}",
            s["series"]
        );
    }
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "case,lattice,operator,precision,n,steps,wall_seconds,mlups,error_metric,error,stable,storage"
    );
    assert_eq!(
        lines.count(),
        18,
        "3 operators x 2 precisions x 3 resolutions"
    );
    let png = std::fs::read(dir.join("study.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    // --replot draws the picture again from study.csv, running nothing: the same size (the
    // CSV's rounded times move a point by a pixel at most, so the bytes may differ).
    std::fs::remove_file(dir.join("study.png")).unwrap();
    let out = conduit(&[
        "study",
        "taylor-green",
        "--replot",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replotted = std::fs::read(dir.join("study.png")).unwrap();
    assert!(replotted[..4] == png[..4] && replotted[16..24] == png[16..24]);
    // Without a study.csv there is nothing to draw: a clear error naming the file.
    let empty = temp("replot-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = conduit(&[
        "study",
        "cavity",
        "--replot",
        "--out",
        empty.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("study.csv"));
    let _ = std::fs::remove_dir_all(&empty);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--storage`: beside each precision's own series, one stored in less precision. Stored in IEEE
/// half precision (f32 compute), the Taylor-Green vortex keeps its error against the analytical
/// solution within 5% of the f32-stored series at n = 16 and 32 (measured 0.1% and 0.4%); the
/// CSV names each row's storage.
#[test]
fn taylor_green_study_runs_each_storage_beside_its_precision() {
    let dir = temp("tg-storage");
    let out = conduit(&[
        "study",
        "taylor-green",
        "--n",
        "16,32",
        "--operator",
        "bgk",
        "--precision",
        "f32,f64",
        "--storage",
        "f16",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    // bgk/f32, bgk/f32 stored in f16, bgk/f64 (f16 is not offered under f64): 3 x 2 rows.
    assert_eq!(rows.len(), 6, "{csv}");
    let error = |precision: &str, storage: &str, n: &str| -> f64 {
        rows.iter()
            .find(|r| r[3] == precision && r[11] == storage && r[4] == n)
            .unwrap_or_else(|| panic!("no {precision}/{storage} row at n = {n} in {csv}"))[9]
            .parse()
            .unwrap()
    };
    for n in ["16", "32"] {
        let (own, half) = (error("f32", "f32", n), error("f32", "f16", n));
        assert!(
            (half / own - 1.0).abs() < 0.05,
            "n = {n}: f16 {half}, f32 {own}"
        );
    }
    assert!(rows.iter().all(|r| r[3] != "f64" || r[11] == "f64"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A switched-off effect costs nothing: its phase is never entered, so its time is exactly 0.
#[test]
fn effects_study_zeroes_the_phase_of_each_switched_off_effect() {
    let dir = temp("effects");
    let v = quick_study("effects", &dir);
    let rows = v["details"]["rows"].as_array().unwrap();
    let row = |name: &str| rows.iter().find(|r| r["variant"] == name).unwrap();
    assert_eq!(row("no-collisions")["phases"]["collisions"], 0.0);
    assert_eq!(row("fluid-only")["phases"]["particles"], 0.0);
    assert_eq!(row("fluid-only")["phases"]["collisions"], 0.0);
    assert!(row("all")["phases"]["collisions"].as_f64().unwrap() > 0.0);
    assert!(row("all")["phases"]["particles"].as_f64().unwrap() > 0.0);
    assert_eq!(
        row("resolved-only")["models"],
        serde_json::json!(["resolved"])
    );
    assert_eq!(
        row("explicit-only")["models"],
        serde_json::json!(["explicit"])
    );
    for r in rows.iter().filter(|r| r["may_stop"] == "") {
        assert_eq!(r["stable"], true, "{}", r["variant"]);
    }
    let csv = std::fs::read_to_string(dir.join("effects.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + rows.len());
    // How far each effect moves the disks: nothing for the baseline, a distance where the disks
    // exist, none without disks (NaN, written as null).
    assert_eq!(row("all")["shift_m"], 0.0);
    let shift = row("no-collisions")["shift_m"].as_f64().unwrap();
    assert!((0.0..1e-2).contains(&shift), "{shift}");
    assert!(row("fluid-only")["shift_m"].is_null());
    assert_eq!(
        &std::fs::read(dir.join("effects.png")).unwrap()[..4],
        b"\x89PNG"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The conduit's convergence is judged against its own finest grid (no published trajectory).
#[test]
fn conduit_study_measures_the_distance_from_the_finest_grid() {
    let dir = temp("conduit");
    let v = quick_study("conduit", &dir);
    let rows = v["details"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    let coarse = rows.iter().find(|r| r["n"] == 40).unwrap();
    let finest = rows.iter().find(|r| r["n"] == 44).unwrap();
    // The finest grid is the reference: no error of its own (NaN is written as null).
    assert!(finest["error"].is_null());
    let d = coarse["error"].as_f64().unwrap();
    // In 0.1 s the disks fall a few cells; two grids 10% apart cannot differ by a conduit height.
    assert!(d > 0.0 && d < 0.2, "distance {d} of the height");
    // Between the two grids, each model's six disks: distance to first contact and speeds.
    let measures = v["details"]["convergence"].as_array().unwrap();
    assert_eq!(measures.len(), 12, "{measures:?}");
    for m in measures {
        assert_eq!(
            (m["coarse"].as_u64(), m["fine"].as_u64()),
            (Some(40), Some(44))
        );
        let distance = m["mean_distance_to_contact_m"].as_f64().unwrap();
        assert!((0.0..0.01).contains(&distance), "{m}");
    }
    let csv = std::fs::read_to_string(dir.join("convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    // Each grid's fluid validity per model, within the default scene's limits (0.05, Mach 0.3):
    // the run would have stopped otherwise.
    let validity = v["details"]["validity"].as_array().unwrap();
    assert_eq!(validity.len(), 4, "{validity:?}");
    for n in [40, 44] {
        for model in ["resolved", "explicit"] {
            let g = validity
                .iter()
                .find(|g| g["n"] == n && g["model"] == model)
                .unwrap_or_else(|| panic!("{n} {model}: {validity:?}"));
            let deviation = g["max_density_deviation"].as_f64().unwrap();
            let mach = g["max_mach"].as_f64().unwrap();
            assert!(deviation > 0.0 && deviation <= 0.05, "{g}");
            assert!(mach > 0.0 && mach < 0.3, "{g}");
            assert!(g["stopped"].is_null(), "{g}");
        }
    }
    let csv = std::fs::read_to_string(dir.join("validity.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn study_rejects_options_a_case_cannot_take() {
    for (args, needle) in [
        (vec!["study", "effects", "--n", "40"], "takes no --n"),
        (vec!["study", "conduit", "--precision", "f32"], "f64 only"),
        (vec!["study", "taylor-green", "--n", "3"], "at least 4"),
        (vec!["study", "conduit", "--n", "20"], "cells"),
        (
            vec!["study", "cavity", "--case", "cavity"],
            "belong to study stability",
        ),
        (
            vec!["study", "cavity", "--re", "100,400"],
            "--re takes one value",
        ),
        (
            vec!["study", "poiseuille", "--storage", "f32"],
            "a storage list runs with taylor-green and cavity",
        ),
        (
            vec![
                "study",
                "stability",
                "--case",
                "taylor-green",
                "--re",
                "100",
            ],
            "sweeps --tau-excess",
        ),
        (
            vec![
                "study",
                "stability",
                "--case",
                "taylor-green",
                "--tau-excess",
                "-1",
            ],
            "--tau-excess = -1 is out of range",
        ),
        (
            vec!["study", "stability", "--re", "0"],
            "--re = 0 is out of range",
        ),
    ] {
        let out = conduit(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: {stderr} lacks {needle:?}"
        );
    }
}

/// `conduit study stability --quick` on the cavity: a map with a point for each of bgk, trt, kbc
/// and entropic at every resolution and Reynolds number, in stability.csv and stability.png. At
/// Re 100 (tau 0.55 to 0.6) every operator stays healthy, within 0.1 of Ghia et al. (1982) on
/// these coarse grids; a diverged point records its step.
#[test]
fn stability_study_maps_every_operator_on_the_cavity() {
    let dir = temp("stability");
    let v = quick_study("stability", &dir);
    assert_eq!(v["case"], "study-stability");
    assert_eq!(v["details"]["case"], "cavity");
    let csv = std::fs::read_to_string(dir.join("stability.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "case,operator,n,parameter,value,tau,steps,wall_seconds,stable,diverged_at_step,error_metric,error,passed"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows.len(),
        16,
        "4 operators x 2 resolutions x 2 Reynolds numbers"
    );
    for op in ["bgk", "trt", "kbc", "entropic"] {
        assert_eq!(rows.iter().filter(|r| r[1] == op).count(), 4, "{op}");
    }
    for r in &rows {
        let (stable, diverged) = (r[8] == "true", r[9]);
        assert_eq!(stable, diverged.is_empty(), "{r:?}");
        if r[4] == "1e2" {
            let error: f64 = r[11].parse().unwrap();
            assert!(stable && error < 0.1, "{r:?}");
        }
    }
    let png = std::fs::read(dir.join("stability.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let _ = std::fs::remove_dir_all(&dir);
}
