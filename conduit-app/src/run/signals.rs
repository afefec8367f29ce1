//! SIGINT and SIGTERM during a run: the first one is recorded and the run stops after the step
//! in progress (outputs flushed, a last checkpoint written when checkpointing); a second one of
//! the same kind ends the process at once with the usual status (130, 143).

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGINT, SIGTERM};

/// The signals received since [`Watch::install`], polled once per step. The handlers stay for
/// the rest of the process: a signal during the final writes is recorded, a second one exits.
pub struct Watch {
    received: Arc<AtomicUsize>,
}

impl Watch {
    /// Starts watching SIGINT and SIGTERM.
    pub fn install() -> Result<Self> {
        let received = Arc::new(AtomicUsize::new(0));
        for (signal, status) in [(SIGINT, 130), (SIGTERM, 143)] {
            let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
            // Registered first, so it sees the flag of the previous delivery: a second signal
            // exits.
            signal_hook::flag::register_conditional_shutdown(signal, status, stop.clone())
                .context("cannot watch for signals")?;
            signal_hook::flag::register(signal, stop).context("cannot watch for signals")?;
            signal_hook::flag::register_usize(signal, received.clone(), signal as usize)
                .context("cannot watch for signals")?;
        }
        Ok(Self { received })
    }

    /// The name of the signal received, if any.
    pub fn received(&self) -> Option<&'static str> {
        match self.received.load(Ordering::Relaxed) {
            0 => None,
            s if s == SIGTERM as usize => Some("SIGTERM"),
            _ => Some("SIGINT"),
        }
    }
}
