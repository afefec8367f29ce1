//! `conduit`: see `conduit --help`.
//!
//! Exit status: 0 when the case ran and passed, 1 when it ran but missed its tolerance or went
//! unhealthy, 2 for bad input (usage errors and out-of-range values).

use std::process::ExitCode;

use clap::Parser;
use conduit_app::cli::{Cli, SCENE_CASE, execute};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match cli.threads {
        Some(k) => match rayon::ThreadPoolBuilder::new()
            .num_threads(k as usize)
            .build()
        {
            Ok(pool) => pool.install(|| execute(&cli)),
            Err(e) => Err(anyhow::anyhow!("cannot start {k} worker threads: {e}")),
        },
        None => execute(&cli),
    };
    match outcome {
        Ok(report) => {
            if cli.json {
                match serde_json::to_string(&report) {
                    Ok(line) => println!("{line}"),
                    Err(e) => {
                        eprintln!("error: cannot encode the report: {e}");
                        return ExitCode::from(1);
                    }
                }
            } else if report.case != SCENE_CASE {
                // `scene` prints the scene itself, which a user pipes into a file.
                print!("{}", report.table());
            }
            if report.passed {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
