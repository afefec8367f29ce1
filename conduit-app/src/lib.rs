//! # conduit-app
//!
//! The `conduit` command of lbm-rs: validation cases against analytical and published references,
//! kernel and scene benchmarks, accuracy studies, and the paper's particle-laden conduit run from
//! a scene file. The library part holds the cases so that tests and benchmarks call exactly what
//! the command runs; `docs/architecture.md` maps its modules.
//!
//! ```
//! use conduit_app::dispatch::{LatticeArg, OperatorArg, OperatorSpec, PrecisionArg, StorageArg};
//! use conduit_app::validate::taylor_green::TaylorGreen;
//! use conduit_app::ranks::Ranks;
//! let spec = OperatorSpec::new(OperatorArg::Bgk, 0.8);
//! let job = TaylorGreen {
//!     n: 16,
//!     kernel: lbm_core::Kernel::Simd,
//!     streaming: lbm_core::Streaming::Auto,
//!     steps: None,
//!     storage: StorageArg::F64,
//!     ranks: Ranks::one(),
//! };
//! let run = job.run_with(LatticeArg::D2q9, PrecisionArg::F64, spec)?;
//! assert!(run.l2_velocity < 0.03); // 1.96e-2 expected at N = 16 (refdata)
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod bench;
pub mod canvas;
pub mod cli;
pub mod dispatch;
pub mod io;
pub mod memory;
pub mod ranks;
pub mod refusal;
pub mod report;
pub mod run;
pub mod scene;
pub mod study;
pub mod validate;
pub mod vtk;
