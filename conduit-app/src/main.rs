//! `conduit`: see `conduit --help`. Also the `conduit-mpi` binary (package conduit-mpi, the same
//! file): built with MPI, it installs `MPI_COMM_WORLD` as the ranks every command runs among.
//!
//! Exit status: 0 when the case ran and passed, 1 when it ran but missed its tolerance or went
//! unhealthy, 2 for bad input (usage errors and out-of-range values), 130/143 when a run was
//! interrupted by SIGINT/SIGTERM (its outputs so far written). Under mpirun every rank exits with
//! the same status where the ranks agreed on a refusal (rank 0 prints it); an error only one rank
//! met after that is printed by that rank.

use std::process::ExitCode;

use clap::Parser;
use conduit_app::cli::{Cli, SCENE_CASE, execute};
use conduit_app::io;
use conduit_app::refusal::Refusal;

fn main() -> ExitCode {
    // MPI runs while `_universe` lives (feature `mpi`; a single process is a world of one).
    #[cfg(feature = "mpi")]
    let _universe = lbm_mpi_rsmpi::initialize();
    #[cfg(feature = "mpi")]
    if let Some(world) = lbm_mpi_rsmpi::World::new() {
        conduit_app::ranks::install_world(world);
    }
    // Under mpirun every rank parses and runs; only rank 0 prints.
    let root = conduit_app::ranks::is_root();
    let json = std::env::args().any(|a| a == "--json");
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !root => return ExitCode::from(if e.use_stderr() { 2 } else { 0 }),
        Err(e) => {
            // Help and version are answers, not refusals.
            if !e.use_stderr() {
                io::out(&e.render().to_string());
                return ExitCode::SUCCESS;
            }
            let refusal = Refusal::from_clap(&e);
            io::err(&e.render().to_string());
            if json {
                io::out(&(refusal.json_line() + "\n"));
            }
            return ExitCode::from(2);
        }
    };
    let outcome = match cli.threads {
        Some(k) => match rayon::ThreadPoolBuilder::new()
            .num_threads(k as usize)
            .build()
        {
            Ok(pool) => pool.install(|| execute(&cli)),
            Err(e) => Err(anyhow::anyhow!(
                "--threads = {k}: cannot start the worker threads: {e}"
            )),
        },
        None => execute(&cli),
    };
    match outcome {
        Ok(report) if !root => ExitCode::from(u8::from(!report.passed)),
        Err(e) if !root => {
            // An agreed refusal is rank 0's to print; any other error only this rank met, so it
            // says it here.
            if !conduit_app::ranks::is_agreed(&e) {
                let rank = conduit_app::ranks::Ranks::world().rank();
                io::err(&format!(
                    "error (rank {rank}): {}\n",
                    Refusal::from_error(&e).message
                ));
            }
            ExitCode::from(2)
        }
        Ok(report) => {
            if cli.json {
                match serde_json::to_string(&report) {
                    Ok(line) => io::out(&(line + "\n")),
                    Err(e) => {
                        io::err(&format!("error: cannot encode the report: {e}\n"));
                        return ExitCode::from(1);
                    }
                }
            } else if report.case != SCENE_CASE {
                // `scene` prints the scene itself, which a user pipes into a file.
                io::out(&report.table());
            }
            if let Some(code) = report.interrupted_exit_code() {
                ExitCode::from(code)
            } else if report.passed {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            let refusal = Refusal::from_error(&e);
            io::err(&format!("error: {}\n", refusal.message));
            if cli.json {
                io::out(&(refusal.json_line() + "\n"));
            }
            ExitCode::from(2)
        }
    }
}
