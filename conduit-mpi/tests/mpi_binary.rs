//! The `conduit-mpi` binary is the `conduit` program: outside `mpirun` (MPI's singleton world
//! of one rank) it reports what conduit-app's library reports for the same command line, and
//! refuses bad input as `conduit` does. Under `mpirun`, `.ci/run` compares its reports and runs
//! on 1, 2 and 4 ranks.

use std::process::Command;

use clap::Parser;
use conduit_app::cli::{Cli, execute};
use serde_json::Value;

/// What timing and the machine change between two runs of one command.
const VARYING: [&str; 4] = ["wall_seconds", "mlups", "threads", "run_id"];

fn without_timing(value: &mut Value) {
    match value {
        Value::Object(map) => {
            map.retain(|key, _| !VARYING.contains(&key.as_str()));
            map.values_mut().for_each(without_timing);
        }
        Value::Array(items) => items.iter_mut().for_each(without_timing),
        _ => {}
    }
}

/// The binary's `--json` report (its last stdout line) and exit status.
fn binary(args: &[&str]) -> (Value, Option<i32>) {
    let out = Command::new(env!("CARGO_BIN_EXE_conduit-mpi"))
        .args(args)
        .output()
        .expect("conduit-mpi starts");
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 output");
    let last = stdout.lines().last().expect("a JSON line");
    (
        serde_json::from_str(last).expect("the last line is JSON"),
        out.status.code(),
    )
}

#[test]
fn outside_mpirun_it_reports_what_the_library_reports() {
    let args = ["--json", "validate", "taylor-green", "--n", "16"];
    let (mut from_binary, status) = binary(&args);
    assert_eq!(status, Some(0), "{from_binary}");
    assert_eq!(from_binary["details"]["ranks"], 1);
    let cli = Cli::try_parse_from(std::iter::once("conduit").chain(args)).unwrap();
    let mut from_library = serde_json::to_value(execute(&cli).unwrap()).unwrap();
    without_timing(&mut from_binary);
    without_timing(&mut from_library);
    assert_eq!(from_binary, from_library);
}

#[test]
fn bad_input_is_refused_by_name_as_conduit_refuses_it() {
    let (refusal, status) = binary(&["--json", "validate", "taylor-green", "--n", "0"]);
    assert_eq!(status, Some(2));
    assert_eq!(refusal["refused"], true);
    assert!(
        refusal["message"].as_str().unwrap().contains("--n"),
        "{refusal}"
    );
}
