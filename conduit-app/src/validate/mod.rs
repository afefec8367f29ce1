//! Validation cases: each compares a run with an analytical solution or published reference.

pub mod poiseuille;
pub mod taylor_green;

use std::time::Instant;

use lbm_core::{BodyForce, Collision, HaloRule, HealthError, Lattice, Real, Simulation};

/// How often (in steps) the validation runs check numerical health.
pub const HEALTH_INTERVAL: u64 = 50;

/// Outcome of a checked run.
pub struct Timed {
    /// Seconds spent stepping.
    pub wall_seconds: f64,
    /// Steps actually run.
    pub steps: u64,
    /// The health failure that stopped the run early, if any.
    pub failure: Option<HealthError>,
}

/// Runs `steps` steps, checking health every [`HEALTH_INTERVAL`] steps and at the end; stops at
/// the first unhealthy state. Only stepping is timed.
pub fn run_checked<L, T, C, F, H>(sim: &mut Simulation<L, T, C, F, H>, steps: u64) -> Timed
where
    L: Lattice,
    T: Real,
    C: Collision<L, T>,
    F: BodyForce<T>,
    H: HaloRule<L, T>,
{
    let mut wall = 0.0;
    let mut done = 0;
    while done < steps {
        let chunk = HEALTH_INTERVAL.min(steps - done);
        let start = Instant::now();
        sim.run(chunk);
        wall += start.elapsed().as_secs_f64();
        done += chunk;
        if let Err(e) = sim.health(lbm_core::health::DEFAULT_MACH_LIMIT) {
            return Timed {
                wall_seconds: wall,
                steps: done,
                failure: Some(e),
            };
        }
    }
    Timed {
        wall_seconds: wall,
        steps: done,
        failure: None,
    }
}

/// The JSON description of a health failure.
pub fn failure_json(e: &HealthError) -> serde_json::Value {
    serde_json::json!({
        "step": e.step,
        "cell": e.cell,
        "message": e.to_string(),
    })
}
