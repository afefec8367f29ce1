//! Faults and careless input, through the binary: every one gets a clear refusal (exit 2, the
//! key, option or file named) or correct behaviour, never a panic (101) or an abort (134); a
//! signal or a write failure loses nothing that was computed; checkpoints refuse corruption.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn conduit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the conduit binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("conduit-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Exit 2 with every one of `words` in the message.
fn refused(out: &Output, words: &[&str]) {
    let t = text(out);
    assert_eq!(out.status.code(), Some(2), "{t}");
    for w in words {
        assert!(t.contains(w), "{w:?} not in: {t}");
    }
}

fn small_scene(dir: &Path, extra: &str) -> String {
    let path = format!(
        "{}/tests/scenes/small_viscous.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let base = std::fs::read_to_string(path).unwrap();
    write_scene(dir, &format!("{base}\n{extra}\n"))
}

fn write_scene(dir: &Path, text: &str) -> String {
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

/// A scene file holding the default scene with `table.key = value` replaced.
fn default_with(dir: &Path, table: &str, key: &str, value: &str) -> String {
    let mut v: toml::Value = toml::from_str(conduit_app::scene::DEFAULT_SCENE).unwrap();
    v[table].as_table_mut().unwrap().insert(
        key.into(),
        toml::from_str::<toml::Value>(&format!("x = {value}")).unwrap()["x"].clone(),
    );
    write_scene(dir, &toml::to_string(&v).unwrap())
}

fn json_last(out: &Output) -> serde_json::Value {
    let s = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(s.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("{e}: {s}"))
}

#[test]
fn grids_beyond_the_memory_are_refused_before_allocating() {
    let dir = tmp("memory");
    let scene = default_with(&dir, "lattice", "cells_across", "4472");
    refused(
        &conduit(&["run", &scene, "--dry-run"]),
        &["lattice.cells_across", "memory", "GB"],
    );
    refused(
        &conduit(&["scene", "--check", &scene]),
        &["lattice.cells_across", "memory"],
    );
    refused(&conduit(&["bench", "--n", "100000000"]), &["--n", "memory"]);
    for case in [
        "taylor-green",
        "poiseuille",
        "couette",
        "cavity",
        "cylinder",
        "shear-layer",
    ] {
        refused(
            &conduit(&["validate", case, "--n", "100000000"]),
            &["--n", "memory"],
        );
    }
    refused(
        &conduit(&["validate", "dkt", "--n", "100000000"]),
        &["--n", "memory"],
    );
}

#[test]
fn negative_and_non_finite_options_get_the_range_message() {
    refused(
        &conduit(&["--threads", "-1", "bench"]),
        &["--threads", "1..=1024"],
    );
    refused(
        &conduit(&["bench", "--n", "-5"]),
        &["--n", "-5", "out of range"],
    );
    refused(
        &conduit(&["validate", "cavity", "--tau", "0.4"]),
        &["--tau", "0.5"],
    );
    refused(
        &conduit(&["validate", "taylor-green", "--tau", "1e6"]),
        &["--tau"],
    );
    refused(
        &conduit(&["validate", "couette", "--tau", "nan"]),
        &["--tau"],
    );
    // With --json the last stdout line is still one JSON object, naming the option.
    let out = conduit(&["--json", "bench", "--n", "-5"]);
    assert_eq!(out.status.code(), Some(2));
    let v = json_last(&out);
    assert_eq!(v["passed"], false);
    assert_eq!(v["key"], "--n");
    let out = conduit(&["--json", "validate", "cavity", "--tau", "0.4"]);
    let v = json_last(&out);
    assert_eq!(
        (v["passed"].clone(), v["key"].clone()),
        (false.into(), "--tau".into())
    );
}

#[test]
fn scene_messages_name_the_responsible_key_and_its_line() {
    let dir = tmp("messages");
    let cases: [(&str, &str, &str, &[&str]); 5] = [
        ("fluid", "viscosity", "1e-30", &["fluid.viscosity"]),
        ("conduit", "length", "1e300", &["conduit.length", "at most"]),
        (
            "lattice",
            "cells_across",
            "\"50\"",
            &["lattice.cells_across", "line", "8..=100000"],
        ),
        ("inlet", "max_velocity", "nan", &["inlet.max_velocity"]),
        ("run", "duration", "1e12", &["run.duration"]),
    ];
    for (table, key, value, words) in cases {
        let scene = default_with(&dir, table, key, value);
        let out = conduit(&["run", &scene, "--dry-run"]);
        refused(&out, words);
        assert!(
            !text(&out).contains("18446744073709551615"),
            "{}",
            text(&out)
        );
    }
    let scene = write_scene(
        &dir,
        "[[particles.disk]]\nx = 0.5\ny = 0.025\nradius = 0.1\n",
    );
    let out = conduit(&["run", &scene, "--dry-run"]);
    refused(&out, &["particles.disk[0].radius", "at most", "line 4"]);
    let scene = write_scene(&dir, "[[particles.disk]]\nx = 0.5\ny = 0.025\n");
    refused(
        &conduit(&["run", &scene, "--dry-run"]),
        &["particles.disk[0].radius is missing"],
    );
    // A TRT scene close to tau = 1/2 is warned about TRT, not BGK.
    let scene = default_with(&dir, "lattice", "operator", "\"trt\"");
    let out = conduit(&["run", &scene, "--dry-run"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("TRT at tau") && !text(&out).contains("BGK"),
        "{}",
        text(&out)
    );
    // A 10 MB one-line scene is not echoed back.
    let scene = write_scene(&dir, &format!("x = [{}", "1,".repeat(5_000_000)));
    let out = conduit(&["run", &scene, "--dry-run"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        out.stderr.len() < 5_000,
        "{} bytes of stderr",
        out.stderr.len()
    );
}

#[test]
fn runs_of_years_need_allow_long() {
    let dir = tmp("long");
    // A day of simulated time at the default grid's dt of 83 us: 1.2e9 steps of the bare
    // channel (no disks: no trajectory to hold in memory).
    let scene = write_scene(&dir, "[run]\nduration = 1e5\n[particles]\ndisk = []\n");
    refused(
        &conduit(&["run", &scene]),
        &["--allow-long", "estimated wall time"],
    );
}

#[test]
fn the_output_folder_is_checked_before_the_first_step_and_owned_by_one_run() {
    let dir = tmp("folder");
    let scene = small_scene(&dir, "");
    // A folder that cannot be created: refused before anything is computed.
    std::fs::write(dir.join("a-file"), b"x").unwrap();
    let bad = dir.join("a-file").join("out");
    refused(
        &conduit(&["run", &scene, "--out", bad.to_str().unwrap(), "--quiet"]),
        &["--out", "cannot create"],
    );
    // A new folder with checkpoints: created before the first checkpoint is due.
    let out_dir = dir.join("new").join("nested");
    let o = out_dir.to_str().unwrap();
    let first = conduit(&[
        "run",
        &scene,
        "--out",
        o,
        "--checkpoint-every",
        "50",
        "--quiet",
    ]);
    assert!(first.status.success(), "{}", text(&first));
    let checkpoints: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".ckpt"))
        .collect();
    assert_eq!(checkpoints.len(), 2, "--keep-checkpoints 2 by default");
    // A second run into it is refused; --overwrite removes the first run's files first.
    refused(
        &conduit(&["run", &scene, "--out", o, "--quiet"]),
        &["another run", "--overwrite"],
    );
    let again = conduit(&[
        "run",
        &scene,
        "--out",
        o,
        "--quiet",
        "--overwrite",
        "--json",
    ]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(
        std::fs::read_dir(&out_dir)
            .unwrap()
            .flatten()
            .all(|e| !e.file_name().to_string_lossy().ends_with(".ckpt"))
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for f in summary["fields"].as_array().unwrap() {
        assert!(
            out_dir.join(f.as_str().unwrap()).exists(),
            "{f} listed but absent"
        );
    }
    // Without --out, the run says that nothing is written.
    let none = conduit(&["run", &scene, "--quiet"]);
    assert!(none.status.success());
    assert!(
        text(&none).contains("no --out: nothing is written"),
        "{}",
        text(&none)
    );
}

#[test]
fn a_diverging_explicit_model_stops_the_run_naming_model_and_disk() {
    let dir = tmp("nan");
    let mut v: toml::Value = toml::from_str(conduit_app::scene::DEFAULT_SCENE).unwrap();
    v["fluid"]["viscosity"] = toml::Value::Float(1.0);
    v["run"]["duration"] = toml::Value::Float(0.02);
    v["particles"]["release_time"] = toml::Value::Float(0.0);
    // The density limit would stop the resolved model first (0.19 at step 60): this test is about
    // a non-finite disk state.
    v["validity"]["max_density_deviation"] = toml::Value::Float(1.0);
    let scene = write_scene(&dir, &toml::to_string(&v).unwrap());
    let out = conduit(&["--json", "run", &scene, "--quiet"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    let r = json_last(&out);
    assert_eq!(r["stable"], false, "{t}");
    let failure = r["details"]["failure"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(
        failure.contains("model explicit") && failure.contains("disk"),
        "{failure}"
    );
    // A NaN trajectory never reads as a distance of 0.
    assert_ne!(
        r["error"]["trajectory_difference_max_m"], 0.0,
        "{}",
        r["error"]
    );
}

/// Whether the run writing to `out` has written a field frame of step 2400 (a third of the
/// default run's 7200 steps): it is running, with most of its steps still to go.
fn wrote_the_frame_of_step_2400(out: &std::path::Path) -> bool {
    std::fs::read_dir(out.join("fields")).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().contains("_00002400."))
    })
}

/// `conduit ARGS` sent `signal` as soon as `ready` holds (polled every 5 ms; a run on a fast
/// machine may finish before any fixed delay), or when it has run `limit` seconds.
fn interrupted_when(args: &[&str], signal: &str, ready: impl Fn() -> bool, limit: f64) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !ready() && start.elapsed().as_secs_f64() < limit {
        if child.try_wait().unwrap().is_some() {
            // Finished before it was ready: the caller's checks on the status say so.
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    signal_and_wait(child, signal)
}

/// Sends `signal` to `child` and returns its output once it has ended.
fn signal_and_wait(child: std::process::Child, signal: &str) -> Output {
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

#[test]
fn sigint_a_third_into_the_default_run_keeps_the_samples_so_far() {
    let dir = tmp("sigint");
    let o = dir.join("o");
    let out = interrupted_when(
        &["run", "--out", o.to_str().unwrap(), "--quiet"],
        "-INT",
        || wrote_the_frame_of_step_2400(&o),
        60.0,
    );
    assert_eq!(out.status.code(), Some(130), "{}", text(&out));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], "SIGINT");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 7200, "stopped early: {steps}");
    // The samples so far: one per disk and model at step 0 and every 60 steps after.
    let rows = std::fs::read_to_string(o.join("trajectories.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows as u64, 12 * (1 + steps / 60), "{steps} steps");
}

#[test]
fn sigterm_exits_143_with_the_outputs_written() {
    let dir = tmp("sigterm");
    let o = dir.join("o");
    let out = interrupted_when(
        &["--json", "run", "--out", o.to_str().unwrap(), "--quiet"],
        "-TERM",
        || wrote_the_frame_of_step_2400(&o),
        60.0,
    );
    assert_eq!(out.status.code(), Some(143), "{}", text(&out));
    assert_eq!(json_last(&out)["details"]["interrupted"], "SIGTERM");
    assert!(o.join("collisions.csv").exists() && o.join("summary.json").exists());
}

#[test]
fn a_killed_checkpointed_run_resumes_bit_for_bit() {
    let dir = tmp("killed");
    // The small viscous scene run twelve times longer: several seconds of stepping.
    let scene = small_scene(&dir, "");
    let mut v: toml::Value = toml::from_str(&std::fs::read_to_string(&scene).unwrap()).unwrap();
    v["run"]["duration"] = toml::Value::Float(3.6);
    // Over 3.6 s the fixture's floating outlet level drifts past its own density limit.
    v["validity"]["max_density_deviation"] = toml::Value::Float(1.0);
    let scene = write_scene(&dir, &toml::to_string(&v).unwrap());
    let cut = dir.join("cut");
    let c = cut.to_str().unwrap();
    // SIGKILL: no clean stop, the checkpoints written so far are all there is. It is sent
    // once the first checkpoint (step 100 of 3600) is there, so that the run is cut on any
    // machine (a fixed 1.5 s let a fast one finish first).
    let has_a_checkpoint = || {
        std::fs::read_dir(&cut).is_ok_and(|entries| {
            entries
                .flatten()
                .any(|e| e.path().extension().is_some_and(|x| x == "ckpt"))
        })
    };
    let out = interrupted_when(
        &[
            "run",
            &scene,
            "--out",
            c,
            "--checkpoint-every",
            "100",
            "--quiet",
        ],
        "-KILL",
        has_a_checkpoint,
        60.0,
    );
    assert_eq!(out.status.code(), None, "killed: {}", text(&out));
    let mut checkpoints: Vec<PathBuf> = std::fs::read_dir(&cut)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ckpt"))
        .collect();
    checkpoints.sort();
    let last = checkpoints
        .last()
        .expect("a checkpoint before the kill")
        .clone();
    let resumed = conduit(&["resume", last.to_str().unwrap(), "--quiet"]);
    assert!(resumed.status.success(), "{}", text(&resumed));
    let whole = dir.join("whole");
    let full = conduit(&["run", &scene, "--out", whole.to_str().unwrap(), "--quiet"]);
    assert!(full.status.success(), "{}", text(&full));
    let fields: Vec<String> = std::fs::read_dir(whole.join("fields"))
        .unwrap()
        .flatten()
        .map(|e| format!("fields/{}", e.file_name().to_string_lossy()))
        .collect();
    assert!(!fields.is_empty());
    for f in ["trajectories.csv", "collisions.csv"]
        .iter()
        .map(|s| s.to_string())
        .chain(fields)
    {
        let a = std::fs::read(whole.join(&f)).unwrap();
        let b = std::fs::read(cut.join(&f)).unwrap_or_default();
        assert!(
            a == b,
            "{f} differs between the killed-and-resumed run and the whole run"
        );
    }
}

#[test]
fn corrupt_checkpoints_are_refused_naming_the_file_and_the_section() {
    let dir = tmp("corrupt");
    let scene = small_scene(&dir, "");
    let o = dir.join("o");
    let out = conduit(&[
        "run",
        &scene,
        "--out",
        o.to_str().unwrap(),
        "--checkpoint-every",
        "100",
        "--keep-checkpoints",
        "0",
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out));
    let good = std::fs::read(o.join("checkpoint_0000000100.ckpt")).unwrap();
    let json_start = good.windows(7).position(|w| w == b"{\"scene").unwrap();
    let json_end = json_start
        + good[json_start..]
            .windows(2)
            .position(|w| w == b"}}")
            .unwrap();
    let pops = good.len() - 1000; // well inside the last section's populations
    let mut cases: Vec<(&str, Vec<u8>, &str)> = Vec::new();
    let mut flip = |name: &'static str, at: usize, mask: u8, section: &'static str| {
        let mut b = good.clone();
        b[at] ^= mask;
        cases.push((name, b, section));
    };
    flip("mantissa", pops, 0x01, "populations[1]");
    flip("sign", pops - pops % 8 + 7, 0x80, "populations[1]");
    // An edited value in the JSON header (a digit of some number).
    let digit = json_start
        + good[json_start..json_end]
            .iter()
            .position(|c| c.is_ascii_digit())
            .unwrap();
    flip("header digit", digit, 0x01, "header");
    let mut trailing = good.clone();
    trailing.extend_from_slice(b"garbage");
    cases.push(("trailing", trailing, "after the last section"));
    cases.push(("truncated", good[..32].to_vec(), "truncated"));
    cases.push(("empty", Vec::new(), "not a conduit checkpoint"));
    for (name, bytes, words) in cases {
        let path = dir.join(format!("{}.ckpt", name.replace(' ', "-")));
        std::fs::write(&path, bytes).unwrap();
        let out = conduit(&[
            "resume",
            path.to_str().unwrap(),
            "--out",
            dir.join("r").to_str().unwrap(),
        ]);
        refused(&out, &[path.file_name().unwrap().to_str().unwrap(), words]);
    }
}

#[test]
fn a_closed_stdout_ends_the_program_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_conduit"))
        .args(["scene", "--print-default"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_ne!(status.code(), Some(101), "a closed pipe must not panic");
    assert!(status.success());
}
