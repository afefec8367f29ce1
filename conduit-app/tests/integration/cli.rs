//! The `conduit` command: JSON contract and clear errors for bad input.

use std::process::Command;

fn conduit(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(args)
        .output()
        .expect("conduit runs")
}

#[test]
fn json_report_has_the_contract_keys() {
    let out = conduit(&["validate", "taylor-green", "--n", "16", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let last = stdout.lines().last().unwrap();
    let v: serde_json::Value = serde_json::from_str(last).unwrap();
    for key in [
        "case",
        "lattice",
        "operator",
        "precision",
        "n",
        "steps",
        "wall_seconds",
        "mlups",
        "stable",
        "error",
        "reference",
        "tolerance",
        "passed",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {last}");
    }
    assert_eq!(v["case"], "taylor-green");
    assert_eq!(v["n"], 16);
    assert!(v["error"]["l2_velocity"].as_f64().unwrap() < 0.03);
    assert_eq!(v["passed"], true);
}

#[test]
fn bench_reports_mlups() {
    let out = conduit(&[
        "bench",
        "--n",
        "32",
        "--steps",
        "5",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(v["case"], "bench");
    assert_eq!(v["threads"], 1);
    assert!(v["mlups"].as_f64().unwrap() > 0.0);
    // Not under mpirun: one rank, no exchange.
    assert_eq!(v["details"]["ranks"], 1);
    assert_eq!(v["details"]["storage"], "f64");
    assert_eq!(v["details"]["bytes_per_update"], 144);
    // Stored in half precision: a quarter of the bytes.
    let out = conduit(&[
        "bench",
        "--n",
        "32",
        "--steps",
        "5",
        "--precision",
        "f32",
        "--storage",
        "f16",
        "--json",
    ]);
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(v["details"]["storage"], "f16");
    assert_eq!(v["details"]["bytes_per_update"], 36);
    assert_eq!(v["passed"], true);
    assert!(v["details"].get("exchange_seconds_per_step").is_none());
}

/// `--scaling`: the box on every thread count up to --threads, three rounds each; the medians,
/// speedups and efficiencies follow from the rounds' MLUPS.
#[test]
fn bench_reports_its_scaling_when_asked() {
    let out = conduit(&[
        "bench",
        "--n",
        "64",
        "--steps",
        "5",
        "--threads",
        "2",
        "--scaling",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let s = &v["details"]["scaling"];
    assert_eq!(s["threads"], serde_json::json!([1, 2]));
    assert_eq!(s["rounds"], 3);
    let numbers = |key: &str| -> Vec<f64> {
        s[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (mlups, speedup, efficiency) =
        (numbers("mlups"), numbers("speedup"), numbers("efficiency"));
    for (k, runs) in s["runs"].as_array().unwrap().iter().enumerate() {
        let mut runs: Vec<f64> = runs
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(runs.len(), 3);
        assert!(runs.iter().all(|&m| m > 0.0 && m.is_finite()));
        runs.sort_by(f64::total_cmp);
        assert_eq!(mlups[k], runs[1], "the median of three rounds");
        assert!((speedup[k] - mlups[k] / mlups[0]).abs() < 1e-12);
        assert!((efficiency[k] - speedup[k] / (k + 1) as f64).abs() < 1e-12);
    }
    assert_eq!(speedup[0], 1.0);
    // The table says the same.
    let out = conduit(&[
        "bench",
        "--n",
        "32",
        "--steps",
        "5",
        "--threads",
        "2",
        "--scaling",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("scaling (medians of 3 rounds):"), "{text}");
    assert!(
        text.lines().any(|l| l.trim_start().starts_with("2 ")),
        "{text}"
    );
    // Asked for only: a plain bench has no scaling.
    let out = conduit(&["bench", "--n", "32", "--steps", "5", "--json"]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(v["details"].get("scaling").is_none());
}

/// `--nx --ny`: a conduit-shaped periodic box, so a scene's MLUPS compare on the same grid.
#[test]
fn bench_takes_a_rectangular_box() {
    let out = conduit(&[
        "bench", "--nx", "100", "--ny", "12", "--steps", "5", "--json",
    ]);
    assert!(out.status.success());
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(v["details"]["cells"], 1200);
    assert_eq!(v["stable"], true);
}

fn rejects(args: &[&str], needle: &str) {
    let out = conduit(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: {stderr} lacks {needle:?}"
    );
}

#[test]
fn bad_input_exits_nonzero_with_a_clear_message() {
    rejects(&["validate", "taylor-green", "--lattice", "d2q7"], "d2q7");
    rejects(
        &["validate", "taylor-green", "--tau", "0.5"],
        "must be > 0.5",
    );
    rejects(&["validate", "poiseuille", "--tau", "0.3"], "must be > 0.5");
    rejects(&["validate", "taylor-green", "--n", "3"], "at least 4");
    rejects(&["bench", "--n", "2"], "at least 4");
    rejects(&["bench", "--threads", "0"], "threads");
    rejects(
        &["bench", "--nx", "64", "--ny", "16", "--lattice", "d3q19"],
        "d2q9",
    );
    rejects(&["bench", "--nx", "64"], "--ny");
    rejects(&["bench", "--nx", "64", "--ny", "2"], "at least 4");
    rejects(&["validate", "taylor-green", "--operator", "mrt"], "mrt");
    let scene = format!(
        "{}/tests/scenes/small_viscous.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    // The scene sets the grid, operator and tau of `bench --scene`.
    rejects(
        &["bench", "--scene", &scene, "--tau", "0.7"],
        "cannot be used with",
    );
    rejects(&["bench", "--rounds", "7"], "--scene");
    rejects(&["bench", "--scene", &scene, "--scaling"], "--scaling");
    rejects(
        &["bench", "--precision", "f32", "--storage", "f64"],
        "--storage = f64 is out of range for --precision f32",
    );
    rejects(
        &[
            "validate",
            "taylor-green",
            "--precision",
            "f32",
            "--storage",
            "f64",
        ],
        "allowed: f32, f16",
    );
    rejects(&["bench", "--storage", "f8"], "--storage");
    rejects(&["bench", "--storage", "f16"], "f16 with --precision f32");
    rejects(&["bench", "--scene", &scene, "--rounds", "3"], "at least 5");
    rejects(
        &["bench", "--scene", &scene, "--steps", "0"],
        "at least one step",
    );
    rejects(
        &["bench", "--scene", "no-such-scene.toml"],
        "no-such-scene.toml",
    );
}

/// BGK at tau = 0.5001 (Re ~ 4e4 on a 16^2 grid) diverges: the health check stops the run and the
/// report says where and when, with exit status 1 and no panic.
#[test]
fn divergence_is_reported_not_hidden() {
    let out = conduit(&[
        "validate",
        "taylor-green",
        "--n",
        "16",
        "--tau",
        "0.5001",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(v["stable"], false);
    assert_eq!(v["passed"], false);
    let failure = &v["details"]["health_failure"];
    assert!(failure["step"].as_u64().unwrap() > 0);
    assert!(failure["message"].as_str().unwrap().contains("entropic"));
}

/// `validate cavity --out DIR` writes the two centreline files with the documented columns,
/// coordinates in [0, 1] and velocities over the lid velocity (u -> 1 under the lid).
#[test]
fn cavity_writes_centreline_csvs() {
    let dir = std::env::temp_dir().join(format!("conduit-cavity-{}", std::process::id()));
    let out = conduit(&[
        "validate",
        "cavity",
        "--n",
        "33",
        "--re",
        "100",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.code().is_some(), "no panic");
    let u = std::fs::read_to_string(dir.join("u_vertical_centerline.csv")).unwrap();
    let v = std::fs::read_to_string(dir.join("v_horizontal_centerline.csv")).unwrap();
    assert_eq!(u.lines().next(), Some("y,u"));
    assert_eq!(v.lines().next(), Some("x,v"));
    let rows: Vec<(f64, f64)> = u
        .lines()
        .skip(1)
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 33);
    assert!(rows.iter().all(|(y, _)| (0.0..=1.0).contains(y)));
    let top = rows.last().unwrap().1;
    assert!(top > 0.5 && top < 1.0, "u/U under the lid: {top}");
    assert!(rows.iter().any(|(_, u)| *u < 0.0), "return flow below");
    std::fs::remove_dir_all(&dir).ok();
}

/// The double shear layer tests stabilisation: with its own defaults (Re 30000, N = 64) it runs
/// KBC and passes, E/E0 in (0.9, 1.0] (measured 0.956; BGK and TRT diverge there).
#[test]
fn the_shear_layer_passes_with_its_defaults() {
    let out = conduit(&["--json", "validate", "shear-layer"]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert!(out.status.success(), "{v}");
    assert_eq!(v["operator"], "kbc");
    assert_eq!(v["passed"], true);
}

/// Every validation case gives the same result streaming in place as with two lattices: the
/// same error metrics to the last bit, the same verdict (small configurations of each case:
/// the periodic wraps, walls with the corner rule, Zou-He and bounce-back inlets, the
/// interpolated cylinder, the entropic operator's alpha solve, resolved disks).
#[test]
fn every_validation_case_gives_the_same_result_streaming_in_place() {
    let cases: [&[&str]; 9] = [
        &["taylor-green", "--n", "24", "--lattice", "d3q19"],
        &["taylor-green", "--n", "32"],
        &["poiseuille", "--n", "16"],
        &["couette"],
        &["cavity", "--n", "33", "--re", "100"],
        &["cylinder", "--case", "2d-1", "--n", "8"],
        &[
            "shear-layer",
            "--n",
            "32",
            "--operator",
            "entropic",
            "--periods",
            "0.25",
        ],
        &["sedimentation", "--n", "6,8", "--duration", "0.05"],
        &["dkt", "--n", "6", "--duration", "0.2"],
    ];
    for args in cases {
        let run = |streaming: &str| {
            let mut all = vec!["--json", "validate"];
            all.extend_from_slice(args);
            all.extend_from_slice(&["--streaming", streaming]);
            let out = conduit(&all);
            let text = String::from_utf8_lossy(&out.stdout).into_owned();
            let last = text.lines().last().unwrap_or_default().to_owned();
            let v: serde_json::Value = serde_json::from_str(&last)
                .unwrap_or_else(|e| panic!("{args:?} {streaming}: {e}: {text}"));
            assert_eq!(v["streaming"], streaming, "{args:?}");
            (
                v["error"].clone(),
                v["passed"].clone(),
                v["stable"].clone(),
                v["steps"].clone(),
            )
        };
        let (two, one) = (run("two-lattice"), run("in-place"));
        assert!(
            two.0.as_object().is_some_and(|e| !e.is_empty()),
            "{args:?}: {two:?}"
        );
        assert_eq!(two, one, "{args:?}");
    }
}
